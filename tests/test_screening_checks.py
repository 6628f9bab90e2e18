"""Tests for the consistency checks of keytraj.screening (issue 9): each kind of bad
demonstration is flagged, with the right reason, and nothing else is."""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import siegelslopes

from keytraj._validation import KeytrajWarning
from keytraj.io import Demonstration
from keytraj.preprocessing import repair_spikes, spike_mask
from keytraj.screening import (
    repair_demonstrations,
    screen,
    shape_distances,
    shared_path_check,
    tempo_corrected,
    upper_outliers,
    warn_if_paths_differ,
)
from keytraj.datasets import FAULT_KINDS, faulty_panel

PEG = Path(__file__).resolve().parents[2] / "shared" / "data" / "tool-demos" / "peg"


# ------------------------------------------------------------------------------ the rule
def _as_demonstrations(s, pattern):
    """The demonstrations of synthetic set ``s`` in mm, named ``pattern.format(i)``."""
    return [Demonstration(t, x, s.columns, pattern.format(i), "mm")
            for i, (t, x) in enumerate(zip(s.times, s.demonstrations))]


def test_upper_outliers_hand_worked():
    # logs 0, 0, 0, log 2, log 8: lower median (rank 3 of 5) = 0, lower half {0, 0, 0}
    # -> one-sided MAD 0 -> z = inf above 0; the ratio decides
    flags, z, ratio = upper_outliers([1.0, 1.0, 1.0, 2.0, 8.0], min_ratio=3.0)
    assert flags.tolist() == [False, False, False, False, True]
    np.testing.assert_allclose(ratio, [1, 1, 1, 2, 8])
    # logs 0, 0.1, 0.2, 0.3, 2: ref = 0.2, lower half deviations 0.2, 0.1, 0 -> s = 0.1/0.6745
    v = np.exp([0.0, 0.1, 0.2, 0.3, 2.0])
    flags, z, ratio = upper_outliers(v, min_ratio=1.5)
    np.testing.assert_allclose(z, (np.log(v) - 0.2) / (0.1 / 0.6745))
    assert flags.tolist() == [False] * 4 + [True]


def test_upper_outliers_survive_half_bad():
    """6 consistent values and 6 scattered large ones (the peg set's shape): the
    ordinary median/MAD cannot tell them apart, the lower median can."""
    good = [1.0, 1.1, 0.9, 1.05, 0.95, 1.02]
    bad = [5.0, 9.0, 20.0, 40.0, 7.0, 12.0]
    flags, _, _ = upper_outliers(good + bad, min_ratio=3.0)
    assert flags.tolist() == [False] * 6 + [True] * 6


def test_upper_outliers_floor_and_few_values():
    flags, _, _ = upper_outliers([0.001, 0.001, 0.0011, 0.01], min_ratio=3.0, floor=0.05)
    assert not flags.any()
    assert not upper_outliers([1.0, 100.0], min_ratio=1.5)[0].any()
    with pytest.raises(ValueError, match="finite and > 0"):
        upper_outliers([1.0, 0.0, 2.0], min_ratio=2.0)


def test_tempo_corrected_removes_a_power_law_exactly():
    speeds = np.array([1.0, 2.0, 3.0, 5.0, 8.0])
    values = 0.7 * speeds ** 1.8
    np.testing.assert_allclose(tempo_corrected(values, speeds), 1.0, rtol=1e-12)
    # and matches the residuals of scipy.s repeated-median fit on noisy data
    rng = np.random.default_rng(0)
    values = values * np.exp(rng.normal(0, 0.1, 5))
    slope, icpt = siegelslopes(np.log(values), np.log(speeds))[:2]
    np.testing.assert_allclose(np.log(tempo_corrected(values, speeds)),
                               np.log(values) - icpt - slope * np.log(speeds))


# ------------------------------------------------------------------------------ spikes
def test_spike_mask_finds_a_glitch_not_steps_or_curves():
    t = np.linspace(0, 10, 1001)
    x = np.c_[np.sin(t), np.cos(2 * t), 0.1 * t]
    assert not spike_mask(x, half_window=4)[0].any()
    stairs = np.floor(x * 20) / 20  # held samples: steps, no excursions
    assert not spike_mask(stairs, half_window=4)[0].any()
    bad = x.copy()
    bad[500:503] += [0.5, 0.0, 0.0]
    mask = spike_mask(bad, half_window=4)[0]
    assert np.flatnonzero(mask).tolist() == [500, 501, 502]


def test_repair_spikes_interpolates_and_keeps_the_rest():
    t = np.arange(100) / 100.0
    x = np.c_[t, t ** 2, np.full(100, 0.3)]
    bad = x.copy()
    bad[40:42, :2] += 25.0
    fixed, rows = repair_spikes(t, bad, [0, 1], half_window=3)
    assert np.flatnonzero(rows).tolist() == [39, 40, 41, 42]
    np.testing.assert_allclose(fixed[~rows], x[~rows])
    np.testing.assert_allclose(fixed[rows, 0], x[rows, 0], atol=1e-12)  # linear: exact
    np.testing.assert_allclose(fixed[rows, 1], x[rows, 1], atol=1e-3)
    with pytest.raises(ValueError, match="position should hold column indices"):
        repair_spikes(t, bad, [5], half_window=3)


def test_repair_demonstrations_warns_once_and_fixes_the_glitch():
    fs = faulty_panel("glitch", "severe", n_subjects=3, demos_per_subject=1,
                      duration_scale=0.3, random_state=2)
    s = fs.set
    demos = _as_demonstrations(s, "d{}.csv")
    with pytest.warns(KeytrajWarning, match=r"repaired tracking glitches .*d%d\.csv"
                      % fs.bad[0]) as rec:
        out = repair_demonstrations(demos)
    assert len(rec) == 1
    clean = faulty_panel("clean", n_subjects=3, demos_per_subject=1, duration_scale=0.3,
                         random_state=2).set.demonstrations[fs.bad[0]]
    err = np.abs(out[fs.bad[0]].data[:, :3] - clean[:, :3]).max()
    assert err < 5.0  # the jumps were 100 mm
    for i in set(range(3)) - set(fs.bad):
        assert out[i] is demos[i]


# ------------------------------------------------------------------------------ per kind
#: kind -> (severity, words one of the bad demonstration's reasons must contain)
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
    demos = _as_demonstrations(s, "dir/p_{}.csv")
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


# ------------------------------------------------------------------------------ real data
@pytest.fixture(scope="module")
def peg():
    if not PEG.is_dir():
        pytest.skip(f"real peg recordings not found at {PEG}")
    from keytraj.io import load_demonstrations

    files = sorted(str(p) for p in PEG.glob("data_demo_*.dat"))
    return files, load_demonstrations(files)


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
