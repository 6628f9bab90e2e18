"""Tests for keytraj.limits: robot speed/acceleration limits and retiming."""
import numpy as np
import pytest

from keytraj.limits import (
    Violation,
    check_limits,
    format_violations,
    required_time_scale,
    retime,
    speed_and_acceleration,
)

DT = 0.01


def _cosine_speed(A=200.0, T=4.0):
    """x(t) = A (t - T/(2 pi) sin(2 pi t / T)): speed A (1 - cos(2 pi t / T)), peak 2A at T/2."""
    t = np.arange(0.0, T + DT / 2, DT)
    x = A * (t - T / (2 * np.pi) * np.sin(2 * np.pi * t / T))
    return t, np.c_[x, 0.5 * x, np.zeros_like(x)]


def _smooth_curve(n=801):
    """A 3-D Lissajous-like curve at 100 Hz (mm), smooth at the sampling scale."""
    t = np.arange(n) * DT
    X = np.c_[200 * np.sin(1.3 * t), 150 * np.sin(2.1 * t + 0.4), 30 * np.cos(0.7 * t)]
    return t, X


def _distance_to_polyline(P, V, chunk=256):
    """Distance of every point of P (n, d) to the polyline through V (k, d)."""
    A, B = V[:-1], V[1:]
    AB = B - A
    L2 = np.maximum(np.sum(AB * AB, axis=1), 1e-300)
    out = np.empty(len(P))
    for i in range(0, len(P), chunk):
        p = P[i:i + chunk, None, :]
        u = np.clip(np.sum((p - A) * AB, axis=2) / L2, 0.0, 1.0)
        d = p - (A + u[..., None] * AB)
        out[i:i + chunk] = np.sqrt(np.min(np.sum(d * d, axis=2), axis=1))
    return out


# ----------------------------------------------------------------------------- measuring
def test_speed_and_acceleration_on_a_circle():
    R, w = 100.0, 2.0
    t = np.arange(0.0, 3.0, 0.001)
    v, a = speed_and_acceleration(t, np.c_[R * np.cos(w * t), R * np.sin(w * t)])
    np.testing.assert_allclose(v[2:-2], R * w, rtol=1e-5)
    np.testing.assert_allclose(a[2:-2], R * w ** 2, rtol=1e-5)


def test_check_limits_finds_the_hand_worked_interval():
    A, T, limit = 200.0, 4.0, 300.0
    t, X = _cosine_speed(A, T)
    speed_scale = np.hypot(1.0, 0.5)  # x and y both move; z is zero
    viol = check_limits(t, X, ("x", "y", "z"), max_speed=limit)
    assert len(viol) == 1
    v = viol[0]
    # speed(t) = s A (1 - cos(2 pi t / T)) > limit  <=>  t in (t1, T - t1)
    t1 = T / (2 * np.pi) * np.arccos(1 - limit / (speed_scale * A))
    assert v.quantity == "speed" and v.limit == limit
    assert abs(v.start - t1) <= DT and abs(v.end - (T - t1)) <= DT
    assert v.peak == pytest.approx(2 * A * speed_scale, rel=1e-4)
    assert v.peak_time == pytest.approx(T / 2, abs=DT)
    # acceleration s A (2 pi / T) sin(2 pi t / T): peak at T/4 and 3T/4 -> two intervals
    amax = speed_scale * A * 2 * np.pi / T
    acc = check_limits(t, X, ("x", "y", "z"), max_acc=0.9 * amax)
    assert [x.quantity for x in acc] == ["acceleration", "acceleration"]
    assert acc[0].peak_time == pytest.approx(T / 4, abs=DT)
    assert acc[1].peak_time == pytest.approx(3 * T / 4, abs=DT)
    assert check_limits(t, X, ("x", "y", "z"), max_speed=2.01 * A * speed_scale,
                        max_acc=1.01 * amax) == []


def test_check_limits_ignores_angle_columns():
    t, X = _cosine_speed()
    yaw = 50.0 * t  # a fast-spinning angle must not count as speed
    cols = ("x", "y", "z", "yaw")
    full = np.c_[X, yaw]
    assert check_limits(t, full, cols, max_speed=1e3) == []
    # without names every column is a position
    assert check_limits(t, full[:, [3]], max_speed=10.0)[0].peak == pytest.approx(50.0)


