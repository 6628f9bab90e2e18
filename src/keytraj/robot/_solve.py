"""``solve``: a Cartesian trajectory to a checked joint trajectory of one robot.

Steps (each documented where it is done):

1. the trajectory's samples become TCP targets in the robot's world frame, in
   metres (:mod:`keytraj.robot._poses`): ``T_world^-1 T_k`` with
   ``T_world = base @ root_placement^-1``;
2. the first sample is solved from several seeds (the description's reference
   posture and a Halton sequence over the joint ranges); the distinct solutions
   are the candidate branches (at most 8, spread out: on a redundant arm every
   seed gives another point of the self-motion);
3. each branch is followed along a subsample of the path (about 150 samples) and
   scored: samples missed, then joint jumps and self-collisions, then the worst
   margin ``min(sigma_min / 0.1, limit distance / 0.1)`` up to 1 (comfortable);
   margins within 0.05 of the best count as equal, and among equals the
   earliest candidate is kept, the reference posture's first, so that a base
   moved by a millimetre does not change the branch for a margin a hair
   larger; the best one is followed along every
   sample (:meth:`keytraj.robot._ik.PoseSolver.track`), and the next ones only
   if it fails where another might not;
4. the checks of :mod:`keytraj.robot._checks`;
5. with ``retime``, where the joint speed, acceleration or continuity checks
   fail, the Cartesian trajectory is slowed uniformly
   (:func:`keytraj.limits.scale_time`, the resampling of ``--retime``) by
   ``max(v / v_max, sqrt(a / a_max))`` over all joints and samples (``v`` the
   larger of the central difference and the step over its time) and solved
   again on the same branch, until it passes (at most 8 rounds, and never more
   than 10 times slower: a path that needs more jumps or runs through a
   singularity, which slowing down does not cure).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import InputError, check_float, check_int
from ._checks import (
    ORDER,
    POSITION_TOLERANCE,
    ROTATION_TOLERANCE,
    check_path,
    collision_flags,
    joint_derivatives,
    limit_margins,
    limiting_joints,
    singular_values,
)
from ._ik import PoseSolver
from ._models import RobotModel, load_robot
from ._poses import UNIT_TO_METRES, pose_matrix, pose_vector, trajectory_poses

__all__ = ["JointTrajectory", "Feasibility", "CartesianPath", "solve", "as_cartesian_path"]

#: Samples the candidate branches are compared on, and how many are compared.
COARSE_SAMPLES = 150
MAX_BRANCHES = 8
#: Margins at which a branch counts as comfortable (singular value, range fraction).
SIGMA_REFERENCE = 0.1
LIMIT_REFERENCE = 0.1
#: Branch margins are compared up to this (1: both comfortable), and as equal when
#: within MARGIN_TIE of each other; then the earlier candidate (the reference
#: posture's first) is kept.
COMFORTABLE = 1.0
MARGIN_TIE = 0.05
#: Retiming rounds, and the largest slow-down retiming may apply.
MAX_RETIME_ROUNDS = 8
MAX_TIME_SCALE = 10.0


@dataclass
class CartesianPath:
    """The input trajectory: time, values, column names, units and where it came from."""

    time: np.ndarray
    data: np.ndarray
    columns: tuple
    units: str
    source: str


@dataclass
class JointTrajectory:
    """Joint angles over time.

    Attributes
    ----------
    time : ndarray (N,)
        Seconds.
    positions : ndarray (N, n)
        Joint angles (rad; m for a prismatic joint), one column per joint.
    names : tuple of str
        The joints, named as in the robot description.
    robot : str
    """

    time: np.ndarray
    positions: np.ndarray
    names: tuple
    robot: str

    def velocities(self) -> np.ndarray:
        """(N, n) by central finite differences."""
        return joint_derivatives(self.time, self.positions)[0]

    def accelerations(self) -> np.ndarray:
        """(N, n) by central finite differences."""
        return joint_derivatives(self.time, self.positions)[1]


@dataclass
class Feasibility:
    """What the robot can and cannot do along the path.

    Attributes
    ----------
    feasible : bool
        No violation.
    violations : list of RobotViolation
        In the order unreachable, joint limit, self-collision, continuity, joint
        speed, joint acceleration, singularity; each by time.
    position_error, rotation_error : ndarray (N,)
        The solver's distance to each target (m, rad).
    sigma_min : ndarray (N,)
        The singularity margin (see :mod:`keytraj.robot._checks`).
    limit_margin : ndarray (N,)
        The smallest distance to a joint limit, as a fraction of that joint's range.
    checks : dict
        For each check, ``"ok"``, ``"violated"`` or ``"not checked: <why>"``.
    time_scale : float
        How much ``retime`` slowed the path (1.0: not at all).
    base, tcp : ndarray (4, 4)
        As given, in the trajectory's units.
    units : str
        The trajectory's units.
    source : str
    robot : str
    min_singular_value : float
    branch : dict
        Seeds tried, distinct first configurations found and the one chosen.
    tool_orientation : str
        Where the TCP orientation came from (``rpy``, ``quat``, ``fixed``, ``default``).
    free_tool_axis : bool
    tool_axis : str
        The TCP's axis that is free with ``free_tool_axis``.
    tcp_path : ndarray (N, 3)
        The TCP positions asked for, in the trajectory's frame and units (retimed
        when ``time_scale > 1``).
    """

    feasible: bool
    violations: list
    position_error: np.ndarray
    rotation_error: np.ndarray
    sigma_min: np.ndarray
    limit_margin: np.ndarray
    checks: dict
    time_scale: float
    base: np.ndarray
    tcp: np.ndarray
    units: str
    source: str
    robot: str
    min_singular_value: float
    branch: dict = field(default_factory=dict)
    tool_orientation: str = "rpy"
    free_tool_axis: bool = False
    tool_axis: str = "z"
    tcp_path: np.ndarray = None

    def error_line(self) -> str:
        """The first violation in one line.

        E.g. ``unreachable from 4.21 s to 4.80 s (38 mm beyond reach at 4.50 s)``;
        :meth:`summary` and :meth:`to_dict` list them all.
        """
        return str(self.violations[0]) if self.violations else "feasible"

    def summary(self) -> str:
        """A few lines for the terminal."""
        lines = [f"{self.robot}: {'feasible' if self.feasible else 'NOT feasible'} "
                 f"({len(self.position_error)} samples)"]
        lines.append(f"  pose error: max {1e3 * float(np.max(self.position_error)):.3g} mm, "
                     f"{float(np.rad2deg(np.max(self.rotation_error))):.3g} deg")
        lines.append(f"  singularity margin: min {float(np.min(self.sigma_min)):.3g} "
                     f"(limit {self.min_singular_value:g}); joint-limit margin: min "
                     f"{100 * float(np.min(self.limit_margin)):.1f} % of a range")
        if self.time_scale > 1.0:
            lines.append(f"  retimed: {self.time_scale:.3g} times slower")
        for name, status in self.checks.items():
            if status != "ok":
                lines.append(f"  {name}: {status}")
        lines += [f"  {v}" for v in self.violations]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready: every violation with its span, and the margins' extremes."""
        return {
            "format": "keytraj.robot.feasibility",
            "robot": self.robot, "source": self.source, "feasible": self.feasible,
            "violations": [v.to_dict() for v in self.violations],
            "checks": dict(self.checks), "units": self.units,
            "base": pose_list(self.base), "tcp": pose_list(self.tcp),
            "tool_orientation": self.tool_orientation, "free_tool_axis": self.free_tool_axis,
            "tool_axis": self.tool_axis,
            "samples": int(len(self.position_error)),
            "max_position_error_mm": 1e3 * float(np.max(self.position_error)),
            "max_rotation_error_deg": float(np.rad2deg(np.max(self.rotation_error))),
            "min_singular_value": float(np.min(self.sigma_min)),
            "singular_value_limit": self.min_singular_value,
            "min_limit_margin": float(np.min(self.limit_margin)),
            "time_scale": self.time_scale, "branch": self.branch,
        }


