"""What the baselines share: built on a fitted learner, or on the preprocessing alone.

Gen2 and Gen3 read the key points of a fitted :class:`~keytraj.learner.TrajectoryLearner`
(:class:`FromLearner`); GMM/GMR and DBA need only its step 1, the preprocessed
demonstrations (:class:`FromPreprocessed`).  Both kinds have ``fit(demonstrations)``,
``fit_from(learner)`` and ``from_learner(learner, **params)``.
"""
from __future__ import annotations

import inspect

import numpy as np

from .._estimator import TrajectoryEstimator
from .._validation import check_array
from ..preprocessing import as_demonstration_arrays, preprocess_demonstrations

__all__ = ["Baseline", "FromLearner", "FromPreprocessed", "check_learner",
           "reused_timings", "pooled_standardization"]


def check_learner(learner, needed, who):
    """Raise ``ValueError`` unless ``learner`` carries the fitted attributes ``needed``."""
    missing = [a for a in needed if not hasattr(learner, a)]
    if missing:
        raise ValueError(f"learner should be a fitted TrajectoryLearner for {who}, got "
                         f"{type(learner).__name__} without the attribute(s) "
                         f"{', '.join(missing)}; call its fit first.")


def reused_timings(learner, steps):
    """The learner's ``timings_`` rows ``steps`` (those it has), as ``(cpu_s, wall_s)``."""
    timings = getattr(learner, "timings_", {}) or {}
    return {s: tuple(timings[s]) for s in steps if s in timings}


def pooled_standardization(demonstrations):
    """Pooled per-column mean and standard deviation (1 where a column is constant).

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, D)

    Returns
    -------
    mean, scale : ndarray (D,)
    """
    pooled = np.concatenate(demonstrations, axis=0)
    sd = pooled.std(axis=0)
    return pooled.mean(axis=0), np.where(sd > 0, sd, 1.0)


class Baseline(TrajectoryEstimator):
    """A generalized trajectory other than keytraj's, fitted or built from a learner.

    Subclasses define ``_fit(demonstrations, times, columns)`` (what :meth:`fit`
    does) and ``fit_from(learner)``.
    """

    def fit(self, demonstrations, *, times=None, columns=None):
        """Fit the baseline on demonstrations (fitting or preprocessing as it needs).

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
        return self._fit(demonstrations, times, columns)

    @classmethod
    def from_learner(cls, learner, **params):
        """``cls(**params).fit_from(learner)``."""
        return cls(**params).fit_from(learner)

    def get_params(self) -> dict:
        """The constructor parameters and their values, as scikit-learn's ``get_params``.

        Returns
        -------
        dict
            ``name -> value`` for every parameter of ``__init__``, in its order.
        """
        signature = inspect.signature(type(self).__init__)
        return {name: getattr(self, name) for name in list(signature.parameters)[1:]}

    def summary(self) -> str:
        """One line on the fitted trajectory: method, samples, duration, columns.

        Returns
        -------
        str
        """
        self._check_fitted()
        return (f"generalized trajectory ({type(self).__name__}): {len(self.time_)} samples "
                f"over {float(self.time_[-1]):.2f} s, columns {', '.join(self.columns_)}")


class FromLearner(Baseline):
    """A baseline built on a fitted learner: ``fit`` fits one, ``fit_from`` reuses one.

    Subclasses store ``learner_params`` (a dict of TrajectoryLearner parameters, or
    None) and define ``fit_from``.
    """

    def _make_learner(self):
        from ..learner import TrajectoryLearner

        if self.learner_params is not None and not isinstance(self.learner_params, dict):
            raise TypeError(f"learner_params should be a dict of TrajectoryLearner "
                            f"parameters or None, got {type(self.learner_params).__name__}.")
        return TrajectoryLearner(**(self.learner_params or {}))

    def _fit(self, demonstrations, times, columns):
        """Fit a :class:`TrajectoryLearner` (``learner_params``) then :meth:`fit_from` it."""
        learner = self._make_learner().fit(demonstrations, times=times, columns=columns)
        return self.fit_from(learner)


class FromPreprocessed(Baseline):
    """A baseline that needs only step 1 of Fig. 1, the preprocessed demonstrations.

    ``fit`` preprocesses as :class:`TrajectoryLearner` does
    (:func:`keytraj.preprocessing.preprocess_demonstrations`, timed as
    ``"preprocessing"``); ``fit_from`` reuses a fitted learner's ``demonstrations_``
    and its preprocessing time.  Both set ``sources_`` (the demonstrations' files,
    None where unknown) and ``columns_``.  Subclasses store ``rate`` and
    ``smoothing_window`` and define ``_validate_params()``,
    ``_rates(raw) -> (learning_rate, rate)`` and
    ``_fit_preprocessed(demonstrations, dt, rate) -> self``, which sets
    ``demonstrations_``, ``dt_``, ``time_`` and ``trajectory_``.
    """

    #: The fitted learner attributes ``fit_from`` reads.
    _learner_attributes = ("demonstrations_", "dt_", "columns_")

    def _fit(self, demonstrations, times, columns):
        """Preprocess the demonstrations, then fit the baseline on them."""
        self._validate_params()
        self.timings_ = {}
        raw = as_demonstration_arrays(demonstrations, times=times, columns=columns,
                                      rate=100.0 if self.rate is None else self.rate)
        learning_rate, rate = self._rates(raw)
        with self._timed("preprocessing"):
            demos, learning_rate = preprocess_demonstrations(
                raw, rate=learning_rate, smoothing_window=self.smoothing_window)
        self.columns_ = tuple(raw[0].columns)
        self.sources_ = [r.source for r in raw]
        return self._fit_preprocessed(demos, 1.0 / learning_rate, rate)

    def fit_from(self, learner):
        """Fit the baseline on a fitted learner's preprocessed demonstrations.

        Parameters
        ----------
        learner : TrajectoryLearner
            Fitted; ``demonstrations_``, ``dt_`` and ``columns_`` are read (and
            ``rate_`` where the baseline needs it), and its preprocessing time.

        Returns
        -------
        self
        """
        check_learner(learner, self._learner_attributes, type(self).__name__)
        self._validate_params()
        self.timings_ = reused_timings(learner, ("preprocessing",))
        self.columns_ = tuple(learner.columns_)
        self.sources_ = list(getattr(learner, "sources_", None) or [None] * len(
            learner.demonstrations_))
        demos = [check_array(d, f"learner.demonstrations_[{m}]", ndim=2)
                 for m, d in enumerate(learner.demonstrations_)]
        self.learner_ = learner
        rate = getattr(learner, "rate_", None)
        return self._fit_preprocessed(demos, float(learner.dt_),
                                      None if rate is None else float(rate))
