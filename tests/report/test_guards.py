"""Every guard and boundary of the report's helpers, pinned at and beside its limit."""
import numpy as np
import pytest

from keytraj.report._common import MAX_DISPLAY_POINTS, thin
from keytraj.report._figures import _box_stats
from keytraj.report._sections import Num, fmt, num, static_image


def test_thin_keeps_every_sample_up_to_the_limit_and_the_ends_beyond():
    np.testing.assert_array_equal(thin(MAX_DISPLAY_POINTS), np.arange(MAX_DISPLAY_POINTS))
    idx = thin(MAX_DISPLAY_POINTS + 1)
    assert idx.size == MAX_DISPLAY_POINTS and idx[0] == 0 and idx[-1] == MAX_DISPLAY_POINTS
    assert np.all(np.diff(idx) >= 1)
    np.testing.assert_array_equal(thin(5, limit=5), np.arange(5))
    np.testing.assert_array_equal(thin(6, limit=5), [0, 1, 2, 4, 5])  # rounded, not cut
    np.testing.assert_array_equal(thin(10, limit=4), [0, 3, 6, 9])


def test_fmt_and_num_cells():
    assert fmt(None) == "-" and fmt(float("inf")) == "inf" and fmt(-np.inf) == "-inf"
    assert fmt(np.nan) == "nan" and fmt(12345.678) == "1.235e+04" and fmt(0.5) == "0.5"
    assert fmt(1234.5678) == "1235" and fmt(1234.5678, 6) == "1234.57"
    assert fmt(7) == "7"  # an integer as it is
    assert num(True) == "yes" and num(np.bool_(False)) == "no"
    assert num(3) == Num("3", "3.0")
    assert num(0.1 + 0.2) == Num("0.3", "0.30000000000000004")  # the full value kept
    assert num(np.float64(-np.inf)) == Num("-inf", "-inf")
    assert num("demonstration 2") == "demonstration 2" and num(None) == "None"


def test_box_stats_are_tukeys_as_matplotlib_computes_them():
    from matplotlib import cbook

    rng = np.random.default_rng(3)
    for x in (rng.lognormal(size=200), rng.integers(0, 5, size=50).astype(float),
              np.r_[rng.normal(size=100), 40.0, -40.0]):
        ref = cbook.boxplot_stats(x, whis=1.5)[0]
        got = _box_stats(x)
        np.testing.assert_allclose(got, [ref["q1"], ref["med"], ref["q3"], ref["whislo"],
                                         ref["whishi"]], rtol=1e-12)


def test_box_stats_fences_are_inclusive():
    # sorted [0, 1, 2, 3, 4, v]: q1 = 1.25, q3 = 3.75 for any v >= 4, so the upper fence
    # is 3.75 + 1.5 * 2.5 = 7.5
    assert _box_stats([0, 1, 2, 3, 4, 7.5]) == (1.25, 2.5, 3.75, 0, 7.5)
    assert _box_stats([0, 1, 2, 3, 4, 7.5 + 1e-9])[4] == 4
    assert _box_stats([np.nan, np.inf]) is None  # nothing finite: no box
    assert _box_stats([np.nan, 2.0, np.inf, 2.0])[:3] == (2.0, 2.0, 2.0)


def test_a_figure_that_cannot_be_drawn_gets_no_image():
    def fails():
        raise ValueError("model should have position columns to plot")

    def bug():
        raise TypeError("unsupported operand")

    assert static_image(fails) is None
    with pytest.raises(TypeError, match="unsupported operand"):  # a bug is not hidden
        static_image(bug)


@pytest.mark.parametrize("n, rotated", [(8, False), (9, True)])
def test_screening_labels_rotate_beyond_eight(n, rotated):
    from types import SimpleNamespace

    from keytraj.report.plotting import screening_figure

    rng = np.random.default_rng(0)
    units = [f"u{i}" for i in range(n)]
    samples = {u: rng.lognormal(size=30) for u in units}
    res = SimpleNamespace(units=units, flagged=[], groups=None,
                          samples=[SimpleNamespace(orientation=None)],
                          pooled=lambda u, q, block="position": samples[u])
    ticks = screening_figure(res).axes[-1].get_xticklabels()
    assert [t.get_text() for t in ticks] == units
    assert ticks[0].get_rotation() == (45 if rotated else 0)


@pytest.mark.parametrize("k, annotated", [(20, True), (21, False)])
def test_heatmap_writes_its_values_up_to_twenty_rows(k, annotated, tmp_path, monkeypatch):
    import matplotlib.axes

    from keytraj.report import plotting

    calls = []
    original = matplotlib.axes.Axes.text

    def count(self, *args, **kwargs):
        calls.append(args)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "text", count)
    names = [f"X{i}" for i in range(k)]
    A = np.abs(np.subtract.outer(np.arange(k), np.arange(k))).astype(float)
    plotting.plot_comparison_heatmap(names, A, tmp_path / "h.png")
    assert len(calls) == (k * k if annotated else 0)
