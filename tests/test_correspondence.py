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
    fill_time_gaps,
    group_turns,
    select_key_frames,
    snap_to_places,
    thin_in_time,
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
    # the corners 12 and 13 are both kept (distinct corners, however close); base 11
    # lies within min_separation / 2 = 2.5 of corner 13... of 12 and is dropped, base
    # 10 (exactly 2.5 from 12.5? no: from 12, 2.0) likewise; base 9.5 is kept
    out = select_key_frames([11, 50], [12, 13, 80], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 12, 13, 50, 80, 100])
    out = select_key_frames([9.5, 9.4, 50], [12, 13, 80], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 9.5, 12, 13, 50, 80, 100])
    # gaps over 30 frames get evenly spaced frames: 13 -> 50 is split in two
    out = select_key_frames([11, 50], [12, 13, 80], 101, min_separation=5, max_gap=30)
    np.testing.assert_allclose(out, [0, 12, 13, 31.5, 50, 80, 100])
    # frames at or near the ends are not repeated; no corners keeps the base
    out = select_key_frames([0, 1, 40, 100], [], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 40, 100])
    # a corner closer than min_separation / 2 to an end is left to the end: 2.5 is kept,
    # 2.4 and 98.6 are not
    out = select_key_frames([], [2.4, 2.5, 98.6], 101, min_separation=5, max_gap=0)
    np.testing.assert_allclose(out, [0, 2.5, 100])
    # corners come before the base: a base frame next to a corner gives way to it
    out = select_key_frames([30, 31], [29.0, 29.5], 50, min_separation=4, max_gap=0)
    np.testing.assert_allclose(out, [0, 29, 29.5, 49])


def _two_corner_demo(n_before, n_step, n_after, y0=0.0, step=20.0, x_end=100.0):
    """A stroke along x to x_end, a step down of ``step`` along y, a stroke back."""
    a = np.column_stack([np.linspace(0.0, x_end, n_before), np.full(n_before, y0)])
    b = np.column_stack([np.full(n_step, x_end), y0 - np.linspace(0.0, step, n_step)])[1:]
    c = np.column_stack([x_end - np.linspace(0.0, x_end, n_after), np.full(n_after,
                                                                            y0 - step)])[1:]
    return np.vstack([a, b, c])


def test_group_turns_tells_interleaved_corners_apart_by_place():
    # the stroke end (100, 0) and the step's foot (100, -20) of three demonstrations map
    # onto interleaved reference frames (the reference crosses the step in a few
    # frames): by reference frame alone demonstration 2's stroke end (u = 53) would go
    # with the others' feet (u = 51, 52); by place every corner gets its own turns
    X = [_two_corner_demo(51, 21, 51), _two_corner_demo(61, 11, 41),
         _two_corner_demo(41, 31, 51)]
    turns = [turning_frames(x, radius=3.0) for x in X]
    ends = [np.flatnonzero(np.all(np.isclose(x, [100.0, 0.0]), axis=1))[0] for x in X]
    feet = [np.flatnonzero(np.all(np.isclose(x, [100.0, -20.0]), axis=1))[0] for x in X]
    assert [t.tolist() for t in turns] == [[e, f] for e, f in zip(ends, feet)]
    # reference frames: stroke ends at 50, 50, 53; feet at 51, 52, 54
    u_of_v = []
    for x, e, f, ue, uf in zip(X, ends, feet, (50, 50, 53), (51, 52, 54)):
        v = np.arange(x.shape[0], dtype=float)
        u_of_v.append(np.interp(v, [0, e, f, x.shape[0] - 1], [0, ue, uf, 120]))
    groups = group_turns(turns, u_of_v, X, radius=6.0, tolerance=10.0)
    assert [sorted(g["members"].items()) for g in groups] == [
        [(m, int(e)) for m, e in enumerate(ends)], [(m, int(f)) for m, f in enumerate(feet)]]
    np.testing.assert_allclose(groups[0]["place"], [100.0, 0.0])
    np.testing.assert_allclose(groups[1]["place"], [100.0, -20.0])
    assert groups[0]["frame"] == 50.0 and groups[1]["frame"] == 52.0   # medians


