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
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from ._files import atomic_write
from ._validation import InputError, check_float, check_int

__all__ = [
    "SyntheticSet",
    "painting_panel",
    "nonplanar_panel",
    "save_csv_set",
    "COLUMNS",
    "STANDOFF",
    # task families with known waypoints (issue 7)
    "serpentine_fill",
    "zigzag",
    "tempo_task",
    "dwell_task",
    "late_start_task",
    "yaw_task",
    "TASK_FAMILIES",
]

#: Column names of every synthetic demonstration.
COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")

#: Tool-tip height above a painted surface (mm).
STANDOFF = 30.0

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

_MIN_RATE = 30.0             # keeps the jerk bursts (<= 8 Hz) below Nyquist
_MIN_FRAMES = 100            # shortest demonstration allowed

# Via-point kinds.
_LOOSE, _PRECISE, _UNCONTROLLED = 0, 1, 2

# Random stream tags.
_SUBJECT_STREAM, _DEMO_STREAM, _DROPOUT_STREAM, _JERK_STREAM, _SET_STREAM = range(5)


@dataclass(frozen=True, eq=False)
class SyntheticSet:
    """A set of synthetic demonstrations and the truth they were made from.

    Attributes
    ----------
    demonstrations : list of ndarray, each (N_m, 6)
        ``x, y, z`` (mm) and ``roll, pitch, yaw`` (rad, wrapped into
        ``(-pi, pi]``).  Rows are NaN during tracking dropouts.
    times : list of ndarray, each (N_m,)
        Seconds from 0, uniformly spaced at ``1 / rate``.
    columns : tuple of str
        ``("x", "y", "z", "roll", "pitch", "yaw")``.
    subjects : ndarray (M,) of int
        1-based subject id of each demonstration.
    nominal_path : ndarray (K, 3)
        The ideal tool-tip polyline (mm): nominal start, painted via points,
        nominal end.  Demonstrations start and end within several cm of its
        first and last points and follow the painted via points within a few mm.
    corners : ndarray (4, 3)
        The panel's nominal corners at tool height (mm), in painting order.
    name : str
        ``"panel"`` or ``"nonplanar"``, or the task family's name (``"fill"``,
        ``"zigzag"``, ...; see :data:`TASK_FAMILIES`).
    rate : float
        Sampling rate (Hz).
    waypoints : ndarray (K, d) or None
        Task families only: the nominal points every demonstration passes through
        (stroke ends, corners), in task order, in the position columns (the first
        ``d`` columns); every demonstration passes each within a few mm.
        ``None`` for :func:`painting_panel` and :func:`nonplanar_panel`.
    waypoint_times : list of ndarray (K,) or None
        Task families only: the time (s) at which each demonstration reaches each
        waypoint (the start of a dwell there).

    Notes
    -----
    For the task families ``corners`` holds the waypoints at sharp corners and
    ``nominal_path`` the nominal via polyline (``(V, d)``).
    """

    demonstrations: list[np.ndarray]
    times: list[np.ndarray]
    columns: tuple[str, ...]
    subjects: np.ndarray
    nominal_path: np.ndarray
    corners: np.ndarray
    name: str
    rate: float
    waypoints: np.ndarray | None = None
    waypoint_times: list[np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.demonstrations)


# ---------------------------------------------------------------------------
# Kernels: plain arrays in, arrays out; no validation.
# ---------------------------------------------------------------------------

def _min_jerk_path(via, durations, t):
    """Evaluate a stop-at-every-via-point minimum-jerk path.

    On segment ``s`` (from ``via[s]`` to ``via[s + 1]``, duration ``T_s``) with
    local phase ``tau = (t - t_s) / T_s`` the position is
    ``via[s] + (via[s + 1] - via[s]) * (10 tau^3 - 15 tau^4 + 6 tau^5)``, so
    velocity and acceleration are zero at every via point and the speed peaks at
    ``1.875 |via[s + 1] - via[s]| / T_s`` mid-segment.  Prior validation is
    assumed.

    Parameters
    ----------
    via : ndarray (S + 1, D)
    durations : ndarray (S,)
        Positive segment durations.
    t : ndarray (N,)
        Times in ``[0, sum(durations)]``.

    Returns
    -------
    position : ndarray (N, D)
    velocity : ndarray (N, D)
    segment : ndarray (N,) of int
        Index of the segment each sample falls in.
    phase : ndarray (N,)
        Minimum-jerk phase ``s(tau)`` in ``[0, 1]`` within that segment.
    """
    bounds = np.concatenate(([0.0], np.cumsum(durations)))
    seg = np.searchsorted(bounds, t, side="right") - 1
    seg = np.clip(seg, 0, len(durations) - 1)
    dur = durations[seg]
    tau = np.clip((t - bounds[seg]) / dur, 0.0, 1.0)
    phase = tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    rate_phase = 30.0 * tau ** 2 * (1.0 - tau) ** 2 / dur
    delta = via[seg + 1] - via[seg]
    position = via[seg] + delta * phase[:, None]
    velocity = delta * rate_phase[:, None]
    return position, velocity, seg, phase