def pose_list(T):
    """``[x, y, z, roll, pitch, yaw]`` with angles in degrees, for JSON and messages."""
    v = pose_vector(T)
    return [float(x) for x in np.concatenate([v[:3], np.rad2deg(v[3:])])]


# ----------------------------------------------------------------------------- inputs
def as_cartesian_path(trajectory, units=None, source=None) -> CartesianPath:
    """The trajectory as :class:`CartesianPath`; ``units`` says what it is in when it does not.

    Accepts a :class:`keytraj.io.Demonstration` (what the readers return), a fitted
    :class:`keytraj.TrajectoryLearner` (``time_``, ``trajectory_``, ``columns_``), a
    :class:`CartesianPath`, or a tuple ``(time, data, columns)``.
    """
    from ..io._demonstration import check_units

    check_units(units, "units")
    if isinstance(trajectory, CartesianPath):
        time, data, columns = trajectory.time, trajectory.data, trajectory.columns
        own, src = trajectory.units, trajectory.source
    elif hasattr(trajectory, "trajectory_") and hasattr(trajectory, "time_"):
        time, data, columns = trajectory.time_, trajectory.trajectory_, trajectory.columns_
        own, src = None, "model"
    elif hasattr(trajectory, "data") and hasattr(trajectory, "columns"):
        time, data, columns = trajectory.time, trajectory.data, trajectory.columns
        own, src = getattr(trajectory, "units", None), getattr(trajectory, "source", "trajectory")
    elif isinstance(trajectory, (tuple, list)) and len(trajectory) == 3:
        time, data, columns = trajectory
        own, src = None, "trajectory"
    else:
        raise TypeError("trajectory should be a Demonstration, a fitted TrajectoryLearner, a "
                        f"CartesianPath or (time, data, columns), got {type(trajectory).__name__}.")
    src = source or src
    if own is not None and units is not None and own != units:
        raise InputError(f"the trajectory states its units as {own!r}, but units={units!r} "
                         "(--units) was given", path=src)
    unit = own or units
    if unit is None:
        raise InputError("the units of x, y, z are unknown: the file does not state them; "
                         "give them with --units mm or --units m (units= in Python)", path=src)
    time = np.asarray(time, dtype=float)
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or time.shape != (data.shape[0],) or len(columns) != data.shape[1]:
        raise InputError(f"inconsistent shapes: time {time.shape}, data {data.shape}, "
                         f"{len(columns)} columns", path=src)
    if data.shape[0] < 3:
        raise InputError(f"too short for a robot path: {data.shape[0]} samples, need at "
                         "least 3", path=src)
    bad = np.flatnonzero(~np.isfinite(data).all(axis=1) | ~np.isfinite(time))
    if bad.size:
        raise InputError(f"missing values (NaN) at sample {int(bad[0])} (t={time[bad[0]]:g} s); "
                         "a robot path needs every pose", path=src)
    if np.any(np.diff(time) <= 0):
        k = int(np.flatnonzero(np.diff(time) <= 0)[0]) + 1
        raise InputError(f"time should increase strictly, got t={time[k]:g} s after "
                         f"t={time[k - 1]:g} s at sample {k}", path=src)
    return CartesianPath(time, data, tuple(str(c) for c in columns), unit, str(src))


