"""DBA, DTW barycenter averaging (Petitjean, Ketterlin and Gancarski 2011; not in the paper).

Starting from the medoid demonstration, every demonstration is aligned to the
current average by keytraj's banded DTW (:func:`keytraj.dtw.dtw`, on standardised
positions) and each average frame is replaced by the mean of the samples matched to
it, until the summed DTW cost stops decreasing (:func:`keytraj.dtw.dtw_barycenter`).
"""
from __future__ import annotations


import numpy as np

from .. import dtw as _dtw
from .._validation import check_float, check_int
from ..preprocessing import ANGLE_COLUMNS, output_rate
from ._base import FromPreprocessed, pooled_standardization

__all__ = ["DBABaseline", "DBA_TIMING_STEPS"]

#: ``DBABaseline.timings_`` keys (``preprocessing`` is reused under ``fit_from``).
DBA_TIMING_STEPS = ("preprocessing", "dba_initialization", "dba_iterations", "retiming")


class DBABaseline(FromPreprocessed):
    """DBA (Petitjean et al. 2011): the DTW barycenter of the demonstrations, re-timed.

    The demonstrations are preprocessed as by :class:`TrajectoryLearner`
    (unwrapping, resampling to ``learning_rate``, smoothing), standardised per
    column (pooled mean and standard deviation), and averaged by
    :func:`keytraj.dtw.dtw_barycenter` from the medoid demonstration, aligned on the position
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
    sources_ : list of str or None
        Their files (``Demonstration.source``), None where unknown.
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

    _learner_attributes = ("demonstrations_", "dt_", "rate_", "columns_")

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

    def _rates(self, raw):
        rate = output_rate(raw, self.rate, stacklevel=4)     # the learner's rule
        learning = float(self.learning_rate) if self.learning_rate is not None else rate
        return learning, rate

    def _fit_preprocessed(self, demos, dt, rate):
        """Average the preprocessed X_m (at ``dt``) and re-time the average at ``rate``."""
        self.demonstrations_ = demos
        self.dt_ = dt
        self.rate_ = rate
        mu, sd = pooled_standardization(demos)
        normalized = [np.ascontiguousarray((x - mu) / sd) for x in demos]
        cols = [i for i, c in enumerate(self.columns_) if str(c).lower() not in ANGLE_COLUMNS]
        cols = cols or list(range(len(self.columns_)))
        with self._timed("dba_initialization"):
            self.medoid_ = _dtw._medoid([x[:, cols] for x in normalized], self.band)
        with self._timed("dba_iterations"):
            bary, info = _dtw.dtw_barycenter(normalized, self.medoid_, self.max_iter, self.tol,
                                             band=self.band, align_columns=cols)
        self.barycenter_ = bary * sd + mu
        self.costs_ = info["costs"]
        self.n_iter_ = info["n_iter"]
        self.converged_ = info["converged"]
        with self._timed("retiming"):
            duration = float(np.mean([(x.shape[0] - 1) * dt for x in demos]))
            R = self.barycenter_.shape[0]
            source = np.linspace(0.0, duration, R)          # [0] for one frame
            n_out = int(round(duration * rate)) + 1
            self.time_ = np.arange(n_out) / rate
            self.trajectory_ = np.column_stack(
                [np.interp(self.time_, source, self.barycenter_[:, d])
                 for d in range(self.barycenter_.shape[1])])
        return self
