"""Tests for keytraj.datasets: the synthetic painting demonstrations and their truth."""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from keytraj.datasets import (
    COLUMNS,
    STANDOFF,
    SyntheticSet,
    nonplanar_panel,
    painting_panel,
    save_csv_set,
)
from keytraj.datasets._common import _band_limited_noise, _min_jerk_path, _wrap_angle


# ---------------------------------------------------------------------------
# Fixtures (module scope: each set is generated once).
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def panel_full():
    return painting_panel()


@pytest.fixture(scope="module")
def panel():
    return painting_panel(duration_scale=0.3)


@pytest.fixture(scope="module")
def nonplanar():
    return nonplanar_panel()


@pytest.fixture(scope="module")
def with_jerky():
    # Full duration: time compression alone raises the jerk of everyone.
    return painting_panel(n_subjects=4, jerky_subjects=(4,), demos_per_subject=2)


def _speed(demo, t):
    return np.linalg.norm(np.gradient(demo[:, :3], t, axis=0), axis=1)


def _reference_min_jerk_path(via, durations, t):
    """Plain-Python oracle for ``_min_jerk_path``: one sample at a time."""
    bounds = [0.0]
    for d in durations:
        bounds.append(bounds[-1] + d)
    out = np.empty((len(t), via.shape[1]))
    vel = np.empty_like(out)
    for i, ti in enumerate(t):
        s = len(durations) - 1
        for k in range(len(durations)):
            if ti < bounds[k + 1]:
                s = k
                break
        tau = min(max((ti - bounds[s]) / durations[s], 0.0), 1.0)
        shape = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        dshape = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / durations[s]
        out[i] = via[s] + (via[s + 1] - via[s]) * shape
        vel[i] = (via[s + 1] - via[s]) * dshape
    return out, vel


# ---------------------------------------------------------------------------
# Kernels.
# ---------------------------------------------------------------------------

def test_min_jerk_matches_reference_and_hand_values():
    via = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0], [0.0, 20.0]])
    durations = np.array([1.0, 2.0, 0.5])
    t = np.linspace(0.0, durations.sum(), 351)
    pos, vel, seg, phase = _min_jerk_path(via, durations, t)
    ref_pos, ref_vel = _reference_min_jerk_path(via, durations, t)
    np.testing.assert_allclose(pos, ref_pos, atol=1e-12)
    np.testing.assert_allclose(vel, ref_vel, atol=1e-12)
    # Hand-worked: at mid-segment the tool is half way, at 1.875 L / T.
    p, v, _, _ = _min_jerk_path(via, durations, np.array([0.5, 2.0]))
    np.testing.assert_allclose(p, [[5.0, 0.0], [10.0, 10.0]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), [1.875 * 10 / 1.0, 1.875 * 20 / 2.0])
    # It stops and passes exactly through every via point.
    p, v, _, _ = _min_jerk_path(via, durations, np.array([0.0, 1.0, 3.0, 3.5]))
    np.testing.assert_allclose(p, via, atol=1e-12)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    assert seg.min() == 0 and seg.max() == 2
    assert phase.min() == 0.0 and phase.max() == 1.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = float(_wrap_angle(np.float64(a)))
    assert -np.pi < w <= np.pi
    turns = (a - w) / (2 * np.pi)
    assert abs(turns - round(turns)) < 1e-9
    assert _wrap_angle(-np.pi) == np.pi


def test_band_limited_noise_std_and_spectrum():
    rng = np.random.default_rng(1)
    noise = _band_limited_noise(rng, 20000, 2, np.array([0.5, 2.0]), 3.0, 100.0)
    np.testing.assert_allclose(noise.std(axis=0), [0.5, 2.0], rtol=1e-10)
    f, pxx = signal.welch(noise[:, 0], fs=100.0, nperseg=1024)
    assert pxx[f > 10.0].sum() < 0.01 * pxx.sum()      # band-limited to a few Hz


# ---------------------------------------------------------------------------
# Determinism and independence of the random streams.
# ---------------------------------------------------------------------------

