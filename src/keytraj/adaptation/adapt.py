"""``TrajectoryLearner.adapt``: the learned task in a new scene, constraints met exactly.

The steps, each a function of this package:

1. the new pose of every frame (:attr:`frame_names_`): the poses given, the
   demonstrated mean pose for the others; the start and goal frames follow the
   ``start`` and ``goal`` positions when given;
2. how far each given pose lies from the demonstrated ones
   (:func:`~keytraj.adaptation.model.frame_pose_distance`), with one
   :class:`~keytraj.KeytrajWarning` when any lies beyond :data:`FAR_OUTSIDE`;
3. the generalized product of the per-frame Gaussians at every key-point cluster
   (:func:`~keytraj.adaptation.model.fuse_key_points`);
4. with task frames and ``timing="scaled"``, the cluster times of the new scene
   (:func:`~keytraj.adaptation.model.scaled_times`): a stretch whose length
   changed takes the time the demonstrations took for such a length;
5. the same weighted smoothing spline keytraj fits (Section IV-C, smoothing
   ``smoothing_p_``) through the fused positions: with task frames (dense
   clusters, every 50 ms) each weighted by its inverse fused variance
   (:func:`~keytraj.adaptation.model.precision_weights`), otherwise by the
   learner's weights. The fused orientations: with task frames the same spline in
   their development (:func:`smooth_rotations`), then the geodesic between
   consecutive ones; otherwise a smooth left correction ``Q(t)`` of the learned
   orientation, splined on sign-continuous rotation vectors. Either way the
   result is continuous through +-pi;
6. the tube of the new scene (the fused covariances, interpolated in time);
7. the start, goal and via poses met exactly by the deformation of
   :mod:`keytraj.adaptation.deform`, positions and orientation (in the tangent
   space of SO(3)) each weighted by the inverse of their tube.
"""
from __future__ import annotations

import copy
import time as _time
import warnings

import numpy as np

from .._validation import KeytrajWarning, check_float
from . import frames as _fr
from .deform import constraint_rows, default_stiffness, deform
from .model import column_layout, fit_frame_model, frame_pose_distance, fuse_key_points, \
    dense_weight_scale, mean_pose, path_lengths, precision_weights, \
    rotations_of, scaled_times
from .tube import interpolate_covariance

__all__ = ["adapt_model", "FAR_OUTSIDE", "ADAPTATION_ATTRIBUTES", "TIMINGS"]

#: A frame pose more than this many standard deviations (Mahalanobis) from the
#: demonstrated poses is "far outside": the result extrapolates, with a warning.
FAR_OUTSIDE = 3.0

#: Bounds (s) of the time over which a deformation fades where the tube is typical
#: (:func:`~keytraj.adaptation.deform.default_stiffness`): the mean HMM state
#: duration, kept within human movement segments.
STIFFNESS_TIME = (0.1, 0.5)

#: The attributes an adapted model has beyond a fitted one.
ADAPTATION_ATTRIBUTES = ("adaptation_",)


def _target(value, name, layout, d):
    """A constraint value -> (position (d,), rotation (3, 3) or None)."""
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} should be finite numbers, got {value!r}.")
    has_rot = layout.orientation is not None
    if a.shape == (4, 4) and d == 3:
        T = _fr.as_pose(a, name)
        return T[:3, 3], (T[:3, :3] if has_rot else None)
    if a.shape == (d,):
        return a, None
    if d == 3 and a.shape in ((6,), (7,)):
        if not has_rot:
            raise ValueError(f"{name} gives an orientation, but the model has no orientation "
                             "columns; give x, y, z only.")
        T = _fr.as_pose(a, name)
        return T[:3, 3], T[:3, :3]
    forms = f"{d} numbers (the position columns)"
    if d == 3 and has_rot:
        forms += ", 6 (x, y, z, roll, pitch, yaw), 7 (x, y, z, qw, qx, qy, qz) or a 4x4 pose"
    raise ValueError(f"{name} should be {forms}, got shape {a.shape}.")


