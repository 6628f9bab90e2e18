"""Learning in each task frame, and fusing the frames in a new scene (TP-GMM style).

``fit(frames=)`` computes it at the end of the fit (the task frames: dense
clusters re-aligned in every frame). A ``fit`` without frames computes only the
tube (:func:`fit_tube_and_frames`), and :meth:`adapt` the default frames' model
(world, start, goal, from the learner's own clusters) when it needs it, on a
copy, so that a fit without frames does not pay for it.

Notation
--------
M demonstrations, K key-point clusters (``key_points_`` (M, K, D)), F frames.
``A_{m,f} = [[R_{m,f}, t_{m,f}], [0, 1]]`` is the pose of frame f in demonstration
m. Positions use the d position columns (``x, y, z``; otherwise every column that
is not an orientation); orientation uses ``roll, pitch, yaw`` or ``qw, qx, qy, qz``.

Per frame and cluster
---------------------
Every member is expressed in every frame, ``p^f_{m,j} = R_{m,f}^T (p_{m,j} - t_{m,f})``
and ``R^f_{m,j} = R_{m,f}^T R_{m,j}``. Cluster j then has in frame f

* a position mean ``mu_{f,j}`` and covariance ``S_{f,j}``;
* a rotation mean ``Rbar_{f,j}`` (Karcher mean on SO(3)) and the covariance
  ``G_{f,j}`` of the body tangent vectors ``log(Rbar^T R^f_{m,j})``.

With M members the sample covariance has rank M - 1 at most (2 at M = 3 in 3-D),
so a direction in which the M members happen to agree would look infinitely
precise. Each covariance is therefore shrunk towards ``tr(S)/d I`` by the
Oracle Approximating Shrinkage of Chen et al. (2010) (scikit-learn's ``oas``, which
the tests use as the oracle), then a floor ``s^2 I`` is added, where ``s^2`` is
taken from the data: the :data:`FLOOR_QUANTILE` quantile over clusters of the
spread (``tr/d``) in the frame where the cluster varies least. That is the
demonstrators' repeatability where the task is tight, tremor included; no frame
is trusted beyond it. (The spreads are bimodal: tight where a frame owns the
task, wide in the transits between frames, whose share of the clusters changes
with the task and the subjects' speeds, so a median is no estimate of the tight
mode; docs/adaptation.md has the measurement.)

Relevance
---------
``frame_relevance_[j, f]`` is the precision of frame f at cluster j relative to
the other frames, for the whole pose: ``(det(S_{f,j}/s^2) det(G_{f,j}/g^2))^{-1/(d+3)}``
(each block in units of its floor; positions alone without orientation),
normalised over f (:func:`pose_relevance`). A part of the task whose members
agree in the part's frame and scatter in the others belongs to the part: the
user does not segment the task.

Dense clusters, timing and weights (with task frames)
-----------------------------------------------------
keytraj's key points are sparse where the motion is slow, and its correspondences
come from DTW in the world, where demonstrations on a moved part differ by more
than their shape. With task frames the model takes a cluster every
:data:`DENSE_SPACING` seconds of the reference and, in every frame, re-aligns
every demonstration to the reference by keytraj's DTW in that frame
(:func:`frame_aligned_members`): the members and their times. Each cluster's time
is the frames' central timings fused by relevance (:func:`fused_progress`), its
spline weight the inverse of its fused variance (:func:`precision_weights`), and
the demonstrations' law of time against length (:func:`speed_exponent`) times a
stretch of the task whose length changes in a new scene (:func:`scaled_times`).

Fusion
------
In a new scene with frame poses ``A'_f`` the prediction of frame f is
``m_f = R'_f mu_f + t'_f`` with precision ``L_f = R'_f S_f^{-1} R'_f^T``. TP-GMM
(Calinon 2016) fuses the frames by the product of their Gaussians,
``(sum_f L_f)^{-1}``. That product assumes independent frames, but every frame's
Gaussian is computed from the same M demonstrations: a seam on a moving part
scatters in the world only because the part moved, and the world's Gaussian,
though wide, still pulls the seam towards where the part was on average. The
pull grows with how far the new scene is from the demonstrated ones. The frames are
therefore fused by the generalized product of experts (Cao and Fleet 2014),
each frame's Gaussian raised to the power of its relevance ``r_{j,f}``
(``sum_f r_{j,f} = 1``):

``Sigma_j = (sum_f r_{j,f} L_{f,j})^{-1}``, ``mu_j = Sigma_j sum_f r_{j,f} L_{f,j} m_{f,j}``,

a weighted geometric mean of the frames' densities: a frame that does not own a
part of the task (relevance near 0) no longer pulls it, and the fused covariance
is not over-confident for counting the same demonstrations F times. Orientation
is fused the same way on SO(3): the weighted Karcher mean of the predictions
``Q_f = R'_f Rbar_f`` with the body precisions ``r_{j,f} G_{f,j}^{-1}``
transported to the current estimate. The start and goal frames carry the
world's orientation, so for orientation their relevance is added to the
world's instead of counting them beside it. The relevance is a smooth function of time and both
fusions are smooth functions of the frame poses: a handover between frames
never makes a jump.

Start and goal frames
---------------------
Every model has the frames ``"world"`` (the identity in every demonstration: a
fixed panel belongs to it), ``"start"`` and ``"goal"``: the position of the first
and of the last key point of each demonstration, with the world's orientation
(translation only, so a new goal orientation does not swing the path around the
goal). Without task frames they are the only ones, as in TP-GMM.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import frames as _fr
from .tube import cluster_statistics, cluster_times, world_tube

__all__ = ["ColumnLayout", "column_layout", "oas_shrink", "fit_frame_model",
           "fit_tube_and_frames",
           "fuse_key_points", "frame_pose_distance", "FRAME_ATTRIBUTES"]

#: The fitted attributes :func:`fit_frame_model` sets (saved by ``model_io``).
FRAME_ATTRIBUTES = ("frame_poses_", "frame_means_", "frame_covariances_",
                    "frame_rotations_", "frame_rotation_covariances_", "frame_relevance_",
                    "frame_key_times_", "frame_key_weights_", "frame_key_lengths_",
                    "covariance_", "std_")


@dataclass(frozen=True)
class ColumnLayout:
    """Which columns are positions, which orientation, which neither.

    ``orientation`` is ``"rpy"``, ``"quat"`` or ``None``; ``rotation`` holds its
    column indices (roll, pitch, yaw or qw, qx, qy, qz, in that order).
    """

    position: np.ndarray
    rotation: np.ndarray
    orientation: str | None
    other: np.ndarray

    @property
    def xyz(self) -> bool:
        """True when the positions are exactly x, y, z (task frames need them)."""
        return self.position.size == 3 and self.names_xyz

    names_xyz: bool = False


def column_layout(columns) -> ColumnLayout:
    """The :class:`ColumnLayout` of a model's ``columns_``."""
    names = [str(c).lower() for c in columns]
    rot, kind = [], None
    if all(c in names for c in ("roll", "pitch", "yaw")):
        rot, kind = [names.index(c) for c in ("roll", "pitch", "yaw")], "rpy"
    elif all(c in names for c in ("qw", "qx", "qy", "qz")):
        rot, kind = [names.index(c) for c in ("qw", "qx", "qy", "qz")], "quat"
    angle_like = {"roll", "pitch", "yaw", "qw", "qx", "qy", "qz"}
    xyz = [names.index(c) for c in ("x", "y", "z") if c in names]
    pos = xyz if xyz else [i for i, c in enumerate(names) if c not in angle_like]
    other = [i for i in range(len(names)) if i not in pos and i not in rot]
    return ColumnLayout(np.array(pos, dtype=int), np.array(rot, dtype=int), kind,
                        np.array(other, dtype=int), names_xyz=len(xyz) == 3)


