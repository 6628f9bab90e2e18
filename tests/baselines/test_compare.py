"""Tests of keytraj.baselines.compare: eq. (8), the two scalings and the Fig. 14-15 comparison."""
from __future__ import annotations

import json
from pathlib import PurePath
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.interpolate import interp1d

from keytraj import InputError
from keytraj.baselines.compare import (
    ComparisonResult,
    compare,
    compare_all,
    default_references,
    format_summary,
    rms_difference,
    scale_dtw,
    scale_linear,
    scale_set,
    short_names,
    warp_onto_reference,
)

COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw")


def _curve(n, phase=0.0, offset=0.0, yaw=0.0):
    s = np.linspace(0.0, 1.0, n)
    pos = np.column_stack([100 * np.cos(2 * np.pi * s + phase), 50 * np.sin(2 * np.pi * s),
                           30 + 5 * s]) + offset
    ang = np.column_stack([0.05 * s, 0.02 * np.ones(n), np.pi - 0.1 + yaw + 0 * s])
    return np.hstack([pos, ang])


@pytest.fixture(scope="module")
def demos():
    rng = np.random.default_rng(0)
    return [_curve(n, phase=0.05 * rng.normal(), offset=rng.normal(size=3))
            for n in (80, 95, 110, 90, 100, 120)]


# ---------------------------------------------------------------------------
# eq. (8)
# ---------------------------------------------------------------------------
def test_rms_difference_hand_example():
    # sample 0: ||(0,0) - (3,4)|| = 5; sample 1: 0; sample 2: ||(1,-1) - (1,1)|| = 2
    a = [[0.0, 0.0], [1.0, 1.0], [1.0, -1.0]]
    b = [[3.0, 4.0], [1.0, 1.0], [1.0, 1.0]]
    assert rms_difference(a, b) == 7.0
    # 1-D input: absolute differences summed, not averaged, not squared
    assert rms_difference([0.0, 1.0, 2.0], [1.0, 1.0, 0.0]) == 3.0


def test_rms_difference_names_both_shapes():
    with pytest.raises(ValueError, match=r"a.shape=\(3, 2\) and b.shape=\(4, 2\)"):
        rms_difference(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"b should not contain NaN or inf values \(1 found\)"):
        rms_difference(np.zeros((2, 2)), [[0.0, np.nan], [0.0, 0.0]])


_series = arrays(np.float64, (6, 2), elements=st.floats(-1e3, 1e3))


@settings(max_examples=40, deadline=None)
@given(_series, _series, _series)
def test_rms_difference_is_a_metric(a, b, c):
    assert rms_difference(a, a) == 0.0
    assert rms_difference(a, b) == pytest.approx(rms_difference(b, a))
    assert rms_difference(a, c) <= rms_difference(a, b) + rms_difference(b, c) + 1e-9
    # eq. (8) is the sum of the per-sample Euclidean norms
    assert rms_difference(a, b) == pytest.approx(np.linalg.norm(a - b, axis=1).sum())


# ---------------------------------------------------------------------------
# scalings
# ---------------------------------------------------------------------------
def test_scale_linear_matches_scipy_interp1d():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(37, 3))
    out = scale_linear(X, 50)
    ref = interp1d(np.arange(37), X, axis=0)(np.linspace(0, 36, 50))
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out[[0, -1]], X[[0, -1]])


def test_scale_linear_keeps_a_ramp_exact_and_edge_cases():
    ramp = np.arange(11.0)[:, None] * [1.0, -2.0]
    np.testing.assert_allclose(scale_linear(ramp, 21), np.linspace(0, 10, 21)[:, None]
                               * [1.0, -2.0], atol=1e-12)
    np.testing.assert_array_equal(scale_linear(ramp, 1), ramp[:1])
    np.testing.assert_array_equal(scale_linear([[2.0, 3.0]], 4), [[2.0, 3.0]] * 4)
    with pytest.raises(ValueError, match="length=0 should be >= 1"):
        scale_linear(ramp, 0)


