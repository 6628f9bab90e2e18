"""GMM/GMR [4]: DTW alignment, a Gaussian mixture on (t, x), regression on t.

The demonstrations are aligned by DTW against one reference demonstration (Table
III's "DTW alignment" row), a Gaussian mixture is fitted to the (time, pose) samples
of all aligned demonstrations ("GMM encoding"), and Gaussian mixture regression over
time gives the trajectory ("GMR", paper Fig. 16)::

    E[x | t] = sum_k h_k(t) (mu_x,k + S_xt,k S_tt,k^-1 (t - mu_t,k)),
    h_k(t) = pi_k N(t; mu_t,k, S_tt,k) / sum_i pi_i N(t; mu_t,i, S_tt,i).

:func:`gmr` is the NumPy implementation (responsibilities by log-sum-exp).
"""
from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from .. import dtw as _dtw
from .._runtime.progress import track
from .._validation import KeytrajWarning, check_array, check_float, check_int
from ._base import FromPreprocessed, pooled_standardization
from .compare import warp_onto_reference

__all__ = ["gmr", "GMRBaseline", "GMR_TIMING_STEPS"]

#: The rows of the paper's Table III (GMM/GMR) used as ``GMRBaseline.timings_`` keys;
#: ``gmm_model_selection`` is present only when ``n_components=None`` (BIC search).
GMR_TIMING_STEPS = ("preprocessing", "dtw_alignment", "gmm_model_selection",
                    "gmm_encoding", "gmr")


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


class GMRBaseline(FromPreprocessed):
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
    sources_ : list of str or None
        Their files (``Demonstration.source``), None where unknown.
    aligned_ : ndarray (M, R, D)
        Every demonstration warped onto the reference's R frames: for each reference
        frame u, the mean of the samples matched to it by DTW
        (:func:`keytraj.baselines.compare.warp_onto_reference`).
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

    def _rates(self, raw):
        return (None if self.rate is None else float(self.rate)), None

    def _fit_preprocessed(self, demos, dt, rate=None):
        """DTW alignment, GMM encoding and GMR (Table III) on preprocessed X_m at ``dt``."""
        from sklearn.utils import check_random_state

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
        rng = check_random_state(self.random_state)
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
        mu, sd = pooled_standardization(demos)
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
        bic = {}
        for c in track(cands, desc="GMM/GMR: BIC over components", unit="GMM"):
            gmm = _fit_gmm(sub, c, init=self.init, reg_covar=self.reg_covar,
                           max_iter=self.max_iter, tol=self.tol, random_state=rng)
            bic[c] = float(gmm.bic(sub))
        self.bic_ = bic
        return min(bic, key=bic.get)
