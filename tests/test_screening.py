"""Tests for keytraj.screening (Section V-A, Figs. 5 and 10)."""
import json

import numpy as np
import pytest
from scipy.stats import median_abs_deviation

from keytraj._validation import KeytrajWarning
from keytraj.io import Demonstration
from keytraj.screening import (
    QUANTITIES,
    derivative_magnitudes,
    group_labels,
    motion_statistics,
    robust_outliers,
    screen,
)
from keytraj.datasets import painting_panel


@pytest.fixture(scope="module")
def jerky_set():
    return painting_panel(n_subjects=4, jerky_subjects=(4,), duration_scale=0.3,
                          random_state=0)


@pytest.fixture(scope="module")
def jerky_demos(jerky_set):
    """The set as Demonstration objects with file-like sources."""
    s = jerky_set
    counts = {}
    demos = []
    for t, x, subj in zip(s.times, s.demonstrations, s.subjects):
        counts[subj] = counts.get(subj, 0) + 1
        demos.append(Demonstration(time=t, data=x, columns=s.columns,
                                   source=f"data/panel_s{subj}_d{counts[subj]}.csv"))
    return demos


# ----------------------------------------------------------------------------- derivatives
def _reference_gradient(x, h):
    """np.gradient's default scheme written out: central inside, one-sided at the ends."""
    g = np.empty_like(x)
    g[0] = (x[1] - x[0]) / h
    g[-1] = (x[-1] - x[-2]) / h
    for n in range(1, len(x) - 1):
        g[n] = (x[n + 1] - x[n - 1]) / (2 * h)
    return g


def test_derivative_magnitudes_match_written_out_differences():
    rng = np.random.default_rng(3)
    X = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    h = 0.01
    out = derivative_magnitudes(X, h)
    d = X
    for q in QUANTITIES:
        d = _reference_gradient(d, h)
        np.testing.assert_allclose(out[q], np.linalg.norm(d, axis=1), rtol=1e-12)


def test_derivative_magnitudes_hand_worked():
    t = np.arange(0, 1.0001, 0.01)
    # 3-4-5 straight line at constant speed: |v| = 5, |a| = |j| = 0
    out = derivative_magnitudes(np.c_[3 * t, 4 * t], 0.01)
    np.testing.assert_allclose(out["speed"], 5.0)
    np.testing.assert_allclose(out["acceleration"], 0.0, atol=1e-9)
    # x = t^2: |a| = 2 exactly at interior samples away from the ends
    out = derivative_magnitudes(t[:, None] ** 2, 0.01)
    np.testing.assert_allclose(out["acceleration"][2:-2], 2.0, rtol=1e-9)


def test_derivative_magnitudes_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 2 rows"):
        derivative_magnitudes(np.zeros((1, 3)), 0.01)
    with pytest.raises(ValueError, match="dt=0.0 should be > 0"):
        derivative_magnitudes(np.zeros((5, 3)), 0.0)


def test_motion_statistics_use_the_learners_preprocessing(jerky_set):
    """The samples are the derivatives of exactly what TrajectoryLearner learns from."""
    from keytraj.learner import TrajectoryLearner
    from keytraj.preprocessing import as_demonstration_arrays

    s = jerky_set
    demos, times = s.demonstrations[:3], s.times[:3]
    stats = motion_statistics(demos, times=times, columns=s.columns)
    model = TrajectoryLearner()
    model._validate_params()
    model.adaptations_ = []
    model._preprocess(as_demonstration_arrays(demos, times=times, columns=s.columns))
    for st, X in zip(stats, model.demonstrations_):
        assert st.position_columns == ("x", "y", "z")
        assert st.orientation_columns == ("roll", "pitch", "yaw")
        assert st.dt == pytest.approx(model.dt_)
        ref = derivative_magnitudes(X[:, :3], model.dt_)
        ref_o = derivative_magnitudes(X[:, 3:], model.dt_)
        for q in QUANTITIES:
            np.testing.assert_allclose(st.position[q], ref[q])
            np.testing.assert_allclose(st.orientation[q], ref_o[q])
    # The yaw wraps in the raw data; after unwrapping no 2*pi jump makes a huge rate.
    assert max(st.orientation["speed"].max() for st in stats) < 50.0


def test_motion_statistics_plain_arrays_without_angles():
    t = np.arange(200) / 100.0
    demos = [np.c_[np.sin(t), np.cos(t)] * r for r in (1.0, 2.0)]
    stats = motion_statistics(demos, smoothing_window=0)
    assert stats[0].label == "demo 1" and stats[0].orientation is None
    assert stats[0].position_columns == ("x0", "x1")
    # unit circle at 1 rad/s: speed 1, acceleration 1 (interior)
    np.testing.assert_allclose(stats[0].position["speed"][1:-1], 1.0, rtol=1e-3)
    np.testing.assert_allclose(stats[1].position["acceleration"][3:-3], 2.0, rtol=1e-3)


# ----------------------------------------------------------------------------- outlier rule
def test_robust_outliers_against_scipy_mad():
    v = np.array([1.0, 1.1, 0.9, 1.05, 10.0])
    flags, z, ratio = robust_outliers(v)
    lv = np.log(v)
    mad = median_abs_deviation(lv)
    np.testing.assert_allclose(z, 0.6745 * (lv - np.median(lv)) / mad)
    np.testing.assert_allclose(ratio, v / np.exp(np.median(lv)))
    assert flags.tolist() == [False, False, False, False, True]


