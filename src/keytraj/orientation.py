"""Quaternions, roll-pitch-yaw angles and rigid fits for tool orientation.

The paper (Sec. II) describes each measurement as a 6-D vector: the tool's
Cartesian position and its "Euler's roll-pitch-yaw angles".  Trackers and
robots usually deliver unit quaternions instead; this module turns them into
angles that can be learned, and back.

Conventions
-----------
Quaternion
    Arrays of shape ``(N, 4)`` in the order ``(qw, qx, qy, qz)``, scalar first.
    ``q`` and ``-q`` are the same rotation.
Roll, pitch, yaw
    Radians, extrinsic rotations about the fixed x, then y, then z axes, so
    that ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (the ROS/REP-103 and
    "ZYX intrinsic" convention).  This is exactly
    ``scipy.spatial.transform.Rotation.as_euler("xyz")`` (lower case:
    extrinsic).  Pitch lies in ``[-pi/2, pi/2]``; roll and yaw are unwrapped
    along time by :func:`quaternion_to_rpy`, so they may leave ``(-pi, pi]``.
Dropouts
    Rows with a NaN in any component are missing samples: they stay NaN and
    are skipped by the sign and unwrapping passes (the next valid sample is
    compared with the last valid one).

Gimbal lock
-----------
Where ``|pitch|`` is near ``pi/2`` the x and z axes line up and only
``roll - yaw`` (pitch = +pi/2) or ``roll + yaw`` (pitch = -pi/2) is defined;
roll and yaw on their own are not unique, and tiny changes of the rotation can
move them by large amounts.  keytraj does not try to repair this.
:func:`quaternion_to_rpy` warns with a :class:`~keytraj._validation.GimbalLockWarning`
when any ``|pitch|`` exceeds :data:`GIMBAL_LOCK_PITCH` (85 degrees) and suggests
learning the quaternion components instead (``orientation="quat"`` in
:func:`keytraj.io.load_demonstration`, ``--orientation quat`` on the command
line).  scipy's own gimbal-lock warning is silenced in favour of that one.
"""
from __future__ import annotations

import warnings

import numba
import numpy as np
from numpy.typing import ArrayLike

from ._validation import GimbalLockWarning, InputError, check_array

__all__ = [
    "GIMBAL_LOCK_PITCH",
    "normalize_quaternions",
    "make_quaternions_continuous",
    "quaternion_to_rpy",
    "rpy_to_quaternion",
    "unwrap_angles",
    "rigid_fit",
]

#: |pitch| above which :func:`quaternion_to_rpy` warns about gimbal lock (radians, 85 deg).
GIMBAL_LOCK_PITCH = np.deg2rad(85.0)

#: Quaternions with a norm at or below this are treated as "zero norm".
_ZERO_NORM = 1e-12


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True)
def _sign_continuity_kernel(q):
    """Flip quaternions so that consecutive valid ones have a non-negative dot product.

    Prior validation of data is assumed: ``q`` is C-contiguous float64 of shape
    ``(N, 4)``; rows containing NaN are dropouts.  Works in place and returns ``q``.
    """
    n = q.shape[0]
    prev = -1
    for i in range(n):
        if np.isnan(q[i, 0]) or np.isnan(q[i, 1]) or np.isnan(q[i, 2]) or np.isnan(q[i, 3]):
            continue
        if prev >= 0:
            dot = (q[i, 0] * q[prev, 0] + q[i, 1] * q[prev, 1]
                   + q[i, 2] * q[prev, 2] + q[i, 3] * q[prev, 3])
            if dot < 0.0:
                for k in range(4):
                    q[i, k] = -q[i, k]
        prev = i
    return q


def _reference_sign_continuity(q):
    """Plain-Python oracle for :func:`_sign_continuity_kernel` (returns a copy)."""
    q = np.array(q, dtype=float, copy=True)
    prev = None
    for i in range(len(q)):
        if np.isnan(q[i]).any():
            continue
        if prev is not None and float(np.dot(q[i], prev)) < 0.0:
            q[i] = -q[i]
        prev = q[i]
    return q