def test_warp_onto_reference_averages_matched_samples():
    X = np.array([[0.0], [1.0], [10.0], [9.0]])
    path = [[0, 0], [0, 1], [1, 2], [1, 3]]
    np.testing.assert_array_equal(warp_onto_reference(X, path, 2), [[0.5], [9.5]])
    with pytest.raises(ValueError, match="frame 1 is missing"):
        warp_onto_reference(X, [[0, 0], [0, 1], [0, 2], [0, 3]], 2)


def test_scale_dtw_hand_examples():
    # the only zero-cost path repeats the duplicated samples
    out = scale_dtw([0.0, 0.0, 1.0, 2.0, 2.0], [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(out, [[0.0], [1.0], [2.0]])
    # (0,0),(0,1),(1,2),(1,3) costs 0 + 1 + 0 + 1 = 2, every other path more
    out = scale_dtw([0.0, 1.0, 10.0, 9.0], [0.0, 10.0])
    np.testing.assert_array_equal(out, [[0.5], [9.5]])
    # a sequence warped onto itself is unchanged
    X = _curve(40)
    np.testing.assert_array_equal(scale_dtw(X, X), X)


def test_scale_dtw_shape_error():
    with pytest.raises(ValueError, match=r"X.shape=\(5, 2\) and reference.shape=\(4, 3\)"):
        scale_dtw(np.zeros((5, 2)), np.zeros((4, 3)))


def test_scale_set_gives_equal_lengths(demos):
    lin = scale_set(demos, scaling="linear")
    expected = int(round(np.mean([len(d) for d in demos])))
    assert {a.shape for a in lin} == {(expected, 6)}
    ref = demos[2]
    warped = scale_set(demos, scaling="dtw", reference=ref)
    assert {a.shape for a in warped} == {ref.shape}
    with pytest.raises(ValueError, match="scaling should be 'linear' or 'dtw', got 'cubic'"):
        scale_set(demos, scaling="cubic")
    with pytest.raises(ValueError, match="reference should be given"):
        scale_set(demos, scaling="dtw")


# ---------------------------------------------------------------------------
# compare
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("scaling", ["linear", "dtw"])
def test_matrix_symmetric_zero_diagonal_and_cumulative(demos, scaling):
    gens = {"mean": scale_linear(demos[0], 100) * 0.5 + scale_linear(demos[1], 100) * 0.5,
            "first": demos[0] + 1.0}
    res = compare(gens, demos, scaling=scaling, column_names=COLUMNS)
    n = 2 + len(demos)
    assert res.matrix.shape == (n, n)
    np.testing.assert_allclose(res.matrix, res.matrix.T, rtol=0, atol=0)
    np.testing.assert_array_equal(np.diag(res.matrix), 0.0)
    assert (res.matrix[~np.eye(n, dtype=bool)] > 0).all()
    # Fig. 15: sum of the differences to the DEMONSTRATIONS only
    np.testing.assert_allclose(res.cumulative, res.matrix[:, 2:].sum(axis=1))
    assert res.names == ["mean", "first"] + [f"X{m + 1}" for m in range(len(demos))]
    assert res.columns == ["x", "y", "z"]


def test_linear_case_by_hand(demos):
    gen = demos[3][::2]
    res = compare({"g": gen}, demos, scaling="linear", column_names=COLUMNS)
    length = int(round(np.mean([len(d) for d in demos])))
    assert res.lengths == [length]
    expected = rms_difference(scale_linear(gen[:, :3], length),
                              scale_linear(demos[1][:, :3], length))
    assert res.matrix[0, 2] == pytest.approx(expected, rel=1e-12)


def test_dtw_case_by_hand_and_mean_over_references(demos):
    gen = demos[3][::2]
    single = compare({"g": gen}, demos, scaling="dtw", references=[4], column_names=COLUMNS)
    ref = demos[4][:, :3]
    expected = rms_difference(scale_dtw(gen[:, :3], ref), scale_dtw(demos[0][:, :3], ref))
    assert single.matrix[0, 1] == pytest.approx(expected, rel=1e-12)
    assert single.lengths == [len(demos[4])]
    assert single.references == [4] and single.reference_names == ["X5"]
    other = compare({"g": gen}, demos, scaling="dtw", references=[1], column_names=COLUMNS)
    both = compare({"g": gen}, demos, scaling="dtw", references=[4, 1], column_names=COLUMNS)
    np.testing.assert_allclose(both.matrix, (single.matrix + other.matrix) / 2)
    # the reference demonstration warped onto itself is itself: its row is exact
    assert single.matrix[1 + 4, 1] == pytest.approx(
        rms_difference(ref, scale_dtw(demos[0][:, :3], ref)), rel=1e-12)


def test_copy_of_a_demonstration_has_zero_difference_to_it(demos):
    for scaling in ("linear", "dtw"):
        res = compare({"copy": demos[2].copy()}, demos, scaling=scaling, column_names=COLUMNS)
        assert res.matrix[0, 1 + 2] == 0.0
        np.testing.assert_allclose(res.matrix[0, 1:], res.matrix[1 + 2, 1:])


def test_positions_used_by_default_and_columns_selectable(demos):
    spun = [np.column_stack([d[:, :5], d[:, 5] + 3.0 * m]) for m, d in enumerate(demos)]
    base = compare({}, demos, column_names=COLUMNS)
    res = compare({}, spun, column_names=COLUMNS)
    np.testing.assert_array_equal(res.matrix, base.matrix)     # yaw does not enter
    yaw = compare({}, spun, column_names=COLUMNS, columns=["yaw"])
    assert yaw.matrix[0, 1] == pytest.approx(3.0 * yaw.lengths[0], rel=1e-9)
    by_index = compare({}, spun, columns=[5])
    np.testing.assert_array_equal(by_index.matrix, yaw.matrix)
    # without names every column enters
    everything = compare({}, spun)
    assert everything.columns == list(range(6))
    assert not np.allclose(everything.matrix, base.matrix)
    with pytest.raises(ValueError, match="columns should name columns among"):
        compare({}, demos, column_names=COLUMNS, columns=["w"])
    with pytest.raises(ValueError, match="column names are unknown"):
        compare({}, demos, columns=["x"])


def test_inputs_from_learner_like_objects_and_estimators(demos):
    learner = SimpleNamespace(demonstrations_=demos, columns_=COLUMNS)
    est = SimpleNamespace(trajectory_=demos[0] * 1.01, columns_=COLUMNS)
    res = compare({"est": est}, learner)
    assert res.columns == ["x", "y", "z"]
    ref = compare({"est": demos[0] * 1.01}, demos, column_names=COLUMNS)
    np.testing.assert_array_equal(res.matrix, ref.matrix)


def test_input_errors(demos):
    bad = [d.copy() for d in demos]
    bad[1][3, 0] = np.nan
    with pytest.raises(InputError, match=r"demonstrations\[1\] holds 1 NaN"):
        compare({}, bad)
    with pytest.raises(ValueError, match=r"trajectories\['g'\] has shape \(5, 2\)"):
        compare({"g": np.zeros((5, 2))}, demos)
    with pytest.raises(ValueError, match="scaling should be 'linear' or 'dtw'"):
        compare({}, demos, scaling="spline")
    with pytest.raises(ValueError, match="references\\[...\\]=6 should be <= 5"):
        compare({}, demos, scaling="dtw", references=[6])
    with pytest.raises(ValueError, match="should be distinct"):
        compare({"X1": demos[0]}, demos)
    with pytest.raises(TypeError, match="trajectories should be a dict"):
        compare([demos[0]], demos)
    with pytest.raises(ValueError, match=r"path should have shape \(P, 2\), got \(3,\)"):
        warp_onto_reference(demos[0], [0, 1, 2], 3)
    with pytest.raises(ValueError, match="n=0 should be >= 1"):
        default_references(demos, n=0)
    with pytest.raises(ValueError, match="demo_names should have one name per demonstration"):
        compare({}, demos, demo_names=["a"])


# ---------------------------------------------------------------------------
# references, compare_all, output
# ---------------------------------------------------------------------------
def test_default_references_follow_the_quantile_rule():
    rng = np.random.default_rng(5)
    demos = [np.column_stack([np.linspace(0, 1, 60 + 3 * m) * 10, rng.normal(size=60 + 3 * m)
                              * (0.2 + 0.3 * m)]) for m in range(9)]
    refs = default_references(demos)
    # independent computation: rank by the sum of eq. (8) differences after linear scaling
    length = int(round(np.mean([len(d) for d in demos])))
    scaled = [scale_linear(d, length) for d in demos]
    sums = np.array([sum(rms_difference(a, b) for b in scaled) for a in scaled])
    order = np.argsort(sums)
    assert refs == sorted(int(order[r]) for r in (2, 4, 6))   # ranks 2, 4, 6 of 0..8
    assert default_references(demos[:3]) == [0, 1, 2]
    assert len(set(default_references(demos[:4]))) == 3


def test_dtw_default_references_are_demonstrations(demos):
    gen = {"g": demos[0] * 0.0 + demos[0].mean(axis=0)}
    res = compare(gen, demos, scaling="dtw", column_names=COLUMNS)
    assert res.references == default_references(demos, column_names=COLUMNS)
    assert len(res.references) == 3
    assert all(name.startswith("X") for name in res.reference_names)


def test_compare_all_runs_linear_then_each_reference(demos):
    gens = {"a": demos[0] + 2.0, "b": demos[5] * 1.02}
    results = compare_all(gens, demos, references=[0, 3, 5], column_names=COLUMNS)
    assert [r.label for r in results] == ["linear", "dtw (X1)", "dtw (X4)", "dtw (X6)"]
    assert [r.lengths for r in results] == [[99], [80], [90], [120]]
    for r in results[1:]:
        single = compare(gens, demos, scaling="dtw", references=r.references,
                         column_names=COLUMNS)
        np.testing.assert_array_equal(single.matrix, r.matrix)
    assert len(compare_all(gens, demos, column_names=COLUMNS)) == 4
    other = compare({"c": demos[0]}, demos)
    with pytest.raises(ValueError, match=r"results\[1\] compares \['c'"):
        format_summary([results[0], other])
    text = format_summary(results)
    assert "dtw (X4)" in text and "best generalized" in text
    for name in ["a", "b", "X1", "X6"]:
        assert any(line.startswith(name) for line in text.splitlines())


def test_to_dict_is_json_and_format_table(demos):
    res = compare({"g": demos[0] + 1.0}, demos, scaling="dtw", references=[2],
                  column_names=COLUMNS)
    d = json.loads(json.dumps(res.to_dict()))
    assert set(d) == {"scaling", "label", "names", "n_generalized", "references",
                      "reference_names", "lengths", "columns", "matrix", "cumulative"}
    assert d["scaling"] == "dtw" and d["references"] == [2] and d["reference_names"] == ["X3"]
    assert d["n_generalized"] == 1 and d["columns"] == ["x", "y", "z"]
    np.testing.assert_allclose(d["matrix"], res.matrix)
    np.testing.assert_allclose(d["cumulative"], res.cumulative)
    assert res.best() == "g"
    table = res.format_table()
    lines = table.splitlines()
    assert "dtw (X3)" in lines[0] and "cumulative" in lines[1]
    assert len(lines) == 2 + 1 + 1 + len(demos)      # title, header, rows, separator
    assert isinstance(res, ComparisonResult)


# ---------------------------------------------------------------------------
# names: the demonstrations' short file names
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("paths, expected", [
    (["a/c_1.csv", "a/c_2.csv"], ["c_1.csv", "c_2.csv"]),
    (["d/a/c_1.csv", "d/b/c_1.csv", "d/a/c_2.csv"], ["a/c_1.csv", "b/c_1.csv", "c_2.csv"]),
    # each name only as long as it must be: x/y/c.csv differs from z/y/c.csv only at x
    (["x/y/c.csv", "z/y/c.csv", "y/d.csv"], ["x/y/c.csv", "z/y/c.csv", "d.csv"]),
    # a path that is the tail of another keeps all of itself; the other one more
    (["c.csv", "a/c.csv"], ["c.csv", "a/c.csv"]),
    (["/data/run1/c.csv", "/data/run2/c.csv"], ["run1/c.csv", "run2/c.csv"]),
    (["same.csv", "same.csv"], ["same.csv", "same.csv"]),    # cannot be told apart
    (["only.csv"], ["only.csv"]),
])
def test_short_names_by_hand(paths, expected):
    assert short_names(paths) == [str(PurePath(e)) for e in expected]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.sampled_from(["a", "b", "c.csv"]), min_size=1, max_size=4),
                min_size=1, max_size=6, unique_by=tuple))
