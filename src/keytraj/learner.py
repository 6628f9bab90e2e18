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
10. a weighted smoothing spline through all key points (Section IV-C); with the
    default preset, stopped where most demonstrations rest (:mod:`keytraj.rests`).

Each step is a function of its stage's module (``preprocessing``, ``lbg``,
``keypoints``, ``hmm``, ``correspondence``, ``rests``, ``weighting``, ``spline``); the estimator
only validates its parameters, calls them in order and keeps every intermediate
result as an attribute ending in ``_``, so that plots, reports and baselines read
them instead of recomputing.
"""
from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from . import correspondence as _corr
from . import dtw as _dtw
from . import hmm as _hmm
from . import keypoints as _kp
from . import lbg as _lbg
from . import preprocessing as _prep
from . import rests as _rests
from . import spline as _spline
from . import weighting as _weighting
from ._estimator import TrajectoryEstimator
from ._validation import (Interval, KeytrajWarning, Options, name_the_file, validate_params)

__all__ = ["TrajectoryLearner", "PRESETS", "TIMING_STEPS"]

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
#: sharp turn, bounds the gap between key points, and stops where most
#: demonstrations rest (:mod:`keytraj.rests`); see
#: :mod:`keytraj.correspondence` and docs/quality.md for what each change measured.
PRESETS = {
    "keytraj": {"correspondence": "dtw", "refine_iter": 3, "turn_angle": 45.0,
                "turn_radius": 0.01, "key_gap": 0.2, "timing": "median",
                "angle_weight": 0.25, "alignment_band": 0.25, "alignment_frames": 1000,
                "center": "median", "rest_speed": 0.04, "corner_weight": 10.0},
    "paper": {"correspondence": "state", "refine_iter": 0, "turn_angle": 0.0,
              "turn_radius": 0.01, "key_gap": 0.0, "timing": "mean",
              "angle_weight": 1.0, "alignment_band": 0.1, "alignment_frames": 0,
              "center": "mean", "rest_speed": 0.0, "corner_weight": 1.0},
}

#: The values ``"auto"`` stands for (see the parameters).
AUTO = {"delay": 20, "n_symbols": 256, "band": 0.1}

#: Parameter names of keytraj 0.2 and the names that replace them.
DEPRECATED_NAMES = {"eps_low": "epsilon_low", "eps_high": "epsilon_high",
                    "lbg_epsilon": "lbg_perturbation"}

_POSITIVE = Interval(float, 0.0, None, low_open=True)
_NON_NEGATIVE = Interval(float, 0.0, None)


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
    timing : {"median", "mean"}, optional
        ``"dtw"`` only: a cluster's time is the median or the mean over the
        demonstrations of their normalised time there, times the generalized duration.
    angle_weight : float, optional
        ``"dtw"`` only: the weight of each angle column against the positions in the
        correspondence DTW (:func:`keytraj.correspondence.alignment_scale`).
    alignment_band : float, optional
        ``"dtw"`` only: the DTW band of the correspondence alignment (as ``band``).
    alignment_frames : int, optional
        ``"dtw"`` only: the correspondence alignment runs on at most about this many
        frames per demonstration (every s-th frame), then is interpolated; 0: all.
    center : {"median", "mean"}, optional
        ``"dtw"`` only: the spline fits each cluster's geometric median (one point
        per cluster) or all its members (the paper).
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
    rest_speed : float, optional
        ``"dtw"`` only: a demonstration rests where its speed stays below this
        fraction of the task's typical speed (the median demonstration's
        75th-percentile speed) for ``rest_duration`` seconds; where more than
        ``rest_share`` of the demonstrations rest at the same place (through the
        correspondence alignment), the generalized trajectory stops there, with zero
        velocity, for the median of their rest durations (:mod:`keytraj.rests`).
        0 disables; the paper's preset has 0.
    rest_duration : float, default 0.2
        Seconds; the shortest rest.
    rest_share : float, default 0.5
        A rest is kept when more than this fraction of the demonstrations make it;
        a hesitation by fewer is not.
    corner_weight : float, optional
        ``"dtw"`` with ``center="median"`` only: the weight of a corner cluster (one
        made of the demonstrations' own sharp turns at one place,
        :func:`keytraj.correspondence.group_turns`) is multiplied by this in the
        spline, so that the smoothing does not cut the corner that every
        demonstration makes (docs/quality.md measures it).
    rate : float, optional
        Sampling rate (Hz) of the generalized trajectory. ``None``: the recordings'
        own rate, their number of samples over their duration, all recordings
        together (100 Hz for plain arrays without time stamps); a warning says when
        the recordings' rates differ by more than a factor of 2.
    learning_rate : float, optional, default 100
        The uniform rate (Hz) the demonstrations are resampled to for learning.
        Every frame-based default of the paper (the delay p = 20, the key-point
        separation of 20 frames, the Gaussian window of 10 and about 260 frames per
        symbol) was chosen at 100 Hz; learning at 100 Hz keeps their meaning in
        seconds whatever the tracker's rate, and the spline is then evaluated at
        ``rate``. ``None``: learn at ``rate`` (docs/real-data.md measures both on
        real recordings).
    smoothing_window : int, default 10
        Length (samples) of the Gaussian smoothing window (Section V-A: "a Gaussian
        filter of length 10"); 0 or 1 disables smoothing.
    delay : int or "auto", default "auto"
        The velocity delay p (Section II-B). ``"auto"``: the paper's 20 frames
        (200 ms at 100 Hz), reduced for demonstrations shorter than 2p + 2 (recorded
        in ``adaptations_``). An int is used as given, reduced with a
        :class:`KeytrajWarning` when the data are too short for it.
    n_clusters : int, default 64
        k, the LBG clusters for candidate key points (Section II-B).
    n_symbols : int or "auto", default "auto"
        Q, the codebook size of the vector quantisation (Section III-A).
        ``"auto"``: the paper's 256, fewer when the demonstrations have fewer than
        ``min_frames_per_symbol`` frames per symbol in total (recorded in
        ``adaptations_``). An int is reduced the same way, with a
        :class:`KeytrajWarning`.
    min_frames_per_symbol : int, default 250
        The frames per symbol Q must leave. The paper had about 260 (66,000 frames,
        Q = 256); with many more symbols than the data support, demonstrations a few
        cm apart fall into disjoint symbols and the HMM's states describe one
        demonstration only (docs/real-data.md).
    lbg_perturbation : float, default 0.01
        LBG's splitting perturbation epsilon of Table I, in standard deviations of
        each feature.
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
    band : float, None or "auto", default "auto"
        Half-width of the DTW band of the paper's alignment to X_y,warped
        (``correspondence="state"``), around the normalised diagonal, as a fraction
        of the test length (Section IV-A's shape-preserving constraint). ``"auto"``:
        0.1, widened where it admits no warping path (recorded in
        ``adaptations_``); a number is widened the same way with a warning; ``None``
        or a value >= 1: unconstrained.
    epsilon_low, epsilon_high : float, default 0.5 and 2.0
        epsilon_min and epsilon_max of eq. (7), in robust standard deviations of the
        clusters' RMSEs above their median (see
        :func:`keytraj.weighting.epsilon_thresholds`).
    min_weight : float, default 0.1
        Floor on the weights. Eq. (7) gives exactly 0 to every cluster with
        RMSE >= epsilon_max; such a cluster then leaves the spline unconstrained
        (it bends freely from the neighbouring clusters), while the paper's intent
        is a *loose* fit of scattered parts ("weights close to zero"; docs/quality.md
        measures the floor).
    smooth : float, default 0.975
        The smoothing parameter p of MATLAB's ``csaps`` (Section V-A: lambda =
        0.975), read at the paper's time scale; see
        :func:`keytraj.spline.effective_smoothing`.
    endpoint_weight : float, default 1.0
        Lower bound on the weights of the start and end key-point clusters, so that
        the trajectory starts and ends where the demonstrations do on average even
        though those clusters are scattered (eq. 7 alone would give them ~0).
    max_states : int or None, default 128
        Upper bound on N_s. X_delta's key points are pruned at
        ``min_key_point_separation`` frames; on a long or slowly demonstrated task
        that leaves more and more of them, and Baum-Welch costs O(N_s) per frame.
        When more than ``max_states - 1`` key points remain, the separation is raised
        to the smallest value that leaves at most that many (with a note in
        ``adaptations_``), so the cost per frame stays bounded. 128 leaves the
        paper-sized tasks untouched. ``None``: no bound.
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
    rests_ : list of keytraj.rests.Rest
        The stops of the generalized trajectory: start ``time`` and ``duration`` (s),
        the ``position`` held (D,), ``n_demonstrations`` resting there, the ``held``
        columns. Empty without rests (and always with ``preset="paper"``).
    demonstration_rests_ : list of ndarray (R_m, 2) int
        ``"dtw"`` only: the ``[start, stop)`` frames of every rest of every
        demonstration.
    rest_threshold_ : float
        ``"dtw"`` only: the rest speed (units/s) those were found with.
    corner_clusters_ : ndarray (K,) bool
        ``"dtw"`` only: the clusters made of a group of turns (corners).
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
        The csaps p (time in seconds) the spline used; see
        :func:`keytraj.spline.effective_smoothing`.
    timings_ : dict
        CPU and wall seconds of each step of Table II (keys ``TIMING_STEPS``).
    adaptations_ : list of str
        Every default that was adapted to the data; a parameter the user set and the
        data could not support is also warned about (:class:`KeytrajWarning`).
    sources_ : list
        The source paths of the demonstrations (None for arrays).
    """

    _renamed_params = DEPRECATED_NAMES

    #: Each parameter's type and range, checked by :func:`keytraj._validation.validate_params`.
    _parameter_constraints = {
        "preset": [Options(*PRESETS)],
        "correspondence": [None, Options("dtw", "state")],
        "refine_iter": [None, Interval(int, 0)],
        "turn_angle": [None, Interval(float, 0.0, 180.0)],
        "turn_radius": [None, _POSITIVE],
        "key_gap": [None, _NON_NEGATIVE],
        "timing": [None, Options("median", "mean")],
        "angle_weight": [None, _POSITIVE],
        "alignment_band": [None, _NON_NEGATIVE],
        "alignment_frames": [None, Interval(int, 0)],
        "center": [None, Options("median", "mean")],
        "rest_speed": [None, Interval(float, 0.0, 1.0)],
        "corner_weight": [None, Interval(float, 1.0, None)],
        "rest_duration": [_POSITIVE],
        "rest_share": [Interval(float, 0.0, 1.0, high_open=True)],
        "rate": [None, _POSITIVE],
        "learning_rate": [None, _POSITIVE],
        "smoothing_window": [Interval(int, 0)],
        "delay": [Options("auto"), Interval(int, 1)],
        "n_clusters": [Interval(int, 2)],
        "n_symbols": [Options("auto"), Interval(int, 2)],
        "min_frames_per_symbol": [Interval(int, 1)],
        "lbg_perturbation": [_POSITIVE],
        "lbg_tol": [_NON_NEGATIVE],
        "lbg_max_samples": [Interval(int, 100)],
        "min_key_point_separation": [Interval(int, 0)],
        "n_iter": [Interval(int, 1)],
        "tol": [_NON_NEGATIVE],
        "band": [None, Options("auto"), _NON_NEGATIVE],
        "epsilon_low": [Interval(float)],
        "epsilon_high": [Interval(float)],
        "min_weight": [Interval(float, 0.0, 1.0)],
        "smooth": [Interval(float, 0.0, 1.0, low_open=True)],
        "endpoint_weight": [_NON_NEGATIVE],
        "max_states": [None, Interval(int, 2)],
        "dtw_max_cells": [None, Interval(int, 1)],
    }

    def __init__(self, *, preset="keytraj", correspondence=None, refine_iter=None,
                 turn_angle=None, turn_radius=None, key_gap=None, timing=None,
                 angle_weight=None, alignment_band=None, alignment_frames=None, center=None,
                 rest_speed=None, rest_duration=0.2, rest_share=0.5, corner_weight=None,
                 rate=None, learning_rate=100.0, smoothing_window=10, delay="auto",
                 n_clusters=64, n_symbols="auto", min_frames_per_symbol=250,
                 lbg_perturbation=0.01, lbg_tol=1e-3, lbg_max_samples=20000,
                 min_key_point_separation=20, n_iter=100, tol=1e-4, band="auto",
                 epsilon_low=0.5, epsilon_high=2.0, min_weight=0.1, smooth=0.975,
                 endpoint_weight=1.0, max_states=128, dtw_max_cells=2 ** 24, **deprecated):
        for old in deprecated:
            if old not in DEPRECATED_NAMES:
                raise TypeError(f"TrajectoryLearner got an unexpected keyword argument "
                                f"{old!r}.")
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
        self.rest_speed = rest_speed
        self.rest_duration = rest_duration
        self.rest_share = rest_share
        self.corner_weight = corner_weight
        self.rate = rate
        self.learning_rate = learning_rate
        self.smoothing_window = smoothing_window
        self.delay = delay
        self.n_clusters = n_clusters
        self.n_symbols = n_symbols
        self.min_frames_per_symbol = min_frames_per_symbol
        self.lbg_perturbation = lbg_perturbation
        self.lbg_tol = lbg_tol
        self.lbg_max_samples = lbg_max_samples
        self.min_key_point_separation = min_key_point_separation
        self.n_iter = n_iter
        self.tol = tol
        self.band = band
        self.epsilon_low = epsilon_low
        self.epsilon_high = epsilon_high
        self.min_weight = min_weight
        self.smooth = smooth
        self.endpoint_weight = endpoint_weight
        self.max_states = max_states
        self.dtw_max_cells = dtw_max_cells
        for old, value in deprecated.items():
            warnings.warn(f"TrajectoryLearner({old}=...) is deprecated; use "
                          f"{DEPRECATED_NAMES[old]}=...", FutureWarning, stacklevel=2)
            setattr(self, DEPRECATED_NAMES[old], value)

    # ------------------------------------------------------------------ helpers
    def _validate_params(self):
        """Check every parameter (:attr:`_parameter_constraints`); resolve the preset."""
        checked = validate_params(self.get_params(), self._parameter_constraints)
        if checked["epsilon_high"] < checked["epsilon_low"]:
            raise ValueError(f"epsilon_high={checked['epsilon_high']} should be >= "
                             f"epsilon_low={checked['epsilon_low']}.")
        resolved = dict(PRESETS[self.preset])
        for name in resolved:
            if checked[name] is not None:
                resolved[name] = checked[name]
        self.params_ = resolved
        self._checked = checked

    def _adapt(self, message, *, warn=True):
        """Record an adapted default in ``adaptations_``; warn if the user had set it."""
        self.adaptations_.append(message)
        if warn:
            warnings.warn(message, KeytrajWarning, stacklevel=3)

    def _setting(self, name):
        """(value, set_by_user) of a parameter that may be ``"auto"``."""
        value = self._checked[name]
        return (AUTO[name], False) if value == "auto" else (value, True)

    def _normalized(self, x):
        return (x - self.position_mean_) / self.position_scale_

    def _align(self, band, *, user_set):
        """The banded DTW of eqs. (3)-(4), every series against one reference."""
        def align(reference, series):
            results, widened = _dtw.dtw_many(reference, series, band=band,
                                             max_cells=self.dtw_max_cells)
            for message in widened:
                if f"DTW: {message}" not in self.adaptations_:
                    self._adapt(f"DTW: {message}", warn=user_set)
            return results
        return align

    # ---------------------------------------------------------------------- fit
    def fit(self, demonstrations, *, times=None, columns=None, frames=None):
        """Learn the generalized trajectory (Fig. 1, one block per step).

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
        self.rests_ = []
        self.timings_ = {}
        raw = _prep.as_demonstration_arrays(demonstrations, times=times, columns=columns,
                                            rate=100.0 if self.rate is None else self.rate)
        with self._timed("preprocessing"):
            try:
                self._preprocess(raw)
            except ValueError as exc:  # deep checks say demonstrations[m]: name the file
                raise name_the_file(exc, [r.source for r in raw]) from None
        with self._timed("lbg_clustering"):
            self._cluster()
        with self._timed("hmm_initialization"):
            init = self._select_delta()
        with self._timed("hmm_training"):
            self._train_hmm(init)
        with self._timed("hmm_inference"):
            self._infer()
        with self._timed("dtw_alignment"):
            self._retime_reference()
            if self.params_["correspondence"] == "dtw":
                self._correspond()
            else:
                self._align_by_state()
        with self._timed("weighting_interpolation"):
            self._weight()
            self._interpolate()
        from .adaptation import fit_tube_and_frames

        fit_tube_and_frames(self, frames)   # the tube; with frames, the frame model for adapt()
        return self

    def adapt(self, frames=None, start=None, goal=None, via=None, *, timing="scaled"):
        """The learned task in a new scene, through exact start, goal and via poses.

        Returns a new fitted model and leaves this one unchanged; see
        :func:`keytraj.adaptation.adapt_model` for the arguments.
        """
        from .adaptation import adapt_model

        return adapt_model(self, frames=frames, start=start, goal=goal, via=via,
                           timing=timing)

    # Step 1: preprocessing (Section V-A) and the features alpha (Section II-B) ------
    def _preprocess(self, raw):
        self.columns_ = raw[0].columns
        self.sources_ = [r.source for r in raw]
        self.angle_columns_ = _prep.angle_columns(self.columns_)
        self.rate_ = _prep.output_rate(raw, self.rate, stacklevel=3)
        self.learning_rate_ = (float(self.learning_rate) if self.learning_rate is not None
                               else self.rate_)
        demos, _ = _prep.preprocess_demonstrations(raw, rate=self.learning_rate_,
                                                   smoothing_window=self.smoothing_window)
        self.dt_ = 1.0 / self.learning_rate_
        shortest = min(d.shape[0] for d in demos)
        delay, user_set = self._setting("delay")
        p = _prep.adapted_delay(shortest, delay)
        if p != delay:
            self._adapt(f"delay p={delay} is too long for the shortest demonstration "
                        f"({shortest} frames); using p={p}.", warn=user_set)
        self.delay_ = p
        self.demonstrations_ = demos
        self.lengths_ = np.array([d.shape[0] for d in demos])
        self.times_ = [np.arange(n) * self.dt_ for n in self.lengths_]
        self.features_, self.feature_stats_ = _prep.features(demos, self.times_, p=p)
        self.position_mean_ = np.asarray(self.feature_stats_.position_mean, dtype=float)
        self.position_scale_ = np.asarray(self.feature_stats_.position_scale, dtype=float)

    # Step 2: LBG codebooks, candidate key points, symbols (Sections II-B, III-A) ----
    def _cluster(self):
        U = np.concatenate(self.features_, axis=0)
        q, user_set = self._setting("n_symbols")
        supported = U.shape[0] // int(self.min_frames_per_symbol)
        if q > supported:
            q_new = max(2, supported)
            self._adapt(f"n_symbols Q={q} is more than {U.shape[0]} frames support at "
                        f"{self.min_frames_per_symbol} frames per symbol (the paper: about "
                        f"260); using Q={q_new}.", warn=user_set)
            q = q_new
        books = _lbg.fit_codebooks(U, self.n_clusters, q, epsilon=self.lbg_perturbation,
                                   tol=self.lbg_tol, max_samples=self.lbg_max_samples)
        if books.n_fitted < max(int(self.n_clusters), q):
            self._adapt(f"codebook reduced to {books.n_fitted} symbols: the data has too "
                        "few distinct feature vectors.", warn=False)
        self.lbg_stride_ = books.stride
        self.candidate_centroids_, self.codebook_ = books.candidates, books.symbols
        splits = np.cumsum(self.lengths_)[:-1]
        self.candidate_labels_ = np.split(_lbg.quantize(U, self.candidate_centroids_), splits)
        self.observations_ = [np.ascontiguousarray(o, dtype=np.int64)
                              for o in np.split(_lbg.quantize(U, self.codebook_), splits)]
        self.n_symbols_ = int(self.codebook_.shape[0])
        self.candidate_key_points_ = [_lbg.label_transitions(lab)
                                      for lab in self.candidate_labels_]

    # Step 3: X_delta, eq. (1), its key points, and the initial HMM (Section III-A) --
    def _select_delta(self):
        self.distortions_ = _kp.distortions(self.features_, self.candidate_centroids_,
                                            self.candidate_labels_)
        self.delta_ = int(np.argmin(self.distortions_))
        n = int(self.lengths_[self.delta_])
        kp, sep = _kp.bounded_key_points(self.candidate_key_points_[self.delta_],
                                         self.min_key_point_separation, n, self.max_states)
        self.key_point_separation_ = sep
        if sep != self.min_key_point_separation:
            self._adapt(f"N_s bounded at max_states={self.max_states}: X_delta's key points "
                        f"were pruned at {sep} frames instead of "
                        f"{self.min_key_point_separation}.", warn=False)
        if kp.size == 0:
            kp = np.array([n // 2])
            self._adapt("the minimum-distortion demonstration has no candidate key points; "
                        "splitting it into 2 states.")
        self.delta_key_points_ = kp
        self.n_states_ = int(kp.size + 1)
        durations, counts = _kp.segment_counts(self.observations_[self.delta_], kp,
                                               self.n_symbols_)
        return _hmm.bakis_init_from_durations(durations, counts)

    # Step 4: Baum-Welch (Section III-A) -----------------------------------------
    def _train_hmm(self, init):
        from ._runtime import warmup as _warmup

        _warmup.wait()      # a first run's compiling child (keytraj._runtime.warmup), if any
        startprob, transmat, emissionprob = init
        self.hmm_ = _hmm.BakisHMM(self.n_states_, self.n_symbols_, n_iter=self.n_iter,
                                  tol=self.tol)
        self.hmm_.fit(self.observations_, startprob=startprob, transmat=transmat,
                      emissionprob=emissionprob)
        self.startprob_ = self.hmm_.startprob_
        self.transmat_ = self.hmm_.transmat_
        self.emissionprob_ = self.hmm_.emissionprob_

    # Step 5: Viterbi key points, null key points, likelihoods (Section III-B) -------
    def _infer(self):
        self.state_paths_ = self.hmm_.decode(self.observations_)
        self.log_likelihoods_ = np.asarray(self.hmm_.score_samples(self.observations_))
        frames, durations, points = _kp.viterbi_key_points(
            self.state_paths_, self.n_states_, self.demonstrations_)
        self.state_key_frames_ = frames
        self.state_null_mask_ = frames < 0
        self.state_durations_ = durations
        self.state_key_points_ = points
        # the paper's key points; the DTW correspondence replaces them with its clusters
        self.key_point_frames_ = frames
        self.null_mask_ = self.state_null_mask_
        self.key_points_ = points
        self.reference_ = int(np.argmax(self.log_likelihoods_))

    # Step 6: the reference X_y,warped, eq. (5) (Section IV-A) -------------------
    def _retime_reference(self):
        y = self.reference_
        ref = _kp.retime_reference(self.state_durations_, self.state_key_frames_[y],
                                   self.demonstrations_[y])
        self.mean_durations_ = ref.mean_durations
        self.reference_key_times_ = ref.key_times
        self.reference_length_ = ref.length
        self.reference_time_warped_ = ref.time_warped
        self.reference_warped_ = ref.warped

    # Step 7: DTW alignment, eqs. (3)-(4) (Section IV-A) -------------------------
    def _align_by_state(self):
        band, user_set = self._setting("band")
        paths, costs, key_times = _corr.align_by_state(
            [np.ascontiguousarray(self._normalized(x)) for x in self.demonstrations_],
            np.ascontiguousarray(self._normalized(self.reference_warped_)),
            self.state_key_frames_, self.state_null_mask_, dt=self.dt_,
            align=self._align(band, user_set=user_set))
        self.dtw_paths_ = paths
        self.dtw_costs_ = costs
        self.state_key_times_ = key_times
        self.aligned_key_times_ = key_times

    def _correspond(self):
        prm = self.params_
        c = _corr.correspond(
            self.demonstrations_, self.reference_warped_, self.reference_key_times_,
            self.state_key_frames_, self.state_null_mask_, dt=self.dt_,
            position_columns=_prep.position_columns(self.columns_),
            align=self._align(prm["alignment_band"],
                              user_set=self.alignment_band is not None),
            angle_weight=prm["angle_weight"], alignment_frames=prm["alignment_frames"],
            refine_iter=prm["refine_iter"], timing=prm["timing"],
            turn_angle=prm["turn_angle"], turn_radius=prm["turn_radius"],
            key_gap=prm["key_gap"],
            min_separation=max(1.0, self.min_key_point_separation / 2))
        self.alignment_stride_ = c.stride
        self.reference_refined_ = c.reference_refined
        self.refine_updates_ = c.refine_updates
        self.dtw_costs_ = c.costs
        self.dtw_paths_ = c.paths
        self.state_key_times_ = c.state_key_times
        self.turn_frames_ = c.turn_frames
        c, self._duration = self._find_rests(c)
        self.reference_key_frames_ = c.key_frames
        self.key_point_frames_ = c.frames
        self.null_mask_ = np.zeros(c.frames.shape, dtype=bool)
        self.key_points_ = c.points
        self.aligned_key_times_ = c.times
        self.corner_clusters_ = c.corners

    def _find_rests(self, c):
        """Shared rests (:mod:`keytraj.rests`): key times that make room for each stop.

        Along the approach to each stop and the departure from it, clusters matched by
        the demonstrations' own time to the rest.
        """
        found = _rests.find_rests(
            self.demonstrations_, c.paths, c.reference_refined, dt=self.dt_,
            position_columns=_prep.position_columns(self.columns_),
            angle_columns=self.angle_columns_, rest_speed=self.params_["rest_speed"],
            min_duration=self.rest_duration, share=self.rest_share)
        self.demonstration_rests_ = found.demonstration_rests
        self.rest_threshold_ = found.threshold
        self.rests_, times, total = _rests.place_rests(
            found.kept, c.key_frames, c.times[0], c.progress,
            (self.reference_length_ - 1) * self.dt_, rate=self.rate_)
        c = replace(c, times=np.broadcast_to(times, c.frames.shape).copy())
        if self.rests_:
            window = _rests.APPROACH_WINDOW
            L = c.progress.size
            near = np.zeros(times.size, dtype=bool)
            for r in self.rests_:
                near |= (times >= r.time - window) & (times <= r.end + window) & \
                    ~((times > r.time) & (times < r.end))
            drop = near & ~c.corners
            frames, ref, new_times = _rests.approach_clusters(
                found.kept, self.rests_, found.u_of_v,
                [_corr.matched_frames(p, L) for p in c.paths], self.lengths_, dt=self.dt_,
                window=window, step=0.5 * max(1.0, self.min_key_point_separation / 2)
                * self.dt_, timing=(c.key_frames[~drop], times[~drop]))
            c = _corr.with_clusters(c, self.demonstrations_, frames, ref, new_times, drop)
        return c, total

    # Step 8: cluster RMSE and weights, eqs. (6)-(7) (Section IV-B) ---------------
    def _weight(self):
        w = _weighting.key_point_weights(
            self._normalized(self.key_points_), self.null_mask_,
            epsilon_low=self.epsilon_low, epsilon_high=self.epsilon_high,
            min_weight=self.min_weight, endpoint_weight=self.endpoint_weight)
        self.cluster_rmse_ = w.rmse
        self.epsilon_min_, self.epsilon_max_ = w.epsilon_min, w.epsilon_max
        self.eq7_weights_ = w.eq7
        self.weights_ = w.weights

    # Step 9: the weighted smoothing spline (Section IV-C) ------------------------
    def _interpolate(self):
        times, points, weights, mask = (self.aligned_key_times_, self.key_points_,
                                        self.weights_, self.null_mask_)
        if self.params_["correspondence"] == "dtw" and self.params_["center"] == "median":
            # one point per cluster, its geometric median, with the cluster's M weights
            self.cluster_centers_ = _corr.cluster_centers(
                points, _prep.position_columns(self.columns_))
            times, points, mask = times[0], self.cluster_centers_, None
            weights = weights * self.key_points_.shape[0]
            weights = np.where(self.corner_clusters_, weights * self.params_["corner_weight"],
                               weights)
        motion = (self.reference_length_ - 1) * self.dt_
        self.time_, self.trajectory_, self.smoothing_p_ = _spline.fit_key_points(
            times, points, weights, null_mask=mask,
            duration=self._duration if self.rests_ else motion, rate=self.rate_,
            smooth=self.smooth, n_states=self.n_states_, motion_duration=motion,
            holds=[(r.time, r.end, r.position, r.held) for r in self.rests_])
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
        rests = getattr(self, "rests_", [])
        if rests:
            lines.append(f"stops: {len(rests)} (" + "; ".join(
                f"{r.time:.2f} s for {r.duration:.2f} s, {r.n_demonstrations} of "
                f"{len(self.lengths_)} demonstrations" for r in rests) + ")")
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