def test_same_seed_same_data_different_seed_differs():
    a = painting_panel(duration_scale=0.3, demos_per_subject=2, random_state=7)
    b = painting_panel(duration_scale=0.3, demos_per_subject=2, random_state=7)
    c = painting_panel(duration_scale=0.3, demos_per_subject=2, random_state=8)
    for x, y in zip(a.demonstrations, b.demonstrations):
        np.testing.assert_array_equal(x, y)
    for x, y in zip(a.times, b.times):
        np.testing.assert_array_equal(x, y)
    assert all(x.shape != y.shape or not np.array_equal(x, y)
               for x, y in zip(a.demonstrations, c.demonstrations))
    g1 = nonplanar_panel(duration_scale=0.3, random_state=np.random.default_rng(3))
    g2 = nonplanar_panel(duration_scale=0.3, random_state=np.random.default_rng(3))
    for x, y in zip(g1.demonstrations, g2.demonstrations):
        np.testing.assert_array_equal(x, y)


def test_extra_and_jerky_subjects_leave_the_others_unchanged(with_jerky):
    base = painting_panel(demos_per_subject=2)
    plain4 = painting_panel(n_subjects=4, demos_per_subject=2)
    np.testing.assert_array_equal(with_jerky.subjects, [1, 1, 2, 2, 3, 3, 4, 4])
    for k in range(6):
        np.testing.assert_array_equal(with_jerky.demonstrations[k], base.demonstrations[k])
    # The jerky subject keeps its path and timing; only tremor and bursts change.
    for k in (6, 7):
        jerky, plain = with_jerky.demonstrations[k], plain4.demonstrations[k]
        assert jerky.shape == plain.shape
        assert 0.5 < np.abs(jerky[:, :3] - plain[:, :3]).max() < 10.0


def test_dropouts_only_blank_rows(panel):
    dropped = painting_panel(duration_scale=0.3, dropouts=True)
    for clean, holed in zip(panel.demonstrations, dropped.demonstrations):
        ok = ~np.isnan(holed).any(axis=1)
        np.testing.assert_array_equal(holed[ok], clean[ok])


# ---------------------------------------------------------------------------
# Shapes, lengths, units.
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("maker", ["panel", "nonplanar"])
def test_shapes_columns_times(maker, request):
    s = request.getfixturevalue(maker)
    assert isinstance(s, SyntheticSet)
    assert s.columns == COLUMNS == ("x", "y", "z", "roll", "pitch", "yaw")
    assert s.name == maker and s.rate == 100.0
    assert len(s.demonstrations) == len(s.times) == s.subjects.shape[0] == len(s)
    assert s.subjects.dtype.kind == "i" and s.subjects.min() == 1
    assert s.corners.shape == (4, 3) and s.nominal_path.ndim == 2
    assert s.nominal_path.shape[1] == 3
    for d, t in zip(s.demonstrations, s.times):
        assert d.ndim == 2 and d.shape[1] == 6 and d.dtype == np.float64
        assert d.flags.c_contiguous and np.isfinite(d).all()
        assert t.shape == (d.shape[0],) and t[0] == 0.0
        np.testing.assert_allclose(np.diff(t), 0.01)
    # Every corner is a vertex of the nominal path, at tool height.
    for c in s.corners:
        assert np.min(np.linalg.norm(s.nominal_path - c, axis=1)) == 0.0
    np.testing.assert_allclose(s.corners[:, 2], STANDOFF)


def test_panel_geometry_and_subjects(panel):
    np.testing.assert_array_equal(panel.subjects, np.repeat([1, 2, 3], 4))
    # Clockwise seen from +z, starting upper-left: UL, UR, LR, LL.
    np.testing.assert_allclose(panel.corners[:, :2], [[0, 350], [500, 350], [500, 0], [0, 0]])
    c = panel.corners[:, :2]
    area2 = np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1])
    assert area2 < 0                                      # clockwise
    np.testing.assert_array_equal(panel.nominal_path[0], panel.nominal_path[-1])
    for d in panel.demonstrations:
        # Starts and ends away from the panel, near each other.
        assert d[0, 2] > 100 and d[-1, 2] > 100
        assert np.linalg.norm(d[0, :3] - d[-1, :3]) < 60
        # Roll and pitch small.
        assert np.abs(d[:, 3:5]).max() < np.deg2rad(15)
    starts = np.array([d[0, :3] for d in panel.demonstrations])
    assert starts.std(axis=0).max() > 15                  # several cm apart