def _scaled(T, scale):
    out = np.array(T, dtype=float)
    out[:3, 3] *= scale
    return out


def targets_in_world(path: CartesianPath, robot: RobotModel, base, *, tool_orientation=None):
    """(N, 4, 4) TCP targets in Pinocchio's world frame (m), and the orientation's origin."""
    scale = UNIT_TO_METRES[path.units]
    positions, rotations, where = trajectory_poses(path.data, path.columns, scale=scale,
                                                   tool_orientation=tool_orientation,
                                                   source=path.source)
    T_world = _scaled(base, scale) @ np.linalg.inv(robot.root_placement)
    inv = np.linalg.inv(T_world)
    T = np.zeros((positions.shape[0], 4, 4))
    T[:, :3, :3] = inv[:3, :3] @ rotations
    T[:, :3, 3] = positions @ inv[:3, :3].T + inv[:3, 3]
    T[:, 3, 3] = 1.0
    return T, where


# ----------------------------------------------------------------------------- branches
def _halton(n, dims, skip=1):
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37][:dims]
    out = np.empty((n, dims))
    for d, b in enumerate(primes):
        for i in range(n):
            k, f, r = i + skip, 1.0, 0.0
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            out[i, d] = r
    return out


def seed_configurations(robot: RobotModel, n_seeds: int) -> np.ndarray:
    """The reference posture, then ``n_seeds - 1`` Halton points over the joint ranges.

    Ranges wider than a turn are sampled over ``[-pi, pi]`` (deterministic).
    """
    lo = np.maximum(robot.lower, -np.pi)
    hi = np.minimum(robot.upper, np.pi)
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    pts = lo + (hi - lo) * _halton(max(n_seeds - 1, 0), robot.n_joints)
    return np.vstack([robot.reference[None, :], pts])


