"""The consistency checks of keytraj.screening: each kind of bad demonstration is flagged,
with the right reason, and nothing else is; on the real peg recordings too."""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from keytraj._validation import KeytrajWarning
from keytraj.datasets import FAULT_KINDS, faulty_panel
from keytraj.io import Demonstration
from keytraj.screening import (
    repair_demonstrations,
    screen,
    shape_distances,
    shared_path_check,
    warn_if_paths_differ,
)

from .cases import as_demonstrations

KIND_REASONS = {
    "jerks": ("moderate", "jerk p99"),
    "glitch": ("moderate", "tracking glitch"),
    "swap": ("moderate", "jumps"),
    "stopped": ("moderate", "path length 0."),
    "mirrored": ("moderate", "DTW distance"),
    "reversed": ("moderate", "DTW distance"),
    "pause": ("moderate", "still for"),
    "scale": ("severe", "path length"),
    "offset": ("moderate", "away from where the others"),
}


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_kind_flags_the_right_demonstration_for_the_right_reason(kind):
    assert set(KIND_REASONS) == set(FAULT_KINDS)
    severity, words = KIND_REASONS[kind]
    fs = faulty_panel(kind, severity, random_state=3)
    s = fs.set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    bad = {res.sources[i] for i in fs.bad}
    assert set(res.reasons) == bad, res.reasons
    for src in bad:
        assert any(words in w for w in res.reasons[src]), res.reasons[src]
    if kind == "glitch":  # repairable: reported, not dropped
        assert res.outliers == [] and set(res.spikes) == bad
    else:
        assert set(res.outliers) == bad


@pytest.mark.parametrize("kind", ["clean", "tempo"])
def test_clean_and_tempo_sets_flag_nothing(kind):
    s = faulty_panel(kind, random_state=4).set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    assert res.outliers == [] and res.reasons == {}


def test_jerky_subject_by_group_gives_the_group_reason():
    fs = faulty_panel("jerks", random_state=5)
    s = fs.set
    res = screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)
    assert res.flagged == [str(fs.bad_subject)]
    for i in fs.bad:
        assert any(w.startswith(f"group {fs.bad_subject}: jerk p99")
                   for w in res.reasons[res.sources[i]])


def test_json_has_outliers_reasons_and_stats():
    fs = faulty_panel("stopped", "severe", n_subjects=3, demos_per_subject=2,
                      duration_scale=0.3, random_state=1)
    s = fs.set
    demos = as_demonstrations(s, "dir/p_{}.csv")
    doc = json.loads(json.dumps(screen(demos).to_dict()))
    bad = f"dir/p_{fs.bad[0]}.csv"
    assert doc["outliers"] == [bad]
    assert list(doc["reasons"]) == [bad]
    assert any(r.startswith("path ends") and r.endswith("away from where the others end")
               and " mm " in r for r in doc["reasons"][bad])
    st = doc["stats"][bad]
    for block in ("position", "orientation"):
        for q in ("speed", "acceleration", "jerk"):
            assert st[block][q]["median"] <= st[block][q]["p95"] <= st[block][q]["p99"]
    assert 0 < st["checks"]["path_length"]


def test_shape_distances_hand_worked():
    a = np.c_[np.linspace(0, 1, 11), np.zeros(11)]
    b = a + [0.0, 0.2]                      # the same path, 0.2 higher
    c = np.c_[np.linspace(0, 1, 21), np.zeros(21)]  # the same path, twice the samples
    d = shape_distances([a, b, c], n_points=11, scale=1.0)
    np.testing.assert_allclose(d[0, 1], 0.2 / 2)  # city-block 0.2 over 2 coordinates
    assert d[0, 2] == pytest.approx(0.0, abs=1e-12)


def test_peg_screen_flags_a1_to_a6_only(peg):
    files, demos = peg
    res = screen(demos)
    expected = [f for f in files if Path(f).stem in {f"data_demo_a_{k}" for k in range(1, 7)}]
    assert res.outliers == expected
    assert set(res.reasons) == set(expected)


