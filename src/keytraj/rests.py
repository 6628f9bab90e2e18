"""Shared rests: where most demonstrations hold still, the generalized trajectory stops.

A demonstrator who grasps a part, releases it or waits for glue to flow holds the
tool still for a while; a robot that executes the generalized trajectory must stop
there too (a gripper closing while the arm still moves drops the part).  The key
points and the smoothing spline of Section IV alone do not stop: the median timing
puts the clusters on either side of a rest and leaves the spline unconstrained
between them, where it creeps, sags below the contact or wobbles.

keytraj's default therefore finds the rests and holds them explicitly:

1. :func:`typical_speed` and :func:`detect_rests`: a rest of one demonstration is a
   run of at least ``min_duration`` seconds during which its speed (position
   columns) stays below ``rest_speed`` times the task's typical speed (the median
   demonstration's 75th-percentile speed);
2. :func:`match_rests`: rests of different demonstrations are the same rest when
   the correspondence DTW maps them onto overlapping stretches of the reference
   (widened to any rest of the reference itself they touch);
3. :func:`shared_rests`: a group is kept when more than ``rest_share`` of the
   demonstrations rest in it (a hesitation by one or a few is not); it is held at
   the geometric median of their rest positions (the mean of their orientations),
   for the median of their rest durations;
4. :func:`insert_rests`: the key-point times are moved apart so that every kept
   rest lasts its median duration in the generalized time, and the clusters inside
   it are left out of the spline, which then comes to a stop at the rest with zero
   velocity (:func:`keytraj.spline.fit_key_points` with ``holds``).

An orientation column is held with the position unless the demonstrations turn it
during the rest (a tool rotating in place, :func:`shared_rests`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Seconds before and after a stop over which clusters follow the demonstrations'
#: deceleration into it and acceleration out of it (:func:`approach_frames`).
APPROACH_WINDOW = 0.3

#: Rests of two demonstrations are at the same place when their mean positions are
#: closer than this fraction of the diagonal of the demonstrations' bounding box.
PLACE_RADIUS = 0.02

__all__ = ["Rest", "RestFit", "typical_speed", "frame_speed", "detect_rests",
           "match_rests", "shared_rests", "insert_rests", "find_rests",
           "place_rests", "approach_clusters", "PLACE_RADIUS", "APPROACH_WINDOW"]

@dataclass(frozen=True)
class Rest:
    """A rest of the generalized trajectory.

    Attributes
    ----------
    time : float
        Start (s) of the stop in the generalized trajectory.
    duration : float
        How long (s) it stays still: the median of the demonstrations' rest durations.
    position : ndarray (D,)
        The pose it holds (every column; see ``held``).
    n_demonstrations : int
        How many demonstrations rest there.
    held : ndarray (D,) bool
        The columns held still (the positions always; an angle column unless the
        demonstrations turn it during the rest).
    reference_frames : tuple of (float, float)
        Start and end of the rest on the correspondence reference (frames).
    durations : ndarray (n_demonstrations,)
        Each sharing demonstration's rest duration (s).
    """

    time: float
    duration: float
    position: np.ndarray
    n_demonstrations: int
    held: np.ndarray
    reference_frames: tuple
    durations: np.ndarray

    @property
    def end(self) -> float:
        """End (s) of the stop."""
        return self.time + self.duration

    def as_dict(self, columns=None) -> dict:
        """JSON-ready form.

        ``{"time", "duration", "end" (s), "position" {column: value},
        "n_demonstrations", "held" [column names held still]}``; the columns are
        named by ``columns`` (default ``"0"``, ``"1"``, ...).
        """
        names = ([str(c) for c in columns] if columns is not None
                 else [str(d) for d in range(self.position.size)])
        return {"time": float(self.time), "duration": float(self.duration),
                "end": float(self.end),
                "position": {c: float(v) for c, v in zip(names, self.position)},
                "n_demonstrations": int(self.n_demonstrations),
                "held": [c for c, h in zip(names, np.asarray(self.held, dtype=bool)) if h]}


# ----------------------------------------------------------------------------- detection
def frame_speed(x, dt: float, half_window: int = 1) -> np.ndarray:
    """Speed (units/s) of every frame of ``x`` (N, P).

    Its displacement over ``2 half_window`` frames, centred on it, divided by their
    duration.

    ``half_window = 1`` is the central difference.  A wider window averages a
    tremor out of the speed of a tool held still.  Near the ends the window is cut
    to the frames there; a single frame has speed 0.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if n < 2:
        return np.zeros(n)
    k = np.arange(n)
    hi = np.minimum(k + int(half_window), n - 1)
    lo = np.maximum(k - int(half_window), 0)
    return np.linalg.norm(x[hi] - x[lo], axis=1) / ((hi - lo) * float(dt))


