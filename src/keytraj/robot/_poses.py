"""Poses: the trajectory's samples, the base and the TCP as homogeneous matrices.

Conventions
-----------
* A pose ``(x, y, z, roll, pitch, yaw)`` is ``T = [R | p]`` with
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``, keytraj's roll-pitch-yaw convention
  (:mod:`keytraj.orientation`; scipy's ``Rotation.from_euler("xyz", ...)``).
  Angles are radians in Python and degrees on the command line.
* Positions of the trajectory, the base and the TCP are in the trajectory's units
  (``"mm"`` or ``"m"``); everything handed to Pinocchio is in metres.
* The trajectory's orientation columns, ``roll, pitch, yaw`` or ``qw, qx, qy, qz``,
  are the orientation of the TCP frame.  A trajectory with positions only gets one
  fixed TCP orientation, by default :data:`DEFAULT_TOOL_ORIENTATION`: the TCP's z
  axis pointing down the trajectory frame's -z (a tool held above the part and
  pointing at it), x along +x.
"""
from __future__ import annotations

import numpy as np

from .._validation import InputError

__all__ = ["pose_matrix", "pose_vector", "parse_pose", "parse_region", "parse_numbers",
           "pose_text", "trajectory_poses", "DEFAULT_TOOL_ORIENTATION", "UNIT_TO_METRES"]

#: The TCP orientation of a position-only trajectory: roll 180 deg (z down), radians.
DEFAULT_TOOL_ORIENTATION = (np.pi, 0.0, 0.0)

UNIT_TO_METRES = {"m": 1.0, "mm": 1e-3}


def _rotation(rpy):
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", np.asarray(rpy, dtype=float).reshape(-1, 3)).as_matrix()


def pose_matrix(pose, *, name="pose") -> np.ndarray:
    """A 4 x 4 homogeneous matrix from ``(x, y, z, roll, pitch, yaw)`` (radians) or 4 x 4.

    Examples
    --------
    >>> T = pose_matrix([1.0, 2.0, 3.0, 0.0, 0.0, np.pi / 2])
    >>> np.round(T[:3, 0], 12).tolist(), T[:3, 3].tolist()
    ([0.0, 1.0, 0.0], [1.0, 2.0, 3.0])
    """
    arr = np.asarray(pose, dtype=float)
    if arr.shape == (4, 4):
        R = arr[:3, :3]
        if (not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0
                or not np.allclose(arr[3], [0, 0, 0, 1])):
            raise ValueError(f"{name} should be a rigid transform (rotation and translation), "
                             "got a 4 x 4 matrix that is not one.")
        return arr.copy()
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} should be (x, y, z, roll, pitch, yaw) or a 4 x 4 matrix, "
                         f"got {np.asarray(pose).tolist()!r}.")
    T = np.eye(4)
    T[:3, :3] = _rotation(arr[3:])[0]
    T[:3, 3] = arr[:3]
    return T


def pose_vector(T) -> np.ndarray:
    """``(x, y, z, roll, pitch, yaw)`` (radians) of a 4 x 4 matrix (see :func:`pose_matrix`)."""
    from scipy.spatial.transform import Rotation

    T = np.asarray(T, dtype=float)
    return np.concatenate([T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_euler("xyz")])


