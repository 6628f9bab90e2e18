"""Tests for keytraj.report.plotting: every figure is a valid, non-blank PNG of a fitted model."""
import os
import warnings

import numpy as np
import pytest

from keytraj import KeytrajWarning
from keytraj.report import plotting
from keytraj.learner import TrajectoryLearner
from keytraj.screening import screen
from keytraj.datasets import painting_panel

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def model():
    s = painting_panel(duration_scale=0.3, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)  # Q adapted to the short data
        return TrajectoryLearner().fit(s.demonstrations, times=s.times, columns=s.columns)


@pytest.fixture(scope="module")
def screening_result():
    s = painting_panel(n_subjects=4, jerky_subjects=(4,), duration_scale=0.3, random_state=0)
    return screen(s.demonstrations, groups=s.subjects, times=s.times, columns=s.columns)


@pytest.fixture
def no_refit(monkeypatch):
    """Plots must read the fitted attributes, never rerun the pipeline."""
    def refuse(*args, **kwargs):
        raise AssertionError("a plotting function called TrajectoryLearner.fit")
    monkeypatch.setattr(TrajectoryLearner, "fit", refuse)


def check_png(path, min_size=(300, 300)):
    """The file is a PNG of a plausible size that is not a single colour."""
    from matplotlib.image import imread

    path = os.fspath(path)
    with open(path, "rb") as fh:
        assert fh.read(8) == PNG_SIGNATURE
    assert os.path.getsize(path) > 5000
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] >= min_size[0] and img.shape[1] >= min_size[1]
    rgb = np.round(img[..., :3] * 255).astype(np.int64)
    assert rgb.reshape(-1, 3).std(axis=0).max() > 10             # not blank
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    assert np.unique(packed).size > 20                           # more than a few colours
    # no temporary file left next to it
    folder = os.path.dirname(path)
    assert not [f for f in os.listdir(folder) if f.endswith(".tmp")]


def test_candidate_key_points_of_a_chosen_demo(model, tmp_path, no_refit):
    check_png(plotting.plot_candidate_key_points(model, tmp_path / "c.png", demo=0))
    with pytest.raises(ValueError, match="demo=99 should be <= 11"):
        plotting.plot_candidate_key_points(model, tmp_path / "c.png", demo=99)


def test_plot_all(model, screening_result, tmp_path, no_refit):
    """Figs. 2, 6, 7, 8, 9 and 10 (each plot_* function is called by plot_all)."""
    folder = tmp_path / "figs" / "nested"
    out = plotting.plot_all(model, folder, screening=screening_result)
    assert set(out) == {"candidate_key_points", "delta_key_points", "aligned_clusters",
                        "generalized", "orientation", "screening"}
    for p in out.values():
        assert p.parent == folder
        check_png(p)
    # the single-figure functions return the path they were given
    assert plotting.plot_generalized(model, tmp_path / "g.png") == tmp_path / "g.png"


def test_plot_screening(screening_result, model, tmp_path):
    check_png(plotting.plot_screening(screening_result, tmp_path / "fig5.png"))
    check_png(plotting.plot_screening(screening_result, tmp_path / "fig5o.png",
                                      block="orientation"))
    gen = plotting.generalized_motion(model)
    assert gen["position"]["speed"].shape == (model.trajectory_.shape[0],)
    check_png(plotting.plot_screening(screening_result, tmp_path / "fig10.png",
                                      extra={"X_gen": gen}))
    with pytest.raises(ValueError, match="block should be 'position' or 'orientation'"):
        plotting.plot_screening(screening_result, tmp_path / "x.png", block="both")


