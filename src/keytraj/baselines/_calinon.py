"""Gen2: Calinon and Billard [11], the key points of the best demonstration, smoothed.

The key points of the Viterbi path of the single most consistent demonstration X_y
(``learner.reference_``, the highest log-likelihood l(m) = log P(O_m | lambda)), at
that demonstration's own times, joined by the smoothing spline of
:mod:`keytraj.spline` with the learner's smoothing (weights M, its effective p);
sampled every ``dt`` over X_y's duration (paper Fig. 13).  It does not generalize: it
smooths the best demonstration.
"""
from __future__ import annotations

import numpy as np

from .. import spline as _spline
from .._validation import check_float
from ._base import FromLearner, check_learner, reused_timings

__all__ = ["CalinonBaseline", "CALINON_REUSED"]

#: The learner steps (keys of ``TrajectoryLearner.timings_``) Gen2 reuses.
CALINON_REUSED = ("preprocessing", "lbg_clustering", "hmm_initialization",
                  "hmm_training", "hmm_inference")


class CalinonBaseline(FromLearner):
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
        check_learner(learner, self._needed, "CalinonBaseline")
        # "The same parameters" as Gen1 (Section VI): the learner's effective csaps p
        # (time in seconds), and every knot weighted by M, so that the one
        # demonstration's key points carry the weight of Gen1's M key points per
        # cluster and the spline's smoothing length is Gen1's (docs/quality.md).
        smooth = (self.smooth if self.smooth is not None
                  else getattr(learner, "smoothing_p_", getattr(learner, "smooth", 0.975)))
        knot_weight = float(len(learner.demonstrations_))
        smooth = check_float(smooth, "smooth", min_value=0.0, max_value=1.0,
                             min_inclusive=False)
        self.timings_ = reused_timings(learner, CALINON_REUSED)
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
            self.trajectory_ = np.asarray(_spline.fit_evaluate(          # (N_y, D)
                self.knot_times_, self.knot_values_,
                np.full(self.knot_times_.size, knot_weight), self.time_, smooth=smooth),
                dtype=float)
        self.smooth_ = smooth
        self.dt_ = dt
        self.columns_ = tuple(learner.columns_)
        self.learner_ = learner
        return self
