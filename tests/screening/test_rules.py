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


# ------------------------------------------------------------------------------ boundaries
def _beside(x):
    """The double just below ``x``."""
    return float(np.nextafter(x, -np.inf))


def test_robust_outliers_boundaries_are_strict():
    """A value exactly at the threshold or at min_ratio is not flagged; one ulp
    inside it is (z > threshold and ratio > min_ratio, both strict)."""
    v = [1.0, 1.1, 0.9, 1.05, 3.0]
    _, z, ratio = robust_outliers(v, threshold=0.0, min_ratio=1.0)
    assert not robust_outliers(v, threshold=z[4], min_ratio=1.0)[0][4]
    assert robust_outliers(v, threshold=_beside(z[4]), min_ratio=1.0)[0][4]
    assert not robust_outliers(v, threshold=0.0, min_ratio=ratio[4])[0][4]
    assert robust_outliers(v, threshold=0.0, min_ratio=_beside(ratio[4]))[0][4]


def test_robust_outliers_zero_mad_gives_signed_infinities():
    flags, z, ratio = robust_outliers([1.0, 1.0, 1.0, 2.0, 0.5])
    assert z.tolist() == [0.0, 0.0, 0.0, np.inf, -np.inf]
    np.testing.assert_allclose(ratio, [1.0, 1.0, 1.0, 2.0, 0.5], rtol=1e-15)
    assert flags.tolist() == [False, False, False, True, False]


def test_robust_outliers_with_two_values_flags_nothing():
    """Two values: z = +-0.6745 exactly, never above a threshold >= 0.6745."""
    flags, z, _ = robust_outliers([1.0, 100.0], threshold=0.674)
    np.testing.assert_allclose(z, [-0.6745, 0.6745])
    assert flags.tolist() == [False, True]          # below 0.6745 the rule flags
    assert not robust_outliers([1.0, 100.0])[0].any()


@pytest.mark.parametrize("bad, match", [
    ([[1.0, 2.0, 3.0]], r"non-empty 1-D array, got shape \(1, 3\)"),
    (5.0, r"non-empty 1-D array, got shape \(\)"),
    ([], r"non-empty 1-D array, got shape \(0,\)"),
    ([1.0, -1.0, 2.0], r"finite and > 0, got \[1.0, -1.0, 2.0\]"),
    ([1.0, np.nan, 2.0], r"finite and > 0"),
    ([1.0, np.inf, 2.0], r"finite and > 0"),
])
def test_rules_reject_bad_values(bad, match):
    for rule in (robust_outliers, lambda v: upper_outliers(v, min_ratio=2.0)):
        with pytest.raises(ValueError, match=match):
            rule(bad)
    with pytest.raises(ValueError, match=r"threshold=-0.1 should be >= 0.0"):
        upper_outliers([1.0, 2.0, 3.0], min_ratio=2.0, threshold=-0.1)
    with pytest.raises(ValueError, match=r"min_ratio=0.9 should be >= 1.0"):
        upper_outliers([1.0, 2.0, 3.0], min_ratio=0.9)


def test_upper_outliers_boundaries_are_strict():
    """At exactly the threshold, the ratio or the floor: not flagged; one ulp inside:
    flagged (z > threshold, ratio > min_ratio, value > floor)."""
    v = np.exp([0.0, 0.1, 0.2, 0.3, 2.0])
    _, z, ratio = upper_outliers(v, min_ratio=1.0, threshold=0.0)
    assert not upper_outliers(v, min_ratio=1.0, threshold=z[4])[0][4]
    assert upper_outliers(v, min_ratio=1.0, threshold=_beside(z[4]))[0][4]
    assert not upper_outliers(v, min_ratio=ratio[4], threshold=0.0)[0][4]
    assert upper_outliers(v, min_ratio=_beside(ratio[4]), threshold=0.0)[0][4]
    assert not upper_outliers(v, min_ratio=1.0, threshold=0.0, floor=v[4])[0][4]
    assert upper_outliers(v, min_ratio=1.0, threshold=0.0, floor=_beside(v[4]))[0][4]


@pytest.mark.parametrize("logs, ref, spread", [
    # K = 3: h = 2, ref = 2nd smallest, lower half {l1, l2}
    ([0.0, 0.4, 3.0], 0.4, np.median([0.4, 0.0])),
    # K = 4: h = 2 (the lower median), lower half {l1, l2}
    ([0.0, 0.2, 0.5, 3.0], 0.2, np.median([0.2, 0.0])),
    # K = 6: h = 3, lower half {l1, l2, l3}
    ([0.0, 0.1, 0.3, 0.35, 2.0, 4.0], 0.3, np.median([0.3, 0.2, 0.0])),
])
def test_upper_outliers_reference_is_the_lower_median(logs, ref, spread):
    v = np.exp(logs)
    _, z, ratio = upper_outliers(v, min_ratio=1.0)
    np.testing.assert_allclose(ratio, np.exp(np.array(logs) - ref), rtol=1e-12)
    np.testing.assert_allclose(z, (np.array(logs) - ref) / (spread / 0.6745), rtol=1e-12)


def test_upper_outliers_needs_three_values():
    assert upper_outliers([1.0, 1.0, 8.0], min_ratio=3.0)[0].tolist() == [False, False, True]
    flags, z, _ = upper_outliers([1.0, 8.0], min_ratio=3.0)
    assert z[1] == np.inf and not flags.any()


def test_tempo_corrected_needs_four_values_and_two_speeds():
    """Fewer than 4 values, or one speed only: values over their median on the log
    scale (no fit)."""
    values = np.array([1.0, 4.0, 9.0])
    np.testing.assert_allclose(tempo_corrected(values, [1.0, 2.0, 3.0]), values / 4.0)
    four = np.array([1.0, 4.0, 9.0, 16.0])
    np.testing.assert_allclose(tempo_corrected(four, [2.0] * 4), four / 6.0)  # sqrt(4 * 9)
    # 4 values on a power law: the fit removes it
    np.testing.assert_allclose(tempo_corrected(four, [1.0, 2.0, 3.0, 4.0]), 1.0, rtol=1e-12)


def test_upper_outliers_zero_spread_gives_signed_infinities():
    """s = 0: z is +inf above the reference, -inf below it, 0 at it."""
    _, z, _ = upper_outliers([1.0, 1.0, 1.0, 2.0, 8.0], min_ratio=3.0)
    assert z.tolist() == [0.0, 0.0, 0.0, np.inf, np.inf]
    _, z, _ = upper_outliers([0.5, 1.0, 1.0, 1.0, 8.0], min_ratio=3.0)
    assert z.tolist() == [-np.inf, 0.0, 0.0, 0.0, np.inf]
