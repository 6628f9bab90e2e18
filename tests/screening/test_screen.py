"""keytraj.screening.screen (Section V-A, Figs. 5 and 10) and group_labels on synthetic
panels whose jerky subject is known."""
import json

import numpy as np
import pytest

from keytraj._validation import KeytrajWarning
from keytraj.datasets import painting_panel
from keytraj.screening import QUANTITIES, group_labels, screen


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
