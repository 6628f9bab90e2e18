"""keytraj.correspondence on hand-worked cases and properties (each function alone)."""
import numpy as np
import pytest

from keytraj import correspondence as corr
from keytraj import dtw as kdtw
from keytraj.correspondence import (
    average_progress,
    cluster_members,
    coarse_indices,
    dba_update,
    map_to_path,
    matched_frames,
    median_progress,
    refine_reference,
    select_key_frames,
    snap_to_turns,
    turning_frames,
    upsample_map,
)


def _is_warping_path(path, R, F):
    steps = np.diff(path, axis=0)
    return (tuple(path[0]) == (0, 0) and tuple(path[-1]) == (R - 1, F - 1)
            and all(tuple(s) in {(1, 0), (0, 1), (1, 1)} for s in steps))


# ------------------------------------------------------------------------ frame maps
def test_matched_frames_is_the_mean_matched_test_frame():
    assert matched_frames([[0, 0], [0, 1], [1, 2], [2, 2]], 3).tolist() == [0.0, 2.0, 2.0]
    # reference frame 1 matches test frames 1, 2 and 3: their mean, 2
    path = [[0, 0], [1, 1], [1, 2], [1, 3], [2, 4]]
    np.testing.assert_array_equal(matched_frames(path, 3), [0.0, 2.0, 4.0])


def test_coarse_indices_keep_the_last_frame():
    assert coarse_indices(10, 4).tolist() == [0, 4, 8, 9]
    assert coarse_indices(9, 4).tolist() == [0, 4, 8]
    assert coarse_indices(5, 1).tolist() == [0, 1, 2, 3, 4]


def test_upsample_map_by_hand():
    # coarse reference frames 0, 2, 4 matched to coarse test frames 0, 1, 2, which are
    # full test frames 0, 3, 6: full reference frames 0..4 -> 0, 1.5, 3, 4.5, 6
    out = upsample_map(np.array([0.0, 1.0, 2.0]), np.array([0, 2, 4]), np.array([0, 3, 6]), 5)
    np.testing.assert_allclose(out, [0.0, 1.5, 3.0, 4.5, 6.0])


def test_map_to_path_by_hand_and_valid():
    assert map_to_path(np.array([0.0, 2.0, 2.0]), 3).tolist() == [[0, 0], [1, 1], [1, 2],
                                                                  [2, 2]]
    # a jump of 3 frames: the diagonal step into the row, then along it
    assert map_to_path(np.array([0.0, 3.0, 3.0]), 4).tolist() == [[0, 0], [1, 1], [1, 2],
                                                                  [1, 3], [2, 3]]
    # a map that runs backwards is made non-decreasing; the ends are pinned
    p = map_to_path(np.array([0.4, 2.0, 1.0, 2.6]), 4)
    assert p.tolist() == [[0, 0], [1, 1], [1, 2], [2, 2], [3, 3]]
    rng = np.random.default_rng(0)
    for _ in range(5):
        R, F = rng.integers(3, 30, size=2)
        v = np.sort(rng.uniform(0, F - 1, R))
        path = map_to_path(v, F)
        assert _is_warping_path(path, R, F)


# ------------------------------------------------------------------------------ DBA
def test_dba_update_by_hand():
    x = np.array([[0.0], [10.0], [20.0]])
    y = np.array([[2.0], [4.0]])
    px = np.array([[0, 0], [0, 1], [1, 2]])
    py = np.array([[0, 0], [1, 1]])
    # frame 0: mean(0, 10, 2) = 4; frame 1: mean(20, 4) = 12
    np.testing.assert_allclose(dba_update([px, py], [x, y], 2), [[4.0], [12.0]])
    np.testing.assert_allclose(dba_update([px], [x], 2), [[5.0], [20.0]])


def _fake_align(costs):
    calls = []

    def align(ref, series):
        calls.append(ref.copy())
        c = costs[len(calls) - 1]
        return [(c, np.column_stack([np.arange(len(s)), np.arange(len(s))])) for s in series]

    return align, calls


def test_refine_reference_stops_and_keeps_the_better_reference():
    series = [np.array([[0.0], [2.0], [4.0]]), np.array([[2.0], [4.0], [6.0]])]
    ref = np.zeros((3, 1))
    # n_iter = 0: only the alignment
    align, calls = _fake_align([5.0])
    out, res, n = refine_reference(ref, series, align, n_iter=0)
    assert n == 0 and len(calls) == 1 and np.array_equal(out, ref)
    # total cost 2 x 10 -> 2 x 5 (kept) -> 2 x 6 (rises: not kept)
    align, calls = _fake_align([10.0, 5.0, 6.0])
    out, res, n = refine_reference(ref, series, align, n_iter=5)
    assert n == 1 and len(calls) == 3
    np.testing.assert_allclose(out, [[1.0], [3.0], [5.0]])   # the DBA mean of the series
    assert res[0][0] == 5.0
    # relative decrease below tol ends the updates (the update is still kept)
    align, calls = _fake_align([10.0, 5.0, 4.9999, 1.0])
    out, res, n = refine_reference(ref, series, align, n_iter=5, tol=1e-3)
    assert n == 2 and len(calls) == 3 and res[0][0] == 4.9999


