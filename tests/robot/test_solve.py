"""keytraj.robot.solve on real descriptions: every pose met, limits kept, one branch.

Every check here recomputes what it needs without the solver: the targets from
the trajectory's columns with scipy's rotations, the forward kinematics and
Jacobians from a Pinocchio model built afresh from the URDF file.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj.robot import CartesianPath, load_robot, solve
from keytraj.robot._checks import collision_flags
from keytraj.robot._ik import PoseSolver

from robot_cases import PANEL_BASES, ROBOTS, TCP

pin = pytest.importorskip("pinocchio")

MM = 1e-3


def pose(v, scale=1.0):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", v[3:]).as_matrix()
    T[:3, 3] = np.asarray(v[:3]) * scale
    return T


def targets(path, base, scale):
    """Target TCP poses in the base frame (m), straight from the columns."""
    cols = list(path.columns)
    P = path.data[:, [cols.index(c) for c in "xyz"]] * scale
    if "qw" in cols:
        q = path.data[:, [cols.index(c) for c in ("qx", "qy", "qz", "qw")]]
        R = Rotation.from_quat(q).as_matrix()
    else:
        R = Rotation.from_euler("xyz", path.data[:, [cols.index(c) for c in
                                                     ("roll", "pitch", "yaw")]]).as_matrix()
    Binv = np.linalg.inv(base if base.shape == (4, 4) else pose(base, scale))
    T = np.zeros((len(P), 4, 4))
    T[:, :3, :3] = Binv[:3, :3] @ R
    T[:, :3, 3] = P @ Binv[:3, :3].T + Binv[:3, 3]
    T[:, 3, 3] = 1
    return T


def fresh_model(robot):
    """A Pinocchio model read again from the URDF, fingers (Panda) locked at 0."""
    model = pin.buildModelFromUrdf(robot.source)
    extra = [n for n in model.names[1:] if n not in robot.joint_names]
    if extra:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in extra],
                                      pin.neutral(model))
    assert tuple(model.names[1:]) == robot.joint_names
    return model


def fk_errors(robot, theta, T_target, tcp_m, free_axis=False):
    """Position (m) and rotation (rad) errors of the joints' TCP, and det(J) (6 joints)."""
    model = fresh_model(robot)
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    pe, re, det = [], [], []
    for th, T in zip(theta, T_target):
        pin.framesForwardKinematics(model, data, th)
        M = data.oMf[fid].homogeneous @ tcp_m
        pe.append(np.linalg.norm(M[:3, 3] - T[:3, 3]))
        if free_axis:
            re.append(np.arccos(np.clip(M[:3, 2] @ T[:3, 2], -1, 1)))
        else:
            re.append(Rotation.from_matrix(M[:3, :3].T @ T[:3, :3]).magnitude())
        if model.nv == 6:
            det.append(np.linalg.det(pin.computeFrameJacobian(model, data, th, fid,
                                                              pin.LOCAL)))
    return np.array(pe), np.array(re), np.array(det)


def assert_runnable(robot, joints, path, base, tcp, scale, free_axis=False):
    """The acceptance targets: poses within 0.1 mm / 0.1 deg, limits, steps, one branch."""
    T = targets(path, np.asarray(base), scale)
    pe, re, det = fk_errors(robot, joints.positions, T, pose(tcp, scale), free_axis)
    assert pe.max() <= 1e-4, pe.max()
    assert np.rad2deg(re.max()) <= 0.1, np.rad2deg(re.max())
    th = joints.positions
    assert np.all(th >= robot.lower) and np.all(th <= robot.upper)
    step = np.abs(np.diff(th, axis=0))
    assert np.all(step <= robot.velocity * np.diff(joints.time)[:, None] * (1 + 1e-9))
    if det.size:   # a 6-joint arm changes branch only through det J = 0
        assert np.all(np.sign(det) == np.sign(det[0])) and np.min(np.abs(det)) > 0
    return pe, re


@pytest.fixture(scope="module")
def panel(small_model):
    return CartesianPath(small_model.time_, small_model.trajectory_, small_model.columns_,
                         "mm", "panel")


PANDA_PANEL = pytest.param("panda", marks=pytest.mark.xfail(
    strict=True, reason="known weakness: no base found yet from which the Panda meets the "
    "panel's joint speed, acceleration and continuity limits together, even retimed "
    "(docs/robot.md, open items)"))


@pytest.mark.parametrize("name", ["ur5", "ur10", PANDA_PANEL, "xarm7"])
def test_panel_is_solved_exactly_within_limits_on_one_branch(robots, panel, name):
    base, free = PANEL_BASES[name]
    joints, feas = solve(panel, robots[name], base=base, tcp=TCP, free_tool_axis=free,
                         retime=True)
    assert feas.feasible, feas.error_line()
    assert joints.names == robots[name].joint_names
    slowed = CartesianPath(joints.time, None, panel.columns, "mm", "panel")
    if feas.time_scale > 1:    # retimed: the same path, sampled anew
        from keytraj.limits import scale_time

        _, data, _ = scale_time(panel.time, panel.data, feas.time_scale)
        slowed.data = data
    else:
        slowed.data = panel.data
    assert_runnable(robots[name], joints, slowed, base, TCP, MM, free)
    if name == "ur5":   # UR branch indicators: the elbow and the wrist keep their side
        assert len(np.unique(np.sign(np.sin(joints.positions[:, 2])))) == 1
        assert len(np.unique(np.sign(np.sin(joints.positions[:, 4])))) == 1


