"""The optional extras (``c3d``, ``ros``, ``batch``, ``all``): declared in pyproject.toml, and
without them one clean line naming the install command, exit status 2.

"Without them" is a real virtual environment (``python -m venv --system-site-packages``,
so that keytraj's required dependencies come from this interpreter) in which a ``.pth``
file puts a finder first on ``sys.meta_path`` that makes ``import ezc3d`` (``rosbags``,
``dask``, ``distributed``) fail as for a package that is not installed. The machine is
offline, so a venv without the packages cannot be populated from an index.
"""
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = str(ROOT / "src")

BLOCKER = textwrap.dedent('''
    """Make the named top-level packages look not installed (keytraj's extras tests)."""
    import importlib.abc
    import os
    import sys

    BLOCKED = set(filter(None, os.environ.get("KEYTRAJ_TEST_BLOCK", "").split(",")))


    class _NotInstalled(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None


    sys.meta_path.insert(0, _NotInstalled())
''')


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A venv whose interpreter cannot import the packages in $KEYTRAJ_TEST_BLOCK."""
    root = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip",
                    str(root)], check=True, capture_output=True, timeout=300)
    python = root / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; "
                           "print(sysconfig.get_paths()['purelib'])"], check=True,
                          capture_output=True, text=True).stdout.strip()
    (Path(site) / "_keytraj_block_extras.py").write_text(BLOCKER)
    (Path(site) / "_keytraj_block_extras.pth").write_text("import _keytraj_block_extras\n")
    return python


def run(python, args, block, cwd, timeout=300):
    env = dict(os.environ, PYTHONPATH=SRC, KEYTRAJ_TEST_BLOCK=",".join(block))
    return subprocess.run([str(python), *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=timeout)


def test_the_blocker_blocks_only_what_it_is_told(venv, tmp_path):
    code = "import ezc3d, rosbags, dask, distributed, keytraj; print('ok')"
    assert run(venv, ["-c", code], [], tmp_path).stdout.strip() == "ok"
    res = run(venv, ["-c", "import rosbags.highlevel"], ["rosbags"], tmp_path)
    assert res.returncode == 1 and "ModuleNotFoundError: No module named 'rosbags" in res.stderr
    assert run(venv, ["-c", code.replace("rosbags, ", "")], ["rosbags"],
               tmp_path).stdout.strip() == "ok"


def _table(path, n=20):
    path.write_text("t,x,y\n" + "".join(f"{k * 0.01},{k},{2 * k}\n" for k in range(n)))
    return path


def _one_error_line(res):
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("keytraj: error: ")
    assert "Traceback" not in res.stderr
    return lines[0]


def test_c3d_without_the_c3d_extra(venv, tmp_path):
    a, b = tmp_path / "a.c3d", tmp_path / "b.c3d"
    for p in (a, b):
        p.write_bytes(b"\x02\x50" + bytes(510))
    res = run(venv, ["-m", "keytraj", "learn", str(a), str(b), "-o", "out.csv"], ["ezc3d"],
              tmp_path)
    line = _one_error_line(res)
    assert line == (f"keytraj: error: {a}: reading .c3d files needs the c3d extra (ezc3d is "
                    "not installed): pip install 'keytraj[c3d]' (from a clone of the source: "
                    "pip install '.[c3d]')")
    assert not (tmp_path / "out.csv").exists()


def test_ros_bag_without_the_ros_extra(venv, tmp_path):
    a, b = tmp_path / "a.bag", tmp_path / "b.bag"
    for p in (a, b):
        p.write_bytes(b"#ROSBAG V2.0\n")
    res = run(venv, ["-m", "keytraj", "learn", str(a), str(b), "-o", "out.csv"], ["rosbags"],
              tmp_path)
    assert _one_error_line(res) == (
        f"keytraj: error: {a}: reading ROS bags needs the ros extra (rosbags is not "
        "installed): pip install 'keytraj[ros]' (from a clone of the source: pip install "
        "'.[ros]')")


def test_writing_a_ros2_bag_without_the_ros_extra(venv, tmp_path):
    code = ("from keytraj.io import write_trajectory\n"
            "write_trajectory('out_bag', [0.0, 1.0], [[0.0], [1.0]], ['x'], "
            "format='rosbag2')\n")
    res = run(venv, ["-c", code], ["rosbags"], tmp_path)
    assert res.returncode == 1
    assert res.stderr.strip().splitlines()[-1] == (
        "keytraj._runtime.extras.MissingExtraError: out_bag: writing ROS 2 bags needs the ros "
        "extra (rosbags is not installed): pip install 'keytraj[ros]' (from a clone of the "
        "source: pip install '.[ros]')")
    assert os.listdir(tmp_path) == []          # nothing started: no temporary bag folder


@pytest.mark.parametrize("block", [["dask", "distributed"], ["distributed"]])
def test_batch_without_the_batch_extra(venv, tmp_path, block):
    task = tmp_path / "task"
    task.mkdir()
    for name in ("a.csv", "b.csv"):
        _table(task / name)
    res = run(venv, ["-m", "keytraj", "batch", str(task), "-o", "out"], block, tmp_path)
    line = _one_error_line(res)
    assert line == (
        f"keytraj: error: learning tasks on a Dask cluster (keytraj batch) needs the batch "
        f"extra ({block[0]} is not installed): pip install 'keytraj[batch]' (from a clone of "
        "the source: pip install '.[batch]'); or learn them one after another in this "
        "process: keytraj batch --serial (client=False)")
    # --serial needs no Dask
    res = run(venv, ["-m", "keytraj", "batch", str(task), "-o", "out", "--serial"], block,
              tmp_path)
    assert "Traceback" not in res.stderr and "1 learned" in res.stdout, res.stderr
    assert (tmp_path / "out" / "task" / "trajectory.csv").is_file()


def test_pyproject_extras():
    tomllib = pytest.importorskip("tomllib", reason="tomllib is in the standard library "
                                                    "from Python 3.11")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    from keytraj._runtime.extras import DISTRIBUTIONS, EXTRAS

    def names(reqs):
        return {r.split(">")[0].split("=")[0].split("<")[0].strip() for r in reqs}

    for extra, modules in EXTRAS.items():
        assert names(extras[extra]) == set(DISTRIBUTIONS.get(extra, modules)), extra
    assert names(extras["all"]) == set().union(*(names(extras[e]) for e in EXTRAS))
    # the tests need every extra
    assert names(extras["all"]) <= names(extras["test"])


def test_install_hint():
    from keytraj._runtime.extras import install_hint

    with pytest.raises(ValueError,
                       match="extra should be one of c3d, ros, batch, robot, got 'gpu'"):
        install_hint("gpu")