def test_refine_reference_with_real_dtw_lowers_the_cost():
    t = np.linspace(0, 1, 80)
    series = [np.column_stack([np.exp(-((t - c) / 0.1) ** 2), t]) for c in (0.4, 0.5, 0.6)]

    def align(ref, ss):
        return [kdtw.dtw(ref, s, band=None) for s in ss]

    start = align(series[0], series)
    out, res, n = refine_reference(series[0], series, align, n_iter=3)
    assert n >= 1
    assert sum(c for c, _ in res) < sum(c for c, _ in start)


# --------------------------------------------------------------------------- timing
def test_average_progress_by_hand():
    v = [np.array([0.0, 1.0, 4.0]), np.array([0.0, 2.0, 2.0])]
    # 0/4, 1/4, 4/4 and 0/2, 2/2, 2/2: means 0, 0.625, 1
    np.testing.assert_allclose(average_progress(v, [5, 3]), [0.0, 0.625, 1.0])


def test_median_progress_on_diagonal_paths_is_the_identity_and_on_a_dwell_flat():
    R = 11
    diag = np.column_stack([np.arange(R), np.arange(R)])
    np.testing.assert_allclose(median_progress([diag] * 3, [R] * 3, R), np.linspace(0, 1, R),
                               atol=1e-8)
    # two of three demonstrations spend their first half on reference frame 0: the
    # median timing does too, so reference frame 1 comes at about half the time
    n = 21
    late = np.array([[0, v] for v in range(10)] + [[1 + k, 10 + k] for k in range(11)])
    even = map_to_path(np.linspace(0, n - 1, R), n)
    out = median_progress([late, late, even], [n, n, n], R)
    assert out[0] == 0.0 and out[-1] == 1.0 and np.all(np.diff(out) >= 0)
    assert out[1] == pytest.approx(0.5, abs=0.06)


# --------------------------------------------------------------------------- turns
def test_turning_frames_by_hand_and_speed_independent():
    assert turning_frames([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]], radius=1.0).tolist() == [2]
    assert turning_frames(np.column_stack([np.arange(20.0), np.zeros(20)]),
                          radius=2.0).size == 0
    # an L with the corner at (10, 0), sampled densely before and sparsely after
    a = np.column_stack([np.linspace(0, 10, 201), np.zeros(201)])
    b = np.column_stack([np.full(21, 10.0), np.linspace(0, 10, 21)])[1:]
    path = np.vstack([a, b])
    f = turning_frames(path, radius=1.0)
    assert f.tolist() == [200]
    # a gentle 30-degree bend is below the default 45 degrees
    c = np.column_stack([10 + np.linspace(0, 10, 50) * np.cos(np.pi / 6),
                         np.linspace(0, 10, 50) * np.sin(np.pi / 6)])[1:]
    assert turning_frames(np.vstack([a, c]), radius=1.0).size == 0
    assert turning_frames(np.vstack([a, c]), radius=1.0, min_angle=np.deg2rad(20)).size == 1
    assert turning_frames(path[:2], radius=1.0).size == 0
    # two corners, a 135-degree one and then a 90-degree one: each found once, at its
    # own frame (the sharper first corner must not stand in for the second)
    s = np.linspace(0, 1, 71)[1:]
    z = np.vstack([a[::2], np.column_stack([10 - 5 * s, 5 * s]),
                   np.column_stack([5 + 5 * s, 5 + 5 * s])])
    assert turning_frames(z, radius=1.0).tolist() == [100, 170]
    # a corner closer to the start than half the radius cannot be measured
    hook = np.vstack([[[0.0, 0.0]], np.column_stack([np.ones(41), np.linspace(0, 10, 41)])])
    assert turning_frames(hook, radius=4.0).size == 0
    assert turning_frames(hook, radius=1.0).tolist() == [1]
    assert turning_frames(path, radius=0.0).size == 0


def test_select_key_frames_by_hand():
    # turns 12 and 13 merge into 12.5; base 11 lies within min_separation / 2 = 2.5 of
    # it and is dropped, base 10 (exactly 2.5 away) is kept
    out = select_key_frames([11, 50], [12, 13, 80], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 12.5, 50, 80, 100])
    out = select_key_frames([10, 50], [12, 13, 80], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 10, 12.5, 50, 80, 100])
    # gaps over 30 frames get evenly spaced frames: 12.5 -> 50 is split in two
    out = select_key_frames([11, 50], [12, 13, 80], 101, min_separation=5, max_gap=30)
    np.testing.assert_allclose(out, [0, 12.5, 31.25, 50, 80, 100])
    # frames at or near the ends are not repeated; no turns keeps the base
    out = select_key_frames([0, 1, 40, 100], [], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 40, 100])
    # turns come before the base: a base frame next to a turn gives way to it
    out = select_key_frames([30, 31], [29.0, 29.5], 50, min_separation=4, max_gap=0)
    np.testing.assert_allclose(out, [0, 29.25, 49])


