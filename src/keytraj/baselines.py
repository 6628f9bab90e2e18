"""The three methods keytraj is compared with in Section VI of the paper.

Every baseline has the interface of :class:`keytraj.learner.TrajectoryLearner`:
``fit(demonstrations) -> self`` and the learned attributes ``time_`` (L,),
``trajectory_`` (L, D), ``columns_`` and ``timings_`` (step -> (cpu_s, wall_s)).
``fit_from(learner)`` (or the class method ``from_learner(learner, **params)``)
reuses the intermediate results of an already fitted ``TrajectoryLearner`` instead
of recomputing them, which is what ``keytraj compare`` and the demo do.

Gen2, :class:`CalinonBaseline` (paper ref. [11], Fig. 13)
    The key points of the Viterbi path of the single most consistent
    demonstration X_y (``learner.reference_``, the highest log-likelihood
    l(m) = log P(O_m | lambda)), at that demonstration's own times, joined by the
    smoothing spline of :mod:`keytraj.spline` with the learner's smoothing (weights
    M, its effective p); sampled every ``dt`` over X_y's duration.  It does not generalize:
    it smooths the best demonstration.
Gen3, :class:`AsfourBaseline` (paper ref. [21])
    Only the *common* key points, the indices j that are non-null in every
    demonstration, at their DTW-aligned times ``learner.state_key_times_``
    (K_m^DTW), averaged over the demonstrations per index, joined by linear
    interpolation over the learner's ``time_``.  A key point missing from a single
    demonstration is dropped, the weakness Section VI points out.
DBA, :class:`DBABaseline` (Petitjean et al. 2011; not in the paper)
    DTW barycenter averaging: starting from the medoid demonstration, every
    demonstration is aligned to the current average by keytraj's banded DTW
    (:func:`keytraj.dtw.dtw`, on normalised positions) and each average frame is
    replaced by the mean of the samples matched to it, until the summed DTW cost
    stops decreasing.  :func:`dtw_barycenter` is the averaging itself.
GMM/GMR, :class:`GMRBaseline` (paper ref. [4], Table III, Fig. 16)
    The demonstrations are aligned by DTW against one reference demonstration
    (Table III's "DTW alignment" row), a Gaussian mixture is fitted to the
    (time, pose) samples of all aligned demonstrations (``GMM encoding``), and
    Gaussian mixture regression over time gives the trajectory (``GMR``)::

        E[x | t] = sum_k h_k(t) (mu_x,k + S_xt,k S_tt,k^-1 (t - mu_t,k)),
        h_k(t) = pi_k N(t; mu_t,k, S_tt,k) / sum_i pi_i N(t; mu_t,i, S_tt,i).

    :func:`gmr` is the NumPy implementation (responsibilities by log-sum-exp).

``BASELINES`` maps the command-line names to the classes and :func:`make_method`
builds any of them, or ``"keytraj"`` (the :class:`TrajectoryLearner`), by name.
``PAPER_LABELS`` gives the paper's names (Gen1, Gen2, Gen3) for plots and tables.
"""
from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from . import dtw as _dtw
from . import spline as _spline
from ._estimator import TrajectoryEstimator
from ._validation import KeytrajWarning, check_array, check_float, check_int
from .compare import warp_onto_reference
from .learner import TrajectoryLearner
from .preprocessing import as_demonstration_arrays

__all__ = [
    "CalinonBaseline",
    "AsfourBaseline",
    "GMRBaseline",
    "DBABaseline",
    "dtw_barycenter",
    "EXTRA_BASELINES",
    "gmr",
    "BASELINES",
    "PAPER_LABELS",
    "GMR_TIMING_STEPS",
    "make_method",
    "fit_baselines",
]

#: The rows of the paper's Table III (GMM/GMR) used as ``GMRBaseline.timings_`` keys;
#: ``gmm_model_selection`` is present only when ``n_components=None`` (BIC search).
GMR_TIMING_STEPS = ("preprocessing", "dtw_alignment", "gmm_model_selection",
                    "gmm_encoding", "gmr")

#: The learner steps (keys of ``TrajectoryLearner.timings_``) each baseline reuses.
_CALINON_REUSED = ("preprocessing", "lbg_clustering", "hmm_initialization",
                   "hmm_training", "hmm_inference")
_ASFOUR_REUSED = _CALINON_REUSED + ("dtw_alignment",)


# ---------------------------------------------------------------------------
# Shared machinery
# ---------------------------------------------------------------------------
def _check_learner(learner, needed, who):
    """Raise ``ValueError`` unless ``learner`` carries the fitted attributes ``needed``."""
    missing = [a for a in needed if not hasattr(learner, a)]
    if missing:
        raise ValueError(f"learner should be a fitted TrajectoryLearner for {who}, got "
                         f"{type(learner).__name__} without the attribute(s) "
                         f"{', '.join(missing)}; call its fit first.")


def _reused_timings(learner, steps):
    timings = getattr(learner, "timings_", {}) or {}
    return {s: tuple(timings[s]) for s in steps if s in timings}


class _FromLearner(TrajectoryEstimator):
    """Baselines built on a fitted learner: ``fit`` fits one, ``fit_from`` reuses one."""

    _needed: tuple = ()

    def _make_learner(self):
        if self.learner_params is not None and not isinstance(self.learner_params, dict):
            raise TypeError(f"learner_params should be a dict of TrajectoryLearner "
                            f"parameters or None, got {type(self.learner_params).__name__}.")
        return TrajectoryLearner(**(self.learner_params or {}))

    def fit(self, demonstrations, *, times=None, columns=None):
        """Fit a :class:`TrajectoryLearner` (``learner_params``) then :meth:`fit_from` it.

        Parameters
        ----------
        demonstrations : list of Demonstration or list of array-like (N_m, D)
            As in :meth:`TrajectoryLearner.fit`.
        times : list of array-like (N_m,), optional
        columns : sequence of str, optional

        Returns
        -------
        self
        """
        learner = self._make_learner().fit(demonstrations, times=times, columns=columns)
        return self.fit_from(learner)

    @classmethod
    def from_learner(cls, learner, **params):
        """``cls(**params).fit_from(learner)``."""
        return cls(**params).fit_from(learner)