def test_group_turns_merges_a_corner_the_reference_dwells_at():
    # two demonstrations turn at (100, 0); their turns map 300 reference frames apart,
    # far beyond 2 tolerance, but the reference stays at the corner in between: one
    # corner.  With a reference that leaves the corner in between: two groups.
    X = [_two_corner_demo(51, 21, 51)] * 2
    turns = [turning_frames(x, radius=3.0)[:1] for x in X]
    u_of_v = [np.arange(X[0].shape[0]) + 0.0, np.arange(X[0].shape[0]) + 300.0]
    still = np.tile([100.0, 0.0], (500, 1))
    groups = group_turns(turns, u_of_v, X, radius=6.0, tolerance=10.0, reference=still)
    assert len(groups) == 1 and sorted(groups[0]["members"]) == [0, 1]
    away = still.copy()
    away[200] = [0.0, 0.0]
    assert len(group_turns(turns, u_of_v, X, radius=6.0, tolerance=10.0,
                           reference=away)) == 2
    assert len(group_turns(turns, u_of_v, X, radius=6.0, tolerance=10.0)) == 2


def test_group_turns_joins_a_late_turn_within_twice_the_tolerance():
    # demonstration 1's alignment puts its foot (u = 45) 15 frames before the others'
    # feet (60, 61): it starts a group of its own, which then joins theirs (same place,
    # no member in common, 15 <= 2 tolerance); with a tolerance of 7 it stays apart,
    # before the stroke ends, against demonstration 1's own order, and is taken out
    X = [_two_corner_demo(51, 21, 51)] * 3
    turns = [turning_frames(x, radius=3.0) for x in X]
    e, f = turns[0]
    u_of_v = [np.interp(np.arange(X[0].shape[0]), [0, e, f, 120], [0, ue, uf, 150])
              for ue, uf in ((50, 60), (40, 45), (50, 61))]
    groups = group_turns(turns, u_of_v, X, radius=6.0, tolerance=7.5)
    assert [sorted(g["members"].items()) for g in groups] == [
        [(0, e), (1, e), (2, e)], [(0, f), (1, f), (2, f)]]
    groups = group_turns(turns, u_of_v, X, radius=6.0, tolerance=7.0)
    assert [sorted(g["members"].items()) for g in groups] == [
        [(0, e), (1, e), (2, e)], [(0, f), (2, f)]]


def test_group_turns_keeps_each_demonstrations_turns_in_its_own_order():
    # demonstration 1's stroke end maps to u = 70, after everybody's feet (60, 60, 72):
    # alone, 20 frames from the others' ends (beyond 2 tolerance), it would make a group
    # after the feet, against demonstration 1's own order (end before foot); step 3
    # takes it out, and demonstration 1 is left without a turn at the stroke end
    X = [_two_corner_demo(51, 21, 51)] * 3
    turns = [turning_frames(x, radius=3.0) for x in X]
    e, f = turns[0]
    u_of_v = [np.interp(np.arange(X[0].shape[0]), [0, e, f, 120], [0, ue, uf, 150])
              for ue, uf in ((50, 60), (70, 72), (50, 60))]
    groups = group_turns(turns, u_of_v, X, radius=6.0, tolerance=8.0)
    assert [sorted(g["members"].items()) for g in groups] == [
        [(0, e), (2, e)], [(0, f), (1, f), (2, f)]]


def test_snap_to_places_by_hand():
    x = np.column_stack([np.arange(10.0), np.zeros(10)])
    u = np.arange(10.0)
    groups = [{"members": {0: 4}, "place": np.array([4.0, 0.0]), "frame": 4.0},
              {"members": {}, "place": np.array([7.2, 1.0]), "frame": 6.0}]
    frames = np.array([[0, 3, 5, 9], [0, 3, 5, 9]])
    out = snap_to_places(frames, [1, 2], groups, [u, u], [x, x], np.array([0, 4, 6, 9.0]),
                         window=1.5)
    # demonstration 0: its own turn (4) for group 0; demonstration 1 is no member of
    # group 0: its frame nearest (4, 0) within reference frames 2.5-5.5 is 4; group 1:
    # the frame nearest (7.2, 1) within 4.5-7.5, frame 7
    assert out.tolist() == [[0, 4, 7, 9], [0, 4, 7, 9]]
    assert frames.tolist() == [[0, 3, 5, 9], [0, 3, 5, 9]]       # a copy
    # the window limits the search: within 1 frame of 6 the nearest is 7 again, within
    # 0.5 it is 6
    out = snap_to_places(frames, [2], groups[1:], [u, u], [x, x], np.array([0, 4, 6, 9.0]),
                         window=0.5)
    assert out[:, 2].tolist() == [6, 6]