def rotations_of(values, layout) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rows (..., D) of a model's columns."""
    r = values[..., layout.rotation]
    return _fr.rpy_to_matrix(r) if layout.orientation == "rpy" else _fr.quat_to_matrix(r)


# ----------------------------------------------------------------------------- kernels
def oas_shrink(cov, count) -> np.ndarray:
    """Oracle Approximating Shrinkage of maximum-likelihood covariances (..., d, d).

    scikit-learn's ``sklearn.covariance.oas`` formula (Chen et al. 2010, eq. 23
    without the 2/p terms), applied to a stack: with ``mu = tr(S)/d`` and
    ``alpha = mean(S**2)``, the shrinkage is ``min(1, (alpha + mu^2) / ((n + 1)
    (alpha - mu^2 / d)))`` and the result ``(1 - s) S + s mu I``.

    Parameters
    ----------
    cov : ndarray (..., d, d)
        Maximum-likelihood (``ddof=0``) covariances.
    count : int or ndarray (...)
        Samples n behind each covariance.
    """
    d = cov.shape[-1]
    mu = np.trace(cov, axis1=-2, axis2=-1) / d
    alpha = np.mean(cov ** 2, axis=(-2, -1))
    num = alpha + mu ** 2
    den = (np.asarray(count, dtype=float) + 1.0) * (alpha - mu ** 2 / d)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 0, np.minimum(num / np.where(den > 0, den, 1.0), 1.0), 1.0)
    return (1.0 - s)[..., None, None] * cov + (s * mu)[..., None, None] * np.eye(d)


def _in_frames(P, poses):
    """Members (M, K, d) expressed in every frame: (F, M, K, d)."""
    d = P.shape[-1]
    R = poses[..., :d, :d]                 # (M, F, d, d)
    t = poses[..., :d, d]                  # (M, F, d)
    diff = P[None, :, :, :] - np.moveaxis(t, 1, 0)[:, :, None, :]     # (F, M, K, d)
    return np.einsum("fmji,fmkj->fmki", np.moveaxis(R, 1, 0), diff)


#: The quantile over clusters of their smallest per-frame spread that is the floor.
FLOOR_QUANTILE = 0.1


def _floor(cov, valid_clusters, scale):
    """The data floor s^2: a low quantile over clusters of the smallest per-frame spread."""
    d = cov.shape[-1]
    spread = np.trace(cov, axis1=-2, axis2=-1) / d          # (F, K)
    best = spread[:, valid_clusters].min(axis=0)
    s2 = float(np.quantile(best, FLOOR_QUANTILE)) if best.size else 0.0
    return max(s2, (1e-9 * scale) ** 2, np.finfo(float).tiny)