# ---------------------------------------------------------------------------
# Gen2: Calinon and Billard [11]
# ---------------------------------------------------------------------------
class CalinonBaseline(_FromLearner):
    """Gen2: a smoothing spline through the key points of the best demonstration ([11]).

    Parameters
    ----------
    smooth : float, optional
        Smoothing parameter p of :func:`keytraj.spline.fit_evaluate` (MATLAB
        ``csaps`` convention, time in seconds).  ``None``: the learner's effective
        ``smoothing_p_``, the paper's "same parameters".
    learner_params : dict, optional
        Parameters of the :class:`TrajectoryLearner` that :meth:`fit` runs.

    Attributes
    ----------
    reference_ : int
        y, the demonstration with the highest log-likelihood (0-based).
    key_indices_ : ndarray (K,) int
        The key-point indices j of X_y that are not null.
    knot_times_ : ndarray (K,)
        Their times (s) in X_y's own time, ``state_key_frames_[y, j] * dt``.
    knot_values_ : ndarray (K, D)
        X_y at those frames, ``state_key_points_[y, j]``.
    smooth_ : float
        The smoothing parameter used.
    time_ : ndarray (N_y,)
        ``0, dt, ..., (N_y - 1) dt``: X_y's duration.
    trajectory_ : ndarray (N_y, D)
    columns_ : tuple of str
    dt_ : float
    timings_ : dict
        ``(cpu_s, wall_s)`` per step: the learner steps this method needs
        (preprocessing to HMM inference, as measured when the learner was fitted)
        plus ``spline_interpolation``.
    learner_ : TrajectoryLearner
        The learner the results come from.
    """

    _needed = ("reference_", "state_key_frames_", "state_key_points_", "demonstrations_",
               "dt_", "columns_")

    def __init__(self, *, smooth=None, learner_params=None):
        self.smooth = smooth
        self.learner_params = learner_params

    def fit_from(self, learner):
        """Build Gen2 from a fitted :class:`TrajectoryLearner`.

        Parameters
        ----------
        learner : TrajectoryLearner
            Fitted; its ``reference_``, ``state_key_frames_``, ``state_key_points_``,
            ``demonstrations_``, ``dt_``, ``columns_`` (and ``smooth``) are read.

        Returns
        -------
        self
        """
        _check_learner(learner, self._needed, "CalinonBaseline")
        # "The same parameters" as Gen1 (Section VI): the learner's effective csaps p
        # (time in seconds), and every knot weighted by M, so that the one
        # demonstration's key points carry the weight of Gen1's M key points per
        # cluster and the spline's smoothing length is Gen1's (unit weights would
        # smooth the single demonstration much harder: 41 mm mean deviation from it
        # on the synthetic panel, against 7 mm).
        smooth = (self.smooth if self.smooth is not None
                  else getattr(learner, "smoothing_p_", getattr(learner, "smooth", 0.975)))
        knot_weight = float(len(learner.demonstrations_))
        smooth = check_float(smooth, "smooth", min_value=0.0, max_value=1.0,
                             min_inclusive=False)
        self.timings_ = _reused_timings(learner, _CALINON_REUSED)
        with self._timed("spline_interpolation"):
            y = int(learner.reference_)
            dt = float(learner.dt_)
            frames = np.asarray(learner.state_key_frames_[y], dtype=np.int64)
            ok = frames >= 0
            self.reference_ = y
            self.key_indices_ = np.flatnonzero(ok)
            self.knot_times_ = frames[ok] * dt
            self.knot_values_ = np.asarray(learner.state_key_points_[y][ok], dtype=float)
            n_y = int(np.asarray(learner.demonstrations_[y]).shape[0])
            self.time_ = np.arange(n_y) * dt
            self.trajectory_ = np.asarray(_spline.fit_evaluate(
                self.knot_times_, self.knot_values_,
                np.full(self.knot_times_.size, knot_weight), self.time_, smooth=smooth), dtype=float).reshape(n_y, -1)
        self.smooth_ = smooth
        self.dt_ = dt
        self.columns_ = tuple(learner.columns_)
        self.learner_ = learner
        return self


# ---------------------------------------------------------------------------
# Gen3: Asfour et al. [21]
# ---------------------------------------------------------------------------
def _merge_equal_times(t, Y):
    """Average the rows of ``Y`` that share a time, so ``np.interp`` gets increasing knots."""
    uniq, inverse = np.unique(t, return_inverse=True)
    if uniq.size == t.size:
        return t, Y
    sums = np.zeros((uniq.size, Y.shape[1]))
    np.add.at(sums, inverse, Y)
    counts = np.bincount(inverse, minlength=uniq.size)
    return uniq, sums / counts[:, None]


