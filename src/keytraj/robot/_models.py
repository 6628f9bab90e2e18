"""Robot descriptions: the kinematic and collision models, through Pinocchio.

Built-in robots are the URDF descriptions shipped by ``example-robot-data``,
found with ``example-robot-data-loaders`` (the same files ``example_robot_data.load``
reads); any other URDF is read with ``pinocchio.buildModelsFromUrdf``.  Nothing
kinematic is written by hand here: joint placements, axes, position and velocity
limits and collision geometry all come from the description.

=========  =====================  ==============  ===============================
name       description            flange frame    notes
=========  =====================  ==============  ===============================
``ur5``    ``ur5_robot.urdf``     ``tool0``       SRDF: collision pairs, no accel.
``ur10``   ``ur10_robot.urdf``    ``tool0``       no SRDF: pairs as for a URDF
``panda``  ``panda.urdf``         ``panda_link8`` 7 arm joints; fingers locked
``xarm7``  ``xarm7.urdf``         ``link_eef``    UFactory xArm 7
=========  =====================  ==============  ===============================

Acceleration limits are not part of URDF (nor of Pinocchio's model).  They are
checked only where known: the Panda's from Franka's published joint limits
(:data:`ACCELERATION_LIMITS`), or any robot's from ``max_joint_acc``.

Self-collision pairs: the SRDF's ``disable_collisions`` list where the robot has
one; otherwise every pair of bodies that are neither on the same joint nor on a
parent-child joint pair, less the pairs already touching at the reference
configuration (the "default" collisions a setup assistant would disable too).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import InputError

__all__ = ["RobotModel", "load_robot", "BUILTIN_ROBOTS", "ACCELERATION_LIMITS",
           "import_pinocchio"]

#: Built-in robot -> (example-robot-data name, flange frame, joints locked at the
#: reference posture).
BUILTIN_ROBOTS = {
    "ur5": ("ur5", "tool0", ()),
    "ur10": ("ur10", "tool0", ()),
    "panda": ("panda", "panda_link8", ("panda_finger_joint1", "panda_finger_joint2")),
    "xarm7": ("xarm7", "link_eef", ()),
}

#: Joint acceleration limits (rad/s^2) that URDF cannot carry: Franka Emika,
#: "Robot and interface specifications", joint space limits of the Panda.
ACCELERATION_LIMITS = {
    "panda": (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
}


def import_pinocchio():
    """Import and return ``pinocchio``, or raise ``MissingExtraError`` naming the extra.

    Pinocchio takes about 0.2-0.7 s to import, so it is imported here, on first
    use, never at ``import keytraj``.
    """
    from .._runtime.extras import require

    return require("pinocchio", "robot", "keytraj robot")


@dataclass
class RobotModel:
    """A serial arm ready for inverse kinematics.

    Attributes
    ----------
    name : str
        ``"ur5"``, ..., or the URDF file's stem.
    model, data : pinocchio.Model, pinocchio.Data
        The kinematic model (locked joints removed) and its workspace.
    geometry, geometry_data : pinocchio.GeometryModel or None
        The collision model with its active pairs; None without collision geometry.
    tool_frame : str
        The frame the tool centre point is given in (the flange by default).
    tool_frame_id : int
    joint_names : tuple of str, length n
        The arm joints, in the order of the output columns.
    lower, upper : ndarray (n,)
        Joint position limits (rad or m); +-inf for continuous joints.
    velocity : ndarray (n,)
        Joint speed limits (rad/s or m/s); inf where the description has none.
    acceleration : ndarray (n,) or None
        Joint acceleration limits (rad/s^2), when known.
    reference : ndarray (n,)
        The description's reference posture (SRDF), else the middle of the limits.
    root_placement : ndarray (4, 4)
        The root link (``base_link``, ``panda_link0``) in Pinocchio's world frame.
    reach : float
        An upper bound (m) of the distance from the first joint's origin to the flange.
    source : str
        The URDF file.
    collision_note : str
        How the collision pairs were chosen, or why there are none.
    """

    name: str
    model: object
    data: object
    geometry: object
    geometry_data: object
    tool_frame: str
    tool_frame_id: int
    joint_names: tuple
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None
    reference: np.ndarray
    root_placement: np.ndarray
    reach: float
    source: str
    collision_note: str
    _simple_q: np.ndarray = field(repr=False, default=None)
    _simple_v: np.ndarray = field(repr=False, default=None)
    _cont_q: np.ndarray = field(repr=False, default=None)
    _cont_v: np.ndarray = field(repr=False, default=None)

    @property
    def n_joints(self) -> int:
        """n, the number of arm joints (columns of the output)."""
        return len(self.joint_names)

    @property
    def first_joint_origin(self) -> np.ndarray:
        """(3,) The first joint's origin in Pinocchio's world frame (m)."""
        return np.array(self.model.jointPlacements[1].translation)

    def configuration(self, theta) -> np.ndarray:
        """Pinocchio's configuration vector q (nq,) of joint angles ``theta`` (n,).

        Revolute and prismatic joints are copied; a continuous joint's angle becomes
        its ``(cos, sin)`` pair.
        """
        theta = np.asarray(theta, dtype=float)
        if self._cont_q.size == 0:
            return theta.copy()
        q = np.empty(self.model.nq)
        q[self._simple_q] = theta[self._simple_v]
        q[self._cont_q] = np.cos(theta[self._cont_v])
        q[self._cont_q + 1] = np.sin(theta[self._cont_v])
        return q

    def tool_pose(self, theta) -> np.ndarray:
        """(4, 4) The tool frame in Pinocchio's world frame at joint angles ``theta``."""
        pin = import_pinocchio()
        pin.framesForwardKinematics(self.model, self.data, self.configuration(theta))
        return np.array(self.data.oMf[self.tool_frame_id].homogeneous)


