"""keytraj.rests: rests found, matched across demonstrations and held (hand-worked cases,
then end to end on the manipulation families, whose holds are known).

Also here: the paper's preset, which holds no rest, pinned to its fitted trajectory on
a small synthetic set (the values of keytraj 0.2 before rests were kept), and the
manipulation families' own truth.
"""
import warnings

import numpy as np
import pytest

from keytraj import TrajectoryLearner
from keytraj.datasets import (
    MANIPULATION_FAMILIES,
    glue_dots,
    hesitation_task,
    painting_panel,
    pick_and_place,
)
from keytraj.rests import (
    detect_rests,
    find_rests,
    frame_speed,
    insert_rests,
    match_rests,
    shared_rests,
    typical_speed,
)


# ----------------------------------------------------------------------------- speed
def test_frame_speed_is_the_central_difference_then_a_wider_displacement():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    np.testing.assert_allclose(frame_speed(x, 0.01),
                               np.linalg.norm(np.gradient(x, 0.01, axis=0), axis=1))
    # half window 3: |x[n + 3] - x[n - 3]| / (6 dt); cut at the ends
    s = frame_speed(x, 0.01, 3)
    assert s[10] == pytest.approx(np.linalg.norm(x[13] - x[7]) / 0.06)
    assert s[0] == pytest.approx(np.linalg.norm(x[3] - x[0]) / 0.03)
    assert s[-1] == pytest.approx(np.linalg.norm(x[-1] - x[-4]) / 0.03)
    assert frame_speed(x[:1], 0.01).tolist() == [0.0]


def test_typical_speed_is_the_median_demonstrations_75th_percentile():
    # constant speeds 1, 2 and 10 (units per frame at dt = 0.5: 2, 4, 20 per second),
    # the second resting for half its frames: its 75th percentile is still 4
    line = [np.arange(40.0)[:, None] * v for v in (1.0, 2.0, 10.0)]
    line[1][20:] = line[1][20]
    assert typical_speed(line, 0.5) == pytest.approx(4.0)


# ---------------------------------------------------------------------------- detect
def _stop_and_go(rest_frames, dt=0.01, speed=100.0, before=50, after=50, tremor=None):
    """1-D: move at ``speed``, rest ``rest_frames``, move on."""
    a = np.arange(before) * speed * dt
    b = np.full(rest_frames, a[-1] + speed * dt)
    c = b[-1] + np.arange(1, after + 1) * speed * dt
    x = np.concatenate([a, b, c])[:, None]
    if tremor is not None:
        x[before:before + rest_frames, 0] += tremor
    return x


def test_detect_rests_by_hand():
    x = np.r_[np.arange(10.0), np.full(30, 10.0), 10 + np.arange(1, 11.0)][:, None]
    # frames 10 and 39 end and start the motion (half the motion's central difference)
    assert detect_rests(x, 0.01, threshold=50.0, min_duration=0.2).tolist() == [[11, 39]]
    # no rest in constant motion, nor in a rest shorter than min_duration
    assert detect_rests(np.arange(100.0)[:, None], 0.01, threshold=50.0,
                        min_duration=0.2).shape == (0, 2)
    short = _stop_and_go(12)
    assert detect_rests(short, 0.01, threshold=5.0, min_duration=0.2).shape == (0, 2)


def test_detect_rests_duration_boundary():
    # the slow run (windowed speed below the threshold) of a rest of R frames lasts
    # R - 2 half + 1... measured: the shortest rest kept at min_duration = 0.2 s
    lengths = {}
    for rest in range(25, 45):
        r = detect_rests(_stop_and_go(rest), 0.01, threshold=5.0, min_duration=0.2)
        lengths[rest] = r.tolist()
    kept = [k for k, v in lengths.items() if v]
    assert kept == list(range(kept[0], 45))
    # once found, a rest is measured where it is still: its own frames
    assert lengths[44] == [[51, 93]]


def test_detect_rests_is_not_split_by_tremor():
    # a 1 s rest trembling by 0.3 (units) at 3 Hz: its frame-to-frame speed reaches
    # 2 pi 3 0.3 = 5.7 / s, above a 5 / s threshold; over 0.2 s the tremor goes back and
    # forth, so the rest is found whole, and measured to within a tenth of a second
    t = np.arange(100) * 0.01
    x = _stop_and_go(100, tremor=0.3 * np.sin(2 * np.pi * 3 * t))
    assert frame_speed(x, 0.01)[60:140].max() > 5.0
    r = detect_rests(x, 0.01, threshold=5.0, min_duration=0.2)
    assert r.shape == (1, 2)
    assert abs(r[0, 0] - 50) <= 10 and abs(r[0, 1] - 150) <= 10


