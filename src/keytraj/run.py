"""One learning run, from the files read to the trajectory written.

``keytraj learn``, ``keytraj report`` and ``keytraj batch`` all do the same thing:
read the demonstrations, screen them (and drop the outliers, if asked), fit a method,
and check the result against the robot limits.  :func:`learn_run` is that sequence,
and :class:`Run` what it produced; the commands only parse their options and print.
"""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Run"]


@dataclass
class Run:
    """What one run read, screened, learned and wrote.

    Attributes
    ----------
    demonstrations : list of Demonstration
        Every demonstration read (after ``--columns`` and ``--repair-spikes``), before
        screening: the report's inputs table.
    sources : list of str
        Their file names, in the same order.
    kept : list of int
        Indices into ``demonstrations`` of those learned from (all, unless outliers
        were dropped).
    screening : ScreeningResult or None
        The screening of all ``demonstrations`` (None when it was not run).
    dropped : list of int
        Indices into ``demonstrations`` dropped before learning (a subset of what the
        screening flagged; empty unless outliers were dropped).
    method : str
        The method whose trajectory is written (:data:`keytraj.baselines.METHODS`).
    estimator : fitted estimator
        That method's fitted estimator (``time_``, ``trajectory_``, ``columns_``).
    model : TrajectoryLearner or None
        The fitted keytraj learner, when the method needed it (always for
        ``"keytraj"``; the report's learning sections read it).
    limits : keytraj.limits.LimitResult
        The estimator's trajectory checked against the robot limits; its ``time`` and
        ``trajectory`` are what is written.
    comparison : dict or None
        :func:`keytraj.baselines.run_comparison`'s result, when asked.
    units : str or None
        The position unit of the demonstrations, when known.
    """

    demonstrations: list
    sources: list
    kept: list
    screening: object
    method: str
    estimator: object
    limits: object
    model: object = None
    dropped: list = field(default_factory=list)
    comparison: dict | None = None
    units: str | None = None

    @property
    def time(self):
        """The time stamps (s) of the trajectory written."""
        return self.limits.time

    @property
    def trajectory(self):
        """The trajectory written, (n, D)."""
        return self.limits.trajectory
