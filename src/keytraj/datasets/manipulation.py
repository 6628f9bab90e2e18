"""Manipulation task families whose rests, contacts and obstacle are known.

Each family is a real task as a person demonstrates it by guiding a gripper or a
dispensing nozzle, at their own pace:

- :func:`pick_and_place`: from a home pose, a vertical approach onto a part on the
  table, a rest while the gripper closes (the grasp), a vertical lift, a transfer over
  an obstacle that every demonstrator clears at a height of their own, a vertical
  descent onto a fixture, a rest while the gripper opens (the release), a vertical lift
  and a retreat;
- :func:`glue_dots`: a nozzle visits three dots on a part, descends vertically onto
  each and rests there while the glue flows; how long is each demonstrator's
  judgement, so the rests at one dot differ by up to 5x between demonstrations;
- :func:`hesitation_task`: the pick-and-place, where one demonstrator also stops above
  the fixture to aim before the descent; the others pass that point without
  stopping.

The motion is made of pieces: *moves*, each along a polyline with rounded corners
(its straight parts, such as a vertical approach, stay straight) with a
minimum-jerk timing along its arc length, so the tool starts and ends every move at
rest; and *holds*, where it stays still.  The hand trembles (band-limited noise of a
few tenths of a mm) while it moves, much less while it holds a part in contact.
Orientation (6-D families): the gripper points down (roll about pi, wrapped into
``(-pi, pi]``), its yaw turns with the part between the pick and the place; it turns
only during moves, never in a hold.

Units are millimetres, radians and seconds; the table is ``z = 0``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .._validation import check_float, check_int
from ._common import (
    _DEMO_STREAM,
    _MIN_RATE,
    _SUBJECT_STREAM,
    COLUMNS,
    SyntheticSet,
    _band_limited_noise,
    _check_speeds,
    _clip_norm,
    _root_seed,
    _stream,
    _wrap_angle,
)
from .painting import _subject_style

__all__ = ["RestTruth", "ManipulationSet", "pick_and_place", "glue_dots",
           "hesitation_task", "MANIPULATION_FAMILIES"]

_MANIPULATION_STREAM = 8    # random stream tag of these families (after the task families)

#: Tremor while holding a part in contact, as a fraction of the moving tremor.
_HOLD_TREMOR = 0.2

#: Seconds added to every move when pacing it (reaction, the final guarded approach).
_MOVE_OVERHEAD = 0.35


@dataclass(frozen=True)
class RestTruth:
    """Where and how long the demonstrations rest at one place.

    Attributes
    ----------
    position : ndarray (3,)
        The nominal place (mm).
    starts : ndarray (M,)
        Time (s) demonstration m arrives and stops there; NaN where it does not rest
        there.
    durations : ndarray (M,)
        How long (s) it holds still there (the hold itself, not the slow approach);
        NaN where it does not rest there.
    """

    position: np.ndarray
    starts: np.ndarray
    durations: np.ndarray

    @property
    def n_resting(self) -> int:
        """How many demonstrations rest here."""
        return int(np.isfinite(self.durations).sum())

    @property
    def median_duration(self) -> float:
        """The median hold (s) of the demonstrations that rest here."""
        d = self.durations[np.isfinite(self.durations)]
        return float(np.median(d)) if d.size else float("nan")


@dataclass(frozen=True, eq=False)
class ManipulationSet(SyntheticSet):
    """A :class:`SyntheticSet` with the truth of a manipulation task.

    Attributes
    ----------
    rests : tuple of RestTruth
        Rests every demonstration makes (the grasp, the release, a dispensing
        dwell): the generalized trajectory should stop there.
    hesitations : tuple of RestTruth
        Rests only one demonstrator makes: the generalized trajectory should not
        stop there.
    contacts : ndarray (C, 3)
        Nominal points where the tool touches the part or the fixture; nothing
        should go below their height there.
    obstacle : ndarray (2, 3) or None
        The lower and upper corners of a box every demonstration passes over.
    """

    rests: tuple = ()
    hesitations: tuple = ()
    contacts: np.ndarray | None = None
    obstacle: np.ndarray | None = None


# ----------------------------------------------------------------------------- motion
def _rounded_path(points, radius: float, step: float = 0.5) -> np.ndarray:
    """A polyline through ``points`` (P, 3) with corners rounded over about ``radius`` mm.

    The polyline is sampled every ``step`` mm of arc length and Gaussian-smoothed
    (sigma ``radius / 2``) with the end samples repeated, so straight parts longer
    than about ``radius`` stay on their line and both ends stay where they are.
    The ends are padded by point reflection (the end legs continued straight), so
    the smoothing keeps both ends exactly where they are.
    """
    points = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.r_[True, seg > 1e-9]
    points = points[keep]
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    u = np.linspace(0.0, s[-1], max(int(s[-1] / step), 2) + 1)
    dense = np.column_stack([np.interp(u, s, points[:, d]) for d in range(3)])
    sigma = radius / (2.0 * step)
    pad = min(int(4 * sigma) + 1, dense.shape[0] - 1)
    padded = np.concatenate([2.0 * dense[0] - dense[pad:0:-1], dense,
                             2.0 * dense[-1] - dense[-2:-pad - 2:-1]])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[pad:pad + dense.shape[0]]


@dataclass(frozen=True)
class _Piece:
    """A move along ``path`` (Q, 3) or, with one row, a hold; angles at both ends."""

    path: np.ndarray
    duration: float
    angles0: np.ndarray
    angles1: np.ndarray
    turn_until: float = 1.0      # fraction of the path by which the rotation is done

    @property
    def is_hold(self) -> bool:
        return self.path.shape[0] == 1


def _move(path, speed, angles0, angles1, *, turn_until=1.0, pace=1.0):
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return _Piece(path, (length / speed + _MOVE_OVERHEAD) * pace, np.asarray(angles0),
                  np.asarray(angles1), turn_until)


def _hold(point, duration, angles):
    return _Piece(np.asarray(point, dtype=float)[None], float(duration), np.asarray(angles),
                  np.asarray(angles))


def _compose(pieces, rate):
    """Sample the pieces in order at ``rate``.

    Returns
    -------
    t : ndarray (N,)
    position : ndarray (N, 3)
    angles : ndarray (N, 3)
        Unwrapped.
    holding : ndarray (N,) bool
        True during holds.
    starts : ndarray (len(pieces),)
        Start time (s) of every piece.
    """
    durations = np.array([p.duration for p in pieces])
    bounds = np.concatenate(([0.0], np.cumsum(durations)))
    n = int(np.floor(bounds[-1] * rate + 1e-9)) + 1
    t = np.arange(n) / rate
    which = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(pieces) - 1)
    position = np.empty((n, 3))
    angles = np.empty((n, 3))
    holding = np.zeros(n, dtype=bool)
    for k, piece in enumerate(pieces):
        sel = which == k
        if not sel.any():
            continue
        if piece.is_hold:
            position[sel] = piece.path[0]
            angles[sel] = piece.angles0
            holding[sel] = True
            continue
        tau = np.clip((t[sel] - bounds[k]) / piece.duration, 0.0, 1.0)
        phase = tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau))      # minimum jerk
        arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(piece.path, axis=0),
                                                               axis=1))))
        along = phase * arc[-1]
        position[sel] = np.column_stack([np.interp(along, arc, piece.path[:, d])
                                         for d in range(3)])
        f = np.clip(phase / piece.turn_until, 0.0, 1.0)
        f = f * f * (3.0 - 2.0 * f)
        angles[sel] = piece.angles0 + (piece.angles1 - piece.angles0) * f[:, None]
    return t, position, angles, holding, bounds[:-1]


def _tremble(rng, t, holding, style, rate):
    """Band-limited tremor (positions (N, 3), angles (N, 3)), damped during holds."""
    n = t.size
    envelope = np.where(holding, _HOLD_TREMOR, 1.0)
    envelope = gaussian_filter1d(envelope, 0.05 * rate, mode="nearest")
    pos = _band_limited_noise(rng, n, 3, style["tremor"] * np.array([1.0, 1.0, 0.7]),
                              3.0, rate)
    ang = _band_limited_noise(rng, n, 3, np.deg2rad(0.3), 3.0, rate)
    return pos * envelope[:, None], ang * envelope[:, None]


def _check_range(value, name, *, low=0.0):
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} should be a pair (shortest, longest) of seconds, got "
                        f"{value!r}.") from None
    if not (low < lo <= hi):
        raise ValueError(f"{name} should be a pair (shortest, longest) with "
                         f"{low} < shortest <= longest, got {value!r}.")
    return lo, hi


def _log_uniform(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


# ----------------------------------------------------------------------------- tasks
#: The pick-and-place scene (mm): a part on the table, a box to pass over, a fixture.
_PICK = np.array([0.0, 0.0, 15.0])
_PLACE = np.array([330.0, 60.0, 35.0])
_HOME = np.array([-220.0, -180.0, 280.0])
_OBSTACLE = np.array([[140.0, -120.0, 0.0], [200.0, 180.0, 110.0]])
_PICK_YAW, _PLACE_YAW = 0.4, -0.7


def _pick_place_pieces(rng, style, habits, speed, grasp, release, hesitate):
    """One demonstration's pieces; ``hesitate``: seconds to stop above the fixture."""
    home = _HOME + _clip_norm(rng.normal(0.0, 25.0, 3), 60.0)
    away = _HOME + np.array([60.0, 0.0, 0.0]) + _clip_norm(rng.normal(0.0, 25.0, 3), 60.0)
    scatter = np.array([0.8, 0.8, 0.3])
    pick = _PICK + _clip_norm(rng.normal(0.0, 1.0, 3) * scatter + habits["bias"], 2.0)
    place = _PLACE + _clip_norm(rng.normal(0.0, 1.0, 3) * scatter + habits["bias"], 2.0)
    pick[2] = _PICK[2] + float(np.clip(pick[2] - _PICK[2], -0.8, 0.8))
    place[2] = _PLACE[2] + float(np.clip(place[2] - _PLACE[2], -0.8, 0.8))
    above_pick = pick + [0.0, 0.0, habits["approach"] + rng.normal(0.0, 5.0)]
    above_place = place + [0.0, 0.0, habits["approach"] + rng.normal(0.0, 5.0)]
    top = _OBSTACLE[1, 2] + habits["clearance"] + rng.normal(0.0, 4.0)
    over = [(_OBSTACLE[0, 0] - 15.0, 20.0, top), (_OBSTACLE[1, 0] + 15.0, 40.0, top)]
    roll, pitch = np.pi + style["roll0"], style["pitch0"]
    a_home = np.array([roll, pitch, 0.0])
    a_pick = np.array([roll, pitch, _PICK_YAW + rng.normal(0.0, 0.02)])
    a_place = np.array([roll, pitch, _PLACE_YAW + rng.normal(0.0, 0.02)])
    pace = habits["pace"]
    pieces = [_move(_rounded_path([home, above_pick, pick], 40.0), speed, a_home, a_pick,
                    turn_until=0.6, pace=pace),
              _hold(pick, grasp, a_pick)]
    transfer = _rounded_path([pick, above_pick, *over, above_place, place], 40.0)
    if hesitate:
        # stop on the way down, at the point above the fixture where it aims
        k = int(np.argmin(np.linalg.norm(transfer - above_place, axis=1)))
        first, second = transfer[:k + 1], transfer[k:]
        pieces += [_move(first, speed, a_pick, a_place, pace=pace),
                   _hold(first[-1], hesitate, a_place),
                   _move(second, speed, a_place, a_place, pace=pace)]
    else:
        pieces.append(_move(transfer, speed, a_pick, a_place, turn_until=0.8, pace=pace))
    pieces += [_hold(place, release, a_place),
               _move(_rounded_path([place, above_place, away], 40.0), speed, a_place,
                     a_home, pace=pace)]
    return pieces


