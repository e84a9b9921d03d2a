"""The look-ahead form's horizon: its knots, its variables, and the state of a tick along it.

:class:`Horizon` fixes the knot times (``h`` apart, the first ``fine_steps`` finer), the
variable blocks of the horizon QP (accelerations ``a0 .. a(N-1)``, joint displacements
``dq1 .. dqN``, velocities ``v1 .. vN``, each in its unit), the PD error decay at the knots, and
computes, every tick, the :class:`~avoidance.qp.tick_state.TickState` the pieces fill from:
the linearisation point (the previous plan shifted by one tick and re-integrated from the
measured state), the kinematics and dynamics at the measured state and at every knot of the
plan, the pairs now and along the horizon, and what the task tracks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.geometry import tool_point
from avoidance.points import PointSet
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Variables
from avoidance.terms.nullspace import clearance_criterion, clearance_gradient
from avoidance.terms.orientation import Orientation
from avoidance.terms.pairs import knot_pairs, pair_terms
from avoidance.terms.tasks import pd_decay
from controllers.online.horizon.geometry import PlanGeometry
from controllers.online.horizon.targets import knot_targets
from controllers.online.settings import LocalSettings
from controllers.online.setup import Setup
from controllers.online.tick_tasks import ReferenceTask

__all__ = ["Horizon"]


class Horizon:
    """The knots of the look-ahead QP and the state of a tick along them.

    Args:
        setup: The controller's arguments.
        s: Its settings.
    """

    def __init__(self, setup: Setup, s: LocalSettings, orientation: Orientation | None = None):
        self.setup, self.s, self.orientation = setup, s, orientation
        robot = setup.robot
        self.model, self.data = robot.model, robot.model.createData()
        n, N = robot.nv, s.horizon
        self.n, self.N = n, N
        h = np.full(N, s.horizon_step)
        h[: s.fine_steps] = s.fine_step
        self.h, self.tau = h, np.cumsum(h)  # interval lengths and knot times tau_1 .. tau_N
        self._starts = np.concatenate([[0.0], self.tau[:-1]])  # each stage's start time
        self.knot_weight = s.tracking_weight * h / self.tau[-1]
        self.stage_weight = h / s.horizon_step  # weights per unit time
        self.variables = v = Variables()
        a_scale = s.acceleration_scale
        self.a = [v.add(f"a{k}", n, a_scale) for k in range(N)]
        self.dq = [v.add(f"dq{k}", n, a_scale * s.horizon_step**2) for k in range(1, N + 1)]
        self.vel = [v.add(f"v{k}", n, a_scale * s.horizon_step) for k in range(1, N + 1)]
        # the tool (task point) first, then the checked points: one PointSet, frames resolved once
        self.pts = PointSet(robot, [tool_point(robot), *setup.points])
        self.radii = self.pts.radii[1:].copy()
        tool = tool_point(robot)
        self.tool_radius = max(
            [p.radius for p in setup.points if p.frame == tool.frame and not any(p.offset)],
            default=0.0,
        )
        self._decay_task = pd_decay(setup.kp, setup.kv, self.tau)
        self._decay_joint = pd_decay(setup.joint_kp, setup.joint_kv, self.tau)
        m = len(self.pts)
        geometry = setup.collision
        self.geometry = geometry if isinstance(geometry, PlanGeometry) else None
        self._now = (np.zeros(n), 0.0)  # the state's (v, t), for the geometry's terms
        self.P = np.zeros((N + 1, m, 3))  # the points now and at the knots (m)
        self.J = np.zeros((N + 1, m, 3, n))
        self._lower = np.tril_indices(n, -1)  # CRBA fills the upper triangle: mirror it
        if orientation is not None:  # the tool frame's rotation and angular Jacobian too
            self._tool = robot.frame_id(robot.ee_frame)
            self.R, self.Jw = np.zeros((N + 1, 3, 3)), np.zeros((N + 1, 3, n))
            self._drift = np.zeros(3)
            self._turning = np.flatnonzero(orientation.weights > 0.0)

    # ------------------------------------------------------------------ the tick's state
    def state(self, q, v, t, memory, task: ReferenceTask) -> TickState:
        """The state of the tick at ``(q, v, t)`` after the ``memory`` of the previous one."""
        plan = self.linearisation(v, t, memory)
        self._now = (v, t)
        M, h, bias, torque_rows, torque_offset = self.kinematics(q, v, plan)
        pairs = self._pairs(v, t, bias)
        displacements = plan[self.dq[0].start : self.dq[-1].slice.stop].reshape(self.N, self.n)
        kp = knot_pairs(
            self.P[1:, 1:],
            self.J[1:, 1:],
            self.radii,
            self.setup.obstacles,
            t + self.tau,
            displacements,
            safety=self.s.safety_distance,
            activation=self.s.activation_distance,
            near_now=pairs.near,
        )
        if self.geometry is not None:  # the geometry's nearest pairs after the points'
            s = self.s
            pairs, kp = self.geometry.joined(
                pairs,
                kp,
                displacements,
                safety=s.safety_distance,
                activation=s.activation_distance,
                look_ahead=self.tau[-1] + s.braking_time,
            )
        targets = knot_targets(self, q, v, t, bias[0], displacements, task)
        return TickState(
            q=q,
            v=v,
            t=t,
            plan=plan,
            a_applied=memory.a_applied,
            M=M,
            h=h,
            pairs=pairs,
            knot_pairs=kp,
            task=targets,
            clearance_gradients=self._gradients(pairs, kp),
            nullspace_jacobians=self._nullspace_jacobians(),
            torque_rows=torque_rows,
            torque_offset=torque_offset,
        )

    def linearisation(self, v: np.ndarray, t: float, memory: Any) -> np.ndarray:
        """The previous plan shifted to ``t``, re-integrated from the velocity ``v``: (nx,)."""
        n, N = self.n, self.N
        x = np.zeros(self.variables.size)
        A = np.zeros((N, n))
        if memory.plan is not None and memory.t is not None:
            shift = t - memory.t
            if 0.0 < shift <= self.tau[-1]:
                prev = memory.plan[: N * n].reshape(N, n)
                idx = np.searchsorted(self._starts, self._starts + shift, side="right") - 1
                A[:] = prev[np.clip(idx, 0, N - 1)]
        x[: N * n] = A.ravel()
        dq, vk = np.zeros(n), v.copy()
        for k in range(N):
            hk = self.h[k]
            dq = dq + hk * vk + 0.5 * hk * hk * A[k]
            vk = vk + hk * A[k]
            x[self.dq[k].slice] = dq
            x[self.vel[k].slice] = vk
        return x

    def kinematics(self, q: np.ndarray, v: np.ndarray, plan: np.ndarray) -> tuple:
        """Points and Jacobians now and at every knot, and the dynamics.

        Returns ``(M, h, bias, torque_rows, torque_offset)``: the mass matrix and nonlinear
        effects now, the points' accelerations at zero joint acceleration now, and the torque
        rows of the planned stages linearised about the plan.
        """
        model, data, pts, n, N = self.model, self.data, self.pts, self.n, self.N
        pin.forwardKinematics(model, data, q, v, np.zeros(n))
        bias = pts.bias_accelerations(data)
        if self.orientation is not None:
            acc = pin.getFrameAcceleration(model, data, self._tool, pin.LOCAL)
            self._drift = acc.angular.copy()
        self._points_at(0, q)
        M = pin.crba(model, data, q).copy()  # M may be Pinocchio's own buffer: copied
        M[self._lower] = M.T[self._lower]
        h = pin.nonLinearEffects(model, data, q, v).copy()
        rows = np.zeros((max(N - 1, 0), n, 3 * n))  # [dtau/da | dtau/dv | dtau/dq] per stage
        offset = np.zeros((max(N - 1, 0), n))
        for k in range(1, N + 1):
            dq = plan[self.dq[k - 1].slice]
            qk = pin.integrate(model, q, dq)
            self._points_at(k, qk)
            if k < N:
                vk, ak = plan[self.vel[k - 1].slice], plan[self.a[k].slice]
                dq_, dv_, da_ = pin.computeRNEADerivatives(model, data, qk, vk, ak)
                Mk = da_.copy()  # da_ may be Pinocchio's own buffer: never written
                Mk[self._lower] = da_.T[self._lower]
                rows[k - 1, :, :n], rows[k - 1, :, n : 2 * n], rows[k - 1, :, 2 * n :] = (
                    Mk,
                    dv_,
                    dq_,
                )
                tau_bar = pin.rnea(model, data, qk, vk, ak)
                offset[k - 1] = tau_bar - Mk @ ak - dv_ @ vk - dq_ @ dq
        return M, h, bias, rows, offset

    def _points_at(self, k: int, q: np.ndarray) -> None:
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self.pts.update(self.data)
        self.P[k], self.J[k] = self.pts.positions, self.pts.jacobians
        if self.geometry is not None:
            v, t = self._now
            self.geometry.at(k, q, v, t + (self.tau[k - 1] if k else 0.0), self.data)
        if self.orientation is not None:
            self.R[k] = self.data.oMf[self._tool].rotation
            self.Jw[k] = pin.getFrameJacobian(self.model, self.data, self._tool, pin.LOCAL)[3:]

    def _pairs(self, v: np.ndarray, t: float, bias: np.ndarray):
        s = self.s
        return pair_terms(
            self.P[0, 1:],
            self.J[0, 1:],
            bias[1:],
            v,
            self.radii,
            self.setup.obstacles,
            t,
            activation=s.activation_distance,
            look_ahead=self.tau[-1] + s.braking_time,
        )

    def _gradients(self, pairs, kp) -> np.ndarray:
        """``grad_q H`` at every stage: now, then at knots 1 .. N-1, (N, nv)."""
        infl = self.s.influence_distance
        out = np.zeros((self.N, self.n))
        if pairs.d.size:
            out[0] = clearance_gradient(pairs.d, pairs.rows, infl)
            out[1:] = clearance_gradient(kp.d[: self.N - 1], kp.rows[: self.N - 1], infl)
        return out

    def clearance(self, q: np.ndarray, t: float) -> tuple[float, np.ndarray]:
        """The gradient-projection criterion at ``q`` and time ``t`` (s): ``(H, grad_q H)``."""
        P, J = self.pts.compute(q)
        H, grad = 0.0, np.zeros(self.n)
        for ob in self.setup.obstacles:
            d, g = ob.distance_field(P[None, 1:], np.array([float(t)]))
            h, dH = clearance_criterion(d[0] - self.radii, self.s.influence_distance)
            H += h
            grad += np.einsum("m,mj,mjn->n", dH, g[0], J[1:])
        return H, grad

    def _nullspace_jacobians(self) -> np.ndarray:
        """The task rows whose null space the gradient projection acts in, per stage."""
        rows = self.J[: self.N, 0][:, list(self.setup.task_axes)]
        if self.orientation is None:
            return rows
        return np.concatenate([rows, self.Jw[: self.N][:, self._turning]], axis=1)
