"""Every method by name: fitting keytraj and its baselines, and comparing them (Section VI).

The command line (``learn --method``, ``compare``), ``keytraj demo`` and the HTML
report name the methods by :data:`METHODS`, build them with :func:`make_method`, fit
them with :func:`fit_methods` (each with only what it needs: the learner once, when a
method reads its key points, and every other baseline from it), and compare the
generalized trajectories with the demonstrations by eq. (8) (:func:`run_comparison`,
:mod:`keytraj.baselines.compare`).

This module imports no NumPy at import time, so that the command line can offer
``click.Choice(METHODS)`` without slowing down ``keytraj --help``.
"""
from __future__ import annotations

import importlib

from .._runtime.progress import bar
from .._runtime.timings import format_timings, timings_to_dict

__all__ = ["METHODS", "PAPER_LABELS", "method_class", "needs_learner", "make_method",
           "fit_baselines", "fit_methods", "fit_method", "run_comparison",
           "comparison_to_dict", "format_comparison"]

#: One row per method: command-line name -> (the paper's label, module, class, whether
#: it builds on a fitted TrajectoryLearner).  Gen1 is keytraj (the paper's method),
#: Gen2 and Gen3 the baselines of Section VI (Figs. 13-15), which read the learner's
#: HMM key points; GMM/GMR (Table III) and DBA (not in the paper) need only its
#: preprocessing.
_TABLE = {
    "keytraj": ("Gen1", "..learner", "TrajectoryLearner", True),
    "calinon": ("Gen2", "._calinon", "CalinonBaseline", True),
    "asfour": ("Gen3", "._asfour", "AsfourBaseline", True),
    "gmr": ("GMM/GMR", "._gmr", "GMRBaseline", False),
    "dba": ("DBA", "._dba", "DBABaseline", False),
}

#: The generalized trajectories keytraj can compute, by command-line name.
METHODS = tuple(_TABLE)

#: The paper's labels (Figs. 14-15) for each method name.
PAPER_LABELS = {name: row[0] for name, row in _TABLE.items()}


def _key(name):
    if not isinstance(name, str):
        raise TypeError(f"name should be a str, got {type(name).__name__}.")
    key = name.strip().lower()
    if key not in _TABLE:
        raise ValueError(f"name should be one of {list(METHODS)}, got {name!r}.")
    return key


def method_class(name: str) -> type:
    """The estimator class of a method: :class:`~keytraj.learner.TrajectoryLearner` or a baseline.

    Parameters
    ----------
    name : str
        One of :data:`METHODS`, case-insensitive.

    Returns
    -------
    type
    """
    _, module, cls, _ = _TABLE[_key(name)]
    return getattr(importlib.import_module(module, __package__), cls)


def needs_learner(name: str) -> bool:
    """Whether a method needs a fitted TrajectoryLearner (its HMM key points).

    True for ``"keytraj"``, ``"calinon"`` and ``"asfour"``; ``"gmr"`` and ``"dba"``
    need only the preprocessing.  Imports nothing.

    Parameters
    ----------
    name : str
        As in :func:`method_class`.

    Returns
    -------
    bool
        Whether :func:`fit_methods` fits the learner for it.
    """
    return _TABLE[_key(name)][3]


def make_method(name: str, **params):
    """Build a method by name: ``"keytraj"`` or a baseline.

    Parameters
    ----------
    name : str
        ``"keytraj"`` (:class:`~keytraj.learner.TrajectoryLearner`), ``"calinon"``,
        ``"asfour"``, ``"gmr"`` or ``"dba"`` (:data:`METHODS`); case-insensitive.
    **params
        Constructor parameters of that class.

    Returns
    -------
    TrajectoryLearner or baseline
        Unfitted.
    """
    return method_class(name)(**params)


def fit_baselines(learner, methods=("calinon", "asfour", "gmr"), params=None) -> dict:
    """Fit several baselines from one fitted learner (``fit_from``).

    Parameters
    ----------
    learner : TrajectoryLearner
        Fitted.
    methods : sequence of str
        Baseline names (:data:`METHODS` except ``"keytraj"``).
    params : dict, optional
        ``method -> dict`` of constructor parameters.

    Returns
    -------
    dict
        ``method -> fitted baseline``, in the order of ``methods``.
    """
    params = {} if params is None else params
    out = {}
    for name in methods:
        key = _key(name)
        if key == "keytraj":
            raise ValueError("methods should name baselines only, got 'keytraj' (pass the "
                             "fitted learner itself).")
        out[key] = make_method(key, **params.get(name, {})).fit_from(learner)
    return out


def _baseline_params(name, *, rate, gmr_components, random_state, settings):
    """Constructor parameters of a baseline fitted on its own, preprocessing as ``settings``.

    ``settings`` is the (unfitted) TrajectoryLearner the baseline would otherwise be
    derived from: the baseline then resamples and smooths exactly as it would have
    (``learning_rate``, ``smoothing_window``), and outputs at ``rate``.
    """
    learning_rate = settings.learning_rate if settings.learning_rate is not None else rate
    if name == "gmr":
        return {"n_components": gmr_components, "random_state": random_state,
                "rate": learning_rate, "smoothing_window": settings.smoothing_window}
    return {"rate": rate, "learning_rate": settings.learning_rate,
            "smoothing_window": settings.smoothing_window}


