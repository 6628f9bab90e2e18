"""Tests of keytraj.baselines.methods: the registry, fit_baselines, fit_methods."""
from __future__ import annotations

import numpy as np
import pytest

from keytraj.baselines import (
    BASELINES,
    METHODS,
    AsfourBaseline,
    CalinonBaseline,
    GMRBaseline,
    fit_baselines,
    fit_method,
    fit_methods,
    make_method,
    run_comparison,
)
from keytraj.baselines.methods import method_class, needs_learner
from keytraj.learner import TrajectoryLearner

from .cases import LEARNER_PARAMS


def test_fit_equals_fit_from_a_learner_with_the_same_parameters(panel, learner):
    for cls in (CalinonBaseline, AsfourBaseline):
        direct = cls(learner_params=LEARNER_PARAMS).fit(panel.demonstrations, times=panel.times,
                                                       columns=panel.columns)
        reused = cls.from_learner(learner)
        np.testing.assert_allclose(direct.trajectory_, reused.trajectory_, rtol=1e-12)
        assert direct.columns_ == tuple(panel.columns)


def test_registry_and_fit_baselines(learner):
    assert set(BASELINES) == {"calinon", "asfour", "gmr"}
    assert isinstance(make_method("KeyTraj", n_clusters=8), TrajectoryLearner)
    assert isinstance(make_method("gmr", n_components=3), GMRBaseline)
    assert make_method("gmr", n_components=3).n_components == 3
    with pytest.raises(ValueError, match=r"name should be one of \['keytraj', 'calinon'"):
        make_method("dmp")
    fitted = fit_baselines(learner, ("calinon", "asfour"))
    assert list(fitted) == ["calinon", "asfour"]
    assert all(est.columns_ == learner.columns_ for est in fitted.values())
    with pytest.raises(ValueError, match="methods should name baselines only"):
        fit_baselines(learner, ("keytraj",))


def test_one_table_names_every_method():
    import keytraj.baselines as pkg
    from keytraj.baselines import METHODS, PAPER_LABELS, DBABaseline

    assert METHODS == ("keytraj", "calinon", "asfour", "gmr", "dba")
    assert tuple(PAPER_LABELS) == METHODS
    assert PAPER_LABELS["keytraj"] == "Gen1" and PAPER_LABELS["dba"] == "DBA"
    for name in pkg.__all__:                      # every public name resolves
        assert getattr(pkg, name) is not None, name
    assert pkg.EXTRA_BASELINES == {"dba": DBABaseline}
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        pkg.nope  # noqa: B018


