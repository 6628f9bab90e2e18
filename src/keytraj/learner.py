"""The paper's whole pipeline (Fig. 1) as one estimator, :class:`TrajectoryLearner`.

``fit`` reads top to bottom like Fig. 1 of Vakanski et al. (2012):

1. preprocessing: resampling to a uniform rate, dropout filling, angle unwrapping,
   Gaussian smoothing (Section V-A);
2. features alpha = [x_hat, v_hat] and LBG clustering into k clusters; candidate key
   points at label transitions (Section II-B, Table I);
3. the minimum-distortion demonstration delta, eq. (1), and its pruned key points;
4. vector quantisation into Q symbols (Section III-A);
5. a Bakis HMM initialised from delta and trained by Baum-Welch (Section III-A, III-B);
6. Viterbi key points with null key points (Section III-B);
7. the most likely demonstration X_y, re-timed by the mean state durations, eq. (5);
8. banded multidimensional DTW, eqs. (3)-(4), of every demonstration against X_y,warped;
   with the default ``preset="keytraj"``, against X_y,warped refined by DBA, and the
   key-point clusters taken through that alignment (:mod:`keytraj.correspondence`)
   instead of by HMM state index;
9. cluster RMSE and weights, eqs. (6)-(7);
10. a weighted smoothing spline through all key points (Section IV-C).

Every intermediate result is kept as an attribute ending in ``_`` so that plots,
reports and baselines read them instead of recomputing.
"""
from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import correspondence as _corr
from . import dtw as _dtw
from . import hmm as _hmm
from . import lbg as _lbg
from . import preprocessing as _prep
from . import spline as _spline
from . import weighting as _weighting
from ._estimator import TrajectoryEstimator
from ._validation import InputError, KeytrajWarning, check_float, check_int, name_the_file

__all__ = ["TrajectoryLearner", "as_demonstration_arrays", "preprocess_demonstrations",
           "bounded_key_points",
           "median_rate",
           "effective_smoothing", "PAPER_STATE_DURATION", "retimed_key_times", "PRESETS",
           "TIMING_STEPS"]

#: The rows of the paper's Table II, in order; ``timings_`` uses these keys.
TIMING_STEPS = (
    "preprocessing",
    "lbg_clustering",
    "hmm_initialization",
    "hmm_training",
    "hmm_inference",
    "dtw_alignment",
    "weighting_interpolation",
)

#: The settings each ``preset`` gives the parameters left at ``None``.
#:
#: ``"paper"`` is the paper's pipeline exactly as keytraj 0.1 ran it: key points
#: grouped by HMM state index (Section III-B), timed through one DTW against the
#: re-timed X_y (Section IV-A).  ``"keytraj"``, the default, groups them through
#: the DTW alignment to a DBA-refined reference instead, adds key points at every
#: sharp turn, and bounds the gap between key points; see
#: :mod:`keytraj.correspondence` and docs/quality.md for what each change measured.
PRESETS = {
    "keytraj": {"correspondence": "dtw", "refine_iter": 3, "turn_angle": 45.0,
                "turn_radius": 0.01, "key_gap": 0.2, "timing": "median",
                "angle_weight": 0.25, "alignment_band": 0.25, "alignment_frames": 1000,
                "center": "median"},
    "paper": {"correspondence": "state", "refine_iter": 0, "turn_angle": 0.0,
              "turn_radius": 0.01, "key_gap": 0.0, "timing": "mean",
              "angle_weight": 1.0, "alignment_band": 0.1, "alignment_frames": 0,
              "center": "mean"},
}


@dataclass
class _Raw:
    time: np.ndarray
    data: np.ndarray
    columns: tuple
    source: str | None


def as_demonstration_arrays(demonstrations, *, times=None, columns=None, rate=100.0):
    """Normalise the accepted input forms to a list of (time, data, columns, source).

    Parameters
    ----------
    demonstrations : list
        Either :class:`keytraj.io.Demonstration` objects (anything with ``time``,
        ``data`` and ``columns`` attributes) or array-likes of shape (N_m, D).
    times : list of array-like, optional
        Time stamps (seconds) for plain arrays; default ``k / rate``.
    columns : sequence of str, optional
        Column names for plain arrays; default ``x0, x1, ...``.
    rate : float
        Sampling rate (Hz) assumed for plain arrays without ``times``.

    Returns
    -------
    list of _Raw
    """
    if isinstance(demonstrations, np.ndarray) and demonstrations.ndim == 2:
        raise ValueError("demonstrations should be a list of (N_m, D) arrays, got a single "
                         f"array with shape {demonstrations.shape}.")
    demos = list(demonstrations)
    if len(demos) < 2:
        raise ValueError(f"demonstrations should hold at least 2 demonstrations, got {len(demos)}.")
    if times is not None and len(times) != len(demos):
        raise ValueError(f"times should have one entry per demonstration ({len(demos)}), "
                         f"got {len(times)}.")
    out = []
    for m, d in enumerate(demos):
        if hasattr(d, "data") and hasattr(d, "time"):
            data = np.asarray(d.data, dtype=float)
            t = np.asarray(d.time, dtype=float)
            cols = tuple(d.columns)
            source = getattr(d, "source", None)
        else:
            data = np.asarray(d, dtype=float)
            if data.ndim == 1:
                data = data[:, None]
            cols = None
            source = None
            t = (np.asarray(times[m], dtype=float) if times is not None
                 else np.arange(data.shape[0]) / rate)
        if data.ndim != 2:
            raise ValueError(f"demonstrations[{m}] should be a 2-D array (N_m, D), got shape "
                             f"{data.shape}.")
        if cols is None:
            cols = (tuple(columns) if columns is not None
                    else tuple(f"x{i}" for i in range(data.shape[1])))
        if len(cols) != data.shape[1]:
            raise ValueError(f"demonstrations[{m}] has {data.shape[1]} columns but {len(cols)} "
                             "column names were given.")
        if t.shape != (data.shape[0],):
            raise ValueError(f"times of demonstrations[{m}] should have shape ({data.shape[0]},), "
                             f"got {t.shape}.")
        if np.isinf(data).any():
            raise ValueError(f"demonstrations[{m}] contains inf values.")
        out.append(_Raw(t, data, cols, source))
    first = out[0].columns
    for m, r in enumerate(out[1:], start=1):
        if r.columns != first:
            raise ValueError(f"demonstrations[{m}] has columns {list(r.columns)}, expected the "
                             f"columns of demonstrations[0], {list(first)}.")
    return out


