"""Fitting keytraj and its baselines together, and comparing them (Section VI).

The command line (``learn --method``, ``compare``), ``keytraj demo`` and the HTML
report all fit the learner once and derive every baseline from it
(:func:`keytraj.baselines.fit_baselines`), then compare the generalized
trajectories with the demonstrations by eq. (8) (:mod:`keytraj.compare`).  This
module holds that sequence so that none of them repeats it.
"""
from __future__ import annotations

from ._runtime.progress import bar
from ._runtime.timings import format_timings, timings_to_dict

__all__ = ["METHODS", "fit_methods", "fit_method", "run_comparison", "comparison_to_dict",
           "format_comparison"]

#: The generalized trajectories keytraj can compute: the paper's and Section VI's baselines.
METHODS = ("keytraj", "calinon", "asfour", "gmr", "dba")


def fit_methods(demos, names, *, rate=None, gmr_components=None, random_state=0,
                params=None):
    """Fit the learner once, then every baseline in ``names`` from it (``fit_from``).

    Parameters
    ----------
    demos : list of Demonstration or array_like (N_m, D)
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

    Returns
    -------
    (TrajectoryLearner, dict)
        The fitted learner and ``{name: estimator}``; ``"keytraj"`` maps to the learner.
    """
    from .baselines import fit_baselines
    from .learner import TrajectoryLearner

    base = [n for n in names if n != "keytraj"]
    bparams = {"gmr": {"n_components": gmr_components, "random_state": random_state}}
    fitted = {}
    with bar(total=1 + len(base), desc="learning keytraj") as progress:
        model = TrajectoryLearner(rate=rate, **(params or {})).fit(demos)
        progress.update()
        for name in base:
            progress.set_description(f"fitting {name}")
            fitted.update(fit_baselines(model, methods=[name], params=bparams))
            progress.update()
    return model, {n: model if n == "keytraj" else fitted[n] for n in names}


def fit_method(method, demos, *, rate=None, gmr_components=None, **params):
    """Fit the learner, then the baseline ``method`` from it; return (learner, estimator)."""
    model, fitted = fit_methods(demos, [method], rate=rate, gmr_components=gmr_components,
                                params=params)
    return model, fitted[method]


def run_comparison(demos, names, *, references=None, rate=None, gmr_components=None,
                   params=None, random_state=0):
    """Fit keytraj and the named baselines, then compare them (eq. 8) with the demos.

    Returns
    -------
    dict
        ``{"model": learner, "estimators": {name: baseline}, "results": [linear,
        dtw(ref), ...] (ComparisonResult, see keytraj.compare.compare_all),
        "timings": {label: timings_}}`` with the timings of keytraj (Table II) and
        GMM/GMR (Table III) when it was fitted.
    """
    from .baselines import PAPER_LABELS
    from .compare import compare_all

    model, fitted = fit_methods(demos, names, rate=rate, gmr_components=gmr_components,
                                random_state=random_state, params=params)
    trajectories = {f"{n} ({PAPER_LABELS[n]})": fitted[n] for n in names}
    with bar(total=None, desc="comparing by eq. (8)"):
        results = compare_all(trajectories, model, references=references)
    timing = {f"{n} ({PAPER_LABELS[n]})": fitted[n].timings_
              for n in names if n in ("keytraj", "gmr")}
    estimators = {n: e for n, e in fitted.items() if n != "keytraj"}
    return {"model": model, "estimators": estimators, "results": results, "timings": timing}


def comparison_to_dict(report, *, timings=False) -> dict:
    """The JSON of ``keytraj compare --json``: ``{"cases": [...], "timings": {...}}``."""
    out = {"cases": [r.to_dict() for r in report["results"]]}
    if timings:
        out["timings"] = {k: timings_to_dict(v) for k, v in report["timings"].items()}
    return out


def format_comparison(report, *, timings=False) -> str:
    """Fig. 15 as text (:func:`keytraj.compare.format_summary`), then Tables II/III."""
    from .compare import format_summary

    parts = [format_summary(report["results"])]
    if timings:
        for name, t in report["timings"].items():
            parts.append(f"\nCPU times, {name} (Table {'II' if 'Gen1' in name else 'III'}):")
            parts.append(format_timings(t))
    return "\n".join(parts)