def _make_set(name, make_pieces, *, speeds, demos_per_subject, rate, random_state,
              habits_fn, rest_points, hesitation_points, contacts, obstacle,
              nominal_path, orientation=True):
    """Demonstrate a task by one subject per entry of ``speeds``.

    ``make_pieces(rng, style, habits, speed, subject) -> (pieces, rests, hesitations)``:
    the demonstration's pieces, the indices of its holds at each of ``rest_points``
    (every demonstration makes them, in task order) and at each hesitation of the
    task (``None`` where this demonstration does not stop there).
    ``hesitation_points`` ``None``: each hesitation's place is the mean of the points
    where the demonstrations that make it hold.
    """
    speeds = _check_speeds(speeds)
    demos_per_subject = check_int(demos_per_subject, "demos_per_subject", min_value=1)
    rate = check_float(rate, "rate", min_value=_MIN_RATE)
    root = _root_seed(random_state)
    demos, times, subjects, rest_at, hes_at, hes_places = [], [], [], [], [], []
    for subject, speed in enumerate(speeds, start=1):
        srng = _stream(root, _MANIPULATION_STREAM, _SUBJECT_STREAM, subject)
        style = _subject_style(srng)
        habits = habits_fn(srng, style)
        for d in range(1, demos_per_subject + 1):
            rng = _stream(root, _MANIPULATION_STREAM, _DEMO_STREAM, subject, d)
            demo_speed = speed * float(np.exp(rng.normal(0.0, 0.05)))
            pieces, rests, hes = make_pieces(rng, style, habits, demo_speed, subject)
            t, pos, ang, holding, starts = _compose(pieces, rate)
            dpos, dang = _tremble(rng, t, holding, style, rate)
            data = pos + dpos
            if orientation:
                data = np.column_stack([data, _wrap_angle(ang + dang)])
            demos.append(np.ascontiguousarray(data))
            times.append(t)
            subjects.append(subject)
            rest_at.append([(starts[k], pieces[k].duration) for k in rests])
            hes_at.append([(np.nan, np.nan) if k is None else (starts[k], pieces[k].duration)
                           for k in hes])
            if any(k is not None for k in hes):
                hes_places.append([pieces[k].path[0] for k in hes])

    def truth(points, table):
        table = np.asarray(table, dtype=float).reshape(len(demos), len(points), 2)
        return tuple(RestTruth(np.array(p, dtype=float), table[:, j, 0], table[:, j, 1])
                     for j, p in enumerate(points))

    if hesitation_points is None:          # where the hesitating demonstrations held
        hesitation_points = [np.mean(p, axis=0) for p in zip(*hes_places)] if hes_places \
            else []

    rests = truth(rest_points, rest_at)
    waypoints = np.array(rest_points, dtype=float)
    return ManipulationSet(
        demos, times, COLUMNS if orientation else COLUMNS[:3],
        np.array(subjects, dtype=int), np.asarray(nominal_path, dtype=float),
        waypoints.copy(), name, rate, waypoints=waypoints,
        waypoint_times=[np.array([s for s, _ in r]) for r in rest_at], rests=rests,
        hesitations=truth(hesitation_points, hes_at),
        contacts=np.asarray(contacts, dtype=float),
        obstacle=None if obstacle is None else np.asarray(obstacle, dtype=float))