def test_fill_time_gaps_by_hand():
    progress = np.r_[0.0, 0.1, 0.9, 1.0]
    np.testing.assert_allclose(fill_time_gaps(np.array([0.0, 1, 2, 3]), progress, 10.0, 2.0),
                               [0, 1, 1.25, 1.5, 1.75, 2, 3])
    # a gap of exactly max_gap is not split; 0 disables
    np.testing.assert_allclose(fill_time_gaps(np.array([0.0, 1, 2, 3]), progress, 10.0, 8.0),
                               [0, 1, 2, 3])
    np.testing.assert_allclose(fill_time_gaps(np.array([0.0, 3]), progress, 10.0, 0.0),
                               [0, 3])
    # where progress jumps between two frames, the added frames lie between them
    jump = np.r_[0.0, 0.1, 0.1, 0.9, 1.0]
    out = fill_time_gaps(np.array([0.0, 1, 3, 4]), jump, 10.0, 2.0)
    assert out.tolist()[:2] == [0.0, 1.0] and np.all(np.diff(out) > 0)
    assert np.all((out[2:-2] > 2) & (out[2:-2] < 3))


def test_thin_in_time_keeps_the_ends_and_the_corners_first():
    times = np.array([0.0, 0.01, 0.02, 0.5, 0.51, 0.549, 1.0])
    corner = np.array([False, False, True, False, False, False, False])
    assert thin_in_time(times, corner, 0.05).tolist() == [True, False, True, True, False,
                                                          False, True]
    # exactly min_gap apart is kept
    assert thin_in_time(np.array([0.0, 0.05, 0.1]), np.zeros(3, bool), 0.05).all()


def test_turning_frames_sees_a_corner_where_the_tool_trembles_at_rest():
    # an L whose corner is held for 100 frames with a 0.1-unit scribble: measured by arc
    # length, the scribble hides the corner (the points a radius of arc away are
    # within the scribble); measured by distance, the corner is found, inside the dwell
    rng = np.random.default_rng(0)
    a = np.column_stack([np.linspace(0, 10, 101), np.zeros(101)])
    dwell = np.array([10.0, 0.0]) + rng.normal(0.0, 0.1, (100, 2))
    b = np.column_stack([np.full(100, 10.0), np.linspace(0, 10, 101)[1:]])
    f = turning_frames(np.vstack([a, dwell, b]), radius=1.0)
    assert f.size == 1 and 100 <= f[0] <= 201