def _canonical(theta, lo, hi):
    """Shift joints with more than a turn of range by 2 pi toward mid-range (same pose)."""
    theta = theta.copy()
    wide = (hi - lo) > 2 * np.pi
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(finite, 0.5 * (lo + hi), 0.0)
    for j in np.flatnonzero(wide | ~finite):
        k = np.round((theta[j] - mid[j]) / (2 * np.pi))
        cand = theta[j] - 2 * np.pi * k
        if lo[j] <= cand <= hi[j]:
            theta[j] = cand
    return theta


def first_configurations(solver: PoseSolver, target, seeds):
    """Distinct solutions of ``target`` from each seed, and the closest miss if none.

    Returns
    -------
    solutions : list of ndarray (n,)
    closest : ndarray (n,)
        The seed result with the smallest position error (used when nothing converges).
    """
    solutions, closest, best = [], None, np.inf
    for s in seeds:
        th, pe, re, ok, _, _ = solver.solve(s, target, max_iter=100)
        if ok:
            th = _canonical(th, solver.lo, solver.hi)
            if all(np.max(np.abs(th - o)) > 1e-3 for o in solutions):
                solutions.append(th)
        score = pe + re * solver.length
        if score < best:
            closest, best = th, score
    return solutions, closest


def _branch_score(solver, sol, time, *, collisions=False, cap=np.inf):
    """(missed samples, jumps, -margin) of a followed branch: smaller is better.

    A jump is a step beyond twice what the speed limit allows; with ``collisions``
    each sample in self-collision counts as a jump too.  The margin is
    ``min(sigma_min / 0.1, limit distance / 0.1)``, at most ``cap``.
    """
    robot = solver.robot
    missed = int(np.sum((sol.position_error > POSITION_TOLERANCE)
                        | (sol.rotation_error > ROTATION_TOLERANCE)))
    jumps = 0
    if len(time) > 1:
        allowed = robot.velocity * np.diff(time)[:, None]
        jumps = int(np.sum(np.abs(np.diff(sol.theta, axis=0)) > 2.0 * allowed))
    if collisions and robot.geometry is not None:
        jumps += int(np.sum(_colliding(solver, sol.theta)))
    sigma = singular_values(sol.jacobian, solver.length)
    lim = limit_margins(sol.theta, robot.lower, robot.upper)
    margin = min(float(sigma.min()) / SIGMA_REFERENCE,
                 float(np.min(lim)) / LIMIT_REFERENCE if np.isfinite(lim).any() else np.inf)
    return missed, jumps, -min(margin, cap)


def _colliding(solver, theta):
    """(N,) self-collision at each of a few samples (no refinement; for screening)."""
    robot = solver.robot
    pin = solver.pin
    out = np.zeros(theta.shape[0], dtype=bool)
    for k in range(theta.shape[0]):
        q = theta[k] if solver.simple else robot.configuration(theta[k])
        out[k] = pin.computeCollisions(robot.model, robot.data, robot.geometry,
                                       robot.geometry_data, q, True)
    return out