def _pick_place_habits(rng, style):
    return {"approach": rng.uniform(50.0, 110.0),       # height of the vertical approach
            "clearance": rng.uniform(15.0, 80.0),       # above the obstacle
            "pace": style["loose_pace"],
            "bias": rng.normal(0.0, 0.4, 3),
            "rest_scale": np.exp(rng.normal(0.0, 0.25))}


def _rest(rng, habits, lo, hi):
    """A rest (s) in [lo, hi]: log-uniform, scaled by the subject's habit."""
    return float(np.clip(_log_uniform(rng, lo, hi) * habits["rest_scale"], lo, hi))


def _pick_place(name, *, speeds, demos_per_subject, rate, random_state, grasp_rest,
                release_rest, hesitant=(), hesitation_rest=(0.3, 0.7)):
    grasp_rest = _check_range(grasp_rest, "grasp_rest")
    release_rest = _check_range(release_rest, "release_rest")
    hesitation_rest = _check_range(hesitation_rest, "hesitation_rest")

    def make(rng, style, habits, speed, subject):
        grasp = _rest(rng, habits, *grasp_rest)
        release = _rest(rng, habits, *release_rest)
        hesitate = _rest(rng, habits, *hesitation_rest) if subject in hesitant else 0.0
        pieces = _pick_place_pieces(rng, style, habits, speed, grasp, release, hesitate)
        holds = [k for k, p in enumerate(pieces) if p.is_hold]
        hes = [holds[1] if hesitate else None] if hesitant else []
        return pieces, [holds[0], holds[-1]], hes

    above = _PLACE + [0.0, 0.0, 80.0]
    nominal = [_HOME, _PICK + [0.0, 0.0, 80.0], _PICK, _PICK + [0.0, 0.0, 80.0],
               (_OBSTACLE[0, 0], 30.0, _OBSTACLE[1, 2] + 45.0),
               (_OBSTACLE[1, 0], 30.0, _OBSTACLE[1, 2] + 45.0), above, _PLACE, above,
               _HOME + [60.0, 0.0, 0.0]]
    return _make_set(name, make, speeds=speeds, demos_per_subject=demos_per_subject,
                     rate=rate, random_state=random_state, habits_fn=_pick_place_habits,
                     rest_points=[_PICK, _PLACE], hesitation_points=None,
                     contacts=[_PICK, _PLACE], obstacle=_OBSTACLE, nominal_path=nominal)


