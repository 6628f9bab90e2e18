"""Where to put the robot: a base pose in a box and yaw range from which the path is feasible.

Search (deterministic):

1. candidates: the centre of the region and a Halton sequence over it
   (``n_candidates`` in all), with the roll and pitch of the given base;
2. a necessary condition prunes most of them at once: every TCP position must lie
   within the robot's reach (plus the TCP offset) of the first joint's origin;
3. the others are screened on about 40 samples of the path (first configuration
   from 8 seeds, then the branch followed along the subsample) and ranked by
   (samples missed, joint jumps, worst margin);
4. the best ``n_refine`` are solved in full (:func:`keytraj.robot.solve`, every
   check); the feasible one with the largest worst-case margin
   ``min(sigma_min / 0.1, limit distance / 0.1)`` over the path wins (the
   smallest singular value and the distance to the nearest joint limit as a
   fraction of its range, each over its comfortable value 0.1).  If none is
   feasible the best-ranked is returned with its violations.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_int
from ._ik import PoseSolver
from ._models import RobotModel, load_robot
from ._poses import UNIT_TO_METRES, pose_matrix, pose_vector
from ._solve import (
    LIMIT_REFERENCE,
    SIGMA_REFERENCE,
    _branch_score,
    _halton,
    _scaled,
    as_cartesian_path,
    first_configurations,
    seed_configurations,
    solve,
    targets_in_world,
)

__all__ = ["Placement", "place_base"]

#: Path samples a candidate base is screened on.
SCREEN_SAMPLES = 40
SCREEN_SEEDS = 8


@dataclass
class Placement:
    """The base pose found, and its solution.

    Attributes
    ----------
    base : ndarray (6,)
        ``(x, y, z, roll, pitch, yaw)`` of the root frame in the trajectory's frame
        (trajectory units, radians).
    joints : JointTrajectory
    feasibility : Feasibility
    margin : float
        ``min(sigma_min / 0.1, limit distance / 0.1)`` at the worst sample.
    candidates, screened, refined : int
        Base poses drawn, left after the reach bound, solved in full.
    """

    base: np.ndarray
    joints: object
    feasibility: object
    margin: float
    candidates: int
    screened: int
    refined: int

    def to_dict(self) -> dict:
        return {"base": [float(v) for v in np.r_[self.base[:3], np.rad2deg(self.base[3:])]],
                "margin": self.margin, "candidates": self.candidates,
                "screened": self.screened, "refined": self.refined,
                "feasible": self.feasibility.feasible}


def _margin(feas) -> float:
    lim = float(np.min(feas.limit_margin))
    lim = lim / LIMIT_REFERENCE if np.isfinite(lim) else np.inf
    return min(float(np.min(feas.sigma_min)) / SIGMA_REFERENCE, lim)


def candidate_bases(region, roll, pitch, n):
    """(<= n, 6) base poses: the region's centre, then Halton points (radians).

    Only the coordinates with a range vary; the others stay at their one value,
    and repeated poses (a region fixed in every coordinate) are drawn once.
    """
    region = np.asarray(region, dtype=float)
    lo, hi = region[:, 0], region[:, 1]
    pts = lo + (hi - lo) * _halton(max(n - 1, 0), 4)
    pts = np.vstack([0.5 * (lo + hi), pts])
    _, first = np.unique(pts, axis=0, return_index=True)
    pts = pts[np.sort(first)]
    return np.column_stack([pts[:, :3], np.full(len(pts), roll), np.full(len(pts), pitch),
                            pts[:, 3]])


def _within_reach(path, robot, bases, tcp_length):
    """Step 2: bases from which every TCP position is within reach of the first joint."""
    scale = UNIT_TO_METRES[path.units]
    cols = list(path.columns)
    P = path.data[:, [cols.index(c) for c in "xyz"]] * scale
    origin_root = np.linalg.inv(robot.root_placement) @ np.r_[robot.first_joint_origin, 1.0]
    keep = []
    for b in bases:
        T = _scaled(pose_matrix(b), scale)
        shoulder = (T @ origin_root)[:3]
        keep.append(np.max(np.linalg.norm(P - shoulder, axis=1)) <= robot.reach + tcp_length)
    return np.array(keep, dtype=bool)


def place_base(trajectory, robot="ur5", region=None, *, base=None, tcp=None, units=None,
               n_candidates=256, n_refine=4, **solve_options) -> Placement:
    """Search a base pose in ``region`` from which the whole path is feasible.

    Parameters
    ----------
    trajectory, robot, tcp, units
        As for :func:`keytraj.robot.solve`.
    region : array-like (4, 2)
        ``[[x0, x1], [y0, y1], [z0, z1], [yaw0, yaw1]]``: the box (trajectory units)
        and the yaw range (radians) of the base; equal bounds fix a coordinate.
    base : (x, y, z, roll, pitch, yaw), optional
        Only its roll and pitch are used (a wall or ceiling mount); default 0, 0.
    n_candidates : int, default 256
    n_refine : int, default 4
        Candidates solved in full.
    **solve_options
        ``free_tool_axis``, ``tool_axis``, ``tool_orientation``, ``retime``,
        ``min_singular_value``, ...

    Returns
    -------
    Placement
    """
    path = as_cartesian_path(trajectory, units)
    region = np.asarray(region, dtype=float)
    if region.shape != (4, 2) or not np.all(np.isfinite(region)):
        raise ValueError("region should be [[x0, x1], [y0, y1], [z0, z1], [yaw0, yaw1]], got "
                         f"{np.asarray(region).tolist()!r}.")
    region = np.sort(region, axis=1)
    n_candidates = check_int(n_candidates, "n_candidates", min_value=1)
    n_refine = check_int(n_refine, "n_refine", min_value=1)
    if not isinstance(robot, RobotModel):
        robot = load_robot(robot, urdf=solve_options.pop("urdf", None),
                           tool_frame=solve_options.pop("tool_frame", None),
                           max_joint_acc=solve_options.pop("max_joint_acc", None))
    orient = pose_vector(pose_matrix(base)) if base is not None else np.zeros(6)
    tcp_T = pose_matrix(tcp) if tcp is not None else np.eye(4)
    scale = UNIT_TO_METRES[path.units]
    bases = candidate_bases(region, orient[3], orient[4], n_candidates)
    near = _within_reach(path, robot, bases, float(np.linalg.norm(tcp_T[:3, 3])) * scale)
    solver = PoseSolver(robot, _scaled(tcp_T, scale),
                        free_axis=bool(solve_options.get("free_tool_axis", False)),
                        tool_axis=solve_options.get("tool_axis", "z"))
    N = path.data.shape[0]
    idx = np.unique(np.r_[np.linspace(0, N - 1, SCREEN_SAMPLES).round().astype(int)])
    seeds = seed_configurations(robot, SCREEN_SEEDS)
    ranked = []
    for c in np.flatnonzero(near):
        targets, _ = targets_in_world(path, robot, pose_matrix(bases[c]),
                                      tool_orientation=solve_options.get("tool_orientation"))
        sols, closest = first_configurations(solver, targets[0], seeds)
        best = None
        for th in (sols or [closest]):
            sol = solver.track(th, targets[idx], path.time[idx])
            score = _branch_score(solver, sol, path.time[idx], collisions=True)
            if best is None or score < best:
                best = score
        ranked.append((best, int(c)))
    ranked.sort()
    if not ranked:     # nothing within reach: solve the centre to report why
        ranked = [((0, 0, 0.0), 0)]
    chosen = None
    refined = 0
    for _, c in ranked[:n_refine]:
        joints, feas = solve(path, robot, base=bases[c], tcp=tcp_T, **solve_options)
        refined += 1
        key = (feas.feasible, _margin(feas))
        if chosen is None or key > chosen[0]:
            chosen = (key, c, joints, feas)
    (_, margin), c, joints, feas = chosen
    return Placement(base=bases[c], joints=joints, feasibility=feas, margin=float(margin),
                     candidates=int(len(bases)), screened=int(near.sum()), refined=refined)