def _band_limited_noise(rng, n, n_dims, std, cutoff, rate):
    """Zero-phase low-passed Gaussian noise, each column scaled to ``std``.

    Parameters
    ----------
    rng : numpy.random.Generator
    n, n_dims : int
    std : float or ndarray (n_dims,)
    cutoff : float
        Butterworth (order 2, applied forward and backward) cut-off, Hz.
    rate : float
        Sampling rate, Hz.

    Returns
    -------
    ndarray (n, n_dims)
    """
    white = rng.standard_normal((n, n_dims))
    sos = signal.butter(2, min(cutoff, 0.4 * rate), fs=rate, output="sos")
    noise = signal.sosfiltfilt(sos, white, axis=0)
    noise -= noise.mean(axis=0)
    scale = noise.std(axis=0)
    scale[scale == 0.0] = 1.0
    return noise * (np.asarray(std, dtype=float) / scale)


def _wrap_angle(angle):
    """Wrap angles into ``(-pi, pi]`` (``-pi`` maps to ``+pi``)."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _clip_norm(vectors, max_norm):
    """Scale rows of ``vectors`` (R, D) whose norm exceeds ``max_norm`` back onto it."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    factor = np.minimum(1.0, max_norm / np.maximum(norm, 1e-300))
    return vectors * factor


def _jerk_bursts(rng, t, rate):
    """High-frequency oscillation bursts that make a subject's motion jerky.

    About one Hann-windowed burst per 1.2 s, each 0.15-0.4 s long at 4-8 Hz
    with 0.5-1.5 mm amplitude along a random direction.

    Returns
    -------
    ndarray (N, 3)
        Position offsets (mm).
    """
    n = t.size
    out = np.zeros((n, 3))
    duration = t[-1] if n > 1 else 0.0
    n_bursts = int(rng.poisson(duration / 1.2)) + 1
    for _ in range(n_bursts):
        center = rng.uniform(0.0, duration)
        width = rng.uniform(0.15, 0.4)
        freq = min(rng.uniform(4.0, 8.0), 0.4 * rate)
        amp = rng.uniform(0.5, 1.5)
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        phase0 = rng.uniform(0.0, 2.0 * np.pi)
        lo = np.searchsorted(t, center - width / 2)
        hi = np.searchsorted(t, center + width / 2)
        if hi - lo < 2:
            continue
        local = t[lo:hi]
        window = np.hanning(hi - lo)
        wave = amp * window * np.sin(2.0 * np.pi * freq * (local - local[0]) + phase0)
        out[lo:hi] += wave[:, None] * direction
    return out


def _dropout_runs(rng, n):
    """Start rows and lengths of 1-3 non-overlapping NaN runs of 3-10 rows.

    Runs keep at least 10 valid rows at both ends and between each other.

    Returns
    -------
    list of (int, int)
        ``(start, length)`` pairs in increasing order.
    """
    n_runs = int(rng.integers(1, 4))
    margin = 10
    slot = (n - 2 * margin) // n_runs
    runs = []
    for k in range(n_runs):
        length = int(rng.integers(3, 11))
        lo = margin + k * slot
        hi = lo + slot - length - margin      # leave a gap before the next slot
        start = int(rng.integers(lo, max(hi, lo) + 1))
        runs.append((start, length))
    return runs


# ---------------------------------------------------------------------------
# Task layouts.
# ---------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------
# One demonstration.
# ---------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------
# Validation helpers and public API.
# ---------------------------------------------------------------------------

def _root_seed(random_state) -> int:
    """Resolve ``random_state`` (None, int, Generator, RandomState) to one integer."""
    if isinstance(random_state, np.random.RandomState):
        return int(random_state.randint(0, 2 ** 31 - 1))
    if random_state is not None and not isinstance(
            random_state, (numbers.Integral, np.random.Generator, np.random.SeedSequence)):
        raise TypeError(f"random_state should be None, an int or a numpy Generator, got "
                        f"{random_state!r} of type {type(random_state).__name__}.")
    if isinstance(random_state, numbers.Integral) and random_state < 0:
        raise ValueError(f"random_state={random_state} should be >= 0.")
    return int(np.random.default_rng(random_state).integers(0, 2 ** 63 - 1))


def _stream(root, *key):
    return np.random.default_rng([root, *key])


def _check_bool(value, name):
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} should be True or False, got {value!r} of type "
                        f"{type(value).__name__}.")
    return bool(value)


def _check_frames(shortest_duration, rate, duration_scale):
    frames = int(round(shortest_duration * rate)) + 1
    if frames < _MIN_FRAMES:
        need = duration_scale * (_MIN_FRAMES - 1) / (shortest_duration * rate)
        raise ValueError(
            f"duration_scale={duration_scale} gives demonstrations of {frames} frames at "
            f"rate={rate}; should give at least {_MIN_FRAMES} "
            f"(use duration_scale >= {need:.3g}).")