def test_the_method_names_import_without_numpy():
    # the command line builds click.Choice(METHODS) at import time: keytraj --help
    # must not pay for NumPy, SciPy or scikit-learn
    import subprocess
    import sys

    code = ("import sys; from keytraj.baselines.methods import METHODS; "
            "print(sorted(m for m in ('numpy', 'scipy', 'sklearn', 'numba') "
            "if m in sys.modules), len(METHODS))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["[]", "5"]


# ------------------------------------------------- each method fits only what it needs
@pytest.fixture(scope="module")
def panel_files(panel):
    """The short panel as Demonstration objects with file-like sources (two folders)."""
    from keytraj.io import Demonstration

    return [Demonstration(time=t, data=x, columns=panel.columns,
                          source=f"rec/s{m // 2 + 1}/demo_{m % 2 + 1}.csv")
            for m, (t, x) in enumerate(zip(panel.times, panel.demonstrations))]


@pytest.fixture
def count_learner_fits(monkeypatch):
    """Count the TrajectoryLearner fits (they still run)."""
    calls = []
    fit = TrajectoryLearner.fit

    def counted(self, *args, **kwargs):
        calls.append(self)
        return fit(self, *args, **kwargs)

    monkeypatch.setattr(TrajectoryLearner, "fit", counted)
    return calls


def test_the_method_table_agrees_with_the_classes():
    from keytraj.baselines._base import FromLearner, FromPreprocessed

    assert [needs_learner(m) for m in METHODS] == [True, True, True, False, False]
    assert needs_learner(" GMR ") is False
    for m in METHODS[1:]:
        cls = method_class(m)
        assert issubclass(cls, FromLearner) is needs_learner(m)
        assert issubclass(cls, FromPreprocessed) is not needs_learner(m)
    with pytest.raises(ValueError, match=r"name should be one of \["):
        needs_learner("dmp")


@pytest.mark.parametrize("method, params", [
    ("gmr", {}),
    ("dba", {}),
    # the learner's preprocessing settings and output rate reach the baseline
    ("gmr", {"rate": 80.0, "learning_rate": 50.0, "smoothing_window": 4}),
    ("dba", {"rate": 80.0, "learning_rate": 50.0, "smoothing_window": 4}),
    ("dba", {"rate": 80.0, "learning_rate": None}),
])
def test_gmr_and_dba_fit_without_the_learner_as_they_would_from_it(
        method, params, panel_files, count_learner_fits):
    kw = dict(params, gmr_components=3, **LEARNER_PARAMS)
    learner, alone = fit_method(method, panel_files, **kw)
    assert learner is None and count_learner_fits == []
    via, derived = fit_method(method, panel_files, with_learner=True, **kw)
    assert isinstance(via, TrajectoryLearner) and len(count_learner_fits) == 1
    assert derived.learner_ is via and not hasattr(alone, "learner_")
    assert derived.timings_["preprocessing"] == via.timings_["preprocessing"]
    assert "preprocessing" in alone.timings_           # timed by itself
    # the same rates, demonstrations and trajectory, bit for bit
    learning_rate = params.get("learning_rate", 100.0)  # the learner's default
    assert alone.dt_ == via.dt_ == 1.0 / (learning_rate or params["rate"])
    np.testing.assert_array_equal(alone.time_, derived.time_)
    np.testing.assert_array_equal(alone.trajectory_, derived.trajectory_)
    assert alone.sources_ == derived.sources_ == [d.source for d in panel_files]
    if method == "gmr":                                 # the default seed, both routes
        assert alone.random_state == derived.random_state == 0


@pytest.mark.parametrize("method", ["calinon", "asfour", "keytraj"])
def test_methods_on_the_key_points_fit_the_learner_once(method, panel_files,
                                                        count_learner_fits):
    learner, est = fit_method(method, panel_files, **LEARNER_PARAMS)
    assert isinstance(learner, TrajectoryLearner) and len(count_learner_fits) == 1
    assert (est is learner) if method == "keytraj" else (est.learner_ is learner)


def test_fit_methods_fits_the_learner_once_and_derives_the_rest(panel_files,
                                                               count_learner_fits):
    learner, fitted = fit_methods(panel_files, ["dba", "keytraj", "gmr", "calinon"],
                                  gmr_components=3, params=LEARNER_PARAMS)
    assert len(count_learner_fits) == 1 and list(fitted) == ["dba", "keytraj", "gmr",
                                                             "calinon"]
    assert fitted["keytraj"] is learner
    assert all(fitted[m].learner_ is learner for m in ("dba", "gmr", "calinon"))
    _, alone = fit_methods(panel_files, ["dba", "gmr"], gmr_components=3,
                           params=LEARNER_PARAMS)
    assert len(count_learner_fits) == 1
    for m in ("dba", "gmr"):
        np.testing.assert_array_equal(alone[m].trajectory_, fitted[m].trajectory_)


def test_a_comparison_without_keytraj_names_the_demonstrations_by_file(panel_files,
                                                                       count_learner_fits):
    report = run_comparison(panel_files, ["gmr", "dba"], gmr_components=3,
                            params=LEARNER_PARAMS)
    assert report["model"] is None and count_learner_fits == []
    assert set(report["estimators"]) == {"gmr", "dba"}
    linear = report["results"][0]
    assert linear.names == ["gmr (GMM/GMR)", "dba (DBA)", "s1/demo_1.csv", "s1/demo_2.csv",
                            "s2/demo_1.csv", "s2/demo_2.csv"]
    # the demonstrations compared are the preprocessed ones, as with the learner
    with_learner = run_comparison(panel_files, ["keytraj", "gmr", "dba"], gmr_components=3,
                                  params=LEARNER_PARAMS)
    assert len(count_learner_fits) == 1
    other = with_learner["results"][0]
    assert other.names[1:] == linear.names
    np.testing.assert_array_equal(other.matrix[1:, 1:], linear.matrix)
    assert [r.label for r in with_learner["results"]] == [r.label for r in report["results"]]
    # one baseline alone, and the printed and JSON forms with and without the timings
    single = run_comparison(panel_files, ["dba"], params=LEARNER_PARAMS)
    assert single["results"][0].names[0] == "dba (DBA)" and single["model"] is None
    from keytraj.baselines import comparison_to_dict, format_comparison

    text = format_comparison(report, timings=True)
    assert "cumulative eq. (8)" in text and "CPU times, gmr (GMM/GMR) (Table III):" in text
    assert "CPU times" not in format_comparison(report)
    assert set(comparison_to_dict(report, timings=True)["timings"]) == {"gmr (GMM/GMR)"}
    assert "timings" not in comparison_to_dict(report)
    assert "CPU times, keytraj (Gen1) (Table II):" in format_comparison(with_learner,
                                                                        timings=True)


def test_the_old_import_path_keeps_fitting_the_learner(panel_files, count_learner_fits):
    import sys

    sys.modules.pop("keytraj.methods", None)
    with pytest.deprecated_call(match="use keytraj.baselines.methods"):
        from keytraj.methods import fit_method as old_fit_method

    learner, est = old_fit_method("dba", panel_files, **LEARNER_PARAMS)
    assert isinstance(learner, TrajectoryLearner) and est.learner_ is learner
    assert len(count_learner_fits) == 1