def test_peg_shared_path_warning_is_one_line_naming_them(peg):
    files, demos = peg
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        named = warn_if_paths_differ(demos)
    msgs = [str(w.message) for w in rec if issubclass(w.category, KeytrajWarning)]
    assert len(msgs) == 1 and "\n" not in msgs[0]
    assert "do not share one path" in msgs[0]
    for k in range(1, 8):
        assert (f"data_demo_a_{k}.dat" in msgs[0]) == (k <= 6)
    assert "data_demo_b" not in msgs[0]
    assert named == [f for f in files if "_a_" in f and not f.endswith("a_7.dat")]
    consistent = [d for d in demos if d.source not in named]
    assert shared_path_check(consistent) == []


def _straight_paths(offset, units):
    """6 identical 0.5 m paths (an L: 0.4 m along x, then 0.1 m along y, at 20 mm/s)
    in ``units``; the last one is moved by ``offset`` (m) along z: its start and end
    are exactly ``offset`` from every other start and end."""
    k = 1000.0 if units == "mm" else 1.0
    t = np.arange(0, 25.0, 0.01)
    s = np.minimum(t * 0.02, 0.5)
    xyz = np.c_[np.minimum(s, 0.4), np.maximum(s - 0.4, 0.0), np.zeros_like(s)]
    demos = []
    for i in range(6):
        shift = [0.0, 0.0, offset if i == 5 else 0.0]
        demos.append(Demonstration(t, (xyz + shift) * k, ("x", "y", "z"), f"d{i}.csv",
                                   units))
    return demos


@pytest.mark.parametrize("units", ["m", "mm"])
def test_start_and_end_reasons_give_the_distance(units):
    """The reason states the distance itself, in mm, with its significant digits: 37.0 mm
    for paths 0.5 m long (a fraction 0.074 of the path length), whatever the units of
    the data; the cheap check before learning says the same."""
    res = screen(_straight_paths(0.037, units))
    why = res.reasons["d5.csv"]
    assert "path starts 37.0 mm away from where the others start" in why
    assert "path ends 37.0 mm away from where the others end" in why
    assert res.outliers == ["d5.csv"]
    (label, reason), = shared_path_check(_straight_paths(0.037, units))
    assert label == "d5.csv" and "path starts 37.0 mm away" in reason
    # from 1 m on: in metres for data in metres, in mm for data in mm
    res = screen(_straight_paths(1.25, units))
    far = "1.25 m" if units == "m" else "1250 mm"
    assert f"path starts {far} away from where the others start" in res.reasons["d5.csv"]


def test_reason_lengths_in_position_units_when_unknown():
    demos = [Demonstration(d.time, d.data, d.columns, d.source, None)
             for d in _straight_paths(0.037, "m")]
    why = screen(demos).reasons["d5.csv"]
    assert "path starts 0.0370 (position units) away from where the others start" in why


def test_peg_by_two_groups_says_one_thing(peg):
    """`keytraj screen peg/*.dat --group '_([ab])_'`: two groups cannot be compared, the
    per-demonstration checks still flag a_1 to a_6; the warning, the table and the
    result agree (and a run that did not drop them says they were learned from)."""
    from keytraj.screening import group_labels

    files, demos = peg
    with pytest.warns(KeytrajWarning) as rec:
        res = screen(demos, groups=group_labels(files, r"_([ab])_"))
    msgs = [str(w.message) for w in rec]
    assert len(msgs) == 1 and "nothing was flagged" not in msgs[0]
    assert "got 2 (a, b): no group is flagged for its motion; the 12 demonstrations are " \
           "still checked one by one" in msgs[0]
    expected = [f for f in files if Path(f).stem in {f"data_demo_a_{k}" for k in range(1, 7)}]
    assert res.flagged == [] and res.outliers == expected
    table = res.format_table()
    assert "not applied: 2 groups, it needs at least 3" in table
    assert ("flagged as inconsistent: " + ", ".join(expected)
            + " (by the per-demonstration checks)") in table
    assert res.format_outcome([])[1].startswith("dropped before learning: none (all 12 "
                                                "learned from, the 6 flagged included")