@numba.njit(cache=True)
def _unwrap_kernel(a):
    """Unwrap each column of ``a`` (radians) in place, skipping NaN entries.

    Prior validation of data is assumed: ``a`` is C-contiguous float64 ``(N, D)``.
    A jump larger than pi between a valid entry and the previous valid entry of
    the same column is removed by adding a multiple of 2 pi, as ``numpy.unwrap``.
    """
    n, d = a.shape
    two_pi = 2.0 * np.pi
    for j in range(d):
        offset = 0.0
        prev = np.nan
        for i in range(n):
            v = a[i, j]
            if np.isnan(v):
                continue
            v = v + offset
            if not np.isnan(prev):
                # numpy.unwrap's rule, on the raw difference of valid neighbours
                delta = v - prev
                if delta >= np.pi or delta <= -np.pi:
                    ddmod = (delta + np.pi) % two_pi - np.pi
                    if ddmod == -np.pi and delta > 0.0:
                        ddmod = np.pi
                    corr = ddmod - delta
                    offset += corr
                    v += corr
            a[i, j] = v
            prev = v
    return a


def _reference_unwrap(a):
    """NumPy oracle for :func:`_unwrap_kernel`: ``numpy.unwrap`` on the valid entries."""
    a = np.array(a, dtype=float, copy=True)
    for j in range(a.shape[1]):
        ok = ~np.isnan(a[:, j])
        a[ok, j] = np.unwrap(a[ok, j])
    return a


@numba.njit(cache=True)
def _kabsch_kernel(reference, points, rotations, centroids):
    """Rigid fit of a marker set in every frame (Kabsch / SVD).

    Prior validation of data is assumed.

    Parameters
    ----------
    reference : ndarray, shape (K, 3)
        Marker positions of the reference configuration, already centred.
    points : ndarray, shape (F, K, 3)
        Marker positions per frame; a frame with any NaN gives NaN output.
    rotations : ndarray, shape (F, 3, 3)
        Output: ``R_f`` minimising ``sum_k ||R_f reference_k - (points_fk - c_f)||^2``.
    centroids : ndarray, shape (F, 3)
        Output: ``c_f``, the mean marker position of frame ``f``.
    """
    n_frames, n_markers, _ = points.shape
    for f in range(n_frames):
        bad = False
        for k in range(n_markers):
            for c in range(3):
                if np.isnan(points[f, k, c]):
                    bad = True
        if bad:
            rotations[f, :, :] = np.nan
            centroids[f, :] = np.nan
            continue
        cen = np.zeros(3)
        for k in range(n_markers):
            for c in range(3):
                cen[c] += points[f, k, c]
        cen /= n_markers
        h = np.zeros((3, 3))  # H = sum_k reference_k (points_k - c)^T
        for k in range(n_markers):
            for a in range(3):
                for b in range(3):
                    h[a, b] += reference[k, a] * (points[f, k, b] - cen[b])
        u, s, vt = np.linalg.svd(h)
        d = np.linalg.det(vt.T @ u.T)
        corr = np.eye(3)
        if d < 0.0:
            corr[2, 2] = -1.0
        rotations[f, :, :] = vt.T @ corr @ u.T
        centroids[f, :] = cen


def _rotation():
    """SciPy's Rotation, imported on first use: the import costs 0.5 s at start-up."""
    from scipy.spatial.transform import Rotation

    return Rotation


def _reference_rigid_fit(reference, points):
    """Oracle for :func:`_kabsch_kernel` through ``Rotation.align_vectors``."""
    reference = np.asarray(reference, float)
    ref = reference - reference.mean(axis=0)
    rots = np.full((len(points), 3, 3), np.nan)
    cens = np.full((len(points), 3), np.nan)
    for f, p in enumerate(np.asarray(points, float)):
        if np.isnan(p).any():
            continue
        c = p.mean(axis=0)
        rot, _ = _rotation().align_vectors(p - c, ref)
        rots[f] = rot.as_matrix()
        cens[f] = c
    return rots, cens