def spread_out(configurations, k):
    """At most ``k`` of ``configurations``, each the farthest (max-norm) from those kept.

    The first is kept first; on a redundant arm, where every seed gives another
    point of the self-motion, this keeps the ones far apart.
    """
    if len(configurations) <= k:
        return list(configurations)
    X = np.asarray(configurations)
    keep = [0]
    dist = np.max(np.abs(X - X[0]), axis=1)
    while len(keep) < k:
        i = int(np.argmax(dist))
        keep.append(i)
        dist = np.minimum(dist, np.max(np.abs(X - X[i]), axis=1))
    return [configurations[i] for i in sorted(keep)]


def _preference(scores):
    """Candidate indices, best first, from their :func:`_branch_score` tuples.

    Fewest missed samples and jumps first; among those, margins within
    :data:`MARGIN_TIE` of the best count as equal and the earliest candidate is
    preferred (a margin a hair larger is no reason to change branch).
    """
    order = sorted(range(len(scores)), key=lambda i: scores[i])
    head = scores[order[0]]
    tied = [i for i in range(len(scores))
            if scores[i][:2] == head[:2] and scores[i][2] <= head[2] + MARGIN_TIE]
    first = min(tied)
    return [first] + [i for i in order if i != first]


def follow_best_branch(solver, targets, time, *, n_seeds=16, max_tries=3):
    """Choose the branch and follow it along every sample (steps 2 and 3 of the module).

    Returns
    -------
    solution : PathSolution
    branch : dict
        ``seeds``, ``candidates`` (first configurations found), ``chosen`` (index),
        ``first`` (the chosen first configuration, rad).
    """
    seeds = seed_configurations(solver.robot, n_seeds)
    candidates, closest = first_configurations(solver, targets[0], seeds)
    starts = spread_out(candidates, MAX_BRANCHES) if candidates else [closest]
    N = len(targets)
    stride = max(1, int(np.ceil(N / COARSE_SAMPLES)))
    idx = np.unique(np.r_[np.arange(0, N, stride), N - 1])
    coarse_targets = targets[idx]
    scores = []
    for th in starts:
        sol = solver.track(th, coarse_targets, time[idx])
        scores.append(_branch_score(solver, sol, time[idx], collisions=True,
                                    cap=COMFORTABLE))
    order = _preference(scores)
    full_targets = targets
    best, best_score, chosen = None, None, order[0]
    for i in order[:max_tries]:
        sol = solver.track(starts[i], full_targets, time)
        score = _branch_score(solver, sol, time, cap=COMFORTABLE)
        if best is None or score < best_score:
            best, best_score, chosen = sol, score, i
        if score[0] == 0 and score[1] == 0:
            break
    branch = {"seeds": int(len(seeds)), "candidates": int(len(candidates)),
              "chosen": int(chosen),
              "first": [float(x) for x in starts[chosen]]}
    return best, branch, starts[chosen]


# ----------------------------------------------------------------------------- solve
def _check_pose(value, name, default):
    if value is None:
        return default.copy()
    return pose_matrix(value, name=name)