# ----------------------------------------------------------------------------- match
def _u(n, offset=0.0):
    return np.arange(n, dtype=float) + offset


def test_match_rests_joins_one_place_across_disjoint_reference_stretches():
    # demonstrations 0 and 1 rest at the same place, but their rests map onto disjoint
    # reference frames 40 apart (a reference that dwells there): one group; the
    # cover test alone (radius 0) keeps them apart
    rests = [np.array([[10, 30]]), np.array([[10, 30]])]
    u_of_v = [_u(100), _u(100, 60.0)]
    places = [np.array([[5.0, 5.0]]), np.array([[5.5, 5.0]])]
    groups = match_rests(rests, u_of_v, places, radius=2.0, tolerance=5.0)
    assert len(groups) == 1 and groups[0]["members"] == {0: (10, 30), 1: (10, 30)}
    assert groups[0]["cover"] == (10.0, 89.0)
    assert len(match_rests(rests, u_of_v, places, radius=0.0, tolerance=5.0)) == 2


def test_match_rests_keeps_two_visits_of_one_place_apart():
    # both demonstrations rest twice at the same place, at reference 10-30 and 60-80:
    # two groups (each demonstration rests in both, so they cannot merge)
    rests = [np.array([[10, 30], [60, 80]])] * 2
    places = [np.array([[0.0, 0.0], [0.0, 0.0]])] * 2
    groups = match_rests(rests, [_u(100), _u(100, 1.0)], places, radius=1.0,
                         tolerance=5.0)
    assert [sorted(g["members"]) for g in groups] == [[0, 1], [0, 1]]
    assert [g["members"][0] for g in groups] == [(10, 30), (60, 80)]


def test_match_rests_joins_a_twitch_within_one_rest():
    # demonstration 0 stops, twitches, stops again (two rests 5 reference frames apart
    # at one place): one rest spanning both; demonstration 1 rests once there
    rests = [np.array([[10, 30], [35, 50]]), np.array([[12, 48]])]
    places = [np.array([[0.0, 0.0], [0.2, 0.0]]), np.array([[0.1, 0.0]])]
    groups = match_rests(rests, [_u(100), _u(100)], places, radius=1.0, tolerance=8.0)
    assert len(groups) == 1 and groups[0]["members"] == {0: (10, 50), 1: (12, 48)}


def test_match_rests_widens_a_cover_to_the_reference_rest():
    # two rests at different places (10 apart, radius 1) that map into one rest of the
    # reference, frames 20-60, do not join by place, but their covers overlap
    rests = [np.array([[20, 25]]), np.array([[50, 55]])]
    places = [np.array([[0.0]]), np.array([[10.0]])]
    alone = match_rests(rests, [_u(100), _u(100)], places, radius=1.0, tolerance=0.0)
    assert len(alone) == 2
    widened = match_rests(rests, [_u(100), _u(100)], places, radius=1.0, tolerance=0.0,
                          reference_rests=np.array([[20, 61]]))
    assert [g["cover"] for g in widened] == [(20.0, 60.0), (20.0, 60.0)]


def _resting_demos(n_rest, n_demos=5, length=300, rest=(100, 160), turn=0.0):
    """``n_rest`` of ``n_demos`` rest at (10, 0) over ``rest``; angle column 2."""
    out = []
    for m in range(n_demos):
        s = np.linspace(0.0, 20.0, length)
        x = np.column_stack([s, np.zeros(length), np.linspace(0.0, 1.0, length)])
        if m < n_rest:
            a, b = rest
            x[a:b, 0] = x[a, 0]
            x[a:b, 2] = x[a, 2] + np.linspace(0.0, turn, b - a)
            x[b:, 0] = np.linspace(x[a, 0], 20.0, length - b)
        out.append(x)
    return out


def _groups(demos, dt=0.01):
    rests = [detect_rests(x[:, :2], dt, threshold=5.0, min_duration=0.2) for x in demos]
    u = [np.arange(x.shape[0], dtype=float) for x in demos]
    places = [np.array([x[a:b, :2].mean(axis=0) for a, b in r]).reshape(-1, 2)
              for x, r in zip(demos, rests)]
    return match_rests(rests, u, places, radius=1.0, tolerance=40.0), u


