"""keytraj.screening.screen (Section V-A, Figs. 5 and 10) and group_labels on synthetic
panels whose jerky subject is known."""
import json

import numpy as np
import pytest

from keytraj._validation import KeytrajWarning
from keytraj.datasets import faulty_panel, painting_panel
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
    assert "OUTLIER" in table.splitlines()[6] and table.count("OUTLIER") == 1


def test_statistics_scale_with_tempo(jerky_set):
    """Playing the same demonstrations c times faster multiplies |v|, |a|, |j| by c,
    c^2, c^3 and the roughness only by c (exactly when the resampling rate follows:
    learning_rate=None, the recordings' own rate)."""
    s, c = jerky_set, 2.0
    demos = s.demonstrations[:4]
    slow = screen(demos, times=s.times[:4], columns=s.columns, learning_rate=None)
    fast = screen(demos, times=[t / c for t in s.times[:4]], columns=s.columns,
                  learning_rate=None)
    assert fast.rate == c * slow.rate == c * 100.0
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
    assert "flagged as inconsistent: none" in r1.format_table()


def test_screen_warns_with_fewer_than_three_units(jerky_set):
    """Two groups: the paper's rule cannot compare them, the per-demonstration checks
    still run; the warning and the table say so, and nothing contradicts them."""
    s = jerky_set
    with pytest.warns(KeytrajWarning, match=r"screening by group needs at least 3 groups "
                                            r"to compare the demonstrators, got 2 \(a, b\): "
                                            r"no group is flagged for its motion; the 16 "
                                            r"demonstrations are still checked one by one"):
        res = screen(s.demonstrations, groups=["a"] * 8 + ["b"] * 8, times=s.times,
                     columns=s.columns)
    assert res.outliers == [] and res.flagged == [] and not res.rule["applied"]
    table = res.format_table()
    assert "not applied: 2 groups, it needs at least 3" in table
    assert "flagged as inconsistent: none" in table and "OUTLIER" not in table
    # with fewer than 3 demonstrations nothing at all can be flagged
    with pytest.warns(KeytrajWarning, match=r"at least 3 demonstrations or groups to flag "
                                            r"outliers, got 2; nothing was flagged"):
        res = screen(s.demonstrations[:2], times=s.times[:2], columns=s.columns)
    assert res.outliers == [] and res.reasons == {}
    with pytest.warns(KeytrajWarning, match=r"got 2; nothing was flagged"):
        screen(s.demonstrations[:4], groups=["a", "a", "b", "b"], times=s.times[:4],
               columns=s.columns, checks=False)


def test_two_groups_and_a_bad_demonstration_say_one_thing():
    """The case of `screen --group` with two groups on the peg set, synthetic: one
    demonstration is offset, the per-demonstration checks flag it, and the warning,
    the table and the result all say that no group was judged and that one
    demonstration was flagged, by the checks."""
    fs = faulty_panel("offset", "moderate", n_subjects=2, demos_per_subject=4,
                      duration_scale=0.3, random_state=3)
    s = fs.set
    with pytest.warns(KeytrajWarning, match=r"got 2 \(1, 2\): no group is flagged for its "
                                            r"motion; the 8 demonstrations are still "
                                            r"checked one by one") as rec:
        res = screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)
    assert len(rec) == 1 and "nothing was flagged" not in str(rec[0].message)
    bad = [res.sources[i] for i in fs.bad]
    assert res.flagged == [] and res.outliers == bad
    table = res.format_table()
    assert f"flagged as inconsistent: {bad[0]} (by the per-demonstration checks)" in table
    assert "OUTLIER" not in table   # no group row is an outlier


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


# ----------------------------------------------------------------------------- boundaries
def test_three_groups_are_enough_to_flag():
    """With 3 groups the MAD is the smaller of the two deviations from the middle one:
    a seed where the jerky subject's roughness is far enough (z 7.7) is flagged."""
    s = painting_panel(n_subjects=3, jerky_subjects=(3,), duration_scale=0.3, random_state=1)
    res = screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)
    assert res.rule["applied"] and res.flagged == ["3"]
    assert res.outliers == [res.sources[i] for i in np.flatnonzero(s.subjects == 3)]
    # the reason gives the ratio of the score, to one decimal, per criterion flagged
    sc = res.scores["3"]
    why = res.reasons[res.outliers[0]]
    for name, label in (("jerk", "median jerk"), ("roughness", "roughness")):
        if sc[name]["flag"]:
            assert f"group 3: {label} {sc[name]['ratio']:.1f}x the median group's" in why
    assert "at_speed" not in sc["jerk"]         # per group: the paper's rule as it is


