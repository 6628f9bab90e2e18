"""Each kind of violation, on a path constructed to fail it at a known time.

The paths are the forward kinematics (a Pinocchio model read afresh, ``oracle.py``)
of joint paths written down here, so where each check must fail is known before
solving: where a joint passes its limit, where the generating posture collides,
where its singularity margin or acceleration crosses the threshold.  Every
violation must read ``<check> from A s to B s (<reason> at T s)``, the form of
``keytraj: error: gen.csv: unreachable from 4.21 s to 4.80 s (38 mm beyond reach at
4.50 s)``.
"""
import dataclasses
import re

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from keytraj.cli import cli
from keytraj.io import write_trajectory
from keytraj.robot import CartesianPath, solve
from keytraj.robot._ik import PoseSolver

from .oracle import smallest_singular_value, tcp_poses

pin = pytest.importorskip("pinocchio")

COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")
T_END, N = 4.0, 401
TIME = np.linspace(0.0, T_END, N)
DT = TIME[1] - TIME[0]


def line_pattern(check):
    return re.compile(rf"^{check} from (\d+\.\d\d) s to (\d+\.\d\d) s \((.+) at "
                      rf"(\d+\.\d\d) s\)$")


def fk_path(robot, theta, source="fk.csv", time=TIME):
    """The TCP (the flange) path of a joint path, as trajectory columns (m, rad)."""
    T = tcp_poses(robot, theta, np.eye(4))
    rpy = np.unwrap(Rotation.from_matrix(T[:, :3, :3]).as_euler("xyz"), axis=0)
    return CartesianPath(time, np.column_stack([T[:, :3, 3], rpy]), COLUMNS, "m", source)


def solve_from(robot, theta, path, **kw):
    """Solved with the generating posture as the only seed: on its branch."""
    return solve(path, dataclasses.replace(robot, reference=theta[0] + 0.01), n_seeds=1, **kw)


def only(feas, check):
    found = [v for v in feas.violations if v.check == check]
    assert found, feas.violations
    for v in found:
        m = line_pattern(check).match(str(v))
        assert m, str(v)
        assert (float(m[1]), float(m[2]), float(m[4])) == pytest.approx(
            (v.start, v.end, v.peak_time), abs=0.005)
    return found


def crossing(mask, time=TIME):
    """First and last sample of the one run of True in ``mask``."""
    k = np.flatnonzero(mask)
    assert k.size and np.all(np.diff(k) == 1)
    return time[k[0]], time[k[-1]]


def test_path_leaving_reach_is_reported_with_its_span(robots):
    """A UR10 path pushed out along the straight arm: out of reach exactly where the
    straight arm (elbow angle 0, the workspace boundary) would have to stretch."""
    robot = robots["ur10"]
    solver = PoseSolver(robot, np.eye(4))
    q = np.array([0.3, -0.4, 0.0, -1.2, 1.5, 0.2])     # elbow straight: at full stretch
    T0 = solver.tcp_pose(q)
    J = pin.computeFrameJacobian(solver.model, solver.data, q, solver.fid,
                                 pin.LOCAL_WORLD_ALIGNED)[:3]
    # the direction the straight arm cannot move in: normal to the reachable velocities
    u = np.linalg.svd(J[:, [0, 1, 3, 4, 5]], full_matrices=True)[0][:, -1]
    s = 0.05 * np.sin(np.pi * TIME / T_END) ** 2 - 0.01     # 1 cm inside, out 4 cm, back
    rv = Rotation.from_matrix(T0[:3, :3]).as_euler("xyz")
    for side in (1.0, -1.0):   # outward is the side where the pose is missed
        P = T0[:3, 3] + side * np.outer(s, u)
        path = CartesianPath(TIME, np.column_stack([P, np.tile(rv, (N, 1))]), COLUMNS, "m",
                             "out.csv")
        _, feas = solve(path, robot)
        if not feas.feasible:
            break
    (out,) = only(feas, "unreachable")
    t1 = T_END / np.pi * np.arcsin(np.sqrt(0.2))      # s crosses 0 at sin^2 = 0.2
    assert abs(out.start - t1) <= 3 * DT and abs(out.end - (T_END - t1)) <= 3 * DT
    assert abs(out.peak_time - 2.0) <= 3 * DT
    assert 20 <= out.value <= 40.5, out     # at most the 40 mm it is pushed out
    assert out.detail.endswith("mm beyond reach")
    assert feas.error_line().startswith("unreachable from ")


def test_a_joint_pushed_past_its_limit_is_a_joint_limit_span(robots):
    """The UR10's base joint turned from 0 to 7 rad and back over 16 s: its range is
    +-2 pi, so the poses beyond 2 pi (the same as at angle - 2 pi, a full turn back)
    are missed exactly while the generating angle is past the limit."""
    robot = robots["ur10"]
    time = np.linspace(0.0, 16.0, 1601)
    theta = np.tile([0.0, -1.2, 1.6, -1.9, -1.5, 0.3], (len(time), 1))
    theta[:, 0] = 7.0 * np.sin(np.pi * time / 16.0) ** 2
    _, feas = solve_from(robot, theta, fk_path(robot, theta, time=time))
    (v,) = only(feas, "joint limit")
    start, end = crossing(theta[:, 0] > robot.upper[0], time)
    dt = time[1] - time[0]
    assert abs(v.start - start) <= 2 * dt and abs(v.end - end) <= 2 * dt
    assert v.joint == "shoulder_pan_joint"
    assert v.detail.startswith("shoulder_pan_joint on its limit, pose missed by ")
    assert feas.violations[0].check == "joint limit"


