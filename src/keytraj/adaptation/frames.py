"""Rigid poses for task frames: SO(3) and SE(3) on plain arrays, and ``frames.csv``.

Conventions
-----------
Pose
    A 4x4 homogeneous matrix ``[[R, t], [0, 1]]`` that maps coordinates in the
    frame to the world: ``p_world = R p_frame + t``. Poses are composed and
    inverted as matrices, never by adding six numbers.
Roll, pitch, yaw
    keytraj's convention (:mod:`keytraj.orientation`): radians,
    ``R = Rz(yaw) Ry(pitch) Rx(roll)``, scipy's ``Rotation.as_euler("xyz")``.
Quaternion
    ``(qw, qx, qy, qz)``, scalar first.
Tangent space
    A rotation vector ``w`` (3,) is ``exp([w]x)``; the body perturbation of ``R``
    by ``w`` is ``R exp([w]x)`` (:func:`log_so3` of ``R0^T R``).

The kernels are NumPy on stacks of matrices (any leading shape). scipy's
``Rotation`` is the test oracle; it is not used here because importing
``scipy.spatial`` adds 0.1-0.4 s to every ``keytraj learn``, which computes the
default frame model (start and goal frames) at the end of each fit.
"""
from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from .._validation import InputError

__all__ = ["rpy_to_matrix", "matrix_to_rpy", "quat_to_matrix", "matrix_to_quat",
           "exp_so3", "log_so3", "karcher_mean", "pose_matrix", "invert_pose",
           "as_pose", "parse_pose", "read_task_frames", "RESERVED_FRAMES"]

#: Frame names keytraj defines itself: the world (the identity in every
#: demonstration) and the positions of the first and the last key point.
RESERVED_FRAMES = ("world", "start", "goal")