# --------------------------------------------------------------------------- wrappers
def normalize_quaternions(q: ArrayLike, *, path: str | None = None) -> np.ndarray:
    """Return unit quaternions, raising on a quaternion of zero norm.

    Parameters
    ----------
    q : array_like, shape (N, 4)
        Quaternions ``(qw, qx, qy, qz)``; rows with NaN are dropouts and stay NaN.
    path : str, optional
        File the quaternions come from, used in the error message.

    Returns
    -------
    ndarray, shape (N, 4)
        ``q / |q|`` row by row.

    Raises
    ------
    InputError
        If a valid row has norm <= 1e-12.
    """
    q = check_array(q, "q", ndim=2, allow_nan=True)
    if q.shape[1] != 4:
        raise ValueError(f"q should have shape (N, 4), got shape {q.shape}.")
    norm = np.linalg.norm(q, axis=1)
    zero = np.flatnonzero(norm <= _ZERO_NORM)  # NaN compares False: dropouts pass
    if zero.size:
        raise InputError(f"quaternion of zero norm at sample {zero[0]} "
                         f"({zero.size} such rows)", path=path)
    return q / norm[:, None]


def make_quaternions_continuous(q: ArrayLike) -> np.ndarray:
    """Choose the sign of each quaternion so that the sequence has no sign jumps.

    ``q`` and ``-q`` are the same rotation; sample ``n`` is negated when its dot
    product with the previous valid sample is negative.  The first valid sample
    keeps its sign.

    Parameters
    ----------
    q : array_like, shape (N, 4)
        Quaternions; NaN rows are dropouts and are skipped.

    Returns
    -------
    ndarray, shape (N, 4)
        A new array; every consecutive pair of valid rows has ``dot >= 0``.
    """
    q = check_array(q, "q", ndim=2, allow_nan=True)
    if q.shape[1] != 4:
        raise ValueError(f"q should have shape (N, 4), got shape {q.shape}.")
    return _sign_continuity_kernel(q.copy())


def unwrap_angles(angles: ArrayLike) -> np.ndarray:
    """Unwrap angle columns along time, skipping NaN dropouts.

    Parameters
    ----------
    angles : array_like, shape (N,) or (N, D)
        Radians.

    Returns
    -------
    ndarray, same shape
        As ``numpy.unwrap(angles, axis=0)`` applied to the valid entries of each
        column: consecutive valid entries differ by at most pi.
    """
    a = np.asarray(angles, dtype=float)
    one_d = a.ndim == 1
    a2 = check_array(a.reshape(-1, 1) if one_d else a, "angles", ndim=2, allow_nan=True)
    out = _unwrap_kernel(a2.copy())
    return out[:, 0] if one_d else out