class AsfourBaseline(_FromLearner):
    """Gen3: linear interpolation of the common key points, averaged over demonstrations ([21]).

    Parameters
    ----------
    learner_params : dict, optional
        Parameters of the :class:`TrajectoryLearner` that :meth:`fit` runs.

    Attributes
    ----------
    common_indices_ : ndarray (K,) int
        The key-point indices j that are non-null in every demonstration.  j = 0 and
        j = N_s (start and end) always are.
    dropped_indices_ : ndarray int
        The indices null in at least one demonstration, left out.
    knot_times_ : ndarray (K',)
        mean_m kappa_{j,m}^DTW over the common j (s), strictly increasing (common
        key points whose mean times coincide are merged into their average).
    knot_values_ : ndarray (K', D)
        mean_m of the key-point poses, per common index.
    time_ : ndarray (L,)
        The learner's ``time_``.
    trajectory_ : ndarray (L, D)
        ``np.interp`` of every dimension through the knots (constant beyond the
        first and last knot).
    columns_ : tuple of str
    timings_ : dict
        The learner steps this method needs (preprocessing to DTW alignment, as
        measured when the learner was fitted) plus ``linear_interpolation``.
    learner_ : TrajectoryLearner
    """

    _needed = ("state_null_mask_", "state_key_times_", "state_key_points_", "time_",
               "columns_")

    def __init__(self, *, learner_params=None):
        self.learner_params = learner_params

    def fit_from(self, learner):
        """Build Gen3 from a fitted :class:`TrajectoryLearner`.

        Parameters
        ----------
        learner : TrajectoryLearner
            Fitted; its HMM key points ``state_null_mask_`` (M, N_s+1),
            ``state_key_times_`` (M, N_s+1), ``state_key_points_`` (M, N_s+1, D),
            ``time_`` and ``columns_``
            are read.

        Returns
        -------
        self
        """
        _check_learner(learner, self._needed, "AsfourBaseline")
        self.timings_ = _reused_timings(learner, _ASFOUR_REUSED)
        with self._timed("linear_interpolation"):
            null = np.asarray(learner.state_null_mask_, dtype=bool)
            times = np.asarray(learner.state_key_times_, dtype=float)
            kps = np.asarray(learner.state_key_points_, dtype=float)
            if null.ndim != 2 or times.shape != null.shape or kps.shape[:2] != null.shape:
                raise ValueError(
                    "learner.state_null_mask_ (M, J), state_key_times_ (M, J) and "
                    "state_key_points_ "
                    f"(M, J, D) should agree, got shapes {null.shape}, {times.shape} and "
                    f"{kps.shape}.")
            common = ~null.any(axis=0)
            # a key point whose pose or time is not finite cannot be common either
            common &= np.isfinite(times).all(axis=0) & np.isfinite(kps).all(axis=(0, 2))
            self.common_indices_ = np.flatnonzero(common)
            self.dropped_indices_ = np.flatnonzero(~common)
            if self.common_indices_.size < 2:
                raise ValueError(
                    "AsfourBaseline needs at least 2 key points common to all "
                    f"demonstrations, got {self.common_indices_.size} (indices "
                    f"{self.common_indices_.tolist()}).")
            t = times[:, common].mean(axis=0)
            Y = kps[:, common].mean(axis=0)
            order = np.argsort(t, kind="stable")
            t, Y = _merge_equal_times(t[order], Y[order])
            self.knot_times_, self.knot_values_ = t, Y
            self.time_ = np.asarray(learner.time_, dtype=float).copy()
            self.trajectory_ = np.column_stack(
                [np.interp(self.time_, t, Y[:, d]) for d in range(Y.shape[1])])
        self.columns_ = tuple(learner.columns_)
        self.learner_ = learner
        return self


# ---------------------------------------------------------------------------
# GMM / GMR [4]
# ---------------------------------------------------------------------------
def gmr(t: ArrayLike, weights: ArrayLike, means: ArrayLike, covariances: ArrayLike, *,
        return_covariance: bool = False):
    """Gaussian mixture regression of the pose on time.

    Column 0 of the mixture is the input t, columns 1..D the output x::

        h_k(t) = pi_k N(t; mu_t,k, S_tt,k) / sum_i pi_i N(t; mu_t,i, S_tt,i)
        E[x | t] = sum_k h_k(t) (mu_x,k + S_xt,k S_tt,k^-1 (t - mu_t,k))

    The responsibilities h_k are computed in the log domain with log-sum-exp, so a
    t far from every component still gives finite responsibilities (the nearest
    component, in Mahalanobis terms, takes the weight).

    Parameters
    ----------
    t : array_like, shape (L,)
        Query times.
    weights : array_like, shape (K,)
        Priors pi_k, positive (they are normalised to sum to 1).
    means : array_like, shape (K, 1 + D)
        [mu_t,k, mu_x,k].
    covariances : array_like, shape (K, 1 + D, 1 + D)
        Full covariances; S_tt,k = ``covariances[k, 0, 0]`` must be > 0.
    return_covariance : bool, default False
        Also return the conditional covariance of the mixture,
        Cov[x | t] = sum_k h_k (S_xx,k - S_xt,k S_tx,k / S_tt,k + m_k m_k^T)
        - E E^T with m_k the component's conditional mean.

    Returns
    -------
    mean : ndarray, shape (L, D)
        E[x | t].
    covariance : ndarray, shape (L, D, D)
        Only if ``return_covariance``.
    responsibilities : ndarray, shape (L, K)
        h_k(t).  Only if ``return_covariance``.

    Examples
    --------
    One component is the linear regression of x on t:

    >>> m, = gmr([2.0], [1.0], [[0.0, 1.0]], [[[1.0, 0.5], [0.5, 1.0]]])
    >>> float(m[0])
    2.0
    """
    t = check_array(t, "t", ndim=1)
    weights = check_array(weights, "weights", ndim=1)
    means = check_array(means, "means", ndim=2)
    covariances = check_array(covariances, "covariances", ndim=3)
    K = weights.size
    if means.shape[0] != K or means.shape[1] < 2:
        raise ValueError(f"means should have shape (K, 1 + D) = ({K}, 1 + D) with D >= 1, "
                         f"got {means.shape}.")
    n = means.shape[1]
    if covariances.shape != (K, n, n):
        raise ValueError(f"covariances should have shape (K, 1 + D, 1 + D) = ({K}, {n}, {n}), "
                         f"got {covariances.shape}.")
    if (weights <= 0).any():
        raise ValueError(f"weights should all be > 0, got min(weights)={weights.min()}.")
    s_tt = covariances[:, 0, 0]
    if (s_tt <= 0).any():
        raise ValueError("covariances[:, 0, 0] (the time variances S_tt) should be > 0, got "
                         f"min={s_tt.min()}.")
    return _gmr_kernel(t, weights / weights.sum(), means, covariances, return_covariance)


