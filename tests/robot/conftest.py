"""Fixtures of the robot tests: real descriptions of example-robot-data, never a mock.

The panel trajectory is the generalized trajectory of the test suite's short
painting panel (``small_model`` of ``tests/conftest.py``, millimetres).  The base
of each robot is one where the whole panel task is feasible (found with
``place_base`` and checked by every test that uses it); the TCP is a 100 mm tool
whose z axis is the trajectory's z flipped (the panel's tool frame points up,
away from the part; the flange points down at it).
"""
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="the robot extra is not installed "
                          "(pip install 'keytraj[robot]'); CI installs it with .[test]")

from robot_cases import ROBOTS  # noqa: E402


@pytest.fixture(scope="session")
def robots():
    from keytraj.robot import load_robot

    return {name: load_robot(name) for name in ROBOTS}
