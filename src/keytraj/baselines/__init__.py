"""The methods keytraj is compared with (Section VI of the paper), and the comparison.

Every baseline has the interface of :class:`keytraj.learner.TrajectoryLearner`:
``fit(demonstrations) -> self`` and the learned attributes ``time_`` (L,),
``trajectory_`` (L, D), ``columns_`` and ``timings_`` (step -> (cpu_s, wall_s)).
``fit_from(learner)`` (or the class method ``from_learner(learner, **params)``)
reuses the intermediate results of an already fitted ``TrajectoryLearner`` instead
of recomputing them, which is what ``keytraj compare`` and the demo do.

Gen2, :class:`CalinonBaseline` (paper ref. [11], Fig. 13)
    A smoothing spline through the key points of the most likely demonstration X_y,
    at its own times.  Needs the learner's HMM key points.
Gen3, :class:`AsfourBaseline` (paper ref. [21])
    Linear interpolation of the key points common to every demonstration, at their
    mean DTW-aligned times.  Needs the learner's HMM key points and alignment.
GMM/GMR, :class:`GMRBaseline` (paper ref. [4], Table III, Fig. 16)
    DTW alignment against one demonstration, a Gaussian mixture on the (t, x)
    samples, Gaussian mixture regression :func:`gmr` over t.  Needs only the
    preprocessing (fitted on its own, or on a learner's preprocessed demonstrations).
DBA, :class:`DBABaseline` (Petitjean et al. 2011; not in the paper)
    The DTW barycenter (:func:`dtw_barycenter`) of the demonstrations from their
    medoid, re-timed to their mean duration.  Needs only the preprocessing.

:mod:`keytraj.baselines.methods` names every method (:data:`METHODS`, with
``"keytraj"``, and :data:`PAPER_LABELS`: Gen1, Gen2, Gen3, GMM/GMR, DBA), builds
them (:func:`make_method`) and fits them (:func:`fit_methods`,
:func:`fit_baselines`); :mod:`keytraj.baselines.compare` is the eq. (8) comparison
of the paper's Figs. 14-15 (:func:`run_comparison` does both).

Every name here is imported on first use (PEP 562), so ``import keytraj.baselines``
and its ``methods`` module cost no NumPy, SciPy or scikit-learn import.
"""
from __future__ import annotations

import importlib

#: Public names and the module (relative to this package) that defines each.
_LAZY = {
    "CalinonBaseline": "._calinon",
    "AsfourBaseline": "._asfour",
    "GMRBaseline": "._gmr",
    "gmr": "._gmr",
    "GMR_TIMING_STEPS": "._gmr",
    "DBABaseline": "._dba",
    "DBA_TIMING_STEPS": "._dba",
    "dtw_barycenter": "..dtw",
    "METHODS": ".methods",
    "PAPER_LABELS": ".methods",
    "needs_learner": ".methods",
    "make_method": ".methods",
    "fit_baselines": ".methods",
    "fit_methods": ".methods",
    "fit_method": ".methods",
    "run_comparison": ".methods",
    "comparison_to_dict": ".methods",
    "format_comparison": ".methods",
}

#: The baselines of the paper's Section VI, and those beyond it, as name -> class.
_REGISTRIES = {"BASELINES": ("calinon", "asfour", "gmr"), "EXTRA_BASELINES": ("dba",)}

__all__ = [*_LAZY, *_REGISTRIES]  # noqa: PLE0604 (the dicts' keys, all str)


def __getattr__(name):
    if name in _REGISTRIES:
        from .methods import method_class

        value = {n: method_class(n) for n in _REGISTRIES[name]}
    elif name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