def test_robust_outliers_guards():
    # MAD = 0: z is infinite above the median, the ratio guard decides.
    flags, z, _ = robust_outliers([1.0, 1.0, 1.0, 1.2])
    assert np.isinf(z[3]) and not flags.any()
    assert robust_outliers([1.0, 1.0, 1.0, 2.0])[0].tolist() == [False, False, False, True]
    # One-sided: a much smoother unit is not an outlier.
    assert not robust_outliers([1.0, 1.1, 0.9, 0.01])[0].any()
    with pytest.raises(ValueError, match="finite and > 0"):
        robust_outliers([1.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="min_ratio=0.5 should be >= 1.0"):
        robust_outliers([1.0, 2.0, 3.0], min_ratio=0.5)


# ----------------------------------------------------------------------------- screen
def test_screen_flags_the_jerky_subject_only(jerky_set, jerky_demos):
    s = jerky_set
    groups = group_labels([d.source for d in jerky_demos], r"_s(\d+)_")
    assert groups == [str(g) for g in s.subjects]
    res = screen(jerky_demos, groups=groups)
    assert res.units == ["1", "2", "3", "4"]
    assert res.flagged == ["4"]
    expected = [d.source for d, g in zip(jerky_demos, s.subjects) if g == 4]
    assert res.outliers == expected
    assert res.kept() == [i for i, g in enumerate(s.subjects) if g != 4]
    # JSON output: paths exactly as given
    d = json.loads(json.dumps(res.to_dict()))
    assert d["outliers"] == expected
    st = d["statistics"]["4"]["position"]["jerk"]
    assert set(st) >= {"median", "q1", "q3", "p95"}
    assert st["q1"] <= st["median"] <= st["q3"] <= st["p95"]
    # the pooled summary is the percentile of the concatenated samples of the group
    pooled = np.concatenate([res.samples[i].position["jerk"] for i in res.members("4")])
    assert st["p95"] == pytest.approx(np.percentile(pooled, 95))
    r4 = d["statistics"]["4"]["position"]
    assert d["scores"]["4"]["roughness"]["flag"] and d["scores"]["4"]["jerk"]["flag"]
    assert d["scores"]["4"]["roughness"]["value"] == pytest.approx(
        r4["jerk"]["median"] / r4["acceleration"]["median"])
    table = res.format_table()
    assert "OUTLIER" in table.splitlines()[5] and table.count("OUTLIER") == 1


def test_statistics_scale_with_tempo(jerky_set):
    """Playing the same demonstrations c times faster multiplies |v|, |a|, |j| by c,
    c^2, c^3 and the roughness only by c (exactly: the resampling rate follows)."""
    s, c = jerky_set, 2.0
    demos = s.demonstrations[:4]
    slow = screen(demos, times=s.times[:4], columns=s.columns)
    fast = screen(demos, times=[t / c for t in s.times[:4]], columns=s.columns)
    for u_slow, u_fast in zip(slow.units, fast.units):
        a, b = slow.statistics[u_slow]["position"], fast.statistics[u_fast]["position"]
        for k, q in enumerate(QUANTITIES, start=1):
            assert b[q]["median"] == pytest.approx(c ** k * a[q]["median"], rel=1e-9)
        assert b["roughness"] == pytest.approx(c * a["roughness"], rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_screen_per_demonstration(seed):
    s = painting_panel(n_subjects=4, jerky_subjects=(4,), duration_scale=0.3,
                       random_state=seed)
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    assert res.groups is None
    flagged = sorted(int(u.split()[1]) - 1 for u in res.flagged)
    assert flagged == np.flatnonzero(s.subjects == 4).tolist()
    assert res.outliers == res.flagged


def test_screen_deterministic_and_no_outliers_without_jerky_subject():
    s = painting_panel(n_subjects=3, duration_scale=0.3, random_state=0)
    r1 = screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)
    r2 = screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)
    assert r1.outliers == [] and r1.to_dict() == r2.to_dict()
    assert "outliers: none" in r1.format_table()


def test_screen_warns_with_fewer_than_three_units(jerky_set):
    s = jerky_set
    with pytest.warns(KeytrajWarning, match="at least 3 demonstrations or groups"):
        res = screen(s.demonstrations, groups=["a"] * 8 + ["b"] * 8, times=s.times,
                     columns=s.columns)
    assert res.outliers == []


def test_screen_argument_errors(jerky_set):
    s = jerky_set
    with pytest.raises(ValueError, match=r"one label per demonstration \(16\), got 3"):
        screen(s.demonstrations, groups=[1, 2, 3], times=s.times, columns=s.columns)
    with pytest.raises(ValueError, match=r"criteria should hold names from \('speed'"):
        screen(s.demonstrations, criteria=("snap",), times=s.times, columns=s.columns)
    t = np.arange(100) / 100
    with pytest.raises(ValueError, match="no roll/pitch/yaw"):
        screen([np.c_[t, t]] * 3, criteria=("orientation.jerk",))


# ----------------------------------------------------------------------------- group_labels
def test_group_labels():
    paths = ["a/panel_s1_d1.csv", "panel_s12_d2.csv", "b/s_s3_x.txt"]
    assert group_labels(paths, r"_s(\d+)_") == ["1", "12", "3"]
    # only the file name is searched, not the folders
    assert group_labels(["x_s9_/panel_s2_d1.csv"], r"_s(\d+)_") == ["2"]
    with pytest.raises(ValueError, match=r"'other\.csv' \(dir/other\.csv\) does not match"):
        group_labels(["a/panel_s1_d1.csv", "dir/other.csv"], r"_s(\d+)_")
    assert group_labels(["dir/other.csv"], r"_s(\d+)_", strict=False) == ["other.csv"]
    with pytest.raises(ValueError, match="should have a capture group"):
        group_labels(paths, r"_s\d+_")
    with pytest.raises(ValueError, match="valid regular expression"):
        group_labels(paths, r"_s(\d+_")
