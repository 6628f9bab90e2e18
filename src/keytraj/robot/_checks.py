"""Feasibility checks of a joint trajectory, each with its time spans and reasons.

Every check turns a per-sample condition into spans of consecutive samples
(:class:`RobotViolation`, "from A s to B s") with the worst value in each:

``unreachable``
    The solver's closest pose misses the target by more than 0.1 mm or 0.1 deg,
    and the same solver without joint limits misses it too: the pose lies outside
    the workspace.
``joint limit``
    The pose is missed, but the solver without joint limits, followed along the
    missed samples from where the path was last met, meets it: the limits of the
    joints it takes past them are what stop the robot (the output never leaves
    the limits, which are constraints).
``joint speed``, ``joint acceleration``
    ``|dtheta_j/dt|`` or ``|d2theta_j/dt2|`` (central finite differences,
    ``np.gradient``, as :mod:`keytraj.limits`) above the joint's limit.
``singularity``
    The smallest singular value of the task Jacobian with its linear rows divided
    by the robot's reach L (dimensionless; median 0.06-0.1 over random postures of
    the built-in arms) below ``min_singular_value``.
``continuity``
    A joint moves more between two samples than its speed limit allows in that
    time (a branch flip, or the solver jumping).
``self-collision``
    Two bodies of the collision model in contact (Pinocchio ``computeCollisions``
    on the description's pairs).  Samples are checked wherever some joint has
    moved 1 deg since the last checked one, and every sample around a contact.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..limits import _runs

__all__ = ["RobotViolation", "POSITION_TOLERANCE", "ROTATION_TOLERANCE",
           "joint_derivatives", "check_path", "singular_values", "limit_margins",
           "collision_flags", "limiting_joints"]

#: A target is met when the TCP is within 0.1 mm and 0.1 deg of it.
POSITION_TOLERANCE = 1e-4
ROTATION_TOLERANCE = np.deg2rad(0.1)
#: Joint motion (rad) between two self-collision checks.
COLLISION_STEP = np.deg2rad(1.0)
#: Slack under which a value counts as equal to its limit (float round-off).
_RTOL = 1e-9

ORDER = ("unreachable", "joint limit", "self-collision", "continuity", "joint speed",
         "joint acceleration", "singularity")


@dataclass(frozen=True)
class RobotViolation:
    """One span of samples where a check fails.

    Attributes
    ----------
    check : str
        One of ``unreachable``, ``joint limit``, ``joint speed``,
        ``joint acceleration``, ``singularity``, ``continuity``, ``self-collision``.
    start, end : float
        Time (s) of the first and last failing sample.
    peak_time : float
        The worst sample (s).
    value, limit : float
        The worst value and its bound, in ``unit``.
    unit : str
    joint : str or None
        The joint (or the pair of bodies) concerned.
    detail : str
        The reason in words, e.g. ``"38 mm beyond reach"``.
    """

    check: str
    start: float
    end: float
    peak_time: float
    value: float
    limit: float
    unit: str
    joint: str | None
    detail: str

    def __str__(self) -> str:
        return (f"{self.check} from {self.start:.2f} s to {self.end:.2f} s "
                f"({self.detail} at {self.peak_time:.2f} s)")

    def to_dict(self) -> dict:
        return {"check": self.check, "start": self.start, "end": self.end,
                "peak_time": self.peak_time, "value": self.value, "limit": self.limit,
                "unit": self.unit, "joint": self.joint, "detail": self.detail,
                "message": str(self)}


def joint_derivatives(time, theta):
    """Joint speeds and accelerations by central finite differences (``np.gradient``).

    Parameters
    ----------
    time : ndarray (N,), N >= 3
    theta : ndarray (N, n)

    Returns
    -------
    velocity, acceleration : ndarray (N, n)
    """
    v = np.gradient(theta, time, axis=0)
    return v, np.gradient(v, time, axis=0)


def singular_values(jacobian, length):
    """Smallest singular value of each task Jacobian, linear rows divided by ``length``.

    Parameters
    ----------
    jacobian : ndarray (N, m, n)
    length : float
        The robot's reach (m).

    Returns
    -------
    ndarray (N,)
    """
    J = np.array(jacobian, dtype=float)
    J[:, :3, :] /= length
    return np.linalg.svd(J, compute_uv=False)[:, -1]


def limit_margins(theta, lower, upper):
    """Distance to the nearer limit as a fraction of each joint's range; inf if unbounded.

    Returns
    -------
    ndarray (N, n)
        0 on a limit, 0.5 at mid-range.
    """
    span = upper - lower
    with np.errstate(invalid="ignore"):
        d = np.minimum(theta - lower, upper - theta) / span
    return np.where(np.isfinite(span), d, np.inf)


def _span_violations(check, time, mask, badness, limit, unit, detail, joint=None,
                     values=None):
    """One violation per run of ``mask``, at the sample of largest ``badness``."""
    values = badness if values is None else values
    out = []
    for i, j in _runs(mask):
        k = i + int(np.argmax(badness[i:j + 1]))
        out.append(RobotViolation(check, float(time[i]), float(time[j]), float(time[k]),
                                  float(values[k]), float(limit), unit, joint,
                                  detail(k)))
    return out


def _body(name):
    return re.sub(r"_\d+$", "", name)


def collision_flags(solver, theta):
    """Per-sample self-collision: (N,) bool flags and the colliding pair's names (or "").

    ``solver`` is a :class:`keytraj.robot._ik.PoseSolver` whose robot has a
    collision model.  Samples are checked where some joint moved
    :data:`COLLISION_STEP` since the last check; around a contact every sample is.
    """
    pin = solver.pin
    robot = solver.robot
    geom, gdata = robot.geometry, robot.geometry_data
    model, data = robot.model, robot.data
    N = theta.shape[0]
    flags = np.zeros(N, dtype=bool)
    pairs = [""] * N
    checked = np.zeros(N, dtype=bool)

    def check(k):
        q = theta[k] if solver.simple else robot.configuration(theta[k])
        hit = pin.computeCollisions(model, data, geom, gdata, q, True)
        checked[k] = True
        if hit:
            flags[k] = True
            for c, res in enumerate(gdata.collisionResults):
                if res.isCollision():
                    p = geom.collisionPairs[c]
                    pairs[k] = (f"{_body(geom.geometryObjects[p.first].name)} and "
                                f"{_body(geom.geometryObjects[p.second].name)}")
                    break
        return hit

    from ._kernels import spaced_samples

    ks = spaced_samples(np.ascontiguousarray(theta, dtype=float), COLLISION_STEP)
    check(0)
    for last, k in zip(ks[:-1], ks[1:]):
        hit_here = check(k)
        if hit_here or flags[last]:
            for i in range(last + 1, k):
                check(i)
    return flags, pairs


def limiting_joints(solver, theta, targets, time, missed):
    """(N, n) bool: for each missed sample, the joints whose limits keep it from being met.

    Every run of missed samples is followed again by the same solver without
    position limits (:meth:`keytraj.robot._ik.PoseSolver.unlimited`), from the
    joint angles of the sample before the run; where that meets the pose, the
    joints it takes outside their limits are the limiting ones.  Where it misses
    too, none (the pose is out of reach).

    Parameters
    ----------
    solver : PoseSolver
    theta : ndarray (N, n)
    targets : ndarray (N, 4, 4)
    time : ndarray (N,)
    missed : ndarray (N,) bool
    """
    out = np.zeros(theta.shape, dtype=bool)
    free = solver.unlimited()
    lo, hi = solver.lo, solver.hi
    for i, j in _runs(missed):
        start = theta[i - 1] if i > 0 else theta[i]
        sol = free.track(start, targets[i:j + 1], time[i:j + 1])
        beyond = (sol.theta < lo) | (sol.theta > hi)
        out[i:j + 1] = beyond & sol.converged[:, None]
    return out


def check_path(time, theta, position_error, rotation_error, sigma, robot, *,
               min_singular_value=0.01, collisions=None, limiting=None) -> list[RobotViolation]:
    """Every violation of a solved path, in the order of :data:`ORDER`, then by time.

    Parameters
    ----------
    time : ndarray (N,)
    theta : ndarray (N, n)
    position_error, rotation_error : ndarray (N,)
        m and rad, from the solver.
    sigma : ndarray (N,)
        :func:`singular_values`.
    robot : RobotModel
    min_singular_value : float
    collisions : (flags, pairs) or None
        From :func:`collision_flags`; None: not checked.
    limiting : ndarray (N, n) bool, optional
        The joints whose limits keep each missed pose from being met
        (:func:`limiting_joints`); default: the joints sitting on a limit.

    Returns
    -------
    list of RobotViolation
    """
    names = robot.joint_names
    lo, hi, vmax, amax = robot.lower, robot.upper, robot.velocity, robot.acceleration
    out = []
    missed = (position_error > POSITION_TOLERANCE) | (rotation_error > ROTATION_TOLERANCE)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    if limiting is None:
        on_limit = ((theta - lo) <= 1e-9 * span) | ((hi - theta) <= 1e-9 * span)
    else:
        on_limit = np.asarray(limiting, dtype=bool)
    limited = missed & on_limit.any(axis=1)
    mm, deg = position_error * 1e3, np.rad2deg(rotation_error)

    def miss(k):
        if position_error[k] > POSITION_TOLERANCE:
            return f"{mm[k]:.0f} mm"
        return f"{deg[k]:.1f} deg"

    out += _span_violations(
        "unreachable", time, missed & ~limited, mm + deg, 0.0, "mm",
        lambda k: (f"{mm[k]:.0f} mm beyond reach" if position_error[k] > POSITION_TOLERANCE
                   else f"{deg[k]:.1f} deg of orientation beyond reach"))
    for i, j in _runs(limited):
        k = i + int(np.argmax(mm[i:j + 1] + deg[i:j + 1]))
        joints = [names[c] for c in np.flatnonzero(on_limit[k])]
        out.append(RobotViolation(
            "joint limit", float(time[i]), float(time[j]), float(time[k]), float(mm[k]), 0.0,
            "mm", ", ".join(joints),
            f"{' and '.join(joints)} on {'its' if len(joints) == 1 else 'their'} limit, "
            f"pose missed by {miss(k)}"))
    if collisions is not None:
        flags, pairs = collisions
        out += _span_violations("self-collision", time, flags, flags.astype(float), 0.0, "",
                                lambda k: f"{pairs[k]} in contact")
    if theta.shape[0] >= 2:
        step = np.abs(np.diff(theta, axis=0))
        allowed = vmax * np.diff(time)[:, None]
        ratio = step / allowed
        bad = ratio > 1.0 + _RTOL
        worst = np.where(bad.any(axis=1), np.argmax(ratio, axis=1), 0)
        for i, j in _runs(bad.any(axis=1)):
            k = i + int(np.argmax(ratio[np.arange(i, j + 1), worst[i:j + 1]]))
            c = int(worst[k])
            out.append(RobotViolation(
                "continuity", float(time[i]), float(time[j + 1]), float(time[k]),
                float(np.rad2deg(step[k, c])), float(np.rad2deg(allowed[k, c])), "deg",
                names[c], f"{names[c]} moves {np.rad2deg(step[k, c]):.3g} deg in one "
                          f"{time[k + 1] - time[k]:.3g} s step, its speed limit allows "
                          f"{np.rad2deg(allowed[k, c]):.3g} deg"))
    if theta.shape[0] >= 3:
        v, a = joint_derivatives(time, theta)
        for what, values, limits, unit in (("joint speed", np.abs(v), vmax, "rad/s"),
                                           ("joint acceleration", np.abs(a), amax, "rad/s^2")):
            if limits is None:
                continue
            for c, name in enumerate(names):
                if not np.isfinite(limits[c]):
                    continue
                vals = values[:, c]
                out += _span_violations(
                    what, time, vals > limits[c] * (1.0 + _RTOL), vals, limits[c], unit,
                    lambda k, c=c, name=name, vals=vals, unit=unit, limits=limits: (
                        f"{name} {vals[k]:.3g} {unit} > {limits[c]:.3g} {unit}"), joint=name)
    low = sigma < min_singular_value
    out += _span_violations("singularity", time, low, -sigma, min_singular_value, "",
                            lambda k: (f"smallest singular value {sigma[k]:.3g} < "
                                       f"{min_singular_value:g}"), values=sigma)
    out.sort(key=lambda v: (ORDER.index(v.check), v.start))
    return out