def quaternion_to_rpy(q: ArrayLike, *, unwrap: bool = True, warn: bool = True,
                      source: str | None = None) -> np.ndarray:
    """Convert quaternions to roll, pitch, yaw (radians), continuous along time.

    Parameters
    ----------
    q : array_like, shape (N, 4)
        Quaternions ``(qw, qx, qy, qz)``, not necessarily of unit norm; NaN
        rows are dropouts.
    unwrap : bool, default True
        Unwrap roll and yaw (and pitch) along time with :func:`unwrap_angles`.
    warn : bool, default True
        Warn with :class:`~keytraj._validation.GimbalLockWarning` when ``|pitch| > 85 deg``
        somewhere (gimbal lock: see the module docstring).
    source : str, optional
        Named in the warning (loaders pass the file path).

    Returns
    -------
    ndarray, shape (N, 3)
        ``(roll, pitch, yaw)`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``, i.e.
        ``Rotation.from_quat(q, scalar_first=True).as_euler("xyz")``.

    Raises
    ------
    InputError
        On a quaternion of zero norm.
    """
    q = normalize_quaternions(q, path=source)
    out = np.full((q.shape[0], 3), np.nan)
    ok = ~np.isnan(q).any(axis=1)
    if ok.any():
        with warnings.catch_warnings():
            # scipy's "Gimbal lock detected" is replaced by the KeytrajWarning below
            warnings.simplefilter("ignore", UserWarning)
            out[ok] = _rotation().from_quat(q[ok], scalar_first=True).as_euler("xyz")
    if warn and ok.any():
        worst = float(np.max(np.abs(out[ok, 1])))
        if worst > GIMBAL_LOCK_PITCH:
            n_bad = int(np.sum(np.abs(out[ok, 1]) > GIMBAL_LOCK_PITCH))
            where = "" if source is None else f"{source}: "
            warnings.warn(
                f"{where}|pitch| reaches {np.rad2deg(worst):.1f} deg (> 85 deg) in {n_bad} "
                "samples: near gimbal lock roll and yaw are not unique; consider "
                "orientation='quat' (--orientation quat)", GimbalLockWarning, stacklevel=2)
    if unwrap:
        out = _unwrap_kernel(out)
    return out


def rpy_to_quaternion(rpy: ArrayLike) -> np.ndarray:
    """Convert roll, pitch, yaw (radians, convention of :func:`quaternion_to_rpy`) to quaternions.

    Parameters
    ----------
    rpy : array_like, shape (N, 3)

    Returns
    -------
    ndarray, shape (N, 4)
        Unit quaternions ``(qw, qx, qy, qz)``, made sign-continuous with
        :func:`make_quaternions_continuous`; NaN rows stay NaN.
    """
    rpy = check_array(rpy, "rpy", ndim=2, allow_nan=True)
    if rpy.shape[1] != 3:
        raise ValueError(f"rpy should have shape (N, 3), got shape {rpy.shape}.")
    out = np.full((rpy.shape[0], 4), np.nan)
    ok = ~np.isnan(rpy).any(axis=1)
    if ok.any():
        out[ok] = _rotation().from_euler("xyz", rpy[ok]).as_quat(scalar_first=True)
    return _sign_continuity_kernel(out)


def rigid_fit(reference: ArrayLike, points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Fit the rigid motion of a marker set in every frame (Kabsch / SVD).

    Parameters
    ----------
    reference : array_like, shape (K, 3)
        Marker positions in the reference configuration, K >= 3, not collinear.
    points : array_like, shape (F, K, 3)
        Marker positions per frame; frames with any NaN marker are dropouts.

    Returns
    -------
    rotations : ndarray, shape (F, 3, 3)
        Proper rotations ``R_f`` (det +1) minimising
        ``sum_k ||R_f (reference_k - mean(reference)) - (points_fk - c_f)||^2``;
        NaN for dropout frames.
    centroids : ndarray, shape (F, 3)
        ``c_f``, the mean marker position of each frame (the tool position).
    """
    reference = check_array(reference, "reference", ndim=2)
    points = check_array(points, "points", ndim=3, allow_nan=True)
    if reference.shape[1] != 3 or reference.shape[0] < 3:
        raise ValueError(f"reference should have shape (K, 3) with K >= 3, got shape "
                         f"{reference.shape}.")
    if points.shape[1:] != reference.shape:
        raise ValueError(f"points should have shape (F, {reference.shape[0]}, 3), got shape "
                         f"{points.shape}.")
    ref = np.ascontiguousarray(reference - reference.mean(axis=0))
    rotations = np.empty((points.shape[0], 3, 3))
    centroids = np.empty((points.shape[0], 3))
    _kabsch_kernel(ref, points, rotations, centroids)
    return rotations, centroids
