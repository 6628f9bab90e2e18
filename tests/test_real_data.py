"""End to end on the 8 real contour demonstrations (KU Leuven tool recordings).

Data: ``data_demo_{c,d,e,f}_{1,2}.dat`` of trajectory-invariants/invariants_mat
(Vochten et al., KU Leuven, MIT licence), read in place from
``../shared/data/tool-demos/contour`` (or ``$KEYTRAJ_CONTOUR_DATA``), never copied.
The numbers behind every tolerance are in ``docs/real-data.md`` and are printed by
``python examples/real_contour.py``.

Measured spread of the demonstrations (positions, 100 Hz): the four letters hold
the tool at four orientations, and the tracked point sits off the tool tip, so the
letters' paths are offset from each other: mean distance after DTW between two
demonstrations of one letter 3-7 mm, of two letters 33-60 mm; the DTW mean of all 8
is 24-31 mm from each demonstration (no central path can do much better); the
start points lie 27-48 mm from their mean.
"""
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

import keytraj
from keytraj import KeytrajWarning, TrajectoryLearner
from keytraj.baselines.compare import compare_all, scale_dtw

DATA = Path(os.environ.get(
    "KEYTRAJ_CONTOUR_DATA",
    Path(__file__).resolve().parents[2] / "shared" / "data" / "tool-demos" / "contour"))
NAMES = [f"data_demo_{g}_{i}.dat" for g in "cdef" for i in (1, 2)]
PATHS = [DATA / n for n in NAMES]

pytestmark = pytest.mark.skipif(
    not all(p.is_file() for p in PATHS),
    reason=f"real contour demonstrations not found in {DATA} (set KEYTRAJ_CONTOUR_DATA "
           "to the folder holding data_demo_{c,d,e,f}_{1,2}.dat)")

#: A tuned setting (docs/real-data.md): positions, 100 Hz in and out, Q = 16; the
#: defaults are tested in test_defaults_stay_central_on_the_native_rate_recordings.
PARAMS = dict(rate=100, n_symbols=16)


@pytest.fixture(scope="module")
def raw():
    """The 8 files as loaded (x, y, z, roll, pitch, yaw); d and f warn of gimbal lock."""
    with pytest.warns(KeytrajWarning, match="gimbal lock") as record:
        demos = keytraj.load_demonstrations(PATHS)
    return demos, [str(w.message) for w in record]


@pytest.fixture(scope="module")
def positions(raw):
    demos, _ = raw
    return [keytraj.Demonstration(d.time, d.data[:, :3], ("x", "y", "z"), d.source, d.units)
            for d in demos]


@pytest.fixture(scope="module")
def model(positions):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fit itself adapts nothing on this data
        return TrajectoryLearner(**PARAMS).fit(positions)


# ----------------------------------------------------------------------------- loader
def test_loader_columns_units_and_irregular_time(raw):
    demos, _ = raw
    assert len(demos) == 8
    for d in demos:
        assert d.columns == ("x", "y", "z", "roll", "pitch", "yaw")
        assert d.units == "m"
        assert 2200 <= d.n_samples <= 3200
        steps = np.diff(d.time)
        # the README: irregular steps of 0.1 to 5 ms within one file
        assert steps.min() > 0
        assert steps.max() <= 5.1e-3
        assert steps.max() / steps.min() > 1.2, d.source
        assert 4.5 <= d.time[-1] - d.time[0] <= 7.5
        # positions in metres: the tool stays within a metre-sized workspace
        assert np.all(np.abs(d.data[:, :3]) < 2.0)
        assert np.ptp(d.data[:, 0]) > 0.4  # the contour spans ~0.5 m along x
    all_steps = np.concatenate([np.diff(d.time) for d in demos])
    assert all_steps.min() < 0.5e-3 and all_steps.max() > 4e-3


def test_loader_warns_gimbal_lock_only_for_d_and_f(raw):
    _, messages = raw
    warned = sorted(Path(m.split(":")[0]).name for m in messages)
    assert warned == [n for n in NAMES if "_d_" in n or "_f_" in n]
    assert all("quat" in m for m in messages)  # the warning names the way out


def test_loader_quaternions_w_first_and_sign_consistent(positions):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no gimbal-lock warning without Euler angles
        demos = keytraj.load_demonstrations(PATHS, orientation="quat")
    for d, p in zip(demos, positions):
        assert d.columns == ("x", "y", "z", "qw", "qx", "qy", "qz")
        np.testing.assert_array_equal(d.data[:, :3], p.data)
        q = d.data[:, 3:]
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)  # no q -> -q jumps
    # the four letters hold the tool differently: the rotation about y of the first
    # sample (angle of the quaternion's rotation) is ~180, 90, 0, 90 degrees
    angles = [np.degrees(2 * np.arccos(min(1.0, abs(d.data[0, 3])))) for d in demos]
    np.testing.assert_allclose(angles, [180, 180, 90, 90, 0, 0, 90, 90], atol=15)