def _joint_layout(model, path):
    """Index arrays mapping joint angles (nv) to q (nq); refuses non-arm joints."""
    simple_q, simple_v, cont_q, cont_v, names = [], [], [], [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        short = jm.shortname()
        names.append(model.names[j])
        if jm.nq == 1 and jm.nv == 1:
            simple_q.append(jm.idx_q)
            simple_v.append(jm.idx_v)
        elif jm.nq == 2 and jm.nv == 1 and "RUB" in short:
            cont_q.append(jm.idx_q)
            cont_v.append(jm.idx_v)
        else:
            raise InputError(f"joint {model.names[j]!r} is a {short}; keytraj robot handles "
                             "revolute, continuous and prismatic joints only", path=path)
    as_int = lambda a: np.array(a, dtype=int)  # noqa: E731
    return tuple(names), as_int(simple_q), as_int(simple_v), as_int(cont_q), as_int(cont_v)


def _builtin_paths(loader_name):
    """(urdf, srdf or None, package folder) of an example-robot-data robot."""
    from .._runtime.extras import require

    require("example_robot_data.robots_loader", "robot",
            "the robot descriptions (example-robot-data-loaders)")
    from example_robot_data.robots_loader import ROBOTS
    from example_robot_data.utils import getModelPath
    loader = ROBOTS[loader_name]
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    root = getModelPath(sub)
    srdf = None
    if loader.srdf_filename:
        srdf = os.path.join(root, loader.path, loader.srdf_subpath, loader.srdf_filename)
    return os.path.join(root, sub), srdf, os.path.normpath(os.path.join(root, "..", ".."))


def _read_urdf(pin, urdf, package_dirs, path_for_errors):
    """Kinematic and collision models; collision None when the meshes cannot be read."""
    try:
        model = pin.buildModelFromUrdf(urdf)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on a bad URDF
        text = " ".join(str(exc).split())[:200]
        raise InputError(f"not a readable URDF ({type(exc).__name__}: {text})",
                         path=path_for_errors) from None
    try:
        geometry = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.COLLISION,
                                         package_dirs=package_dirs)
    except Exception as exc:
        return model, None, f"no collision model: the URDF's meshes could not be read ({exc})"
    if len(geometry.geometryObjects) == 0:
        return model, None, "no collision model: the description has no collision geometry"
    return model, geometry, ""