@pytest.mark.parametrize("n_rest, kept", [(3, 1), (2, 0), (5, 1)])
def test_shared_rests_keeps_what_more_than_half_make(n_rest, kept):
    demos = _resting_demos(n_rest)
    groups, u = _groups(demos)
    out = shared_rests(groups, demos, u, dt=0.01, n_demonstrations=5, share=0.5,
                       position_columns=[0, 1], angle_columns=[2],
                       angle_tolerance=np.deg2rad(1.0), threshold_ratio=0.03)
    assert len(out) == kept
    if kept:
        r = out[0]
        assert r["n"] == n_rest
        assert r["duration"] == pytest.approx(0.6, abs=0.03)
        np.testing.assert_allclose(r["position"][:2], [demos[0][100, 0], 0.0], atol=1e-9)
        assert r["held"].tolist() == [True, True, True]


def test_shared_rests_lets_an_angle_turn_that_turns_during_the_rest():
    # the tool rests in position but turns its angle column by 0.5 rad during the rest
    # (screwing): the positions are held, the angle is not; turning by less than a
    # degree is held
    for turn, held in ((0.5, False), (0.01, True)):
        demos = _resting_demos(5, turn=turn)
        groups, u = _groups(demos)
        out = shared_rests(groups, demos, u, dt=0.01, n_demonstrations=5, share=0.5,
                           position_columns=[0, 1], angle_columns=[2],
                           angle_tolerance=np.deg2rad(1.0), threshold_ratio=0.03)
        assert out[0]["held"].tolist() == [True, True, held]


# ---------------------------------------------------------------------------- timing
def test_insert_rests_by_hand():
    progress = np.linspace(0.0, 1.0, 11)             # reference frame u at time u (s)
    rest = {"reference_frames": (4.0, 6.0), "duration": 4.0}
    times, starts, total = insert_rests([0, 2, 5, 8, 10], [0, 2, 5, 8, 10], progress, 10.0,
                                        [rest])
    # span 4-6 smeared over 2 s; the stop, 4 s, is centred on it (3-7): the motion
    # before is compressed from 0-4 onto 0-3, the motion after shifted by 1 s
    np.testing.assert_allclose(times, [0.0, 1.5, 5.0, 9.0, 11.0])
    assert starts.tolist() == [3.0] and total == 11.0
    # two rests: the first adds 1 s after it (half of its 2 s extra); the second, span
    # 8-9 (7-8 s... now 9-10 s) with 1 s extra, starts 0.5 s early at 8.5 and adds 0.5 s
    second = {"reference_frames": (8.0, 9.0), "duration": 2.0}
    times, starts, total = insert_rests([0, 2, 5, 7, 8.5, 10], [0, 2, 5, 7, 8.5, 10],
                                        progress, 10.0, [rest, second])
    np.testing.assert_allclose(starts, [3.0, 8.5])
    assert total == pytest.approx(11.5)
    # 7 s lies halfway between the stops (6-8 s, now 7-8.5 s): 7.75 s; 8.5 s is the
    # middle of the second span, the middle of its stop 9.5 s
    np.testing.assert_allclose(times, [0.0, 1.5, 5.0, 7.75, 9.5, 11.5])
    # a stop shorter than its span stretches the motion before it instead
    short = {"reference_frames": (4.0, 6.0), "duration": 1.0}
    times, starts, total = insert_rests([0, 2, 8, 10], [0, 2, 8, 10], progress, 10.0, [short])
    assert starts.tolist() == [4.5] and total == 9.5
    np.testing.assert_allclose(times, [0.0, 2.25, 7.5, 9.5])


