"""Inverse kinematics along a path: damped least squares on Pinocchio's Jacobians.

Method
------
Each sample's pose is met by Newton steps on the pose error, warm-started from
the previous sample (extrapolated: ``2 theta_{k-1} - theta_{k-2}``):

* error ``e = log6(T(theta)^-1 T_target)``, the twist from the tool centre point
  to the target in the TCP frame, linear part first;
* its Jacobian ``A = J_tcp``, the TCP frame's Jacobian in its own frame
  (``forwardKinematics``, ``computeFrameJacobian(..., LOCAL)``), without the
  factor ``Jlog6(T_target^-1 T(theta))`` of the exact derivative: ``Jlog6 = I +
  O(|e|)``, so the step converges quadratically all the same near a solution
  and is the same matrix at one; from far seeds it converges as often
  (benchmarks/README.md), and it saves Pinocchio's ``SE3`` calls: the error is
  computed in a kernel (:func:`keytraj.robot._kernels.se3_error`);
* the step solves ``(A^T W A + lambda I) dtheta = A^T W e`` with
  ``W = diag(1, 1, 1, L^2, L^2, L^2)`` (an angle counts as the arc it sweeps at the
  robot's reach ``L``) and the Levenberg-Marquardt damping of Sugihara (2011,
  "Solvability-unconcerned inverse kinematics by the Levenberg-Marquardt method"),
  ``lambda = e^T W e / 2 + 1e-9``: plain Newton near a solution (quadratic
  convergence), strongly damped far from one or at an unreachable target, where it
  settles on the closest pose instead of diverging;
* joint limits are constraints: a joint a step would take past its limit is put
  on the limit and left out of the step, which is solved again for the others;
* with ``free_axis`` the rotation about the TCP's tool axis is not a task (5
  rows): the target is first turned about its own tool axis to the TCP's
  rotation about it, so that the error is the smallest rotation aligning the two
  axes, and the solution does not depend on the target's rotation about its
  axis at all.  The tool axis is the TCP's z, or its x or y (``tool_axis``): the
  solver then works in a TCP frame turned so that its z is that axis.

Where the arm is redundant (7 joints, or 6 with a free tool axis) the warm start
is first order in the null space of the task: the task part ``A^+ A`` of the
last step (carrying its null-space part too would make the self-motion keep
going once started, a double integrator), plus a step ``(I - A^+ A) pull`` that
draws each joint toward the middle of its range at a rate of 0.5/s, eleven
times that at a limit (capped at 20 % of its speed limit per sample and at what
the limit leaves beside the task motion, and changing by at most 10 % of the
acceleration limit per sample), computed from the previous sample's Jacobian;
the Newton steps then restore the pose exactly.  Being first order, the
self-motion depends smoothly on the path and the base: a base moved by a
millimetre gives joint angles a fraction of a degree away, not another
self-motion.

Convergence: position error <= ``tol_position`` (m) and rotation error <=
``tol_rotation`` (rad); the rotation error is the angle of the rotation error, or
with ``free_axis`` the angle between the TCP's tool axis and the target's.

Why not pink or a QP through qpsolvers: both solve one quadratic program per
Newton step, which is what keeps joint limits as hard inequalities, but the
per-step Python and solver set-up (measured in benchmarks/README.md) is ten times
the cost of this 6 x 6 or 7 x 7 solve, and the 1 s budget for 6,000 samples
leaves about 50 us per sample.  Clamping with an active set meets the same limits
for a warm-started path, where at most one or two joints touch a limit at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._kernels import clip_into, lm_iteration, null_step
from ._models import RobotModel, import_pinocchio

__all__ = ["PathSolution", "PoseSolver", "TOOL_AXES"]

#: The TCP frame turned so that its z is the tool axis: columns are the new axes.
TOOL_AXES = {
    "z": np.eye(3),
    "x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
}

#: Null-space pull toward mid-range, in units of the half-range per second.
NULL_SPACE_RATE = 0.5
#: Largest null-space step, as a fraction of a joint's speed limit times the sample time.
NULL_SPACE_SPEED_FRACTION = 0.2


@dataclass
class PathSolution:
    """Joint angles along a path and how well each sample's pose is met.

    Attributes
    ----------
    theta : ndarray (N, n)
    position_error : ndarray (N,)
        Distance (m) between the TCP and the target.
    rotation_error : ndarray (N,)
        Angle (rad) of the remaining rotation (or of the tool axes, free axis).
    converged : ndarray (N,) bool
    jacobian : ndarray (N, m, n)
        The task Jacobian in the TCP frame at ``theta`` (m = 6, or 5 with a free axis).
    iterations : ndarray (N,) int
    """

    theta: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    converged: np.ndarray
    jacobian: np.ndarray
    iterations: np.ndarray


class PoseSolver:
    """Newton / Levenberg-Marquardt steps for one robot, TCP and task (see the module notes).

    The solver works on its own copy of the robot's Pinocchio model, to which the
    TCP is added as a frame (``keytraj_tcp``) on the tool frame.

    Parameters
    ----------
    robot : RobotModel
    tcp : ndarray (4, 4)
        The tool centre point in the tool frame (m).
    free_axis : bool
        Leave the rotation about the TCP's tool axis free.
    tool_axis : {"z", "x", "y"}
        The TCP's axis that is the tool's axis of symmetry.
    tol_position, tol_rotation : float
        Convergence thresholds (m, rad).
    """

    def __init__(self, robot: RobotModel, tcp, *, free_axis=False, tool_axis="z",
                 tol_position=1e-7, tol_rotation=1e-7):
        pin = import_pinocchio()
        if tool_axis not in TOOL_AXES:
            raise ValueError(f"tool_axis should be one of {', '.join(TOOL_AXES)}, got "
                             f"{tool_axis!r}.")
        self.pin = pin
        self.robot = robot
        self.model = pin.Model(robot.model)
        tool = self.model.frames[robot.tool_frame_id]
        self.tcp = np.asarray(tcp, dtype=float)
        self.tool_axis = tool_axis
        self.turn = np.eye(4)
        self.turn[:3, :3] = TOOL_AXES[tool_axis]
        self.fid = self.model.addFrame(pin.Frame(
            "keytraj_tcp", tool.parentJoint, robot.tool_frame_id,
            tool.placement * pin.SE3(self.tcp @ self.turn), pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.free_axis = bool(free_axis)
        self.m = 5 if free_axis else 6
        L = max(robot.reach + float(np.linalg.norm(self.tcp[:3, 3])), 1e-3)
        self.length = L
        self.w = np.array([1.0, 1.0, 1.0, L * L, L * L, L * L])
        self.tol_p, self.tol_r = float(tol_position), float(tol_rotation)
        self.lo = np.ascontiguousarray(robot.lower, dtype=float)
        self.hi = np.ascontiguousarray(robot.upper, dtype=float)
        self.velocity = np.ascontiguousarray(robot.velocity, dtype=float)
        self.n = robot.n_joints
        self.simple = robot._cont_q.size == 0
        self._eye = np.eye(6)

    def unlimited(self) -> "PoseSolver":
        """The same solver without joint position limits (to tell what a limit stops)."""
        import copy

        other = copy.copy(self)
        other.lo = np.full(self.n, -np.inf)
        other.hi = np.full(self.n, np.inf)
        other.data = self.model.createData()
        return other

    def q(self, theta) -> np.ndarray:
        """Pinocchio's configuration of joint angles ``theta``."""
        return theta if self.simple else self.robot.configuration(theta)

    def tcp_pose(self, theta) -> np.ndarray:
        """(4, 4) The TCP in Pinocchio's world frame at joint angles ``theta``."""
        self.pin.framesForwardKinematics(self.model, self.data, self.q(theta))
        return np.array(self.data.oMf[self.fid].homogeneous) @ self.turn.T

    def task_targets(self, targets) -> np.ndarray:
        """(N, 4, 4) TCP targets turned to the task frame (its z the tool axis)."""
        return np.ascontiguousarray(np.asarray(targets, dtype=float) @ self.turn)

    # ------------------------------------------------------------------ one iteration
    def _iterate(self, theta, target, out_theta, out_a):
        """Errors at ``theta`` for ``target`` (4, 4).

        The next step goes in ``out_theta``, the Jacobian in ``out_a``
        (:func:`keytraj.robot._kernels.lm_iteration`).
        """
        pin = self.pin
        q = self.q(theta)
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL)
        return lm_iteration(M.homogeneous, target, J, self.w, self.m, self.free_axis, theta,
                            self.lo, self.hi, self.tol_p, self.tol_r, out_theta, out_a)

    def _newton(self, start, target, max_iter, out_theta, out_a):
        """Newton steps from ``start``; the result in ``out_theta``, its Jacobian in ``out_a``.

        Returns ``(position_error, rotation_error, converged, iterations)``.
        """
        cur, nxt, best = self._buffers
        best_a = self._best_a
        cur[:] = start
        clip_into(cur, self.lo, self.hi)
        best_cost = np.inf
        best_p = best_r = np.inf
        stall = 0
        for it in range(max_iter + 1):
            p_err, r_err, cost, ok = self._iterate(cur, target, nxt, out_a)
            if ok:
                out_theta[:] = cur
                return p_err, r_err, True, it
            if cost < best_cost * (1.0 - 1e-9):
                best[:] = cur
                best_a[:] = out_a
                best_cost, best_p, best_r, stall = cost, p_err, r_err, 0
            else:
                stall += 1
                if stall >= 4:      # no progress: the closest pose (unreachable target)
                    break
            cur, nxt = nxt, cur
        out_theta[:] = best
        out_a[:] = best_a
        return best_p, best_r, False, it

    def _allocate(self):
        self._buffers = tuple(np.empty(self.n) for _ in range(3))
        self._best_a = np.empty((self.m, self.n))

    def solve(self, theta, target, *, max_iter=30):
        """Newton steps from ``theta`` to ``target`` (4, 4), in Pinocchio's world frame (m).

        Returns
        -------
        theta : ndarray (n,)
            The solution, or the closest pose met when not converged.
        position_error, rotation_error : float
        converged : bool
        jacobian : ndarray (m, n)
        iterations : int
        """
        T = self.task_targets(np.asarray(target, dtype=float)[None])[0]
        self._allocate()
        out, A = np.empty(self.n), np.empty((self.m, self.n))
        p, r, ok, it = self._newton(np.asarray(theta, dtype=float), T, max_iter, out, A)
        return out, p, r, ok, A, it

    # ------------------------------------------------------------------ a whole path
    def track(self, theta0, targets, time, *, max_iter=30) -> PathSolution:
        """Solve every target in order, warm-started from the previous sample.

        Parameters
        ----------
        theta0 : ndarray (n,)
            A solution of (or a start near) ``targets[0]``.
        targets : ndarray (N, 4, 4)
            TCP poses in Pinocchio's world frame (m).
        time : ndarray (N,)
        """
        targets = self.task_targets(targets)
        N, n, m = len(targets), self.n, self.m
        theta_out = np.empty((N, n))
        p_out, r_out = np.empty(N), np.empty(N)
        ok = np.zeros(N, dtype=bool)
        jac = np.empty((N, m, n))
        iters = np.zeros(N, dtype=int)
        redundant = n > m
        acc = self.robot.acceleration
        # the null-space motion changes by at most 10 % of the acceleration limit per
        # sample (5 v_max / s where none is known), so that it starts and stops smoothly
        ramp = 0.1 * (acc if acc is not None else 5.0 * np.where(
            np.isfinite(self.velocity), self.velocity, 1.0))
        ramp = np.ascontiguousarray(ramp, dtype=float)
        last_null = np.zeros(n)
        task = np.empty(n)
        self._allocate()
        guess = np.asarray(theta0, dtype=float)
        for k in range(N):
            if k >= 2 and ok[k - 1] and ok[k - 2]:
                prev, motion = theta_out[k - 1], theta_out[k - 1] - theta_out[k - 2]
                if redundant:
                    # the task part of the last step, and a first-order pull in the null space
                    dt = float(time[k] - time[k - 1])
                    step = null_step(jac[k - 1], prev, self.lo, self.hi, self.velocity, dt,
                                     NULL_SPACE_RATE, NULL_SPACE_SPEED_FRACTION, motion, ramp,
                                     last_null, task)
                    guess = prev + task + step
                else:
                    guess = prev + motion
            elif k >= 1:
                guess = theta_out[k - 1]     # do not extrapolate out of a failed sample
            p_out[k], r_out[k], ok[k], iters[k] = self._newton(
                guess, targets[k], max_iter, theta_out[k], jac[k])
        return PathSolution(theta_out, p_out, r_out, ok, jac, iters)
