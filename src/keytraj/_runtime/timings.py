"""Table II / III as text and as JSON: the step timings every estimator records.

Every :class:`~keytraj._estimator.TrajectoryEstimator` keeps ``timings_``, an
ordered ``{step: (cpu_seconds, wall_seconds)}``; these helpers are shared by the
command line, ``keytraj demo`` and the HTML report.
"""
from __future__ import annotations

__all__ = ["format_timings", "timings_to_dict"]


def format_timings(timings) -> str:
    """Table II as text: CPU and wall seconds per step, and their totals.

    Parameters
    ----------
    timings : dict of str -> (float, float)
        ``{step: (cpu, wall)}``, e.g. a fitted estimator's ``timings_``.

    Returns
    -------
    str
        A header row, one row per step (underscores shown as spaces) and a total.
    """
    rows = [f"{'step':<28}{'CPU s':>10}{'wall s':>10}"]
    total_c = total_w = 0.0
    for step, (c, w) in timings.items():
        rows.append(f"{step.replace('_', ' '):<28}{c:>10.3f}{w:>10.3f}")
        total_c += c
        total_w += w
    rows.append(f"{'total':<28}{total_c:>10.3f}{total_w:>10.3f}")
    return "\n".join(rows)


def timings_to_dict(timings) -> dict:
    """``{step: {"cpu": float, "wall": float}}``, JSON-ready."""
    return {s: {"cpu": float(c), "wall": float(w)} for s, (c, w) in timings.items()}