def _lock_joints(pin, model, geometry, names, reference_q, path):
    ids = []
    for n in names:
        if not model.existJointName(n):
            raise InputError(f"no joint {n!r} to lock in the description", path=path)
        ids.append(model.getJointId(n))
    if geometry is None:
        return pin.buildReducedModel(model, ids, reference_q), None
    reduced, geoms = pin.buildReducedModel(model, [geometry], ids, reference_q)
    return reduced, geoms[0]


def _default_pairs(pin, model, geometry, reference_q):
    """Pairs of bodies on distinct, non-adjacent joints, free at the reference posture."""
    geometry.addAllCollisionPairs()
    parents = model.parents
    data, gdata = model.createData(), geometry.createData()
    pin.computeCollisions(model, data, geometry, gdata, reference_q, False)
    keep = []
    for k, pair in enumerate(geometry.collisionPairs):
        a = geometry.geometryObjects[pair.first].parentJoint
        b = geometry.geometryObjects[pair.second].parentJoint
        if a == b or parents[a] == b or parents[b] == a:
            continue
        if gdata.collisionResults[k].isCollision():
            continue
        keep.append(pair)
    geometry.removeAllCollisionPairs()
    for pair in keep:
        geometry.addCollisionPair(pair)


def _reach(model, tool_frame_id):
    """Sum of the link lengths from the first joint to the tool frame (an upper bound)."""
    frame = model.frames[tool_frame_id]
    total = float(np.linalg.norm(frame.placement.translation))
    j = frame.parentJoint
    while j > 1:
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
        j = model.parents[j]
    return total


