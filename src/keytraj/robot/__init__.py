"""From a Cartesian trajectory to a joint trajectory a robot can run (``keytraj[robot]``).

``solve(trajectory, robot, base=..., tcp=...)`` turns a generalized trajectory
``X_gen`` (or any pose trajectory) into joint angles of a robot description by
inverse kinematics on Pinocchio, and checks what a cell needs to know: reach,
joint limits, joint speed and acceleration, singularities, continuity and
self-collision, each with the time spans where it fails.  ``place_base`` searches
where to put the robot.  Nothing here imports Pinocchio before it is needed.

Notation
--------
theta : (N, n)
    Joint angles, one column per arm joint of the description.
T_k : (4, 4)
    The pose of the tool centre point (TCP) wanted at sample k.
base, tcp : (4, 4)
    The robot's root frame in the trajectory's frame; the TCP in the flange frame.
sigma_min
    The singularity margin: the smallest singular value of the task Jacobian with
    its linear rows divided by the robot's reach.

Modules: ``_models`` (descriptions), ``_poses`` (conventions), ``_ik`` and
``_kernels`` (the solver), ``_checks``, ``_solve``, ``_placement``, ``_report``,
``_io``, ``_run`` (the command).
"""
from ._checks import RobotViolation
from ._io import read_cartesian_path, write_joint_trajectory
from ._models import BUILTIN_ROBOTS, RobotModel, load_robot
from ._placement import Placement, place_base
from ._poses import pose_matrix
from ._solve import CartesianPath, Feasibility, JointTrajectory, solve

__all__ = [
    "solve",
    "place_base",
    "load_robot",
    "RobotModel",
    "JointTrajectory",
    "Feasibility",
    "RobotViolation",
    "Placement",
    "CartesianPath",
    "read_cartesian_path",
    "write_joint_trajectory",
    "pose_matrix",
    "BUILTIN_ROBOTS",
]