def _apply_dropouts(rngs, demonstrations, root):
    """Replace a few short runs of rows by NaN in about half of the demonstrations."""
    chosen = [bool(r.random() < 0.5) for r in rngs]
    if not any(chosen):
        chosen[int(_stream(root, _SET_STREAM).integers(len(chosen)))] = True
    for r, pick, data in zip(rngs, chosen, demonstrations):
        if pick:
            for start, length in _dropout_runs(r, data.shape[0]):
                data[start:start + length] = np.nan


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


def save_csv_set(synthetic_set, directory, prefix=None) -> list[Path]:
    """Write one CSV file per demonstration.

    Each file has the header ``t,x,y,z,roll,pitch,yaw`` and one row per sample
    (10 significant digits; dropouts are written as ``nan``).  Files are named
    ``{prefix}_s{subject}_d{k}.csv`` with ``k`` counting the subject's
    demonstrations from 1, so ``--group '_s(\\d+)_'`` groups them by subject.
    Each file is written to a temporary name in ``directory`` and then moved into
    place with :func:`os.replace`, so a reader never sees a half-written file.

    Parameters
    ----------
    synthetic_set : SyntheticSet
    directory : str or path-like
        Created if missing.
    prefix : str, optional
        File-name prefix; defaults to ``synthetic_set.name``.

    Returns
    -------
    list of pathlib.Path
        The written files, in the order of ``synthetic_set.demonstrations``.
    """
    if not isinstance(synthetic_set, SyntheticSet):
        raise TypeError(f"synthetic_set should be a SyntheticSet, got "
                        f"{type(synthetic_set).__name__}.")
    if prefix is None:
        prefix = synthetic_set.name
    if not isinstance(prefix, str) or not prefix or any(
            sep in prefix for sep in ("/", "\\", os.sep)):
        raise ValueError(f"prefix should be a non-empty file-name prefix without path "
                         f"separators, got {prefix!r}.")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError("should be a directory, got an existing file.", path=str(directory))
    directory.mkdir(parents=True, exist_ok=True)
    header = ",".join(("t",) + tuple(synthetic_set.columns))
    counts: dict[int, int] = {}
    paths = []
    for t, data, subject in zip(synthetic_set.times, synthetic_set.demonstrations,
                                synthetic_set.subjects):
        subject = int(subject)
        counts[subject] = counts.get(subject, 0) + 1
        path = directory / f"{prefix}_s{subject}_d{counts[subject]}.csv"
        table = np.column_stack([np.asarray(t, dtype=float), np.asarray(data, dtype=float)])
        atomic_write(path, lambda fh, table=table: np.savetxt(
            fh, table, fmt="%.10g", delimiter=",", header=header, comments=""))
        paths.append(path)
    return paths


# ===========================================================================
# Task families whose waypoints are known (issue 7).
#
# Each family is one task -- a sequence of via points, some of them waypoints
# that every demonstration passes within a few mm -- demonstrated by several
# subjects at their own speed.  They stress the correspondence between
# demonstrations: repeated similar strokes (serpentine fill, zig-zag), tempo
# differing up to 2x, dwells and a pause, a slow or late start, 2-D and 6-D
# data with yaw crossing +-pi.  The motion is made as in :func:`_make_demo`:
# minimum-jerk segments that stop at every via point (so the tool slows at every
# corner), a few mm of per-subject bias and per-demonstration scatter at the
# waypoints, slightly bowed segments, band-limited tremor.
# ===========================================================================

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


def _check_speeds(speeds):
    try:
        values = [check_float(s, "speeds[...]", min_value=0.0, min_inclusive=False)
                  for s in speeds]
    except TypeError as exc:
        raise TypeError(f"speeds should be a sequence of positive speeds (mm/s), got "
                        f"{speeds!r}.") from exc
    if not values:
        raise ValueError("speeds should hold at least one subject's speed, got ().")
    return values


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


#: The task families by name: ``name -> function(*, random_state=..., ...)``.
TASK_FAMILIES = {
    "fill": serpentine_fill,
    "zigzag": zigzag,
    "tempo": tempo_task,
    "dwell": dwell_task,
    "late_start": late_start_task,
    "yaw": yaw_task,
}


# ===========================================================================
# Fault injection for screening benchmarks and tests (issue 9).
#
# Everything below builds on painting_panel: a clean set is drawn, and one
# demonstration (or, for intermittent jerks, one subject) is then damaged the
# way real recordings go wrong.  Added as one block so that other additions to
# this module merge cleanly.
# ===========================================================================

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


__all__ += ["FaultySet", "faulty_panel", "FAULT_KINDS", "FAULT_FREE_KINDS", "SEVERITIES"]
# ===================================================================== end of fault injection