# ---------------------------------------------------------------------------- learner
def test_generalized_trajectory_shape_time_and_columns(model, positions):
    assert model.columns_ == ("x", "y", "z")
    assert model.rate_ == 100.0
    assert np.isfinite(model.trajectory_).all()
    L = model.trajectory_.shape[0]
    assert model.trajectory_.shape == (L, 3) and model.time_.shape == (L,)
    np.testing.assert_allclose(np.diff(model.time_), 0.01, rtol=1e-12)
    assert model.time_[0] == 0.0
    # eq. (5): the length is the mean resampled length (4.9-6.8 s demonstrations)
    assert abs(L - model.lengths_.mean()) <= 1
    assert model.n_states_ == 19 and model.adaptations_ == []


def test_starts_and_ends_at_the_mean_start_and_end(model):
    starts = np.array([X[0] for X in model.demonstrations_])
    ends = np.array([X[-1] for X in model.demonstrations_])
    # the demos' own starts scatter 27-48 mm around their mean, ends 34-37 mm
    assert np.linalg.norm(starts - starts.mean(0), axis=1).min() > 0.02
    # measured: < 1 mm and 3 mm; endpoint_weight pins the ends to the cluster means
    assert np.linalg.norm(model.trajectory_[0] - starts.mean(0)) < 0.01
    assert np.linalg.norm(model.trajectory_[-1] - ends.mean(0)) < 0.01


def test_stays_within_a_few_cm_of_every_demonstration(model):
    gen = model.trajectory_
    dtw_mm = np.array([1000 * np.linalg.norm(scale_dtw(gen, X) - X, axis=1).mean()
                       for X in model.demonstrations_])
    # measured 22-33 mm; the DTW mean of the demos is 24-31 mm; two letters 33-60 mm
    assert dtw_mm.max() < 40
    # central, not one letter's path: the paper defaults (Q=256) give 10-45 mm, the
    # trajectory of the d demonstrations (max/min 4.5); here the ratio is 1.5
    assert dtw_mm.max() / dtw_mm.min() < 2.0
    # independently of DTW: every demonstration sample is near the learned path
    tree = cKDTree(gen)
    for X in model.demonstrations_:
        near, _ = tree.query(X)
        assert near.mean() < 0.035 and np.percentile(near, 95) < 0.06


def test_defaults_stay_central_on_the_native_rate_recordings(positions):
    # no tuning: the recordings' own ~417 Hz in, learning at 100 Hz, Q adapted to the
    # 4,950 learning frames without a warning (the default); the result is sampled at
    # the recordings' rate
    with warnings.catch_warnings():
        warnings.simplefilter("error", KeytrajWarning)
        m = TrajectoryLearner().fit(positions)
    assert any("n_symbols Q=256" in a for a in m.adaptations_)
    assert m.learning_rate_ == 100.0 and 400 < m.rate_ < 430
    assert np.allclose(np.diff(m.time_), 1 / m.rate_)
    dtw_mm = np.array([1000 * np.linalg.norm(scale_dtw(m.trajectory_, X) - X, axis=1).mean()
                       for X in m.demonstrations_])
    # measured 24-30 mm; learning at 417 Hz instead gives 9-39 mm (one letter's path)
    assert dtw_mm.max() < 40 and dtw_mm.max() / dtw_mm.min() < 2.0, dtw_mm


def test_eq8_ranks_first_against_the_demonstrations(model):
    from conftest import eq8_sums

    gen_sum, demo_sums = eq8_sums(model.trajectory_, model.demonstrations_)
    assert gen_sum < min(demo_sums)  # measured 210.5 against 222.1-279.5
    results = compare_all({"keytraj": model}, model)
    # the demonstrations are named by their files: X2, X5 and X6 are the references
    assert [r.label for r in results] == ["linear"] + [f"dtw ({NAMES[m]})" for m in (1, 4, 5)]
    np.testing.assert_allclose(results[0].cumulative[0], gen_sum, rtol=1e-9)
    for r in results:
        assert r.cumulative[0] < r.cumulative[1:].min(), r.label


def test_cli_learn_writes_the_same_trajectory(model, tmp_path):
    from click.testing import CliRunner

    from keytraj.cli import cli

    out = tmp_path / "contour.csv"
    res = CliRunner().invoke(cli, ["learn", *map(str, PATHS), "-o", str(out),
                                   "--columns", "x,y,z", "--rate", "100", "--q", "16"])
    assert res.exit_code == 0, res.output
    assert "N_s=19" in res.output
    header = out.read_text().splitlines()[0]
    assert header == "t,x,y,z"
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 0], model.time_, atol=1e-12)
    np.testing.assert_allclose(table[:, 1:], model.trajectory_, atol=1e-12)
