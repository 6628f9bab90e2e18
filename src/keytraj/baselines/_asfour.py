"""Gen3: Asfour et al. [21], linear interpolation of the common key points.

Only the *common* key points, the indices j that are non-null in every
demonstration, at their DTW-aligned times ``learner.state_key_times_``
(kappa_{j,m}^DTW), averaged over the demonstrations per index, joined by linear
interpolation over the learner's ``time_``.  A key point missing from a single
demonstration is dropped, the weakness Section VI points out.
"""
from __future__ import annotations

import numpy as np

from ._base import FromLearner, check_learner, reused_timings
from ._calinon import CALINON_REUSED

__all__ = ["AsfourBaseline", "ASFOUR_REUSED"]

#: The learner steps (keys of ``TrajectoryLearner.timings_``) Gen3 reuses.
ASFOUR_REUSED = CALINON_REUSED + ("dtw_alignment",)


def _merge_equal_times(t, Y):
    """Average the rows of ``Y`` that share a time, so ``np.interp`` gets increasing knots."""
    uniq, inverse = np.unique(t, return_inverse=True)
    if uniq.size == t.size:
        return t, Y
    sums = np.zeros((uniq.size, Y.shape[1]))
    np.add.at(sums, inverse, Y)
    counts = np.bincount(inverse, minlength=uniq.size)
    return uniq, sums / counts[:, None]


class AsfourBaseline(FromLearner):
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
        check_learner(learner, self._needed, "AsfourBaseline")
        self.timings_ = reused_timings(learner, ASFOUR_REUSED)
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