def test_panel_lengths_at_full_scale(panel_full, panel):
    lengths = np.array([d.shape[0] for d in panel_full.demonstrations])
    assert lengths.min() >= 3700 and lengths.max() <= 7900
    assert 5000 <= lengths.mean() <= 6000
    # Subjects have their own pace: between-subject spread dominates.
    per_subject = lengths.reshape(3, 4).mean(axis=1)
    assert per_subject.max() - per_subject.min() > 1000
    # duration_scale shortens proportionally (rounding: +-1 frame).
    short = np.array([d.shape[0] for d in panel.demonstrations])
    np.testing.assert_allclose(short - 1, 0.3 * (lengths - 1), atol=1.0)


def test_nonplanar_lengths_and_geometry(nonplanar):
    lengths = np.array([d.shape[0] for d in nonplanar.demonstrations])
    assert lengths.min() >= 4028 and lengths.max() <= 4266
    assert 4050 <= lengths.mean() <= 4250
    np.testing.assert_array_equal(nonplanar.subjects, 1)
    for d in nonplanar.demonstrations:
        top = (d[:, 0] > 20) & (d[:, 0] < 380) & (d[:, 1] > 10) & (d[:, 1] < 290)
        right = (d[:, 0] > 470) & (d[:, 0] < 570) & (d[:, 1] > 30) & (d[:, 1] < 270)
        top &= d[:, 2] < 60
        right &= d[:, 2] < 0
        assert top.sum() > 400 and right.sum() > 200
        np.testing.assert_allclose(np.median(d[top, 2]), STANDOFF, atol=3)
        np.testing.assert_allclose(np.median(d[right, 2]), -30.0, atol=3)
    # Waving amplitudes differ between the top face and the right plane.
    path = nonplanar.nominal_path
    strokes = np.abs(np.diff(path[:, 0]))[np.abs(np.diff(path[:, 1])) < 1e-9]
    assert set(np.round(strokes)) == {400.0, 140.0}


# ---------------------------------------------------------------------------
# Orientation: raw yaw wraps, unwrapped yaw is smooth.
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("maker", ["panel", "nonplanar", "with_jerky"])
def test_raw_yaw_wraps_and_unwraps_smoothly(maker, request):
    s = request.getfixturevalue(maker)
    for d in s.demonstrations:
        ang = d[:, 3:]
        assert (ang > -np.pi).all() and (ang <= np.pi).all()
        yaw = d[:, 5]
        assert np.abs(np.diff(yaw)).max() > np.pi          # jumps between +pi and -pi
        unwrapped = np.unwrap(yaw)
        unwrapped += 2 * np.pi * np.round((np.pi - unwrapped.mean()) / (2 * np.pi))
        assert np.abs(np.diff(unwrapped)).max() < 0.05
        assert np.abs(np.abs(unwrapped.mean()) - np.pi) < np.deg2rad(10)
        assert np.abs(np.diff(d[:, 3:5], axis=0)).max() < 0.05


# ---------------------------------------------------------------------------
# The truth: corners, slowing down at corners.
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("maker", ["panel", "nonplanar", "panel_full"])
def test_every_demo_passes_within_5mm_of_each_corner(maker, request):
    s = request.getfixturevalue(maker)
    for d in s.demonstrations:
        dist = np.linalg.norm(d[:, None, :3] - s.corners[None], axis=2).min(axis=0)
        assert dist.max() < 5.0, dist


@pytest.mark.parametrize("maker", ["panel", "panel_full"])
def test_slower_at_corners_than_mid_edge(maker, request):
    s = request.getfixturevalue(maker)
    corners = s.corners
    mids = (corners + np.roll(corners, -1, axis=0)) / 2      # the four contour edges
    for d, t in zip(s.demonstrations, s.times):
        speed = _speed(d, t)
        # Median speed of the samples within 10 mm of a point.
        near = lambda p: np.median(speed[np.linalg.norm(d[:, :3] - p, axis=1) < 10])  # noqa: E731
        corner_speed = np.array([near(c) for c in corners])
        mid_speed = np.array([near(m) for m in mids])
        assert corner_speed.max() < 0.3 * mid_speed.min()
        assert mid_speed.min() > 50.0                        # mm/s, a hand's pace


