"""keytraj.robot.solve on real descriptions: every pose met, limits kept, one branch.

Every check recomputes what it needs without the solver (``oracle.py``).  The
tasks: ``keytraj demo``'s painting panel (mm) and the real contour recordings
(m, quaternions), each on every robot at a base where it is reachable.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj.robot import CartesianPath, place_base, solve
from keytraj.robot._checks import collision_flags
from keytraj.robot._ik import PoseSolver

from .oracle import assert_runnable, distance_to_polyline, pose, targets, tcp_poses
from .robot_cases import CONTOUR_BASES, CONTOUR_TCP, PANEL_BASES, PANEL_TCP, ROBOTS

pin = pytest.importorskip("pinocchio")

MM = 1e-3


def columns(path):
    return path.data, path.columns


# --------------------------------------------------------------------- the tasks
@pytest.mark.parametrize("name", ROBOTS)
def test_demo_panel_is_solved_exactly_within_limits_on_one_branch(robots, demo_panel, name):
    joints, feas = solve(demo_panel, robots[name], base=PANEL_BASES[name], tcp=PANEL_TCP)
    assert feas.feasible, feas.error_line()
    assert joints.names == robots[name].joint_names
    np.testing.assert_array_equal(joints.time, demo_panel.time)
    assert_runnable(robots[name], joints, columns(demo_panel), PANEL_BASES[name], PANEL_TCP,
                    MM)


@pytest.mark.parametrize("name", ROBOTS)
def test_a_base_a_few_mm_and_a_degree_away_gives_nearly_the_same_joints(robots, demo_panel,
                                                                         name):
    """A cell places a base to a millimetre, not to 0.01 mm: 5 mm and 1 degree away the
    path stays feasible on the same branch, and the joints move by no more than the
    conditioning allows: |d theta| <= |d pose| / sigma_min, with the pose change
    (scaled as the margin is: position over the reach L) at most |dp| / L + 2 |dyaw|
    (the yaw turns the path by up to its own angle at the reach)."""
    robot = robots[name]
    b0 = np.array(PANEL_BASES[name])
    j0, f0 = solve(demo_panel, robot, base=b0, tcp=PANEL_TCP)
    rng = np.random.default_rng(7)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    L = robot.reach + 0.1
    for sign in (1.0, -1.0):
        db = sign * np.r_[5.0 * u, 0.0, 0.0, np.deg2rad(1.0)]
        joints, feas = solve(demo_panel, robot, base=b0 + db, tcp=PANEL_TCP)
        assert feas.feasible, (sign, feas.error_line())
        assert_runnable(robot, joints, columns(demo_panel), b0 + db, PANEL_TCP, MM)
        sigma = min(f0.sigma_min.min(), feas.sigma_min.min())
        bound = (5.0 * MM / L + 2 * np.deg2rad(1.0)) / sigma
        moved = np.max(np.linalg.norm(joints.positions - j0.positions, axis=1))
        assert moved <= bound, (np.rad2deg(moved), np.rad2deg(bound))


@pytest.mark.parametrize("name", ROBOTS)
def test_real_contour_is_solved_on_every_robot(robots, contour_all, contour_c, name):
    """The contour recordings learned with quaternions: letter c's full pose, and all
    eight with the rotation about the tool's own axis (y) free, as their four ways of
    holding the tool say it is."""
    robot, base = robots[name], CONTOUR_BASES[name]
    joints, feas = solve(contour_c, robot, base=base, tcp=CONTOUR_TCP)
    assert feas.feasible, feas.error_line()
    assert feas.tool_orientation == "quat"
    assert_runnable(robot, joints, columns(contour_c), base, CONTOUR_TCP, 1.0)
    joints, feas = solve(contour_all, robot, base=base, tcp=CONTOUR_TCP, free_tool_axis=True,
                         tool_axis="y")
    assert feas.feasible, feas.error_line()
    assert_runnable(robot, joints, columns(contour_all), base, CONTOUR_TCP, 1.0,
                    free_axis="y")


@pytest.mark.parametrize("name", ROBOTS)
def test_place_base_finds_a_feasible_base_in_a_region_holding_one(robots, fast_panel, name):
    """The region holds the known feasible base (off its centre, which is not tried
    first then): the base found lies in the region and runs the whole panel."""
    robot = robots[name]
    b = np.array(PANEL_BASES[name])
    region = np.array([[b[0] - 90, b[0] + 30], [b[1] - 30, b[1] + 90],
                       [b[2] - 60, b[2] + 20], [b[5] - 0.15, b[5] + 0.35]])
    found = place_base(fast_panel, robot, region, tcp=PANEL_TCP, n_candidates=16, n_refine=2)
    assert found.feasibility.feasible, found.feasibility.error_line()
    f = found.base
    assert np.all(f[:3] >= region[:3, 0]) and np.all(f[:3] <= region[:3, 1])
    assert region[3, 0] <= f[5] <= region[3, 1] and f[3] == f[4] == 0.0
    assert found.candidates == 16 and found.refined == 2
    assert_runnable(robot, found.joints, columns(fast_panel), f, PANEL_TCP, MM)


# --------------------------------------------------------------------- options
def test_retime_slows_a_too_fast_path_until_the_joint_limits_hold(robots, demo_panel,
                                                                   panel_model):
    """The panel made 8 times faster breaks the Panda's joint speed and acceleration
    limits (Franka's published ones); retimed, the same path is run just within them
    (about as slow as the original: resampled at the fast path's 1.25 ms, the finite
    differences resolve the corners' acceleration peaks a little higher)."""
    robot = robots["panda"]
    fast = CartesianPath(demo_panel.time / 8.0, demo_panel.data, demo_panel.columns, "mm",
                         "fast")
    _, plain = solve(fast, robot, base=PANEL_BASES["panda"], tcp=PANEL_TCP)
    assert not plain.feasible
    assert {"joint speed", "continuity"} <= {v.check for v in plain.violations}
    joints, feas = solve(fast, robot, base=PANEL_BASES["panda"], tcp=PANEL_TCP, retime=True)
    assert feas.feasible, feas.error_line()
    assert feas.time_scale > 1.0
    duration = joints.time[-1] - joints.time[0]
    assert duration == pytest.approx(feas.time_scale * (fast.time[-1] - fast.time[0]),
                                     rel=1e-3)
    # within the limits, and binding: no slower than needed (the joints, by finite
    # differences, reach at least 90 % of a speed or acceleration limit)
    v = np.gradient(joints.positions, joints.time, axis=0)
    a = np.gradient(v, joints.time, axis=0)
    ratio = max(np.max(np.abs(v) / robot.velocity),
                np.sqrt(np.max(np.abs(a) / np.array([15, 7.5, 10, 12.5, 15, 20, 20]))))
    assert 0.9 <= ratio <= 1.0 + 1e-9
    # the same path: every TCP position lies on the original path, in order
    T = pose(PANEL_BASES["panda"], MM) @ tcp_poses(robot, joints.positions,
                                                   pose(PANEL_TCP, MM))
    world = T[:, :3, 3]
    samples = demo_panel.data[:, :3] * MM
    # a stop of the learned path repeats one sample: the polyline's vertices are the
    # distinct samples (a hold is one vertex, its edges the stop's two ends)
    distinct = np.flatnonzero(np.r_[True, np.any(np.diff(samples, axis=0) != 0, axis=1)])
    original = samples[distinct]
    dist, where = distance_to_polyline(world, original)
    # the retimed path is a cubic spline through the original samples: it departs from
    # their polyline by at most the sagitta of a chord, chord * turning angle / 8
    chord = np.diff(original, axis=0)
    length = np.linalg.norm(chord, axis=1)
    turn = np.arccos(np.clip(np.sum(chord[1:] * chord[:-1], axis=1)
                             / np.maximum(length[1:] * length[:-1], 1e-300), -1, 1))
    # where the learned path leaves or meets one of its stops it is C1, not C2 (its
    # acceleration steps from 0), and the sagitta bound of a smooth curve does not hold
    # for the chords there; those are held to the Taylor bound of a curve whose
    # acceleration is at most A, A dt^2 / 2 (A and dt of the original path)
    t0 = demo_panel.time
    edges = np.searchsorted(distinct, [np.searchsorted(t0, e) for r in panel_model.rests_
                                       for e in (r.time, r.end)]).astype(int)
    near = (np.abs(where[:, None] - edges[None, :]) <= 2).any(axis=1)
    assert dist[~near].max() <= 1e-6 + np.max(length[1:] * turn) / 8, dist[~near].max()
    if near.any():
        acc = np.gradient(np.gradient(samples, t0, axis=0), t0, axis=0)
        A, dt = np.linalg.norm(acc, axis=1).max(), float(np.median(np.diff(t0)))
        assert dist[near].max() <= 1e-6 + A * dt ** 2 / 2, dist[near].max()
    assert np.all(np.diff(where) >= -1)        # it never goes back along the path
    assert where[0] == 0 and where[-1] == len(original) - 2


def test_quaternion_columns_give_the_joints_of_the_same_rotations_in_rpy(robots,
                                                                          demo_panel):
    """The panel with its orientation as quaternions (w first, with q and -q mixed:
    they are one rotation) is solved to the same joints as with roll, pitch, yaw."""
    robot = robots["ur5"]
    rpy = demo_panel.data[:, 3:6]
    q = Rotation.from_euler("xyz", rpy).as_quat()[:, [3, 0, 1, 2]]
    q[::3] *= -1.0
    quat = CartesianPath(demo_panel.time, np.column_stack([demo_panel.data[:, :3], q]),
                         ("x", "y", "z", "qw", "qx", "qy", "qz"), "mm", "quat")
    j_rpy, _ = solve(demo_panel, robot, base=PANEL_BASES["ur5"], tcp=PANEL_TCP)
    j_quat, f_quat = solve(quat, robot, base=PANEL_BASES["ur5"], tcp=PANEL_TCP)
    assert f_quat.feasible and f_quat.tool_orientation == "quat"
    np.testing.assert_allclose(j_quat.positions, j_rpy.positions, atol=1e-9)
    assert_runnable(robot, j_quat, columns(quat), PANEL_BASES["ur5"], PANEL_TCP, MM)


@pytest.mark.parametrize("name,turns", [("panda", 1.5), ("ur5", 2.5)])
def test_free_tool_axis_leaves_the_rotation_about_it_free(robots, demo_panel, name, turns):
    """The panel with the tool spun about its own axis by more turns than the wrist's
    range: with the orientation fixed the robot runs out of joint range (infeasible,
    a joint on its limit); with the axis free the spin makes no difference at all,
    position and axis are still met, and the joints stay clear of their limits."""
    robot = robots[name]
    base = PANEL_BASES[name]
    s = (demo_panel.time - demo_panel.time[0]) / np.ptp(demo_panel.time)
    spin = Rotation.from_rotvec(np.outer(2 * np.pi * turns * s, [0.0, 0.0, 1.0]))
    R = Rotation.from_euler("xyz", demo_panel.data[:, 3:6]) * spin   # about the TCP's z
    spun = CartesianPath(demo_panel.time, np.column_stack([
        demo_panel.data[:, :3], np.unwrap(R.as_euler("xyz"), axis=0)]), demo_panel.columns,
        "mm", "spun")
    _, fixed = solve(spun, robot, base=base, tcp=PANEL_TCP)
    assert not fixed.feasible and fixed.limit_margin.min() <= 1e-6
    j_spun, f_spun = solve(spun, robot, base=base, tcp=PANEL_TCP, free_tool_axis=True)
    j_plain, _ = solve(demo_panel, robot, base=base, tcp=PANEL_TCP, free_tool_axis=True)
    assert f_spun.feasible, f_spun.error_line()
    np.testing.assert_allclose(j_spun.positions, j_plain.positions, atol=1e-8)
    assert_runnable(robot, j_spun, columns(spun), base, PANEL_TCP, MM, free_axis="z")
    assert f_spun.limit_margin.min() >= 0.05
    # really free: the tool ends up turned about its axis far from the spun target
    T = tcp_poses(robot, j_spun.positions, pose(PANEL_TCP, MM))
    want = targets(columns(spun), np.asarray(base), MM)
    twist = Rotation.from_matrix(np.swapaxes(T[:, :3, :3], 1, 2) @ want[:, :3, :3])
    assert np.rad2deg(twist.magnitude()).max() > 90.0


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