def _gmr_kernel(t, priors, means, covariances, return_covariance):
    """GMR over validated arrays: see :func:`gmr`.  Prior validation of data is assumed."""
    mu_t = means[:, 0]                      # (K,)
    mu_x = means[:, 1:]                     # (K, D)
    s_tt = covariances[:, 0, 0]             # (K,)
    s_xt = covariances[:, 1:, 0]            # (K, D)
    diff = t[:, None] - mu_t[None, :]       # (L, K)
    log_p = (np.log(priors)[None, :] - 0.5 * np.log(2.0 * np.pi * s_tt)[None, :]
             - 0.5 * diff ** 2 / s_tt[None, :])
    log_p -= log_p.max(axis=1, keepdims=True)
    h = np.exp(log_p)
    h /= h.sum(axis=1, keepdims=True)       # (L, K)
    gain = s_xt / s_tt[:, None]             # (K, D)
    cond = mu_x[None, :, :] + diff[:, :, None] * gain[None, :, :]   # (L, K, D)
    mean = np.einsum("lk,lkd->ld", h, cond)
    if not return_covariance:
        return mean
    s_xx = covariances[:, 1:, 1:]
    cond_cov = s_xx - np.einsum("kd,ke->kde", s_xt, s_xt) / s_tt[:, None, None]
    second = (np.einsum("lk,kde->lde", h, cond_cov)
              + np.einsum("lk,lkd,lke->lde", h, cond, cond))
    cov = second - np.einsum("ld,le->lde", mean, mean)
    return mean, cov, h


def _time_based_init(Z, n_components, reg_covar):
    """Calinon's ``init_GMM_timeBased``: equal-count time slices give the initial GMM.

    Prior validation is assumed: ``Z`` (n, 1 + D) with time in column 0 and
    ``n >= n_components``.  Returns ``(weights, means, precisions)``.
    """
    order = np.argsort(Z[:, 0], kind="stable")
    n, d = Z.shape
    weights = np.empty(n_components)
    means = np.empty((n_components, d))
    precisions = np.empty((n_components, d, d))
    for k, idx in enumerate(np.array_split(order, n_components)):
        block = Z[idx]
        weights[k] = idx.size / n
        means[k] = block.mean(axis=0)
        cov = (np.cov(block, rowvar=False).reshape(d, d) if idx.size > 1
               else np.zeros((d, d)))
        cov = cov + np.eye(d) * max(reg_covar, 1e-3)
        precisions[k] = np.linalg.inv(cov)
    return weights, means, 0.5 * (precisions + precisions.transpose(0, 2, 1))