def _regularised(cov_ml, count, valid_clusters, scale):
    shrunk = oas_shrink(cov_ml, count)
    s2 = _floor(shrunk, valid_clusters, scale)
    return shrunk + s2 * np.eye(cov_ml.shape[-1]), s2


def _karcher_members(Rf, valid):
    """Karcher mean over members: Rf (F, M, K, 3, 3) -> (F, K, 3, 3), and residuals."""
    Rk = np.moveaxis(Rf, 1, 2)                                 # (F, K, M, 3, 3)
    w = np.broadcast_to(valid.T.astype(float), Rk.shape[:3])  # (F, K, M)
    w = np.where(w.sum(axis=-1, keepdims=True) > 0, w, 1.0)
    mean = _fr.karcher_mean(Rk, w)
    res = _fr.log_so3(np.swapaxes(mean, -1, -2)[:, :, None] @ Rk)   # (F, K, M, 3)
    return mean, np.moveaxis(res, 2, 1)                        # (F, M, K, 3)


def frame_aligned_members(model, u, poses, layout, *, band=0.25):
    """Cluster members and timings found by keytraj's DTW run in each frame.

    keytraj's correspondences come from DTW in the world. When a part moves and
    turns from one demonstration to the next, the demonstrations differ in the
    world by more than their shape, and the world alignment can be off by a second
    or more (docs/adaptation.md). In each frame f, every demonstration expressed in f is
    aligned (:func:`keytraj.dtw.dtw`, eq. 4 on the positions) to the re-timed
    reference X_y,warped expressed in f, so that the members of cluster j in frame
    f are the frames matched to reference frame ``u_j``, and the timing of frame f
    is the demonstrations' central timing along those paths
    (:func:`keytraj.correspondence.median_progress`, or the mean with the
    learner's ``timing="mean"``), as the learner times its own clusters.

    Returns
    -------
    X : ndarray (F, M, K, d)
        Positions of the members in each frame.
    frames : ndarray (F, M, K) int
    progress : ndarray (F, L)
        Normalised time (0 to 1) of every reference frame, per frame.
    """
    from ..correspondence import average_progress, matched_frames, median_progress
    from ..dtw import dtw

    demos = model.demonstrations_
    M, F = len(demos), poses.shape[1]
    L = int(model.reference_length_)
    ref_w = np.asarray(model.reference_warped_)[:, layout.position]
    y = int(model.reference_)
    ui = np.clip(np.round(u).astype(int), 0, L - 1)
    d = layout.position.size
    lengths = [len(x) for x in demos]
    median = getattr(model, "params_", {}).get("timing", "median") == "median"
    X = np.empty((F, M, ui.size, d))
    idx = np.empty((F, M, ui.size), dtype=np.int64)
    progress = np.empty((F, L))
    for f in range(F):
        ref = _in_frames(ref_w[None], poses[y:y + 1, f:f + 1])[0, 0]
        paths, v_of_u = [], []
        for m, x in enumerate(demos):
            xf = _in_frames(np.asarray(x)[None][..., layout.position],
                            poses[m:m + 1, f:f + 1])[0, 0]
            _, path = dtw(np.ascontiguousarray(ref), np.ascontiguousarray(xf), band=band,
                          max_cells=getattr(model, "dtw_max_cells", None))
            v = matched_frames(path, L)
            paths.append(path)
            v_of_u.append(v)
            idx[f, m] = np.maximum.accumulate(
                np.clip(np.round(v[ui]).astype(np.int64), 0, len(x) - 1))
            X[f, m] = xf[idx[f, m]]
        progress[f] = (median_progress(paths, lengths, L) if median
                       else average_progress(v_of_u, lengths))
    return X, idx, progress


def fused_progress(progress, u, relevance):
    """One timing from the frames' timings: their increments weighted by relevance.

    ``dtau(u) = sum_f r_f(u) dtau_f(u)`` with ``r_f`` the relevance of frame f
    interpolated linearly between the clusters at reference frames ``u``, then
    ``tau = cumsum(dtau) / sum(dtau)``. Each part of the task keeps the timing of
    the frame it belongs to; a weighted sum of non-negative increments never runs
    backwards, and the relevance changes smoothly, so neither does the timing jump.

    Parameters
    ----------
    progress : ndarray (F, L)
        Non-decreasing normalised timings, 0 to 1.
    u : ndarray (K,)
        Increasing reference frames of the clusters.
    relevance : ndarray (K, F)

    Returns
    -------
    ndarray (L,)
        Non-decreasing from 0 to 1.
    """
    F, L = progress.shape
    grid = np.arange(L, dtype=float)
    r = np.stack([np.interp(grid, u, relevance[:, f]) for f in range(F)])   # (F, L)
    inc = np.diff(progress, axis=1)
    dtau = np.sum(0.5 * (r[:, 1:] + r[:, :-1]) * np.maximum(inc, 0.0), axis=0)
    tau = np.concatenate([[0.0], np.cumsum(dtau)])
    return tau / tau[-1] if tau[-1] > 0 else grid / max(L - 1, 1)