def test_snap_to_places_keeps_the_members_in_order():
    """A member snapped forward past the next, unsnapped one: the next follows it.

    Key frame 1 (reference 2.4) is a corner whose member is the demonstration's own
    turn at frame 5, past key frame 2's frame 4 (from the DTW map): frame 2 becomes 5
    too, so every demonstration's members stay in time order.
    """
    x = np.column_stack([np.arange(10.0), np.zeros(10)])
    u_of_v = [np.arange(10) * 0.5]
    group = {"members": {0: 5}, "frame": 2.4, "place": x[5]}
    out = snap_to_places(np.array([[0, 3, 4, 9]]), np.array([1]), [group], u_of_v, [x],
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


def test_with_clusters_replaces_and_orders_by_time():
    x = np.arange(20.0)[:, None] * np.ones((1, 2))
    c = corr.Correspondence(
        reference_refined=x, refine_updates=0, stride=1, costs=np.zeros(1), paths=[],
        state_key_times=np.zeros((1, 2)), key_frames=np.array([0.0, 5.0, 10.0, 19.0]),
        turn_frames=np.zeros(0), frames=np.array([[0, 5, 10, 19]]),
        points=x[[0, 5, 10, 19]][None], times=np.array([[0.0, 0.5, 1.0, 1.9]]),
        progress=np.linspace(0, 1, 20), corners=np.array([False, True, False, False]))
    out = corr.with_clusters(c, [x], np.array([[8, 3]]), np.array([8.0, 3.0]),
                             np.array([0.8, 0.7]), np.array([False, False, True, False]))
    # cluster 10 dropped; the new ones (times 0.7, 0.8) go in time order; a member never
    # runs back behind the one before it (3 after 5 becomes 5)
    np.testing.assert_allclose(out.times[0], [0.0, 0.5, 0.7, 0.8, 1.9])
    assert out.frames.tolist() == [[0, 5, 5, 8, 19]]
    assert out.key_frames.tolist() == [0.0, 5.0, 5.0, 8.0, 19.0]
    assert out.corners.tolist() == [False, True, False, False, False]
    np.testing.assert_array_equal(out.points[0], x[[0, 5, 5, 8, 19]])


def _corner_demo(sharp, offset, n=301):
    """(0, 0) -> (100, 0) -> (100, 100) mm over 3 s, shifted by ``offset`` (mm) across
    the path: ``sharp``, two minimum-jerk strokes that stop at the corner (a painter
    turning there); otherwise one minimum-jerk sweep round a 25 mm fillet."""
    tau = np.linspace(0.0, 1.0, n)
    mj = lambda u: 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5   # noqa: E731
    if sharp:
        a, b = mj(np.clip(2 * tau, 0, 1)), mj(np.clip(2 * tau - 1, 0, 1))
        X = np.column_stack([100.0 * a, 100.0 * b])
    else:
        r = 25.0
        straight = 100.0 - r
        arc = 0.5 * np.pi * r
        s = (2 * straight + arc) * mj(tau)
        phi = np.clip((s - straight) / r, 0.0, 0.5 * np.pi)
        x = np.where(s <= straight, s, straight + r * np.sin(phi))
        y = np.where(s <= straight, 0.0, r * (1 - np.cos(phi)))
        after = s > straight + arc
        X = np.column_stack([np.where(after, 100.0, x),
                             np.where(after, r + (s - straight - arc), y)])
    return X + [offset, -offset], np.linspace(0.0, 3.0, n)


@pytest.mark.parametrize("n_sharp, corner", [(1, False), (4, True)])
def test_a_corner_is_one_most_demonstrations_turn_at(n_sharp, corner):
    """Five demonstrations pass one corner of the task; those that turn sharply there
    make it a corner cluster only when they are more than half (CORNER_SHARE): one
    demonstrator's sharp corner does not pull the others onto it."""
    import warnings

    from keytraj import TrajectoryLearner

    demos, times = [], []
    for m in range(5):
        X, t = _corner_demo(m < n_sharp, 0.4 * (m - 2))
        demos.append(X)
        times.append(t)
    assert corr.CORNER_SHARE == 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = TrajectoryLearner(n_clusters=16, min_frames_per_symbol=50).fit(
            demos, times=times, columns=("x", "y"))
    # every sharp demonstration's own turn is found, and only theirs
    turns = [corr.turning_frames(x, radius=0.01 * np.hypot(100, 100),
                                 min_angle=np.deg2rad(45.0)) for x in model.demonstrations_]
    assert [t.size > 0 for t in turns] == [m < n_sharp for m in range(5)]
    assert bool(model.corner_clusters_.any()) is corner
    if corner:
        # the corner cluster stands at the sharp demonstrations' corner (within their
        # +-0.8 mm offsets), not on the smooth one's arc 7 mm inside it
        j = np.flatnonzero(model.corner_clusters_)
        dist = np.linalg.norm(model.cluster_centers_[j] - [100.0, 0.0], axis=1)
        assert dist.min() < 2.0


def _chord_neighbours_reference(x, radius):
    """The NumPy search of the chord neighbours, every frame one step at a time."""
    n = x.shape[0]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    idx, out = np.arange(n), []
    for step, start in ((-1, np.searchsorted(s, s - radius, side="right") - 1),
                        (1, np.searchsorted(s, s + radius, side="left"))):
        k = np.clip(start, 0, n - 1)
        end = 0 if step < 0 else n - 1
        short = (np.linalg.norm(x[k] - x, axis=1) < radius) & (k != end)
        while short.any():
            i = idx[short]
            k[i] += step
            short[i] = (np.linalg.norm(x[k[i]] - x[i], axis=1) < radius) & (k[i] != end)
        out.append(k)
    return out


@pytest.mark.parametrize("seed", range(20))
def test_chord_neighbours_kernel_matches_the_stepwise_search(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    P = int(rng.integers(1, 4))
    x = np.cumsum(rng.normal(size=(n, P)) * rng.uniform(0.01, 1.0, size=(n, 1)), axis=0)
    x[n // 3:n // 2] = x[n // 3] + rng.normal(size=(n // 2 - n // 3, P)) * 0.01  # a dwell
    radius = float(rng.uniform(0.05, 5.0))
    a, b, valid = corr._chord_neighbours(x, radius)
    ra, rb = _chord_neighbours_reference(x, radius)
    np.testing.assert_array_equal(a, ra)
    np.testing.assert_array_equal(b, rb)
    d = np.linalg.norm
    np.testing.assert_array_equal(valid, (d(x[a] - x, axis=1) >= radius)
                                  & (d(x[b] - x, axis=1) >= radius))
