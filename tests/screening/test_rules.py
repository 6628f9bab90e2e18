"""The outlier rules (keytraj.screening._rules) against scipy and hand-worked values."""
import numpy as np
import pytest
from scipy.stats import median_abs_deviation, siegelslopes

from keytraj.screening import robust_outliers, tempo_corrected, upper_outliers


def test_robust_outliers_against_scipy_mad():
    v = np.array([1.0, 1.1, 0.9, 1.05, 10.0])
    flags, z, ratio = robust_outliers(v)
    lv = np.log(v)
    mad = median_abs_deviation(lv)
    np.testing.assert_allclose(z, 0.6745 * (lv - np.median(lv)) / mad)
    np.testing.assert_allclose(ratio, v / np.exp(np.median(lv)))
    assert flags.tolist() == [False, False, False, False, True]


def test_robust_outliers_guards():
    # MAD = 0: z is infinite above the median, the ratio guard decides.
    flags, z, _ = robust_outliers([1.0, 1.0, 1.0, 1.2])
    assert np.isinf(z[3]) and not flags.any()
    assert robust_outliers([1.0, 1.0, 1.0, 2.0])[0].tolist() == [False, False, False, True]
    # One-sided: a much smoother unit is not an outlier.
    assert not robust_outliers([1.0, 1.1, 0.9, 0.01])[0].any()
    with pytest.raises(ValueError, match="finite and > 0"):
        robust_outliers([1.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="min_ratio=0.5 should be >= 1.0"):
        robust_outliers([1.0, 2.0, 3.0], min_ratio=0.5)


def test_upper_outliers_hand_worked():
    # logs 0, 0, 0, log 2, log 8: lower median (rank 3 of 5) = 0, lower half {0, 0, 0}
    # -> one-sided MAD 0 -> z = inf above 0; the ratio decides
    flags, z, ratio = upper_outliers([1.0, 1.0, 1.0, 2.0, 8.0], min_ratio=3.0)
    assert flags.tolist() == [False, False, False, False, True]
    np.testing.assert_allclose(ratio, [1, 1, 1, 2, 8])
    # logs 0, 0.1, 0.2, 0.3, 2: ref = 0.2, lower half deviations 0.2, 0.1, 0 -> s = 0.1/0.6745
    v = np.exp([0.0, 0.1, 0.2, 0.3, 2.0])
    flags, z, ratio = upper_outliers(v, min_ratio=1.5)
    np.testing.assert_allclose(z, (np.log(v) - 0.2) / (0.1 / 0.6745))
    assert flags.tolist() == [False] * 4 + [True]


def test_upper_outliers_survive_half_bad():
    """6 consistent values and 6 scattered large ones (the peg set's shape): the
    ordinary median/MAD cannot tell them apart, the lower median can."""
    good = [1.0, 1.1, 0.9, 1.05, 0.95, 1.02]
    bad = [5.0, 9.0, 20.0, 40.0, 7.0, 12.0]
    flags, _, _ = upper_outliers(good + bad, min_ratio=3.0)
    assert flags.tolist() == [False] * 6 + [True] * 6


def test_upper_outliers_floor_and_few_values():
    flags, _, _ = upper_outliers([0.001, 0.001, 0.0011, 0.01], min_ratio=3.0, floor=0.05)
    assert not flags.any()
    assert not upper_outliers([1.0, 100.0], min_ratio=1.5)[0].any()
    with pytest.raises(ValueError, match="finite and > 0"):
        upper_outliers([1.0, 0.0, 2.0], min_ratio=2.0)


def test_tempo_corrected_removes_a_power_law_exactly():
    speeds = np.array([1.0, 2.0, 3.0, 5.0, 8.0])
    values = 0.7 * speeds ** 1.8
    np.testing.assert_allclose(tempo_corrected(values, speeds), 1.0, rtol=1e-12)
    # and matches the residuals of scipy.s repeated-median fit on noisy data
    rng = np.random.default_rng(0)
    values = values * np.exp(rng.normal(0, 0.1, 5))
    slope, icpt = siegelslopes(np.log(values), np.log(speeds))[:2]
    np.testing.assert_allclose(np.log(tempo_corrected(values, speeds)),
                               np.log(values) - icpt - slope * np.log(speeds))