def typical_speed(demonstrations, dt: float) -> float:
    """The task's typical speed: the median over demonstrations of their 75th-percentile speed.

    A percentile of the frame speeds rather than path length over duration, so that
    the rests themselves do not lower it (a task that rests half the time has the
    same typical speed as one that does not rest).

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, P)
        Position columns, sampled every ``dt`` seconds.
    dt : float

    Returns
    -------
    float
        Units per second; 0 when nothing moves.
    """
    return float(np.median([np.percentile(frame_speed(x, dt), 75.0)
                            for x in demonstrations]))


def _runs(mask) -> np.ndarray:
    """``(R, 2)`` start and stop (exclusive) of the runs of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask, dtype=np.int8), [0]]))
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)])


def detect_rests(x, dt: float, *, threshold: float, min_duration: float) -> np.ndarray:
    """The rests of one demonstration: runs of low speed lasting ``min_duration`` or more.

    1. A frame is slow when its speed over ``min_duration`` (its displacement
       between the frames ``min_duration / 2`` before and after it, divided by
       that time; :func:`frame_speed`) is below ``threshold``: a tool held still
       but trembling moves back and forth, not away.
    2. Slow runs separated by fewer than ``min_duration / 4`` seconds of faster
       frames are joined (a tremor spike does not split a rest); runs shorter than
       ``min_duration`` are dropped.
    3. Each rest is then measured: from the first to the last frame, within the
       run widened by ``min_duration / 2`` on both sides, whose frame-to-frame speed
       (central differences) is below ``max(threshold / 3, 2.5 s_med)``, where
       ``s_med`` is the median of that speed over the middle half of the run (the
       tremor of the tool held still).  The window of step 1 finds a rest; this step
       measures it where the tool is still, whatever its approach.

    Parameters
    ----------
    x : ndarray (N, P)
        Positions, sampled every ``dt`` seconds.
    dt : float
    threshold : float
        Speed (units/s).
    min_duration : float
        Seconds.

    Returns
    -------
    ndarray (R, 2) int
        ``[start, stop)`` frames of every rest, increasing.

    Examples
    --------
    >>> x = np.r_[np.arange(10.0), np.full(30, 10.0), 10 + np.arange(1, 11.0)][:, None]
    >>> detect_rests(x, 0.01, threshold=50.0, min_duration=0.2).tolist()
    [[11, 39]]

    (Frames 10 and 39 end and start the motion: their central-difference speed is half
    the motion's.)
    """
    half = max(1, int(round(0.5 * min_duration / dt)))
    slow = frame_speed(x, dt, half) < threshold
    runs = _runs(slow)
    if runs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    bridge = min_duration / 4.0 / dt
    joined = [list(runs[0])]
    for a, b in runs[1:]:
        if a - joined[-1][1] < bridge:
            joined[-1][1] = b
        else:
            joined.append([a, b])
    out = np.array(joined, dtype=np.int64)
    keep = (out[:, 1] - out[:, 0]) * dt >= min_duration - 1e-9
    out = out[keep].reshape(-1, 2)
    speed = frame_speed(x, dt)
    for r in out:
        lo, hi = max(0, r[0] - half), min(x.shape[0], r[1] + half)
        q = (r[1] - r[0]) // 4
        limit = max(threshold / 3.0, 2.5 * float(np.median(speed[r[0] + q:r[1] - q])))
        still = lo + np.flatnonzero(speed[lo:hi] < limit)
        if still.size:
            r[:] = still[0], still[-1] + 1
    return out


# ----------------------------------------------------------------------------- matching
def match_rests(rests, u_of_v, places, *, radius: float, tolerance: float,
                reference_rests=None) -> list[dict]:
    """Group the rests of different demonstrations that are one rest of the task.

    The rest ``[a, b)`` of demonstration m covers the reference frames
    ``[u_m(a), u_m(b - 1)]`` (widened to every rest of the reference it overlaps)
    and lies at its mean position, its place.

    1. Taken in reference order, a rest joins the last group whose cover overlaps
       its cover or lies less than ``tolerance`` reference frames from it, if the
       group's place (the median of its members' places) is within ``radius`` of its
       own; otherwise it starts a group.  A demonstration with several rests in one
       group (a stop, a twitch, a stop) keeps one rest spanning them.
    2. Two groups at the same place (within ``radius``) that share no demonstration
       are one rest, mapped onto disjoint stretches of the reference: within a rest
       the DTW path is arbitrary (every frame is at the same place), and around one
       it is poorly determined.  They are merged, the closest covers first.  Two
       visits of one place stay apart, since most demonstrations rest in both.

    Parameters
    ----------
    rests : list of ndarray (R_m, 2) int
        :func:`detect_rests` of every demonstration.
    u_of_v : list of ndarray (N_m,)
        Reference frame of every frame of every demonstration
        (:func:`keytraj.dtw.dtw_path_to_map`).
    places : list of ndarray (R_m, P)
        Where each rest is (its mean position).
    radius : float
        Position units.
    tolerance : float
        Reference frames.
    reference_rests : ndarray (R, 2) int, optional
        The rests of the reference itself.

    Returns
    -------
    list of dict
        In reference order; each ``{"members": {m: (a, b)}, "cover": (u0, u1)}``.
    """
    ref = (np.zeros((0, 2)) if reference_rests is None
           else np.asarray(reference_rests, dtype=float).reshape(-1, 2))
    items = []
    for m, (r, u, where) in enumerate(zip(rests, u_of_v, places)):
        for (a, b), place in zip(np.asarray(r).reshape(-1, 2), np.asarray(where)):
            lo, hi = float(u[a]), float(u[b - 1])
            for r0, r1 in ref:
                if lo <= r1 - 1 and hi >= r0:
                    lo, hi = min(lo, r0), max(hi, r1 - 1)
            items.append((lo, hi, m, int(a), int(b), np.asarray(place, dtype=float)))
    items.sort(key=lambda item: item[:5])

    def place_of(g):
        if g.get("place") is None:                  # the median, kept until a member joins
            g["place"] = np.median(g["places"], axis=0)
        return g["place"]

    groups = []
    for lo, hi, m, a, b, place in items:
        home = None
        for g in reversed(groups):
            if lo <= g["cover"][1] + tolerance and \
                    np.linalg.norm(place_of(g) - place) <= radius:
                home = g
                break
        if home is None:
            home = {"members": {}, "cover": (lo, hi), "places": []}
            groups.append(home)
        home["cover"] = (min(home["cover"][0], lo), max(home["cover"][1], hi))
        home["places"].append(place)
        home["place"] = None
        a0, b0 = home["members"].get(m, (a, b))
        home["members"][m] = (min(a0, a), max(b0, b))
    while True:
        pairs = [(max(g["cover"][0], h["cover"][0]) - min(g["cover"][1], h["cover"][1]),
                  i, j) for i, g in enumerate(groups) for j, h in enumerate(groups)
                 if i < j and not set(g["members"]) & set(h["members"])
                 and np.linalg.norm(place_of(g) - place_of(h)) <= radius]
        if not pairs:
            break
        _, i, j = min(pairs)
        g, h = groups[i], groups.pop(j)
        g["members"].update(h["members"])
        g["places"] += h["places"]
        g["place"] = None
        g["cover"] = (min(g["cover"][0], h["cover"][0]), max(g["cover"][1], h["cover"][1]))
    groups.sort(key=lambda g: g["cover"])
    return [{"members": g["members"], "cover": g["cover"]} for g in groups]


def _weiszfeld(points, n_iter=50, tol=1e-9):
    from .correspondence import geometric_median

    return geometric_median(np.asarray(points, dtype=float)[:, None, :], n_iter=n_iter,
                            tol=tol)[0]


def shared_rests(groups, demonstrations, u_of_v, *, dt: float, n_demonstrations: int,
                 share: float, position_columns, angle_columns, angle_tolerance: float,
                 threshold_ratio: float) -> list[dict]:
    """The groups most demonstrations rest in, and how to hold them.

    Parameters
    ----------
    groups : list of dict
        :func:`match_rests`.
    demonstrations : list of ndarray (N_m, D)
    u_of_v : list of ndarray (N_m,)
    dt : float
    n_demonstrations : int
        M.
    share : float
        A group is kept when more than ``share * M`` demonstrations rest in it.
    position_columns, angle_columns : ndarray of int
    angle_tolerance : float
        Radians: an angle column is held unless the sharing demonstrations turn it,
        in the median, by more than this plus ``threshold_ratio`` times its typical
        rate of turn over the rest.
    threshold_ratio : float
        The rest speed as a fraction of the typical speed.

    Returns
    -------
    list of dict
        ``{"duration", "position" (D,), "held" (D,) bool, "n", "durations",
        "reference_frames" (u0, u1), "spans" {m: (a, b)}}`` for every kept group, in
        reference order.
    """
    D = demonstrations[0].shape[1]
    pos = np.asarray(position_columns, dtype=np.int64)
    ang = np.asarray(angle_columns, dtype=np.int64)
    rate_of_turn = np.zeros(D)
    for c in ang:
        rate_of_turn[c] = np.median([np.abs(np.diff(x[:, c])).sum() / max((x.shape[0] - 1)
                                     * dt, dt) for x in demonstrations])
    kept = []
    for g in groups:
        members = g["members"]
        if len(members) <= share * n_demonstrations:
            continue
        spans = [(m, a, b) for m, (a, b) in sorted(members.items())]
        durations = np.array([(b - a) * dt for _, a, b in spans])
        means = np.array([demonstrations[m][a:b].mean(axis=0) for m, a, b in spans])
        position = means.mean(axis=0)
        if pos.size:
            position[pos] = _weiszfeld(means[:, pos])
        held = np.zeros(D, dtype=bool)
        held[pos] = True
        for c in ang:
            turn = np.median([abs(demonstrations[m][b - 1, c] - demonstrations[m][a, c])
                              for m, a, b in spans])
            held[c] = turn <= angle_tolerance + threshold_ratio * rate_of_turn[c] * float(
                np.median(durations))
        u0 = float(np.median([u_of_v[m][a] for m, a, _ in spans]))
        u1 = float(np.median([u_of_v[m][b - 1] for m, _, b in spans]))
        kept.append({"duration": float(np.median(durations)), "position": position,
                     "held": held, "n": len(members), "durations": durations,
                     "reference_frames": (u0, max(u0, u1)), "spans": dict(members)})
    return kept


# ----------------------------------------------------------------------------- timing
def insert_rests(key_frames, key_times, progress, duration: float, kept):
    """Give every kept rest its median duration in the generalized time.

    The generalized time of reference frame u is ``progress(u) * duration``, the
    demonstrations' median timing.  A rest covering reference frames ``[u0, u1]``
    spans ``[t0, t1]`` there, and smears: the median timing is a compromise of
    demonstrations that rest for different lengths.  The stop is centred on that
    span and lasts the median duration d of the demonstrations' rests; the
    difference ``d - (t1 - t0)`` is taken half from the motion before it (compressed
    or stretched linearly back to the previous stop, or the start) and half from the
    motion after it (shifted), so that the stop and the motion on both sides keep
    the median timing as closely as they can.  Key times inside ``[t0, t1]`` are
    mapped linearly onto the stop (the columns that are not held still fit them).

    Parameters
    ----------
    key_frames : ndarray (K,)
        Reference frames of the key-point clusters, increasing.
    key_times : ndarray (K,)
        Their generalized times (s), ``progress(key_frames) * duration``.
    progress : ndarray (L,)
        Normalised generalized time of every reference frame, non-decreasing.
    duration : float
        Seconds of the generalized trajectory before the rests are inserted.
    kept : list of dict
        :func:`shared_rests`, in reference order, with disjoint reference frames.

    Returns
    -------
    times : ndarray (K,)
        The moved key times, non-decreasing.
    starts : ndarray (G,)
        Start (s) of every rest in the generalized time.
    total : float
        The new duration (s).

    Examples
    --------
    >>> progress = np.linspace(0.0, 1.0, 11)          # 10 s over reference frames 0-10
    >>> rest = {"reference_frames": (4.0, 6.0), "duration": 4.0}
    >>> times, starts, total = insert_rests([0, 2, 5, 8, 10], [0, 2, 5, 8, 10], progress,
    ...                                     10.0, [rest])
    >>> np.round(times, 9).tolist(), starts.tolist(), total
    ([0.0, 1.5, 5.0, 9.0, 11.0], [3.0], 11.0)
    """
    old = np.asarray(key_times, dtype=float)
    key_frames = np.asarray(key_frames, dtype=float)
    frames = np.arange(len(progress), dtype=float)
    # breakpoints of the piecewise-linear map from the old times to the new ones
    src, dst, starts = [0.0], [0.0], []
    inside = np.zeros(old.size, dtype=bool)
    for r in kept:
        u0, u1 = r["reference_frames"]
        t0, t1 = np.interp([u0, u1], frames, progress) * duration
        d = r["duration"]
        shift = dst[-1] - src[-1]
        start = max(dst[-1], 0.5 * (t0 + t1) + shift - 0.5 * d)
        src += [t0, t1]
        dst += [start, start + d]
        starts.append(start)
        inside |= (key_frames >= u0) & (key_frames <= u1)
    src.append(duration)
    dst.append(duration + dst[-1] - src[-2])
    src, dst = np.asarray(src), np.asarray(dst)
    times = np.interp(old, src, dst)
    for r, start in zip(kept, starts):
        u0, u1 = r["reference_frames"]
        sel = (key_frames >= u0) & (key_frames <= u1)
        t0, t1 = np.interp([u0, u1], frames, progress) * duration
        frac = (np.clip((old[sel] - t0) / (t1 - t0), 0.0, 1.0) if t1 > t0
                else np.full(int(sel.sum()), 0.5))
        times[sel] = start + frac * r["duration"]
    return np.maximum.accumulate(times), np.asarray(starts, dtype=float), float(dst[-1])


@dataclass(frozen=True)
class RestFit:
    """What :func:`find_rests` found.

    Attributes
    ----------
    demonstration_rests : list of ndarray (R_m, 2) int
        ``[start, stop)`` frames of every rest of every demonstration.
    threshold : float
        The rest speed (units/s).
    kept : list of dict
        :func:`shared_rests`: the rests most demonstrations make, in order.
    u_of_v : list of ndarray (N_m,) or None
        The reference frame of every demonstration frame the rests were matched
        through (:func:`keytraj.dtw.dtw_path_to_map`); None when none was searched.
    """

    demonstration_rests: list
    threshold: float
    kept: list
    u_of_v: list | None = None


def find_rests(demonstrations, paths, reference, *, dt: float, position_columns,
               angle_columns, rest_speed: float, min_duration: float, share: float,
               angle_tolerance: float = np.deg2rad(1.0)) -> RestFit:
    """Steps 1-3 of the module notes, for the learner.

    Parameters
    ----------
    demonstrations : list of ndarray (N_m, D)
        The preprocessed demonstrations X_m.
    paths : list of ndarray (P_m, 2)
        Their warping paths against the correspondence reference.
    reference : ndarray (L, D)
        That reference (the DBA-refined X_y,warped), in data units.
    dt : float
        Seconds per frame.
    position_columns, angle_columns : ndarray of int
    rest_speed : float
        The rest speed as a fraction of :func:`typical_speed`; 0 finds no rests.
    min_duration : float
        Seconds.
    share : float
        A rest is kept when more than this fraction of the demonstrations make it.
    angle_tolerance : float, default 1 degree
        See :func:`shared_rests`.

    Returns
    -------
    RestFit
    """
    from . import dtw as _dtw

    pos = np.asarray(position_columns, dtype=np.int64)
    X = [x[:, pos] for x in demonstrations]
    threshold = rest_speed * typical_speed(X, dt)
    if not threshold > 0:
        return RestFit([np.zeros((0, 2), dtype=np.int64) for _ in X], 0.0, [])
    found = [detect_rests(x, dt, threshold=threshold, min_duration=min_duration) for x in X]
    u_of_v = [_dtw.dtw_path_to_map(p, x.shape[0]) for p, x in zip(paths, demonstrations)]
    ref_rests = detect_rests(np.asarray(reference)[:, pos], dt, threshold=threshold,
                             min_duration=min_duration)
    places = [np.array([x[a:b].mean(axis=0) for a, b in r]).reshape(-1, pos.size)
              for x, r in zip(X, found)]
    lo = np.min([x.min(axis=0) for x in X], axis=0)
    hi = np.max([x.max(axis=0) for x in X], axis=0)
    groups = match_rests(found, u_of_v, places,
                         radius=PLACE_RADIUS * float(np.linalg.norm(hi - lo)),
                         tolerance=2.0 * min_duration / dt, reference_rests=ref_rests)
    kept = shared_rests(groups, demonstrations, u_of_v, dt=dt,
                        n_demonstrations=len(demonstrations), share=share,
                        position_columns=pos, angle_columns=angle_columns,
                        angle_tolerance=angle_tolerance, threshold_ratio=rest_speed)
    return RestFit(found, float(threshold), kept, u_of_v)


def place_rests(kept, key_frames, key_times, progress, duration: float,
                rate: float | None = None):
    """Step 4: the stops in the generalized time (:func:`insert_rests`).

    With ``rate`` (Hz, of the generalized trajectory) and at least one stop, the
    motion after the last stop is stretched (by less than one sample) so that the
    total duration is a whole number of samples, ``n / rate``: the last sample then
    falls on the last key point, not before it.

    Returns
    -------
    rests : list of Rest
    key_times : ndarray (K,)
        The key-point times with the stops inserted.
    total : float
        The generalized duration (s) with the stops inserted.
    """
    times, starts, total = insert_rests(key_frames, key_times, progress, duration, kept)
    if rate is not None and kept:
        last = float(starts[-1]) + kept[-1]["duration"]
        new_total = np.ceil(total * rate - 1e-9) / rate
        if total > last and new_total > total:
            times = np.where(times > last,
                             last + (times - last) * ((new_total - last) / (total - last)),
                             times)
            total = float(new_total)
    rests = [Rest(float(t), r["duration"], r["position"], r["n"], r["held"],
                  r["reference_frames"], r["durations"]) for t, r in zip(starts, kept)]
    return rests, times, total


def approach_clusters(kept, rests, u_of_v, v_of_u, lengths, *, dt: float, window: float,
                      step: float, timing=None):
    """Clusters along the approach to every stop and the departure from it.

    Matched by the demonstrations' own time to their rest (step 5 of the module notes).

    Cluster ``k`` before a stop has, for every demonstration m sharing the rest, the
    frame ``k step`` seconds before m's own rest starts, and stands ``k step`` seconds
    before the stop (``k = 1 .. window / step``); after the stop, the same from the
    rest's end.  A demonstration that does not rest there gets the frame its warping
    path matches to the median of the sharing members' reference frames.

    Around a rest the DTW path is poorly determined (the tool creeps, every frame is
    at almost the same place), so clusters matched through the reference mix
    demonstrations that are a few millimetres and a tenth of a second apart in their
    approach: the spline then reaches the stop late, at speed, and brakes harder than
    any demonstration.  Matched by the time to the rest, the clusters are the
    demonstrations' deceleration itself.

    With ``timing``, the clusters' times are blended, linearly in ``lead / window``,
    from their time to the stop (at the stop) to the time the key points beyond the
    window give their reference frame (at the window's edge), so that the timing does
    not jump where the clusters matched through the reference take over.

    Parameters
    ----------
    kept : list of dict
        :func:`shared_rests`, with ``spans``.
    rests : list of Rest
        :func:`place_rests` of them (their times in the generalized time).
    u_of_v : list of ndarray (N_m,)
        Reference frame of every demonstration frame.
    v_of_u : list of ndarray (L,)
        Demonstration frame matched to every reference frame
        (:func:`keytraj.correspondence.matched_frames`).
    lengths : array_like (M,)
        N_m.
    dt : float
    window, step : float
        Seconds.
    timing : (ndarray (K,), ndarray (K,)), optional
        Reference frames and generalized times (s) of the other key points, increasing.

    Returns
    -------
    frames : ndarray (M, A) int
        The members, in time order.
    reference : ndarray (A,)
        Each cluster's reference frame (the median of its sharing members').
    times : ndarray (A,)
        Seconds, increasing.
    """
    M = len(lengths)
    lengths = np.asarray(lengths, dtype=np.int64)
    leads = np.arange(1, int(round(window / step)) + 1) * step
    cols, refs, times = [], [], []
    for r, rest in zip(kept, rests):
        ms = np.array(sorted(r["spans"]))
        for sign, edge, origin in ((-1, 0, rest.time), (1, 1, rest.end)):
            for lead in (leads[::-1] if sign < 0 else leads):
                col = np.empty(M, dtype=np.int64)
                own = np.array([r["spans"][m][edge] - edge for m in ms]) + sign * lead / dt
                col[ms] = np.clip(np.rint(own), 0, lengths[ms] - 1)
                u = float(np.median([u_of_v[m][col[m]] for m in ms]))
                grid = np.arange(v_of_u[0].size, dtype=float)
                for m in np.setdiff1d(np.arange(M), ms):
                    col[m] = int(np.clip(np.rint(np.interp(u, grid, v_of_u[m])), 0,
                                         lengths[m] - 1))
                cols.append(col)
                refs.append(u)
                own_time = origin + sign * lead
                if timing is not None:
                    edge_time = float(np.interp(u, *timing))
                    own_time += lead / window * (edge_time - own_time)
                times.append(own_time)
    if not cols:
        return np.zeros((M, 0), dtype=np.int64), np.zeros(0), np.zeros(0)
    order = np.argsort(times, kind="stable")
    return (np.stack(cols, axis=1)[:, order], np.asarray(refs)[order],
            np.asarray(times)[order])