def test_format_violations():
    v = Violation("speed", 3.2, 3.45, 812.0, 3.3, 500.0)
    assert format_violations([v]) == "speed 812 mm/s > 500 mm/s from 3.20 s to 3.45 s"
    a = Violation("acceleration", 1.0, 1.5, 2500.4, 1.2, 2000.0, unit="m")
    assert str(a) == "acceleration 2500 m/s^2 > 2000 m/s^2 from 1.00 s to 1.50 s"
    assert format_violations([]) == "within limits"


def test_check_limits_errors():
    t, X = _cosine_speed()
    with pytest.raises(ValueError, match="max_speed=-1.0 should be > 0"):
        check_limits(t, X, max_speed=-1)
    with pytest.raises(ValueError, match=r"one row per time stamp \(401\), got shape \(400, 3\)"):
        check_limits(t, X[:-1], max_speed=1)
    t_bad = t.copy()
    t_bad[5] = t_bad[4]
    with pytest.raises(ValueError, match=r"strictly increasing, got time\[4\]"):
        check_limits(t_bad, X, max_speed=1)
    with pytest.raises(ValueError, match="should name the 3 columns"):
        check_limits(t, X, ("x", "y"), max_speed=1)
    with pytest.raises(ValueError, match="got only angles"):
        check_limits(t, X, ("roll", "pitch", "yaw"), max_speed=1)


# ----------------------------------------------------------------------------- retiming
def test_retime_constant_speed_line_hand_worked():
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    X = np.c_[100.0 * t, np.zeros_like(t)]
    new_t, Y = retime(t, X, max_speed=50.0)
    # uniform time scaling by exactly 2: twice the samples, half the speed
    assert len(new_t) == 2 * (len(t) - 1) + 1
    np.testing.assert_allclose(np.diff(new_t), DT)
    v, _ = speed_and_acceleration(new_t, Y)
    np.testing.assert_allclose(v, 50.0, rtol=1e-9)
    np.testing.assert_allclose(Y[:, 0], 50.0 * new_t, atol=1e-9)


@pytest.mark.parametrize("limits", [dict(max_speed=120.0), dict(max_acc=150.0),
                                    dict(max_speed=200.0, max_acc=100.0)])
def test_retime_respects_limits_and_keeps_the_path(limits):
    t, X = _smooth_curve()
    assert check_limits(t, X, **limits)  # the test must start from a violation
    scale = required_time_scale(t, X, **limits)
    new_t, Y = retime(t, X, **limits)
    # limits hold with the same finite differences
    assert check_limits(new_t, Y, **limits) == []
    v, a = speed_and_acceleration(new_t, Y)
    if "max_speed" in limits:
        assert v.max() <= limits["max_speed"] * (1 + 1e-9)
    if "max_acc" in limits:
        assert a.max() <= limits["max_acc"] * (1 + 1e-9)
    # resampled at the original period, slowed by about the uniform scale
    np.testing.assert_allclose(np.diff(new_t), DT, rtol=1e-9)
    assert new_t[0] == t[0]
    duration = (new_t[-1] - new_t[0]) / (t[-1] - t[0])
    assert scale <= duration + 1e-9 and duration < 1.05 * scale
    # same path: same ends, every retimed sample on the old polyline and vice versa
    np.testing.assert_array_equal(Y[0], X[0])
    np.testing.assert_array_equal(Y[-1], X[-1])
    assert _distance_to_polyline(Y, X).max() < 0.01       # mm
    assert _distance_to_polyline(X, Y).max() < 0.01


def test_retime_keeps_an_already_feasible_trajectory():
    t, X = _smooth_curve()
    new_t, Y = retime(t, X, max_speed=1e4, max_acc=1e5)
    np.testing.assert_array_equal(new_t, t)
    np.testing.assert_array_equal(Y, X)
    assert required_time_scale(t, X, max_speed=1e4) == 1.0


def test_retime_moves_angles_along_but_checks_only_positions():
    t, X = _smooth_curve()
    yaw = np.pi + 0.1 * np.sin(3 * t)
    cols = ("x", "y", "z", "yaw")
    new_t, Y = retime(t, np.c_[X, yaw], max_speed=120.0, columns=cols)
    assert Y.shape[1] == 4 and check_limits(new_t, Y, cols, max_speed=120.0) == []
    # the angle is retimed with the same clock: same values at the same path position
    s = (new_t[-1] - new_t[0]) / (t[-1] - t[0])
    np.testing.assert_allclose(Y[:, 3], np.pi + 0.1 * np.sin(3 * new_t / s), atol=1e-5)