def solve(trajectory, robot="ur5", *, base=None, tcp=None, units=None, tool_orientation=None,
          free_tool_axis=False, tool_axis="z", retime=False, min_singular_value=0.01,
          n_seeds=16, self_collision=True, urdf=None, tool_frame=None, max_joint_acc=None):
    """Joint trajectory of ``robot`` for a Cartesian ``trajectory``, and its feasibility.

    Parameters
    ----------
    trajectory : Demonstration, TrajectoryLearner, CartesianPath or (time, data, columns)
        Columns ``x, y, z`` and optionally ``roll, pitch, yaw`` (radians, keytraj's
        convention) or ``qw, qx, qy, qz``: the pose of the tool centre point.
    robot : str or RobotModel, default "ur5"
        ``"ur5"``, ``"ur10"``, ``"panda"``, ``"xarm7"`` or a :func:`load_robot` result.
    base : (x, y, z, roll, pitch, yaw) or (4, 4) array, optional
        The robot's root frame (``base_link``, ``panda_link0``) in the trajectory's
        frame; position in the trajectory's units, angles in radians.  Default: the
        trajectory frame itself.
    tcp : (x, y, z, roll, pitch, yaw) or (4, 4) array, optional
        The tool centre point in the tool (flange) frame, same units.  Default: the
        flange.
    units : {"mm", "m"}, optional
        The trajectory's units when it does not state them (a model, a CSV).
    tool_orientation : (roll, pitch, yaw), optional
        One TCP orientation (radians) for every sample instead of the trajectory's;
        default for a position-only trajectory: z pointing down (roll = pi).
    free_tool_axis : bool, default False
        The rotation about the TCP's tool axis is free (a symmetric tool); the
        solver uses it to stay away from the joint limits.  Position and the tool
        axis' direction are still met.
    tool_axis : {"z", "x", "y"}, default "z"
        Which axis of the TCP frame is the tool's axis, for ``free_tool_axis``
        (e.g. ``"y"`` for a recording whose tool frame has its y along the tool).
    retime : bool, default False
        Slow the path down until the joint speed and acceleration limits hold.
    min_singular_value : float, default 0.01
        The singularity margin below which a sample is a violation.
    n_seeds : int, default 16
        Start configurations for the first sample.
    self_collision : bool, default True
        Check self-collision where the description has a collision model.
    urdf, tool_frame, max_joint_acc
        For :func:`load_robot` when ``robot`` is a name.

    Returns
    -------
    joints : JointTrajectory
    feasibility : Feasibility

    Raises
    ------
    InputError
        Unknown units, missing values, or columns without ``x, y, z``.
    ValueError
        A malformed pose, ``tool_orientation`` or ``tool_axis``.
    ImportError
        Without the ``robot`` extra (``pip install 'keytraj[robot]'``).
    """
    path = as_cartesian_path(trajectory, units)
    if not isinstance(robot, RobotModel):
        robot = load_robot(robot, urdf=urdf, tool_frame=tool_frame, max_joint_acc=max_joint_acc)
    base = _check_pose(base, "base", np.eye(4))
    tcp = _check_pose(tcp, "tcp", np.eye(4))
    min_singular_value = check_float(min_singular_value, "min_singular_value", min_value=0.0)
    n_seeds = check_int(n_seeds, "n_seeds", min_value=1)
    if tool_orientation is not None:
        tool_orientation = np.asarray(tool_orientation, dtype=float)
        if tool_orientation.shape != (3,):
            raise ValueError(f"tool_orientation should be (roll, pitch, yaw), got "
                             f"{tool_orientation.tolist()!r}.")
    scale = UNIT_TO_METRES[path.units]
    solver = PoseSolver(robot, _scaled(tcp, scale), free_axis=free_tool_axis,
                        tool_axis=tool_axis)
    targets, where = targets_in_world(path, robot, base, tool_orientation=tool_orientation)
    sol, branch, first = follow_best_branch(solver, targets, path.time, n_seeds=n_seeds)
    task = _Task(solver, base, tcp, tool_orientation, min_singular_value, self_collision,
                 branch, where)
    time, feas = path.time, _feasibility(task, path.time, sol, path, targets, 1.0)
    if retime:
        time, sol, feas = _retime(task, path, feas, sol, first)
    joints = JointTrajectory(time, sol.theta, robot.joint_names, robot.name)
    return joints, feas


@dataclass
class _Task:
    """What :func:`solve` was asked, for the checks and the retiming rounds."""

    solver: PoseSolver
    base: np.ndarray
    tcp: np.ndarray
    tool_orientation: object
    min_singular_value: float
    self_collision: bool
    branch: dict
    where: str