class TrajectoryLearner(TrajectoryEstimator):
    """Learn one generalized trajectory from several demonstrations (Vakanski et al. 2012).

    Parameters
    ----------
    preset : {"keytraj", "paper"}, default "keytraj"
        Where the key-point correspondences come from, and the defaults of
        ``correspondence``, ``refine_iter``, ``turn_angle``, ``turn_radius`` and
        ``key_gap`` (see :data:`PRESETS`). ``"paper"``: by HMM state index, as in
        Section III-B, exactly as keytraj 0.1 did. ``"keytraj"``: through the DTW
        alignment to a DBA-refined reference, with key points at sharp turns.
    correspondence : {"dtw", "state"}, optional
        ``"state"``: key point j of demonstration m is the first frame of HMM state
        j (null where the state is skipped), re-timed through G_m (Section IV-A).
        ``"dtw"``: key point j of demonstration m is the frame G_m matches to key
        frame j of the (refined) reference; every cluster has M members, all at the
        average time of the demonstrations there.
    refine_iter : int, optional
        DBA updates of the reference X_y,warped before the final alignment
        (``"dtw"`` only); 0 aligns to X_y,warped itself.
    turn_angle : float, optional
        Degrees; a demonstration turning by more than this within ``turn_radius``
        of arc length gives a key point (``"dtw"`` only); 0 disables.
    turn_radius : float, optional
        Arc length of the turn test, as a fraction of the diagonal of the
        demonstrations' bounding box in the position columns.
    key_gap : float, optional
        Seconds; key points further apart in the reference get evenly spaced key
        points between them (``"dtw"`` only); 0 disables.
    rate : float, optional
        Sampling rate (Hz) of the generalized trajectory. ``None``: the median rate of
        the recordings (100 Hz for plain arrays without time stamps).
    learning_rate : float, optional, default 100
        The uniform rate (Hz) the demonstrations are resampled to for learning.
        Every frame-based default of the paper (the delay p = 20, the key-point
        separation of 20 frames, the Gaussian window of 10 and about 260 frames per
        symbol) was chosen at 100 Hz; learning at 100 Hz keeps their meaning in
        seconds whatever the tracker's rate, and the spline is then evaluated at
        ``rate``. ``None``: learn at ``rate``. Measured on the real contour data
        (417 Hz): learning at 417 Hz puts the trajectory on one demonstrator's path
        (39 mm from another's), learning at 100 Hz keeps it central (30 mm worst,
        against 31 mm for the demonstrations' own DTW mean).
    smoothing_window : int, default 10
        Length (samples) of the Gaussian smoothing window (Section V-A: "a Gaussian
        filter of length 10"); 0 or 1 disables smoothing.
    delay : int, default 20
        The velocity delay p (Section II-B; 20 frames = 200 ms at 100 Hz). Reduced,
        with a :class:`KeytrajWarning`, for demonstrations shorter than 2p + 2.
    n_clusters : int, default 64
        k, the LBG clusters for candidate key points (Section II-B).
    n_symbols : int, default 256
        Q, the codebook size of the vector quantisation (Section III-A).
    min_frames_per_symbol : int, default 250
        Q is reduced, with a warning, when the demonstrations have fewer than this
        many frames per symbol in total. The paper had about
        260 (66,000 frames, Q = 256); with many more symbols than the data support,
        demonstrations a few cm apart fall into disjoint symbols and the HMM's
        states describe one demonstration only (measured on the real contour data:
        Q = 256 at 19 frames per symbol puts the trajectory on one demonstrator's
        path, 45 mm from another's; Q = 16 keeps it central).
    lbg_epsilon : float, default 0.01
        LBG splitting perturbation, in standard deviations of each feature (Table I).
    lbg_tol : float, default 1e-3
        Relative distortion decrease that ends the Lloyd iterations of one LBG level.
    lbg_max_samples : int, default 20000
        The LBG codebooks are trained on at most about this many feature vectors
        (every s-th frame), then quantise all frames.
    min_key_point_separation : int, default 20
        Key points of X_delta closer than this many frames are pruned (Section V-A).
    n_iter : int, default 100
        Maximum Baum-Welch iterations.
    tol : float, default 1e-4
        Baum-Welch convergence threshold on the relative log-likelihood change.
    band : float, default 0.1
        Half-width of the DTW band around the normalised diagonal, as a fraction of
        the test length (Section IV-A's shape-preserving constraint). ``None`` or a
        value >= 1: unconstrained. Too narrow a band is widened with a warning.
    eps_low, eps_high : float, default 0.5 and 2.0
        epsilon_min and epsilon_max of eq. (7), in robust standard deviations of the
        clusters' RMSEs above their median (see
        :func:`keytraj.weighting.epsilon_thresholds`).
    min_weight : float, default 0.1
        Floor on the weights. Eq. (7) gives exactly 0 to every cluster with
        RMSE >= epsilon_max; such a cluster then leaves the spline unconstrained
        (it bends freely from the neighbouring clusters), while the paper's intent
        is a *loose* fit of scattered parts ("weights close to zero"). Measured on
        the synthetic panel: floor 0 gives a DTW-scaled eq. (8) sum 1-3 % above the
        best demonstration's, floor 0.1 3 % below it; corners are unchanged.
    smooth : float, default 0.975
        The smoothing parameter p of MATLAB's ``csaps`` (Section V-A: lambda =
        0.975), read at the paper's time scale; see :func:`effective_smoothing`.
    endpoint_weight : float, default 1.0
        Lower bound on the weights of the start and end key-point clusters, so that
        the trajectory starts and ends where the demonstrations do on average even
        though those clusters are scattered (eq. 7 alone would give them ~0).
    max_states : int or None, default 128
        Upper bound on N_s. X_delta's key points are pruned at
        ``min_key_point_separation`` frames; on a long or slowly demonstrated task
        that leaves more and more of them (the synthetic panel slowed down 2x: 236
        states, 4x: 633, against 97 at the paper's size; the paper had 83), and
        Baum-Welch costs O(N_s) per frame. When more than ``max_states - 1`` key
        points remain, the separation is raised to the smallest value that leaves at
        most that many (with a note in ``adaptations_``), so the cost per frame stays
        bounded. 128 leaves the paper-sized tasks untouched. ``None``: no bound.
    dtw_max_cells : int or None, default 2**24
        Cell budget of the exact banded DTW; longer alignments use the linear-cost
        coarse-to-fine solver (``max_cells`` of :func:`keytraj.dtw.dtw`). The
        default keeps the paper-sized alignments exact (5500 frames, band 0.1: 6
        million cells). ``None``: always exact (memory and time quadratic in the
        length).

    Attributes
    ----------
    columns_ : tuple of str
        The D column names.
    angle_columns_ : ndarray of int
        Indices of the columns treated as angles (roll, pitch, yaw).
    rate_ : float
        Rate (Hz) of the generalized trajectory ``time_``.
    learning_rate_ : float
        Rate (Hz) the pipeline ran at; ``dt_`` is its period.
    dt_ : float
        Sampling period (s) of ``demonstrations_`` and of every frame index below.
    demonstrations_ : list of ndarray (N_m, D)
        The preprocessed demonstrations X_m.
    features_ : list of ndarray (N_m, 2D)
        alpha_{n,m} = [x_hat, v_hat] (Section II-B).
    feature_stats_ : object
        The normalisation statistics (means, scales, delay actually used).
    delay_ : int
        The delay p actually used.
    candidate_centroids_ : ndarray (k, 2D)
        The LBG codebook of k clusters.
    candidate_labels_ : list of ndarray (N_m,)
        LBG labels l_{n,m}.
    candidate_key_points_ : list of ndarray
        Frame indices of the candidate key points K_m^LBG of every demonstration.
    distortions_ : ndarray (M,)
        Time-normalised distortion of every demonstration, eq. (1).
    delta_ : int
        Index of the minimum-distortion demonstration X_delta.
    delta_key_points_ : ndarray
        X_delta's key points after pruning; N_s = len + 1.
    n_states_ : int
        N_s.
    codebook_ : ndarray (Q, 2D)
        The vector-quantisation codebook.
    observations_ : list of ndarray (N_m,)
        Symbol sequences O_m.
    hmm_ : keytraj.hmm.BakisHMM
        The trained HMM; ``startprob_``, ``transmat_``, ``emissionprob_`` repeat its
        pi, A and B.
    state_paths_ : list of ndarray (N_m,)
        Viterbi state sequences S_m.
    state_key_frames_ : ndarray (M, N_s + 1) int
        The paper's key points (Section III-B): frame of key point j of
        demonstration m, the first frame of state j; -1 marks a null key point.
    state_null_mask_ : ndarray (M, N_s + 1) bool
        True where the state key point is null.
    state_key_points_ : ndarray (M, N_s + 1, D)
        Pose of every state key point (NaN for null key points).
    state_key_times_ : ndarray (M, N_s + 1)
        Their times (s) through the DTW alignment (K_m^DTW; NaN for null). Gen2 and
        Gen3 (:mod:`keytraj.baselines`) are built from these.
    key_point_frames_ : ndarray (M, K) int
        The key-point clusters the spline fits. ``preset="paper"``: the state key
        points (K = N_s + 1). ``"keytraj"``: the frame of demonstration m that its
        warping path matches to key frame j of the reference (never null).
    null_mask_ : ndarray (M, K) bool
        True where the key point is null (never, with ``correspondence="dtw"``).
    key_points_ : ndarray (M, K, D)
        Pose of every key point (NaN for null key points).
    state_durations_ : ndarray (M, N_s) int
        tau_{i,m}, frames spent in each state (0 where skipped).
    mean_durations_ : ndarray (N_s,)
        tau_bar_i, averaged over all demonstrations (a skipped state counts 0).
    log_likelihoods_ : ndarray (M,)
        l(m) = log P(O_m | lambda).
    reference_ : int
        y, the most likely demonstration.
    reference_key_times_ : ndarray (N_s + 1,)
        The re-timed key-point frames of eq. (5) (0-based).
    reference_time_warped_ : ndarray (N_y,)
        t_y,warped: the warped frame index of every frame of X_y.
    reference_warped_ : ndarray (L, D)
        X_y,warped sampled at frames 0..L-1.
    dtw_paths_ : list of ndarray (P_m, 2)
        Warping paths G_m as (u, v) = (reference frame, demonstration frame).
    dtw_costs_ : ndarray (M,)
    aligned_key_times_ : ndarray (M, K)
        Key-point times (s) after DTW (NaN for null key points); with
        ``correspondence="dtw"`` every member of a cluster has its cluster's time,
        non-decreasing along K.
    reference_refined_ : ndarray (L, D)
        ``"dtw"`` only: X_y,warped after ``refine_iter`` DBA updates (the average shape).
    reference_key_frames_ : ndarray (K,)
        ``"dtw"`` only: the key frames on the reference (eq. 5 key times, turns, gaps).
    turn_frames_ : ndarray
        ``"dtw"`` only: every demonstration's sharp turns, mapped onto the reference.
    cluster_centers_ : ndarray (K, D)
        ``center="median"`` only: the point the spline fits for each cluster (the
        geometric median of its members' positions, the mean of its angles).
    params_ : dict
        The preset's parameters as resolved for this fit (see :data:`PRESETS`).
    cluster_rmse_ : ndarray (K,)
        eq. (6), on normalised coordinates.
    epsilon_min_, epsilon_max_ : float
    eq7_weights_ : ndarray (K,)
        eq. (7) as written.
    weights_ : ndarray (K,)
        The weights the spline uses: eq. (7) floored at ``min_weight``, the start
        and end clusters raised to ``endpoint_weight``.
    time_ : ndarray (n,)
        Time stamps (s) of the generalized trajectory, at ``rate_``.
    trajectory_ : ndarray (L, D)
        X_gen.
    smoothing_p_ : float
        The csaps p (time in seconds) the spline used; see :func:`effective_smoothing`.
    timings_ : dict
        CPU and wall seconds of each step of Table II (keys ``TIMING_STEPS``).
    adaptations_ : list of str
        Every default that was adapted to the data (each also warned).
    sources_ : list
        The source paths of the demonstrations (None for arrays).
    """

    def __init__(self, *, preset="keytraj", correspondence=None, refine_iter=None,
                 turn_angle=None, turn_radius=None, key_gap=None, timing=None,
                 angle_weight=None, alignment_band=None, alignment_frames=None, center=None,
                 rate=None,
                 learning_rate=100.0, smoothing_window=10, delay=20, n_clusters=64,
                 n_symbols=256, min_frames_per_symbol=250, lbg_epsilon=0.01, lbg_tol=1e-3,
                 lbg_max_samples=20000,
                 min_key_point_separation=20, n_iter=100, tol=1e-4, band=0.1,
                 eps_low=0.5, eps_high=2.0, min_weight=0.1, smooth=0.975,
                 endpoint_weight=1.0, max_states=128, dtw_max_cells=2 ** 24):
        self.preset = preset
        self.correspondence = correspondence
        self.refine_iter = refine_iter
        self.turn_angle = turn_angle
        self.turn_radius = turn_radius
        self.key_gap = key_gap
        self.timing = timing
        self.angle_weight = angle_weight
        self.alignment_band = alignment_band
        self.alignment_frames = alignment_frames
        self.center = center
        self.rate = rate
        self.learning_rate = learning_rate
        self.smoothing_window = smoothing_window
        self.delay = delay
        self.n_clusters = n_clusters
        self.n_symbols = n_symbols
        self.min_frames_per_symbol = min_frames_per_symbol
        self.lbg_epsilon = lbg_epsilon
        self.lbg_tol = lbg_tol
        self.lbg_max_samples = lbg_max_samples
        self.min_key_point_separation = min_key_point_separation
        self.n_iter = n_iter
        self.tol = tol
        self.band = band
        self.eps_low = eps_low
        self.eps_high = eps_high
        self.min_weight = min_weight
        self.smooth = smooth
        self.endpoint_weight = endpoint_weight
        self.max_states = max_states
        self.dtw_max_cells = dtw_max_cells

    # ------------------------------------------------------------------ helpers
    def get_params(self):
        """Return the constructor parameters as a dict (scikit-learn style)."""
        return {k: getattr(self, k) for k in (
            "preset", "correspondence", "refine_iter", "turn_angle", "turn_radius", "key_gap",
            "timing", "angle_weight", "alignment_band", "alignment_frames", "center",
            "rate", "learning_rate", "smoothing_window", "delay", "n_clusters", "n_symbols",
            "min_frames_per_symbol", "lbg_epsilon", "lbg_tol", "lbg_max_samples",
            "min_key_point_separation", "n_iter", "tol", "band", "eps_low", "eps_high",
            "min_weight", "smooth", "endpoint_weight", "max_states", "dtw_max_cells")}

    def _validate_params(self):
        if self.preset not in PRESETS:
            raise ValueError(f"preset should be one of {sorted(PRESETS)}, got {self.preset!r}.")
        resolved = dict(PRESETS[self.preset])
        for name in resolved:
            if getattr(self, name) is not None:
                resolved[name] = getattr(self, name)
        if resolved["correspondence"] not in ("dtw", "state"):
            raise ValueError("correspondence should be 'dtw' or 'state', got "
                             f"{resolved['correspondence']!r}.")
        check_int(resolved["refine_iter"], "refine_iter", min_value=0)
        check_float(resolved["turn_angle"], "turn_angle", min_value=0.0, max_value=180.0)
        check_float(resolved["turn_radius"], "turn_radius", min_value=0.0, min_inclusive=False)
        check_float(resolved["key_gap"], "key_gap", min_value=0.0)
        check_float(resolved["angle_weight"], "angle_weight", min_value=0.0,
                    min_inclusive=False)
        check_float(resolved["alignment_band"], "alignment_band", min_value=0.0)
        check_int(resolved["alignment_frames"], "alignment_frames", min_value=0)
        if resolved["center"] not in ("mean", "median"):
            raise ValueError(f"center should be 'mean' or 'median', got {resolved['center']!r}.")
        if resolved["timing"] not in ("mean", "median"):
            raise ValueError(f"timing should be 'mean' or 'median', got {resolved['timing']!r}.")
        self.params_ = resolved
        if self.rate is not None:
            check_float(self.rate, "rate", min_value=0.0, min_inclusive=False)
        if self.learning_rate is not None:
            check_float(self.learning_rate, "learning_rate", min_value=0.0,
                        min_inclusive=False)
        check_int(self.smoothing_window, "smoothing_window", min_value=0)
        check_int(self.delay, "delay", min_value=1)
        check_int(self.n_clusters, "n_clusters", min_value=2)
        check_int(self.n_symbols, "n_symbols", min_value=2)
        check_int(self.min_frames_per_symbol, "min_frames_per_symbol", min_value=1)
        check_float(self.lbg_epsilon, "lbg_epsilon", min_value=0.0, min_inclusive=False)
        check_float(self.lbg_tol, "lbg_tol", min_value=0.0)
        check_int(self.lbg_max_samples, "lbg_max_samples", min_value=100)
        check_int(self.min_key_point_separation, "min_key_point_separation", min_value=0)
        check_int(self.n_iter, "n_iter", min_value=1)
        check_float(self.tol, "tol", min_value=0.0)
        if self.band is not None:
            check_float(self.band, "band", min_value=0.0)
        check_float(self.eps_low, "eps_low")
        check_float(self.eps_high, "eps_high")
        if self.eps_high < self.eps_low:
            raise ValueError(f"eps_high={self.eps_high} should be >= eps_low={self.eps_low}.")
        check_float(self.smooth, "smooth", min_value=0.0, max_value=1.0, min_inclusive=False)
        check_float(self.endpoint_weight, "endpoint_weight", min_value=0.0)
        check_float(self.min_weight, "min_weight", min_value=0.0, max_value=1.0)
        if self.max_states is not None:
            check_int(self.max_states, "max_states", min_value=2)
        if self.dtw_max_cells is not None:
            check_int(self.dtw_max_cells, "dtw_max_cells", min_value=1)

    def _adapt(self, message):
        self.adaptations_.append(message)
        warnings.warn(message, KeytrajWarning, stacklevel=3)

    # ---------------------------------------------------------------------- fit
    def fit(self, demonstrations, *, times=None, columns=None, frames=None):
        """Learn the generalized trajectory.

        Parameters
        ----------
        demonstrations : list of Demonstration or list of array-like (N_m, D)
            At least two demonstrations with the same columns. NaN rows are dropouts
            and are interpolated.
        times : list of array-like (N_m,), optional
            Time stamps in seconds for plain arrays.
        columns : sequence of str, optional
            Column names for plain arrays; ``roll``, ``pitch``, ``yaw`` are angles.
        frames : dict, optional
            Task frames: ``{name: one pose per demonstration}`` (4x4, or ``x, y, z,
            roll, pitch, yaw``, or ``x, y, z, qw, qx, qy, qz``), for :meth:`adapt`;
            see :mod:`keytraj.adaptation`. The trajectory does not depend on them.

        Returns
        -------
        self
        """
        self._validate_params()
        self.adaptations_ = []
        self.timings_ = {}
        raw = as_demonstration_arrays(demonstrations, times=times, columns=columns,
                                      rate=100.0 if self.rate is None else self.rate)
        with self._timed("preprocessing"):
            try:
                self._preprocess(raw)
            except ValueError as exc:  # deep checks say X_list[m]: name the file
                raise name_the_file(exc, [r.source for r in raw]) from None
        with self._timed("lbg_clustering"):
            self._cluster()
        with self._timed("hmm_initialization"):
            self._select_delta()
            init = self._init_hmm()
        with self._timed("hmm_training"):
            self._train_hmm(init)
        with self._timed("hmm_inference"):
            self._infer()
        with self._timed("dtw_alignment"):
            self._retime_reference()
            if self.params_["correspondence"] == "dtw":
                self._correspond()
            else:
                self._align()
        with self._timed("weighting_interpolation"):
            self._weight()
            self._interpolate()
        from .adaptation import fit_frame_model

        fit_frame_model(self, frames)   # the tube and the frame model, for adapt()
        return self

    def adapt(self, frames=None, start=None, goal=None, via=None):
        """The learned task in a new scene, through exact start, goal and via poses.

        Returns a new fitted model and leaves this one unchanged; see
        :func:`keytraj.adaptation.adapt_model` for the arguments.
        """
        from .adaptation import adapt_model

        return adapt_model(self, frames=frames, start=start, goal=goal, via=via)

    # Step 1 -----------------------------------------------------------------
    def _preprocess(self, raw):
        self.columns_ = raw[0].columns
        self.sources_ = [r.source for r in raw]
        names = [c.lower() for c in self.columns_]
        self.angle_columns_ = np.array([i for i, c in enumerate(names)
                                        if c in _prep.ANGLE_COLUMNS], dtype=int)
        self.rate_ = float(self.rate) if self.rate is not None else median_rate(raw)
        self.learning_rate_ = (float(self.learning_rate) if self.learning_rate is not None
                               else self.rate_)
        demos, _ = preprocess_demonstrations(raw, rate=self.learning_rate_,
                                             smoothing_window=self.smoothing_window)
        self.dt_ = 1.0 / self.learning_rate_
        shortest = min(d.shape[0] for d in demos)
        p = int(self.delay)
        if shortest < 2 * p + 2:
            p_new = max(1, (shortest - 2) // 2)
            self._adapt(f"delay p={p} is too long for the shortest demonstration "
                        f"({shortest} frames); using p={p_new}.")
            p = p_new
        self.delay_ = p
        self.demonstrations_ = demos
        self.lengths_ = np.array([d.shape[0] for d in demos])
        self.times_ = [np.arange(n) * self.dt_ for n in self.lengths_]
        self.features_, self.feature_stats_ = _prep.features(demos, self.times_, p=p)
        self.position_mean_ = np.asarray(self.feature_stats_.position_mean, dtype=float)
        self.position_scale_ = np.asarray(self.feature_stats_.position_scale, dtype=float)

    def _normalized(self, x):
        return (x - self.position_mean_) / self.position_scale_

    # Step 2 -----------------------------------------------------------------
    def _cluster(self):
        """LBG codebooks of k and Q centroids on alpha, and the labels of every frame.

        One LBG run to max(k, Q) serves both codebooks: LBG doubles 1, 2, 4, ...,
        so the run to Q = 256 passes through the exact 64-centroid codebook (see
        :func:`keytraj.lbg.lbg`, ``keep``); a smaller size that is not a power of two
        gets a run of its own. The codebooks are trained on every s-th
        frame, s = ceil(sum N_m / lbg_max_samples), and then quantise every frame:
        at 100 Hz after smoothing, neighbouring frames are nearly equal, and this
        keeps the clustering cost bounded on long recordings.
        """
        U = np.concatenate(self.features_, axis=0)
        k, q = int(self.n_clusters), int(self.n_symbols)
        supported = U.shape[0] // int(self.min_frames_per_symbol)
        if q > supported:
            q_new = max(2, supported)
            self._adapt(f"n_symbols Q={q} is more than {U.shape[0]} frames support at "
                        f"{self.min_frames_per_symbol} frames per symbol (the paper: about "
                        f"260); using Q={q_new}.")
            q = q_new
        stride = max(1, -(-U.shape[0] // int(self.lbg_max_samples)))
        self.lbg_stride_ = stride
        big, small = max(k, q), min(k, q)
        train = np.ascontiguousarray(U[::stride])
        opts = dict(epsilon=self.lbg_epsilon, tol=self.lbg_tol)
        if small & (small - 1) == 0 or small == big:
            # LBG doubles 1, 2, 4, ...: the run to `big` passes through `small` exactly
            res = _lbg.lbg(train, big, keep=(small,), **opts)
            # the data may support fewer clusters than asked: then the whole codebook serves
            cent_small = res.codebooks[small][0] if small in res.codebooks else res.centroids
        else:  # a size that is not a power of two is never passed on the way
            res = _lbg.lbg(train, big, **opts)
            cent_small = _lbg.lbg(train, small, **opts).centroids
        cent_large = res.centroids
        if res.n_clusters < big:
            self.adaptations_.append(f"codebook reduced to {res.n_clusters} symbols: the data "
                                     "has too few distinct feature vectors.")
        if k <= q:
            self.candidate_centroids_, self.codebook_ = cent_small, cent_large
        else:
            self.candidate_centroids_, self.codebook_ = cent_large, cent_small
        splits = np.cumsum(self.lengths_)[:-1]
        cand_labels = _lbg.quantize(U, self.candidate_centroids_)
        obs = _lbg.quantize(U, self.codebook_)
        self.candidate_labels_ = np.split(cand_labels, splits)
        self.observations_ = [np.ascontiguousarray(o, dtype=np.int64)
                              for o in np.split(obs, splits)]
        self.n_symbols_ = int(self.codebook_.shape[0])
        self.candidate_key_points_ = [_lbg.label_transitions(lab)
                                      for lab in self.candidate_labels_]

    # Step 3 -----------------------------------------------------------------
    def _select_delta(self):
        """eq. (1): the demonstration best described by its LBG labels."""
        self.distortions_ = np.array([
            float(np.mean(np.sum((a - self.candidate_centroids_[lab]) ** 2, axis=1)))
            for a, lab in zip(self.features_, self.candidate_labels_)])
        self.delta_ = int(np.argmin(self.distortions_))
        kp, sep = bounded_key_points(self.candidate_key_points_[self.delta_],
                                     self.min_key_point_separation,
                                     int(self.lengths_[self.delta_]), self.max_states)
        self.key_point_separation_ = sep
        if sep != self.min_key_point_separation:
            self.adaptations_.append(
                f"N_s bounded at max_states={self.max_states}: X_delta's key points were "
                f"pruned at {sep} frames instead of {self.min_key_point_separation}.")
        if kp.size == 0:
            n = int(self.lengths_[self.delta_])
            kp = np.array([n // 2])
            self._adapt("the minimum-distortion demonstration has no candidate key points; "
                        "splitting it into 2 states.")
        self.delta_key_points_ = kp
        self.n_states_ = int(kp.size + 1)

    def _init_hmm(self):
        """Section III-A: A, B and pi from the segments of X_delta."""
        n = int(self.lengths_[self.delta_])
        bounds = np.concatenate([[0], self.delta_key_points_, [n]])
        durations = np.diff(bounds)
        obs = self.observations_[self.delta_]
        counts = np.zeros((self.n_states_, self.n_symbols_))
        for i in range(self.n_states_):
            counts[i] = np.bincount(obs[bounds[i]:bounds[i + 1]], minlength=self.n_symbols_)
        return _hmm.bakis_init_from_durations(durations, counts)

    # Step 4 -----------------------------------------------------------------
    def _train_hmm(self, init):
        from . import _warmup

        _warmup.wait()      # a first run's compiling child (keytraj._warmup), if any
        startprob, transmat, emissionprob = init
        self.hmm_ = _hmm.BakisHMM(self.n_states_, self.n_symbols_, n_iter=self.n_iter,
                                  tol=self.tol)
        self.hmm_.fit(self.observations_, startprob=startprob, transmat=transmat,
                      emissionprob=emissionprob)
        self.startprob_ = self.hmm_.startprob_
        self.transmat_ = self.hmm_.transmat_
        self.emissionprob_ = self.hmm_.emissionprob_

    # Step 5 -----------------------------------------------------------------
    def _infer(self):
        """Section III-B: Viterbi key points, null key points, log-likelihoods."""
        self.state_paths_ = self.hmm_.decode(self.observations_)
        self.log_likelihoods_ = np.asarray(self.hmm_.score_samples(self.observations_))
        ns, m_count = self.n_states_, len(self.state_paths_)
        frames = np.full((m_count, ns + 1), -1, dtype=np.int64)
        durations = np.zeros((m_count, ns), dtype=np.int64)
        for m, path in enumerate(self.state_paths_):
            frames[m] = key_point_frames(path, ns)
            durations[m] = np.bincount(path, minlength=ns)[:ns]
        self.state_key_frames_ = frames
        self.state_null_mask_ = frames < 0
        self.state_durations_ = durations
        D = self.demonstrations_[0].shape[1]
        kps = np.full((m_count, ns + 1, D), np.nan)
        for m in range(m_count):
            ok = ~self.state_null_mask_[m]
            kps[m, ok] = self.demonstrations_[m][frames[m, ok]]
        self.state_key_points_ = kps
        # the paper's key points; _correspond replaces them with the DTW clusters
        self.key_point_frames_ = frames
        self.null_mask_ = self.state_null_mask_
        self.key_points_ = kps
        self.reference_ = int(np.argmax(self.log_likelihoods_))

    # Step 6 -----------------------------------------------------------------
    def _retime_reference(self):
        """eq. (5): re-time X_y by the mean state durations into X_y,warped."""
        # tau_bar_i over ALL demonstrations, a skipped state counting 0 frames: then
        # sum_i tau_bar_i is exactly the mean demonstration length (the paper: 5522
        # against 5519). Averaging only over the demonstrations that visit a state
        # inflates the length by the skipped states' durations (30 % on short demos).
        self.mean_durations_ = self.state_durations_.mean(axis=0)
        key_times, L = retimed_key_times(self.mean_durations_)
        self.reference_key_times_ = key_times
        self.reference_length_ = L
        y = self.reference_
        frames = self.state_key_frames_[y]
        ok = frames >= 0
        anchors_f, anchors_t = frames[ok], key_times[ok]
        # np.interp needs increasing anchors; Viterbi frames are strictly increasing.
        n_y = int(self.lengths_[y])
        self.reference_time_warped_ = np.interp(np.arange(n_y), anchors_f, anchors_t)
        x_y = self.demonstrations_[y]
        u = np.arange(L, dtype=float)
        warped = np.empty((L, x_y.shape[1]))
        for d in range(x_y.shape[1]):
            warped[:, d] = np.interp(u, self.reference_time_warped_, x_y[:, d])
        self.reference_warped_ = warped

    # Step 7 -----------------------------------------------------------------
    def _dtw_all(self, reference, tests, band=None):
        """Banded DTW (eqs. 3-4) of every test against ``reference``: [(cost, path)].

        The M alignments are independent and the DTW kernels release the GIL, so
        they run on a thread per core (0.42 s -> 0.23 s on 2 cores for experiment 1).
        A band widened to admit a path is recorded in ``adaptations_``.
        """
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", KeytrajWarning)
            workers = max(1, min(len(tests), os.cpu_count() or 1))
            with ThreadPoolExecutor(max_workers=workers) as pool:
                band = self.band if band is None else band
                results = list(pool.map(lambda x: _dtw.dtw(reference, x, band=band,
                                                            max_cells=self.dtw_max_cells),
                                        tests))
        seen = set()
        for w in caught:
            if issubclass(w.category, KeytrajWarning):
                if str(w.message) not in seen:
                    seen.add(str(w.message))
                    self._adapt(f"DTW: {w.message}")
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return results

    def _align(self):
        """Section IV-A: banded DTW against X_y,warped; key points re-timed through G_m."""
        ref = np.ascontiguousarray(self._normalized(self.reference_warped_))
        tests = [np.ascontiguousarray(self._normalized(x)) for x in self.demonstrations_]
        results = self._dtw_all(ref, tests)
        aligned = np.full(self.state_key_frames_.shape, np.nan)
        for m, (x, (cost, path)) in enumerate(zip(tests, results)):
            u_of_v = _dtw.dtw_path_to_map(path, x.shape[0])
            ok = ~self.state_null_mask_[m]
            aligned[m, ok] = u_of_v[self.state_key_frames_[m, ok]] * self.dt_
        self.dtw_paths_ = [path for _, path in results]
        self.dtw_costs_ = np.asarray([cost for cost, _ in results])
        self.state_key_times_ = aligned
        self.aligned_key_times_ = aligned

    def _correspond(self):
        """keytraj's default: key-point clusters through the DTW alignment.

        X_y,warped is refined by DBA into the average shape (``reference_refined_``),
        every demonstration is aligned to it, and cluster j takes from each
        demonstration the frame its warping path matches to key frame j of the
        reference. The key frames are the eq. (5) key times of X_y,warped, every
        sharp turn of any demonstration (mapped onto the reference), and evenly
        spaced frames where they would be more than ``key_gap`` apart. A cluster's
        time is the demonstrations' median (``timing="median"``) or mean normalised
        time there times the mean duration, so key-point times never run backwards.
        See :mod:`keytraj.correspondence`.
        """
        prm = self.params_
        mean, scale = self._alignment_scale()
        L = self.reference_length_
        frames_max = int(prm["alignment_frames"])
        stride = (max(1, -(-int(self.lengths_.max()) // frames_max)) if frames_max else 1)
        ref_idx = _corr.coarse_indices(L, stride)
        idx = [_corr.coarse_indices(n, stride) for n in self.lengths_]
        tests = [np.ascontiguousarray((x[i] - mean) / scale)
                 for x, i in zip(self.demonstrations_, idx)]
        ref0 = np.ascontiguousarray((self.reference_warped_[ref_idx] - mean) / scale)
        band = prm["alignment_band"]
        refined, results, n_updates = _corr.refine_reference(
            ref0, tests, lambda r, t: self._dtw_all(r, t, band=band),
            n_iter=prm["refine_iter"])
        self.alignment_stride_ = stride
        self.reference_refined_ = np.column_stack([
            np.interp(np.arange(L, dtype=float), ref_idx, refined[:, d] * scale[d] + mean[d])
            for d in range(refined.shape[1])])
        self.refine_updates_ = int(n_updates)
        self.dtw_costs_ = np.asarray([cost for cost, _ in results])
        v_of_u = [_corr.upsample_map(_corr.matched_frames(path, ref_idx.size), ref_idx, i, L)
                  for (_, path), i in zip(results, idx)]
        self.dtw_paths_ = [_corr.map_to_path(v, int(n)) for v, n in zip(v_of_u, self.lengths_)]
        u_of_v = [_dtw.dtw_path_to_map(path, int(n))
                  for path, n in zip(self.dtw_paths_, self.lengths_)]
        if prm["timing"] == "median":
            progress = _corr.median_progress(self.dtw_paths_, self.lengths_, L)
        else:
            progress = _corr.average_progress(v_of_u, self.lengths_)
        # the paper's key points, timed through the same alignment (the baselines use them)
        st = np.full(self.state_key_frames_.shape, np.nan)
        for m, u in enumerate(u_of_v):
            ok = ~self.state_null_mask_[m]
            st[m, ok] = u[self.state_key_frames_[m, ok]] * self.dt_
        self.state_key_times_ = st

        demo_turns = [np.zeros(0, dtype=np.int64)] * len(tests)
        if prm["turn_angle"] > 0:
            pos = self._position_columns()
            X = [x[:, pos] for x in self.demonstrations_]
            lo = np.min([x.min(axis=0) for x in X], axis=0)
            hi = np.max([x.max(axis=0) for x in X], axis=0)
            radius = prm["turn_radius"] * float(np.linalg.norm(hi - lo))
            demo_turns = [_corr.turning_frames(x, radius=radius,
                                               min_angle=np.deg2rad(prm["turn_angle"]))
                          for x in X]
        turns = np.concatenate([u[t] for u, t in zip(u_of_v, demo_turns)])
        sep = max(1.0, self.min_key_point_separation / 2)
        gap = prm["key_gap"] / self.dt_
        key_frames = _corr.select_key_frames(self.reference_key_times_, turns, L,
                                             min_separation=sep, max_gap=gap)
        frames, _ = _corr.cluster_members(self.demonstrations_, v_of_u, key_frames)
        frames = _corr.snap_to_turns(frames, demo_turns, u_of_v, key_frames, window=sep)
        points = np.stack([x[f] for x, f in zip(self.demonstrations_, frames)])
        duration = (self.reference_length_ - 1) * self.dt_
        times = np.interp(key_frames, np.arange(L, dtype=float), progress) * duration
        self.reference_key_frames_ = key_frames
        self.turn_frames_ = turns
        self.key_point_frames_ = frames
        self.null_mask_ = np.zeros(frames.shape, dtype=bool)
        self.key_points_ = points
        self.aligned_key_times_ = np.broadcast_to(times, frames.shape).copy()

    def _alignment_scale(self):
        """Offset and scale (D,) of the coordinates the correspondence DTW runs on.

        The paper z-scores every dimension (eq. 4 on x_hat). That lets a dimension
        that barely varies weigh like one that carries the task: a tool's yaw
        swinging by a few degrees, z-scored, outweighs a 30 mm step between two
        strokes of a fill, and DTW then matches a stroke end to its neighbour.
        Here the position columns share one scale, the root-mean-square of their
        standard deviations, so the geometry is kept; each angle column is scaled
        to its standard deviation divided by ``angle_weight`` (a weight of 0.25).
        """
        X = np.concatenate(self.demonstrations_, axis=0)
        mean = X.mean(axis=0)
        std = X.std(axis=0)
        pos = self._position_columns()
        scale = np.empty_like(std)
        scale[pos] = np.sqrt(np.mean(std[pos] ** 2))
        ang = np.setdiff1d(np.arange(std.size), pos)
        scale[ang] = std[ang] / self.params_["angle_weight"]
        scale[~(scale > 0)] = 1.0
        return mean, scale

    def _position_columns(self):
        """Indices of the non-angle columns (all columns when every one is an angle)."""
        pos = np.setdiff1d(np.arange(len(self.columns_)), self.angle_columns_)
        return pos if pos.size else np.arange(len(self.columns_))

    # Step 8 -----------------------------------------------------------------
    def _weight(self):
        """eqs. (6)-(7) on normalised key points; null key points excluded."""
        normalized = self._normalized(self.key_points_)
        self.cluster_rmse_ = _weighting.cluster_rmse(normalized, self.null_mask_)
        self.epsilon_min_, self.epsilon_max_ = _weighting.epsilon_thresholds(
            self.cluster_rmse_, low=self.eps_low, high=self.eps_high)
        w = _weighting.weights_from_rmse(self.cluster_rmse_, self.epsilon_min_,
                                         self.epsilon_max_)
        w = np.asarray(w, dtype=float).copy()
        self.eq7_weights_ = w.copy()
        w = np.maximum(w, self.min_weight)
        w[0] = max(w[0], self.endpoint_weight)
        w[-1] = max(w[-1], self.endpoint_weight)
        self.weights_ = w

    # Step 9 -----------------------------------------------------------------
    def _interpolate(self):
        """Section IV-C: one weighted smoothing spline per dimension through all key points."""
        ok = ~self.null_mask_
        x = self.aligned_key_times_[ok]
        Y = self.key_points_[ok]
        w = np.broadcast_to(self.weights_, self.null_mask_.shape)[ok]
        if self.params_["correspondence"] == "dtw" and self.params_["center"] == "median":
            # one point per cluster, its geometric median, with the cluster's M weights
            pos = self._position_columns()
            centers = self.key_points_.mean(axis=0)
            centers[:, pos] = _corr.geometric_median(self.key_points_[:, :, pos])
            self.cluster_centers_ = centers
            M = self.key_points_.shape[0]
            x, Y, w = self.aligned_key_times_[0], centers, self.weights_ * M
        duration = (self.reference_length_ - 1) * self.dt_
        n_out = int(round(duration * self.rate_)) + 1
        self.time_ = np.arange(n_out) / self.rate_
        self.smoothing_p_ = effective_smoothing(self.smooth, duration / self.n_states_)
        self.trajectory_ = np.asarray(
            _spline.fit_evaluate(x, Y, w, self.time_, smooth=self.smoothing_p_), dtype=float)
        return self

    # ------------------------------------------------------------------ results
    def summary(self):
        """A short human-readable summary of the fit, as a string."""
        self._check_fitted()
        n_null = int(self.state_null_mask_[:, 1:-1].sum())
        how = ("through DTW to the DBA-refined reference"
               if self.params_["correspondence"] == "dtw" else "by HMM state index")
        lines = [
            f"demonstrations: {len(self.demonstrations_)} "
            f"({int(self.lengths_.min())}-{int(self.lengths_.max())} frames, "
            f"mean {self.lengths_.mean():.0f}) at {self.learning_rate_:g} Hz, "
            f"D={len(self.columns_)}",
            f"candidate key points per demo: {min(map(len, self.candidate_key_points_))}-"
            f"{max(map(len, self.candidate_key_points_))}; delta = demonstration "
            f"{self.delta_ + 1} with {self.delta_key_points_.size} key points after pruning",
            f"HMM: N_s={self.n_states_} states, Q={self.n_symbols_} symbols, "
            f"{self.hmm_.n_iter_} Baum-Welch iterations"
            + ("" if self.hmm_.converged_ else " (not converged)"),
            f"null key points: {n_null}; reference X_y = demonstration {self.reference_ + 1}",
            f"key-point clusters: {self.key_points_.shape[1]}, matched {how} "
            f"(preset {self.preset!r})",
            f"generalized trajectory: {self.trajectory_.shape[0]} samples at {self.rate_:g} Hz "
            f"({self.time_[-1]:.2f} s); weights: {np.mean(self.weights_ > 0.5):.0%} of clusters "
            "above 0.5",
        ]
        return "\n".join(lines)

    # ------------------------------------------------------------- persistence
    def save(self, path):
        """Save the fitted model; see :mod:`keytraj.model_io`."""
        from .model_io import save_model
        return save_model(self, path)

    @classmethod
    def load(cls, path):
        """Load a model written by :meth:`save`."""
        from .model_io import load_model
        return load_model(path, cls)


#: The paper's mean state duration (s): 5522 frames over N_s = 83 states at 100 Hz
#: (Section V-A), the time scale at which its lambda = 0.975 was chosen.
PAPER_STATE_DURATION = 5522 / 83 / 100.0


def effective_smoothing(smooth, state_duration):
    """csaps' p, with time in seconds, equivalent to the paper's p at our time scale.

    MATLAB's ``csaps(x, y, p)`` minimises ``p sum w (y - f)^2 + (1 - p) int f''^2 dx``,
    so its p depends on the unit of x: stretching time by a factor a divides the
    roughness term by a^3. The paper's lambda = 0.975 was tuned with time in seconds
    on demonstrations whose HMM states lasted 0.665 s on average. We keep the same
    smoothing *relative to the state duration*: time is measured in units of
    ``state_duration / PAPER_STATE_DURATION``, so

        lam_seconds = (1 - p) / p * (state_duration / 0.665) ** 3.

    On data like the paper's this is the paper's setting; on a task three times
    faster it smooths 27 times less in seconds, instead of cutting its corners (the
    synthetic panel at 30 % of its length: corner errors of 40 mm with the plain
    seconds reading, under 10 mm with this one).

    Parameters
    ----------
    smooth : float in (0, 1]
        The paper's p.
    state_duration : float
        Mean state duration (s) of this fit: the generalized duration over N_s.

    Returns
    -------
    float
        p for :func:`keytraj.spline.fit_evaluate` (time in seconds).
    """
    lam = (1.0 - smooth) / smooth * (state_duration / PAPER_STATE_DURATION) ** 3
    return 1.0 / (1.0 + lam)


#: Dropouts longer than this (s) are still interpolated, but with a warning.
LONG_DROPOUT = 0.25


def median_rate(raw):
    """The recordings' rate (Hz): 1 / the median time step of all of them together.

    Rounded to an integer when within 0.01 % of one (a tracker's 100 Hz comes out
    as 100.0000000002 from its float time stamps); 100 Hz without usable steps.
    """
    steps = np.concatenate([np.diff(np.unique(r.time)) for r in raw])
    steps = steps[steps > 0]
    rate = 1.0 / float(np.median(steps)) if steps.size else 100.0
    if abs(rate - round(rate)) < 1e-4 * rate:
        rate = float(round(rate))
    return rate


def preprocess_demonstrations(raw, *, rate=None, smoothing_window=10):
    """Step 1 of Fig. 1: unwrapping, uniform resampling, dropout filling, smoothing.

    Parameters
    ----------
    raw : list
        Output of :func:`as_demonstration_arrays` (objects with ``time``, ``data``,
        ``columns`` and ``source``).
    rate : float, optional
        Target rate (Hz); ``None``: the median rate of all recordings together,
        rounded to an integer when within 0.01 % of one.
    smoothing_window : int
        Gaussian window in samples (:func:`keytraj.preprocessing.gaussian_smooth`).

    Returns
    -------
    demos : list of ndarray (N_m, D)
    rate : float
        The rate used.

    Raises
    ------
    InputError
        Naming the demonstration's file, when its time stamps cannot be resampled
        (all equal, or a glitch that would make the uniform grid absurdly long).

    Notes
    -----
    Angle columns (roll, pitch, yaw) are unwrapped on the raw samples, *before*
    resampling, so that interpolating or averaging across a +-pi wrap cannot make 0
    out of 3.13 and -3.13; each demonstration is then shifted by whole turns to
    start within pi of the first one, so the mean over demonstrations of 3.13 and
    -3.13 is pi. Dropouts (NaN rows) are interpolated linearly; one longer than
    :data:`LONG_DROPOUT` seconds is reported with a :class:`KeytrajWarning`.
    """
    rate = median_rate(raw) if rate is None else float(rate)
    columns = raw[0].columns
    angle_idx = [i for i, c in enumerate(columns) if c.lower() in _prep.ANGLE_COLUMNS]
    demos, reference = [], None
    for m, r in enumerate(raw):
        name = r.source if r.source is not None else f"demonstrations[{m}]"
        t = np.asarray(r.time, dtype=float)
        finite_t = t[np.isfinite(t)]
        span = float(finite_t.max() - finite_t.min()) if finite_t.size else 0.0
        if span * rate > 100 * max(len(t), 1) + 1000:
            raise InputError(f"time stamps span {span:g} s for {len(t)} samples (median step "
                             f"{np.median(np.diff(finite_t)):g} s): a time stamp is probably "
                             "wrong", path=name)
        x = np.array(r.data, dtype=float)
        if angle_idx:
            x = _prep.unwrap_angles(x, columns)
        try:
            _, x = _prep.resample_uniform(t, x, rate=rate)
            gaps = _longest_gap(x)
            if gaps > LONG_DROPOUT * rate:
                warnings.warn(f"{name}: a dropout of {gaps} frames ({gaps / rate:.2f} s) was "
                              "interpolated linearly", KeytrajWarning, stacklevel=3)
            x = _prep.fill_gaps(x)
        except InputError:
            raise
        except ValueError as exc:
            raise InputError(str(exc), path=name) from None
        if angle_idx:
            x = _prep.unwrap_angles(x, columns, reference=reference)
            if reference is None:
                reference = x[0, angle_idx].copy()
        x = _prep.gaussian_smooth(x, smoothing_window)
        demos.append(np.ascontiguousarray(x))
    return demos, rate


def _longest_gap(x):
    """Length of the longest run of rows with a NaN, (N, D) -> int."""
    bad = np.isnan(x).any(axis=1)
    if not bad.any():
        return 0
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def retimed_key_times(mean_durations):
    """eq. (5): key-point times (0-based frames) from the mean state durations.

    t_kappa_1 = 0 and t_kappa_j = sum_{i<j} tau_bar_i (the paper's 1-based
    ``1 + sum`` shifted to 0-based frames); the generalized length is
    L = round(sum_i tau_bar_i) frames (at least 2), and the last key point is its
    last frame, L - 1.

    Parameters
    ----------
    mean_durations : ndarray (N_s,)
        tau_bar_i, mean frames spent in state i.

    Returns
    -------
    key_times : ndarray (N_s + 1,)
        Non-decreasing key-point frames in [0, L - 1]: a cumulative sum that passes
        L - 1 (the rounding of L, or short final states) is clipped to L - 1.
    L : int
        The generalized length in frames.
    """
    mean_durations = np.asarray(mean_durations, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(mean_durations)])
    L = max(int(round(cum[-1])), 2)
    # the end key point is the last frame of X_gen; clipping keeps the times
    # non-decreasing when the last states are short on average (most paths end
    # before reaching them)
    key_times = np.minimum(cum, L - 1)
    key_times[-1] = L - 1
    return key_times, L


def prune_key_points(key_points, min_separation, n_frames):
    """Drop key points closer than ``min_separation`` frames to the previous kept one.

    Key points closer than ``min_separation`` to the start or the end of the
    demonstration are dropped too: they would make a state of fewer frames than the
    separation asks for (Section V-A: "key points which were closer than 20 time
    frames were eliminated").

    Parameters
    ----------
    key_points : ndarray (K,) int
        Increasing frame indices.
    min_separation : int
    n_frames : int

    Returns
    -------
    ndarray (K',) int
    """
    kept = []
    last = 0
    for k in np.asarray(key_points, dtype=np.int64):
        if k - last >= min_separation and n_frames - k >= min_separation and k > 0:
            kept.append(int(k))
            last = int(k)
    return np.asarray(kept, dtype=np.int64)


def bounded_key_points(key_points, min_separation, n_frames, max_states):
    """:func:`prune_key_points` with N_s = K' + 1 at most ``max_states``.

    The separation is raised from ``min_separation`` to the smallest value (found by
    bisection) at which at most ``max_states - 1`` key points remain.

    Parameters
    ----------
    key_points : ndarray (K,) int
        Increasing candidate frame indices.
    min_separation : int
    n_frames : int
    max_states : int or None
        ``None``: no bound (plain :func:`prune_key_points`).

    Returns
    -------
    kept : ndarray (K',) int
    separation : int
        The separation used (``min_separation`` unless the bound was active).
    """
    sep = int(min_separation)
    kept = prune_key_points(key_points, sep, n_frames)
    if max_states is None or kept.size <= max_states - 1:
        return kept, sep
    lo, hi = sep, max(sep + 1, int(n_frames))      # prune(hi) keeps nothing
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if prune_key_points(key_points, mid, n_frames).size <= max_states - 1:
            hi = mid
        else:
            lo = mid
    return prune_key_points(key_points, hi, n_frames), hi


def key_point_frames(path, n_states):
    """Key points of one Viterbi path, with null key points (Section III-B).

    Key point 0 is the first frame, key point j (1 <= j < N_s) the first frame of
    state j, key point N_s the last frame. A state the path never enters gives a
    null key point, marked -1, so every demonstration has N_s + 1 indexed key points.

    Parameters
    ----------
    path : ndarray (N,) int
        Viterbi states, non-decreasing for a left-right model.
    n_states : int

    Returns
    -------
    ndarray (N_s + 1,) int
    """
    path = np.asarray(path)
    frames = np.full(n_states + 1, -1, dtype=np.int64)
    frames[0] = 0
    frames[n_states] = path.size - 1
    change = np.flatnonzero(np.diff(path) != 0) + 1
    for n in change:
        s = int(path[n])
        if 0 < s < n_states and frames[s] < 0:
            frames[s] = n
    return frames