def test_a_posture_through_self_collision_is_a_self_collision_span(robots):
    """A UR5 joint path folding the elbow until the wrist meets the upper arm, and back:
    self-collision exactly where the generating postures collide (Pinocchio on the
    SRDF's pairs)."""
    robot = robots["ur5"]
    free = np.array([0.3, -1.2, 1.6, -1.9, -1.5, 0.3])
    fold = np.array([0.3, -1.2, 3.0, -1.9, -1.5, 0.3])

    def hit(q):
        return pin.computeCollisions(robot.model, robot.data, robot.geometry,
                                     robot.geometry_data, q, True)

    s = np.sin(np.pi * TIME / T_END) ** 2
    theta = free + np.outer(s, fold - free)
    truth = np.array([hit(q) for q in theta])
    assert not truth[0] and truth.any()
    joints, feas = solve_from(robot, theta, fk_path(robot, theta))
    np.testing.assert_allclose(joints.positions, theta, atol=1e-6)
    (v,) = only(feas, "self-collision")
    start, end = crossing(truth)
    assert (v.start, v.end) == (start, end)
    assert v.detail.endswith("in contact") and " and " in v.detail


def test_a_jump_in_the_path_is_a_continuity_span_of_one_step(robots):
    """A UR10 path that jumps 5 cm between two samples: the joints must jump there."""
    robot = robots["ur10"]
    theta = np.array([0.4, -1.2, 1.6, -1.9, -1.4, 0.3]) + 0.2 * np.sin(np.outer(TIME, [
        0.5, 0.7, 0.3, 0.9, 0.4, 0.6]))
    path = fk_path(robot, theta)
    k = 200
    path.data[k:, 0] += 0.05
    _, feas = solve_from(robot, theta, path)
    first = only(feas, "continuity")[0]
    assert (first.start, first.end) == (TIME[k - 1], TIME[k])
    assert re.search(r"moves [\d.]+ deg in one 0\.01 s step, its speed limit allows "
                     r"[\d.]+ deg$", first.detail), first.detail
    assert feas.violations[0].check == "continuity"


def test_joint_acceleration_spans_are_where_the_joint_path_accelerates_too_much(
        robots, tmp_path):
    """The UR5's base joint swinging A sin(w t), A w within its speed limit: with an
    acceleration limit of A w^2 / 2 it fails where |sin(w t)| > 1/2, known in advance;
    on the command line, ``--max-joint-acc`` gives the same one-line error."""
    robot = robots["ur5"]
    A, w = 0.2, 4.0
    theta = np.tile([0.3, -1.2, 1.6, -1.9, -1.5, 0.3], (N, 1))
    theta[:, 0] += A * np.sin(w * TIME)
    path = fk_path(robot, theta, str(tmp_path / "swing.csv"))
    seeded = dataclasses.replace(robot, reference=theta[0] + 0.01,
                                 acceleration=np.full(6, A * w * w / 2))
    _, feas = solve(path, seeded, n_seeds=1)
    spans = only(feas, "joint acceleration")
    assert feas.violations[0].check == "joint acceleration"
    assert {v.joint for v in spans} == {"shoulder_pan_joint"}
    # |sin(w t)| > 1/2 from pi/(6w) to 5 pi/(6w), then every pi/w
    expected = [(np.pi / 6 + j * np.pi) / w for j in range(5)]
    starts = [v.start for v in spans]
    interior = [t for t in expected if 0.05 < t < T_END - 0.05]
    assert len(starts) == len(interior) + (starts[0] == 0.0)
    for t, s0 in zip(interior, [s for s in starts if s > 0]):
        assert abs(s0 - t) <= 2 * DT
    assert max(v.value for v in spans) == pytest.approx(A * w * w, rel=0.01)
    # the same through the command line
    write_trajectory(path.source, path.time, path.data, path.columns)
    res = CliRunner().invoke(cli, ["robot", path.source, "--units", "m", "--robot", "ur5",
                                   "--max-joint-acc", f"{A * w * w / 2!r}",
                                   "-o", str(tmp_path / "j.csv")])
    assert res.exit_code == 2
    errors = [ln for ln in res.output.splitlines() if ln.startswith("keytraj: error:")]
    assert len(errors) == 1
    assert re.match(rf"^keytraj: error: {re.escape(path.source)}: joint acceleration from "
                    r"\d+\.\d\d s to \d+\.\d\d s \(shoulder_pan_joint [\d.]+ rad/s\^2 > "
                    r"[\d.]+ rad/s\^2 at \d+\.\d\d s\)", errors[0]), errors[0]


def test_near_the_wrist_singularity_is_a_singularity_span(robots):
    """The UR5's wrist passing within 0.02 rad of straight (q5 = 0, joints 4 and 6
    aligned): a singularity span exactly where the generating path's smallest
    singular value (recomputed here) is below the threshold."""
    robot = robots["ur5"]
    theta = np.tile([0.3, -1.2, 1.6, -1.9, 0.0, 0.3], (N, 1))
    theta[:, 4] = 0.02 + 0.8 * np.cos(np.pi * TIME / T_END) ** 2
    joints, feas = solve_from(robot, theta, fk_path(robot, theta))
    np.testing.assert_allclose(joints.positions, theta, atol=1e-6)
    sigma = smallest_singular_value(robot, theta, np.eye(4))
    (v,) = only(feas, "singularity")
    start, end = crossing(sigma < 0.01)
    assert (v.start, v.end) == (start, end)
    assert v.value == pytest.approx(sigma.min(), rel=1e-6)
    assert v.detail.startswith("smallest singular value ")
