"""The consistency checks of keytraj.screening: each kind of bad demonstration is flagged,
with the right reason, and nothing else is; on the real peg recordings too."""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from keytraj._validation import KeytrajWarning
from keytraj.datasets import FAULT_KINDS, faulty_panel
from keytraj.screening import screen, shape_distances, shared_path_check, warn_if_paths_differ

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