def test_reference_posture_path_is_recovered(robots):
    """A path made by forward kinematics of a smooth joint path is solved back to it."""
    robot = robots["ur10"]
    solver = PoseSolver(robot, np.eye(4))
    t = np.linspace(0, 4, 401)
    q0 = np.array([0.4, -1.2, 1.6, -1.9, -1.4, 0.3])
    theta = q0 + 0.3 * np.sin(np.outer(t, [0.5, 0.7, 0.3, 0.9, 0.4, 0.6]))
    T = np.array([solver.tcp_pose(th) for th in theta])
    rv = Rotation.from_matrix(T[:, :3, :3]).as_euler("xyz")
    path = CartesianPath(t, np.column_stack([T[:, :3, 3], np.unwrap(rv, axis=0)]),
                         ("x", "y", "z", "roll", "pitch", "yaw"), "m", "fk")
    # seeded from the generating posture only, the solver starts on its branch
    import dataclasses

    seeded = dataclasses.replace(robot, reference=theta[0] + 0.05)
    joints, feas = solve(path, seeded, n_seeds=1)
    assert feas.feasible, feas.error_line()
    # six joints: the pose fixes the joints on a branch, so the same joint path comes back
    np.testing.assert_allclose(joints.positions, theta, atol=1e-6)


def test_self_collision_sampling_finds_every_contact(robots):
    """The adaptive check flags exactly the samples a check of every sample flags."""
    robot = robots["ur5"]
    solver = PoseSolver(robot, np.eye(4))
    rng = np.random.default_rng(5)
    free = robot.reference + np.array([0, -1.0, 1.5, -1.0, 1.2, 0])

    def hit(q):
        return pin.computeCollisions(robot.model, robot.data, robot.geometry,
                                     robot.geometry_data, q, True)

    assert not hit(free)
    bad = next(q for q in (rng.uniform(-np.pi, np.pi, 6) for _ in range(5000)) if hit(q))
    s = np.linspace(0, 1, 800)[:, None]
    theta = np.vstack([free + (bad - free) * s, bad + (free - bad) * s])
    flags, pairs = collision_flags(solver, theta)
    truth = np.array([hit(q) for q in theta])
    np.testing.assert_array_equal(flags, truth)
    assert all(" and " in pairs[k] for k in np.flatnonzero(flags))


def test_place_base_finds_a_feasible_base_in_a_region_holding_one(robots, panel):
    """The region holds the known feasible UR5 base of the panel (not at its centre)."""
    from keytraj.robot import place_base

    base, _ = PANEL_BASES["ur5"]
    region = np.array([[base[0] - 120, base[0] + 40], [base[1] - 40, base[1] + 120],
                       [base[2] - 60, base[2] + 20], [base[5] - 0.3, base[5] + 0.5]])
    found = place_base(panel, robots["ur5"], region, tcp=TCP, n_candidates=24)
    assert found.feasibility.feasible, found.feasibility.error_line()
    b = found.base
    assert np.all(b[:3] >= region[:3, 0]) and np.all(b[:3] <= region[:3, 1])
    assert region[3, 0] <= b[5] <= region[3, 1]
    assert_runnable(robots["ur5"], found.joints, panel, b, TCP, MM)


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
    u = np.linalg.svd(J[:, [0, 1, 3, 4, 5]] @ np.eye(5)[:, :5], full_matrices=True)[0][:, -1]
    t = np.linspace(0.0, 4.0, 401)
    s = 0.05 * np.sin(np.pi * t / 4.0) ** 2 - 0.01     # reach 1 cm inside, out 4 cm, back
    P = T0[:3, 3] + np.outer(s, u)
    sign = 1.0
    for trial in (1.0, -1.0):   # outward is the side where the pose is missed
        P = T0[:3, 3] + trial * np.outer(s, u)
        rv = Rotation.from_matrix(T0[:3, :3]).as_euler("xyz")
        path = CartesianPath(t, np.column_stack([P, np.tile(rv, (len(t), 1))]),
                             ("x", "y", "z", "roll", "pitch", "yaw"), "m", "out.csv")
        _, feas = solve(path, robot)
        if not feas.feasible:
            sign = trial
            break
    assert not feas.feasible
    out = [v for v in feas.violations if v.check == "unreachable"]
    assert len(out) == 1, feas.violations
    # s crosses 0 (the boundary) at sin^2 = 0.2
    t1 = 4.0 / np.pi * np.arcsin(np.sqrt(0.2))
    dt = t[1] - t[0]
    assert abs(out[0].start - t1) <= 3 * dt and abs(out[0].end - (4.0 - t1)) <= 3 * dt
    assert abs(out[0].peak_time - 2.0) <= 3 * dt
    assert 20 <= out[0].value <= 40.5, out[0]     # at most the 40 mm it is pushed out
    assert str(out[0]).startswith("unreachable from ") and "mm beyond reach at" in str(out[0])
    del sign