# ------------------------------------------------------------------------------ boundaries
def test_nearest_half_by_hand():
    """Each start's distance to the floor((M-1)/2)-th nearest other start (at least the
    nearest): M = 3, 4 -> the nearest, M = 5, 6 -> the 2nd nearest."""
    from keytraj.screening import path_measures

    def starts(xs):
        return [np.c_[[x, x + 1.0], [0.0, 0.0]] for x in xs]

    got = path_measures(starts([0.0, 1.0, 5.0]))["start"]
    np.testing.assert_allclose(got, [1.0, 1.0, 4.0])
    got = path_measures(starts([0.0, 1.0, 3.0, 10.0]))["start"]
    np.testing.assert_allclose(got, [1.0, 1.0, 2.0, 7.0])
    got = path_measures(starts([0.0, 1.0, 3.0, 6.0, 10.0]))["start"]
    np.testing.assert_allclose(got, [3.0, 2.0, 3.0, 4.0, 7.0])
    got = path_measures(starts([0.0, 1.0, 3.0, 6.0, 10.0, 11.0]))["start"]
    np.testing.assert_allclose(got, [3.0, 2.0, 3.0, 4.0, 4.0, 5.0])
    pm = path_measures(starts([0.0, 1.0, 3.0]))
    np.testing.assert_allclose(pm["path_length"], 1.0)
    assert pm["scale"] == 1.0


def test_check_values_by_hand():
    from keytraj.screening._checks import _check_values

    m = {"start": np.array([0.0, 0.5, 2.0]), "end": np.array([1.0, 1.0, 1.0]),
         "shape": np.array([0.0, 0.01, 0.1]), "path_length": np.array([1.0, 2.0, 4.0]),
         "scale": 2.0}
    np.testing.assert_allclose(_check_values("start", None, m), [1e-12, 0.25, 1.0])
    np.testing.assert_allclose(_check_values("end", None, m), [0.5, 0.5, 0.5])
    np.testing.assert_allclose(_check_values("shape", None, m), [1e-12, 0.01, 0.1])
    # half and twice the median length are as far: 2x either way
    np.testing.assert_allclose(_check_values("length", None, m), [2.0, 1.0, 2.0])
    per_demo = [{"pause": 0.0}, {"pause": 0.2}, {"pause": 0.05}]
    np.testing.assert_allclose(_check_values("pause", per_demo, m), [1e-12, 0.2, 0.05])


def test_longest_run_by_hand():
    from keytraj.screening._checks import _longest_run

    assert _longest_run(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)) == 3
    assert _longest_run(np.array([1, 1, 0, 1], bool)) == 2
    assert _longest_run(np.ones(5, bool)) == 5
    assert _longest_run(np.zeros(5, bool)) == 0


@pytest.mark.parametrize("check", ["start", "end"])
def test_check_limits_are_strict(check, monkeypatch):
    """A check flags a value above its floor and above min_ratio times the reference:
    exactly at either, not flagged; one ulp inside, flagged."""
    from keytraj.screening import _checks

    demos = _straight_paths(0.037, "m")
    value = screen(demos).check_scores[check]["values"][5]
    assert value == pytest.approx(0.074, rel=0.01)   # 37 mm over the (smoothed) 0.5 m
    ratio = screen(demos).check_scores[check]["ratio"][5]
    min_ratio, floor = _checks.CHECK_LIMITS[check]
    below = float(np.nextafter(value, 0.0))
    for limits, flagged in (((min_ratio, value), False), ((min_ratio, below), True),
                            ((ratio, floor), False),
                            ((float(np.nextafter(ratio, 0.0)), floor), True)):
        monkeypatch.setitem(_checks.CHECK_LIMITS, check, limits)
        assert screen(demos).check_scores[check]["flags"][5] is flagged, limits


