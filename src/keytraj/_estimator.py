"""What every trajectory estimator shares: step timings and the fitted-trajectory view.

:class:`~keytraj.learner.TrajectoryLearner` and the baselines of
:mod:`keytraj.baselines` all record the CPU and wall time of each step in
``timings_`` (the rows of the paper's Tables II and III) and expose ``time_``,
``trajectory_`` and ``columns_`` once fitted.
"""
from __future__ import annotations

import inspect
import time as _time
from contextlib import contextmanager

__all__ = ["TrajectoryEstimator"]


class TrajectoryEstimator:
    """Base: parameters from ``__init__``, ``_timed(step)``, ``_check_fitted()``.

    As scikit-learn's ``BaseEstimator``: ``__init__`` only stores its keyword arguments
    under their own names, and :meth:`get_params` reads the names from its signature,
    so no hand-written list can drift from it.
    """

    @classmethod
    def _get_param_names(cls):
        """The keyword parameters of ``__init__``, in the order of its signature."""
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]

    def get_params(self) -> dict:
        """Return the constructor parameters as a dict (scikit-learn style)."""
        return {name: getattr(self, name) for name in self._get_param_names()}

    def set_params(self, **params):
        """Set constructor parameters by name; return ``self``."""
        valid = self._get_param_names()
        for name, value in params.items():
            if name not in valid:
                raise ValueError(f"{name!r} is not a parameter of {type(self).__name__}; "
                                 f"the parameters are {', '.join(valid)}.")
            setattr(self, name, value)
        return self

    @contextmanager
    def _timed(self, step):
        """Add the CPU and wall seconds of the ``with`` block to ``timings_[step]``."""
        cpu0, wall0 = _time.process_time(), _time.perf_counter()
        try:
            yield
        finally:
            cpu, wall = self.timings_.get(step, (0.0, 0.0))
            self.timings_[step] = (cpu + _time.process_time() - cpu0,
                                   wall + _time.perf_counter() - wall0)

    def _check_fitted(self):
        if not hasattr(self, "trajectory_"):
            raise RuntimeError(f"This {type(self).__name__} is not fitted yet; call fit "
                               "first.")

    def to_frame_dict(self):
        """Return ``{"t": time_, column: values, ...}`` of the generalized trajectory."""
        self._check_fitted()
        out = {"t": self.time_}
        for i, c in enumerate(self.columns_):
            out[c] = self.trajectory_[:, i]
        return out
