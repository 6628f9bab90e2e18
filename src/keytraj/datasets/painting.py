"""Synthetic painting demonstrations whose truth is known.

The two generators imitate the experiments of Vakanski et al. (2012), Section V:

* :func:`painting_panel` -- Section V-A, Fig. 4: approach the upper-left corner
  of a flat rectangular panel, paint its contour clockwise, wave left-to-right
  over the inside, depart back near the start.  Several subjects with their own
  pace; the paper's lengths run from 3728 to 7906 frames (mean 5519).
* :func:`nonplanar_panel` -- Section V-B, Fig. 11: a top face plus a lower
  horizontal plane on the right, waved over with large and small amplitudes by
  a single demonstrator; the paper's lengths run from 4028 to 4266 frames.

Conventions
-----------
* Units: millimetres, radians, seconds; ``rate`` in Hz (100 Hz, the Optotrak
  rate of the paper, by default).
* Frame: the panel's frame of Fig. 4(a).  The panel lies in ``z = 0`` with its
  lower-left corner at the origin, ``x`` to the right, ``y`` up; the tool tip is
  held ``STANDOFF = 30`` mm above the surface while painting (the robot's
  end-effector height in Section V-B).
* Each demonstration is an array ``(N_m, 6)`` with columns
  ``x, y, z, roll, pitch, yaw``, the measurement ``x_{n,m}`` of Section II-A.
  The angles are wrapped into ``(-pi, pi]`` as a tracker reports them.  The
  tool points "backwards" (yaw near ``+-pi``), so the raw yaw jumps between
  ``+pi`` and ``-pi`` in every demonstration and must be unwrapped.
* Truth: ``nominal_path`` is the ideal tool-tip polyline (via points) of the
  task; ``corners`` are the four nominal corners at tool height, i.e. the points
  a correct generalized trajectory passes through.

How a demonstration is made
---------------------------
The task is a sequence of via points (the nominal path, perturbed per subject
and per demonstration: a few mm on the painted part, several cm for the start
and end of the loose approach and departure).  Between consecutive via points
the tool follows a straight segment (slightly bowed) with a minimum-jerk time
profile, so the speed drops to zero at every corner and turn.  The segment
durations follow the segment lengths, with per-subject and per-demonstration
pacing, and are scaled so the whole demonstration lasts the drawn duration.
Band-limited tremor (Butterworth low-pass, a few Hz) is added to the positions
and to the angles.  Roll and pitch tilt a few degrees along the motion; yaw
swings a few degrees about ``pi`` with the direction of horizontal motion.

Randomness is drawn from independent streams keyed by
``(random_state, subject, demonstration)``, so a subject's demonstrations do not
change when more subjects are asked for, when a subject is made jerky, or when
dropouts are switched on (the dropouts only replace rows by NaN).
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from .._validation import check_float, check_int
from ._common import (
    _DEMO_STREAM,
    _DROPOUT_STREAM,
    _JERK_STREAM,
    _MIN_RATE,
    _SUBJECT_STREAM,
    COLUMNS,
    STANDOFF,
    SyntheticSet,
    _apply_dropouts,
    _band_limited_noise,
    _check_bool,
    _check_frames,
    _clip_norm,
    _jerk_bursts,
    _min_jerk_path,
    _root_seed,
    _stream,
    _wrap_angle,
)

__all__ = ["painting_panel", "nonplanar_panel"]


# Experiment 1 geometry (mm).
_PANEL_WIDTH = 500.0

_PANEL_HEIGHT = 350.0

_PANEL_PASSES = 5            # horizontal waving passes over the inside

_PANEL_INSET = 50.0          # waving stays this far inside the contour (x)

_PANEL_START = (-150.0, 450.0, 250.0)

# Experiment 2 geometry (mm).
_TOP_WIDTH = 400.0           # top face: x in [0, 400], y in [0, 300], z = 0

_TOP_HEIGHT = 300.0

_TOP_PASSES = 5

_RIGHT_X = (450.0, 590.0)    # lower right plane, waved in x

_RIGHT_Y = (20.0, 280.0)

_RIGHT_Z = -60.0             # surface height of the lower plane

_RIGHT_PASSES = 7

_NONPLANAR_START = (-120.0, 420.0, 220.0)

# Durations (s) at duration_scale=1.
_SUBJECT_DURATION_RANGE = (40.0, 74.0)   # per-subject mean, before per-demo factor

_DEMO_DURATION_SPREAD = 0.06             # per-demo factor in [1 - s, 1 + s]

_NONPLANAR_DURATION = (40.5, 42.4)       # single demonstrator

# Via-point kinds.
_LOOSE, _PRECISE, _UNCONTROLLED = 0, 1, 2

@dataclass(frozen=True)
class _Layout:
    """A task: nominal via points, what kind each is, and the corners."""

    via: np.ndarray          # (V, 3) nominal via points, first = start, last = end
    kind: np.ndarray         # (V,) _LOOSE / _PRECISE / _UNCONTROLLED
    wave: np.ndarray         # (V - 1,) bool, segment is a waving pass or step
    corners: np.ndarray      # (4, 3)

def _panel_layout() -> _Layout:
    w, h, z = _PANEL_WIDTH, _PANEL_HEIGHT, STANDOFF
    ul, ur, lr, ll = (0.0, h, z), (w, h, z), (w, 0.0, z), (0.0, 0.0, z)
    via = [_PANEL_START, ul, ur, lr, ll, ul]
    wave = [False] * 5
    x_left, x_right = _PANEL_INSET, w - _PANEL_INSET
    for k, y in enumerate(np.linspace(h - 55.0, 55.0, _PANEL_PASSES)):
        a, b = (x_left, x_right) if k % 2 == 0 else (x_right, x_left)
        via += [(a, y, z), (b, y, z)]
        wave += [k > 0, True]                 # step down (or the transition), pass
    via.append(_PANEL_START)
    wave.append(False)
    kind = [_LOOSE] + [_PRECISE] * (len(via) - 2) + [_LOOSE]
    return _Layout(np.array(via), np.array(kind), np.array(wave),
                   np.array([ul, ur, lr, ll]))

def _nonplanar_layout() -> _Layout:
    w, h, z = _TOP_WIDTH, _TOP_HEIGHT, STANDOFF
    via, kind = [_NONPLANAR_START], [_LOOSE]
    for k, y in enumerate(np.linspace(h, 0.0, _TOP_PASSES)):
        a, b = (0.0, w) if k % 2 == 0 else (w, 0.0)
        via += [(a, y, z), (b, y, z)]
        kind += [_PRECISE, _PRECISE]
    zr = _RIGHT_Z + STANDOFF
    for k, y in enumerate(np.linspace(*_RIGHT_Y, _RIGHT_PASSES)):
        a, b = _RIGHT_X if k % 2 == 0 else _RIGHT_X[::-1]
        via += [(a, y, zr), (b, y, zr)]
        kind += [_UNCONTROLLED, _UNCONTROLLED]
    via.append(_NONPLANAR_START)
    kind.append(_LOOSE)
    wave = np.ones(len(via) - 1, dtype=bool)   # everything painted is waving
    wave[0] = wave[-1] = False
    corners = np.array([(0.0, h, z), (w, h, z), (0.0, 0.0, z), (w, 0.0, z)])
    return _Layout(np.array(via), np.array(kind), wave, corners)

def _subject_style(rng):
    """Per-subject habits (drawn once per subject)."""
    return {
        "tremor": rng.uniform(0.3, 0.7),                      # mm
        "bias": rng.normal(0.0, 0.6, 3),                      # mm, painted part
        "tilt": np.deg2rad(rng.uniform(3.0, 6.0)),
        "roll0": np.deg2rad(rng.normal(0.0, 2.0)),
        "pitch0": np.deg2rad(rng.normal(0.0, 2.0)),
        "yaw0": np.deg2rad(rng.uniform(-1.5, 1.5)),
        "yaw_swing": np.deg2rad(rng.uniform(5.0, 8.0)),
        "paint_pace": np.exp(rng.normal(0.0, 0.1)),
        "wave_pace": np.exp(rng.normal(0.0, 0.1)),
        "loose_pace": np.exp(rng.normal(0.0, 0.2)),
    }

def _make_demo(rng, layout, style, duration, rate, jerk_rng=None):
    """Build one demonstration.

    Parameters
    ----------
    rng : numpy.random.Generator
        This demonstration's stream.
    layout : _Layout
    style : dict
        From :func:`_subject_style`.
    duration : float
        Target duration (s).
    rate : float
    jerk_rng : numpy.random.Generator or None
        If given, add jerk bursts and faster, larger tremor (a jerky subject).

    Returns
    -------
    t : ndarray (N,)
    data : ndarray (N, 6)
    """
    via = layout.via.copy()
    kind = layout.kind
    n_via = len(via)

    # Spatial variation: several cm at the loose ends, a few mm when painting.
    start = via[0] + _clip_norm(rng.normal(0.0, 40.0, 3), 90.0)
    via[0] = start
    via[-1] = start + _clip_norm(rng.normal(0.0, 20.0, 3), 50.0)
    offsets = rng.normal(0.0, 1.0, (n_via, 3)) * np.array([1.0, 1.0, 0.7])
    precise = kind == _PRECISE
    via[precise] += _clip_norm(offsets[precise] + style["bias"], 3.0)
    loose_paint = kind == _UNCONTROLLED
    # Uncontrolled waving: the turn-around point wanders along the stroke (x).
    wander = offsets[loose_paint] * np.array([3.0, 1.5, 1.0])
    wander[:, 0] += rng.normal(0.0, 6.0, loose_paint.sum())
    via[loose_paint] += _clip_norm(wander + style["bias"], 15.0)

    # Segment durations: proportional to length plus a fixed per-corner overhead,
    # paced per subject and jittered per demonstration.
    lengths = np.linalg.norm(np.diff(via, axis=0), axis=1)
    n_seg = len(lengths)
    pace = np.where(layout.wave, style["wave_pace"], style["paint_pace"])
    pace[0] = pace[-1] = style["loose_pace"]
    weights = (lengths + 40.0) * pace * np.exp(rng.normal(0.0, 0.1, n_seg))
    n = int(round(duration * rate)) + 1
    t = np.arange(n) / rate
    durations = weights * (t[-1] / weights.sum())

    position, _, seg, phase = _min_jerk_path(via, durations, t)

    # Bow each segment sideways (sin(pi s) vanishes at both via points):
    # ~2 mm when painting, several cm for the approach and departure.
    bow = rng.normal(0.0, 1.0, (n_seg, 3))
    bow = _clip_norm(bow * 1.5, 3.0)
    bow[0] = _clip_norm(rng.normal(0.0, 30.0, 3), 70.0)
    bow[-1] = _clip_norm(rng.normal(0.0, 30.0, 3), 70.0)
    position = position + bow[seg] * np.sin(np.pi * phase)[:, None]

    # Orientation from the noise-free motion: tilt along the motion, yaw swinging
    # about pi with the direction of horizontal motion.
    velocity = np.gradient(position, t, axis=0) if n > 1 else np.zeros_like(position)
    mean_speed = max(lengths.sum() / max(t[-1], 1e-12), 1e-12)
    u = np.tanh(velocity / mean_speed)
    roll0 = style["roll0"] + np.deg2rad(rng.normal(0.0, 0.7))
    pitch0 = style["pitch0"] + np.deg2rad(rng.normal(0.0, 0.7))
    yaw0 = style["yaw0"] + np.deg2rad(rng.uniform(-0.5, 0.5))
    angles = np.column_stack([
        roll0 - style["tilt"] * u[:, 1],
        pitch0 + style["tilt"] * u[:, 0],
        np.pi + yaw0 + style["yaw_swing"] * u[:, 0],
    ])

    # Tremor: band-limited noise on positions and angles.
    jerky = jerk_rng is not None
    cutoff = 6.0 if jerky else 3.0
    tremor = style["tremor"] * (1.5 if jerky else 1.0)
    position = position + _band_limited_noise(
        rng, n, 3, tremor * np.array([1.0, 1.0, 0.7]), cutoff, rate)
    angle_std = np.deg2rad(0.3) * (2.0 if jerky else 1.0)
    angles = angles + _band_limited_noise(rng, n, 3, angle_std, cutoff, rate)
    if jerky:
        bursts = _jerk_bursts(jerk_rng, t, rate)
        position = position + bursts
        angles = angles + bursts * np.deg2rad(0.3)     # 0.3 deg per mm of burst

    data = np.column_stack([position, _wrap_angle(angles)])
    return t, np.ascontiguousarray(data)

def painting_panel(*, n_subjects=3, demos_per_subject=4, rate=100.0, duration_scale=1.0,
                   jerky_subjects=(), dropouts=False, random_state=0) -> SyntheticSet:
    """Synthetic demonstrations of the first experiment (Section V-A, Fig. 4).

    A 500 x 350 mm panel lies in ``z = 0`` (corners ``(0, 0)`` to ``(500, 350)``).
    Each demonstration approaches the upper-left corner from a start position
    around ``(-150, 450, 250)`` (varying by several cm), paints the contour
    clockwise at ``z = 30`` (upper-left, upper-right, lower-right, lower-left,
    upper-left), waves over the inside in 5 horizontal passes (``x`` from 50 to
    450, alternating direction, joined by 60 mm steps down), and departs back
    within a few cm of its start.  Speed drops to zero at every corner and turn.

    Parameters
    ----------
    n_subjects : int, default 3
        Subjects ``1..n_subjects``.  Subject ``k`` has its own mean duration
        (40-74 s at ``duration_scale=1``, set by a fixed low-discrepancy
        sequence, so subjects 1, 2, 3 last about 45, 66 and 53 s), tremor level,
        pacing and tool tilt.
    demos_per_subject : int, default 4
    rate : float, default 100.0
        Sampling rate in Hz, >= 30.
    duration_scale : float, default 1.0
        Multiplies every duration (same paths, proportionally fewer frames).  At
        1.0 the lengths lie in 3760-7850 frames (the paper: 3728-7906), mean
        about 5500 for the default subjects.
    jerky_subjects : sequence of int, default ()
        Subject ids (within ``1..n_subjects``) whose demonstrations carry strong
        high-frequency acceleration/jerk bursts and faster, larger tremor, like
        the paper's discarded subject 4, e.g. ``n_subjects=4,
        jerky_subjects=(4,)``.  The other subjects are unchanged by this.
    dropouts : bool, default False
        If True, about half of the demonstrations (at least one) get 1-3
        tracking dropouts: runs of 3-10 rows set to NaN in all six columns.
    random_state : None, int or numpy.random.Generator, default 0

    Returns
    -------
    SyntheticSet
        ``demonstrations`` ordered subject by subject; ``corners`` are the
        upper-left, upper-right, lower-right and lower-left corners at
        ``z = 30``.

    Examples
    --------
    >>> s = painting_panel(duration_scale=0.3)
    >>> len(s), s.demonstrations[0].shape[1], s.columns[5]
    (12, 6, 'yaw')
    """
    n_subjects = check_int(n_subjects, "n_subjects", min_value=1)
    demos_per_subject = check_int(demos_per_subject, "demos_per_subject", min_value=1)
    rate = check_float(rate, "rate", min_value=_MIN_RATE)
    duration_scale = check_float(duration_scale, "duration_scale", min_value=0.0,
                                 min_inclusive=False)
    dropouts = _check_bool(dropouts, "dropouts")
    if isinstance(jerky_subjects, numbers.Integral):
        jerky_subjects = (jerky_subjects,)
    try:
        jerky = [check_int(j, "jerky_subjects[...]") for j in jerky_subjects]
    except TypeError as exc:
        raise TypeError(f"jerky_subjects should be a sequence of subject ids, got "
                        f"{jerky_subjects!r}.") from exc
    for j in jerky:
        if not 1 <= j <= n_subjects:
            raise ValueError(
                f"jerky_subjects contains {j}; subject ids should be in 1..n_subjects="
                f"{n_subjects} (use n_subjects={max(j, n_subjects)} to add subject {j}).")
    root = _root_seed(random_state)

    lo, hi = _SUBJECT_DURATION_RANGE
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    subject_ids = np.arange(1, n_subjects + 1)
    mean_durations = lo + (hi - lo) * np.mod(0.15 + golden * (subject_ids - 1), 1.0)
    _check_frames(mean_durations.min() * (1 - _DEMO_DURATION_SPREAD) * duration_scale,
                  rate, duration_scale)

    layout = _panel_layout()
    demos, times, subjects, drop_rngs = [], [], [], []
    for subject, mean_duration in zip(subject_ids, mean_durations):
        style = _subject_style(_stream(root, _SUBJECT_STREAM, subject))
        for d in range(1, demos_per_subject + 1):
            rng = _stream(root, _DEMO_STREAM, subject, d)
            factor = rng.uniform(1 - _DEMO_DURATION_SPREAD, 1 + _DEMO_DURATION_SPREAD)
            jerk_rng = (_stream(root, _JERK_STREAM, subject, d)
                        if subject in jerky else None)
            t, data = _make_demo(rng, layout, style,
                                 mean_duration * factor * duration_scale, rate, jerk_rng)
            demos.append(data)
            times.append(t)
            subjects.append(subject)
            drop_rngs.append(_stream(root, _DROPOUT_STREAM, subject, d))
    if dropouts:
        _apply_dropouts(drop_rngs, demos, root)
    return SyntheticSet(demos, times, COLUMNS, np.array(subjects, dtype=int),
                        layout.via.copy(), layout.corners.copy(), "panel", rate)

def nonplanar_panel(*, n_demos=5, rate=100.0, duration_scale=1.0, dropouts=False,
                    random_state=0) -> SyntheticSet:
    """Synthetic demonstrations of the second experiment (Section V-B, Fig. 11).

    The part has a 400 x 300 mm top face in ``z = 0`` and, to its right, a lower
    horizontal plane (``x`` 450-590, ``y`` 20-280) at ``z = -60``.  A single
    demonstrator approaches from around ``(-120, 420, 220)``, waves over the top
    face at ``z = 30`` in 5 full-width passes (edge to edge, top to bottom, so
    all four corners are visited), moves down onto the right plane and waves
    over it at ``z = -30`` in 7 short passes stepping up in ``y``, whose
    turn-around points are poorly controlled (they wander by up to 15 mm), then
    departs back near the start.

    Parameters
    ----------
    n_demos : int, default 5
    rate : float, default 100.0
        Sampling rate in Hz, >= 30.
    duration_scale : float, default 1.0
        At 1.0 each demonstration lasts 40.5-42.4 s, i.e. 4051-4241 frames at
        100 Hz (the paper: 4028-4266).
    dropouts : bool, default False
        As in :func:`painting_panel`.
    random_state : None, int or numpy.random.Generator, default 0

    Returns
    -------
    SyntheticSet
        All ``subjects`` are 1.  ``corners`` are the top face's corners at
        ``z = 30`` in the order visited: upper-left, upper-right, lower-left,
        lower-right.
    """
    n_demos = check_int(n_demos, "n_demos", min_value=1)
    rate = check_float(rate, "rate", min_value=_MIN_RATE)
    duration_scale = check_float(duration_scale, "duration_scale", min_value=0.0,
                                 min_inclusive=False)
    dropouts = _check_bool(dropouts, "dropouts")
    root = _root_seed(random_state)
    _check_frames(_NONPLANAR_DURATION[0] * duration_scale, rate, duration_scale)

    layout = _nonplanar_layout()
    style = _subject_style(_stream(root, _SUBJECT_STREAM, 1))
    demos, times, drop_rngs = [], [], []
    for d in range(1, n_demos + 1):
        rng = _stream(root, _DEMO_STREAM, 1, d)
        duration = rng.uniform(*_NONPLANAR_DURATION) * duration_scale
        t, data = _make_demo(rng, layout, style, duration, rate)
        demos.append(data)
        times.append(t)
        drop_rngs.append(_stream(root, _DROPOUT_STREAM, 1, d))
    if dropouts:
        _apply_dropouts(drop_rngs, demos, root)
    return SyntheticSet(demos, times, COLUMNS, np.ones(n_demos, dtype=int),
                        layout.via.copy(), layout.corners.copy(), "nonplanar", rate)
