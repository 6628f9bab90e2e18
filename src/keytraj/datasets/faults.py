"""Demonstration sets with known bad demonstrations, for screening benchmarks and tests.

A clean :func:`~keytraj.datasets.painting.painting_panel` set is drawn, and one
demonstration (or, for intermittent jerks, one subject) is then damaged the way real
recordings go wrong: jerks, a tracking glitch, a marker swap, a recording stopped early,
a mirrored or reversed task, a pause, a wrong scale or offset.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import STANDOFF, SyntheticSet, _band_limited_noise, _root_seed, _stream, _wrap_angle
from .painting import _PANEL_HEIGHT, _PANEL_WIDTH, painting_panel

__all__ = ["FaultySet", "faulty_panel", "FAULT_KINDS", "FAULT_FREE_KINDS", "SEVERITIES"]


#: The faults :func:`faulty_panel` can inject, and the two fault-free families
#: ("clean"; "tempo": subjects 2x faster than the others, which is not a fault).
FAULT_KINDS = ("jerks", "glitch", "swap", "stopped", "mirrored", "reversed", "pause",
               "scale", "offset")

FAULT_FREE_KINDS = ("clean", "tempo")

SEVERITIES = ("mild", "moderate", "severe")

# Per kind: the value at each severity (mild, moderate, severe) and its meaning.
_FAULT_LEVELS = {
    "jerks": (1.0, 2.0, 4.0),        # burst amplitude (mm) on ~2 % of the frames
    "glitch": (20.0, 50.0, 100.0),   # jump (mm) of 1-3 frames and back, 1-3 times
    "swap": (15.0, 30.0, 60.0),      # marker offset (mm) during a 0.5-1.5 s run
    "stopped": (0.8, 0.6, 0.4),      # fraction of the task recorded
    "mirrored": (1.0, 1.0, 1.0),     # path mirrored left-right about the panel centre
    "reversed": (1.0, 1.0, 1.0),     # the task played backwards
    "pause": (0.1, 0.2, 0.4),        # still period, fraction of the duration, mid-task
    "scale": (1.25, 2.0, 1000.0),    # positions multiplied (1000: metres taken as mm)
    "offset": (100.0, 250.0, 1000.0),  # positions shifted (mm)
}

_FAULT_STREAM = 7

@dataclass(frozen=True, eq=False)
class FaultySet:
    """A synthetic set with known bad demonstrations (see :func:`faulty_panel`).

    Attributes
    ----------
    set : SyntheticSet
        The demonstrations, damaged in place of the clean ones.
    bad : tuple of int
        Indices of the damaged demonstrations (empty for "clean" and "tempo").
    kind : str
        One of :data:`FAULT_KINDS` or :data:`FAULT_FREE_KINDS`.
    severity : str
        One of :data:`SEVERITIES`.
    level : float
        The kind's severity parameter (see :func:`faulty_panel`).
    bad_subject : int or None
        The subject of the bad demonstrations for "jerks", else None.
    """

    set: SyntheticSet
    bad: tuple
    kind: str
    severity: str
    level: float
    bad_subject: int | None = None

def _intermittent_jerks(rng, t, amplitude, rate, fraction=0.02):
    """Short 8-12 Hz bursts (0.08-0.15 s each) covering about ``fraction`` of the frames."""
    n = t.size
    out = np.zeros((n, 3))
    covered = 0
    target = fraction * n
    while covered < target:
        width = rng.uniform(0.08, 0.15)
        lo = int(rng.integers(0, max(n - int(width * rate) - 1, 1)))
        hi = min(n, lo + max(int(round(width * rate)), 3))
        freq = min(rng.uniform(8.0, 12.0), 0.4 * rate)
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        local = t[lo:hi] - t[lo]
        wave = amplitude * np.hanning(hi - lo) * np.sin(2 * np.pi * freq * local
                                                        + rng.uniform(0, 2 * np.pi))
        out[lo:hi] += wave[:, None] * direction
        covered += hi - lo
    return out

def _inject_fault(rng, kind, level, t, x, rate, layout_center):
    """Return ``(t, x)`` of one demonstration damaged by ``kind`` at ``level``."""
    x = x.copy()
    n = x.shape[0]
    if kind == "jerks":
        bursts = _intermittent_jerks(rng, t, level, rate)
        x[:, :3] += bursts
        x[:, 3:] = _wrap_angle(x[:, 3:] + bursts * np.deg2rad(0.3))
    elif kind == "glitch":
        for _ in range(int(rng.integers(1, 4))):
            width = int(rng.integers(1, 4))
            k = int(rng.integers(int(0.1 * n), int(0.9 * n) - width))
            d = rng.standard_normal(3)
            x[k:k + width, :3] += level * d / np.linalg.norm(d)
    elif kind == "swap":
        width = int(round(rng.uniform(0.5, 1.5) * rate))
        k = int(rng.integers(int(0.2 * n), int(0.8 * n) - width))
        d = rng.standard_normal(3)
        x[k:k + width, :3] += level * d / np.linalg.norm(d)
        x[k:k + width, 3:] = _wrap_angle(x[k:k + width, 3:] + np.deg2rad(level / 3.0)
                                         * np.sign(rng.standard_normal(3)))
    elif kind == "stopped":
        keep = max(int(round(level * n)), 2)
        t, x = t[:keep].copy(), x[:keep]
    elif kind == "mirrored":
        x[:, 0] = 2 * layout_center[0] - x[:, 0]
        x[:, 4] = _wrap_angle(-x[:, 4])                  # pitch follows the x motion
        x[:, 5] = _wrap_angle(2 * np.pi - x[:, 5])       # yaw swings about pi
    elif kind == "reversed":
        x = x[::-1].copy()
    elif kind == "pause":
        hold = int(round(level / (1.0 - level) * n))
        mid = n // 2
        still = np.repeat(x[mid:mid + 1], hold, axis=0)
        still[:, :3] += _band_limited_noise(rng, hold, 3, 0.3, 3.0, rate)
        x = np.concatenate([x[:mid], still, x[mid:]])
        t = np.arange(x.shape[0]) / rate
    elif kind == "scale":
        x[:, :3] *= level
    elif kind == "offset":
        d = rng.standard_normal(3)
        x[:, :3] += level * d / np.linalg.norm(d)
    return t, np.ascontiguousarray(x)

def faulty_panel(kind, severity="moderate", *, n_subjects=4, demos_per_subject=4,
                 rate=100.0, duration_scale=1.0, random_state=0) -> FaultySet:
    """A :func:`painting_panel` set with one known kind of bad demonstration.

    Parameters
    ----------
    kind : str
        What goes wrong (the level at mild / moderate / severe in brackets):

        ``"jerks"``
            One subject (drawn at random) jerks intermittently: 8-12 Hz bursts of
            0.08-0.15 s on about 2 % of the frames of each of its demonstrations,
            amplitude (1, 2, 4) mm.  Smooth the rest of the time.
        ``"glitch"``
            A tracking glitch in one demonstration: 1-3 times, 1-3 frames jump
            (20, 50, 100) mm and come back.
        ``"swap"``
            A marker swap: for 0.5-1.5 s the position is offset by (15, 30, 60) mm
            and the angles by a third as many degrees.
        ``"stopped"``
            The recording stops at (80, 60, 40) % of the task.
        ``"mirrored"``, ``"reversed"``
            The path is mirrored left-right about the panel's centre (roll and yaw
            follow), or played backwards.  One severity.
        ``"pause"``
            A still period in the middle, (10, 20, 40) % of the new duration.
        ``"scale"``
            Positions multiplied by (1.25, 2, 1000); 1000 is metres read as mm.
        ``"offset"``
            Positions shifted by (100, 250, 1000) mm in a random direction.
        ``"clean"``
            Nothing wrong.
        ``"tempo"``
            Nothing wrong, but the even subjects demonstrate twice as fast as the
            odd ones (``duration_scale / 2``): not outliers.
    severity : {"mild", "moderate", "severe"}, default "moderate"
    n_subjects, demos_per_subject, rate, duration_scale, random_state
        As in :func:`painting_panel`.

    Returns
    -------
    FaultySet
    """
    kinds = FAULT_KINDS + FAULT_FREE_KINDS
    if kind not in kinds:
        raise ValueError(f"kind should be one of {kinds}, got {kind!r}.")
    if severity not in SEVERITIES:
        raise ValueError(f"severity should be one of {SEVERITIES}, got {severity!r}.")
    root = _root_seed(random_state)
    base = painting_panel(n_subjects=n_subjects, demos_per_subject=demos_per_subject,
                          rate=rate, duration_scale=duration_scale, random_state=root)
    demos, times = list(base.demonstrations), list(base.times)
    rng = _stream(root, _FAULT_STREAM)
    level = _FAULT_LEVELS.get(kind, (0.0,) * 3)[SEVERITIES.index(severity)]
    bad, bad_subject = (), None
    if kind == "tempo":
        fast = painting_panel(n_subjects=n_subjects, demos_per_subject=demos_per_subject,
                              rate=rate, duration_scale=duration_scale / 2.0,
                              random_state=root)
        for i, s in enumerate(base.subjects):
            if s % 2 == 0:
                demos[i], times[i] = fast.demonstrations[i], fast.times[i]
    elif kind == "jerks":
        bad_subject = int(rng.integers(1, n_subjects + 1))
        bad = tuple(int(i) for i in np.flatnonzero(base.subjects == bad_subject))
    elif kind != "clean":
        bad = (int(rng.integers(len(demos))),)
    center = np.array([_PANEL_WIDTH / 2, _PANEL_HEIGHT / 2, STANDOFF])
    for i in bad:
        times[i], demos[i] = _inject_fault(rng, kind, level, times[i], demos[i], rate,
                                           center)
    out = SyntheticSet(demos, times, base.columns, base.subjects, base.nominal_path,
                       base.corners, base.name, base.rate)
    return FaultySet(out, bad, kind, severity, float(level), bad_subject)

