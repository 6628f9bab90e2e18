"""Time ``keytraj.robot.solve`` on 6,000 samples, per robot, and the IK alternatives.

Prints one table (numbers for benchmarks/README.md):

* ``solve``: the whole call (targets, 16 seeds, branch choice, full track, every
  check including self-collision) on a 6,000-sample trajectory built from the
  robot's own forward kinematics of a smooth joint path (so every pose is
  reachable and the answer is known), after one warm-up (numba's cached kernels
  loaded): best of ``--repeat`` runs in wall-clock time (``solve s``) and in the
  process's CPU time (``cpu s``, what the solve costs when the machine is shared:
  the runs of the four robots are interleaved, and the load average is printed
  before and after);
* ``track``: the sequential solve alone (``PoseSolver.track``), CPU s and us per
  sample;
* ``FK err``: the largest position (mm) and rotation (deg) error of the result,
  by forward kinematics of a Pinocchio model read afresh from the URDF;
* ``numpy step``: the track (wall s) with the pose error from Pinocchio's
  ``SE3`` operations and the damped step in NumPy (``reference_step``), to show
  why they are numba kernels;
* ``pink``/``qp``: one Newton step through pink or a qpsolvers QP, if installed
  (us per step), against one step of the kernel;
* ``seeds``: the first sample solved from 64 seeds with the exact Jacobian
  (``Jlog6 J``, Pinocchio's ``log6``, the step in NumPy) and with the solver's
  (``J`` alone, the error in the kernel): seeds converged and mean iterations,
  the free-axis task too.

Run: ``python benchmarks/bench_robot.py [--repeat 5]``.
"""
from __future__ import annotations

import argparse
import os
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
    """PoseSolver.track with the error and step in NumPy and Pinocchio, for comparison."""
    import pinocchio as pin

    from keytraj.robot import _ik
    from keytraj.robot._kernels import reference_step

    def slow(M, T, jac, w, m, free, theta, lo, hi, tp, tr, out, A):
        iMd = pin.SE3(M).actInv(pin.SE3(T))
        err = pin.log6(iMd).vector
        th, A_, p, r, c, ok = reference_step(jac, err, iMd.translation, iMd.rotation, w,
                                             m, free, theta, lo, hi, tp, tr)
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
        solver._iterate(theta, target.homogeneous, nxt, A)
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


def exact_newton(solver, theta, target, max_iter=100):
    """The solver's Newton loop with the exact Jacobian Jlog6(T^-1 M) J (for comparison)."""
    import pinocchio as pin

    from keytraj.robot._kernels import reference_step

    T = pin.SE3(solver.task_targets(target[None])[0])
    theta = np.clip(theta, solver.lo, solver.hi)
    best, stall = np.inf, 0
    for it in range(max_iter + 1):
        q = solver.q(theta)
        pin.forwardKinematics(solver.model, solver.data, q)
        M = pin.updateFramePlacement(solver.model, solver.data, solver.fid)
        J = pin.computeFrameJacobian(solver.model, solver.data, q, solver.fid, pin.LOCAL)
        iMd = M.actInv(T)
        err = pin.log6(iMd).vector
        if solver.free_axis:     # the swing, as the kernel: the error rotation about z dropped
            from keytraj.robot._kernels import se3_error

            e, tr, rot = np.empty(6), np.empty(3), np.empty((3, 3))
            se3_error(M.homogeneous, T.homogeneous, True, e, tr, rot)
            err = e
            iMd = pin.SE3(pin.exp3(e[3:]), iMd.translation)
        A = pin.Jlog6(iMd.inverse()) @ J
        nxt, _, p, r, cost, ok = reference_step(A, err, iMd.translation, iMd.rotation,
                                                solver.w, solver.m, solver.free_axis, theta,
                                                solver.lo, solver.hi, solver.tol_p,
                                                solver.tol_r)
        if ok:
            return True, it
        if cost < best * (1 - 1e-9):
            best, stall = cost, 0
        else:
            stall += 1
            if stall >= 4:
                return False, it
        theta = nxt
    return False, max_iter


