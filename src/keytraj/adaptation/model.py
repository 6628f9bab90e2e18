"""Learning in each task frame, and fusing the frames in a new scene (TP-GMM style).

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
taken from the data: the median over clusters of the spread (``tr/d``) in the
frame where the cluster varies least. That is the demonstrators' repeatability,
tremor included; no frame is trusted beyond it.

Relevance
---------
``frame_relevance_[j, f]`` is the precision of frame f at cluster j relative to
the other frames: ``det(S_{f,j})^{-1/d}``, normalised over f. A part of the task
whose members agree in the part's frame and scatter in the others belongs to the
part: the user does not segment the task.

Fusion
------
In a new scene with frame poses ``A'_f`` the prediction of frame f is
``m_f = R'_f mu_f + t'_f`` with precision ``L_f = R'_f S_f^{-1} R'_f^T``, and the
frames are fused by the product of their Gaussians,
``Sigma = (sum_f L_f)^{-1}``, ``mu = Sigma sum_f L_f m_f`` (Calinon 2016, TP-GMM).
Orientation is fused the same way on SO(3): the weighted Karcher mean of the
predictions ``Q_f = R'_f Rbar_f`` with the body precisions ``G_f^{-1}`` transported
to the current estimate. The start and goal frames carry the world's orientation,
so for orientation they are not counted beside the world (the product assumes
independent frames). Both are smooth functions of the frame poses, so moving a
frame never makes the result jump.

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
           "fuse_key_points", "frame_pose_distance", "FRAME_ATTRIBUTES"]

#: The fitted attributes :func:`fit_frame_model` sets (saved by ``model_io``).
FRAME_ATTRIBUTES = ("frame_poses_", "frame_means_", "frame_covariances_",
                    "frame_rotations_", "frame_rotation_covariances_", "frame_relevance_",
                    "frame_key_times_", "frame_key_weights_", "covariance_", "std_")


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


def _floor(cov, valid_clusters, scale):
    """The data floor s^2: median over clusters of the smallest per-frame spread tr/d."""
    d = cov.shape[-1]
    spread = np.trace(cov, axis1=-2, axis2=-1) / d          # (F, K)
    best = spread[:, valid_clusters].min(axis=0)
    s2 = float(np.median(best)) if best.size else 0.0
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


def _monotone_snap(Y, key_frames, means, band):
    """In one frame: the frame of each demonstration closest to each cluster mean, in order.

    A dynamic programme per (frame, demonstration), all at once: member j is the
    frame ``v_j`` within ``key_frames[m, j] +- band`` minimising
    ``sum_j ||Y_m(v_j) - mean_j||^2`` subject to ``v_1 <= v_2 <= ...`` (the
    demonstration is not allowed to run backwards); the first and the last
    members stay where they are.

    Parameters
    ----------
    Y : ndarray (F, M, N, d)
        The demonstrations expressed in every frame, padded with NaN to N frames.
    key_frames : ndarray (M, K) int
    means : ndarray (F, K, d)
    band : int

    Returns
    -------
    ndarray (F, M, K) int
    """
    F, M, N, d = Y.shape
    K = key_frames.shape[1]
    offs = np.arange(-band, band + 1)
    W = offs.size
    fi = np.arange(F)[:, None, None]
    mi = np.arange(M)[None, :, None]

    def row(j):
        a = key_frames[:, j][:, None] + offs[None, :]                  # (M, W)
        ok = (a >= 0) & (a < N)
        pts = Y[fi, mi, np.clip(a, 0, N - 1)[None]]                    # (F, M, W, d)
        c = np.sum((pts - means[:, j][:, None, None, :]) ** 2, axis=-1)
        c = np.where(ok[None] & np.isfinite(c), c, np.inf)
        if j in (0, K - 1):
            c = np.broadcast_to(np.where(offs == 0, 0.0, np.inf), c.shape).copy()
        return a, c

    a_prev, best = row(0)
    back = np.zeros((K, F, M, W), dtype=np.int16 if W < 2 ** 15 else np.int64)
    for j in range(1, K):
        a, c = row(j)
        run = np.minimum.accumulate(best, axis=-1)                     # best up to offset
        # argmin of the running minimum
        idx = np.broadcast_to(np.arange(W), best.shape)
        take = best <= run
        arg = np.maximum.accumulate(np.where(take & (best == run), idx, 0), axis=-1)
        # the previous member may be at most at a_j: its offset in the previous row
        lim = a - a_prev[:, :1]  # (M, W): absolute a minus the previous row's first index
        lim = np.clip(lim - 0, -1, W - 1)                              # (M, W)
        limb = np.broadcast_to(lim[None], best.shape)
        prev_best = np.where(limb >= 0, np.take_along_axis(run, np.maximum(limb, 0), -1),
                             np.inf)
        back[j] = np.take_along_axis(arg, np.maximum(limb, 0), -1)
        best = c + prev_best
        a_prev = a
    out = np.zeros((F, M, K), dtype=np.int64)
    o = np.argmin(best, axis=-1)                                       # (F, M)
    for j in range(K - 1, -1, -1):
        out[:, :, j] = key_frames[:, j][None, :] + offs[o]
        if j:
            o = np.take_along_axis(back[j], o[..., None], -1)[..., 0]
    return out


def frame_aligned_members(model, u, poses, layout, *, band=0.25):
    """Cluster members found by keytraj's DTW run in each frame.

    keytraj's correspondences come from DTW in the world. When a part moves and
    turns from one demonstration to the next, the demonstrations differ in the
    world by more than their shape, and the world alignment can be off by a second
    or more (measured: 1.45 s on four noise-free copies of one curve on a part
    turned by +-15 deg). In each frame f, every demonstration expressed in f is
    aligned (:func:`keytraj.dtw.dtw`, eq. 4 on the positions) to the re-timed
    reference X_y,warped expressed in f, so that the members of cluster j in frame
    f are the frames matched to reference frame ``u_j``.

    Returns
    -------
    X : ndarray (F, M, K, d)
        Positions of the members in each frame.
    frames : ndarray (F, M, K) int
    """
    from ..correspondence import matched_frames
    from ..dtw import dtw

    demos = model.demonstrations_
    M, F = len(demos), poses.shape[1]
    L = int(model.reference_length_)
    ref_w = np.asarray(model.reference_warped_)[:, layout.position]
    y = int(model.reference_)
    ui = np.clip(np.round(u).astype(int), 0, L - 1)
    d = layout.position.size
    X = np.empty((F, M, ui.size, d))
    idx = np.empty((F, M, ui.size), dtype=np.int64)
    for f in range(F):
        ref = _in_frames(ref_w[None], poses[y:y + 1, f:f + 1])[0, 0]
        for m, x in enumerate(demos):
            xf = _in_frames(np.asarray(x)[None][..., layout.position], poses[m:m + 1, f:f + 1])[0, 0]
            _, path = dtw(np.ascontiguousarray(ref), np.ascontiguousarray(xf), band=band,
                          max_cells=getattr(model, "dtw_max_cells", None))
            v = np.clip(np.round(matched_frames(path, L)[ui]).astype(np.int64), 0, len(x) - 1)
            idx[f, m] = np.maximum.accumulate(v)
            X[f, m] = xf[idx[f, m]]
    return X, idx


def snapped_members(demonstrations, key_frames, poses, layout, *, n_iter=3, band=0.1):
    """Cluster members re-matched in every frame by :func:`_monotone_snap`.

    keytraj's correspondences come from DTW in the world; when a part moves from
    one demonstration to the next, members of a cluster on the part can sit tens
    of mm apart along the path in the part's frame. In each frame the members are
    moved, along their own demonstration, to the frames closest to the cluster's
    mean there, ``n_iter`` times (the means re-computed each time), within
    ``band`` times the longest demonstration of their original frame.

    Returns
    -------
    X : ndarray (F, M, K, d)
        Positions of the members in each frame.
    frames : ndarray (F, M, K) int
        Their frame indices.
    """
    M = len(demonstrations)
    N = max(x.shape[0] for x in demonstrations)
    d = layout.position.size
    Pw = np.full((M, N, d), np.nan)
    for m, x in enumerate(demonstrations):
        Pw[m, :x.shape[0]] = x[:, layout.position]
    Y = _in_frames(Pw, poses)                                          # (F, M, N, d)
    F = Y.shape[0]
    idx = np.broadcast_to(key_frames[None], (F,) + key_frames.shape).copy()
    b = max(1, int(round(band * N)))
    for _ in range(int(n_iter)):
        X = np.take_along_axis(Y, idx[..., None], axis=2)
        means = X.mean(axis=1)
        new = _monotone_snap(Y, key_frames, means, b)
        if np.array_equal(new, idx):
            break
        idx = new
    return np.take_along_axis(Y, idx[..., None], axis=2), idx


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
    snap = u is not None and getattr(model, "reference_warped_", None) is not None
    if snap:
        X, member_frames = frame_aligned_members(model, u, poses, layout)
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
    prec = np.linalg.det(cov[:, ok]) ** (-1.0 / d)               # (F, K)
    model.frame_relevance_ = (prec / prec.sum(axis=0)).T
    model.frame_key_times_ = times[ok]
    model.frame_dense_ = bool(snap)
    model.frame_key_weights_ = weights[ok]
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
            Rm = rotations_of(kp, layout)                             # (M, K, 3, 3)
            Rf = np.einsum("mfji,mkjl->fmkil", Rframe,
                           np.where(valid[..., None, None], Rm, np.eye(3)))
        rmean, res = _karcher_members(Rf, valid)
        _, rcov_ml, _ = cluster_statistics(res, valid, ddof=0)
        # the residuals are centred on the Karcher mean already: recentre is a no-op
        rcov, r2 = _regularised(rcov_ml, count, ok, np.pi)
        model.frame_rotations_ = rmean[:, ok]
        model.frame_rotation_covariances_ = rcov[:, ok]
        model.rotation_floor_ = r2
    return model


# ----------------------------------------------------------------------------- fusion
def _fuse_rotations(Q, G, relevance, n_iter=8):
    """Weighted Karcher mean of predictions Q (F, K, 3, 3) with body covariances G."""
    Ginv = np.linalg.inv(G)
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


def fuse_key_points(model, poses):
    """Product of the per-frame Gaussians at every cluster, for frame poses ``poses``.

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
    t = poses[:, :d, d]
    m = np.einsum("fij,fkj->fki", R, model.frame_means_) + t[:, None, :]
    L = R[:, None] @ np.linalg.inv(model.frame_covariances_) @ np.swapaxes(R, -1, -2)[:, None]
    H = L.sum(axis=0)
    cov = np.linalg.inv(H)
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    mean = np.einsum("kij,kj->ki", cov, np.einsum("fkij,fkj->ki", L, m))
    if getattr(model, "frame_rotations_", None) is None:
        return mean, cov, None, None
    # the start and goal frames have the world's orientation: counted once, as the world
    own = np.array([n not in ("start", "goal") for n in model.frame_names_])
    Rr = np.eye(3) * np.ones((poses.shape[0], 1, 1)) if d != 3 else R
    Q = Rr[own][:, None] @ model.frame_rotations_[own]
    rot, rot_cov = _fuse_rotations(Q, model.frame_rotation_covariances_[own],
                                   model.frame_relevance_[:, own])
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