# ---------------------------------------------------------------------------
# Jerky subject, dropouts.
# ---------------------------------------------------------------------------

def test_jerky_subject_has_much_larger_jerk(with_jerky):
    rate = with_jerky.rate
    stats = {}
    for sub in (1, 2, 3, 4):
        jerk = np.concatenate([
            np.linalg.norm(np.diff(d[:, :3], n=3, axis=0), axis=1) * rate ** 3
            for d, s in zip(with_jerky.demonstrations, with_jerky.subjects) if s == sub])
        acc = np.concatenate([
            np.linalg.norm(np.diff(d[:, :3], n=2, axis=0), axis=1) * rate ** 2
            for d, s in zip(with_jerky.demonstrations, with_jerky.subjects) if s == sub])
        stats[sub] = (np.median(jerk), np.percentile(jerk, 95), np.percentile(acc, 95))
    normal = np.array([stats[s] for s in (1, 2, 3)]).max(axis=0)
    jerky = np.array(stats[4])
    assert (jerky[:2] > 5 * normal[:2]).all()               # median and 95th pct of jerk
    assert jerky[2] > 2 * normal[2]                         # and larger accelerations


def _nan_runs(mask):
    """(start, length) of the runs of True in a 1-D boolean mask."""
    edges = np.diff(np.concatenate(([0], mask.astype(int), [0])))
    starts = np.flatnonzero(edges == 1)
    return list(zip(starts, np.flatnonzero(edges == -1) - starts))


@pytest.mark.parametrize("maker", [painting_panel, nonplanar_panel])
def test_dropouts_are_short_whole_row_nan_runs(maker):
    s = maker(duration_scale=0.3, dropouts=True, random_state=5)
    n_with = 0
    for d in s.demonstrations:
        nan = np.isnan(d)
        np.testing.assert_array_equal(nan.any(axis=1), nan.all(axis=1))   # whole rows
        runs = _nan_runs(nan.any(axis=1))
        assert len(runs) <= 3
        for start, length in runs:
            assert 3 <= length <= 10
            assert start >= 10 and start + length <= d.shape[0] - 10
        n_with += bool(runs)
    assert n_with >= 1
    assert not any(np.isnan(t).any() for t in s.times)


# ---------------------------------------------------------------------------
# CSV export.
# ---------------------------------------------------------------------------