def test_place_rests_ends_on_a_whole_sample_after_the_last_stop():
    from keytraj.rests import place_rests

    progress = np.linspace(0.0, 1.0, 11)
    rest = {"reference_frames": (4.0, 6.0), "duration": 4.03, "position": np.zeros(1),
            "n": 3, "held": np.ones(1, dtype=bool), "durations": np.array([4.0, 4.03, 4.1])}
    rests, times, total = place_rests([rest], [0, 2, 5, 8, 10], [0, 2, 5, 8, 10], progress,
                                      10.0)
    # insert_rests' own, unrounded: half the 2.03 s extra before the stop, half after
    assert total == pytest.approx(11.015)
    rests, snapped, whole = place_rests([rest], [0, 2, 5, 8, 10], [0, 2, 5, 8, 10],
                                        progress, 10.0, rate=4.0)
    # 11.015 s up to 11.25 s = 45 samples of 0.25 s; only the motion after the stop
    # (it ends at 2.985 + 4.03 = 7.015 s) is stretched, by (11.25 - 7.015) / (11.015 - 7.015)
    assert whole == 45 / 4.0 and rests[0].time == pytest.approx(2.985)
    np.testing.assert_allclose(snapped[:3], times[:3])
    gain = (11.25 - 7.015) / (11.015 - 7.015)
    np.testing.assert_allclose(snapped[3:], 7.015 + (times[3:] - 7.015) * gain)
    assert snapped[-1] == pytest.approx(whole)


def test_find_rests_with_no_rest_speed_finds_nothing():
    demos = _resting_demos(5)
    path = np.column_stack([np.arange(300)] * 2)
    out = find_rests(demos, [path] * 5, demos[0], dt=0.01, position_columns=[0, 1],
                     angle_columns=[2], rest_speed=0.0, min_duration=0.2, share=0.5)
    assert out.kept == [] and out.threshold == 0.0
    assert all(r.shape == (0, 2) for r in out.demonstration_rests)
    # and with a rest speed, the rest 3 of 5 make (frames 100-160) is kept
    three = _resting_demos(3)
    out = find_rests(three, [path] * 5, three[0], dt=0.01, position_columns=[0, 1],
                     angle_columns=[2], rest_speed=0.05, min_duration=0.2, share=0.5)
    assert len(out.kept) == 1 and out.kept[0]["n"] == 3
    assert sorted(out.kept[0]["spans"]) == [0, 1, 2]


def test_approach_clusters_are_matched_by_the_time_to_the_rest():
    # two demonstrations rest at frames 100-160 and 50-80; the clusters 0.1 and 0.2 s
    # before and after take the frames 10 and 20 frames before and after each rest,
    # at 0.1 and 0.2 s from the stop (1.0-1.5 s)
    from keytraj.rests import Rest, approach_clusters
    kept = [{"spans": {0: (100, 160), 1: (50, 80)}}]
    rests = [Rest(1.0, 0.5, np.zeros(2), 2, np.ones(2, bool), (0.0, 1.0), np.zeros(2))]
    u = [np.arange(300.0), np.arange(300.0)]
    v = [np.arange(300.0), np.arange(300.0)]
    frames, ref, times = approach_clusters(kept, rests, u, v, [300, 300], dt=0.01,
                                           window=0.2, step=0.1)
    assert frames.tolist() == [[80, 90, 169, 179], [30, 40, 89, 99]]
    np.testing.assert_allclose(times, [0.8, 0.9, 1.6, 1.7])
    np.testing.assert_allclose(ref, [55.0, 65.0, 129.0, 139.0])     # medians of u
    # a third demonstration that does not rest takes its frame at the median reference
    frames, _, _ = approach_clusters(kept, rests, u + [np.arange(300.0) / 2],
                                     v + [np.arange(300.0) / 2], [300, 300, 300], dt=0.01,
                                     window=0.2, step=0.1)
    assert frames[2].tolist() == [28, 32, 64, 70]   # v = u / 2 at 55, 65, 129, 139 (rint)


# ------------------------------------------------------------- the learner, end to end
def _stop(traj, t, place, radius=5.0, speed=1.0):
    """Longest time (s) the trajectory stays below ``speed`` (mm/s) within ``radius``."""
    v = np.linalg.norm(np.gradient(traj[:, :3], t, axis=0), axis=1)
    ok = (v < speed) & (np.linalg.norm(traj[:, :3] - place, axis=1) < radius)
    edges = np.diff(np.r_[0, ok.astype(int), 0])
    runs = zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))
    return max((t[b - 1] - t[a] for a, b in runs), default=0.0)