def _orientation_columns(R, layout, reference):
    """Orientation columns (n, 3 or 4) of rotations R (n, 3, 3), on ``reference``'s branch.

    roll, pitch, yaw are unwrapped along time and shifted by whole turns to start
    within pi of ``reference`` (the learned trajectory's first row); quaternions
    are made sign-continuous, starting on ``reference``'s side.
    """
    if layout.orientation == "rpy":
        a = np.unwrap(_fr.matrix_to_rpy(R), axis=0)
        a += 2 * np.pi * np.round((reference - a[0]) / (2 * np.pi))
        return a
    q = _fr.matrix_to_quat(R)
    dots = np.einsum("ni,ni->n", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    q = q * flips[:, None]
    if q[0] @ reference < 0:
        q = -q
    return q


def _euler_jacobian_inv(rpy):
    """d(roll, pitch, yaw) / d(world rotation vector), (n, 3, 3), for ``Rz Ry Rx``.

    The inverse of ``E = [Rz Ry e_x, Rz e_y, e_z]`` (the world axes of the three
    angle rates), in closed form; infinite at gimbal lock (cos pitch = 0).
    """
    p, y = rpy[:, 1], rpy[:, 2]
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    z, o = np.zeros_like(p), np.ones_like(p)
    return np.stack([np.stack([cy / cp, sy / cp, z], -1), np.stack([-sy, cy, z], -1),
                     np.stack([cy * sp / cp, sy * sp / cp, o], -1)], -2)


def _orientation_cov(R, cov_body, layout, cols):
    """The orientation block of the column covariance from body tangent covariances."""
    if layout.orientation == "rpy":
        Cw = R @ cov_body @ np.swapaxes(R, -1, -2)
        J = _euler_jacobian_inv(cols)
    else:
        w, x, y, z = np.moveaxis(cols, -1, 0)
        J = 0.5 * np.stack([np.stack([-x, -y, -z], -1), np.stack([w, -z, y], -1),
                            np.stack([z, w, -x], -1), np.stack([-y, x, w], -1)], -2)
        Cw = cov_body
    return J @ Cw @ np.swapaxes(J, -1, -2)


def _spline(model, x, Y, w, t):
    from ..spline import fit_evaluate

    return np.asarray(fit_evaluate(x, Y, w, t, smooth=model.smoothing_p_), dtype=float)


def _new_poses(model, frames, start_pos, goal_pos):
    names = list(model.frame_names_)
    demo = np.asarray(model.frame_poses_, dtype=float)
    poses = np.stack([mean_pose(demo[:, f]) for f in range(len(names))])
    given = {}
    d = poses.shape[-1] - 1
    for name, value in (frames or {}).items():
        if name not in names or name in _fr.RESERVED_FRAMES:
            known = [n for n in names if n not in _fr.RESERVED_FRAMES]
            raise ValueError(f"frames: unknown frame {name!r}; the model was learned with "
                             f"the frames {known if known else 'none (only start and goal)'}"
                             ". 'world' is fixed; use start= and goal= for those.")
        poses[names.index(name)] = _fr.as_pose(value, f"frames[{name!r}]")
        given[name] = poses[names.index(name)]
    for name, pos in (("start", start_pos), ("goal", goal_pos)):
        if pos is not None:
            i = names.index(name)
            poses[i, :d, d] = pos
            given[name] = poses[i]
    return poses, given


def _distances(model, given):
    names = list(model.frame_names_)
    demo = np.asarray(model.frame_poses_, dtype=float)
    out = {}
    for name, pose in given.items():
        f = names.index(name)
        rfloor = getattr(model, "rotation_floor_", None)
        if rfloor is None:
            radius = float(np.sqrt(np.mean(np.sum(model.frame_means_[f] ** 2, axis=-1))))
            rfloor = model.position_floor_ / max(radius, 1e-12) ** 2
        dist, offset, angle = frame_pose_distance(demo[:, f], pose, model.position_floor_,
                                                  rfloor)
        out[name] = {"mahalanobis": dist, "offset": offset, "angle_deg": angle,
                     "outside": bool(dist > FAR_OUTSIDE)}
    return out


def _check_via(via, duration):
    out = []
    for k, item in enumerate(via or ()):
        try:
            t, pose = item
        except (TypeError, ValueError):
            raise ValueError(f"via[{k}] should be a pair (t, pose), got {item!r}.") from None
        t = check_float(t, f"via[{k}] time")
        if not 0.0 <= t <= duration:
            raise ValueError(f"via[{k}] time={t:g} s should lie within the learned "
                             f"trajectory, [0, {duration:g}] s.")
        out.append((t, pose))
    return out


def smooth_rotations(model, times, R, cov, weights):
    """The fused rotations (K, 3, 3) smoothed by keytraj's spline in their development.

    Jupp and Kent (1987) smooth a path on a curved space by unrolling it onto a
    tangent space, fitting the spline there and wrapping the fit back. Here the
    body increments ``delta_k = log(R_k^T R_{k+1})`` are summed into the unrolled
    path ``phi_k`` (3-D, continuous through any angle), the weighted smoothing
    spline of the positions (same smoothing ``smoothing_p_``; the spline is linear
    in the data, so radians need no other) gives ``phi_s`` at the cluster times,
    and each rotation is moved by its residual, ``R_k exp(phi_s(t_k) - phi_k)``
    (first order in the residual, which is the tremor left in M members).
    ``weights`` (K,) are the position weights; a cluster whose orientation spread
    ``tr(cov) / 3`` is above the rotation floor weighs less in proportion.
    """
    if R.shape[0] < 3:
        return R
    delta = _fr.log_so3(np.swapaxes(R[:-1], -1, -2) @ R[1:])
    phi = np.concatenate([np.zeros((1, 3)), np.cumsum(delta, axis=0)])
    var = np.trace(cov, axis1=-2, axis2=-1) / 3.0
    floor = float(getattr(model, "rotation_floor_", 0.0)) or float(np.min(var))
    w = weights * np.minimum(1.0, floor / np.maximum(var, np.finfo(float).tiny))
    fit = _spline(model, times, phi, w, times)
    return R @ _fr.exp_so3(fit - phi)


def _rotation_at(R, t, tc):
    """The rotation of samples R (n, 3, 3) at times t, read at tc along the geodesic."""
    n = len(t)
    i = int(np.clip(np.searchsorted(t, tc, side="right") - 1, 0, n - 2))
    a = float(np.clip((tc - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0))
    return R[i] @ _fr.exp_so3(a * _fr.log_so3(R[i].T @ R[i + 1]))


#: How ``adapt`` times the adapted trajectory (with task frames).
TIMINGS = ("scaled", "learned")


def adapt_model(model, frames=None, start=None, goal=None, via=None, *, timing="scaled"):
    """A new fitted model: ``model``'s task in the scene ``frames``, through the constraints.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted (a model from an older file without a frame model gets the start and
        goal frames computed here).
    frames : dict, optional
        ``{name: pose}`` for frames the model was learned with; each pose a 4x4
        matrix, ``(x, y, z, roll, pitch, yaw)`` or ``(x, y, z, qw, qx, qy, qz)``.
        A frame not given keeps its demonstrated mean pose.
    start, goal : array_like, optional
        The pose at the first and the last sample: the d position columns,
        optionally followed by roll, pitch, yaw (or qw, qx, qy, qz), or a 4x4
        pose. Met exactly; the start and goal frames move with the positions.
    via : sequence of (t, pose), optional
        Poses (same forms) at times t (s) of the learned trajectory, met exactly.
    timing : {"scaled", "learned"}, default "scaled"
        With task frames: ``"scaled"`` gives every stretch between two clusters
        the time the demonstrations took for a stretch of its new length
        (:func:`~keytraj.adaptation.model.scaled_times`), so a transit that grew
        because its frames moved apart is not run faster; ``"learned"`` keeps the
        learned time axis. Without task frames the learned time axis is kept.
        The via times are times of the learned trajectory either way, carried to
        the adapted time axis.

    Returns
    -------
    TrajectoryLearner
        A shallow copy of ``model`` (its pipeline arrays shared, not copied) with a
        new ``time_`` (at the learned rate, over the re-timed duration with task
        frames and ``timing="scaled"``), ``trajectory_``, ``covariance_``, ``std_``
        and ``adaptation_``: a dict with the frame poses used, ``"timing"``,
        ``"speed_exponent"``, ``"duration"`` and ``"learned_duration"`` (s), the
        constraints (``"t"`` on the adapted time axis, ``"t_learned"`` as given),
        ``"frame_distances"`` (per given frame: Mahalanobis distance, offset and
        angle from the demonstrated poses), ``"constraint_errors"``, ``"warnings"``
        and ``"seconds"`` (wall time). ``model`` is left unchanged.
    """
    model._check_fitted()
    tic = _time.perf_counter()
    if timing not in TIMINGS:
        raise ValueError(f"timing should be one of {TIMINGS}, got {timing!r}.")
    if not hasattr(model, "frame_means_"):
        model = fit_frame_model(copy.copy(model))
    layout = column_layout(model.columns_)
    d = model.frame_means_.shape[-1]
    t = np.asarray(model.time_, dtype=float)
    base = np.asarray(model.trajectory_, dtype=float)
    n, D = base.shape
    duration = float(t[-1] - t[0])
    st = None if start is None else _target(start, "start", layout, d)
    gl = None if goal is None else _target(goal, "goal", layout, d)
    cons = []
    if st is not None:
        cons.append((float(t[0]),) + st)
    if gl is not None:
        cons.append((float(t[-1]),) + gl)
    for k, (tv, pose) in enumerate(_check_via(via, duration)):
        cons.append((tv + float(t[0]),) + _target(pose, f"via[{k}]", layout, d))
    poses, given = _new_poses(model, frames, None if st is None else st[0],
                              None if gl is None else gl[0])
    distances = _distances(model, given)
    far = [(k, v) for k, v in distances.items() if v["outside"]]
    messages = []
    if far:
        unit = "mm" if d == 3 else "units"
        parts = [f"{k!r} {v['mahalanobis']:.1f} standard deviations (Mahalanobis) from the "
                 f"demonstrated poses ({v['offset']:.0f} {unit}"
                 + (f", {v['angle_deg']:.0f} deg" if k not in _fr.RESERVED_FRAMES else "")
                 + " from their mean)" for k, v in far]
        messages.append("adapt: frame " + "; frame ".join(parts) + f" (beyond "
                        f"{FAR_OUTSIDE:g}): the adapted trajectory extrapolates the "
                        "demonstrations")
        warnings.warn(messages[-1], KeytrajWarning, stacklevel=3)

    mean, cov, rot, rot_cov = fuse_key_points(model, poses)
    tk, wk = model.frame_key_times_, model.frame_key_weights_
    dense = bool(getattr(model, "frame_dense_", False))
    if dense:   # inverse-variance weights in the new scene (model.precision_weights)
        wk = precision_weights(cov, model.position_floor_, dense_weight_scale(model))
    learned_times = [c[0] - float(t[0]) for c in cons]
    Tk = tk
    if dense and timing == "scaled":
        # the lengths along the path the spline makes of the fused means (where the
        # task changes hands, the means jump and the spline bridges them)
        Tk = scaled_times(model, path_lengths(model, tk, mean, wk))
    # the adapted time axis: the same rate, over the (re-timed) duration
    t0 = float(t[0])
    new_duration = float(Tk[-1] - Tk[0]) if Tk is not tk else duration
    if Tk is tk:
        t_new = t
    else:
        m = int(round(new_duration / (duration / max(n - 1, 1)))) + 1
        t_new = t0 + np.linspace(0.0, new_duration, max(m, 2))
        cons = [(float(np.interp(c[0], tk + t0 - tk[0], Tk + t0 - Tk[0])),) + c[1:]
                for c in cons]
        # the columns frames do not fuse, and the world tube, at the matching learned time
        t_learned = np.interp(t_new - t0, Tk - Tk[0], tk - tk[0]) + t0
        base = np.column_stack([np.interp(t_learned, t, base[:, c]) for c in range(D)])
        if hasattr(model, "covariance_"):
            world = interpolate_covariance(t, np.asarray(model.covariance_, float), t_learned)
    t_shift = t_new[0] - Tk[0]
    t, n = t_new, t_new.size
    X = base.copy()
    pos = _spline(model, Tk + t_shift, mean, wk, t)
    Cpos = interpolate_covariance(Tk + t_shift, cov, t)
    R_new = Crot = None
    if rot is not None and dense:
        # dense clusters (task frames): the fused rotations smoothed in their
        # development, then the geodesic between consecutive ones
        tt = Tk + t_shift
        rot = smooth_rotations(model, tt, rot, rot_cov, wk)
        i = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
        h = tt[i + 1] - tt[i]
        a = np.clip(np.where(h > 0, (t - tt[i]) / np.where(h > 0, h, 1.0), 0.0), 0.0, 1.0)
        step = _fr.log_so3(np.swapaxes(rot[:-1], -1, -2) @ rot[1:])
        R_new = rot[i] @ _fr.exp_so3(a[:, None] * step[i])
        Crot = interpolate_covariance(tt, rot_cov, t)
    elif rot is not None:
        R_base = rotations_of(base, layout)
        base_at_k = np.column_stack([np.interp(tk, t, base[:, c]) for c in range(D)])
        Q = rot @ np.swapaxes(rotations_of(base_at_k, layout), -1, -2)
        q = _fr.matrix_to_quat(Q)
        dots = np.einsum("ni,ni->n", q[1:], q[:-1])
        q = q * np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])[:, None]
        Qt = _fr.exp_so3(_spline(model, tk, _fr.quat_to_rotvec(q), wk, t))
        R_new = Qt @ R_base
        Crot = interpolate_covariance(tk, rot_cov, t)

    # exact constraints
    # the deformation fades over about one HMM state where the tube is typical
    lam_tau = float(np.clip(duration / max(int(getattr(model, "n_states_", 10)), 1),
                            STIFFNESS_TIME[0], STIFFNESS_TIME[1]))
    dt = float(t[-1] - t[0]) / max(n - 1, 1)
    if cons:
        W = np.linalg.inv(Cpos)
        C = constraint_rows(n, d, t, [c[0] for c in cons])
        b = np.concatenate([c[1] for c in cons])
        pos = deform(pos, W, C, b, default_stiffness(W, dt, lam_tau))
        rc = [c for c in cons if c[2] is not None]
        if R_new is not None and rc:
            Wr = np.linalg.inv(Crot)
            targets = [_fr.log_so3(_rotation_at(R_new, t, tc).T @ Rt) for tc, _, Rt in rc]
            Cr = constraint_rows(n, 3, t, [c[0] for c in rc])
            omega = deform(np.zeros((n, 3)), Wr, Cr, np.concatenate(targets),
                           default_stiffness(Wr, dt, lam_tau))
            R_new = R_new @ _fr.exp_so3(omega)
    X[:, layout.position] = pos
    if not hasattr(model, "covariance_"):
        cov_cols = np.zeros((n, D, D))
    elif Tk is tk:
        cov_cols = np.array(model.covariance_, dtype=float, copy=True)
    else:
        cov_cols = world
    p = layout.position
    cov_cols[:, p[:, None], p[None, :]] = Cpos
    if R_new is not None:
        r = layout.rotation
        X[:, r] = _orientation_columns(R_new, layout, base[0, r])
        cov_cols[:, r[:, None], r[None, :]] = _orientation_cov(R_new, Crot, layout, X[:, r])
        cov_cols[:, p[:, None], r[None, :]] = 0.0
        cov_cols[:, r[:, None], p[None, :]] = 0.0

    errors = []
    for tc, pt, Rt in cons:
        got = np.array([np.interp(tc, t, pos[:, a]) for a in range(d)])
        err = {"t": tc - float(t[0]), "position": float(np.linalg.norm(got - pt))}
        if Rt is not None and R_new is not None:
            Ri = _rotation_at(R_new, t, tc)
            err["orientation_deg"] = float(np.rad2deg(np.linalg.norm(_fr.log_so3(Ri.T @ Rt))))
        errors.append(err)

    out = copy.copy(model)
    out.time_ = t
    out.trajectory_ = X
    out.covariance_ = cov_cols
    out.std_ = np.sqrt(np.maximum(np.einsum("nii->ni", cov_cols), 0.0))
    out.adaptation_ = {
        "frames": {name: poses[i].tolist() for i, name in enumerate(model.frame_names_)},
        "given": sorted(given),
        "timing": timing if dense else "learned",
        "speed_exponent": float(getattr(model, "frame_speed_exponent_", 0.0)) if dense else 0.0,
        "duration": float(t[-1] - t[0]), "learned_duration": duration,
        "constraints": [{"t": c[0] - float(t[0]), "t_learned": tl, "position": c[1].tolist(),
                         "rotation": None if c[2] is None else c[2].tolist()}
                        for c, tl in zip(cons, learned_times)],
        "frame_distances": distances,
        "constraint_errors": errors,
        "warnings": messages,
        "seconds": _time.perf_counter() - tic,
    }
    return out
