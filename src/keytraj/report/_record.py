"""What a report shows about one run (:class:`RunRecord`), and the warnings it lists."""
from __future__ import annotations

import warnings as _warnings
from contextlib import contextmanager
from dataclasses import dataclass, field

from .._validation import KeytrajWarning


@dataclass
class RunRecord:
    """Everything a report shows about one run.

    Attributes
    ----------
    model : TrajectoryLearner
        Fitted.
    demos : list of Demonstration
        Every demonstration read (before screening), for the inputs table.
    command : str
        The command line that reproduces the run.
    kept : list of int, optional
        Indices into ``demos`` of the demonstrations learned from (default: all).
    screening : ScreeningResult, optional
    method : str
        The generalized trajectory written (``"keytraj"`` or a baseline).
    estimator : fitted estimator, optional
        The baseline of ``method`` (default: the model).
    result_time, result_trajectory : ndarray, optional
        The trajectory written, after ``--retime`` (default: the estimator's).
    limits : dict, optional
        ``{"max_speed", "max_acc", "unit", "violations": [Violation],
        "retimed": bool}``.
    comparison : dict, optional
        :func:`keytraj.baselines.methods.run_comparison`'s result.
    warnings : list of str
        Every warning of the run, in order.
    options : dict
        Every option of the command (shown with the parameters).
    """

    model: object
    demos: list
    command: str = ""
    kept: list | None = None
    screening: object = None
    method: str = "keytraj"
    estimator: object = None
    result_time: object = None
    result_trajectory: object = None
    limits: dict | None = None
    comparison: dict | None = None
    warnings: list = field(default_factory=list)
    options: dict = field(default_factory=dict)

    @classmethod
    def from_run(cls, run, *, command: str = "", warnings=(), options=None) -> RunRecord:
        """The record of a :class:`keytraj.run.Run`.

        Parameters
        ----------
        run : keytraj.run.Run
            What the run read, screened, learned and wrote; its ``model`` must be
            the fitted :class:`~keytraj.learner.TrajectoryLearner` and its
            ``screening`` the screening of all ``demonstrations`` (None: the report
            says it was not run).
        command : str
            The command line that reproduces the run.
        warnings : iterable of str
            Every warning of the run, in order (:func:`record_warnings`).
        options : dict, optional
            The command's options, shown with the parameters (values are shown as
            JSON; paths and other objects by their ``str``).

        Returns
        -------
        RunRecord
        """
        lim = run.limits
        limits = {"max_speed": lim.max_speed, "max_acc": lim.max_acc,
                  "unit": run.units or lim.unit, "violations": list(lim.violations),
                  "retimed": bool(lim.retimed)}
        return cls(model=run.model, demos=list(run.demonstrations), command=command,
                   kept=list(run.kept), screening=run.screening, method=run.method,
                   estimator=run.estimator, result_time=run.time,
                   result_trajectory=run.trajectory, limits=limits,
                   comparison=run.comparison, warnings=list(warnings),
                   options=dict(options or {}))


@contextmanager
def record_warnings():
    """Collect the messages of every :class:`KeytrajWarning` shown in the block.

    The warnings are still shown as usual (the previous ``warnings.showwarning``
    is called); the yielded list receives each message as it is shown.

    Yields
    ------
    list of str
    """
    seen = []
    old = _warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, KeytrajWarning):
            seen.append(str(message))
        return old(message, category, filename, lineno, file, line)

    _warnings.showwarning = show
    try:
        yield seen
    finally:
        _warnings.showwarning = old