def test_jerk_tail_at_speed_is_a_strict_limit(monkeypatch):
    from keytraj.screening import _checks

    fs = faulty_panel("jerks", "moderate", random_state=3)
    s = fs.set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    sc = res.check_scores["jerk_tail"]
    i = fs.bad[0]
    assert sc["flags"][i] and sc["at_speed"][i] > _checks.JERK_TAIL_AT_SPEED
    why = [w for w in res.reasons[res.sources[i]] if w.startswith("jerk p99")]
    assert why == [(f"jerk p99 {sc['values'][i]:.1f}x its median: {sc['ratio'][i]:.1f}x the "
                    f"median demonstration's, {sc['at_speed'][i]:.1f}x what demonstrations "
                    "at its speed show (intermittent jerks)")]
    for limit, flagged in ((sc["at_speed"][i], False),
                           (float(np.nextafter(sc["at_speed"][i], 0.0)), True)):
        monkeypatch.setattr(_checks, "JERK_TAIL_AT_SPEED", limit)
        again = screen(s.demonstrations, times=s.times, columns=s.columns)
        assert again.check_scores["jerk_tail"]["flags"][i] is flagged


def test_pause_and_jump_measures_by_hand():
    """A still period of 4.00 s in a 20 s demonstration: pause 0.2, 4.0 s; a one-frame
    jump of 30 mm on a path that moves 0.2 mm per frame: 30 mm, 150x the p95 step."""
    from keytraj.screening._checks import _demo_measures

    dt = 0.01
    t = np.arange(2000) * dt
    x = np.where(t < 8.0, t, np.where(t < 12.0, 8.0, t - 4.0)) * 20.0   # mm, 20 mm/s
    xyz = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    (d,) = _demo_measures([xyz], [xyz], dt, np.arange(3), np.array([], int), 0)
    assert d["pause_s"] == pytest.approx(4.0, abs=2 * dt)
    assert d["pause"] == pytest.approx(0.2, abs=0.002)
    jumped = xyz.copy()
    jumped[1000:, 1] += 30.0
    (d,) = _demo_measures([jumped], [jumped], dt, np.arange(3), np.array([], int), 0)
    assert d["max_jump"] == pytest.approx(30.0, rel=1e-9)
    assert d["jumps"] == pytest.approx(30.0 / 0.2, rel=1e-9)
    assert d["spike_frames"] == 0


def test_shared_path_check_needs_three_paths_of_two_samples():
    demos = _straight_paths(0.5, "m")
    assert shared_path_check(demos[3:]) != []
    assert shared_path_check(demos[4:]) == []
    short = demos[:5] + [Demonstration(np.arange(2.0), np.full((2, 3), np.nan),
                                       ("x", "y", "z"), "nan.csv", "m")]
    assert shared_path_check(short) == []


