"""Independent checks of a joint trajectory: nothing here uses keytraj's solver.

The targets are recomputed from the trajectory's columns with scipy's rotations,
the forward kinematics and Jacobians with a Pinocchio model read afresh from the
URDF file, the limits from that model.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pin = pytest.importorskip("pinocchio", reason="the robot extra is not installed "
                          "(pip install 'keytraj[robot]')")

AXES = {"x": 0, "y": 1, "z": 2}


def pose(v, scale=1.0):
    """4 x 4 of (x, y, z, roll, pitch, yaw) with the position times ``scale``."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", v[3:]).as_matrix()
    T[:3, 3] = np.asarray(v[:3]) * scale
    return T


def targets(time_data_columns, base, scale, tool_orientation=None):
    """Target TCP poses in the base frame (m), straight from the columns."""
    data, columns = time_data_columns
    cols = list(columns)
    P = data[:, [cols.index(c) for c in "xyz"]] * scale
    if tool_orientation is not None:
        R = np.broadcast_to(Rotation.from_euler("xyz", tool_orientation).as_matrix(),
                            (len(P), 3, 3))
    elif "qw" in cols:
        q = data[:, [cols.index(c) for c in ("qx", "qy", "qz", "qw")]]
        R = Rotation.from_quat(q).as_matrix()
    elif "roll" in cols:
        R = Rotation.from_euler("xyz", data[:, [cols.index(c) for c in
                                                ("roll", "pitch", "yaw")]]).as_matrix()
    else:   # keytraj robot's default for positions only: the tool pointing down
        R = np.broadcast_to(Rotation.from_euler("x", np.pi).as_matrix(), (len(P), 3, 3))
    Binv = np.linalg.inv(pose(base, scale))
    T = np.zeros((len(P), 4, 4))
    T[:, :3, :3] = Binv[:3, :3] @ R
    T[:, :3, 3] = P @ Binv[:3, :3].T + Binv[:3, 3]
    T[:, 3, 3] = 1
    return T


def fresh_model(robot):
    """A Pinocchio model read again from the URDF, fingers (Panda) locked at 0."""
    model = pin.buildModelFromUrdf(robot.source)
    extra = [n for n in model.names[1:] if n not in robot.joint_names]
    if extra:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in extra],
                                      pin.neutral(model))
    assert tuple(model.names[1:]) == robot.joint_names
    return model


def tcp_poses(robot, theta, tcp_m):
    """(N, 4, 4) TCP poses in the root frame of ``robot`` (the URDF's base link)."""
    model = fresh_model(robot)
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    out = []
    for th in theta:
        pin.framesForwardKinematics(model, data, th)
        out.append(data.oMf[fid].homogeneous @ tcp_m)
    return np.array(out)


def fk_errors(robot, theta, T_target, tcp_m, free_axis=None):
    """Position (m) and rotation (rad) errors of the joints' TCP, and det(J) (6 joints).

    ``free_axis`` ("x", "y", "z"): the rotation error is the angle between that
    axis of the TCP and of the target.
    """
    model = fresh_model(robot)
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    pe, re, det = [], [], []
    for th, T in zip(theta, T_target):
        pin.framesForwardKinematics(model, data, th)
        M = data.oMf[fid].homogeneous @ tcp_m
        pe.append(np.linalg.norm(M[:3, 3] - T[:3, 3]))
        if free_axis is not None:
            a = AXES[free_axis]
            re.append(np.arccos(np.clip(M[:3, a] @ T[:3, a], -1, 1)))
        else:
            re.append(Rotation.from_matrix(M[:3, :3].T @ T[:3, :3]).magnitude())
        if model.nv == 6:
            det.append(np.linalg.det(pin.computeFrameJacobian(model, data, th, fid,
                                                              pin.LOCAL)))
    return np.array(pe), np.array(re), np.array(det)