def test_speed_correction_needs_four_demonstrations_and_the_checks(jerky_set):
    s = jerky_set
    args = {"times": s.times[:4], "columns": s.columns}
    assert "at_speed" in screen(s.demonstrations[:4], **args).scores["demo 1"]["jerk"]
    assert "at_speed" not in screen(s.demonstrations[:4], checks=False,
                                    **args).scores["demo 1"]["jerk"]
    three = screen(s.demonstrations[:3], times=s.times[:3], columns=s.columns)
    assert "at_speed" not in three.scores["demo 1"]["jerk"]


def test_paper_at_speed_is_a_strict_limit(jerky_set, monkeypatch):
    """Per demonstration a flagged value must be more than PAPER_AT_SPEED times what
    demonstrations at its speed show: exactly at it, not flagged."""
    from keytraj.screening import _screen

    s = jerky_set
    args = {"times": s.times, "columns": s.columns, "criteria": ("jerk",), "checks": True}
    res = screen(s.demonstrations, **args)
    flagged = [u for u in res.units if res.scores[u]["jerk"]["flag"]]
    assert flagged
    u = flagged[0]
    at = res.scores[u]["jerk"]["at_speed"]
    assert at > _screen.PAPER_AT_SPEED
    monkeypatch.setattr(_screen, "PAPER_AT_SPEED", at)
    assert not screen(s.demonstrations, **args).scores[u]["jerk"]["flag"]
    monkeypatch.setattr(_screen, "PAPER_AT_SPEED", float(np.nextafter(at, 0.0)))
    assert screen(s.demonstrations, **args).scores[u]["jerk"]["flag"]


def test_rule_arguments(jerky_set):
    s = jerky_set
    args = {"times": s.times[:3], "columns": s.columns, "checks": False}
    res = screen(s.demonstrations[:3], criteria="jerk", **args)
    assert res.rule["criteria"] == ["jerk"] and res.rule["min_ratio"] == 1.5
    assert res.rule["threshold"] == 3.5
    res = screen(s.demonstrations[:3], criteria=["orientation.roughness"], min_ratio=2.0,
                 threshold=0.0, **args)
    assert list(res.scores["demo 1"]) == ["orientation.roughness"]
    assert res.rule["min_ratio"] == 2.0 and res.rule["threshold"] == 0.0
    with pytest.raises(ValueError, match=r"criteria should name at least one of \('speed'"):
        screen(s.demonstrations[:3], criteria=(), **args)
    with pytest.raises(ValueError, match=r"prefixed 'orientation.', got 'angle.jerk'"):
        screen(s.demonstrations[:3], criteria=("angle.jerk",), **args)
    with pytest.raises(ValueError, match=r"threshold=-1.0 should be >= 0.0"):
        screen(s.demonstrations[:3], threshold=-1.0, **args)
    with pytest.raises(ValueError, match=r"min_ratio=0.5 should be >= 1.0"):
        screen(s.demonstrations[:3], min_ratio=0.5, **args)
    with pytest.raises(ValueError, match=r"smoothing_window=-1 should be >= 0"):
        screen(s.demonstrations[:3], smoothing_window=-1, **args)
    angles = [x[:, 3:] for x in s.demonstrations[:3]]
    with pytest.raises(ValueError, match=r"position block, but the demonstrations have "
                                         r"only angle columns"):
        screen(angles, times=s.times[:3], columns=("roll", "pitch", "yaw"), checks=False)


def test_repeated_sources_get_their_position(jerky_demos):
    from keytraj.io import Demonstration

    d = jerky_demos
    same = [Demonstration(x.time, x.data, x.columns, "a.csv") for x in d[:3]]
    res = screen(same, checks=False)
    assert res.sources == res.units == ["a.csv [1]", "a.csv [2]", "a.csv [3]"]
    assert [smp.label for smp in res.samples] == res.sources
    res = screen(d[:3] + same[:1], checks=False)
    assert res.sources == [x.source for x in d[:3]] + ["a.csv"]


def test_paper_rule_at_speed_is_the_tempo_corrected_value(jerky_set):
    """Per demonstration, ``at_speed`` is the value over what a repeated-median fit on
    the demonstrations' mean speeds predicts, relative to the median of those."""
    from keytraj.screening import tempo_corrected

    s = jerky_set
    res = screen(s.demonstrations, times=s.times, columns=s.columns)
    speeds = np.array([np.mean(smp.position["speed"]) for smp in res.samples])
    for crit in ("jerk", "roughness"):
        vals = np.array([res.scores[u][crit]["value"] for u in res.units])
        corrected = tempo_corrected(vals, speeds)
        np.testing.assert_allclose([res.scores[u][crit]["at_speed"] for u in res.units],
                                   corrected / np.median(corrected), rtol=1e-12)
