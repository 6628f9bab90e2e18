"""Time ``keytraj.robot.solve`` on 6,000 samples, per robot, and the IK alternatives.

Prints one table (numbers for benchmarks/README.md):

* ``solve``: the whole call (targets, 16 seeds, branch choice, full track, every
  check including self-collision) on a 6,000-sample trajectory built from the
  robot's own forward kinematics of a smooth joint path (so every pose is
  reachable and the answer is known); best of ``--repeat`` runs, after one warm-up
  (numba's cached kernels loaded);
* ``track``: the sequential solve alone (``PoseSolver.track``), and us per sample;
* ``FK err``: the largest position (mm) and rotation (deg) error of the result,
  by forward kinematics of a Pinocchio model read afresh from the URDF;
* ``numpy step``: the track with the damped step done in NumPy
  (``reference_step``), to show why the step is a numba kernel;
* ``pink``/``qp``: one Newton step through pink or a qpsolvers QP, if installed
  (us per step), against one step of the kernel.

Run: ``python benchmarks/bench_robot.py [--repeat 3]``.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np


#: Postures away from singularities that the benchmark paths swing around (rad).
CENTRES = {"ur5": (0.3, -1.2, 1.6, -1.9, -1.5, 0.3), "ur10": (0.3, -1.2, 1.6, -1.9, -1.5, 0.3),
           "panda": (0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8),
           "xarm7": (0.0, 0.3, 0.0, 1.2, 0.0, 0.9, 0.0)}


def joint_path(robot, n):
    t = np.arange(n) / 100.0
    freq = np.linspace(0.05, 0.12, robot.n_joints)
    return t, np.asarray(CENTRES[robot.name]) + 0.25 * np.sin(2 * np.pi * np.outer(t, freq))


def cartesian(solver, theta, t):
    from scipy.spatial.transform import Rotation

    from keytraj.robot import CartesianPath

    T = np.array([solver.tcp_pose(th) for th in theta])
    rpy = np.unwrap(Rotation.from_matrix(T[:, :3, :3]).as_euler("xyz"), axis=0)
    return CartesianPath(t, np.column_stack([T[:, :3, 3], rpy]),
                         ("x", "y", "z", "roll", "pitch", "yaw"), "m", "bench")


def fk_error(robot, theta, path):
    import pinocchio as pin
    from scipy.spatial.transform import Rotation

    model = pin.buildModelFromUrdf(robot.source)
    extra = [n for n in model.names[1:] if n not in robot.joint_names]
    if extra:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in extra],
                                      pin.neutral(model))
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    R = Rotation.from_euler("xyz", path.data[:, 3:]).as_matrix()
    pe = re = 0.0
    for th, p, r in zip(theta, path.data[:, :3], R):
        pin.framesForwardKinematics(model, data, th)
        M = data.oMf[fid]
        pe = max(pe, float(np.linalg.norm(M.translation - p)))
        re = max(re, float(Rotation.from_matrix(M.rotation.T @ r).magnitude()))
    return 1e3 * pe, np.rad2deg(re)


def numpy_track(solver, theta0, targets, t):
    """PoseSolver.track with the step in NumPy (reference_step), for comparison."""
    from keytraj.robot import _ik
    from keytraj.robot._kernels import reference_step

    def slow(jlog, jac, err, trans, rot, w, m, free, theta, lo, hi, tp, tr, out, A):
        th, A_, p, r, c, ok = reference_step(jlog, jac, err, trans, rot, w, m, free, theta,
                                             lo, hi, tp, tr)
        out[:] = th
        A[:] = A_
        return p, r, c, ok

    old = _ik.lm_iteration
    _ik.lm_iteration = slow
    try:
        t0 = time.perf_counter()
        solver.track(theta0, targets, t)
        return time.perf_counter() - t0
    finally:
        _ik.lm_iteration = old


def qp_step_us(solver, theta, target):
    """us per Newton step through pink and through a qpsolvers QP (None if missing)."""
    out = {}
    try:
        import qpsolvers

        pin = solver.pin
        nxt, A = np.empty(solver.n), np.empty((solver.m, solver.n))
        solver._iterate(theta, target, nxt, A)
        q = solver.model
        err = pin.log6(solver.data.oMf[solver.fid].actInv(target)).vector
        solvers = [s for s in ("daqp", "quadprog", "proxqp") if s in qpsolvers.available_solvers]
        if solvers:
            k = 300
            t0 = time.perf_counter()
            for _ in range(k):
                P = A.T @ A + 1e-6 * np.eye(solver.n)
                qp = -A.T @ err
                qpsolvers.solve_qp(P, qp, lb=solver.lo - theta, ub=solver.hi - theta,
                                   solver=solvers[0])
            out[f"qp ({solvers[0]})"] = (time.perf_counter() - t0) / k * 1e6
        del q
    except ImportError:
        pass
    try:
        import pink
        from pink.tasks import FrameTask

        config = pink.Configuration(solver.model, solver.data, theta)
        task = FrameTask("keytraj_tcp", position_cost=1.0, orientation_cost=1.0)
        task.set_target(target)
        import qpsolvers

        name = [s for s in ("daqp", "quadprog", "proxqp") if s in qpsolvers.available_solvers]
        if name:
            k = 100
            t0 = time.perf_counter()
            for _ in range(k):
                pink.solve_ik(config, [task], 0.01, solver=name[0])
            out[f"pink ({name[0]})"] = (time.perf_counter() - t0) / k * 1e6
    except ImportError:
        pass
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=6000)
    args = ap.parse_args()
    import pinocchio as pin

    from keytraj.robot import load_robot, solve
    from keytraj.robot._ik import PoseSolver
    from keytraj.robot._solve import targets_in_world

    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}"
          f", Pinocchio {pin.__version__}, {args.samples} samples at 100 Hz")
    head = (f"{'robot':6} {'solve s':>8} {'track s':>8} {'us/sample':>9} {'iters':>6} "
            f"{'FK err mm':>10} {'FK err deg':>10} {'numpy step s':>12}")
    print(head)
    extra = {}
    for name in ("ur5", "ur10", "panda", "xarm7"):
        robot = load_robot(name)
        solver = PoseSolver(robot, np.eye(4))
        t, theta = joint_path(robot, args.samples)
        path = cartesian(solver, theta, t)
        solve(path, robot)                       # warm-up: numba kernels from the cache
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            joints, feas = solve(path, robot)
            best = min(best, time.perf_counter() - t0)
        targets, _ = targets_in_world(path, robot, np.eye(4))
        se3 = [pin.SE3(T) for T in targets]
        t0 = time.perf_counter()
        sol = solver.track(joints.positions[0], se3, t)
        track = time.perf_counter() - t0
        slow = numpy_track(solver, joints.positions[0], se3, t)
        pe, re = fk_error(robot, joints.positions, path)
        print(f"{name:6} {best:8.3f} {track:8.3f} {1e6 * track / args.samples:9.1f} "
              f"{sol.iterations.mean():6.2f} {pe:10.2e} {re:10.2e} {slow:12.3f}"
              + ("" if feas.feasible else f"  ({feas.error_line()})"))
        extra[name] = qp_step_us(solver, joints.positions[100], se3[101])
        nxt, A = np.empty(solver.n), np.empty((solver.m, solver.n))
        k = 2000
        t0 = time.perf_counter()
        for _ in range(k):
            solver._iterate(joints.positions[100], se3[101], nxt, A)
        extra[name]["kernel step (ours)"] = (time.perf_counter() - t0) / k * 1e6
    print()
    print("us per Newton step (FK + Jacobian + step)")
    for name, row in extra.items():
        print(f"{name:6} " + ", ".join(f"{k}: {v:.1f}" for k, v in row.items()))


if __name__ == "__main__":
    main()
