"""Inverse kinematics along a path: damped least squares on Pinocchio's Jacobians.

Method
------
Each sample's pose is met by Newton steps on the pose error, warm-started from
the previous sample (extrapolated: ``2 theta_{k-1} - theta_{k-2}``):

* error ``e = log6(T(theta)^-1 T_target)`` (Pinocchio), the twist from the tool
  centre point to the target in the TCP frame, linear part first;
* its Jacobian ``A = Jlog6(T_target^-1 T(theta)) Ad(tcp^-1) J_tool``, with
  ``J_tool`` the tool frame's Jacobian in its own frame
  (``forwardKinematics``, ``computeFrameJacobian(..., LOCAL)``);
* the step solves ``(A^T W A + lambda I) dtheta = A^T W e`` with
  ``W = diag(1, 1, 1, L^2, L^2, L^2)`` (an angle counts as the arc it sweeps at the
  robot's reach ``L``) and the Levenberg-Marquardt damping of Sugihara (2011,
  "Solvability-unconcerned inverse kinematics by the Levenberg-Marquardt method"),
  ``lambda = e^T W e / 2 + 1e-9``: plain Newton near a solution (quadratic
  convergence), strongly damped far from one or at an unreachable target, where it
  settles on the closest pose instead of diverging;
* joint limits are constraints: a joint a step would take past its limit is put
  on the limit and left out of the step, which is solved again for the others;
* with ``free_axis`` the rotation about the TCP's z axis is not a task (5 rows).

Where the arm is redundant (7 joints, or 6 with a free tool axis) the warm start
also takes a step in the null space of the task, ``(I - A^+ A) dtheta_0``, that
draws each joint toward the middle of its range at a rate of 0.5/s, eleven times
that at a limit (capped at
20 % of its speed limit per sample, and at what the limit leaves beside the
joint's own motion, and changing by at most 10 % of the acceleration limit per
sample), computed from the previous sample's Jacobian;
the Newton steps then restore the pose exactly.

Convergence: position error <= ``tol_position`` (m) and rotation error <=
``tol_rotation`` (rad); the rotation error is the angle of the rotation error, or
with ``free_axis`` the angle between the TCP's z axis and the target's.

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

from ._kernels import lm_iteration, null_step
from ._models import RobotModel, import_pinocchio

__all__ = ["PathSolution", "PoseSolver"]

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
        Leave the rotation about the TCP's z axis free.
    tol_position, tol_rotation : float
        Convergence thresholds (m, rad).
    """

    def __init__(self, robot: RobotModel, tcp, *, free_axis=False, tol_position=1e-7,
                 tol_rotation=1e-7):
        pin = import_pinocchio()
        self.pin = pin
        self.robot = robot
        self.model = pin.Model(robot.model)
        tool = self.model.frames[robot.tool_frame_id]
        self.tcp = np.asarray(tcp, dtype=float)
        self.fid = self.model.addFrame(pin.Frame(
            "keytraj_tcp", tool.parentJoint, robot.tool_frame_id,
            tool.placement * pin.SE3(self.tcp), pin.FrameType.OP_FRAME))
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

    def tcp_pose(self, theta) -> np.ndarray:
        """(4, 4) The TCP in Pinocchio's world frame at joint angles ``theta``."""
        q = theta if self.simple else self.robot.configuration(theta)
        self.pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.fid].homogeneous)

    # ------------------------------------------------------------------ one iteration
    def _iterate(self, theta, target, out_theta, out_a):
        """Errors at ``theta``; the next step in ``out_theta``, the Jacobian in ``out_a``."""
        pin = self.pin
        q = theta if self.simple else self.robot.configuration(theta)
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL)
        iMd = M.actInv(target)
        err = pin.log6(iMd).vector
        jlog = pin.Jlog6(iMd.inverse())
        return lm_iteration(jlog, J, err, iMd.translation, iMd.rotation, self.w, self.m,
                            self.free_axis, theta, self.lo, self.hi, self.tol_p, self.tol_r,
                            out_theta, out_a)

    def solve(self, theta, target, *, max_iter=30):
        """Newton steps from ``theta`` to ``target`` (a ``pinocchio.SE3``).

        Returns
        -------
        theta : ndarray (n,)
            The solution, or the closest pose met when not converged.
        position_error, rotation_error : float
        converged : bool
        jacobian : ndarray (m, n)
        iterations : int
        """
        theta = np.clip(np.asarray(theta, dtype=float), self.lo, self.hi)
        nxt = np.empty(self.n)
        A = np.empty((self.m, self.n))
        best = None
        best_cost = np.inf
        stall = 0
        for it in range(max_iter + 1):
            p_err, r_err, cost, ok = self._iterate(theta, target, nxt, A)
            if ok:
                return theta, p_err, r_err, True, A, it
            if cost < best_cost * (1.0 - 1e-9):
                best, best_cost, stall = (theta, p_err, r_err, A.copy()), cost, 0
            else:
                stall += 1
                if stall >= 4:      # no progress: the closest pose (unreachable target)
                    break
            theta, nxt = nxt, theta
        theta, p_err, r_err, A = best
        return theta, p_err, r_err, False, A, it

    # ------------------------------------------------------------------ a whole path
    def track(self, theta0, targets, time, *, max_iter=30) -> PathSolution:
        """Solve every target in order, warm-started from the previous sample.

        Parameters
        ----------
        theta0 : ndarray (n,)
            A solution of (or a start near) ``targets[0]``.
        targets : list of pinocchio.SE3, length N
        time : ndarray (N,)
        """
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
        last_null = np.zeros(n)
        prev = prev2 = None
        for k in range(N):
            if prev is None:
                guess = theta0
            else:
                guess = prev if prev2 is None else 2.0 * prev - prev2
                if redundant and ok[k - 1]:
                    dt = float(time[k] - time[k - 1])
                    step = null_step(jac[k - 1], prev, self.lo, self.hi, self.velocity, dt,
                                     NULL_SPACE_RATE, NULL_SPACE_SPEED_FRACTION, guess - prev)
                    change = np.max(np.abs(step - last_null) / (ramp * dt * dt))
                    if change > 1.0:
                        step = last_null + (step - last_null) / change
                    last_null = step
                    guess = guess + step
            th, pe, re, conv, A, it = self.solve(guess, targets[k], max_iter=max_iter)
            theta_out[k], p_out[k], r_out[k], ok[k], jac[k], iters[k] = th, pe, re, conv, A, it
            prev2, prev = prev, th
            if not conv:
                prev2 = None    # do not extrapolate out of a failed sample
        return PathSolution(theta_out, p_out, r_out, ok, jac, iters)