def load_robot(robot="ur5", *, urdf=None, tool_frame=None, max_joint_acc=None) -> RobotModel:
    """Load a robot description for :func:`keytraj.robot.solve`.

    Parameters
    ----------
    robot : {"ur5", "ur10", "panda", "xarm7"}, default "ur5"
        A built-in description (ignored for the kinematics when ``urdf`` is given;
        then it is only the name shown).
    urdf : str or path-like, optional
        Any URDF file; meshes are looked up beside it and in its parent folders
        (``package://`` URIs).  Needs ``tool_frame``.
    tool_frame : str, optional
        The frame the TCP is given in; default the flange (``tool0``,
        ``panda_link8``, ``link_eef``).
    max_joint_acc : float or sequence of float, optional
        Joint acceleration limits (rad/s^2), one for all joints or one per joint;
        default :data:`ACCELERATION_LIMITS` where known, else not checked.

    Returns
    -------
    RobotModel

    Raises
    ------
    ValueError
        Unknown ``robot``, ``tool_frame`` or limits of the wrong length.
    InputError
        An unreadable URDF or an unsupported joint.
    MissingExtraError
        Without the ``robot`` extra.
    """
    pin = import_pinocchio()
    if urdf is None:
        if robot not in BUILTIN_ROBOTS:
            raise ValueError(f"robot should be one of {', '.join(BUILTIN_ROBOTS)} (or pass "
                             f"urdf=), got {robot!r}.")
        loader_name, flange, locked = BUILTIN_ROBOTS[robot]
        path, srdf, package = _builtin_paths(loader_name)
        name = robot
    else:
        path = os.fspath(urdf)
        if not Path(path).is_file():
            raise InputError("no such URDF file", path=path)
        if tool_frame is None:
            raise ValueError("tool_frame is required with urdf= (the flange link of the "
                             "description).")
        srdf, locked, flange = None, (), tool_frame
        here = Path(path).resolve().parent
        package = [str(p) for p in [here, *here.parents][:4]]
        name = Path(path).stem
    model, geometry, note = _read_urdf(pin, path, package, path)
    if srdf is not None:
        pin.loadReferenceConfigurations(model, srdf, False)
    refs = [np.array(entry.data()) for entry in model.referenceConfigurations]
    reference_q = refs[0] if refs else np.array(pin.neutral(model))
    if locked:
        full = model
        model, geometry = _lock_joints(pin, model, geometry, locked, reference_q, path)
        reference_q = np.concatenate([
            reference_q[full.joints[full.getJointId(n)].idx_q:][:model.joints[j].nq]
            for j, n in enumerate(model.names) if j > 0])
    tool_frame = tool_frame or flange
    if not model.existFrame(tool_frame):
        frames = [f.name for f in model.frames if f.name not in ("universe",)]
        raise ValueError(f"tool_frame should be a frame of {name}, got {tool_frame!r}; frames "
                         f"are: {', '.join(frames[-12:])}.")
    fid = model.getFrameId(tool_frame)
    names, sq, sv, cq, cv = _joint_layout(model, path)
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    if cq.size:
        lo, hi = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
        lo[sv], hi[sv] = lower[sq], upper[sq]
        lower, upper = lo, hi
    bad = ~(lower < upper)
    lower[bad], upper[bad] = -np.inf, np.inf   # URDF without limits: unbounded
    velocity = np.array(model.velocityLimit, dtype=float)
    velocity[~(velocity > 0)] = np.inf
    acceleration = _acceleration(max_joint_acc, ACCELERATION_LIMITS.get(name)
                                 if urdf is None else None, len(names))
    robot_model = RobotModel(
        name=name, model=model, data=model.createData(), geometry=None, geometry_data=None,
        tool_frame=tool_frame, tool_frame_id=fid, joint_names=names, lower=lower,
        upper=upper, velocity=velocity, acceleration=acceleration,
        reference=np.zeros(len(names)), root_placement=np.eye(4),
        reach=_reach(model, fid), source=path, collision_note=note,
        _simple_q=sq, _simple_v=sv, _cont_q=cq, _cont_v=cv)
    robot_model.reference = _reference_angles(robot_model, reference_q if refs else None)
    q_ref = robot_model.configuration(robot_model.reference)
    if geometry is not None:
        if srdf is not None:
            geometry.addAllCollisionPairs()
            pin.removeCollisionPairs(model, geometry, srdf, False)
            robot_model.collision_note = f"collision pairs from {Path(srdf).name}"
        else:
            _default_pairs(pin, model, geometry, q_ref)
            robot_model.collision_note = ("collision pairs: all non-adjacent bodies free at "
                                          "the reference posture (no SRDF)")
        if len(geometry.collisionPairs) == 0:
            robot_model.collision_note = "no collision pairs to check"
        else:
            robot_model.geometry = geometry
            robot_model.geometry_data = geometry.createData()
    pin.framesForwardKinematics(model, robot_model.data, q_ref)
    root = _root_frame(model)
    robot_model.root_placement = np.array(robot_model.data.oMf[root].homogeneous)
    return robot_model


def _root_frame(model):
    """The first body frame attached to the universe (``base_link``, ``panda_link0``)."""
    pin = import_pinocchio()
    for k, f in enumerate(model.frames):
        if f.parentJoint == 0 and f.type == pin.FrameType.BODY and f.name != "universe":
            if f.name != "world":
                return k
    return 0


def _reference_angles(robot_model, reference_q):
    """The SRDF's reference posture as joint angles, else mid-range (0 if unbounded)."""
    lo, hi = robot_model.lower, robot_model.upper
    mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    if reference_q is None:
        return mid
    q = np.asarray(reference_q, dtype=float)
    theta = np.empty(robot_model.n_joints)
    theta[robot_model._simple_v] = q[robot_model._simple_q]
    cq = robot_model._cont_q
    theta[robot_model._cont_v] = np.arctan2(q[cq + 1], q[cq])
    return np.clip(theta, lo, hi)


def _acceleration(given, default, n):
    values = given if given is not None else default
    if values is None:
        return None
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,) or not np.all(arr > 0):
        raise ValueError(f"max_joint_acc should be one positive value or {n} (one per joint), "
                         f"got {np.asarray(values).tolist()}.")
    return arr
