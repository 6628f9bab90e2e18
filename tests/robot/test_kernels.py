"""The numba kernels of the solver against Pinocchio and NumPy, case by case."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj.robot._kernels import (
    clip_into,
    lm_iteration,
    null_step,
    reference_null_step,
    reference_step,
    se3_error,
    spaced_samples,
)

pin = pytest.importorskip("pinocchio")


def _transform(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _rotations(rng):
    """Generic rotations, and the special ones: tiny angles, near and at pi."""
    out = list(Rotation.random(40, random_state=rng).as_matrix())
    axes = rng.normal(size=(24, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.r_[0.0, 1e-12, 1e-8, 1e-5, 9e-5, 1.1e-4, 1e-3, 0.1,
                   np.pi - np.array([0.0, 1e-9, 1e-6, 1e-4, 9e-4, 1.1e-3, 1e-2]),
                   np.pi / 2, 2.0, 3.0, 3.1, 3.14, 1.0, 0.5, 2.5, 1.5][:24]
    out += list(Rotation.from_rotvec(axes * angles[:, None]).as_matrix())
    return out


def test_se3_error_is_pinocchios_log6_from_zero_to_pi():
    rng = np.random.default_rng(0)
    err, trans, rot = np.empty(6), np.empty(3), np.empty((3, 3))
    for R in _rotations(rng):
        M = _transform(Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3))
        T = M @ _transform(R, 0.3 * rng.normal(size=3))
        se3_error(M, T, False, err, trans, rot)
        E = pin.SE3(M).actInv(pin.SE3(T))
        ref = pin.log6(E).vector
        angle = np.linalg.norm(ref[3:])
        if np.pi - angle < 1e-6:
            # at pi the axis sign is arbitrary: both rotation vectors give the same rotation
            np.testing.assert_allclose(pin.exp6(pin.Motion(err)).homogeneous, E.homogeneous,
                                       atol=1e-9)
            continue
        np.testing.assert_allclose(err, ref, atol=1e-9, rtol=1e-9)
        np.testing.assert_allclose(trans, E.translation, atol=1e-12)
        np.testing.assert_allclose(rot, E.rotation, atol=1e-12)


def test_se3_error_with_a_free_axis_is_the_swing_from_axis_to_axis():
    """With a free axis: log6 of the smallest rotation taking the TCP's z to the target's
    (built here with scipy from the cross product), the rotation about z left out."""
    rng = np.random.default_rng(1)
    err, trans, rot = np.empty(6), np.empty(3), np.empty((3, 3))
    for R in _rotations(rng):
        M = _transform(Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3))
        p = 0.3 * rng.normal(size=3)
        twist = Rotation.from_rotvec([0, 0, rng.uniform(-np.pi, np.pi)]).as_matrix()
        T = M @ _transform(R @ twist, p)          # any rotation about the target's own z
        se3_error(M, T, True, err, trans, rot)
        z = R[:, 2]
        cross = np.cross([0.0, 0.0, 1.0], z)
        angle = np.arctan2(np.linalg.norm(cross), z[2])
        if np.linalg.norm(cross) < 1e-12:
            continue    # aligned or opposite: no unique swing axis
        swing = Rotation.from_rotvec(cross / np.linalg.norm(cross) * angle).as_matrix()
        np.testing.assert_allclose(swing[:, 2], z, atol=1e-12)
        ref = pin.log6(pin.SE3(swing, p)).vector
        np.testing.assert_allclose(err, ref, atol=1e-9)
        assert err[5] == 0.0


def test_damped_step_matches_its_numpy_reference():
    rng = np.random.default_rng(3)
    for n, m, free in ((6, 6, False), (7, 6, False), (6, 5, True), (7, 5, True)):
        for _ in range(20):
            M = _transform(Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3))
            T = M @ _transform(Rotation.from_rotvec(0.2 * rng.normal(size=3)).as_matrix(),
                               0.05 * rng.normal(size=3))
            jac = rng.normal(size=(6, n))
            w = np.r_[1, 1, 1, 0.5, 0.5, 0.5]
            theta = rng.uniform(-1, 1, n)
            lo, hi = theta - rng.uniform(0.01, 0.5, n), theta + rng.uniform(0.01, 0.5, n)
            out, A = np.empty(n), np.empty((m, n))
            p, _, _, ok = lm_iteration(M, T, jac, w, m, free, theta, lo, hi, 1e-9, 1e-9, out, A)
            err, trans, rot = np.empty(6), np.empty(3), np.empty((3, 3))
            se3_error(M, T, free, err, trans, rot)
            ref = reference_step(jac, err, trans, rot, w, m, free, theta, lo, hi, 1e-9, 1e-9)
            np.testing.assert_allclose(out, ref[0], atol=1e-10)
            np.testing.assert_allclose(A, ref[1], atol=1e-12)
            assert np.all(out >= lo) and np.all(out <= hi)
            assert (p, ok) == pytest.approx((ref[2], ref[5]))


def test_null_step_matches_its_reference_and_leaves_the_task_alone():
    rng = np.random.default_rng(4)
    for n, m in ((7, 6), (6, 5), (7, 5)):
        for _ in range(20):
            a = rng.normal(size=(m, n))
            theta = rng.uniform(-1, 1, n)
            lo, hi = theta - rng.uniform(0.5, 2, n), theta + rng.uniform(0.5, 2, n)
            vel = rng.uniform(1, 3, n)
            motion = rng.uniform(-0.01, 0.01, n)
            ramp = rng.uniform(0.5, 2.0, n)
            last = rng.uniform(-1e-4, 1e-4, n)
            args = (a, theta, lo, hi, vel, 0.01, 0.5, 0.2, motion, ramp)
            task, mine = np.empty(n), last.copy()
            step = null_step(*args, mine, task)
            ref_step, ref_task = reference_null_step(*args, last)
            np.testing.assert_allclose(step, ref_step, atol=1e-12)
            np.testing.assert_allclose(task, ref_task, atol=1e-12)
            np.testing.assert_allclose(mine, step)               # ``last`` is updated
            # the task part is the motion's projection on the row space of A
            np.testing.assert_allclose(a @ task, a @ motion, atol=1e-12)
            np.testing.assert_allclose(task, np.linalg.pinv(a) @ (a @ motion), atol=1e-12)
            # from rest (``last`` in the null space, here 0), the step stays in it
            step0 = null_step(*args, np.zeros(n), task)
            np.testing.assert_allclose(a @ step0, 0.0, atol=1e-12)
            cap = 0.2 * vel * 0.01
            assert np.all(np.abs(step0) <= cap * (1 + 1e-12))


def test_spaced_samples_and_clip_match_plain_loops():
    rng = np.random.default_rng(5)
    theta = np.cumsum(rng.normal(scale=0.004, size=(500, 6)), axis=0)
    expected, last = [0], 0
    for k in range(1, len(theta)):
        if k == len(theta) - 1 or np.max(np.abs(theta[k] - theta[last])) >= 0.0175:
            expected.append(k)
            last = k
    np.testing.assert_array_equal(spaced_samples(theta, 0.0175), expected)
    np.testing.assert_array_equal(spaced_samples(theta[:1], 0.0175), [0])
    x = rng.normal(size=7)
    lo, hi = np.full(7, -0.5), np.full(7, 0.5)
    y = x.copy()
    clip_into(y, lo, hi)
    np.testing.assert_array_equal(y, np.clip(x, lo, hi))
