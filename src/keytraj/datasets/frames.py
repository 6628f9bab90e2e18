"""Task families in moving frames, with known ground truth, for ``benchmarks/adaptation.py``.

Two 6-D, human-like families where the task belongs to frames that move from one
demonstration to the next:

* :func:`seam_task` -- a curved 3-D seam on a part whose pose changes per
  demonstration, followed with the tool tilted relative to the part (a work
  angle and a travel angle), approached from and left to a home pose;
* :func:`pick_place_task` -- a grasp at an object frame and a release at a place
  frame, the two moving independently, with the tool's yaw following each.

Conventions as :mod:`keytraj.datasets`: millimetres, radians, seconds; columns
``x, y, z, roll, pitch, yaw`` (angles wrapped into (-pi, pi] as a tracker gives
them; the tool points down, so roll lies near +-pi and wraps). Demonstrations are
made by subjects at different speeds (their own pace, jittered per segment and
per demonstration), with the subject's habits (a bias of the tool tilt and of the
path on the part) and band-limited tremor on positions and orientation, as in
:mod:`keytraj.datasets`. Demonstration m is made by subject m (M subjects, their
speeds cycling over ``speeds``): the habits are drawn around zero, so they are
noise around the task, and the mean of the demonstrations approaches the task
as M grows. The ground truth of a scene is the task itself: made without
noise or habits, at the subjects' mean speed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..adaptation import frames as _fr
from . import _common as _syn

__all__ = ["Scene", "GroundTruth", "FrameTask", "seam_task", "pick_place_task",
           "scene_poses", "FRAME_FAMILIES"]

COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")
_HOME_START = np.array([150.0, -450.0, 450.0])
_HOME_END = np.array([150.0, 450.0, 450.0])
_DOWN = np.diag([1.0, -1.0, -1.0])          # tool z pointing down, tool x along world x


@dataclass
class Scene:
    """A new situation: frame poses (4x4), the start and goal poses (4x4)."""

    frames: dict
    start: np.ndarray
    goal: np.ndarray
    label: str = ""


@dataclass
class GroundTruth:
    """The task done right in a scene.

    ``time`` (n,), ``position`` (n, 3), ``rotation`` (n, 3, 3); ``segments``:
    ``{name: (frame, first, last)}`` sample ranges that belong to a frame;
    ``key_poses``: ``{name: (frame, index)}`` samples that must be hit
    (grasp, release).
    """

    time: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    segments: dict = field(default_factory=dict)
    key_poses: dict = field(default_factory=dict)


@dataclass
class FrameTask:
    """Demonstrations, the frame poses they were made in, and the ground truth."""

    name: str
    demonstrations: list
    times: list
    columns: tuple
    frames: dict                       # name -> (M, 4, 4)
    subjects: np.ndarray
    truth: object                      # callable(Scene, habit) -> GroundTruth
    frame_ranges: dict                 # name -> (centre (3,), half-range (3,), yaw half-range)
    habits: np.ndarray = None          # (M, 2, 3): each subject's path bias (mm) and tilt (rad)
    home: tuple = (_HOME_START, _HOME_END)

    def ground_truth(self, scene: Scene, habit_of: int | None = None) -> GroundTruth:
        """The task done right in ``scene``.

        ``habit_of=M``: done instead with the mean habit (path bias and tool tilt)
        of the first M subjects, without their tremor or speed: what an exact
        average of those M demonstrations gives, the floor of any method that
        averages them.
        """
        habit = None if habit_of is None else self.habits[:int(habit_of)].mean(axis=0)
        return self.truth(scene, habit)


# ----------------------------------------------------------------------------- kernels
def _minjerk(tau):
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def _slerp(R0, R1, u):
    return R0 @ _fr.exp_so3(u[:, None] * _fr.log_so3(R0.T @ R1)[None])


def _line(p0, p1, R0, R1, bow=None):
    def seg(u):
        pos = p0 + (p1 - p0) * u[:, None]
        if bow is not None:
            pos = pos + bow * np.sin(np.pi * u)[:, None]
        return pos, _slerp(R0, R1, u)
    return seg


def _render(segments, durations, rate):
    """Samples (t, position, rotation, segment index) of consecutive segments."""
    bounds = np.concatenate([[0.0], np.cumsum(durations)])
    n = int(round(bounds[-1] * rate)) + 1
    t = np.arange(n) / rate
    t[-1] = min(t[-1], bounds[-1])
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(durations) - 1)
    pos = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    for s, fn in enumerate(segments):
        idx = np.flatnonzero(seg == s)
        if idx.size:
            u = _minjerk((t[idx] - bounds[s]) / durations[s])
            pos[idx], rot[idx] = fn(u)
    return t, pos, rot, seg


def _noisy(rng, t, pos, rot, style, rate):
    pos = pos + _syn._band_limited_noise(rng, t.size, 3, style["tremor"] * np.array(
        [1.0, 1.0, 0.7]), 3.0, rate)
    rot = rot @ _fr.exp_so3(_syn._band_limited_noise(rng, t.size, 3, np.deg2rad(0.3), 3.0,
                                                     rate))
    return pos, rot


def _as_columns(pos, rot):
    return np.ascontiguousarray(np.column_stack([pos, _fr.matrix_to_rpy(rot)]))


def _style(rng, speed):
    return {"tremor": rng.uniform(0.3, 0.7), "bias": rng.normal(0.0, 0.6, 3),
            "tilt": np.deg2rad(rng.normal(0.0, 1.5, 3)), "speed": speed}


def _random_pose(rng, centre, half, yaw_half, tilt_half=0.0):
    p = centre + rng.uniform(-1.0, 1.0, 3) * half
    rpy = np.array([rng.uniform(-tilt_half, tilt_half), rng.uniform(-tilt_half, tilt_half),
                    rng.uniform(-yaw_half, yaw_half)])
    return _fr.pose_matrix(p, _fr.rpy_to_matrix(np.deg2rad(rpy)))


def scene_poses(task: FrameTask, kind: str, n: int, random_state=0) -> list:
    """``n`` new scenes: ``kind="inside"`` the demonstrated range, ``"outside"`` beyond it.

    ``kind="mean"``: the centre of the demonstrated range (every scene the same).

    Inside: every frame drawn from the distribution the demonstrations were drawn
    from. Outside: every frame moved 300-400 mm beyond the edge of its
    demonstrated range (in x and y, a random direction) and turned 45-60 degrees
    beyond its demonstrated yaw range. The start and goal are the home poses
    (inside) or the home poses moved by 100-200 mm (outside).
    """
    if kind not in ("inside", "outside", "mean"):
        raise ValueError(f"kind should be 'inside', 'outside' or 'mean', got {kind!r}.")
    rng = np.random.default_rng([int(random_state), 0 if kind == "inside" else 1])
    out = []
    for k in range(n):
        frames = {}
        for name, (centre, half, yaw_half, tilt_half) in task.frame_ranges.items():
            if kind == "mean":
                frames[name] = _fr.pose_matrix(centre)
            elif kind == "inside":
                frames[name] = _random_pose(rng, centre, half, yaw_half, tilt_half)
            else:
                ang = rng.uniform(0, 2 * np.pi)
                direction = np.array([np.cos(ang), np.sin(ang), 0.0])
                # the edge of the box in that direction, then 300-400 mm further
                edge = np.min(np.where(np.abs(direction[:2]) > 1e-9,
                                       half[:2] / np.maximum(np.abs(direction[:2]), 1e-9),
                                       np.inf))
                p = centre + direction * (edge + rng.uniform(300.0, 400.0))
                yaw = np.sign(rng.uniform(-1, 1)) * (yaw_half + rng.uniform(45.0, 60.0))
                frames[name] = _fr.pose_matrix(p, _fr.rpy_to_matrix(np.deg2rad([0, 0, yaw])))
        s, g = task.home
        if kind == "outside":
            s = s + rng.normal(0, 1, 3) / np.sqrt(3) * rng.uniform(100, 200)
            g = g + rng.normal(0, 1, 3) / np.sqrt(3) * rng.uniform(100, 200)
        out.append(Scene(frames, _fr.pose_matrix(s, _DOWN), _fr.pose_matrix(g, _DOWN),
                         f"{kind}{k}"))
    return out


# ----------------------------------------------------------------------------- seam
def _seam_curve(u):
    """The seam in the part frame (mm) and its unit tangent, u in [0, 1]."""
    x = 320.0 * u - 160.0
    y = 45.0 * np.sin(2.0 * np.pi * u)
    z = 12.0 * (1.0 - np.cos(np.pi * u)) + 5.0            # 5 mm stand-off, a raised middle
    p = np.column_stack([x, y, z])
    dp = np.column_stack([np.full_like(u, 320.0), 90.0 * np.pi * np.cos(2 * np.pi * u),
                          12.0 * np.pi * np.sin(np.pi * u)])
    return p, dp / np.linalg.norm(dp, axis=1, keepdims=True)


def _seam_tool(u, tilt=None):
    """The tool orientation along the seam, in the part frame.

    z into the part, x along the seam, tilted by a 20 deg work angle (about the seam)
    and a 10 deg travel angle; ``tilt`` (3,) rotation vector added (default none).
    """
    tilt = np.zeros(3) if tilt is None else tilt
    _, tangent = _seam_curve(u)
    x = tangent.copy()
    x[:, 2] = 0.0
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = np.tile([0.0, 0.0, -1.0], (u.size, 1))
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=-1)
    work = _fr.exp_so3(np.array([np.deg2rad(20.0) + tilt[0], 0.0, 0.0]))
    travel = _fr.exp_so3(np.array([0.0, np.deg2rad(10.0) + tilt[1], tilt[2]]))
    return R @ work @ travel


def _seam_segments(part, start, goal, style, rng=None):
    """Segments and nominal durations (s) of the seam task in world coordinates."""
    bias, tilt = style.get("bias", np.zeros(3)), style.get("tilt", np.zeros(3))
    Rp, tp = part[:3, :3], part[:3, 3]

    def seam_world(u):
        p, _ = _seam_curve(u)
        return (p + bias) @ Rp.T + tp, Rp @ _seam_tool(u, tilt)

    p0, R0 = seam_world(np.array([0.0]))
    p1, R1 = seam_world(np.array([1.0]))
    up = Rp @ np.array([0.0, 0.0, 80.0])
    pre, post = p0[0] + up, p1[0] + up
    Rs, Rg = start[:3, :3], goal[:3, :3]
    bow_a = bow_e = None
    if rng is not None:
        bow_a = _syn._clip_norm(rng.normal(0.0, 20.0, 3), 50.0)
        bow_e = _syn._clip_norm(rng.normal(0.0, 20.0, 3), 50.0)
    segs = [_line(start[:3, 3], pre, Rs, R0[0], bow_a), _line(pre, p0[0], R0[0], R0[0]),
            seam_world, _line(p1[0], post, R1[0], R1[0]), _line(post, goal[:3, 3], R1[0], Rg,
                                                                 bow_e)]
    v = style["speed"]
    lengths = [np.linalg.norm(pre - start[:3, 3]), 80.0, 360.0, 80.0,
               np.linalg.norm(goal[:3, 3] - post)]
    factors = [2.5, 1.0, 0.5, 1.0, 2.5]            # the seam is followed slowly
    durations = [(length + 30.0) / (v * f) for length, f in zip(lengths, factors)]
    return segs, np.array(durations)


def seam_task(n_demos=8, *, speeds=(60.0, 85.0, 120.0), rate=100.0,
              random_state=0) -> FrameTask:
    """A seam on a part whose pose changes per demonstration (frame ``"part"``).

    The part lies around (600, 0, 0) mm, shifted up to +-120 mm in x and y, +-15 mm
    in z, turned up to +-25 deg about z and tilted up to +-5 deg. Subject m
    (speed ``speeds[m % len(speeds)]``, mm/s on the loose segments) approaches 80 mm above
    the seam's start, descends, follows the 330 mm seam at half that speed with
    the tool at a 20 deg work and 10 deg travel angle to the part, lifts and
    returns home.
    """
    root = _syn._root_seed(random_state)
    ranges = {"part": (np.array([600.0, 0.0, 0.0]), np.array([120.0, 120.0, 15.0]), 25.0,
                       5.0)}
    return _make(root, "seam", n_demos, speeds, rate, ranges, _seam_segments, _seam_truth)


def _habit_style(speed, habit):
    style = {"speed": speed}
    if habit is not None:
        style.update(bias=habit[0], tilt=habit[1])
    return style


def _seam_truth(scene, speed, habit=None):
    part = scene.frames["part"]
    segs, dur = _seam_segments(part, scene.start, scene.goal, _habit_style(speed, habit))
    t, pos, rot, seg = _render(segs, dur, 100.0)
    idx = np.flatnonzero(seg == 2)
    return GroundTruth(t, pos, rot, segments={"seam": ("part", int(idx[0]), int(idx[-1]))})


# ----------------------------------------------------------------------------- pick and place
def _pick_segments(pick, place, start, goal, style, rng=None):
    bias, tilt = style.get("bias", np.zeros(3)), style.get("tilt", np.zeros(3))
    Rtool = _DOWN @ _fr.exp_so3(tilt)

    def at(frame, z):
        return frame[:3, :3] @ (np.array([0.0, 0.0, z]) + bias) + frame[:3, 3]

    Rk, Rl = pick[:3, :3] @ Rtool, place[:3, :3] @ Rtool
    pre_k, grasp, lift = at(pick, 100.0), at(pick, 10.0), at(pick, 100.0)
    pre_l, release, up = at(place, 100.0), at(place, 15.0), at(place, 100.0)
    bows = [None] * 3
    if rng is not None:
        bows = [_syn._clip_norm(rng.normal(0.0, 20.0, 3), 50.0) for _ in range(3)]
    segs = [_line(start[:3, 3], pre_k, start[:3, :3], Rk, bows[0]), _line(pre_k, grasp, Rk, Rk),
            _line(grasp, grasp, Rk, Rk), _line(grasp, lift, Rk, Rk),
            _line(lift, pre_l, Rk, Rl, bows[1]), _line(pre_l, release, Rl, Rl),
            _line(release, release, Rl, Rl), _line(release, up, Rl, Rl),
            _line(up, goal[:3, 3], Rl, goal[:3, :3], bows[2])]
    v = style["speed"]
    pts = [start[:3, 3], pre_k, grasp, grasp, lift, pre_l, release, release, up, goal[:3, 3]]
    lengths = [np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])]
    factors = [2.0, 0.6, 1.0, 0.6, 2.0, 0.6, 1.0, 0.6, 2.0]
    durations = [(length + 30.0) / (v * f) for length, f in zip(lengths, factors)]
    durations[2] = durations[6] = 0.4                       # dwell at grasp and release
    return segs, np.array(durations)


def pick_place_task(n_demos=8, *, speeds=(80.0, 110.0, 150.0), rate=100.0,
                    random_state=0) -> FrameTask:
    """A pick at frame ``"pick"`` and a place at frame ``"place"``, moving independently.

    The object lies around (450, -250, 0) mm and the place around (450, 250, 0),
    each shifted up to +-100 mm in x and y and turned up to +-30 deg about z,
    independently per demonstration. The tool (pointing down, its yaw that of the
    frame) goes 100 mm above the object, down to 10 mm, rests 0.4 s, lifts,
    carries to 100 mm above the place, down to 15 mm, rests, lifts and returns.
    """
    root = _syn._root_seed(random_state)
    ranges = {"pick": (np.array([450.0, -250.0, 0.0]), np.array([100.0, 100.0, 0.0]), 30.0,
                       0.0),
              "place": (np.array([450.0, 250.0, 0.0]), np.array([100.0, 100.0, 0.0]), 30.0,
                        0.0)}

    def segments(frames, start, goal, style, rng=None):
        return _pick_segments(frames["pick"], frames["place"], start, goal, style, rng)

    return _make(root, "pick_place", n_demos, speeds, rate, ranges, segments, _pick_truth,
                 multi=True)


def _pick_truth(scene, speed, habit=None):
    segs, dur = _pick_segments(scene.frames["pick"], scene.frames["place"], scene.start,
                               scene.goal, _habit_style(speed, habit))
    t, pos, rot, seg = _render(segs, dur, 100.0)

    def span(s0, s1):
        idx = np.flatnonzero((seg >= s0) & (seg <= s1))
        return int(idx[0]), int(idx[-1])

    return GroundTruth(t, pos, rot,
                       segments={"pick": ("pick",) + span(1, 3),
                                 "place": ("place",) + span(5, 7)},
                       key_poses={"grasp": ("pick", int(np.flatnonzero(seg == 2)[0])),
                                  "release": ("place", int(np.flatnonzero(seg == 6)[0]))})


# ----------------------------------------------------------------------------- both
def _make(root, name, n_demos, speeds, rate, ranges, segments, truth, multi=False):
    demos, times, subjects, habits = [], [], [], []
    poses = {f: [] for f in ranges}
    for m in range(int(n_demos)):
        subject = m
        srng = _syn._stream(root, 11, subject)
        style = _style(srng, speeds[m % len(speeds)])
        rng = _syn._stream(root, 12, m)
        frames = {f: _random_pose(rng, *r) for f, r in ranges.items()}
        start = _fr.pose_matrix(_HOME_START + _syn._clip_norm(rng.normal(0, 25, 3), 60), _DOWN)
        goal = _fr.pose_matrix(_HOME_END + _syn._clip_norm(rng.normal(0, 25, 3), 60), _DOWN)
        st = dict(style, speed=style["speed"] * np.exp(rng.normal(0.0, 0.05)))
        segs, dur = segments(frames if multi else frames["part"], start, goal, st, rng)
        dur = dur * np.exp(rng.normal(0.0, 0.1, dur.size))      # phase jitter per segment
        t, pos, rot, _ = _render(segs, dur, rate)
        pos, rot = _noisy(rng, t, pos, rot, style, rate)
        demos.append(_as_columns(pos, rot))
        times.append(t)
        subjects.append(subject + 1)
        habits.append([style["bias"], style["tilt"]])
        for f in ranges:
            poses[f].append(frames[f])
    mean_speed = float(np.mean(speeds))
    return FrameTask(name, demos, times, COLUMNS, {f: np.stack(p) for f, p in poses.items()},
                     np.array(subjects), lambda scene, habit=None: truth(scene, mean_speed, habit),
                     ranges, np.array(habits))


#: The frame families by name.
FRAME_FAMILIES = {"seam": seam_task, "pick_place": pick_place_task}