def pick_and_place(*, speeds=(180.0, 250.0, 330.0), demos_per_subject=4, rate=100.0,
                   grasp_rest=(0.35, 0.9), release_rest=(0.35, 0.9),
                   random_state=0) -> ManipulationSet:
    """A pick-and-place over an obstacle, with a grasp rest and a release rest.

    From a home pose about ``(-220, -180, 280)``, the gripper moves above a part at
    ``(0, 0)`` and descends vertically onto it (grasp height ``z = 15``), holds still
    while it closes, lifts vertically, passes over a 110 mm high box
    (``x`` 140-200, ``y`` -120-180), descends vertically onto a fixture at
    ``(330, 60, 35)``, holds still while it opens, lifts and retreats.  Each subject
    has their own height of the vertical approach (50-110 mm), clears the box by their
    own margin (15-80 mm) and rests a little longer or shorter than the others; the
    grasp and release points scatter by about a millimetre (at most 0.8 mm in height:
    the part and the fixture stop the gripper).  The gripper points down and turns its
    yaw from 0.4 to -0.7 rad with the part on the way over.

    Parameters
    ----------
    speeds : sequence of float, default (180, 250, 330)
        Mean speed (mm/s) of each subject along the path.
    demos_per_subject : int, default 4
    rate : float, default 100.0
    grasp_rest, release_rest : (float, float), default (0.35, 0.9)
        Shortest and longest rest (s) at the grasp and at the release.
    random_state : None, int or numpy.random.Generator, default 0

    Returns
    -------
    ManipulationSet
        6-D (``COLUMNS``); ``rests``: the grasp and the release; ``contacts``: the
        grasp and release points; ``obstacle``: the box; ``waypoints``: the grasp and
        release points, ``waypoint_times`` the arrivals there.

    Examples
    --------
    >>> s = pick_and_place()
    >>> len(s), [round(r.median_duration, 2) for r in s.rests]
    (12, [0.61, 0.52])
    """
    return _pick_place("pick_place", speeds=speeds, demos_per_subject=demos_per_subject,
                       rate=rate, random_state=random_state, grasp_rest=grasp_rest,
                       release_rest=release_rest)