def _feasibility(task, time, sol, path, targets, time_scale):
    solver = task.solver
    robot = solver.robot
    sigma = singular_values(sol.jacobian, solver.length)
    margins = limit_margins(sol.theta, robot.lower, robot.upper)
    margin = np.min(margins, axis=1)
    collisions = None
    checks = {}
    if not task.self_collision:
        checks["self-collision"] = "not checked: switched off"
    elif robot.geometry is None:
        checks["self-collision"] = f"not checked: {robot.collision_note}"
    else:
        collisions = collision_flags(solver, sol.theta)
    missed = ((sol.position_error > POSITION_TOLERANCE)
              | (sol.rotation_error > ROTATION_TOLERANCE))
    limiting = None
    if missed.any():
        limiting = limiting_joints(solver, sol.theta, targets, time, missed)
    violations = check_path(time, sol.theta, sol.position_error, sol.rotation_error, sigma,
                            robot, min_singular_value=task.min_singular_value,
                            collisions=collisions, limiting=limiting)
    if robot.acceleration is None:
        checks["joint acceleration"] = ("not checked: the description has no acceleration "
                                        "limits (give --max-joint-acc)")
    failed = {v.check for v in violations}
    for name in ORDER:
        checks.setdefault(name, "violated" if name in failed else "ok")
    checks = {name: checks[name] for name in ORDER}
    return Feasibility(
        feasible=not violations, violations=violations, position_error=sol.position_error,
        rotation_error=sol.rotation_error, sigma_min=sigma, limit_margin=margin,
        checks=checks, time_scale=time_scale, base=task.base, tcp=task.tcp, units=path.units,
        source=path.source, robot=robot.name, min_singular_value=task.min_singular_value,
        branch=task.branch, tool_orientation=task.where, free_tool_axis=solver.free_axis,
        tool_axis=solver.tool_axis,
        tcp_path=path.data[:, [list(path.columns).index(c) for c in "xyz"]].copy())


def joint_rate_ratio(time, theta, robot) -> float:
    """``max(v / v_max, sqrt(a / a_max))`` over every joint and sample.

    ``v`` is both the central difference of :func:`joint_derivatives` and the step
    between two samples over their time (the continuity check).  Slowing the path
    down uniformly by this factor brings a fixed joint path just within its limits.
    """
    v, a = joint_derivatives(time, theta)
    step = np.abs(np.diff(theta, axis=0)) / np.diff(time)[:, None]
    s = max(float(np.max(np.abs(v) / robot.velocity)),
            float(np.max(step / robot.velocity)))
    if robot.acceleration is not None:
        s = max(s, float(np.sqrt(np.max(np.abs(a) / robot.acceleration))))
    return s


def _retime(task, path, feas, sol, first):
    """Step 5 of the module notes: the smallest uniform slow-down that passes.

    The slow-down is bracketed: ``low`` fails the rate checks, ``high`` passes.  Each
    round tries ``scale * ratio * 1.005`` (:func:`joint_rate_ratio` of the last
    solution, with 0.5 % headroom), or the middle of the bracket when that falls
    outside it (the joint path of a redundant arm, or of a path too fast for the
    null-space motion, changes with the timing), and stops once the bracket is
    within 2 % or a passing solution uses 98 % of a limit.
    """
    from ..limits import scale_time

    robot = task.solver.robot
    rate_checks = {"joint speed", "joint acceleration", "continuity"}

    def passes(f):
        return not any(v.check in rate_checks for v in f.violations)

    if passes(feas):
        return path.time, sol, feas
    low, high, best = 1.0, None, None
    time, total = path.time, 1.0
    for _ in range(MAX_RETIME_ROUNDS):
        guess = total * joint_rate_ratio(time, sol.theta, robot) * 1.005
        top = MAX_TIME_SCALE if high is None else high
        if not low < guess < top:
            guess = np.sqrt(low * top)
        new_time, new_data, total = scale_time(path.time, path.data, guess)
        slowed = CartesianPath(new_time, new_data, path.columns, path.units, path.source)
        targets, _ = targets_in_world(slowed, robot, task.base,
                                      tool_orientation=task.tool_orientation)
        sol = task.solver.track(first, targets, new_time)
        time = new_time
        feas = _feasibility(task, time, sol, slowed, targets, total)
        if passes(feas):
            high, best = total, (time, sol, feas)
            if joint_rate_ratio(time, sol.theta, robot) >= 0.98:
                break
        else:
            low = total
        if high is not None and high / low < 1.02:
            break
        if high is None and total >= MAX_TIME_SCALE:
            break       # a jump or a singularity: slowing down is not the remedy
    return best if best is not None else (time, sol, feas)