def precision_weights(cov, floor, scale) -> np.ndarray:
    """Spline weights of the dense clusters: their precision relative to the floor.

    ``w_j = scale min(1, s^2 / sigma_j^2)`` with ``sigma_j^2 = tr(Sigma_j) / d`` the
    (fused) variance of cluster j and ``s^2`` the data floor (the demonstrators'
    repeatability): the inverse-variance weights of a smoothing spline, which no
    cluster earns beyond the repeatability. Where the task changes hands between
    frames that moved apart, the fused means trace the handover as fast as the
    relevance changes; their variance is large there, so the spline bridges them
    as smoothly as the tight parts on either side allow instead of following them.

    Parameters
    ----------
    cov : ndarray (K, d, d)
    floor : float
    scale : float
        The weight of a cluster as tight as the floor.

    Returns
    -------
    ndarray (K,)
    """
    var = np.trace(cov, axis1=-2, axis2=-1) / cov.shape[-1]
    return scale * np.minimum(1.0, floor / np.maximum(var, np.finfo(float).tiny))


def dense_weight_scale(model) -> float:
    """The spline weight of a dense cluster as tight as the floor.

    The learner's largest cluster weight (times its M members), spread over the
    dense clusters so that their total weight is the learner's.
    """
    w = (np.broadcast_to(model.weights_, np.shape(model.null_mask_))
         * ~np.asarray(model.null_mask_, dtype=bool)).sum(axis=0)
    return float(np.max(w)) * w.size / len(model.frame_key_times_)


def scaled_times(model, lengths) -> np.ndarray:
    """Cluster times of a new scene: every interval timed by the demonstrations' law.

    Interval j between consecutive clusters took ``T_j`` in the learned time axis
    over the length ``l_j`` (``frame_key_lengths_``: :func:`path_lengths` in the
    demonstrated mean scene). In the new scene it is ``l'_j`` long (``lengths``:
    :func:`path_lengths` there) and
    takes ``T_j ((l'_j + s) / (l_j + s))^beta`` with beta the model's
    ``frame_speed_exponent_`` (:func:`speed_exponent`) and s the repeatability
    (square root of ``position_floor_``), below which a length is tremor. A part
    of the task that moves rigidly with its frame keeps its timing.

    Parameters
    ----------
    model : fitted learner with a dense frame model
    lengths : ndarray (K - 1,)

    Returns
    -------
    ndarray (K,)
        Increasing, from ``frame_key_times_[0]``.
    """
    tk = np.asarray(model.frame_key_times_, dtype=float)
    beta = float(getattr(model, "frame_speed_exponent_", 0.0))
    if beta == 0.0 or tk.size < 2 or not hasattr(model, "frame_key_lengths_"):
        return tk
    s = float(np.sqrt(model.position_floor_))
    l0 = np.asarray(model.frame_key_lengths_, dtype=float)
    ratio = ((np.asarray(lengths, dtype=float) + s) / (l0 + s)) ** beta
    return np.concatenate([[tk[0]], tk[0] + np.cumsum(np.diff(tk) * ratio)])


def path_lengths(model, times, means, weights) -> np.ndarray:
    """Length (K - 1,) of the path between consecutive cluster times.

    Along the spline keytraj fits through ``means`` (K, d) at ``times`` (K,) with
    ``weights`` (smoothing ``smoothing_p_``), sampled at the learner's rate: the
    path the adaptation makes of fused means, so that lengths in two scenes are
    measured alike (the spline's own smoothing cancels).
    """
    from ..spline import fit_evaluate

    times = np.asarray(times, dtype=float)
    step = 1.0 / float(getattr(model, "rate_", 100.0))
    grid = np.union1d(np.arange(times[0], times[-1], step), times)
    path = np.asarray(fit_evaluate(times, means, weights, grid, smooth=model.smoothing_p_),
                      dtype=float)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return np.diff(np.interp(times, grid, arc))


def speed_exponent(X, member_frames, relevance, dt, noise) -> float:
    """How the demonstrations' time over a stretch scales with its length: beta.

    For every interval j between consecutive dense clusters and demonstration m,
    the length ``l_{m,j}`` and the duration ``t_{m,j}`` of that stretch (members
    and their frames in each frame, weighted by the relevance). Over the intervals
    every demonstration moves along by more than ``noise``, ``y = log t`` and
    ``x = log l`` are centred over the demonstrations and over the intervals (a
    two-way fixed-effects model ``y_{m,j} = a_m + b_j + beta x_{m,j}``: ``a_m``
    takes a subject who is faster everywhere, ``b_j`` the stretch's own pace),
    and ``beta = sum x y / sum x^2``, clipped to [0, 1] (0: the same duration
    whatever the length; 1: the same speed). A demonstrator who covers a longer
    stretch because the part lay farther away takes longer, by this law.

    Parameters
    ----------
    X : ndarray (F, M, K, d)
        Members in every frame.
    member_frames : ndarray (F, M, K) int
    relevance : ndarray (K, F)
    dt : float
    noise : float
        Lengths below this (position units) are tremor, not motion.

    Returns
    -------
    float
        0 when no interval varies in length.
    """
    r = 0.5 * (relevance[1:] + relevance[:-1]).T[:, None, :]         # (F, 1, K-1)
    length = np.sum(r * np.linalg.norm(np.diff(X, axis=2), axis=-1), axis=0)      # (M, K-1)
    duration = np.sum(r * np.diff(member_frames, axis=2) * dt, axis=0)
    ok = np.all((length > noise) & (duration > 0), axis=0)
    if np.count_nonzero(ok) < 2:
        return 0.0
    x = np.log(length[:, ok])
    y = np.log(duration[:, ok])
    x = x - x.mean(axis=0) - x.mean(axis=1, keepdims=True) + x.mean()
    y = y - y.mean(axis=0) - y.mean(axis=1, keepdims=True) + y.mean()
    sxx = float(np.sum(x * x))
    return float(np.clip(np.sum(x * y) / sxx, 0.0, 1.0)) if sxx > 0 else 0.0


