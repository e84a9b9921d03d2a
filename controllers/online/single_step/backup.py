"""The command of a kept stop: how the safety gate's backup is carried out.

:class:`BackupLaw` tracks the stop the gate kept by computed torque: the stop's velocity change
over the period, with the model's mass matrix and bias at the period's middle (the mean the
held torque must give), and a PD law (``stop_kp``, ``stop_kv``) toward the stop's state now.
When the backup is the plain brake, it is the brake's torque.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance.stops import StopCheck
from avoidance.stops.brake import plain_brake_torque
from avoidance.stops.scaling import profile_at
from controllers.online.settings import SingleStepSettings

__all__ = ["BackupLaw"]


class BackupLaw:
    """The backup's own command (the module docstring).

    Args:
        model: The model.
        data: Its data, for the law's own Pinocchio calls.
        dt: The control period (s).
        limit: The torque limits (N m), (nv,).
        s: The settings (``stop_kp``, ``stop_kv``, ``plain_brake_gain``).
    """

    def __init__(
        self, model: pin.Model, data: pin.Data, dt: float, limit: np.ndarray, s: SingleStepSettings
    ) -> None:
        self.model, self.data, self.dt, self.limit, self.s = model, data, dt, limit, s
        self.kp, self.kv = s.stop_kp, s.stop_kv
        self._flat = model.nq == model.nv

    def _midway(self, q, v, a, M, h):
        """``M`` and ``h`` at the middle of the period ``a`` is held over (the plant's mean).

        The torque is held while the state moves: taken at the period's middle, the model's
        mass matrix and bias give the acceleration asked on average over it, not only at its
        start. The observer's estimate stays in ``h``.
        """
        half = 0.5 * self.dt
        q_mid = (
            q + half * (v + 0.5 * half * a)
            if self._flat
            else pin.integrate(self.model, q, half * (v + 0.5 * half * a))
        )
        v_mid = v + half * a
        d = self.data
        h_model = pin.nonLinearEffects(self.model, d, q, v)
        M_mid = pin.crba(self.model, d, q_mid)
        M_mid = np.triu(M_mid) + np.triu(M_mid, 1).T
        h_mid = pin.nonLinearEffects(self.model, d, q_mid, v_mid) + (h - h_model)
        return M_mid, h_mid

    def _reference(self, b: StopCheck, e: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stop ``b``'s configuration, velocity and acceleration ``e`` s after its start."""
        s, sd, sdd = profile_at(b.beta, e) if b.beta > 0.0 else (0.0, 0.0, 0.0)
        q_r, qd, qdd = b.path.state(self.model, s)  # at rest: the configuration held
        return q_r, qd * sd, qd * sdd + qdd * sd * sd

    def command(self, b: StopCheck, q, v, t: float, M, h) -> tuple[np.ndarray, np.ndarray]:
        """The torque now of the backup ``b`` and its acceleration (N m, rad/s^2).

        ``M`` symmetric; ``h`` the bias the tick used (the observer's estimate taken off).
        """
        if b.kind == "brake":
            tau = plain_brake_torque(M, h, v, self.s.plain_brake_gain, self.limit)
            return tau, np.linalg.solve(M, tau - h)
        e, dt = t - b.start, self.dt
        q_r, v_r, _ = self._reference(b, e)
        _, v_next, _ = self._reference(b, e + dt)
        a = (v_next - v_r) / dt + self.kp * pin.difference(self.model, q, q_r) + self.kv * (v_r - v)
        M, h = self._midway(q, v, a, M, h)
        tau = np.clip(M @ a + h, -self.limit, self.limit)
        return tau, np.linalg.solve(M, tau - h)
