"""Screening of the demonstrators before learning (Section V-A, Figs. 5 and 10).

The paper adds "a preliminary step for evaluation of the demonstrators'
performance": for every subject the speeds, accelerations and jerks of all his
demonstrations are pooled and compared with box plots (Fig. 5).  Subject 4,
whose accelerations and jerks deviate most, is dropped before learning, and the
generalized trajectory is compared with the demonstrations the same way
(Fig. 10).

This package computes those distributions (:func:`motion_statistics`), their
summary statistics and an automatic, documented outlier rule (:func:`screen`),
and groups files by subject from their names (:func:`group_labels`).  The box
plots are :func:`keytraj.report.plotting.plot_screening`.

Beyond the paper, :func:`screen` also runs consistency checks (:data:`CHECKS`)
for what a person sees in the recordings: intermittent jerks, tracking glitches
(:func:`keytraj.preprocessing.spike_mask`, repaired by
:func:`repair_demonstrations`), marker swaps, a different or incomplete path,
long pauses and a wrong scale or offset, with one rule (:func:`upper_outliers`)
and a reason in words for every outlier.  :func:`warn_if_paths_differ` is the
cheap path check ``keytraj learn`` runs before fitting.  ``docs/screening.md``
gives the detection and false-alarm rates measured by ``benchmarks/screening.py``.

Conventions
-----------
* The demonstrations are preprocessed exactly as the learner does it, and the
  derivatives are repeated :func:`numpy.gradient` at the uniform rate
  (:func:`derivative_magnitudes`).
* Positions (``x, y, z``, or every non-angle column when there is no ``x, y,
  z``) and orientations (``roll, pitch, yaw``) are separate blocks: their units
  differ (mm/s vs rad/s).  The orientation "speed" is the norm of the Euler-angle
  rates, not the angular velocity; it is a consistency measure, not physics.

Layout: :mod:`~keytraj.screening._motion` (the derivatives),
:mod:`~keytraj.screening._rules` (the outlier rules),
:mod:`~keytraj.screening._screen` (:func:`screen`, step by step),
:mod:`~keytraj.screening._checks` (the consistency checks),
:mod:`~keytraj.screening._result` (:class:`ScreeningResult`) and
:mod:`~keytraj.screening._repair` (:func:`repair_demonstrations`).
"""
from ._checks import (
    CHECK_LIMITS,
    CHECKS,
    JERK_TAIL_AT_SPEED,
    consistency_checks,
    path_measures,
    shape_distances,
    shared_path_check,
    warn_if_paths_differ,
)
from ._motion import (
    QUANTITIES,
    MotionSamples,
    _split_columns,  # noqa: F401  (the block split, used by keytraj.report and plotting)
    derivative_magnitudes,
    motion_statistics,
)
from ._repair import repair_demonstrations
from ._result import ScreeningResult
from ._rules import robust_outliers, tempo_corrected, upper_outliers
from ._screen import CRITERIA, PAPER_AT_SPEED, group_labels, screen

__all__ = [
    "CHECKS",
    "CHECK_LIMITS",
    "CRITERIA",
    "JERK_TAIL_AT_SPEED",
    "PAPER_AT_SPEED",
    "QUANTITIES",
    "MotionSamples",
    "ScreeningResult",
    "consistency_checks",
    "derivative_magnitudes",
    "group_labels",
    "motion_statistics",
    "path_measures",
    "repair_demonstrations",
    "robust_outliers",
    "screen",
    "shape_distances",
    "shared_path_check",
    "tempo_corrected",
    "upper_outliers",
    "warn_if_paths_differ",
]