def test_save_csv_set_round_trips(tmp_path):
    s = painting_panel(n_subjects=2, demos_per_subject=2, duration_scale=0.1,
                       dropouts=True, random_state=2)
    paths = save_csv_set(s, tmp_path / "out", "panel")
    assert [p.name for p in paths] == ["panel_s1_d1.csv", "panel_s1_d2.csv",
                                       "panel_s2_d1.csv", "panel_s2_d2.csv"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(p.name for p in paths)
    for p, d, t, sub in zip(paths, s.demonstrations, s.times, s.subjects):
        assert p.read_text().splitlines()[0] == "t,x,y,z,roll,pitch,yaw"
        table = np.loadtxt(p, delimiter=",", skiprows=1)
        assert table.shape == (d.shape[0], 7)
        np.testing.assert_allclose(table[:, 0], t, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(table[:, 1:], d, rtol=1e-9, atol=1e-9, equal_nan=True)
        assert int(re.search(r"_s(\d+)_", p.name).group(1)) == sub
    assert any(np.isnan(np.loadtxt(p, delimiter=",", skiprows=1)).any() for p in paths)
    # The prefix defaults to the set's name; existing files are replaced.
    again = save_csv_set(nonplanar_panel(n_demos=2, duration_scale=0.1), tmp_path / "out")
    assert [p.name for p in again] == ["nonplanar_s1_d1.csv", "nonplanar_s1_d2.csv"]
    save_csv_set(s, tmp_path / "out", "panel")
    assert len(list((tmp_path / "out").iterdir())) == 6


# ---------------------------------------------------------------------------
# Argument validation.
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, exc, match", [
    ({"n_subjects": 0}, ValueError, r"n_subjects=0 should be >= 1"),
    ({"demos_per_subject": 1.5}, TypeError, r"demos_per_subject should be an integer"),
    ({"rate": 10.0}, ValueError, r"rate=10.0 should be >= 30"),
    ({"duration_scale": 0.0}, ValueError, r"duration_scale=0.0 should be > 0"),
    ({"duration_scale": 0.001}, ValueError,
     r"duration_scale=0.001 gives demonstrations of \d+ frames.*at least 100"),
    ({"jerky_subjects": (4,)}, ValueError,
     r"jerky_subjects contains 4.*1\.\.n_subjects=3.*n_subjects=4"),
    ({"jerky_subjects": ("a",)}, TypeError, r"jerky_subjects should be a sequence"),
    ({"dropouts": "yes"}, TypeError, r"dropouts should be True or False, got 'yes'"),
    ({"random_state": "seed"}, TypeError, r"random_state should be None, an int"),
    ({"random_state": -1}, ValueError, r"random_state=-1 should be >= 0"),
])
def test_painting_panel_rejects_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        painting_panel(**kwargs)


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"n_demos": 0}, ValueError, r"n_demos=0 should be >= 1"),
    ({"rate": -1.0}, ValueError, r"rate=-1.0 should be >= 30"),
    ({"duration_scale": 0.01}, ValueError, r"duration_scale=0.01 gives demonstrations"),
])
def test_nonplanar_panel_rejects_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        nonplanar_panel(**kwargs)


def test_save_csv_set_rejects_bad_arguments(tmp_path):
    s = nonplanar_panel(n_demos=1, duration_scale=0.1)
    with pytest.raises(TypeError, match=r"synthetic_set should be a SyntheticSet, got list"):
        save_csv_set([], tmp_path, "x")
    with pytest.raises(ValueError, match=r"prefix should be a non-empty .* got 'a/b'"):
        save_csv_set(s, tmp_path, "a/b")
    f = tmp_path / "file.txt"
    f.write_text("")
    with pytest.raises(ValueError, match=r"file.txt: should be a directory"):
        save_csv_set(s, f, "x")


def test_other_rates_and_generators():
    s = painting_panel(rate=50.0, n_subjects=1, demos_per_subject=1, duration_scale=0.5,
                       random_state=np.random.RandomState(0))
    t = s.times[0]
    np.testing.assert_allclose(np.diff(t), 0.02)
    assert s.rate == 50.0
    dist = np.linalg.norm(s.demonstrations[0][:, None, :3] - s.corners[None], axis=2)
    assert dist.min(axis=0).max() < 5.0


# ---------------------------------------------------------------------------
# Task families with known waypoints (issue 7).
# ---------------------------------------------------------------------------
from keytraj.datasets import COLUMNS_2D, TASK_FAMILIES, serpentine_fill, yaw_task  # noqa: E402


@pytest.fixture(scope="module", params=sorted(TASK_FAMILIES))
def family_set(request):
    return request.param, TASK_FAMILIES[request.param](random_state=3)


def _waypoint_pass_errors(s):
    """(M, K) distance (mm) of each demonstration to each waypoint near its arrival time."""
    k = s.waypoints.shape[1]
    out = []
    for d, t, wt in zip(s.demonstrations, s.times, s.waypoint_times):
        i = np.searchsorted(t, wt)
        out.append([np.linalg.norm(d[max(0, j - 20):j + 21, :k] - w, axis=1).min()
                    for j, w in zip(i, s.waypoints)])
    return np.array(out)