def seed_convergence(robot, target):
    """(converged, mean iterations) from 64 seeds: exact Jacobian, then the solver's."""
    from keytraj.robot._ik import PoseSolver
    from keytraj.robot._solve import seed_configurations

    rows = {}
    for free in (False, True):
        solver = PoseSolver(robot, np.eye(4), free_axis=free)
        seeds = seed_configurations(robot, 64)
        exact = [exact_newton(solver, s, target) for s in seeds]
        ours = [solver.solve(s, target, max_iter=100) for s in seeds]
        rows["free axis" if free else "full pose"] = (
            sum(ok for ok, _ in exact), np.mean([it for _, it in exact]),
            sum(r[3] for r in ours), np.mean([r[5] for r in ours]))
    return rows


def load():
    import os

    return " ".join(f"{v:.1f}" for v in os.getloadavg())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--samples", type=int, default=6000)
    args = ap.parse_args()
    import pinocchio as pin

    from keytraj.robot import load_robot, solve
    from keytraj.robot._ik import PoseSolver
    from keytraj.robot._solve import targets_in_world

    names = ("ur5", "ur10", "panda", "xarm7")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, Pinocchio {pin.__version__}, {args.samples} samples "
          f"at 100 Hz; load average (1, 5, 15 min) before: {load()}")
    cases = {}
    for name in names:
        robot = load_robot(name)
        solver = PoseSolver(robot, np.eye(4))
        t, theta = joint_path(robot, args.samples)
        path = cartesian(solver, theta, t)
        solve(path, robot)                       # warm-up: numba kernels from the cache
        cases[name] = (robot, solver, t, path)
    wall = {n: np.inf for n in names}
    cpu = {n: np.inf for n in names}
    result = {}
    for _ in range(args.repeat):                 # interleaved: each round runs every robot
        for name in names:
            robot, solver, t, path = cases[name]
            t0, c0 = time.perf_counter(), time.process_time()
            result[name] = solve(path, robot)
            wall[name] = min(wall[name], time.perf_counter() - t0)
            cpu[name] = min(cpu[name], time.process_time() - c0)
    head = (f"{'robot':6} {'solve s':>8} {'cpu s':>7} {'track s':>8} {'us/sample':>9} "
            f"{'iters':>6} {'FK err mm':>10} {'FK err deg':>10} {'numpy step s':>12}")
    print(head)
    extra = {}
    for name in names:
        robot, solver, t, path = cases[name]
        joints, feas = result[name]
        targets, _ = targets_in_world(path, robot, np.eye(4))
        c0 = time.process_time()
        sol = solver.track(joints.positions[0], targets, t)
        track = time.process_time() - c0
        slow = numpy_track(solver, joints.positions[0], targets, t)
        pe, re = fk_error(robot, joints.positions, path)
        print(f"{name:6} {wall[name]:8.3f} {cpu[name]:7.3f} {track:8.3f} "
              f"{1e6 * track / args.samples:9.1f} {sol.iterations.mean():6.2f} {pe:10.2e} "
              f"{re:10.2e} {slow:12.3f}"
              + ("" if feas.feasible else f"  ({feas.error_line()})"))
        se3 = pin.SE3(targets[101])
        extra[name] = qp_step_us(solver, joints.positions[100], se3)
        nxt, A = np.empty(solver.n), np.empty((solver.m, solver.n))
        k = 2000
        c0 = time.process_time()
        for _ in range(k):
            solver._iterate(joints.positions[100], targets[101], nxt, A)
        extra[name]["kernel step (ours)"] = (time.process_time() - c0) / k * 1e6
    print(f"# load average after: {load()}")
    print()
    print("us of CPU per Newton step (FK + Jacobian + step)")
    for name, row in extra.items():
        print(f"{name:6} " + ", ".join(f"{k}: {v:.1f}" for k, v in row.items()))
    print()
    print("first sample from 64 seeds: converged (mean iterations), exact Jlog6 J vs ours")
    for name in names:
        robot, solver, t, path = cases[name]
        targets, _ = targets_in_world(path, robot, np.eye(4))
        for task, (ce, ie, co, io) in seed_convergence(robot, targets[0]).items():
            print(f"{name:6} {task:9}: exact {ce:2d} ({ie:.1f}), ours {co:2d} ({io:.1f})")


if __name__ == "__main__":
    main()