def test_paths_warning_counts_and_names():
    with pytest.warns(KeytrajWarning, match=r"do not share one path: 1 of 6 \(d5\.csv\) "
                                            r"start, end or run elsewhere"):
        assert warn_if_paths_differ(_straight_paths(0.037, "m")) == ["d5.csv"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_if_paths_differ(_straight_paths(0.0, "m")) == []


def test_glitch_reason_counts_the_frames():
    fs = faulty_panel("glitch", "moderate", random_state=3)
    s = fs.set
    res = screen(as_demonstrations(s, "g{}.csv"))
    for i in fs.bad:
        src = res.sources[i]
        n = res.demo_stats[src]["checks"]["spike_frames"]
        assert n > 0 and res.spikes[src] == n
        assert res.reasons[src][0].startswith(f"tracking glitch: {n} frames up to ")
        assert res.reasons[src][0].endswith(" mm off the path (repairable: learn "
                                            "--repair-spikes)")


def test_glitches_are_found_at_the_recording_rate():
    """A 400 Hz tracker's glitch of 1-3 samples: resampling at the 100 Hz learning rate
    would step over most of it, so glitches are found at the recording rate: the same
    frames as when screening at 400 Hz, every bad demonstration named."""
    fs = faulty_panel("glitch", "moderate", n_subjects=3, demos_per_subject=2,
                      duration_scale=0.3, rate=400.0, random_state=0)
    s = fs.set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    native = screen(s.demonstrations, times=s.times, columns=s.columns, learning_rate=None,
                    smoothing_window=40)
    assert res.rate == 100.0 and native.rate == 400.0
    bad = {res.sources[i] for i in fs.bad}
    assert set(res.spikes) == set(native.spikes) == bad
    assert res.spikes == native.spikes
    assert res.outliers == [] and set(res.reasons) == bad


def test_glitch_frames_map_onto_the_screening_rate():
    """The frames interpolated over at the screening rate are those a recording-rate
    spike frame falls on: at equal rates the spike frames themselves, at 400 -> 100 Hz
    the frame k / 4 for a spike frame k that is a multiple of 4, and none otherwise."""
    from keytraj.preprocessing import as_demonstration_arrays
    from keytraj.screening._screen import _glitches

    t = np.arange(4000) / 400.0
    x = np.c_[100 * np.sin(t), 100 * np.cos(t), 10 * t]
    spiky = x.copy()
    spiky[[1200, 2001], 0] += 60.0
    raw = as_demonstration_arrays([spiky, x, x], times=[t] * 3, columns=("x", "y", "z"))
    at_100 = [u[::4] for u in (spiky, x, x)]
    (frames, top, ratio, bad), clean, _ = _glitches(raw, None, at_100, 100.0, ("x", "y", "z"))
    assert frames == 2 and top == pytest.approx(60.0, rel=0.01) and ratio > 5.0
    assert np.flatnonzero(bad).tolist() == [300]
    assert clean == (0, 0.0, clean[2], None)
    (frames, _, _, bad), *_ = _glitches(raw, None, [spiky, x, x], 400.0, ("x", "y", "z"))
    assert frames == 2 and np.flatnonzero(bad).tolist() == [1200, 2001]


def test_pause_reason_gives_seconds_and_percent():
    """Six L paths at 20 mm/s; one holds still for 5.0 s in the middle (5 of its
    30 s, 17 %): the reason says how long, and which fraction of the demonstration."""
    demos = _straight_paths(0.0, "m")
    x = demos[5].data
    i = int(np.searchsorted(demos[5].time, 12.5))
    held = np.vstack([x[:i], np.repeat(x[i:i + 1], 500, axis=0), x[i:]])
    demos[5] = Demonstration(np.arange(held.shape[0]) * 0.01, held, demos[5].columns,
                             "d5.csv", "m")
    res = screen(demos)
    checks = res.demo_stats["d5.csv"]["checks"]
    assert checks["pause_s"] == pytest.approx(5.0, abs=0.1)
    assert checks["pause"] == pytest.approx(5.0 / 30.0, abs=0.005)
    ratio = res.check_scores["pause"]["ratio"][5]
    assert (f"still for {checks['pause_s']:.1f} s ({100 * checks['pause']:.0f} % of the "
            f"demonstration), {ratio:.1f}x the median") in res.reasons["d5.csv"]
    assert res.outliers == ["d5.csv"]


@pytest.mark.parametrize("rate", [100.0, 400.0])
def test_a_glitch_as_long_as_the_half_window_is_found(rate):
    """The running median spans SPIKE_HALF_WINDOW (0.04 s) each side, 4 frames at 100 Hz
    and 16 at 400 Hz: a glitch of 3 frames is found, its frames counted at the
    recording rate, by screen and by consistency_checks at its own rate (a window of
    one frame per side would keep it)."""
    from keytraj.screening import consistency_checks

    t = np.arange(0, 20.0, 1.0 / rate)
    base = np.c_[100 * np.sin(t), 100 * np.cos(t), 10 * t]
    n = 3
    demos = []
    for i in range(4):
        x = base.copy()
        if i == 2:
            x[len(t) // 2:len(t) // 2 + n] += [60.0, 0.0, 0.0]
        demos.append(Demonstration(t, x, ("x", "y", "z"), f"s{i}.csv", "mm"))
    res = screen(demos)
    assert set(res.spikes) == {"s2.csv"} and res.spikes["s2.csv"] == n
    uniform = [d.data for d in demos]
    *_, spikes = consistency_checks(uniform, uniform, 1.0 / rate, ("x", "y", "z"), units="mm",
                                    smoothing_window=0)
    assert spikes == [0, 0, n, 0]


def test_shared_path_check_takes_a_path_of_two_samples():
    far = Demonstration(np.arange(2.0), np.array([[0.0, 0.0, 2.0], [0.5, 0.0, 2.0]]),
                        ("x", "y", "z"), "two.csv", "m")
    (label, why), = shared_path_check(_straight_paths(0.0, "m")[:5] + [far])
    assert label == "two.csv" and "path starts 2.00 m away" in why


def test_warnings_point_at_the_caller():
    """Each warning is reported at the line that called the library (stacklevel)."""
    fs = faulty_panel("glitch", "severe", n_subjects=3, demos_per_subject=1,
                      duration_scale=0.3, random_state=2)
    with pytest.warns(KeytrajWarning) as rec:
        repair_demonstrations(as_demonstrations(fs.set, "d{}.csv"))
    with pytest.warns(KeytrajWarning) as rec2:
        warn_if_paths_differ(_straight_paths(0.037, "m"))
    s = fs.set
    with pytest.warns(KeytrajWarning) as rec3:
        screen(s.demonstrations[:2], times=s.times[:2], columns=s.columns)
    for r in (rec, rec2, rec3):
        assert [w.filename for w in r] == [__file__]


def test_jerk_tail_is_p99_over_the_median():
    from keytraj.screening._checks import _tail

    x = np.random.default_rng(4).lognormal(size=1000)
    assert _tail(x) == np.percentile(x, 99) / np.median(x)
    assert _tail(np.r_[np.zeros(60), np.ones(40)]) == 1.0 / np.finfo(float).tiny


def test_shape_reason_gives_the_distance_as_a_percentage():
    fs = faulty_panel("reversed", "moderate", random_state=3)
    s = fs.set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    i = fs.bad[0]
    value, ratio = (res.check_scores["shape"][k][i] for k in ("values", "ratio"))
    pct = f"{100 * value:.2g}" if value < 0.1 else f"{100 * value:.0f}"
    assert (f"DTW distance {ratio:.1f}x the median (does not follow the others' path: {pct} % "
            "of the path length)") in res.reasons[res.sources[i]]


def test_shape_distances_scale_and_points():
    a = np.c_[np.linspace(0, 1, 11), np.zeros(11)]
    b = a + [0.0, 0.2]
    one = shape_distances([a, b], n_points=11, scale=1.0)
    np.testing.assert_allclose(shape_distances([a, b], n_points=11, scale=2.0), one / 2)
    # by default the median path length (1.0 here) and 100 points
    np.testing.assert_allclose(shape_distances([a, b]), one)
    import inspect

    assert inspect.signature(shape_distances).parameters["n_points"].default == 100
    assert shape_distances([a, b], n_points=2, scale=1.0)[0, 1] == pytest.approx(0.1)
    with pytest.raises(ValueError, match=r"n_points=1 should be >= 2"):
        shape_distances([a, b], n_points=1)


def test_shared_path_check_names_plain_arrays_by_position():
    arrays = [np.asarray(d.data) for d in _straight_paths(0.5, "m")]
    (label, why), = shared_path_check(arrays)
    assert label == "demo 6" and "path starts 0.500 (position units) away" in why


def test_very_short_demonstrations_are_screened():
    """Demonstrations of 2 and 3 samples at the learning rate: no spike test below 3
    samples (a running median needs them), and no error."""
    t2, t3 = np.arange(2) / 100.0, np.arange(3) / 100.0
    demos = [np.c_[t2, t2], np.c_[t2, 2 * t2], np.c_[t3, t3], np.c_[t3, -t3]]
    res = screen(demos, times=[t2, t2, t3, t3])
    assert res.spikes == {} and len(res.demo_stats) == 4
    assert [res.demo_stats[s]["checks"]["spike_frames"] for s in res.sources] == [0] * 4