def test_short_names_are_the_shortest_distinct_tails(parts):
    paths = [str(PurePath(*p)) for p in parts]
    names = short_names(paths)
    assert len(set(names)) == len(names)                  # distinct paths, distinct names
    for p, name in zip(parts, names):
        k = len(PurePath(name).parts)
        assert tuple(p[-k:]) == PurePath(name).parts      # a tail of its path
        shorter = tuple(p[-(k - 1):]) if k > 1 else None  # and one part less is not enough
        assert shorter is None or any(tuple(q[-(k - 1):]) == shorter
                                      for q in parts if q != p)


def _with_sources(demos, sources):
    from keytraj.io import Demonstration

    return [Demonstration(time=np.arange(len(d)) * 0.01, data=d, columns=COLUMNS, source=s)
            for d, s in zip(demos, sources)]


def test_demonstrations_are_named_by_their_files(demos):
    files = [f"rec/{'ab'[m % 2]}/demo_{m // 2}.csv" for m in range(6)]
    res = compare({"g": demos[0]}, _with_sources(demos, files))
    assert res.names == ["g", "a/demo_0.csv", "b/demo_0.csv", "a/demo_1.csv",
                         "b/demo_1.csv", "a/demo_2.csv", "b/demo_2.csv"]
    np.testing.assert_array_equal(res.matrix, compare({"g": demos[0]}, demos,
                                                      column_names=COLUMNS).matrix)
    # a fitted learner's sources_, the DTW labels and the JSON say the same
    learner = SimpleNamespace(demonstrations_=demos, columns_=COLUMNS, sources_=files)
    results = compare_all({"g": demos[0]}, learner, references=[3])
    assert results[1].label == "dtw (b/demo_1.csv)"
    assert results[1].to_dict()["reference_names"] == ["b/demo_1.csv"]
    # demo_names= still wins
    named = compare({"g": demos[0]}, learner, demo_names=list("uvwxyz"))
    assert named.names[1:] == list("uvwxyz")


def test_names_fall_back_to_x1_xm(demos):
    x_names = [f"X{m + 1}" for m in range(6)]
    files = [f"d{m}.csv" for m in range(6)]
    # plain arrays, a source missing, a learner without sources_, the same file twice, and
    # a file named like a generalized trajectory
    assert compare({}, demos).names == x_names
    assert compare({}, _with_sources(demos, files[:5] + [None])).names == x_names
    assert compare({}, SimpleNamespace(demonstrations_=demos)).names == x_names
    assert compare({}, _with_sources(demos, files[:5] + ["d0.csv"])).names == x_names
    assert compare({"d3.csv": demos[0]}, _with_sources(demos, files)).names[1:] == x_names
    assert compare({"g": demos[0]}, _with_sources(demos, files)).names[1:] == files