def fit_methods(demonstrations, names, *, rate=None, gmr_components=None, random_state=0,
                params=None, with_learner=False):
    """Fit the named methods, each with only what it needs.

    The :class:`~keytraj.learner.TrajectoryLearner` is fitted once, when a named
    method needs it (:func:`needs_learner`: ``"keytraj"``, ``"calinon"``,
    ``"asfour"``) or ``with_learner``; every baseline is then derived from it
    (``fit_from``: the preprocessing, and the key points, are shared).  Otherwise
    ``"gmr"`` and ``"dba"`` are fitted on their own, preprocessing as that learner
    would (its ``learning_rate`` and ``smoothing_window``), so their trajectories
    are the same either way.

    Parameters
    ----------
    demonstrations : list of Demonstration or array_like (N_m, D)
    names : sequence of str
        Among :data:`METHODS`.
    rate : float, optional
        The rate of the generalized trajectory (the learner's ``rate``).
    gmr_components : int, optional
        GMM components of the ``"gmr"`` baseline (default: BIC).
    random_state : int
        Seed of the GMM.
    params : dict, optional
        Further :class:`~keytraj.learner.TrajectoryLearner` arguments.
    with_learner : bool, default False
        Fit the learner even when no named method needs it (for its figures).

    Returns
    -------
    (TrajectoryLearner or None, dict)
        The fitted learner (None when it was not needed) and ``{name: estimator}``;
        ``"keytraj"`` maps to the learner.
    """
    keys = [_key(n) for n in names]
    settings = make_method("keytraj", rate=rate, **(params or {}))
    learner = None
    fitted = {}
    bparams = {"gmr": {"n_components": gmr_components, "random_state": random_state}}
    with bar(total=len(keys) + 1, desc="fitting") as progress:
        if with_learner or any(needs_learner(k) for k in keys):
            progress.set_description("learning keytraj")
            learner = settings.fit(demonstrations)
        progress.update()
        for key in keys:
            if key == "keytraj":
                fitted[key] = learner
            elif learner is not None:
                progress.set_description(f"fitting {key}")
                fitted.update(fit_baselines(learner, methods=[key], params=bparams))
            else:
                progress.set_description(f"fitting {key}")
                fitted[key] = make_method(key, **_baseline_params(
                    key, rate=rate, gmr_components=gmr_components, random_state=random_state,
                    settings=settings)).fit(demonstrations)
            progress.update()
    return learner, {n: fitted[k] for n, k in zip(names, keys)}


def fit_method(method, demonstrations, *, rate=None, gmr_components=None, with_learner=False,
               **params):
    """Fit one method with only what it needs; see :func:`fit_methods`.

    Returns
    -------
    (TrajectoryLearner or None, estimator)
        The learner when it was fitted (``method`` needs it, or ``with_learner``),
        else None; and the method's fitted estimator (the learner itself for
        ``"keytraj"``).
    """
    learner, fitted = fit_methods(demonstrations, [method], rate=rate,
                                  gmr_components=gmr_components, params=params,
                                  with_learner=with_learner)
    return learner, fitted[method]


def run_comparison(demonstrations, names, *, references=None, rate=None, gmr_components=None,
                   params=None, random_state=0) -> dict:
    """Fit the named methods, then compare them (eq. 8) with the demonstrations.

    The demonstrations are compared as preprocessed (resampled, smoothed) and named
    by their short file names (:func:`keytraj.io.short_names`).

    Parameters
    ----------
    demonstrations : list of Demonstration or array_like (N_m, D)
    names : sequence of str
        Among :data:`METHODS`.
    references : sequence of int, optional
        DTW reference demonstrations (0-based); default
        :func:`keytraj.baselines.compare.default_references`.
    rate, gmr_components, params, random_state
        As in :func:`fit_methods`.

    Returns
    -------
    dict
        ``{"model": learner or None, "estimators": {name: baseline}, "results": [linear,
        dtw(ref), ...] (ComparisonResult, see keytraj.baselines.compare.compare_all),
        "timings": {label: timings_}}`` with the timings of keytraj (Table II) and
        GMM/GMR (Table III) when it was fitted.
    """
    from .compare import compare_all

    model, fitted = fit_methods(demonstrations, names, rate=rate,
                                gmr_components=gmr_components, random_state=random_state,
                                params=params)
    trajectories = {f"{n} ({PAPER_LABELS[n]})": fitted[n] for n in names}
    # the preprocessed demonstrations (and their sources): the learner's, or else those
    # of the first baseline (gmr and dba preprocess as the learner does)
    preprocessed = model if model is not None else fitted[names[0]]
    with bar(total=None, desc="comparing by eq. (8)"):
        results = compare_all(trajectories, preprocessed, references=references)
    timing = {f"{n} ({PAPER_LABELS[n]})": fitted[n].timings_
              for n in names if n in ("keytraj", "gmr")}
    estimators = {n: e for n, e in fitted.items() if n != "keytraj"}
    return {"model": model, "estimators": estimators, "results": results, "timings": timing}


def comparison_to_dict(report, *, timings=False) -> dict:
    """The JSON of ``keytraj compare --json``: ``{"cases": [...], "timings": {...}}``.

    Parameters
    ----------
    report : dict
        :func:`run_comparison`'s result.
    timings : bool, default False
        Also the ``(cpu_s, wall_s)`` per step of each timed method.

    Returns
    -------
    dict
    """
    out = {"cases": [r.to_dict() for r in report["results"]]}
    if timings:
        out["timings"] = {k: timings_to_dict(v) for k, v in report["timings"].items()}
    return out


def format_comparison(report, *, timings=False) -> str:
    """Fig. 15 as text (:func:`keytraj.baselines.compare.format_summary`), then Tables II/III.

    Parameters
    ----------
    report : dict
        :func:`run_comparison`'s result.
    timings : bool, default False
        Also the CPU times of each timed method.

    Returns
    -------
    str
    """
    from .compare import format_summary

    parts = [format_summary(report["results"])]
    if timings:
        for name, t in report["timings"].items():
            parts.append(f"\nCPU times, {name} (Table {'II' if 'Gen1' in name else 'III'}):")
            parts.append(format_timings(t))
    return "\n".join(parts)
