"""Fixtures of the baselines tests: noisy copies of a known curve, a built and a real learner."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from .cases import LEARNER_PARAMS, curve


@pytest.fixture(scope="package")
def curve_demos():
    """Three noisy copies of :func:`cases.curve`, 180, 230 and 200 frames (100 Hz)."""
    rng = np.random.default_rng(1)
    return [curve(np.linspace(0, 1, n)) + 0.01 * rng.normal(size=(n, 2))
            for n in (180, 230, 200)]


@pytest.fixture
def toy_learner():
    """Three 2-D demonstrations with 5 key points; index 2 is null in demo 0."""
    dt = 0.1
    n = [41, 51, 46]
    demos = [np.column_stack([np.linspace(0, 1, k) ** 2, np.sin(np.linspace(0, 3, k))])
             for k in n]
    frames = np.array([[0, 10, -1, 30, 40],
                       [0, 12, 25, 37, 50],
                       [0, 11, 22, 33, 45]])
    null = frames < 0
    kps = np.full((3, 5, 2), np.nan)
    for m in range(3):
        kps[m, ~null[m]] = demos[m][frames[m, ~null[m]]]
    aligned = np.array([[0.0, 1.1, np.nan, 3.2, 4.4],
                        [0.0, 1.3, 2.1, 3.4, 4.4],
                        [0.0, 0.9, 2.3, 3.0, 4.4]])
    return SimpleNamespace(
        demonstrations_=demos, dt_=dt, columns_=("x", "y"), state_key_frames_=frames,
        state_null_mask_=null, state_key_points_=kps, state_key_times_=aligned, reference_=1,
        time_=np.arange(45) * dt, smooth=0.975, timings_={"preprocessing": (0.5, 0.6),
                                                          "dtw_alignment": (0.1, 0.2)})


@pytest.fixture(scope="package")
def panel():
    """A short synthetic painting panel: 2 subjects x 2 demonstrations."""
    from keytraj.datasets import painting_panel

    return painting_panel(n_subjects=2, demos_per_subject=2, duration_scale=0.3,
                          random_state=0)


@pytest.fixture(scope="package")
def learner(panel):
    """A TrajectoryLearner fitted on :func:`panel` with :data:`cases.LEARNER_PARAMS`."""
    from keytraj.learner import TrajectoryLearner

    return TrajectoryLearner(**LEARNER_PARAMS).fit(panel.demonstrations, times=panel.times,
                                                   columns=panel.columns)