def test_comparison_and_cumulative(tmp_path):
    names = ["Gen1", "Gen2", "Gen3"] + [f"X{i}" for i in range(1, 13)]
    rng = np.random.default_rng(0)
    A = np.abs(rng.normal(size=(15, 15)))
    A = A + A.T
    np.fill_diagonal(A, 0.0)
    check_png(plotting.plot_comparison_heatmap(names, A, tmp_path / "fig14.png"))
    cum = {"linear": A.sum(axis=1)[:3], "DTW X4": A.sum(axis=1)[3:6],
           "DTW X5": A.sum(axis=1)[6:9]}
    check_png(plotting.plot_cumulative(names[:3], cum, tmp_path / "fig15.png"),
              min_size=(200, 300))
    with pytest.raises(ValueError, match=r"shape \(15, 15\) to match names, got \(3, 3\)"):
        plotting.plot_comparison_heatmap(names, A[:3, :3], tmp_path / "x.png")
    with pytest.raises(ValueError, match=r"cumulative_by_case\['linear'\] should have shape"):
        plotting.plot_cumulative(names[:2], cum, tmp_path / "x.png")


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    target = tmp_path / "fig14.png"
    target.write_bytes(b"old")

    def boom(self, *args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        plotting.plot_comparison_heatmap(["a", "b"], np.eye(2), target)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["fig14.png"]


def test_errors(tmp_path):
    with pytest.raises(ValueError, match="fitted TrajectoryLearner"):
        plotting.plot_generalized(TrajectoryLearner(), tmp_path / "g.png")
    with pytest.raises(FileNotFoundError, match="existing folder"):
        plotting.plot_comparison_heatmap(["a", "b"], np.eye(2), tmp_path / "no" / "h.png")


def test_orientation_needs_angle_columns(model, tmp_path):
    import copy

    m = copy.copy(model)
    m.columns_ = ("x", "y", "z", "a", "b", "c")
    with pytest.raises(ValueError, match="roll/pitch/yaw columns"):
        plotting.plot_orientation(m, tmp_path / "o.png")


@pytest.mark.parametrize("columns", [("x", "y"), ("x",)])
def test_fewer_position_columns(model, tmp_path, columns):
    """Figs. 8 and 7 fall back to 2-D (x-y) and 1-D (value over time)."""
    import copy

    d = len(columns)
    m = copy.copy(model)
    m.columns_ = columns
    m.demonstrations_ = [x[:, :d] for x in model.demonstrations_]
    m.key_points_ = model.key_points_[..., :d]
    m.trajectory_ = model.trajectory_[:, :d]
    check_png(plotting.plot_generalized(m, tmp_path / "g.png"))
    check_png(plotting.plot_candidate_key_points(m, tmp_path / "c.png"))
    with pytest.raises(ValueError, match="roll/pitch/yaw"):
        plotting.plot_orientation(m, tmp_path / "o.png")


def test_plot_dimensions_draws_x_gen_in_the_band_on_its_time(model, tmp_path, no_refit):
    from keytraj.report import MAX_DISPLAY_POINTS, aligned_band

    check_png(plotting.plot_dimensions(model, tmp_path / "dims.png"))
    fig = plotting.dimensions_figure(model)
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    assert [ax.get_ylabel() for ax in axes] == list(model.columns_)
    t, aligned = aligned_band(model)
    # the band at MAX_DISPLAY_POINTS evenly spread reference frames, first and last kept
    keep = np.unique(np.linspace(0, t.size - 1, MAX_DISPLAY_POINTS).round().astype(int))
    assert t.size > MAX_DISPLAY_POINTS
    t, aligned = t[keep], aligned[:, keep]
    for d, ax in enumerate(axes):
        gen = next(line for line in ax.get_lines() if line.get_label() == "X_gen")
        np.testing.assert_array_equal(gen.get_xdata(), model.time_)
        np.testing.assert_array_equal(gen.get_ydata(), model.trajectory_[:, d])
        band = ax.collections[0].get_paths()[0].vertices  # the min-max fill
        assert band[:, 0].min() == 0.0 and band[:, 0].max() == pytest.approx(t[-1])
        assert band[:, 1].min() == aligned[..., d].min()
        assert band[:, 1].max() == aligned[..., d].max()


def test_one_dimension_draws_the_demonstrations_on_x_gens_time(model):
    """Fig. 8 with one position column: value against time, every demonstration warped
    onto X_gen's time by its DTW path, so that all end where X_gen ends."""
    import copy

    m = copy.copy(model)
    m.columns_ = ("x",)
    m.demonstrations_ = [x[:, :1] for x in model.demonstrations_]
    m.trajectory_ = model.trajectory_[:, :1]
    ax = plotting.generalized_figure(m).axes[0]
    lines = ax.get_lines()
    demos, gen = lines[:-1], lines[-1]
    assert len(demos) == len(m.demonstrations_) and gen.get_label() == "X_gen"
    lengths = {x.shape[0] for x in m.demonstrations_}
    assert len(lengths) > 1  # on their own time they would end apart
    end = m.time_[-1]
    for line, X in zip(demos, m.demonstrations_):
        t = np.asarray(line.get_xdata())
        assert t.shape == (X.shape[0],) and t[0] == 0.0 and np.all(np.diff(t) >= 0)
        assert abs(t[-1] - end) <= 0.5 / m.rate_ + 1e-9
        np.testing.assert_array_equal(line.get_ydata(), X[:, 0])


def test_screening_units_are_labelled_by_their_short_names(tmp_path):
    from keytraj.io import Demonstration

    s = painting_panel(n_subjects=2, duration_scale=0.3, random_state=0)
    paths = [f"/data/{'ab'[m % 2]}/demo{m // 2}.csv" for m in range(len(s.demonstrations))]
    demos = [Demonstration(time=t, data=X, columns=tuple(s.columns), source=p, units="mm")
             for t, X, p in zip(s.times, s.demonstrations, paths)]
    res = screen(demos)
    fig = plotting.screening_figure(res)
    labels = [t.get_text() for t in fig.axes[-1].get_xticklabels()]
    assert labels == [p.removeprefix("/data/") for p in paths]  # a/demo0.csv, b/demo0.csv
    title = fig.axes[0].get_title()
    assert "\n" in title  # two lines: one would be clipped at a few boxes' width