def hesitation_task(*, speeds=(180.0, 250.0, 330.0), demos_per_subject=4, rate=100.0,
                    hesitation_rest=(0.3, 0.7), random_state=0) -> ManipulationSet:
    """:func:`pick_and_place`, where subject 1 also stops above the fixture to aim.

    On the way down to the fixture the first subject stops for ``hesitation_rest``
    seconds about 80 mm above it in every demonstration, then descends; the other
    subjects pass that point without stopping.  A third of the demonstrations thus
    rest there: a hesitation of one demonstrator, not part of the task.

    Parameters
    ----------
    speeds, demos_per_subject, rate, random_state
        As in :func:`pick_and_place`.
    hesitation_rest : (float, float), default (0.3, 0.7)
        Shortest and longest stop (s) of the hesitating subject.

    Returns
    -------
    ManipulationSet
        As :func:`pick_and_place`, with one entry in ``hesitations``.
    """
    return _pick_place("hesitation", speeds=speeds, demos_per_subject=demos_per_subject,
                       rate=rate, random_state=random_state, grasp_rest=(0.35, 0.9),
                       release_rest=(0.35, 0.9), hesitant=(1,),
                       hesitation_rest=hesitation_rest)


#: The dispensing scene (mm): three dots on a part whose top is at z = 18.
_DOTS = np.array([[0.0, 0.0, 20.0], [140.0, 90.0, 20.0], [260.0, -30.0, 20.0]])
_DOT_YAWS = np.array([0.0, 0.8, -0.5])
_NOZZLE_HOME = np.array([-150.0, 150.0, 200.0])


