"""A model file written by keytraj 0.2 (before the redesign) still loads and works.

``tests/data/model_keytraj_0.2.npz`` was written by keytraj 0.2 (commit dcb04b3) with::

    s = keytraj.synthetic.painting_panel(n_subjects=1, random_state=3, duration_scale=0.15)
    TrajectoryLearner(n_clusters=16).fit(s.demonstrations[:3], times=s.times[:3],
                                         columns=s.columns).save(path)

Its parameters carry the old names (``eps_low``, ``eps_high``, ``lbg_epsilon``), which
loading maps onto today's without a warning to the user, who did not write them.
"""
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from keytraj import TrajectoryLearner

OLD = Path(__file__).parent / "data" / "model_keytraj_0.2.npz"


@pytest.fixture(scope="module")
def old_model():
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # no FutureWarning for names the user never typed
        return TrajectoryLearner.load(OLD)


def test_old_parameter_names_are_today_s(old_model):
    with np.load(OLD, allow_pickle=False) as z:
        stored = json.loads(str(z["__meta__"]))["params"]
    assert {"eps_low", "eps_high", "lbg_epsilon"} <= set(stored)   # the file's own names
    params = old_model.get_params()
    assert params["n_clusters"] == 16
    assert params["epsilon_low"] == stored["eps_low"]
    assert params["epsilon_high"] == stored["eps_high"]
    assert params["lbg_perturbation"] == stored["lbg_epsilon"]
    assert not {"eps_low", "eps_high", "lbg_epsilon"} & set(params)


def test_old_model_is_a_working_model(old_model, tmp_path):
    m = old_model
    n, D = m.trajectory_.shape
    assert D == 6 and n == m.time_.shape[0] and np.all(np.diff(m.time_) > 0)
    assert len(m.demonstrations_) == 3
    assert "HMM:" in m.summary()
    # saved again by this version and read back: the same arrays
    path = tmp_path / "again.npz"
    m.save(path)
    again = TrajectoryLearner.load(path)
    np.testing.assert_array_equal(again.trajectory_, m.trajectory_)
    np.testing.assert_array_equal(again.key_points_, m.key_points_)
    assert again.get_params() == m.get_params()