def test_retime_errors():
    t, X = _smooth_curve()
    with pytest.raises(ValueError, match="needs max_speed or max_acc"):
        retime(t, X)
    with pytest.raises(ValueError, match="max_acc=0.0 should be > 0"):
        retime(t, X, max_acc=0.0)


# ----------------------------------------------------------------- exact boundaries
def _parabola(a=2.0, n=201, dt=DT):
    """x = a t^2 / 2 along x: constant acceleration a; np.gradient is exact inside."""
    t = np.arange(n) * dt
    return t, np.c_[0.5 * a * t ** 2, np.zeros(n)]


def test_acceleration_scale_is_the_square_root_of_the_excess():
    """4x over the acceleration limit: slowed 2x (accelerations fall as s^2), not 4x."""
    t, X = _parabola(a=2.0)
    _, acc = speed_and_acceleration(t, X)
    assert acc.max() == pytest.approx(2.0, rel=1e-9)
    assert required_time_scale(t, X, max_acc=0.5) == pytest.approx(2.0, rel=1e-9)
    assert required_time_scale(t, X, max_acc=2.0 / 9) == pytest.approx(3.0, rel=1e-9)
    new_t, Y = retime(t, X, max_acc=0.5)
    # exactly twice as long: 2 (n - 1) steps of the same dt, same path
    assert len(new_t) == 2 * (len(t) - 1) + 1
    assert new_t[-1] - new_t[0] == pytest.approx(2 * (t[-1] - t[0]), rel=1e-12)
    np.testing.assert_allclose(Y[:, 0], 0.5 * 0.5 * new_t ** 2, rtol=1e-9, atol=1e-12)
    _, acc2 = speed_and_acceleration(new_t, Y)
    assert acc2.max() == pytest.approx(0.5, rel=1e-6)


def test_speed_scale_is_the_ratio_and_the_larger_factor_wins():
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    X = np.c_[100.0 * t]                               # 100 /s, no acceleration
    assert required_time_scale(t, X, max_speed=25.0) == pytest.approx(4.0, rel=1e-12)
    t2, P = _parabola(a=2.0)                           # speed up to 4 /s, acceleration 2
    v, _ = speed_and_acceleration(t2, P)
    assert v.max() == pytest.approx(2.0 * t2[-1] - DT, rel=1e-9)   # one-sided at the end
    s_v, s_a = v.max() / 1.0, np.sqrt(2.0 / 0.02)                   # 3.99 and 10
    assert required_time_scale(t2, P, max_speed=1.0, max_acc=0.02) == pytest.approx(s_a)
    assert required_time_scale(t2, P, max_speed=0.1, max_acc=0.02) == pytest.approx(
        v.max() / 0.1)
    assert s_v < s_a
    assert required_time_scale(t2, P) == 1.0
    assert required_time_scale(t2, P, max_speed=1e3, max_acc=1e3) == 1.0


def test_value_at_the_limit_is_within_it():
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    X = np.c_[50.0 * t, np.zeros_like(t)]              # speed exactly 50 everywhere
    assert check_limits(t, X, max_speed=50.0) == []
    assert check_limits(t, X, max_speed=50.0 * (1 - 5e-10)) == []      # within round-off
    over = check_limits(t, X, max_speed=50.0 * (1 - 2e-9))
    assert len(over) == 1 and (over[0].start, over[0].end) == (t[0], t[-1])


def test_intervals_are_the_runs_above_the_limit():
    from keytraj.limits import _runs

    assert _runs(np.array([False, True, True, False, True])) == [(1, 2), (4, 4)]
    assert _runs(np.array([True, False, False, True])) == [(0, 0), (3, 3)]
    assert _runs(np.array([True, True])) == [(0, 1)]
    assert _runs(np.array([False, False])) == []


def test_violation_reports_the_first_and_last_sample_and_the_peak():
    # speed 1 except samples 10-14 (speeds 3, 4, 5, 4, 3) by construction of the steps
    speeds = np.ones(40)
    speeds[10:15] = [3, 4, 5, 4, 3]
    t = np.arange(41) * 0.1
    x = np.concatenate([[0.0], np.cumsum(speeds * 0.1)])
    v, _ = speed_and_acceleration(t, x[:, None])
    viol = check_limits(t, x[:, None], max_speed=2.9)
    above = np.flatnonzero(v > 2.9)
    assert len(viol) == 1
    assert viol[0].start == t[above[0]] and viol[0].end == t[above[-1]]
    assert viol[0].peak == v.max() and viol[0].peak_time == t[np.argmax(v)]
    assert viol[0].limit == 2.9 and viol[0].unit == "mm"
    assert check_limits(t, x[:, None], max_speed=2.9, unit="m")[0].unit == "m"


