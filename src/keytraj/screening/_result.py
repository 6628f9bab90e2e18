"""What :func:`keytraj.screening.screen` returns: :class:`ScreeningResult`."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ScreeningResult:
    """The outcome of :func:`screen`.

    Attributes
    ----------
    samples : list of MotionSamples
        Per demonstration, in input order.
    sources : list of str
        The demonstrations' labels (source paths as given, or ``"demo <m>"``).
    groups : list of str or None
        The group label of every demonstration, None when screened per demo.
    units : list of str
        The screened units, in order: the group labels (first-appearance order),
        or the sources.
    statistics : dict
        ``unit -> {"n_demos", "position": {quantity: summary}, "orientation": ...}``,
        each summary ``{"median", "q1", "q3", "p95", "max", "n"}`` of the pooled
        samples of the unit.
    scores : dict
        ``unit -> {criterion: {"value", "z", "ratio", "flag"}}`` for every
        criterion of the outlier rule.
    flagged : list of str
        The units flagged as inconsistent.
    outliers : list of str
        The sources of every flagged demonstration (all demos of a flagged group).
    rule : dict
        The rule's parameters (criteria, threshold, min_ratio, checks).
    reasons : dict
        ``source -> [reason, ...]`` for every outlier, in words (e.g.
        ``"jerk p99 4.8x the median demonstration's"``), and for demonstrations
        with repairable tracking glitches.
    demo_stats : dict
        ``source -> {"position": {quantity: {"median", "p95", "p99"}},
        "orientation": ..., "checks": {measure: value}}`` per demonstration.
    check_scores : dict
        ``check -> {"values", "z", "ratio", "flags"}`` of :func:`consistency_checks`.
    spikes : dict
        ``source -> number of spike frames`` for demonstrations with tracking glitches.
    """

    samples: list
    sources: list
    groups: list | None
    units: list
    statistics: dict
    scores: dict
    flagged: list
    outliers: list
    rule: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    demo_stats: dict = field(default_factory=dict)
    check_scores: dict = field(default_factory=dict)
    spikes: dict = field(default_factory=dict)

    def members(self, unit) -> list[int]:
        """Indices of the demonstrations in ``unit``."""
        if self.groups is None:
            return [i for i, s in enumerate(self.sources) if s == unit]
        return [i for i, g in enumerate(self.groups) if g == unit]

    def pooled(self, unit, quantity: str, block: str = "position") -> np.ndarray:
        """All samples of ``quantity`` (see :data:`QUANTITIES`) of ``unit``, concatenated."""
        parts = []
        for i in self.members(unit):
            b = getattr(self.samples[i], block)
            if b:
                parts.append(b[quantity])
        return np.concatenate(parts) if parts else np.empty(0)

    def kept(self) -> list[int]:
        """Indices of the demonstrations that were not flagged."""
        bad = set(self.outliers)
        return [i for i, s in enumerate(self.sources) if s not in bad]

    def to_dict(self) -> dict:
        """JSON-ready ``{"outliers": [...], "statistics": {...}, ...}``."""
        def clean(x):
            if isinstance(x, dict):
                return {str(k): clean(v) for k, v in x.items()}
            if isinstance(x, (list, tuple)):
                return [clean(v) for v in x]
            if isinstance(x, (np.floating, float)):
                x = float(x)
                return x if np.isfinite(x) else (None if np.isnan(x) else
                                                 ("inf" if x > 0 else "-inf"))
            if isinstance(x, (np.integer,)):
                return int(x)
            if isinstance(x, np.bool_):
                return bool(x)
            return x

        return clean({
            "outliers": list(self.outliers),
            "reasons": {k: list(v) for k, v in self.reasons.items()},
            "stats": self.demo_stats,
            "spikes": dict(self.spikes),
            "checks": self.check_scores,
            "flagged": list(self.flagged),
            "grouped": self.groups is not None,
            "groups": None if self.groups is None else dict(zip(self.sources, self.groups)),
            "statistics": self.statistics,
            "scores": self.scores,
            "rule": self.rule,
        })

    def format_table(self) -> str:
        """A fixed-width text table: one row per unit, medians and p95 of |a| and |j|."""
        head = ["unit", "demos", "speed med", "acc med", "acc p95", "jerk med", "jerk p95",
                "jerk p99", "rough"]
        crit = list(self.rule.get("criteria", ()))
        short = {"speed": "spd", "acceleration": "acc", "jerk": "jerk",
                 "roughness": "rough"}
        head += [("z ori " if c.startswith("orientation.") else "z ")
                 + short[c.rpartition(".")[2]] for c in crit] + ["flag"]
        rows = []
        for u in self.units:
            st = self.statistics[u]["position"]
            row = [str(u), str(self.statistics[u]["n_demos"])]
            for q, k in (("speed", "median"), ("acceleration", "median"),
                         ("acceleration", "p95"), ("jerk", "median"), ("jerk", "p95"),
                         ("jerk", "p99")):
                row.append(f"{st[q][k]:.4g}" if q in st else "-")
            row.append(f"{st['roughness']:.3g}" if "roughness" in st else "-")
            for c in crit:
                z = self.scores[u][c]["z"]
                row.append("inf" if np.isinf(z) else f"{z:.2f}")
            row.append("OUTLIER" if u in self.flagged else "")
            rows.append(row)
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]

        def fmt(r):
            return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                             for i, (c, w) in enumerate(zip(r, widths)))

        lines = [fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows]
        lines.append(f"rule: {', '.join(crit)}: modified z-score of the log > "
                     f"{self.rule.get('threshold')} and > {self.rule.get('min_ratio')} x the "
                     f"median unit (medians in unit/s^k; rough = med|j| / med|a|, 1/s)")
        if self.rule.get("checks"):
            lines.append("checks: " + ", ".join(self.rule["checks"]) + ": one-sided robust "
                         "z-score of the log vs the lower median > "
                         f"{self.rule.get('threshold')} and a minimum ratio per check "
                         "(keytraj.screening.CHECK_LIMITS)")
        if self.outliers:
            lines.append("outliers: " + ", ".join(self.outliers))
        else:
            lines.append("outliers: none")
        for src, why in self.reasons.items():
            lines.append(f"  {src}: " + "; ".join(why))
        return "\n".join(lines)