def test_family_shapes_columns_and_subjects(family_set):
    name, s = family_set
    assert isinstance(s, SyntheticSet) and s.name == name
    assert len(s) == 12 and s.subjects.tolist() == [1] * 4 + [2] * 4 + [3] * 4
    D = len(s.columns)
    assert s.columns in (COLUMNS, COLUMNS_2D, COLUMNS[:3])
    for d, t, wt in zip(s.demonstrations, s.times, s.waypoint_times):
        assert d.shape == (t.size, D) and np.isfinite(d).all()
        np.testing.assert_allclose(np.diff(t), 1.0 / s.rate)
        assert wt.shape == (len(s.waypoints),)
        assert np.all(np.diff(wt) > 0) and 0 < wt[0] and wt[-1] < t[-1]
    assert s.waypoints.shape[1] == min(D, 3)
    assert s.nominal_path.shape[1] == s.waypoints.shape[1]


def test_family_is_deterministic_per_seed(family_set):
    name, s = family_set
    again = TASK_FAMILIES[name](random_state=3)
    other = TASK_FAMILIES[name](random_state=4)
    for a, b in zip(s.demonstrations, again.demonstrations):
        np.testing.assert_array_equal(a, b)
    assert any(a.shape != b.shape or not np.allclose(a, b)
               for a, b in zip(s.demonstrations, other.demonstrations))


def test_every_demonstration_passes_its_waypoints(family_set):
    _, s = family_set
    err = _waypoint_pass_errors(s)
    # 3 mm of bias + scatter (clipped) plus tremor of at most ~0.7 mm std
    assert err.max() < 5.5
    assert np.median(err) < 2.5
    # and the demonstrations are really different elsewhere: not one path repeated
    assert np.ptp([d.shape[0] for d in s.demonstrations]) > 0.15 * s.demonstrations[0].shape[0]


def test_fill_matches_the_issue_description():
    s = serpentine_fill(random_state=0)
    lengths = np.array([d.shape[0] for d in s.demonstrations])
    assert 2800 <= lengths.min() and lengths.max() <= 7500
    # subject 1 (120 mm/s) is slowest, subject 3 (230 mm/s) fastest, about 2x apart
    by_subject = [lengths[s.subjects == k].mean() for k in (1, 2, 3)]
    assert by_subject[0] > by_subject[1] > by_subject[2]
    assert 1.6 < by_subject[0] / by_subject[2] < 2.4
    # strokes 30 mm apart: the stroke ends' y values step by 30
    ends = s.waypoints[5:]
    np.testing.assert_allclose(-np.diff(ends[::2, 1]), 30.0)
    assert set(np.round(ends[:, 0])) == {40.0, 460.0}
    # the tool stops at the stroke ends: speed near zero at each arrival
    d, t, wt = s.demonstrations[0], s.times[0], s.waypoint_times[0]
    speed = _speed(d, t)
    typical = np.median(speed)
    assert np.all(speed[np.searchsorted(t, wt[5:])] < 0.25 * typical)


def test_yaw_task_crosses_pi():
    s = yaw_task(random_state=1)
    for d in s.demonstrations:
        yaw = d[:, 5]
        assert np.all(yaw > -np.pi) and np.all(yaw <= np.pi)
        jumps = np.abs(np.diff(yaw)) > np.pi
        assert jumps.sum() >= 1            # the wrapped yaw jumps between +pi and -pi
        unwrapped = np.unwrap(yaw)
        unwrapped += 2 * np.pi * np.round((np.pi - unwrapped.mean()) / (2 * np.pi))
        assert unwrapped.max() > np.pi + 0.3 and unwrapped.min() < np.pi - 0.3


def test_family_arguments_are_checked():
    with pytest.raises(ValueError, match="spacing"):
        serpentine_fill(spacing=5.0)
    with pytest.raises(ValueError, match="speeds"):
        serpentine_fill(speeds=())
    with pytest.raises(ValueError, match="speeds"):
        TASK_FAMILIES["zigzag"](speeds=(100.0, -1.0))


def test_the_old_module_name_is_a_deprecated_alias_of_datasets():
    import importlib
    import sys

    import keytraj.datasets as datasets

    sys.modules.pop("keytraj.synthetic", None)
    with pytest.warns(DeprecationWarning, match="use keytraj.datasets"):
        old = importlib.import_module("keytraj.synthetic")
    assert old.painting_panel is datasets.painting_panel
    assert set(old.__all__) == set(datasets.__all__)