def _numbers(text, n):
    """``n`` finite comma-separated numbers of ``text``, or None."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = None
    if values is None or len(values) != n or not np.all(np.isfinite(values)):
        return None
    return values


def parse_pose(text, what="--base") -> np.ndarray:
    """``"x,y,z,roll,pitch,yaw"`` (angles in degrees) as a 6-vector with angles in radians.

    ``"x,y,z"`` alone means no rotation.  Raises ``ValueError`` naming ``what``.
    """
    values = _numbers(text, 6)
    if values is None:
        values = _numbers(text, 3)
        if values is not None:
            values = values + [0.0, 0.0, 0.0]
    if values is None:
        raise ValueError(f"{what} should be x,y,z,roll,pitch,yaw (angles in degrees) or x,y,z, "
                         f"got {text!r}.")
    return np.concatenate([values[:3], np.deg2rad(values[3:])])


def parse_numbers(text, what) -> list[float]:
    """``"a"`` or ``"a1,a2,..."`` as a list of floats; ``ValueError`` naming ``what``."""
    try:
        values = [float(p) for p in str(text).split(",")]
    except ValueError:
        values = None
    if not values or not np.all(np.isfinite(values)):
        raise ValueError(f"{what} should be numbers separated by commas, got {text!r}.")
    return values


def pose_text(pose) -> str:
    """``"x,y,z,roll,pitch,yaw"`` of a 6-vector (angles radians), angles in degrees.

    6 significant digits: what ``--base`` and ``--tcp`` read back.

    Examples
    --------
    >>> pose_text([250.0, -300.0, 0.0, 0.0, 0.0, np.pi / 2])
    '250,-300,0,0,0,90'
    """
    v = np.asarray(pose, dtype=float)
    return ",".join(f"{x:.6g}" for x in np.concatenate([v[:3], np.rad2deg(v[3:])]))


def parse_region(text, what="--place-base") -> np.ndarray:
    """``"x0:x1,y0:y1,z0:z1,yaw0:yaw1"`` as a (4, 2) array (yaw in radians).

    A single number is a fixed value (``"0"`` is ``"0:0"``); the yaw range may be
    left out (``-180:180``).
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) == 3:
        parts.append("-180:180")
    out = []
    for p in parts:
        lo, _, hi = p.partition(":")
        try:
            a = float(lo)
            b = float(hi) if hi != "" else a
        except ValueError:
            a = b = np.nan
        out.append((min(a, b), max(a, b)))
    arr = np.array(out, dtype=float)
    if len(parts) != 4 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} should be x0:x1,y0:y1,z0:z1[,yaw0:yaw1] (trajectory units, "
                         f"yaw in degrees), got {text!r}.")
    arr[3] = np.deg2rad(arr[3])
    return arr


def trajectory_poses(data, columns, *, scale, tool_orientation=None, source="trajectory"):
    """Positions (m) and TCP rotations of every sample.

    Parameters
    ----------
    data : ndarray (N, D)
    columns : sequence of str, length D
        Must hold ``x, y, z``; orientation from ``roll, pitch, yaw`` or
        ``qw, qx, qy, qz`` when present.
    scale : float
        Metres per trajectory unit.
    tool_orientation : sequence of 3 float, optional
        ``(roll, pitch, yaw)`` radians: one orientation for every sample, instead of the
        trajectory's.  Default: the trajectory's, else :data:`DEFAULT_TOOL_ORIENTATION`.
    source : str
        For messages.

    Returns
    -------
    positions : ndarray (N, 3)
    rotations : ndarray (N, 3, 3)
    orientation : {"rpy", "quat", "fixed", "default"}
        Where the rotations came from.
    """
    columns = [str(c) for c in columns]
    missing = [c for c in ("x", "y", "z") if c not in columns]
    if missing:
        raise InputError(f"a robot path needs columns x, y, z; missing {', '.join(missing)} "
                         f"(columns are {', '.join(columns)})", path=source)
    data = np.asarray(data, dtype=float)
    positions = data[:, [columns.index(c) for c in "xyz"]] * scale
    N = data.shape[0]
    if tool_orientation is not None:
        R = np.broadcast_to(_rotation(tool_orientation)[0], (N, 3, 3)).copy()
        return positions, R, "fixed"
    if all(c in columns for c in ("roll", "pitch", "yaw")):
        rpy = data[:, [columns.index(c) for c in ("roll", "pitch", "yaw")]]
        return positions, _rotation(rpy), "rpy"
    if all(c in columns for c in ("qw", "qx", "qy", "qz")):
        from scipy.spatial.transform import Rotation

        q = data[:, [columns.index(c) for c in ("qw", "qx", "qy", "qz")]]
        norm = np.linalg.norm(q, axis=1)
        if np.any(~(norm > 1e-9)):
            k = int(np.flatnonzero(~(norm > 1e-9))[0])
            raise InputError(f"quaternion of zero norm at sample {k}", path=source)
        return positions, Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(), "quat"
    R = np.broadcast_to(_rotation(DEFAULT_TOOL_ORIENTATION)[0], (N, 3, 3)).copy()
    return positions, R, "default"