def _fit(s, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TrajectoryLearner(**params).fit(s.demonstrations, times=s.times,
                                               columns=s.columns)


@pytest.fixture(scope="module", params=[("pick_place", 0), ("glue_dots", 2),
                                        ("hesitation", 1)])
def manipulation_fit(request):
    name, seed = request.param
    s = MANIPULATION_FAMILIES[name](random_state=seed)
    return s, _fit(s)


def test_every_shared_rest_is_a_true_stop_of_the_median_hold(manipulation_fit):
    s, m = manipulation_fit
    assert len(m.rests_) == len(s.rests)
    for truth, rest in zip(s.rests, m.rests_):
        stop = _stop(m.trajectory_, m.time_, truth.position)
        assert abs(stop / truth.median_duration - 1.0) <= 0.2, (stop, truth.median_duration)
        assert rest.n_demonstrations > 0.5 * len(s)
        np.testing.assert_allclose(rest.position[:3], truth.position, atol=2.0)
        # position and orientation: every column exactly still during the stop
        hold = (m.time_ >= rest.time) & (m.time_ <= rest.end)
        assert rest.held.all()
        assert np.ptp(m.trajectory_[hold], axis=0).max() == 0.0
        assert rest.duration == pytest.approx(np.median(rest.durations))


def test_a_hesitation_is_never_a_stop(manipulation_fit):
    s, m = manipulation_fit
    for h in s.hesitations:
        assert h.n_resting == 4                    # one subject of three
        assert _stop(m.trajectory_, m.time_, h.position, radius=10.0) < 0.02


def test_no_stop_without_rests_and_none_with_the_paper():
    s = pick_and_place(random_state=0, demos_per_subject=2)
    off = _fit(s, rest_speed=0.0)
    assert off.rests_ == [] and all(r.size == 0 for r in off.demonstration_rests_)
    assert _stop(off.trajectory_, off.time_, s.rests[0].position) < 0.1
    paper = _fit(s, preset="paper")
    assert paper.rests_ == [] and not hasattr(paper, "demonstration_rests_")


def test_rest_parameters_are_checked():
    s = pick_and_place(random_state=0, demos_per_subject=1)
    for bad, match in (({"rest_speed": 1.5}, "rest_speed"), ({"rest_speed": -0.1}, "rest_speed"),
                       ({"rest_duration": 0.0}, "rest_duration"),
                       ({"rest_share": 1.0}, "rest_share"),
                       ({"corner_weight": 0.5}, "corner_weight")):
        with pytest.raises(ValueError, match=match):
            TrajectoryLearner(**bad).fit(s.demonstrations, times=s.times, columns=s.columns)


def test_rests_survive_save_and_load_and_old_files_load_without(tmp_path):
    s = pick_and_place(random_state=1, demos_per_subject=2)
    m = _fit(s)
    path = m.save(tmp_path / "m.npz")
    back = TrajectoryLearner.load(path)
    assert len(back.rests_) == len(m.rests_) == 2
    for a, b in zip(m.rests_, back.rests_):
        assert a.as_dict(m.columns_) == b.as_dict(back.columns_)
        np.testing.assert_array_equal(a.held, b.held)
        np.testing.assert_array_equal(a.durations, b.durations)
        assert a.reference_frames == b.reference_frames
    np.testing.assert_array_equal(back.corner_clusters_, m.corner_clusters_)
    # a file of keytraj before rests: no rests.* arrays
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if not k.startswith("rests.")}
    old = tmp_path / "old.npz"
    np.savez(old, **arrays)
    assert TrajectoryLearner.load(old).rests_ == []
    # a broken rests table names the array
    arrays["rests.time"] = np.zeros(3)
    arrays.update({k: z for k, z in np.load(path).items() if k.startswith("rests.")
                   and k != "rests.time"})
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    from keytraj import InputError
    with pytest.raises(InputError, match="rests"):
        TrajectoryLearner.load(bad)


