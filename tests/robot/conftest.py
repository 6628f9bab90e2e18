"""Fixtures of the robot tests: real descriptions of example-robot-data, never a mock.

Trajectories:

* ``demo_panel``: the generalized trajectory of the painting panel at the paper's
  size (``panel_model`` of ``tests/conftest.py``: subjects 1-3 of ``keytraj demo``'s
  panel, which are the ones it keeps after screening; millimetres, 5556 samples,
  56 s);
* ``fast_panel``: the suite's short panel (``small_model``: the same task 3.3
  times faster, 17 s);
* ``contour_all`` and ``contour_c``: the real contour recordings learned by
  ``keytraj learn --orientation quat`` (metres, quaternion columns), all eight
  (the tool's axis consistent, its rotation about the axis averaged over the four
  ways it was held) and letter c's two (one way of holding it).
"""
import os
from pathlib import Path

import pytest

pin = pytest.importorskip("pinocchio", reason="the robot extra is not installed "
                          "(pip install 'keytraj[robot]'); CI installs it with .[test]")

from .robot_cases import ROBOTS  # noqa: E402 (only with pinocchio)

CONTOUR = Path(os.environ.get(
    "KEYTRAJ_CONTOUR_DATA",
    Path(__file__).resolve().parents[2].parent / "shared" / "data" / "tool-demos" / "contour"))
CONTOUR_FILES = [CONTOUR / f"data_demo_{g}_{i}.dat" for g in "cdef" for i in (1, 2)]


@pytest.fixture(scope="session")
def robots():
    from keytraj.robot import load_robot

    return {name: load_robot(name) for name in ROBOTS}


def _path(model, source):
    from keytraj.robot import CartesianPath

    return CartesianPath(model.time_, model.trajectory_, model.columns_, "mm", source)


@pytest.fixture(scope="session")
def demo_panel(panel_model):
    return _path(panel_model, "panel")


@pytest.fixture(scope="session")
def fast_panel(small_model):
    return _path(small_model, "fast panel")


def _learn_contour(tmp_path_factory, files, name):
    from click.testing import CliRunner

    from keytraj.cli import cli
    from keytraj.robot import read_cartesian_path

    missing = [f for f in files if not f.is_file()]
    if missing:
        pytest.skip(f"real contour recordings not found in {CONTOUR} (set "
                    "KEYTRAJ_CONTOUR_DATA to the folder holding data_demo_{c,d,e,f}_{1,2}.dat)")
    out = tmp_path_factory.mktemp("contour") / f"{name}.json"
    res = CliRunner().invoke(cli, ["learn", *map(str, files), "-o", str(out),
                                   "--orientation", "quat", "-q"])
    assert res.exit_code == 0, res.output
    return read_cartesian_path(out)


@pytest.fixture(scope="session")
def contour_all(tmp_path_factory):
    return _learn_contour(tmp_path_factory, CONTOUR_FILES, "all")


@pytest.fixture(scope="session")
def contour_c(tmp_path_factory):
    return _learn_contour(tmp_path_factory, CONTOUR_FILES[:2], "c")