# ----------------------------------------------------------------------------- fitting
#: Spacing (s) of the dense clusters the frame model uses when task frames are given.
DENSE_SPACING = 0.05


def _clusters(model, dense):
    """The clusters the frame model is built on: (points, frames, valid, times, weights).

    Without task frames, the learner's own clusters. With task frames
    (``dense=True``, ``"dtw"`` correspondence only), clusters every
    :data:`DENSE_SPACING` seconds of the reference, each demonstration's member the
    frame its DTW path matches there (:func:`keytraj.correspondence.matched_frames`),
    timed and weighted by interpolating the learner's cluster times and weights.
    keytraj's key points are sparse where the motion is slow (the start of a seam
    after a stop: one cluster per 1.5 s was measured), which a new scene then
    smooths over; the dense clusters keep such corners.
    """
    kp = np.asarray(model.key_points_, dtype=float)
    valid = ~np.asarray(model.null_mask_, dtype=bool)
    times = cluster_times(model.aligned_key_times_, valid)
    weights = (np.broadcast_to(model.weights_, valid.shape) * valid).sum(axis=0)
    frames = np.asarray(model.key_point_frames_)
    if not (dense and valid.all() and getattr(model, "dtw_paths_", None) is not None
            and getattr(model, "reference_key_frames_", None) is not None):
        return kp, frames, valid, times, weights, None
    from ..correspondence import matched_frames

    L = int(model.reference_length_)
    step = max(1.0, DENSE_SPACING / float(model.dt_))
    ref_kf = np.asarray(model.reference_key_frames_, dtype=float)
    grid = np.arange(0.0, L - 1, step)
    near = np.abs(grid[:, None] - ref_kf[None, :]).min(axis=1) < step / 2
    u = np.unique(np.concatenate([grid[~near], [L - 1.0], ref_kf]))
    ui = np.clip(np.round(u).astype(int), 0, L - 1)
    dense_frames = np.stack([
        np.clip(np.round(matched_frames(p, L)[ui]).astype(np.int64), 0, len(x) - 1)
        for p, x in zip(model.dtw_paths_, model.demonstrations_)])
    dense_frames = np.maximum.accumulate(dense_frames, axis=1)
    points = np.stack([np.asarray(x)[f] for x, f in zip(model.demonstrations_, dense_frames)])
    order = np.argsort(ref_kf, kind="stable")
    t_dense = np.interp(u, ref_kf[order], times[order])
    w_dense = np.interp(t_dense, times[order], weights[order]) * (times.size / u.size)
    return (points, dense_frames, np.ones(dense_frames.shape, dtype=bool), t_dense,
            w_dense, u)


def default_frames(key_points, valid, layout):
    """The world, start and goal frames: (M, 3, d+1, d+1) poses.

    The world is the identity; start and goal are translations to the first and
    the last valid key point of each demonstration.
    """
    P = key_points[..., layout.position]
    M, K, d = P.shape
    poses = np.zeros((M, 3, d + 1, d + 1))
    poses[..., :d, :d] = np.eye(d)
    poses[..., d, d] = 1.0
    for m in range(M):
        ok = np.flatnonzero(valid[m])
        poses[m, 1, :d, d] = P[m, ok[0]]
        poses[m, 2, :d, d] = P[m, ok[-1]]
    return poses


def check_task_frames(frames, n_demos, layout):
    """Validate ``fit(frames=...)``: ``{name: (M, 4, 4) or M poses}`` -> (names, (M, F, 4, 4))."""
    if frames is None:
        return (), np.zeros((n_demos, 0, 4, 4))
    if not hasattr(frames, "items"):
        raise TypeError("frames should be a dict {frame name: one pose per demonstration}, "
                        f"got {type(frames).__name__}.")
    if not layout.xyz:
        raise ValueError("frames need the position columns x, y, z; this model's position "
                         f"columns are {layout.position.tolist()} (by index).")
    names, poses = [], []
    for name, value in frames.items():
        name = str(name)
        if not name or name.lower() in _fr.RESERVED_FRAMES:
            raise ValueError(f"frames: name {name!r} is reserved or empty; keytraj defines "
                             "'world', 'start' and 'goal' itself.")
        seq = list(value) if not isinstance(value, np.ndarray) else list(value)
        if len(seq) != n_demos:
            raise ValueError(f"frames[{name!r}] should hold one pose per demonstration "
                             f"({n_demos}), got {len(seq)}.")
        poses.append(np.stack([_fr.as_pose(p, f"frames[{name!r}][{m}]")
                               for m, p in enumerate(seq)]))
        names.append(name)
    return tuple(names), np.stack(poses, axis=1)


