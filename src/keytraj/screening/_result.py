"""What :func:`keytraj.screening.screen` returns: :class:`ScreeningResult`."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def format_significant(value, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits, in plain notation.

    Integers of ``digits`` digits or more are shown whole (``34352``, not
    ``3.44e+04``); smaller values get as many decimals as their significant digits
    need (``0.0412``, ``10.7``, ``0.600``), so that nothing nonzero reads as 0.
    Values below 1e-4 or from 1e9 on use the exponent (``1.19e-05``).

    Parameters
    ----------
    value : float
    digits : int, default 3
        >= 1.

    Returns
    -------
    str

    Examples
    --------
    >>> [format_significant(v) for v in (0.0412, 0.6, 10.74, 1142.4, 0.0)]
    ['0.0412', '0.600', '10.7', '1142', '0']
    """
    x = float(value)
    if not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if x == 0.0:
        return "0"
    mag = abs(x)
    if mag < 1e-4 or mag >= 1e9:
        return f"{x:.{digits - 1}e}"
    # the decimal exponent after rounding to `digits` significant digits
    exponent = math.floor(math.log10(float(f"{mag:.{digits - 1}e}")))
    decimals = max(digits - 1 - exponent, 0)
    return f"{x:.{decimals}f}"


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
        The sources of every demonstration flagged as inconsistent (all demos of a
        flagged group).  Flagged is not dropped: screening only reports, and a run
        drops them only when asked (``learn --drop-outliers``); :meth:`outcome`
        states both for a run.
    rule : dict
        The rule's parameters (criteria, threshold, min_ratio, checks), and
        ``"applied"``: whether there were enough units (3) for the rule to flag any.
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
    rate : float or None
        The uniform rate (Hz) the derivatives were taken at: the learner's
        ``learning_rate`` (see :func:`screen`).
    length_unit : str or None
        The unit of the position columns ("mm", "m"), None when not known; the
        magnitudes are in ``length_unit/s``, ``/s^2``, ``/s^3``
        (:meth:`quantity_unit`).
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
    rate: float | None = None
    length_unit: str | None = None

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

    def quantity_unit(self, quantity: str, block: str = "position") -> str:
        """The unit of a magnitude: ``"m/s^2"`` for the position acceleration in m.

        Parameters
        ----------
        quantity : {"speed", "acceleration", "jerk", "roughness"}
        block : {"position", "orientation"}, default "position"

        Returns
        -------
        str
            ``<length>/s``, ``/s^2``, ``/s^3`` for the position block (``units``
            when :attr:`length_unit` is not known), ``rad/s...`` for the
            orientation block, ``1/s`` for the roughness.
        """
        if quantity == "roughness":
            return "1/s"
        powers = {"speed": "s", "acceleration": "s^2", "jerk": "s^3"}
        if quantity not in powers or block not in ("position", "orientation"):
            raise ValueError(f"quantity should be one of {(*powers, 'roughness')} and block "
                             f"'position' or 'orientation', got {quantity!r}, {block!r}.")
        base = "rad" if block == "orientation" else (self.length_unit or "units")
        return f"{base}/{powers[quantity]}"

    def outcome(self, dropped=None) -> dict:
        """What the screening flagged, and what a run dropped, as separate lists.

        Parameters
        ----------
        dropped : sequence of int or str, optional
            The demonstrations a run dropped before learning, as indices into
            :attr:`sources` (:attr:`keytraj.run.Run.dropped`) or as sources.
            None: not a learning run (``keytraj screen``), nothing was dropped.

        Returns
        -------
        dict
            ``{"flagged": [source, ...], "dropped": [source, ...] or None,
            "learned_from": [source, ...] or None, "flagged_learned_from": [...] or
            None}``, in input order; the last three are None when ``dropped`` is.
        """
        flagged = list(self.outliers)
        if dropped is None:
            return {"flagged": flagged, "dropped": None, "learned_from": None,
                    "flagged_learned_from": None}
        names = set()
        for d in dropped:
            if isinstance(d, (int, np.integer)) and not isinstance(d, bool):
                if not 0 <= int(d) < len(self.sources):
                    raise ValueError(f"dropped should hold indices into the "
                                     f"{len(self.sources)} sources, got {int(d)}.")
                names.add(self.sources[int(d)])
            elif d in self.sources:
                names.add(d)
            else:
                raise ValueError(f"dropped should hold indices or sources of the screened "
                                 f"demonstrations, got {d!r}.")
        out = [s for s in self.sources if s in names]
        kept = [s for s in self.sources if s not in names]
        return {"flagged": flagged, "dropped": out, "learned_from": kept,
                "flagged_learned_from": [s for s in flagged if s not in names]}

    def format_outcome(self, dropped=None) -> list[str]:
        """The outcome in words: one line for what was flagged, one for what was dropped.

        Parameters
        ----------
        dropped : sequence of int or str, optional
            As in :meth:`outcome`; None (``keytraj screen``) prints the first line only.

        Returns
        -------
        list of str
            ``"flagged as inconsistent: a, b"`` (or ``none``), then, for a run,
            ``"dropped before learning: a, b (2 of 12; learned from 10)"`` or
            ``"dropped before learning: none (all 12 learned from, ...)"``.
        """
        out = self.outcome(dropped)
        how = ("" if self.rule.get("applied", True) or not out["flagged"]
               else " (by the per-demonstration checks)")
        lines = ["flagged as inconsistent: " + (", ".join(out["flagged"]) + how
                                                if out["flagged"] else "none")]
        if out["dropped"] is None:
            return lines
        n = len(self.sources)
        if out["dropped"]:
            lines.append(f"dropped before learning: {', '.join(out['dropped'])} "
                         f"({len(out['dropped'])} of {n}; learned from "
                         f"{len(out['learned_from'])})")
        elif out["flagged"]:
            lines.append(f"dropped before learning: none (all {n} learned from, the "
                         f"{len(out['flagged'])} flagged included; learn --drop-outliers "
                         "drops them)")
        else:
            lines.append(f"dropped before learning: none (all {n} learned from)")
        return lines

    def to_dict(self, dropped=None) -> dict:
        """JSON-ready ``{"outliers": [...], "statistics": {...}, ...}``.

        ``"outliers"`` are the flagged demonstrations; ``"dropped"`` is what a run
        dropped (``dropped``, as in :meth:`outcome`; null when not a run).
        ``"rate"`` is the rate (Hz) screened at and ``"quantity_units"`` the unit of
        every magnitude (:meth:`quantity_unit`).
        """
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
            "dropped": self.outcome(dropped)["dropped"],
            "rate": self.rate,
            "length_unit": self.length_unit,
            "quantity_units": {
                block: {q: self.quantity_unit(q, block)
                        for q in ("speed", "acceleration", "jerk", "roughness")}
                for block in ("position", "orientation")
                if self.samples and getattr(self.samples[0], block)},
        })

    def format_table(self) -> str:
        """A fixed-width text table: one row per unit, with the units of every column.

        Demonstrations are named by their files' short names (as much of the path as
        tells them apart), groups by their names.
        The medians and percentiles of |v|, |a| and |j| of the position block, in
        :meth:`quantity_unit` at :attr:`rate`, with three significant digits
        (:func:`format_significant`); the z-scores of the criteria; then the rule,
        the checks, what was flagged and every reason.
        """
        head = ["unit", "demos", "speed med", "acc med", "acc p95", "jerk med", "jerk p95",
                "jerk p99", "rough"]
        cols = (("speed", "median"), ("acceleration", "median"), ("acceleration", "p95"),
                ("jerk", "median"), ("jerk", "p95"), ("jerk", "p99"))
        crit = list(self.rule.get("criteria", ()))
        short = {"speed": "spd", "acceleration": "acc", "jerk": "jerk",
                 "roughness": "rough"}
        head += [("z ori " if c.startswith("orientation.") else "z ")
                 + short[c.rpartition(".")[2]] for c in crit] + ["flag"]
        unit_row = ["", ""] + [f"[{self.quantity_unit(q)}]" for q, _ in cols] + ["[1/s]"]
        unit_row += [""] * (len(crit) + 1)
        rows = []
        if self.groups is None:     # files by as much of their path as tells them apart
            from ..io import short_names

            label = dict(zip(self.units, short_names([str(u) for u in self.units])))
        else:
            label = {u: str(u) for u in self.units}
        for u in self.units:
            st = self.statistics[u]["position"]
            row = [label[u], str(self.statistics[u]["n_demos"])]
            for q, k in cols:
                row.append(format_significant(st[q][k]) if q in st else "-")
            row.append(format_significant(st["roughness"]) if "roughness" in st else "-")
            for c in crit:
                z = self.scores[u][c]["z"]
                row.append("inf" if np.isinf(z) else f"{z:.2f}")
            row.append("OUTLIER" if u in self.flagged else "")
            rows.append(row)
        widths = [max(len(h), len(v), *(len(r[i]) for r in rows))
                  for i, (h, v) in enumerate(zip(head, unit_row))]

        def fmt(r):
            return "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                             for i, (c, w) in enumerate(zip(r, widths))).rstrip()

        lines = [fmt(head), fmt(unit_row), fmt(["-" * w for w in widths])]
        lines += [fmt(r) for r in rows]
        what = "groups" if self.groups is not None else "demonstrations"
        at = (f"derivatives at {self.rate:g} Hz, the learning rate; "
              if self.rate is not None else "")
        lines.append(f"rule: {', '.join(crit)}: modified z-score of the log > "
                     f"{self.rule.get('threshold')} and > {self.rule.get('min_ratio')} x the "
                     f"median unit ({at}rough = med|j| / med|a|)"
                     + ("" if self.rule.get("applied", True) else
                        f"; not applied: {len(self.units)} {what}, it needs at least 3"))
        if self.rule.get("checks"):
            lines.append("checks: " + ", ".join(self.rule["checks"]) + ": one-sided robust "
                         "z-score of the log vs the lower median > "
                         f"{self.rule.get('threshold')} and a minimum ratio per check "
                         "(keytraj.screening.CHECK_LIMITS)")
        lines += self.format_outcome()
        for src, why in self.reasons.items():
            lines.append(f"  {src}: " + "; ".join(why))
        return "\n".join(lines)