def test_position_columns():
    from keytraj.limits import _position_indices

    assert list(_position_indices(None, 4)) == [0, 1, 2, 3]
    assert list(_position_indices(("yaw", "X", "force", "z"), 4)) == [1, 3]
    assert list(_position_indices(("roll", "a", "pitch", "b"), 4)) == [1, 3]
    with pytest.raises(ValueError, match=r"should name the 2 columns of trajectory, got 3: "
                                         r"\['x', 'y', 'z'\]"):
        _position_indices(("x", "y", "z"), 2)


def test_shapes_at_the_minimum():
    t = np.array([0.0, 0.1, 0.2])
    assert check_limits(t, np.array([0.0, 1.0, 2.0]), max_speed=10.0) == []   # 1-D, 3 rows
    with pytest.raises(ValueError, match="at least 3"):
        check_limits(t[:2], np.zeros(2), max_speed=1.0)
    with pytest.raises(ValueError, match=r"strictly increasing, got time\[1\]=0.1 and "
                                         r"time\[2\]=0.05"):
        check_limits(np.array([0.0, 0.1, 0.05]), np.zeros(3), max_speed=1.0)


def test_limits_must_be_positive():
    t, X = _parabola()
    assert required_time_scale(t, X, max_acc=1e-300) > 1.0
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError, match=rf"max_speed={bad} should be > 0"):
            required_time_scale(t, X, max_speed=bad)
    with pytest.raises(ValueError, match="max_iter=0 should be >= 1"):
        retime(t, X, max_acc=0.5, max_iter=0)


def test_retime_never_shortens_and_keeps_at_least_the_samples():
    from keytraj.limits import _resample_scaled
    from scipy.interpolate import CubicSpline

    t, X = _parabola(n=11)
    spline = CubicSpline(t, X, axis=0)
    new_t, Y, s = _resample_scaled(t, X, spline, 0.5, DT)      # a scale < 1: never faster
    assert len(new_t) == len(t) and s == pytest.approx(1.0)
    new_t, Y, s = _resample_scaled(t, X, spline, 1.05, DT)     # rounded up to whole steps
    assert len(new_t) == 12 and s == pytest.approx(1.1)
    np.testing.assert_array_equal(Y[[0, -1]], X[[0, -1]])
    new_t, Y, s = _resample_scaled(t, X, spline, 1.0 + 1e-9, DT)   # round-off: no extra step
    assert len(new_t) == 11


def test_retime_gives_up_after_max_iter(monkeypatch):
    from keytraj import limits

    t, X = _parabola()
    real = limits.required_time_scale
    calls = []

    def never_enough(*args, **kwargs):
        calls.append(1)
        return max(real(*args, **kwargs), 1.5)

    monkeypatch.setattr(limits, "required_time_scale", never_enough)
    with pytest.raises(RuntimeError, match="after max_iter=3 rounds"):
        retime(t, X, max_acc=0.5, max_iter=3)
    assert len(calls) == 1 + 3


def test_apply_limits():
    from keytraj.limits import apply_limits

    t, X = _parabola(a=2.0)
    cols = ("x", "y")
    free = apply_limits(t, X, cols)
    assert free.time is t and free.trajectory is X and free.violations == [] \
        and not free.retimed
    inside = apply_limits(t, X, cols, max_acc=2.0, retime=True, unit="m")
    assert inside.time is t and inside.violations == [] and not inside.retimed
    seen = apply_limits(t, X, cols, max_acc=0.5, unit="m")
    assert seen.time is t and not seen.retimed
    assert [v.quantity for v in seen.violations] == ["acceleration"]
    assert (seen.max_speed, seen.max_acc, seen.unit) == (None, 0.5, "m")
    slowed = apply_limits(t, X, cols, max_acc=0.5, retime=True, unit="m")
    assert slowed.retimed and len(slowed.time) == 2 * (len(t) - 1) + 1
    assert slowed.violations == seen.violations        # those of the result as learned