def fit_tube_and_frames(model, frames=None):
    """What ``fit`` adds at its end: the tube, and the frame model when frames are given.

    Without ``frames`` only ``covariance_`` and ``std_`` are set (the world tube,
    :func:`keytraj.adaptation.tube.world_tube`); :func:`fit_frame_model` runs
    otherwise. Nothing the pipeline computed changes.
    """
    if frames is None:
        for name in FRAME_ATTRIBUTES + ("frame_names_", "position_floor_", "rotation_floor_",
                                        "frame_dense_", "frame_speed_exponent_"):
            if hasattr(model, name):        # a refit drops the previous frame model
                delattr(model, name)
        model.covariance_, model.std_ = world_tube(
            np.asarray(model.key_points_, dtype=float),
            ~np.asarray(model.null_mask_, dtype=bool), model.aligned_key_times_, model.time_)
        return model
    return fit_frame_model(model, frames)


def fit_frame_model(model, frames=None):
    """Compute the frame model and the tube of a fitted learner; set them on ``model``.

    Reads ``key_points_``, ``null_mask_``, ``aligned_key_times_``, ``weights_``,
    ``columns_`` and ``time_``; changes nothing the pipeline computed.

    Parameters
    ----------
    model : TrajectoryLearner
        Fitted (this runs at the end of ``fit``).
    frames : dict, optional
        ``{name: M poses}``, each pose a 4x4 matrix, ``(x, y, z, roll, pitch, yaw)``
        or ``(x, y, z, qw, qx, qy, qz)``, in the order of the demonstrations.

    Sets
    ----
    frame_names_ : tuple of str (F,)
        ``("world", "start", "goal", *task frames)``.
    frame_poses_ : ndarray (M, F, d+1, d+1)
        The demonstrated poses (start and goal: translations only).
    frame_means_, frame_covariances_ : ndarray (F, K, d), (F, K, d, d)
        Position statistics in each frame (regularised, see the module docstring).
    frame_rotations_, frame_rotation_covariances_ : ndarray (F, K, 3, 3)
        Orientation statistics (absent without orientation columns).
    frame_relevance_ : ndarray (K, F)
    frame_key_times_ : ndarray (K,)
        Cluster times (s); ``frame_key_weights_`` (K,) the spline weights of the
        clusters (``weights_`` times the number of valid members).
    position_floor_, rotation_floor_ : float
        The floors s^2 (position units^2, rad^2).
    covariance_, std_ : ndarray (n, D, D), (n, D)
        The world tube (:func:`keytraj.adaptation.tube.world_tube`).
    """
    layout = column_layout(model.columns_)
    M = len(model.key_points_)
    model.covariance_, model.std_ = world_tube(
        np.asarray(model.key_points_, dtype=float), ~np.asarray(model.null_mask_, dtype=bool),
        model.aligned_key_times_, model.time_)
    names, user = check_task_frames(frames, M, layout)
    kp, key_frames, valid, times, weights, u = _clusters(model, dense=user.shape[1] > 0)
    P = kp[..., layout.position]
    d = P.shape[-1]
    poses = default_frames(kp, valid, layout)
    if user.shape[1]:
        poses = np.concatenate([poses, user], axis=1)
    model.frame_names_ = ("world", "start", "goal") + names
    model.frame_poses_ = poses
    model.frame_speed_exponent_ = 0.0
    if hasattr(model, "frame_key_lengths_"):
        del model.frame_key_lengths_
    snap = u is not None and getattr(model, "reference_warped_", None) is not None
    if snap:
        X, member_frames, progress = frame_aligned_members(model, u, poses, layout)
    else:
        X = _in_frames(P, poses)                                 # (F, M, K, d)
    mean, cov_ml, count = cluster_statistics(X, valid, ddof=0)
    ok = (count >= 2) & np.isfinite(times)
    span = np.nanmax(P.reshape(-1, d), axis=0) - np.nanmin(P.reshape(-1, d), axis=0)
    scale = float(np.linalg.norm(span)) or 1.0
    cov, s2 = _regularised(cov_ml, count, ok, scale)
    model.frame_means_ = mean[:, ok]
    model.frame_covariances_ = cov[:, ok]
    model.position_floor_ = s2
    for name in ("frame_rotations_", "frame_rotation_covariances_", "rotation_floor_"):
        if hasattr(model, name):    # a refit without orientation keeps none
            delattr(model, name)
    if layout.orientation is not None:
        Rframe = np.eye(3) * np.ones(poses.shape[:2] + (1, 1))
        if d == 3:
            Rframe = poses[..., :3, :3]
        if snap:
            rows = np.stack([np.asarray(model.demonstrations_[m])[member_frames[:, m]]
                             for m in range(M)], axis=1)             # (F, M, K, D)
            Rm = rotations_of(rows, layout)                           # (F, M, K, 3, 3)
            Rf = np.einsum("mfji,fmkjl->fmkil", Rframe, Rm)
        else:
            # the same members in every frame: frames of equal rotations (the world,
            # start and goal frames) have equal statistics, computed once
            first = [next(g for g in range(f + 1) if np.array_equal(Rframe[:, g], Rframe[:, f]))
                     for f in range(Rframe.shape[1])]
            uniq = sorted(set(first))
            Rm = rotations_of(kp, layout)                             # (M, K, 3, 3)
            Rf = np.einsum("mfji,mkjl->fmkil", Rframe[:, uniq],
                           np.where(valid[..., None, None], Rm, np.eye(3)))
        rmean, res = _karcher_members(Rf, valid)
        if not snap:
            back = [uniq.index(g) for g in first]
            rmean, res = rmean[back], res[back]
        _, rcov_ml, _ = cluster_statistics(res, valid, ddof=0)
        # the residuals are centred on the Karcher mean already: recentre is a no-op
        rcov, r2 = _regularised(rcov_ml, count, ok, np.pi)
        model.frame_rotations_ = rmean[:, ok]
        model.frame_rotation_covariances_ = rcov[:, ok]
        model.rotation_floor_ = r2
    model.frame_relevance_ = pose_relevance(
        cov[:, ok], s2, getattr(model, "frame_rotation_covariances_", None),
        getattr(model, "rotation_floor_", None))
    if snap:    # every dense cluster is valid: ok is all True
        L = progress.shape[1]
        tau = fused_progress(progress, u, model.frame_relevance_)
        times = np.interp(u, np.arange(L, dtype=float), tau) * (L - 1) * float(model.dt_)
        model.frame_key_times_ = times
        scale = dense_weight_scale(model)
        centre = np.stack([mean_pose(poses[:, f]) for f in range(poses.shape[1])])
        centre_means, fused = fuse_positions(centre, mean, cov, model.frame_relevance_)
        weights = precision_weights(fused, s2, scale)
        model.frame_key_lengths_ = path_lengths(model, times, centre_means, weights)
        model.frame_speed_exponent_ = speed_exponent(   # motion: 5 times the repeatability
            X, member_frames, model.frame_relevance_, float(model.dt_), 5.0 * float(np.sqrt(s2)))
    model.frame_key_times_ = times[ok]
    model.frame_dense_ = bool(snap)
    model.frame_key_weights_ = weights[ok]
    return model


