"""Shared fixtures: synthetic demonstrations with known truth, and fitted models.

Fitting is the expensive part, so each dataset is fitted once per test session.
"""
import numpy as np
import pytest

#: Fixtures that make a test slow: a paper-sized fit, or the headless browser.
SLOW_FIXTURES = {"panel_model", "browser"}


def pytest_collection_modifyitems(config, items):
    """Mark the tests that use a paper-sized fit or the browser as ``slow``.

    ``pytest -m "not slow"`` is then a quick loop; the default run (and CI) runs all.
    """
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def panel_set():
    """Experiment 1 at the paper's size: 3 subjects x 4 demonstrations, ~5500 frames."""
    from keytraj.datasets import painting_panel

    return painting_panel(random_state=0)


@pytest.fixture(scope="session")
def panel_model(panel_set):
    from keytraj import TrajectoryLearner

    return TrajectoryLearner().fit(panel_set.demonstrations, times=panel_set.times,
                                   columns=panel_set.columns)


@pytest.fixture(scope="session")
def small_set():
    """A short version (30 % of the length) for tests that need any fitted model."""
    from keytraj.datasets import painting_panel

    return painting_panel(random_state=1, duration_scale=0.3)


@pytest.fixture(scope="session")
def small_model(small_set):
    import warnings

    from keytraj import KeytrajWarning, TrajectoryLearner

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", KeytrajWarning)
        return TrajectoryLearner().fit(small_set.demonstrations, times=small_set.times,
                                       columns=small_set.columns)


def eq8_sums(trajectory, demonstrations, columns=slice(0, 3)):
    """Sum over demonstrations of eq. (8) after linear scaling to the mean length.

    Written here independently of keytraj.baselines.compare: np.interp on a common [0, 1] grid.
    Returns the sum for ``trajectory`` and, for each demonstration, its own sum over
    the other demonstrations.
    """
    L = int(round(np.mean([d.shape[0] for d in demonstrations])))
    grid = np.linspace(0.0, 1.0, L)

    def scale(x):
        s = np.linspace(0.0, 1.0, x.shape[0])
        return np.column_stack([np.interp(grid, s, x[:, d]) for d in range(x.shape[1])])

    demos = [scale(np.asarray(d)[:, columns]) for d in demonstrations]
    gen = scale(np.asarray(trajectory)[:, columns])

    def e(a, b):
        return float(np.linalg.norm(a - b, axis=1).sum())

    gen_sum = sum(e(gen, d) for d in demos)
    demo_sums = [sum(e(a, b) for j, b in enumerate(demos) if j != i) for i, a in enumerate(demos)]
    return gen_sum, demo_sums


def hmmlearn_log_likelihoods(model):
    """log P(O_m | lambda) of every observation sequence of a fitted learner, computed
    by hmmlearn's CategoricalHMM from the learner's pi, A and B (not keytraj.hmm)."""
    from hmmlearn.hmm import CategoricalHMM

    n_states, n_symbols = model.emissionprob_.shape
    ref = CategoricalHMM(n_components=n_states, n_features=n_symbols, init_params="",
                         params="", implementation="scaling")
    ref.startprob_ = np.asarray(model.startprob_, dtype=float)
    ref.transmat_ = np.asarray(model.transmat_, dtype=float)
    ref.emissionprob_ = np.asarray(model.emissionprob_, dtype=float)
    return np.array([ref.score(np.asarray(o, dtype=np.int64).reshape(-1, 1))
                     for o in model.observations_])


def assert_reference_is_most_likely(model):
    """The learner's X_y is the demonstration hmmlearn finds most likely, by a margin."""
    ll = hmmlearn_log_likelihoods(model)
    np.testing.assert_allclose(model.log_likelihoods_, ll, rtol=1e-9)
    assert model.reference_ == int(np.argmax(ll))
    second = np.sort(ll)[-2]
    assert ll[model.reference_] > second   # a real choice, not a tie broken by index
