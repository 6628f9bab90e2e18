"""One learning run, from the files read to the trajectory written.

``keytraj learn``, ``keytraj report`` and ``keytraj batch`` all do the same thing:
read the demonstrations, screen them (and drop the outliers, if asked), fit a method,
and check the result against the robot limits.  :func:`learn_run` is that sequence,
and :class:`Run` what it produced; the commands only parse their options and print.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Run", "learn_run", "output_metadata", "tube_metadata", "rests_metadata"]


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


def learn_run(demonstrations, *, method: str = "keytraj", params: dict | None = None,
              rate: float | None = None, gmr_components: int | None = None,
              repair_spikes: bool = False, drop_outliers: bool = False, groups=None,
              screen: bool = False, max_speed: float | None = None,
              max_acc: float | None = None, retime: bool = False,
              compare=None, references=None, frames=None) -> Run:
    """Screen, learn and check one task: what ``keytraj learn`` and ``report`` do.

    Parameters
    ----------
    demonstrations : list of Demonstration
        As read (:meth:`keytraj.inputs.InputOptions.read`).
    method : str
        One of :data:`keytraj.baselines.METHODS`.
    params : dict, optional
        :class:`~keytraj.learner.TrajectoryLearner` parameters.
    rate : float, optional
        The rate of the generalized trajectory (default: the recordings').
    gmr_components : int, optional
        GMM components of ``method="gmr"`` (default: by BIC).
    repair_spikes : bool
        Interpolate over tracking glitches first
        (:func:`keytraj.screening.repair_demonstrations`).
    drop_outliers : bool
        Screen the demonstrations and learn only from those not flagged.
    groups : list of str, optional
        The subject of every demonstration, to screen subjects instead of
        demonstrations (:func:`keytraj.screening.group_labels`).
    screen : bool
        Screen even when nothing is dropped (the report shows the screening).
    max_speed, max_acc, retime
        The robot limits (:func:`keytraj.limits.apply_limits`).
    compare : sequence of str, optional
        Also fit these methods and compare all by eq. (8)
        (:func:`keytraj.baselines.methods.run_comparison`).
    references : list of int, optional
        The demonstrations to DTW-scale against in the comparison.
    frames : dict, optional
        Task frames, ``{name: one pose per demonstration}`` in the order of
        ``demonstrations`` (:func:`keytraj.adaptation.read_task_frames`): the model's
        frame model is fitted on those of the demonstrations learned from, for
        :meth:`~keytraj.learner.TrajectoryLearner.adapt`.

    Returns
    -------
    Run
    """
    from . import screening as _screening
    from .limits import apply_limits

    params = dict(params or {})
    demos = list(demonstrations)
    if repair_spikes:
        demos = _screening.repair_demonstrations(demos)
    result = None
    if drop_outliers or screen:
        # at the rate the learner learns at (its learning_rate), as the learner smooths
        result = _screening.screen(demos, groups=groups, rate=rate,
                                   learning_rate=params.get("learning_rate", 100.0),
                                   smoothing_window=params.get("smoothing_window", 10))
    if not drop_outliers:
        _screening.warn_if_paths_differ(demos)
    kept = result.kept() if drop_outliers else list(range(len(demos)))
    dropped = [i for i in range(len(demos)) if i not in kept]
    learn_from = [demos[i] for i in kept]
    comparison = None
    if compare:
        from .baselines.methods import run_comparison

        wanted = list(dict.fromkeys(["keytraj", *compare, method]))
        comparison = run_comparison(learn_from, wanted, references=references, rate=rate,
                                    gmr_components=gmr_components, params=params)
        model = comparison["model"]
        estimator = model if method == "keytraj" else comparison["estimators"][method]
    else:
        from .baselines.methods import fit_method

        # gmr and dba need no learner; it is fitted for them only when the report
        # (screen) or task frames want its model
        model, estimator = fit_method(method, learn_from, rate=rate,
                                      gmr_components=gmr_components,
                                      with_learner=screen or frames is not None, **params)
    if frames is not None and model is not None:
        from .adaptation import fit_frame_model

        fit_frame_model(model, {name: np.asarray(poses)[kept] for name, poses in frames.items()})
    units = getattr(demos[0], "units", None)
    limits = apply_limits(estimator.time_, estimator.trajectory_, estimator.columns_,
                          max_speed=max_speed, max_acc=max_acc, retime=retime,
                          unit=units or "units")
    return Run(demonstrations=demos, sources=[_source(d, i) for i, d in enumerate(demos)],
               kept=kept, screening=result, method=method, estimator=estimator,
               limits=limits, model=model, dropped=dropped, comparison=comparison,
               units=units)


def _source(demonstration, index):
    source = getattr(demonstration, "source", None)
    return str(source) if source is not None else f"demonstrations[{index}]"


def output_metadata(*, method: str, params: dict, sources, units=None, **extra) -> dict:
    """The metadata written with a trajectory (JSON output, NPZ, ROS bag, summaries).

    ``{"keytraj_version", "method", "params", "sources", "units", **extra}``.
    """
    from ._version import __version__

    return {"keytraj_version": __version__, "method": method, "params": params,
            "sources": [str(s) for s in sources], "units": units, **extra}


def tube_metadata(model) -> dict:
    """``{"std": ...}``: the variability tube of ``model`` for the output metadata.

    ``{"std": {"columns", "time", "values"}}`` with ``model.std_`` (n, D) on the learned
    time axis (before any retiming), angles in radians; ``{}`` for a model without a
    tube (a baseline, or a model file saved before the tube).
    """
    std = getattr(model, "std_", None)
    if std is None:
        return {}
    return {"std": {"columns": list(model.columns_), "time": np.asarray(model.time_).tolist(),
                    "values": np.asarray(std).tolist()}}


def rests_metadata(model) -> dict:
    """``{"rests": [...]}``: the stops of ``model`` for the output metadata.

    One :meth:`keytraj.rests.Rest.as_dict` per stop of ``model.rests_`` (start,
    duration and end in s on the learned time axis, before any retiming; the pose
    held, by column; how many demonstrations rest there; the columns held still),
    ``[]`` for a learner that found no shared rest; ``{}`` for a model without
    ``rests_`` (a baseline, or a model file saved before rests were kept).
    """
    rests = getattr(model, "rests_", None)
    if rests is None:
        return {}
    return {"rests": [r.as_dict(model.columns_) for r in rests]}