def pose_relevance(cov, position_floor, rot_cov=None, rotation_floor=None) -> np.ndarray:
    """``frame_relevance_`` (K, F): how precise each frame is at each cluster.

    ``r_{j,f} = det(S_{f,j} / s^2)^{-1/d}`` normalised over f, or with orientation
    ``(det(S_{f,j} / s^2) det(G_{f,j} / g^2))^{-1/(d+3)}``: the geometric mean of the
    precisions of the whole pose, each block in units of its floor (s^2, g^2) so
    that millimetres and radians weigh alike. A part of the task belongs to a frame
    as a whole: the frame where the position varies least and the orientation too.

    Parameters
    ----------
    cov : ndarray (F, K, d, d)
    position_floor : float
    rot_cov : ndarray (F, K, 3, 3), optional
    rotation_floor : float, optional
    """
    d = cov.shape[-1]
    logdet = np.linalg.slogdet(cov / position_floor)[1]
    n = d
    if rot_cov is not None:
        logdet = logdet + np.linalg.slogdet(rot_cov / rotation_floor)[1]
        n += 3
    logp = -logdet / n                                            # (F, K)
    prec = np.exp(logp - logp.max(axis=0))
    return (prec / prec.sum(axis=0)).T


# ----------------------------------------------------------------------------- fusion
def _orientation_relevance(model) -> np.ndarray:
    """The relevance for orientation over the frames that have their own, (K, F').

    The start and goal frames carry the world's orientation, so theirs is the world's.
    """
    names = list(model.frame_names_)
    r = np.array(model.frame_relevance_, dtype=float, copy=True)
    w = names.index("world")
    for n in ("start", "goal"):
        r[:, w] += r[:, names.index(n)]
    own = [i for i, n in enumerate(names) if n not in ("start", "goal")]
    return r[:, own]


def _fuse_rotations(Q, G, relevance, n_iter=8):
    """Weighted Karcher mean of predictions Q (F, K, 3, 3).

    With body covariances G (F, K, 3, 3), each frame's precision times its relevance
    (K, F).
    """
    Ginv = relevance.T[..., None, None] * np.linalg.inv(G)
    start = np.argmax(relevance.T, axis=0)                       # (K,)
    R = np.take_along_axis(Q, start[None, :, None, None], axis=0)[0]
    for _ in range(n_iter):
        E = np.swapaxes(R, -1, -2)[None] @ Q                     # (F, K, 3, 3)
        e = _fr.log_so3(E)                                        # (F, K, 3)
        Gt = E @ Ginv @ np.swapaxes(E, -1, -2)
        H = Gt.sum(axis=0)
        step = np.linalg.solve(H, np.einsum("fkij,fkj->ki", Gt, e)[..., None])[..., 0]
        R = R @ _fr.exp_so3(step)
        if np.max(np.abs(step), initial=0.0) < 1e-12:
            break
    E = np.swapaxes(R, -1, -2)[None] @ Q
    H = (E @ Ginv @ np.swapaxes(E, -1, -2)).sum(axis=0)
    return R, np.linalg.inv(H)