# ----------------------------------------------------------------- messages
@pytest.mark.parametrize("value, digits, text", [
    (812.4, 3, "812"), (2500.4, 3, "2500"), (1234567.8, 3, "1234568"), (99.96, 3, "100"),
    (12.0, 3, "12"), (12.34, 3, "12.3"), (0.1634, 3, "0.163"), (0.1, 3, "0.1"),
    (0.09996, 3, "0.1"), (0.5, 3, "0.5"), (-0.25, 3, "-0.25"), (1e-4, 3, "0.0001"),
    (1.234e-4, 3, "0.000123"), (9.99e-5, 3, "9.99e-05"), (3.2e-6, 3, "3.2e-06"),
    (0.0, 3, "0"), (0.10004, 5, "0.10004"), (0.10004, 4, "0.1"), (2.5, 1, "2"),
    (float("inf"), 3, "inf"),
])
def test_format_value(value, digits, text):
    from keytraj.limits import format_value

    assert format_value(value, digits) == text


def test_violation_in_metres_reads_its_values():
    """Was ``speed 0 m/s > 0 m/s``: values below 1 rounded to integers."""
    v = Violation("speed", 1.63, 5.1, 0.1634, 3.0, 0.1, unit="m")
    assert str(v) == "speed 0.163 m/s > 0.1 m/s from 1.63 s to 5.10 s"
    a = Violation("acceleration", 0.5, 0.75, 0.7123, 0.6, 0.5, unit="m")
    assert str(a) == "acceleration 0.712 m/s^2 > 0.5 m/s^2 from 0.50 s to 0.75 s"
    # a peak just above its limit gets the digits that tell them apart
    assert str(Violation("speed", 0, 1, 0.10004, 0.5, 0.1, "m")).startswith(
        "speed 0.10004 m/s > 0.1 m/s")
    assert str(Violation("speed", 0, 1, 500.2, 0.5, 500.0)).startswith(
        "speed 500.2 mm/s > 500 mm/s")
    assert str(Violation("speed", 0, 1, 0.5000001, 0.5, 0.5, "m")).startswith(
        "speed 0.5000001 m/s > 0.5 m/s")


def test_warn_violations_one_warning_each():
    from keytraj._validation import KeytrajWarning
    from keytraj.limits import warn_violations

    vs = [Violation("speed", 1.63, 5.1, 0.1634, 3.0, 0.1, unit="m"),
          Violation("acceleration", 0.5, 0.75, 0.7123, 0.6, 0.5, unit="m")]
    with pytest.warns(KeytrajWarning) as record:
        warn_violations(vs)
    assert [str(w.message) for w in record] == [
        "limit exceeded: speed 0.163 m/s > 0.1 m/s from 1.63 s to 5.10 s",
        "limit exceeded: acceleration 0.712 m/s^2 > 0.5 m/s^2 from 0.50 s to 0.75 s"]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warn_violations([])                           # nothing to say: no warning


def test_learn_in_metres_prints_the_limits_in_metres(tmp_path):
    """``keytraj learn --columns x,y,z --max-speed 0.1 --max-acc 0.5 --retime`` on metre
    data: the violation lines give the values in m/s and m/s^2, not rounded to 0."""
    import re

    from click.testing import CliRunner

    from keytraj.cli import cli
    from batch_helpers import metre_demos

    files = metre_demos(tmp_path)
    res = CliRunner().invoke(cli, ["learn", *files, "-o", str(tmp_path / "o.csv"), "-q",
                                   "--units", "m", "--columns", "x,y,z", "--max-speed", "0.1",
                                   "--max-acc", "0.5", "--retime"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.output.splitlines() if "m/s" in ln]
    assert lines, res.output
    for ln in lines:
        m = re.search(r"(speed|acceleration) (\S+) m/s(\^2)? > (\S+) m/s", ln)
        assert m, ln
        peak, limit = float(m[2]), float(m[4])
        assert limit in (0.1, 0.5) and peak > limit, ln
        assert " 0 m/s" not in ln


def test_retime_enlarges_the_scale_by_the_remaining_excess(monkeypatch):
    """When the resampled trajectory still exceeds (finer differences), s grows by that
    excess (times 1 + 1e-9), and the result has exactly the samples of the new s."""
    from keytraj import limits

    t, X = _parabola(a=2.0)                             # 2 s; first scale 2
    real = limits.required_time_scale
    answers = iter([None, 1.5, 1.0])

    def second_round(*args, **kwargs):
        got = next(answers)
        return real(*args, **kwargs) if got is None else got

    monkeypatch.setattr(limits, "required_time_scale", second_round)
    new_t, Y = retime(t, X, max_acc=0.5)
    # s = 2 * 1.5 * (1 + 1e-9): 600 steps of dt (not 601: the 1e-9 is round-off slack)
    assert len(new_t) == 601
    assert new_t[-1] == pytest.approx(6.0, rel=1e-12)
    np.testing.assert_array_equal(Y[[0, -1]], X[[0, -1]])
