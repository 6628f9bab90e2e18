"""Robot descriptions: forward kinematics against hand-worked values and the URDF itself."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from keytraj.robot import load_robot

from .robot_cases import ROBOTS

# Zero posture, from the manufacturers' published kinematic parameters (m):
#   UR5  (a2, a3, d1, d4, d5, d6) = (-0.425, -0.39225, 0.089159, 0.10915, 0.09465, 0.0823):
#        x = -(a2 + a3), y = d4 + d6, z = d1 - d5
#   UR10 (a2, a3, d1, d4, d5, d6) = (-0.612, -0.5723, 0.1273, 0.163941, 0.1157, 0.0922)
#   Panda (d1, d3, d5, a4, a5, a7, dF) = (0.333, 0.316, 0.384, 0.0825, -0.0825, 0.088, 0.107):
#        x = a7, z = d1 + d3 + d5 - dF, flange z pointing down
#   xArm7 (d1, d3, d5, d7, a3, a4, a5) = (0.267, 0.293, 0.3425, 0.097, 0.0525, 0.0775, 0.076):
#        x = a3 + a4 + a5, z = d1 + d3 - d5 - d7 (folded), flange z pointing down
ZERO_POSTURE = {
    "ur5": (0.425 + 0.39225, 0.10915 + 0.0823, 0.089159 - 0.09465),
    "ur10": (0.612 + 0.5723, 0.163941 + 0.0922, 0.1273 - 0.1157),
    "panda": (0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107),
    "xarm7": (0.0525 + 0.0775 + 0.076, 0.0, 0.267 + 0.293 - 0.3425 - 0.097),
}


@pytest.mark.parametrize("name", ROBOTS)
def test_zero_posture_flange_matches_the_published_parameters(robots, name):
    T = robots[name].tool_pose(np.zeros(robots[name].n_joints))
    np.testing.assert_allclose(T[:3, 3], ZERO_POSTURE[name], atol=1e-5)
    if name in ("panda", "xarm7"):
        np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-4)


def _urdf_fk(urdf, tool_link, angles):
    """Forward kinematics straight from the URDF's <joint> elements (no Pinocchio)."""
    joints = {j.find("child").get("link"): j for j in ET.parse(urdf).getroot().findall("joint")}
    chain, link = [], tool_link
    while link in joints:
        chain.append(joints[link])
        link = joints[link].find("parent").get("link")
    T = np.eye(4)
    for j in reversed(chain):
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        A = np.eye(4)
        A[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        A[:3, 3] = xyz
        T = T @ A
        kind = j.get("type")
        if kind in ("revolute", "continuous", "prismatic"):
            ax = j.find("axis")
            axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None
                                                else "1 0 0").split()])
            q = angles[j.get("name")]
            M = np.eye(4)
            if kind == "prismatic":
                M[:3, 3] = axis * q
            else:
                M[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * q).as_matrix()
            T = T @ M
    return T


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_kinematics_agrees_with_the_urdf_composed_by_hand(robots, name):
    robot = robots[name]
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(5):
        theta = rng.uniform(lo, hi)
        T = robot.tool_pose(theta)
        ref = _urdf_fk(robot.source, robot.tool_frame, dict(zip(robot.joint_names, theta)))
        np.testing.assert_allclose(T, ref, atol=1e-9)


def test_panda_keeps_its_seven_arm_joints_and_published_acceleration_limits(robots):
    panda = robots["panda"]
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_allclose(panda.acceleration, [15, 7.5, 10, 12.5, 15, 20, 20])
    assert robots["ur5"].acceleration is None


@pytest.mark.parametrize("name", ROBOTS)
def test_limits_and_collision_model_come_from_the_description(robots, name):
    robot = robots[name]
    assert np.all(robot.lower < robot.upper)
    assert np.all((robot.velocity > 0) & np.isfinite(robot.velocity))
    assert robot.geometry is not None and len(robot.geometry.collisionPairs) > 0
    # the reference posture is free of self-collision with the chosen pairs
    import pinocchio as pin

    assert not pin.computeCollisions(robot.model, robot.data, robot.geometry,
                                     robot.geometry_data, robot.reference, True)


def test_user_urdf_needs_a_tool_frame_and_reads_like_the_builtin(robots):
    ur5 = robots["ur5"]
    with pytest.raises(ValueError, match="tool_frame is required"):
        load_robot(urdf=ur5.source)
    other = load_robot(urdf=ur5.source, tool_frame="tool0")
    theta = np.array([0.1, -1.0, 1.2, -0.5, 1.4, 0.3])
    np.testing.assert_allclose(other.tool_pose(theta), ur5.tool_pose(theta), atol=1e-12)
    with pytest.raises(ValueError, match="tool_frame should be a frame"):
        load_robot("ur5", tool_frame="no_such_link")
    with pytest.raises(ValueError, match="robot should be one of"):
        load_robot("kuka_iiwa")