def _glue_habits(rng, style):
    return {"approach": rng.uniform(30.0, 70.0), "pace": style["loose_pace"],
            "bias": rng.normal(0.0, 0.4, 3), "rest_scale": np.exp(rng.normal(0.0, 0.35)),
            "tilt": np.deg2rad(rng.uniform(15.0, 25.0))}


def glue_dots(*, speeds=(120.0, 170.0, 230.0), demos_per_subject=4, rate=100.0,
              rest_range=(0.3, 1.6), random_state=0) -> ManipulationSet:
    """Three glue dots: a vertical descent onto each, a dwell while the glue flows.

    A nozzle tilted 15-25 degrees (per subject) starts above the part, visits the dots
    at ``(0, 0)``, ``(140, 90)`` and ``(260, -30)`` at ``z = 20`` in that order, each by
    a vertical descent from the subject's approach height (30-70 mm), dwells there
    while the glue flows, lifts vertically and hops to the next; the nozzle's yaw
    turns during the hops (0, 0.8 and -0.5 rad at the dots).  How long to dwell is
    each demonstrator's judgement: log-uniform in ``rest_range``, scaled per subject,
    so the dwells at one dot differ by up to 5x between demonstrations.

    Parameters
    ----------
    speeds : sequence of float, default (120, 170, 230)
        Mean speed (mm/s) of each subject along the path.
    demos_per_subject : int, default 4
    rate : float, default 100.0
    rest_range : (float, float), default (0.3, 1.6)
        Shortest and longest dwell (s).
    random_state : None, int or numpy.random.Generator, default 0

    Returns
    -------
    ManipulationSet
        6-D (``COLUMNS``); ``rests``: the three dwells; ``contacts``: the dots;
        ``obstacle``: None.
    """
    rest_range = _check_range(rest_range, "rest_range")

    def make(rng, style, habits, speed, subject):
        start = _NOZZLE_HOME + _clip_norm(rng.normal(0.0, 25.0, 3), 60.0)
        end = _NOZZLE_HOME + [420.0, -100.0, 0.0] + _clip_norm(rng.normal(0.0, 25.0, 3),
                                                               60.0)
        scatter = np.array([0.8, 0.8, 0.3])
        dots = _DOTS + _clip_norm(rng.normal(0.0, 1.0, (3, 3)) * scatter + habits["bias"],
                                  2.0)
        dots[:, 2] = _DOTS[:, 2] + np.clip(dots[:, 2] - _DOTS[:, 2], -0.8, 0.8)
        roll, pitch = np.pi + style["roll0"], style["pitch0"] + habits["tilt"]
        angles = [np.array([roll, pitch, y + rng.normal(0.0, 0.02)]) for y in _DOT_YAWS]
        a_start = np.array([roll, pitch, -0.4])
        pieces, rests, prev, a_prev = [], [], start, a_start
        for dot, a in zip(dots, angles):
            above = dot + [0.0, 0.0, habits["approach"] + rng.normal(0.0, 4.0)]
            via = [prev, above, dot] if prev is start else [prev, prev + [0, 0, 25.0],
                                                             above, dot]
            pieces.append(_move(_rounded_path(via, 30.0), speed, a_prev, a,
                                turn_until=0.7, pace=habits["pace"]))
            rests.append(len(pieces))
            pieces.append(_hold(dot, _rest(rng, habits, *rest_range), a))
            prev, a_prev = dot, a
        pieces.append(_move(_rounded_path([prev, prev + [0, 0, 40.0], end], 30.0), speed,
                            a_prev, a_start, pace=habits["pace"]))
        return pieces, rests, []

    nominal = [_NOZZLE_HOME, *[p for d in _DOTS for p in (d + [0, 0, 50.0], d)],
               _NOZZLE_HOME + [420.0, -100.0, 0.0]]
    return _make_set("glue_dots", make, speeds=speeds, demos_per_subject=demos_per_subject,
                     rate=rate, random_state=random_state, habits_fn=_glue_habits,
                     rest_points=list(_DOTS), hesitation_points=[], contacts=_DOTS,
                     obstacle=None, nominal_path=nominal)


#: The manipulation families by name (part of :data:`keytraj.datasets.TASK_FAMILIES`).
MANIPULATION_FAMILIES = {
    "pick_place": pick_and_place,
    "glue_dots": glue_dots,
    "hesitation": hesitation_task,
}