def test_snap_to_turns_by_hand():
    frames = np.array([[0, 3, 9]])
    u_of_v = [np.arange(10) * 0.5]          # demonstration frame v -> reference v / 2
    key = np.array([0.0, 2.0, 4.5])
    # the turn at frame 4 is at reference frame 2.0, key frame 1: its member becomes 4
    out = snap_to_turns(frames, [np.array([4])], u_of_v, key, window=0.6)
    assert out.tolist() == [[0, 4, 9]]
    assert frames.tolist() == [[0, 3, 9]]    # a copy
    # outside the window nothing moves; no turns, nothing moves
    assert snap_to_turns(frames, [np.array([7])], u_of_v, key, 0.6).tolist() == [[0, 3, 9]]
    assert snap_to_turns(frames, [np.zeros(0, int)], u_of_v, key, 5.0).tolist() == [[0, 3, 9]]
    # two turns, at reference frames 1.0 and 4.0: each key frame takes the nearer one
    # if within the window (4.5 is exactly 0.5 from 4.0, so the end snaps too)
    out = snap_to_turns(np.array([[0, 3, 5, 9]]), [np.array([2, 8])], u_of_v,
                        np.array([0.0, 1.2, 3.9, 4.5]), window=0.5)
    assert out.tolist() == [[0, 2, 8, 8]]
    out = snap_to_turns(np.array([[0, 3, 5, 9]]), [np.array([2, 8])], u_of_v,
                        np.array([0.0, 1.2, 3.9, 4.5]), window=0.4)
    assert out.tolist() == [[0, 2, 8, 9]]
    # three turns (reference frames 1.0, 2.5, 4.0): the last key frame finds the third
    out = snap_to_turns(frames, [np.array([2, 5, 8])], u_of_v, np.array([0.0, 2.5, 4.0]),
                        window=0.3)
    assert out.tolist() == [[0, 5, 8]]


def test_snap_to_turns_keeps_the_members_in_order():
    """A member snapped forward past the next, unsnapped one: the next follows it.

    The members come from the DTW map v(u), the window from u(v); where the two
    disagree, key frame 1 (reference 2.4) snaps to the turn at frame 5 (reference 2.5)
    while key frame 2 (reference 3.0, 0.5 away) keeps its frame 4.
    """
    u_of_v = [np.arange(10) * 0.5]
    out = snap_to_turns(np.array([[0, 3, 4, 9]]), [np.array([5])], u_of_v,
                        np.array([0.0, 2.4, 3.0, 4.5]), window=0.3)
    assert out.tolist() == [[0, 5, 5, 9]]
    assert np.all(np.diff(out, axis=1) >= 0)


def test_cluster_members_by_hand():
    x = np.arange(10.0)[:, None] * np.array([[1.0, -1.0]])
    v = [np.array([0.0, 4.4, 9.0])]
    frames, points = cluster_members([x], v, np.array([0.0, 0.5, 2.0]))
    # v at 0.5 is 2.2 -> frame 2
    assert frames.tolist() == [[0, 2, 9]]
    np.testing.assert_array_equal(points[0], x[[0, 2, 9]])


def test_cluster_members_round_to_the_nearest_frame():
    """v(0.75) = 2.7 and v(1.25) = 4.95 (linear between the reference frames): frames
    3 and 5, where truncation would give 2 and 4."""
    x = np.arange(10.0)[:, None]
    v = [np.array([0.0, 3.6, 9.0])]
    frames, points = cluster_members([x], v, np.array([0.75, 1.25, 2.0]))
    assert frames.tolist() == [[3, 5, 9]]
    np.testing.assert_array_equal(points[0, :, 0], [3.0, 5.0, 9.0])


# ------------------------------------------- survivors of a fresh sample (seed 3)
def test_refine_reference_stops_on_a_relative_decrease():
    # scripted total costs 100 -> 99.95 -> 99.9: the first update gains 0.05, below
    # tol * total = 0.1, so DBA stops after one update (an absolute or per-unit
    # threshold would go on)
    x = np.arange(5.0)[:, None]
    path = np.column_stack([np.arange(5), np.arange(5)])
    costs = iter([100.0, 99.95, 99.9, 99.85])

    def align(ref, series):
        return [(next(costs), path)]

    _, _, n_updates = corr.refine_reference(x, [x], align, n_iter=5, tol=1e-3)
    assert n_updates == 1


def test_turning_frames_of_a_one_dimensional_path():
    # a 1-D path that goes out and back turns by 180 degrees at its far end
    assert corr.turning_frames([0.0, 1.0, 2.0, 3.0, 2.0, 1.0, 0.0], radius=1.0).tolist() == [3]


def test_turning_frames_of_the_shortest_path_that_can_turn():
    # three frames are enough for one turn
    assert corr.turning_frames([[0, 0], [1, 0], [1, 1]], radius=1.0).tolist() == [1]


def test_key_frames_fill_gaps_below_one_frame():
    frames = corr.select_key_frames([], [], 5, min_separation=1.0, max_gap=0.5)
    np.testing.assert_allclose(frames, np.arange(0.0, 4.01, 0.5))