# --------------------------------------------------------- the paper's preset, pinned
#: sha1 of ``trajectory_.tobytes()`` of the paper preset on ``painting_panel(random_state=1,
#: duration_scale=0.3)`` with keytraj 0.2 (commit 8458ae1, before rests and corners),
#: on x86-64 Linux with numpy 2.4 and numba 0.68.  The bytes may differ in the last bit on
#: another BLAS or CPU; the values below hold everywhere.
#: rows 0, 279, 559, 838, 1118, 1397, 1677 of that trajectory (1678 x 6).
PAPER_ROWS = np.array([
    [-1.4937167409667487e+02, 4.3847513372193305e+02, 2.6497650357085109e+02,
     -2.4743302063096773e-02, 9.2626527168890374e-03, 3.1389356626457086e+00],
    [4.9997515574986255e+02, 3.2689680867332544e+02, 2.9492663183254674e+01,
     1.6352571636422470e-02, 4.9606724023669698e-03, 3.1406895641001853e+00],
    [-1.2907335707620784e+00, 2.1493282822898930e+01, 2.9982912804533647e+01,
     -7.0073356688094626e-02, -4.7516438547744152e-03, 3.1452507513077621e+00],
    [4.4922495083608806e+02, 2.8133681718742451e+02, 2.9634506573725428e+01,
     -4.1350211727215133e-03, -4.7635322507524475e-03, 3.1422604054409931e+00],
    [3.6041109122071589e+02, 1.7626199620317846e+02, 2.9825347058905514e+01,
     -3.6961343872197898e-02, 5.8303928938783951e-02, 3.2375714980958867e+00],
    [7.7993429267443076e+01, 5.5407664099176820e+01, 2.9270855737341606e+01,
     -4.0573928454881655e-02, 2.9077216752634819e-02, 3.1926893576533262e+00],
    [-1.5283640463699123e+02, 4.3490496197579540e+02, 2.6323308798681973e+02,
     -3.3588176026605916e-02, -5.4594992713065628e-03, 3.1361412518954879e+00]])


def test_the_paper_preset_is_unchanged():
    s = painting_panel(random_state=1, duration_scale=0.3)
    m = _fit(s, preset="paper")
    assert m.trajectory_.shape == (1678, 6)
    rows = np.linspace(0, 1677, 7).astype(int)
    # a change of the pipeline moves these by far more than rounding: the data span
    # 650 mm, and a last-bit difference of the HMM or the spline moves them by < 1e-9
    np.testing.assert_allclose(m.trajectory_[rows], PAPER_ROWS, rtol=0, atol=1e-9 * 650)


# -------------------------------------------------------- the manipulation families
@pytest.mark.parametrize("name", sorted(MANIPULATION_FAMILIES))
def test_manipulation_truth_holds_in_the_demonstrations(name):
    s = MANIPULATION_FAMILIES[name](random_state=4)
    assert len(s) == 12 and s.columns == ("x", "y", "z", "roll", "pitch", "yaw")
    for m, (d, t) in enumerate(zip(s.demonstrations, s.times)):
        v = np.linalg.norm(np.gradient(d[:, :3], t, axis=0), axis=1)
        # (the hesitating subject aims from a different height each time: 5 mm std)
        for r, near in [(r, 2.5) for r in s.rests] + [(h, 15.0) for h in s.hesitations]:
            if not np.isfinite(r.durations[m]):
                continue
            hold = (t >= r.starts[m]) & (t <= r.starts[m] + r.durations[m])
            # held still (a trembling hand in contact: below 5 mm/s, the measure
            # of a rest) at the place; the orientation still too
            assert np.median(v[hold]) < 5.0
            assert np.linalg.norm(d[hold, :3] - r.position, axis=1).max() < near
            ang = np.unwrap(d[hold, 3:], axis=0)
            assert np.ptp(ang, axis=0).max() < np.deg2rad(1.0)
        if s.obstacle is not None:
            lo, hi = s.obstacle
            inside = np.all((d[:, :3] > lo) & (d[:, :3] < hi), axis=1)
            assert not inside.any()
        # nothing goes more than 1.5 mm below a contact
        for c in s.contacts:
            near = np.linalg.norm(d[:, :2] - c[:2], axis=1) < 10.0
            assert d[near, 2].min() > c[2] - 1.5
    for r in s.rests:
        assert r.n_resting == 12
        assert 0.2 < r.median_duration < 2.0


def test_manipulation_families_are_deterministic_and_checked():
    a, b = glue_dots(random_state=3), glue_dots(random_state=3)
    for x, y in zip(a.demonstrations, b.demonstrations):
        np.testing.assert_array_equal(x, y)
    h = hesitation_task(random_state=0)
    assert h.hesitations[0].n_resting == 4
    assert np.isfinite(h.hesitations[0].durations[:4]).all()        # subject 1 only
    assert not np.isfinite(h.hesitations[0].durations[4:]).any()
    with pytest.raises(ValueError, match="grasp_rest"):
        pick_and_place(grasp_rest=(0.5, 0.2))
    with pytest.raises(TypeError, match="rest_range"):
        glue_dots(rest_range=0.5)
    with pytest.raises(ValueError, match="speeds"):
        pick_and_place(speeds=())