# ----------------------------------------------------------------------------- kernels
def _rx(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of roll, pitch, yaw (..., 3): ``Rz Ry Rx``."""
    rpy = np.asarray(rpy, dtype=float)
    return _rz(rpy[..., 2]) @ _ry(rpy[..., 1]) @ _rx(rpy[..., 0])


def matrix_to_rpy(R) -> np.ndarray:
    """Roll, pitch, yaw (..., 3) of rotation matrices (..., 3, 3); pitch in [-pi/2, pi/2].

    At gimbal lock (|pitch| = pi/2) roll and yaw are not unique; the split chosen
    here may differ from scipy's.
    """
    R = np.asarray(R, dtype=float)
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) ``(qw, qx, qy, qz)``."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(R) -> np.ndarray:
    """Unit quaternions (..., 4) ``(qw, qx, qy, qz)`` with ``qw >= 0`` (Shepperd's method).

    Each quaternion is computed from the largest of its four squared components,
    so it stays accurate at every angle, pi included.
    """
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    m = R.reshape(-1, 9)
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m.T
    cand = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22,
                     1 - m00 - m11 + m22], -1)
    k = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(cand[np.arange(k.size), k], 1e-300))
    a, b, c = m21 - m12, m02 - m20, m10 - m01          # 4 w x, 4 w y, 4 w z
    e, f, g = m01 + m10, m02 + m20, m12 + m21          # 4 x y, 4 x z, 4 y z
    table = np.stack([np.stack([s * s / 4, a, b, c], -1), np.stack([a, s * s / 4, e, f], -1),
                      np.stack([b, e, s * s / 4, g], -1), np.stack([c, f, g, s * s / 4], -1)],
                     1)                                  # (n, 4, 4): row i = 4 q_i q
    q = table[np.arange(k.size), k] / s[:, None]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q.reshape(shape + (4,))


def _hat(w):
    z = np.zeros(w.shape[:-1])
    return np.stack([np.stack([z, -w[..., 2], w[..., 1]], -1),
                     np.stack([w[..., 2], z, -w[..., 0]], -1),
                     np.stack([-w[..., 1], w[..., 0], z], -1)], -2)


def exp_so3(w) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (Rodrigues)."""
    w = np.asarray(w, dtype=float)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    K = _hat(w)
    small = theta < 1e-6
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta ** 2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - theta ** 2 / 24.0, (1.0 - np.cos(t)) / t ** 2)
    return np.eye(3) + a * K + b * (K @ K)


def quat_to_rotvec(q) -> np.ndarray:
    """Rotation vectors (..., 3) of quaternions (..., 4), angle ``2 atan2(|v|, w)``.

    The angle lies in [0, 2 pi): a sign-continuous quaternion sequence gives a
    continuous rotation-vector sequence, also through an angle of pi.
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    small = s < 1e-12
    scale = np.where(small, 2.0 / np.where(small, q[..., 0], 1.0),
                     angle / np.where(small, 1.0, s))
    return v * scale[..., None]


def log_so3(R) -> np.ndarray:
    """Rotation vectors (..., 3), angle in [0, pi], of rotation matrices (..., 3, 3).

    Through the quaternion (:func:`matrix_to_quat`, ``qw >= 0``), which stays
    accurate near an angle of 0 and of pi.
    """
    return quat_to_rotvec(matrix_to_quat(R))


def karcher_mean(R, weights=None, *, n_iter=10, tol=1e-12) -> np.ndarray:
    """Weighted intrinsic (Karcher) mean of rotations on SO(3).

    Parameters
    ----------
    R : ndarray (..., M, 3, 3)
        M rotations per mean.
    weights : ndarray (..., M), optional
        Non-negative, at least one positive per mean; default equal.
    n_iter : int
        Gauss-Newton steps ``mean <- mean exp(sum_m w_m log(mean^T R_m) / sum w)``.

    Returns
    -------
    ndarray (..., 3, 3)
        Started from the member of largest weight; converges when the members
        lie within pi/2 of each other.
    """
    R = np.asarray(R, dtype=float)
    w = np.ones(R.shape[:-2]) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum(axis=-1, keepdims=True)
    start = np.argmax(w, axis=-1)
    mean = np.take_along_axis(R, start[..., None, None, None], axis=-3)[..., 0, :, :]
    for _ in range(n_iter):
        step = np.einsum("...m,...mi->...i", w,
                         log_so3(np.swapaxes(mean, -1, -2)[..., None, :, :] @ R))
        mean = mean @ exp_so3(step)
        if np.max(np.abs(step), initial=0.0) < tol:
            break
    return mean


def pose_matrix(position, rotation=None) -> np.ndarray:
    """4x4 poses (..., 4, 4) from positions (..., 3) and rotation matrices (..., 3, 3)."""
    p = np.asarray(position, dtype=float)
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., :3, :3] = np.eye(3) if rotation is None else rotation
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def invert_pose(T) -> np.ndarray:
    """Inverse of 4x4 poses (..., 4, 4): ``[[R^T, -R^T t], [0, 1]]``."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return pose_matrix(-np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]), Rt)


# ----------------------------------------------------------------------------- wrappers
def as_pose(value, name: str) -> np.ndarray:
    """One pose as a 4x4 matrix, from any of the forms the API accepts.

    Parameters
    ----------
    value : array_like
        A 4x4 matrix, ``(x, y, z)``, ``(x, y, z, roll, pitch, yaw)`` or
        ``(x, y, z, qw, qx, qy, qz)``.
    name : str
        The argument, for the error message.

    Returns
    -------
    ndarray (4, 4)
    """
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} should be finite, got {value!r}.")
    if a.shape == (4, 4):
        R = a[:3, :3]
        if not (np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0
                and np.allclose(a[3], [0, 0, 0, 1])):
            raise ValueError(f"{name} should be a rigid 4x4 pose (a rotation matrix and a "
                             "translation), got a matrix whose 3x3 block is not a rotation.")
        return a.copy()
    if a.shape == (3,):
        return pose_matrix(a)
    if a.shape == (6,):
        return pose_matrix(a[:3], rpy_to_matrix(a[3:]))
    if a.shape == (7,):
        if np.linalg.norm(a[3:]) < 1e-12:
            raise ValueError(f"{name} has a quaternion of zero norm: {value!r}.")
        return pose_matrix(a[:3], quat_to_matrix(a[3:]))
    raise ValueError(f"{name} should be a 4x4 pose, (x, y, z), (x, y, z, roll, pitch, yaw) "
                     f"or (x, y, z, qw, qx, qy, qz), got shape {a.shape}.")