def _fit_gmm(Z, n_components, *, init, reg_covar, max_iter, tol, random_state):
    """A full-covariance sklearn GaussianMixture on standardised (time, pose) samples.

    ConvergenceWarning from scikit-learn is re-issued as a :class:`KeytrajWarning`.
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    kw = dict(n_components=n_components, covariance_type="full", reg_covar=reg_covar,
              max_iter=max_iter, tol=tol, random_state=random_state)
    if init == "time":
        w0, m0, p0 = _time_based_init(Z, n_components, reg_covar)
        # every parameter is given: skip the k-means that init_params="kmeans" would run
        kw.update(weights_init=w0, means_init=m0, precisions_init=p0,
                  init_params="random_from_data")
    gmm = GaussianMixture(**kw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        gmm.fit(Z)
    for w in caught:
        if issubclass(w.category, ConvergenceWarning):
            warnings.warn(f"the GMM with {n_components} components did not converge in "
                          f"max_iter={max_iter} EM iterations (tol={tol}).", KeytrajWarning,
                          stacklevel=4)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return gmm


def _median_length_index(lengths):
    """The demonstration of median length (the lower median for an even count)."""
    order = np.argsort(lengths, kind="stable")
    return int(order[(len(lengths) - 1) // 2])


class GMRBaseline(TrajectoryEstimator):
    """GMM/GMR ([4], Table III, Fig. 16): DTW alignment, a GMM on (t, x), regression on t.

    Parameters
    ----------
    n_components : int or None, default None
        Number of Gaussians K (the paper used 40 for experiment 1 and 75 for
        experiment 2, found by trial and error).  ``None`` selects K by the
        Bayesian information criterion among ``candidate_components`` (those <= the
        number of samples), each GMM fitted on a random subsample of at most
        ``selection_samples`` aligned samples for speed; the winning K is then fitted
        on all samples.
    reference : int or "median", default "median"
        The demonstration every other is aligned to by DTW (0-based); "median": the
        demonstration of median length (the paper used X_12, 4939 frames).
    band : float or None, default 0.1
        DTW band (see :func:`keytraj.dtw.dtw`); ``None``: unconstrained.
    init : {"time", "kmeans"}, default "time"
        "time": the initial GMM from equal-count time slices, as Calinon's
        ``init_GMM_timeBased`` in the code of [4]; "kmeans": scikit-learn's k-means
        initialisation.
    reg_covar : float, default 1e-6
        Added to the covariance diagonals, in standardised units.
    max_iter : int, default 200
        EM iterations; not converging warns (:class:`KeytrajWarning`).
    tol : float, default 1e-3
        EM tolerance on the mean log-likelihood gain (scikit-learn's ``tol``).
    candidate_components : tuple of int, default (5, 10, 20, 30, 40)
        The BIC search range when ``n_components=None``.
    selection_samples : int, default 3000
        Subsample size for the BIC search.
    rate : float, optional
        Resampling rate (Hz); ``None`` as in :class:`TrajectoryLearner`.
    smoothing_window : int, default 10
        Gaussian smoothing window, as in :class:`TrajectoryLearner`.
    random_state : int, Generator, RandomState or None, default 0
        Seeds the GMM and the BIC subsample (``sklearn.utils.check_random_state``).

    Attributes
    ----------
    reference_ : int
        The DTW reference demonstration.
    demonstrations_ : list of ndarray (N_m, D)
        The preprocessed demonstrations.
    aligned_ : ndarray (M, R, D)
        Every demonstration warped onto the reference's R frames: for each reference
        frame u, the mean of the samples matched to it by DTW
        (:func:`keytraj.compare.warp_onto_reference`).
    dtw_paths_ : list of ndarray (P_m, 2)
    n_components_ : int
        K used.
    bic_ : dict or None
        K -> BIC on the subsample (``n_components=None`` only).
    gmm_ : sklearn.mixture.GaussianMixture
        The fitted mixture, in standardised coordinates (``data_mean_``,
        ``data_scale_``).
    weights_ : ndarray (K,)
    means_ : ndarray (K, 1 + D)
        In original units, time (s) first.
    covariances_ : ndarray (K, 1 + D, 1 + D)
        In original units.
    converged_ : bool
    time_ : ndarray (R,)
        ``0, dt, ..., (R - 1) dt``.
    trajectory_ : ndarray (R, D)
        E[x | t] by :func:`gmr`.
    columns_ : tuple of str
    dt_ : float
    timings_ : dict
        ``(cpu_s, wall_s)`` per row of Table III (:data:`GMR_TIMING_STEPS`).

    Notes
    -----
    DTW runs on the demonstrations standardised per column (pooled mean and
    standard deviation), so millimetres and radians weigh alike in the eq. (4)
    city-block cost.  The GMM is fitted on standardised (t, x) too; GMR is affine
    equivariant, so the regression is unchanged by this up to ``reg_covar``, and
    ``means_`` / ``covariances_`` are reported back in original units.
    """

    def __init__(self, *, n_components=None, reference="median", band=0.1, init="time",
                 reg_covar=1e-6, max_iter=200, tol=1e-3,
                 candidate_components=(5, 10, 20, 30, 40), selection_samples=3000,
                 rate=None, smoothing_window=10, random_state=0):
        self.n_components = n_components
        self.reference = reference
        self.band = band
        self.init = init
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.tol = tol
        self.candidate_components = candidate_components
        self.selection_samples = selection_samples
        self.rate = rate
        self.smoothing_window = smoothing_window
        self.random_state = random_state

    def _validate_params(self):
        if self.n_components is not None:
            check_int(self.n_components, "n_components", min_value=1)
        if not (isinstance(self.reference, str) and self.reference == "median"):
            check_int(self.reference, "reference", min_value=0)
        if self.band is not None:
            check_float(self.band, "band", min_value=0.0)
        if self.init not in ("time", "kmeans"):
            raise ValueError(f"init should be 'time' or 'kmeans', got {self.init!r}.")
        check_float(self.reg_covar, "reg_covar", min_value=0.0)
        check_int(self.max_iter, "max_iter", min_value=1)
        check_float(self.tol, "tol", min_value=0.0)
        cands = tuple(self.candidate_components)
        if not cands:
            raise ValueError("candidate_components should hold at least one int, got ().")
        for c in cands:
            check_int(c, "candidate_components[...]", min_value=1)
        check_int(self.selection_samples, "selection_samples", min_value=2)
        if self.rate is not None:
            check_float(self.rate, "rate", min_value=0.0, min_inclusive=False)
        check_int(self.smoothing_window, "smoothing_window", min_value=0)

    # ------------------------------------------------------------------ fit
    def fit(self, demonstrations, *, times=None, columns=None):
        """Preprocess, align by DTW, fit the GMM and regress (Table III's rows).

        Parameters
        ----------
        demonstrations : list of Demonstration or list of array-like (N_m, D)
            As in :meth:`TrajectoryLearner.fit`.
        times : list of array-like (N_m,), optional
        columns : sequence of str, optional

        Returns
        -------
        self
        """
        self._validate_params()
        self.timings_ = {}
        raw = as_demonstration_arrays(demonstrations, times=times, columns=columns,
                                      rate=100.0 if self.rate is None else self.rate)
        with self._timed("preprocessing"):
            demos, dt = _preprocess(raw, self.rate, self.smoothing_window)
        self.columns_ = tuple(raw[0].columns)
        return self._fit_preprocessed(demos, dt)

    def fit_from(self, learner):
        """Reuse a fitted learner's preprocessed demonstrations (and their timing).

        The DTW alignment is recomputed: GMM/GMR aligns against a demonstration,
        not against the learner's re-timed X_y,warped.

        Parameters
        ----------
        learner : TrajectoryLearner
            Fitted; ``demonstrations_``, ``dt_`` and ``columns_`` are read.

        Returns
        -------
        self
        """
        _check_learner(learner, ("demonstrations_", "dt_", "columns_"), "GMRBaseline")
        self._validate_params()
        self.timings_ = _reused_timings(learner, ("preprocessing",))
        self.columns_ = tuple(learner.columns_)
        demos = [np.ascontiguousarray(d, dtype=float) for d in learner.demonstrations_]
        self.learner_ = learner
        return self._fit_preprocessed(demos, float(learner.dt_))

    @classmethod
    def from_learner(cls, learner, **params):
        """``cls(**params).fit_from(learner)``."""
        return cls(**params).fit_from(learner)

    def _fit_preprocessed(self, demos, dt):
        M = len(demos)
        lengths = np.array([d.shape[0] for d in demos])
        if self.reference == "median":
            ref = _median_length_index(lengths)
        else:
            ref = int(self.reference)
            if ref >= M:
                raise ValueError(f"reference={ref} should be < the number of "
                                 f"demonstrations M={M}.")
        self.reference_ = ref
        self.demonstrations_ = demos
        self.dt_ = dt
        with self._timed("dtw_alignment"):
            self._align(demos, ref)
        R = self.aligned_.shape[1]
        t = np.arange(R) * dt
        Z = np.column_stack([np.tile(t, M), self.aligned_.reshape(M * R, -1)])
        self.data_mean_ = Z.mean(axis=0)
        scale = Z.std(axis=0)
        self.data_scale_ = np.where(scale > 0, scale, 1.0)
        Zs = (Z - self.data_mean_) / self.data_scale_
        rng = _check_random_state(self.random_state)
        self.bic_ = None
        if self.n_components is None:
            with self._timed("gmm_model_selection"):
                K = self._select_components(Zs, rng)
        else:
            K = int(self.n_components)
            if K > Zs.shape[0]:
                raise ValueError(f"n_components={K} should be <= the number of aligned "
                                 f"samples M * R = {Zs.shape[0]}.")
        self.n_components_ = K
        with self._timed("gmm_encoding"):
            gmm = _fit_gmm(Zs, K, init=self.init, reg_covar=self.reg_covar,
                           max_iter=self.max_iter, tol=self.tol, random_state=rng)
        self.gmm_ = gmm
        self.converged_ = bool(gmm.converged_)
        self.weights_ = np.asarray(gmm.weights_, dtype=float)
        self.means_ = gmm.means_ * self.data_scale_ + self.data_mean_
        self.covariances_ = gmm.covariances_ * np.outer(self.data_scale_, self.data_scale_)
        with self._timed("gmr"):
            self.time_ = t
            self.trajectory_ = gmr(t, self.weights_, self.means_, self.covariances_)
        return self

    def _align(self, demos, ref):
        mu, sd = _pooled_standardization(demos)
        reference = np.ascontiguousarray((demos[ref] - mu) / sd)
        R = reference.shape[0]
        aligned = np.empty((len(demos), R, demos[0].shape[1]))
        paths = []
        for m, x in enumerate(demos):
            if m == ref:
                path = np.column_stack([np.arange(R), np.arange(R)]).astype(np.int64)
            else:
                _, path = _dtw.dtw(reference, np.ascontiguousarray((x - mu) / sd),
                                   band=self.band)
            paths.append(path)
            aligned[m] = warp_onto_reference(x, path, R)
        self.dtw_paths_ = paths
        self.aligned_ = aligned

    def _select_components(self, Zs, rng):
        n = Zs.shape[0]
        cands = sorted({int(c) for c in self.candidate_components})
        size = min(n, int(self.selection_samples))
        sub = Zs[np.sort(rng.choice(n, size=size, replace=False))] if size < n else Zs
        cands = [c for c in cands if c <= sub.shape[0]]
        if not cands:
            raise ValueError(f"candidate_components={tuple(self.candidate_components)} should "
                             f"hold a value <= the {sub.shape[0]} samples available.")
        from ._runtime.progress import track

        bic = {}
        for c in track(cands, desc="GMM/GMR: BIC over components", unit="GMM"):
            gmm = _fit_gmm(sub, c, init=self.init, reg_covar=self.reg_covar,
                           max_iter=self.max_iter, tol=self.tol, random_state=rng)
            bic[c] = float(gmm.bic(sub))
        self.bic_ = bic
        return min(bic, key=bic.get)


def _pooled_standardization(demos):
    """Pooled per-column mean and standard deviation (1 where a column is constant)."""
    pooled = np.concatenate(demos, axis=0)
    sd = pooled.std(axis=0)
    return pooled.mean(axis=0), np.where(sd > 0, sd, 1.0)


def _check_random_state(random_state):
    from sklearn.utils import check_random_state
    return check_random_state(random_state)


def _preprocess(raw, rate, smoothing_window):
    """Step 1 of :class:`TrajectoryLearner`, so :meth:`GMRBaseline.fit` sees the same X_m."""
    from .preprocessing import preprocess_demonstrations

    demos, rate = preprocess_demonstrations(raw, rate=rate, smoothing_window=smoothing_window)
    return demos, 1.0 / rate


# ---------------------------------------------------------------------------
# DBA: DTW barycenter averaging (Petitjean, Ketterlin and Gancarski 2011)
# ---------------------------------------------------------------------------
#: ``DBABaseline.timings_`` keys (``preprocessing`` is reused under ``fit_from``).
DBA_TIMING_STEPS = ("preprocessing", "dba_initialization", "dba_iterations", "retiming")


def _dba_update(barycenter_length, series, paths):
    """Petitjean's update: each barycenter frame becomes the mean of its matched samples.

    Parameters
    ----------
    barycenter_length : int
        R.
    series : list of ndarray (N_m, D)
    paths : list of ndarray (P_m, 2) int
        Warping paths ``(u, v)`` with u a barycenter frame, v a frame of series m.

    Returns
    -------
    ndarray (R, D)
    """
    D = series[0].shape[1]
    sums = np.zeros((barycenter_length, D))
    counts = np.zeros(barycenter_length)
    for x, path in zip(series, paths):
        u, v = path[:, 0], path[:, 1]
        np.add.at(sums, u, x[v])
        counts += np.bincount(u, minlength=barycenter_length)
    return sums / counts[:, None]


def _as_columns(x, name):
    """``x`` as a finite (N, D) float array; a 1-D input is one column."""
    arr = np.asarray(x, dtype=float)
    arr = arr[:, None] if arr.ndim == 1 else arr
    return check_array(arr, name, ndim=2)


def _medoid(aligned, band):
    """Index of the series with the least summed DTW cost to the others (upper triangle)."""
    M = len(aligned)
    cost = np.zeros((M, M))
    for i in range(M):
        for k in range(i + 1, M):
            cost[i, k] = cost[k, i] = _dtw.dtw(aligned[i], aligned[k], band=band,
                                               return_path=False)
    return int(np.argmin(cost.sum(axis=1)))


def dtw_barycenter(series, *, init="medoid", align_columns=None, band=None, max_iter=10,
                   tol=1e-4):
    """DTW barycenter averaging (DBA) of several multidimensional series.

    Iterates Petitjean et al. (2011): align every series to the current average
    ``B`` (R frames) with :func:`keytraj.dtw.dtw` (``B`` the reference), then set
    each frame ``B[u]`` to the mean of all samples matched to ``u``.  The cost
    is the sum over the series of their DTW costs to ``B`` (the eq. (4)
    city-block cost over ``align_columns``); iterations stop when it falls by less
    than ``tol`` (relative) or after ``max_iter`` updates, and the average with the
    lowest cost seen is returned.

    Parameters
    ----------
    series : list of array_like (N_m, D)
        At least one series, all with the same D, finite.  Scale the columns
        beforehand if their units differ (the cost adds them up).
    init : "medoid", int or array_like (R, D), default "medoid"
        The starting average: the medoid (the series with the least summed DTW
        cost to the others, ``M (M - 1) / 2`` alignments), the series of that index,
        or an explicit array.  R, the average's length, is the initial one's.
    align_columns : sequence of int, optional
        The columns in the DTW cost (default: all); every column is averaged.
    band : float or None, default None
        DTW band (:func:`keytraj.dtw.dtw`); ``None``: unconstrained.
    max_iter : int, default 10
        Maximum number of updates (>= 0; 0 returns the initial average).
    tol : float, default 1e-4
        Relative cost decrease below which the iterations stop.

    Returns
    -------
    barycenter : ndarray (R, D)
    info : dict
        ``init`` (the medoid's or given index, or None for an array), ``costs``
        (the cost of the initial average and after each update, list of float),
        ``n_iter`` (updates made), ``converged`` (bool: stopped by ``tol``).

    Examples
    --------
    The average of a series and a slower copy of it is the series:

    >>> b, info = dtw_barycenter([[0., 1., 2., 1.], [0., 0., 1., 2., 2., 1.]], init=0)
    >>> b.ravel().tolist(), info["costs"][-1]
    ([0.0, 1.0, 2.0, 1.0], 0.0)
    """
    if not isinstance(series, (list, tuple)) or not series:
        raise ValueError("series should be a non-empty list of (N_m, D) arrays, got "
                         f"{type(series).__name__} of length "
                         f"{len(series) if hasattr(series, '__len__') else '?'}.")
    arrays = [_as_columns(x, f"series[{m}]") for m, x in enumerate(series)]
    D = arrays[0].shape[1]
    for m, x in enumerate(arrays):
        if x.shape[1] != D:
            raise ValueError(f"series[{m}] should have D={D} columns like series[0], got "
                             f"{x.shape[1]}.")
    cols = (np.arange(D) if align_columns is None
            else np.array([check_int(c, "align_columns[...]", min_value=0, max_value=D - 1)
                           for c in align_columns], dtype=int))
    if cols.size == 0:
        raise ValueError("align_columns should name at least one column, got [].")
    max_iter = check_int(max_iter, "max_iter", min_value=0)
    tol = check_float(tol, "tol", min_value=0.0)
    if band is not None:
        band = check_float(band, "band", min_value=0.0)
    aligned = [np.ascontiguousarray(x[:, cols]) for x in arrays]
    start = None
    if isinstance(init, str):
        if init != "medoid":
            raise ValueError(f"init should be 'medoid', an index or an (R, D) array, got "
                             f"{init!r}.")
        start = _medoid(aligned, band)
        bary = arrays[start].copy()
    elif isinstance(init, (int, np.integer)):
        start = check_int(init, "init", min_value=0, max_value=len(arrays) - 1)
        bary = arrays[start].copy()
    else:
        bary = _as_columns(init, "init").copy()
        if bary.shape[1] != D:
            raise ValueError(f"init should have D={D} columns, got {bary.shape[1]}.")

    def align(b):
        ref = np.ascontiguousarray(b[:, cols])
        results = [_dtw.dtw(ref, x, band=band) for x in aligned]
        return float(sum(c for c, _ in results)), [p for _, p in results]

    cost, paths = align(bary)
    costs, best, best_cost, converged, n_iter = [cost], bary, cost, False, 0
    for n_iter in range(1, max_iter + 1):
        bary = _dba_update(bary.shape[0], arrays, paths)
        cost, paths = align(bary)
        costs.append(cost)
        if cost < best_cost:
            best, best_cost = bary, cost
        previous = costs[-2]
        if previous - cost <= tol * max(previous, 1e-300):
            converged = True
            break
    return best, {"init": start, "costs": costs, "n_iter": n_iter, "converged": converged}


class DBABaseline(TrajectoryEstimator):
    """DBA (Petitjean et al. 2011): the DTW barycenter of the demonstrations, re-timed.

    The demonstrations are preprocessed as by :class:`TrajectoryLearner`
    (unwrapping, resampling to ``learning_rate``, smoothing), standardised per
    column (pooled mean and standard deviation), and averaged by
    :func:`dtw_barycenter` from the medoid demonstration, aligned on the position
    columns (the non-angle columns; all columns if every one is an angle).  The
    average has the medoid's number of frames; it is re-timed uniformly to the
    demonstrations' mean duration and sampled at ``rate`` like the learner's output.

    Parameters
    ----------
    band : float or None, default 0.1
        DTW band (:func:`keytraj.dtw.dtw`); ``None``: unconstrained.
    max_iter : int, default 10
        Maximum DBA updates.
    tol : float, default 1e-3
        Relative decrease of the summed DTW cost that ends the iterations.
    rate : float, optional
        Output rate (Hz); ``None``: the median rate of the recordings.
    learning_rate : float, optional, default 100
        Rate the demonstrations are averaged at (as :class:`TrajectoryLearner`).
    smoothing_window : int, default 10

    Attributes
    ----------
    demonstrations_ : list of ndarray (N_m, D)
        The preprocessed demonstrations.
    medoid_ : int
        The initial average's demonstration.
    barycenter_ : ndarray (R, D)
        The DTW barycenter at the learning rate, before re-timing.
    costs_ : list of float
        Summed DTW cost (standardised units) initially and after each update.
    n_iter_ : int
    converged_ : bool
    time_ : ndarray (n,)
        ``0, 1/rate, ...`` over the mean demonstration duration.
    trajectory_ : ndarray (n, D)
    columns_ : tuple of str
    rate_ : float
    dt_ : float
        The learning period.
    timings_ : dict
        ``(cpu_s, wall_s)`` per step of :data:`DBA_TIMING_STEPS`.
    """

    def __init__(self, *, band=0.1, max_iter=10, tol=1e-3, rate=None, learning_rate=100.0,
                 smoothing_window=10):
        self.band = band
        self.max_iter = max_iter
        self.tol = tol
        self.rate = rate
        self.learning_rate = learning_rate
        self.smoothing_window = smoothing_window

    def _validate_params(self):
        if self.band is not None:
            check_float(self.band, "band", min_value=0.0)
        check_int(self.max_iter, "max_iter", min_value=0)
        check_float(self.tol, "tol", min_value=0.0)
        for name in ("rate", "learning_rate"):
            if getattr(self, name) is not None:
                check_float(getattr(self, name), name, min_value=0.0, min_inclusive=False)
        check_int(self.smoothing_window, "smoothing_window", min_value=0)

    def fit(self, demonstrations, *, times=None, columns=None):
        """Preprocess the demonstrations and average them.

        Parameters
        ----------
        demonstrations : list of Demonstration or list of array-like (N_m, D)
            As in :meth:`TrajectoryLearner.fit`.
        times : list of array-like (N_m,), optional
        columns : sequence of str, optional

        Returns
        -------
        self
        """
        from .preprocessing import median_rate

        self._validate_params()
        self.timings_ = {}
        raw = as_demonstration_arrays(demonstrations, times=times, columns=columns,
                                      rate=100.0 if self.rate is None else self.rate)
        rate = float(self.rate) if self.rate is not None else median_rate(raw)
        learning = float(self.learning_rate) if self.learning_rate is not None else rate
        with self._timed("preprocessing"):
            demos, _ = _preprocess(raw, learning, self.smoothing_window)
        self.columns_ = tuple(raw[0].columns)
        return self._fit_preprocessed(demos, 1.0 / learning, rate)

    def fit_from(self, learner):
        """Average a fitted learner's preprocessed demonstrations (at its rates).

        Parameters
        ----------
        learner : TrajectoryLearner
            Fitted; ``demonstrations_``, ``dt_``, ``rate_`` and ``columns_`` are read.

        Returns
        -------
        self
        """
        _check_learner(learner, ("demonstrations_", "dt_", "rate_", "columns_"),
                       "DBABaseline")
        self._validate_params()
        self.timings_ = _reused_timings(learner, ("preprocessing",))
        self.columns_ = tuple(learner.columns_)
        demos = [np.ascontiguousarray(d, dtype=float) for d in learner.demonstrations_]
        self.learner_ = learner
        return self._fit_preprocessed(demos, float(learner.dt_), float(learner.rate_))

    @classmethod
    def from_learner(cls, learner, **params):
        """``cls(**params).fit_from(learner)``."""
        return cls(**params).fit_from(learner)

    def _fit_preprocessed(self, demos, dt, rate):
        from .preprocessing import ANGLE_COLUMNS

        self.demonstrations_ = demos
        self.dt_ = dt
        self.rate_ = rate
        mu, sd = _pooled_standardization(demos)
        normalized = [np.ascontiguousarray((x - mu) / sd) for x in demos]
        cols = [i for i, c in enumerate(self.columns_) if str(c).lower() not in ANGLE_COLUMNS]
        cols = cols or list(range(len(self.columns_)))
        with self._timed("dba_initialization"):
            self.medoid_ = _medoid([x[:, cols] for x in normalized], self.band)
        with self._timed("dba_iterations"):
            bary, info = dtw_barycenter(normalized, init=self.medoid_, align_columns=cols,
                                        band=self.band, max_iter=self.max_iter, tol=self.tol)
        self.barycenter_ = bary * sd + mu
        self.costs_ = info["costs"]
        self.n_iter_ = info["n_iter"]
        self.converged_ = info["converged"]
        with self._timed("retiming"):
            duration = float(np.mean([(x.shape[0] - 1) * dt for x in demos]))
            R = self.barycenter_.shape[0]
            source = np.linspace(0.0, duration, R) if R > 1 else np.zeros(1)
            n_out = int(round(duration * rate)) + 1
            self.time_ = np.arange(n_out) / rate
            self.trajectory_ = np.column_stack(
                [np.interp(self.time_, source, self.barycenter_[:, d])
                 for d in range(self.barycenter_.shape[1])])
        return self


# ---------------------------------------------------------------------------
# Registry
# ---------------------------------------------------------------------------
#: Command-line names of the baselines of the paper's Section VI.
BASELINES = {"calinon": CalinonBaseline, "asfour": AsfourBaseline, "gmr": GMRBaseline}

#: Baselines beyond the paper's (``make_method`` and ``fit_baselines`` accept them too).
EXTRA_BASELINES = {"dba": DBABaseline}

#: The paper's labels (Figs. 14-15) for each method name.
PAPER_LABELS = {"keytraj": "Gen1", "calinon": "Gen2", "asfour": "Gen3", "gmr": "GMM/GMR",
                "dba": "DBA"}


def make_method(name: str, **params):
    """Build a method by name: ``"keytraj"`` or a key of :data:`BASELINES`.

    Parameters
    ----------
    name : str
        ``"keytraj"`` (:class:`TrajectoryLearner`), ``"calinon"``, ``"asfour"``,
        ``"gmr"`` or ``"dba"``; case-insensitive.
    **params
        Constructor parameters of that class.

    Returns
    -------
    TrajectoryLearner or baseline
        Unfitted.
    """
    if not isinstance(name, str):
        raise TypeError(f"name should be a str, got {type(name).__name__}.")
    key = name.strip().lower()
    if key == "keytraj":
        return TrajectoryLearner(**params)
    known = {**BASELINES, **EXTRA_BASELINES}
    if key not in known:
        raise ValueError(f"name should be one of {['keytraj', *known]}, got {name!r}.")
    return known[key](**params)


def fit_baselines(learner, methods=("calinon", "asfour", "gmr"), params=None):
    """Fit several baselines from one fitted learner (``fit_from``).

    Parameters
    ----------
    learner : TrajectoryLearner
        Fitted.
    methods : sequence of str
        Keys of :data:`BASELINES` or :data:`EXTRA_BASELINES`.
    params : dict, optional
        ``method -> dict`` of constructor parameters.

    Returns
    -------
    dict
        ``method -> fitted baseline``, in the order of ``methods``.
    """
    params = {} if params is None else params
    out = {}
    for name in methods:
        est = make_method(name, **params.get(name, {}))
        if isinstance(est, TrajectoryLearner):
            raise ValueError("methods should name baselines only, got 'keytraj' (pass the "
                             "fitted learner itself).")
        out[name.strip().lower()] = est.fit_from(learner)
    return out
