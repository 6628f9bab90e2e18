"""Task families whose waypoints are known, for the quality benchmark.

Each family is one task -- a sequence of via points, some of them waypoints that every
demonstration passes within a few mm -- demonstrated by several subjects at their own
speed.  They stress the correspondence between demonstrations: repeated similar strokes
(serpentine fill, zig-zag), tempo differing up to 2x, dwells and a pause, a slow or late
start, 2-D and 6-D data with yaw crossing +-pi.  The motion is made as in
:func:`keytraj.datasets.painting.painting_panel`: minimum-jerk segments that stop at every
via point (so the tool slows at every corner), a few mm of per-subject bias and
per-demonstration scatter at the waypoints, slightly bowed segments, band-limited tremor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_float, check_int
from ._common import (
    _DEMO_STREAM,
    _MIN_RATE,
    _SUBJECT_STREAM,
    COLUMNS,
    STANDOFF,
    SyntheticSet,
    _band_limited_noise,
    _check_speeds,
    _clip_norm,
    _min_jerk_path,
    _root_seed,
    _stream,
    _wrap_angle,
)
from .manipulation import MANIPULATION_FAMILIES
from .painting import _PANEL_HEIGHT, _PANEL_START, _PANEL_WIDTH, _subject_style

__all__ = ["serpentine_fill", "zigzag", "tempo_task", "dwell_task", "late_start_task",
           "yaw_task", "TASK_FAMILIES", "COLUMNS_2D"]


#: Column names of the 2-D task families.
COLUMNS_2D = ("x", "y")

_TASK_STREAM = 7            # random stream tag of the task families (after _SET_STREAM)

_CORNER_OVERHEAD = 15.0     # mm added to every segment's length when pacing it

@dataclass(frozen=True)
class _Task:
    """A task of a family: via points (V, 3), which are waypoints, dwells, pacing."""

    via: np.ndarray            # (V, 3) nominal via points; first = start, last = end
    waypoint: np.ndarray       # (V,) bool: a precise via point, part of the truth
    corner: np.ndarray         # (V,) bool: a sharp corner (subset of waypoint)
    dwell: np.ndarray          # (V,) s: nominal rest at the via point (0: none)
    slow: np.ndarray           # (V - 1,) speed factor of each segment (1: normal)

def _task(via, *, loose_ends=True, dwell=None, slow=None, corner=None):
    via = np.asarray(via, dtype=float)
    V = len(via)
    waypoint = np.ones(V, dtype=bool)
    if loose_ends:
        waypoint[0] = waypoint[-1] = False
    return _Task(via, waypoint,
                 waypoint.copy() if corner is None else np.asarray(corner, dtype=bool),
                 np.zeros(V) if dwell is None else np.asarray(dwell, dtype=float),
                 np.ones(V - 1) if slow is None else np.asarray(slow, dtype=float))

def _task_demo(rng, task, style, speed, rate, *, dwell_scale=1.0, start_rest=0.0):
    """One demonstration of ``task`` at mean painting ``speed`` (mm/s).

    Returns
    -------
    t : ndarray (N,)
    position : ndarray (N, 3)
    waypoint_times : ndarray (K,)
        Arrival time (s) at each waypoint of ``task``.
    progress : ndarray (N,)
        Fraction of the task's via segments done, in [0, 1] (for orientation).
    """
    via = task.via.copy()
    V = len(via)
    offsets = rng.normal(0.0, 1.0, (V, 3)) * np.array([1.0, 1.0, 0.7])
    wp = task.waypoint
    via[wp] += _clip_norm(offsets[wp] + style["bias"], 3.0)
    loose = ~wp
    via[loose] += _clip_norm(rng.normal(0.0, 25.0, (int(loose.sum()), 3)), 60.0)

    # Expand dwells into zero-length segments; remember where each via point is reached.
    points, durations, kinds, arrival = [via[0]], [], [], np.zeros(V, dtype=int)
    demo_speed = speed * np.exp(rng.normal(0.0, 0.05))
    if start_rest > 0.0:
        points.append(via[0])
        durations.append(start_rest)
        kinds.append(0)
    arrival[0] = len(points) - 1
    for i in range(V - 1):
        length = float(np.linalg.norm(via[i + 1] - via[i]))
        # the subject's speed is its pace; the loose approach and departure are slower
        pace = np.exp(rng.normal(0.0, 0.08))
        if not (wp[i] and wp[i + 1]):
            pace = 1.2 * np.exp(rng.normal(0.0, 0.1))
        durations.append((length + _CORNER_OVERHEAD) * pace / (demo_speed * task.slow[i]))
        points.append(via[i + 1])
        kinds.append(1 if (wp[i] and wp[i + 1]) else 2)
        arrival[i + 1] = len(points) - 1
        rest = task.dwell[i + 1] * dwell_scale * np.exp(rng.normal(0.0, 0.2))
        if rest > 0.0:
            points.append(via[i + 1])
            durations.append(rest)
            kinds.append(0)
    points, durations, kinds = np.array(points), np.array(durations), np.array(kinds)

    total = float(durations.sum())
    n = int(round(total * rate)) + 1
    t = np.arange(n) / rate
    durations = durations * (t[-1] / total)
    bounds = np.concatenate(([0.0], np.cumsum(durations)))
    position, _, seg, phase = _min_jerk_path(points, durations, t)

    # Bow: ~1.5 mm (at most 3) on painted segments, cm on the loose ones, none at rest.
    bow = _clip_norm(rng.normal(0.0, 1.5, (len(durations), 3)), 3.0)
    n_loose = int((kinds == 2).sum())
    bow[kinds == 2] = _clip_norm(rng.normal(0.0, 20.0, (n_loose, 3)), 50.0)
    bow[kinds == 0] = 0.0
    position = position + bow[seg] * np.sin(np.pi * phase)[:, None]
    position = position + _band_limited_noise(
        rng, n, 3, style["tremor"] * np.array([1.0, 1.0, 0.7]), 3.0, rate)

    moving = np.concatenate(([0.0], np.cumsum(kinds != 0)))
    progress = np.interp(t, bounds, moving / max(moving[-1], 1.0))
    return t, position, bounds[arrival[wp]], progress

def _task_orientation(rng, position, t, progress, style, yaw_sweep=0.0):
    """Roll, pitch tilting along the motion, yaw about pi; wrapped into (-pi, pi].

    ``yaw_sweep`` (rad) adds ``yaw_sweep * sin(2 pi progress)`` to the yaw, so with
    a sweep above the subject's offset the yaw crosses +-pi during the task.
    """
    velocity = np.gradient(position, t, axis=0)
    u = np.tanh(velocity / max(float(np.percentile(np.linalg.norm(velocity, axis=1), 90)),
                               1e-9))
    angles = np.column_stack([
        style["roll0"] - style["tilt"] * u[:, 1],
        style["pitch0"] + style["tilt"] * u[:, 0],
        np.pi + style["yaw0"] + style["yaw_swing"] * u[:, 0]
        + yaw_sweep * np.sin(2.0 * np.pi * progress),
    ])
    angles = angles + _band_limited_noise(rng, len(t), 3, np.deg2rad(0.3), 3.0, rate=1.0
                                          / float(t[1] - t[0]))
    return _wrap_angle(angles)

def _make_family(name, task, *, speeds, demos_per_subject, rate, random_state, dims=3,
                 orientation=False, yaw_sweep=0.0, dwell_range=(1.0, 1.0),
                 start_rest_range=(0.0, 0.0)):
    """Demonstrate ``task`` by one subject per entry of ``speeds``.

    Subject ``k`` (1-based) moves at ``speeds[k - 1]`` mm/s on average over the
    painted segments, dwells ``U(dwell_range)`` times the nominal dwells and rests
    ``U(start_rest_range)`` s before starting.
    """
    speeds = _check_speeds(speeds)
    demos_per_subject = check_int(demos_per_subject, "demos_per_subject", min_value=1)
    rate = check_float(rate, "rate", min_value=_MIN_RATE)
    root = _root_seed(random_state)
    demos, times, subjects, wp_times = [], [], [], []
    for subject, speed in enumerate(speeds, start=1):
        srng = _stream(root, _TASK_STREAM, _SUBJECT_STREAM, subject)
        style = _subject_style(srng)
        dwell_scale = float(srng.uniform(*dwell_range))
        start_rest = float(srng.uniform(*start_rest_range))
        for d in range(1, demos_per_subject + 1):
            rng = _stream(root, _TASK_STREAM, _DEMO_STREAM, subject, d)
            rest = start_rest * float(np.exp(rng.normal(0.0, 0.15))) if start_rest else 0.0
            t, pos, arrive, progress = _task_demo(rng, task, style, speed, rate,
                                                  dwell_scale=dwell_scale, start_rest=rest)
            data = pos[:, :dims]
            if orientation:
                data = np.column_stack([pos, _task_orientation(rng, pos, t, progress, style,
                                                               yaw_sweep)])
            demos.append(np.ascontiguousarray(data))
            times.append(t)
            subjects.append(subject)
            wp_times.append(arrive)
    columns = COLUMNS if orientation else (COLUMNS_2D if dims == 2 else COLUMNS[:3])
    return SyntheticSet(demos, times, columns, np.array(subjects, dtype=int),
                        task.via[:, :dims].copy(), task.via[task.corner, :dims].copy(),
                        name, rate, waypoints=task.via[task.waypoint, :dims].copy(),
                        waypoint_times=wp_times)

def _fill_task(spacing):
    """Panel contour clockwise, then serpentine strokes ``spacing`` apart inside it."""
    w, h, z = _PANEL_WIDTH, _PANEL_HEIGHT, STANDOFF
    via = [_PANEL_START, (0.0, h, z), (w, h, z), (w, 0.0, z), (0.0, 0.0, z), (0.0, h, z)]
    inset = 40.0
    ys = np.arange(h - inset, inset - 1e-9, -spacing)
    for k, y in enumerate(ys):
        a, b = (inset, w - inset) if k % 2 == 0 else (w - inset, inset)
        via += [(a, y, z), (b, y, z)]
    via.append(_PANEL_START)
    return _task(via)

def serpentine_fill(*, spacing=30.0, speeds=(120.0, 170.0, 230.0), demos_per_subject=4,
                    rate=100.0, random_state=0) -> SyntheticSet:
    """A painting task with a serpentine fill: contour, then back-and-forth strokes.

    The 500 x 350 mm panel of :func:`painting_panel` is approached from around
    ``(-150, 450, 250)``, its contour painted clockwise at ``z = 30`` from the
    upper-left corner, then its inside filled by horizontal strokes from
    ``x = 40`` to ``x = 460``, ``spacing`` mm apart from ``y = 310`` down,
    alternating direction (the stroke ends are joined by short steps down); the
    tool departs back near the start.  The defaults give 12 demonstrations by 3
    subjects at about 120, 170 and 230 mm/s, 3200-6500 frames at 100 Hz: the
    strokes look alike, so a method that matches them by order alone can pair one
    subject's stroke with another's neighbouring one.

    Parameters
    ----------
    spacing : float, default 30.0
        Distance (mm) between strokes, >= 10 (the issue's range: 20-40).
    speeds : sequence of float, default (120, 170, 230)
        Mean speed (mm/s) of each subject.
    demos_per_subject : int, default 4
    rate : float, default 100.0
    random_state : None, int or numpy.random.Generator, default 0

    Returns
    -------
    SyntheticSet
        6-D (``COLUMNS``); ``waypoints`` (K, 3): the contour's corners and every
        stroke end, in order; ``corners`` the same points.

    Examples
    --------
    >>> s = serpentine_fill()
    >>> len(s), s.waypoints.shape
    (12, (25, 3))
    """
    spacing = check_float(spacing, "spacing", min_value=10.0)
    return _make_family("fill", _fill_task(spacing), speeds=speeds,
                        demos_per_subject=demos_per_subject, rate=rate,
                        random_state=random_state, orientation=True)

def zigzag(*, n_teeth=8, pitch=30.0, amplitude=150.0, speeds=(100.0, 140.0, 190.0),
           demos_per_subject=4, rate=100.0, random_state=0) -> SyntheticSet:
    """A 2-D zig-zag: ``n_teeth`` sharp V turns ``pitch`` mm apart, ``amplitude`` mm high.

    Drawn in the plane (columns ``x, y``) from a loose start to the left of the
    first tip to a loose end to the right of the last; every tip is a waypoint
    and a corner.  Consecutive strokes look alike, so they stress correspondence.

    Parameters
    ----------
    n_teeth : int, default 8
        Number of V turns (``2 n_teeth + 1`` tips).
    pitch : float, default 30.0
        Horizontal distance (mm) between a tip and the next, >= 5.
    amplitude : float, default 150.0
        Height (mm) of each stroke, > 0.
    speeds, demos_per_subject, rate, random_state
        As in :func:`serpentine_fill`.

    Returns
    -------
    SyntheticSet
        2-D (``COLUMNS_2D``); ``waypoints`` (2 n_teeth + 1, 2).
    """
    n_teeth = check_int(n_teeth, "n_teeth", min_value=1)
    pitch = check_float(pitch, "pitch", min_value=5.0)
    amplitude = check_float(amplitude, "amplitude", min_value=0.0, min_inclusive=False)
    tips = [(k * pitch, amplitude * (k % 2), 0.0) for k in range(2 * n_teeth + 1)]
    via = [(-80.0, -60.0, 0.0)] + tips + [(tips[-1][0] + 80.0, -60.0, 0.0)]
    task = _task(via)
    # the loose ends stay in the plane: no z scatter in a 2-D task (dims=2 drops z)
    return _make_family("zigzag", task, speeds=speeds, demos_per_subject=demos_per_subject,
                        rate=rate, random_state=random_state, dims=2)

def _polygon_task(**kw):
    """A 3-D pick-and-place-like path: six corners around a 300 x 200 mm area, lifts."""
    via = [(-100.0, 300.0, 150.0), (0.0, 200.0, 20.0), (150.0, 240.0, 20.0),
           (300.0, 200.0, 20.0), (300.0, 0.0, 60.0), (150.0, -40.0, 60.0),
           (0.0, 0.0, 20.0), (150.0, 100.0, 100.0), (400.0, 300.0, 180.0)]
    return _task(via, **kw)

def tempo_task(*, speeds=(80.0, 115.0, 160.0), demos_per_subject=4, rate=100.0,
               random_state=0) -> SyntheticSet:
    """A 3-D path of six corners (with height changes) at tempos differing 2x.

    The subjects' speeds differ by up to a factor of 2 (80 to 160 mm/s by
    default), so their demonstrations last from about 10 to 20 s and a linear
    time normalisation misaligns them.

    Parameters
    ----------
    speeds, demos_per_subject, rate, random_state
        As in :func:`serpentine_fill`.

    Returns
    -------
    SyntheticSet
        3-D (``x, y, z``); ``waypoints`` (7, 3): the six corners and the centre.
    """
    return _make_family("tempo", _polygon_task(), speeds=speeds,
                        demos_per_subject=demos_per_subject, rate=rate,
                        random_state=random_state)

def dwell_task(*, speeds=(100.0, 130.0, 170.0), demos_per_subject=4, rate=100.0,
               random_state=0) -> SyntheticSet:
    """The polygon path of :func:`tempo_task` with dwells at corners and a pause.

    Each subject rests at the corners (0.3-0.6 s nominal, scaled per subject by
    0.5-2) and pauses 2.5 s (scaled likewise) in the middle of the task, at the
    fourth corner, as if reloading the tool.

    Parameters
    ----------
    speeds, demos_per_subject, rate, random_state
        As in :func:`serpentine_fill`.

    Returns
    -------
    SyntheticSet
        3-D; ``waypoint_times`` are the arrivals (the start of each dwell).
    """
    dwell = np.array([0.0, 0.5, 0.3, 0.6, 2.5, 0.3, 0.5, 0.0, 0.0])
    return _make_family("dwell", _polygon_task(dwell=dwell), speeds=speeds,
                        demos_per_subject=demos_per_subject, rate=rate,
                        random_state=random_state, dwell_range=(0.5, 2.0))

def late_start_task(*, speeds=(100.0, 130.0, 170.0), demos_per_subject=4, rate=100.0,
                    random_state=0) -> SyntheticSet:
    """An L-and-triangle path after a slow or late start.

    Each subject rests 0.3-4 s at the start before moving (drawn per subject,
    varying 15 % per demonstration), and the approach to the first waypoint is
    made at a third of the subject's speed, so the task itself begins at very
    different times.

    Parameters
    ----------
    speeds, demos_per_subject, rate, random_state
        As in :func:`serpentine_fill`.

    Returns
    -------
    SyntheticSet
        3-D; ``waypoints`` (5, 3).
    """
    via = [(-120.0, -80.0, 120.0), (0.0, 0.0, 20.0), (0.0, 250.0, 20.0),
           (200.0, 250.0, 20.0), (100.0, 100.0, 20.0), (250.0, 50.0, 20.0),
           (380.0, -60.0, 140.0)]
    slow = np.array([1.0 / 3.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    return _make_family("late_start", _task(via, slow=slow), speeds=speeds,
                        demos_per_subject=demos_per_subject, rate=rate,
                        random_state=random_state, start_rest_range=(0.3, 4.0))

def yaw_task(*, yaw_sweep=0.6, speeds=(100.0, 140.0, 180.0), demos_per_subject=4,
             rate=100.0, random_state=0) -> SyntheticSet:
    """A 6-D contour whose tool yaw sweeps across +-pi.

    A 400 x 250 mm rectangle with one diagonal, painted at ``z = 30``; the yaw
    runs ``pi + yaw_sweep sin(2 pi progress)`` (plus the subject's swing with the
    motion), so the wrapped yaw jumps between ``+pi`` and ``-pi`` about three
    times per demonstration.

    Parameters
    ----------
    yaw_sweep : float, default 0.6
        Amplitude (rad) of the yaw sweep, >= 0.
    speeds, demos_per_subject, rate, random_state
        As in :func:`serpentine_fill`.

    Returns
    -------
    SyntheticSet
        6-D (``COLUMNS``); ``waypoints`` (6, 3).
    """
    yaw_sweep = check_float(yaw_sweep, "yaw_sweep", min_value=0.0)
    z = STANDOFF
    via = [(-100.0, 350.0, 200.0), (0.0, 250.0, z), (400.0, 250.0, z), (400.0, 0.0, z),
           (0.0, 0.0, z), (0.0, 250.0, z), (400.0, 0.0, z), (500.0, -100.0, 200.0)]
    return _make_family("yaw", _task(via), speeds=speeds, demos_per_subject=demos_per_subject,
                        rate=rate, random_state=random_state, orientation=True,
                        yaw_sweep=yaw_sweep)

#: The task families by name: ``name -> function(*, random_state=..., ...)``; the last
#: three are the manipulation tasks of :mod:`keytraj.datasets.manipulation`, whose
#: truth also holds rests, contacts and an obstacle.
TASK_FAMILIES = {
    "fill": serpentine_fill,
    "zigzag": zigzag,
    "tempo": tempo_task,
    "dwell": dwell_task,
    "late_start": late_start_task,
    "yaw": yaw_task,
    **MANIPULATION_FAMILIES,
}