def fuse_positions(poses, means, covs, relevance):
    """The generalized product of the per-frame position Gaussians (module docstring).

    Parameters
    ----------
    poses : ndarray (F, d+1, d+1)
    means, covs : ndarray (F, K, d), (F, K, d, d)
        In each frame.
    relevance : ndarray (K, F)

    Returns
    -------
    mean, cov : ndarray (K, d), (K, d, d)
    """
    d = means.shape[-1]
    R = poses[:, :d, :d]
    t = poses[:, :d, d]
    m = np.einsum("fij,fkj->fki", R, means) + t[:, None, :]
    L = relevance.T[..., None, None] * (R[:, None] @ np.linalg.inv(covs)
                                        @ np.swapaxes(R, -1, -2)[:, None])
    cov = np.linalg.inv(L.sum(axis=0))
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    mean = np.einsum("kij,kj->ki", cov, np.einsum("fkij,fkj->ki", L, m))
    return mean, cov


def mean_pose(poses) -> np.ndarray:
    """The mean pose (d+1, d+1) of poses (M, d+1, d+1): mean translation, Karcher rotation."""
    d = poses.shape[-1] - 1
    out = np.eye(d + 1)
    out[:d, d] = poses[:, :d, d].mean(axis=0)
    if d == 3:
        out[:3, :3] = _fr.karcher_mean(poses[:, :3, :3])
    return out


def fuse_key_points(model, poses):
    """The generalized product of the per-frame Gaussians at every cluster, for ``poses``.

    Parameters
    ----------
    model : fitted learner with a frame model
    poses : ndarray (F, d+1, d+1)
        The pose of every frame of ``frame_names_`` in the new scene.

    Returns
    -------
    mean : ndarray (K, d)
    cov : ndarray (K, d, d)
    rot : ndarray (K, 3, 3) or None
    rot_cov : ndarray (K, 3, 3) or None
        Body-frame tangent covariance of ``rot``.
    """
    d = model.frame_means_.shape[-1]
    R = poses[:, :d, :d]
    mean, cov = fuse_positions(poses, model.frame_means_, model.frame_covariances_,
                               model.frame_relevance_)
    if getattr(model, "frame_rotations_", None) is None:
        return mean, cov, None, None
    # the start and goal frames have the world's orientation: counted once, as the world
    own = np.array([n not in ("start", "goal") for n in model.frame_names_])
    Rr = np.eye(3) * np.ones((poses.shape[0], 1, 1)) if d != 3 else R
    Q = Rr[own][:, None] @ model.frame_rotations_[own]
    G = model.frame_rotation_covariances_[own]
    rot, rot_cov = _fuse_rotations(Q, G, _orientation_relevance(model))
    return mean, cov, rot, rot_cov


def frame_pose_distance(demo_poses, pose, position_floor, rotation_floor):
    """How far a frame pose lies from the demonstrated ones, in standard deviations.

    The translation and the rotation (tangent vector from the demonstrated poses'
    Karcher mean) are measured separately by a Mahalanobis distance to the
    demonstrated poses' mean, with the OAS-shrunk covariance plus the model's
    floors (so a frame that never moved has the demonstrators' repeatability as
    its spread); the larger of the two is returned.

    Parameters
    ----------
    demo_poses : ndarray (M, d+1, d+1)
    pose : ndarray (d+1, d+1)
    position_floor, rotation_floor : float
        Variances added to the covariances (units^2, rad^2).

    Returns
    -------
    distance : float
    offset : float
        Distance (position units) from the demonstrated poses' mean translation.
    angle : float
        Angle (degrees) from their mean rotation.
    """
    d = pose.shape[0] - 1
    t = demo_poses[:, :d, d]
    M = t.shape[0]
    mt = t.mean(axis=0)
    ct = oas_shrink(np.cov(t.T, ddof=0).reshape(d, d), M) + position_floor * np.eye(d)
    dt = pose[:d, d] - mt
    dist_t = float(np.sqrt(dt @ np.linalg.solve(ct, dt)))
    angle, dist_r = 0.0, 0.0
    if d == 3:
        Rm = _fr.karcher_mean(demo_poses[:, :3, :3])
        res = _fr.log_so3(Rm.T @ demo_poses[:, :3, :3])
        cr = oas_shrink(np.cov(res.T, ddof=0).reshape(3, 3), M) + rotation_floor * np.eye(3)
        dr = _fr.log_so3(Rm.T @ pose[:3, :3])
        dist_r = float(np.sqrt(dr @ np.linalg.solve(cr, dr)))
        angle = float(np.rad2deg(np.linalg.norm(dr)))
    return max(dist_t, dist_r), float(np.linalg.norm(dt)), angle
