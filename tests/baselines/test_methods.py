"""Tests of keytraj.baselines.methods: the registry, fit_baselines, fit_methods."""
from __future__ import annotations

import numpy as np
import pytest

from keytraj.baselines import (
    BASELINES,
    AsfourBaseline,
    CalinonBaseline,
    GMRBaseline,
    fit_baselines,
    make_method,
)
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