def assert_same_branch(robot, theta, det):
    """No flip of a configuration (the joint path has no step beyond the speed limit,
    checked by :func:`assert_runnable`, and):

    * 6 joints: det J keeps its sign, a branch changes only through det J = 0; for
      the URs the elbow (joint 3) and wrist (joint 5) keep their side too;
    * 7 joints (shoulder-elbow-wrist arms): the elbow (joint 4) keeps its side.  The
      wrist may pass joint 6 = 0, where joints 5 and 7 align: a redundant arm keeps
      its full rank there (the singularity check holds) and goes through smoothly,
      which is not a flip.
    """
    if det.size:
        assert np.all(np.sign(det) == np.sign(det[0])) and np.min(np.abs(det)) > 0
    if robot.name in ("ur5", "ur10"):
        for j in (2, 4):
            assert len(np.unique(np.sign(np.sin(theta[:, j])))) == 1, robot.joint_names[j]
    if robot.n_joints == 7:
        assert len(np.unique(np.sign(theta[:, 3]))) == 1, robot.joint_names[3]


def assert_runnable(robot, joints, data_columns, base, tcp, scale, *, free_axis=None,
                    tool_orientation=None):
    """The acceptance targets: poses within 0.1 mm / 0.1 deg, limits, steps, one branch.

    Returns the position (m) and rotation (rad) errors.
    """
    T = targets(data_columns, np.asarray(base), scale, tool_orientation)
    pe, re, det = fk_errors(robot, joints.positions, T, pose(tcp, scale), free_axis)
    assert pe.max() <= 1e-4, pe.max()
    assert np.rad2deg(re.max()) <= 0.1, np.rad2deg(re.max())
    model = fresh_model(robot)
    th = joints.positions
    assert np.all(th >= model.lowerPositionLimit) and np.all(th <= model.upperPositionLimit)
    step = np.abs(np.diff(th, axis=0))
    assert np.all(step <= model.velocityLimit * np.diff(joints.time)[:, None] * (1 + 1e-9))
    assert_same_branch(robot, th, det)
    return pe, re


def smallest_singular_value(robot, theta, tcp_m, rows=6):
    """The singularity margin of each row of ``theta``, recomputed: the TCP frame's
    Jacobian (first ``rows`` rows), linear rows divided by the reach."""
    model = fresh_model(robot)
    data = model.createData()
    fid = model.getFrameId(robot.tool_frame)
    frame = model.frames[fid]
    fid = model.addFrame(pin.Frame("tcp", frame.parentJoint, fid,
                                   frame.placement * pin.SE3(tcp_m), pin.FrameType.OP_FRAME))
    data = model.createData()
    L = robot.reach + np.linalg.norm(tcp_m[:3, 3])
    out = []
    for th in theta:
        J = pin.computeFrameJacobian(model, data, th, fid, pin.LOCAL)[:rows].copy()
        J[:3] /= L
        out.append(np.linalg.svd(J, compute_uv=False)[-1])
    return np.array(out)


def distance_to_polyline(points, vertices):
    """Distance of each point to the polyline through ``vertices``, and the index of the
    nearest vertex (through the segments beside each point's nearest vertices)."""
    from scipy.spatial import cKDTree

    _, near = cKDTree(vertices).query(points, k=4)
    best = np.full(len(points), np.inf)
    where = np.zeros(len(points), dtype=int)
    for col in range(near.shape[1]):
        for off in (-1, 0):
            i = np.clip(near[:, col] + off, 0, len(vertices) - 2)
            a, b = vertices[i], vertices[i + 1]
            ab = b - a
            u = np.clip(np.sum((points - a) * ab, axis=1) / np.maximum(
                np.sum(ab * ab, axis=1), 1e-300), 0.0, 1.0)
            d = np.linalg.norm(points - (a + u[:, None] * ab), axis=1)
            better = d < best
            best[better], where[better] = d[better], i[better]
    return best, where