def parse_pose(text: str, what: str, *, sizes=(3, 6)) -> np.ndarray:
    """The numbers of ``"x,y,z[,roll,pitch,yaw]"`` (command-line syntax), as an array.

    Raises ``ValueError`` naming ``what`` when the text is not ``sizes`` numbers.
    """
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise ValueError(f"{what} should be comma-separated numbers "
                         f"(x,y,z[,roll,pitch,yaw]), got {text!r}.") from None
    if len(values) not in sizes or not np.all(np.isfinite(values)):
        want = " or ".join(str(s) for s in sizes)
        raise ValueError(f"{what} should be {want} finite numbers (x,y,z[,roll,pitch,yaw]), "
                         f"got {len(values)}: {text!r}.")
    return np.asarray(values)


def _demo_name(source) -> str:
    return os.path.basename(os.fspath(source))


def read_task_frames(path, sources) -> dict:
    """Read ``frames.csv``: the pose of every named frame in every demonstration.

    The header is ``demo,frame,x,y,z,roll,pitch,yaw`` or ``demo,frame,x,y,z,qw,qx,qy,qz``
    (any column order). ``demo`` is a demonstration's file name without its
    folder; every demonstration needs one row per frame.

    Parameters
    ----------
    path : str or Path
    sources : sequence of str
        The demonstrations' files, in the order they are learned.

    Returns
    -------
    dict
        ``{frame name: ndarray (M, 4, 4)}`` in ``sources`` order.

    Raises
    ------
    InputError
        Naming ``path``: a missing column, a bad number, an unknown demonstration, a
        missing or repeated (demo, frame) row, or a reserved frame name.
    """
    path = Path(path)
    names = [_demo_name(s) for s in sources]
    if len(set(names)) != len(names):
        raise InputError("two demonstrations have the same file name, so frames.csv cannot "
                         "tell them apart", path=str(path))
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError("no such task-frames file", path=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text CSV file", path=str(path)) from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise InputError("the task-frames file is empty; expected the header "
                         "demo,frame,x,y,z,roll,pitch,yaw", path=str(path))
    header = [c.strip().lower() for c in rows[0]]
    rot_cols = None
    for cols in (("roll", "pitch", "yaw"), ("qw", "qx", "qy", "qz")):
        if all(c in header for c in cols):
            rot_cols = cols
    need = ("demo", "frame", "x", "y", "z")
    missing = [c for c in need if c not in header]
    if missing or rot_cols is None:
        raise InputError(f"header should be demo,frame,x,y,z,roll,pitch,yaw (or qw,qx,qy,qz "
                         f"instead of the angles), got {','.join(header)}", path=str(path))
    idx = {c: header.index(c) for c in need + rot_cols}
    poses: dict = {}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) < len(header):
            raise InputError(f"line {line} has {len(row)} fields, expected {len(header)}",
                             path=str(path))
        demo, frame = row[idx["demo"]].strip(), row[idx["frame"]].strip()
        if not frame:
            raise InputError(f"line {line}: the frame name is empty", path=str(path))
        if frame.lower() in RESERVED_FRAMES:
            raise InputError(f"line {line}: frame name {frame!r} is reserved (keytraj's "
                             "world, start and goal frames); rename it", path=str(path))
        try:
            nums = np.array([float(row[idx[c]]) for c in ("x", "y", "z") + rot_cols])
        except ValueError:
            raise InputError(f"line {line}: x, y, z and the orientation should be numbers, "
                             f"got {row!r}", path=str(path)) from None
        if demo not in names:
            raise InputError(f"line {line}: demo {demo!r} is not one of the demonstrations "
                             f"({', '.join(names)})", path=str(path))
        try:
            pose = as_pose(nums, f"line {line}")
        except ValueError as exc:
            raise InputError(str(exc).rstrip("."), path=str(path)) from None
        slot = poses.setdefault(frame, [None] * len(names))
        m = names.index(demo)
        if slot[m] is not None:
            raise InputError(f"line {line}: a second row for demo {demo!r}, frame {frame!r}",
                             path=str(path))
        slot[m] = pose
    if not poses:
        raise InputError("no frame rows after the header", path=str(path))
    for frame, slot in poses.items():
        absent = [names[m] for m, p in enumerate(slot) if p is None]
        if absent:
            raise InputError(f"frame {frame!r} has no pose for demo {absent[0]!r}"
                             + (f" (and {len(absent) - 1} more)" if len(absent) > 1 else ""),
                             path=str(path))
    return {f: np.stack(s) for f, s in poses.items()}
