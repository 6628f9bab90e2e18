"""What every synthetic family shares.

The set container, the motion and noise kernels, the random streams and the CSV writer
(see :mod:`keytraj.datasets.painting` for how a demonstration is made).
"""
from __future__ import annotations

import numbers
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from .._runtime.files import atomic_write
from .._validation import InputError, check_float

__all__ = ["SyntheticSet", "save_csv_set", "COLUMNS", "STANDOFF"]


#: Column names of every synthetic demonstration.
COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")

#: Tool-tip height above a painted surface (mm).
STANDOFF = 30.0

_MIN_RATE = 30.0             # keeps the jerk bursts (<= 8 Hz) below Nyquist

_MIN_FRAMES = 100            # shortest demonstration allowed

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

def save_csv_set(synthetic_set, directory, prefix=None) -> list[Path]:
    r"""Write one CSV file per demonstration.

    Each file has the header ``t,x,y,z,roll,pitch,yaw`` and one row per sample
    (10 significant digits; dropouts are written as ``nan``).  Files are named
    ``{prefix}_s{subject}_d{k}.csv`` with ``k`` counting the subject's
    demonstrations from 1, so ``--group '_s(\d+)_'`` groups them by subject.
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
