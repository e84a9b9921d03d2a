r"""Computed-torque control (SPEC 5.1): the thesis's joint-space tracking law.

.. math:: \tau = M(q)\,(\ddot q_d + K_v \dot e + K_p e) + C(q, \dot q)\dot q + G(q),
          \qquad e = q_d - q

computed by one Pinocchio RNEA call, ``rnea(q, v, a_d + Kv e_dot + Kp e)``. With a perfect model
the error obeys ``e_ddot + Kv e_dot + Kp e = 0``: natural frequency ``sqrt(Kp)`` and damping ratio
``Kv / (2 sqrt(Kp))``; the default ``Kv = 2 sqrt(Kp)`` is critically damped, as every gain pair of
the thesis.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.trajectory import JointTrajectory
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["ComputedTorque", "TrajectoryTracker", "gains"]


def gains(name: str, value: Any, n: int) -> np.ndarray:
    """A gain as a vector of ``n`` positive finite floats (a scalar applies to every joint)."""
    array = np.asarray(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    valid = f"a positive finite scalar or a vector of {n} positive finite values"
    if array is None or array.ndim > 1 or (array.ndim == 1 and array.shape[0] != n):
        raise InvalidParameter(name, value, valid)
    vec = np.broadcast_to(array, (n,)).astype(float)
    if not np.all(np.isfinite(vec)) or np.any(vec <= 0.0):
        raise InvalidParameter(name, value, valid)
    return vec.copy()


class ComputedTorque:
    """Joint-space computed-torque tracking.

    Args:
        robot: The arm (its Pinocchio model is the controller's model).
        kp: Position gain (1/s^2), scalar or shape (nv,).
        kv: Velocity gain (1/s), scalar or shape (nv,); default ``2 sqrt(kp)``.

    Attributes:
        kp, kv: The gains, shape (nv,).
        diagnostics: The last tick's ``{"error_norm": |e| (rad), "commanded_acceleration": a}``.
    """

    def __init__(self, robot: Robot, *, kp: Any, kv: Any = None) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # the controller's own, not the robot's
        n = robot.nv
        self.kp = gains("kp", kp, n)
        self.kv = 2.0 * np.sqrt(self.kp) if kv is None else gains("kv", kv, n)
        self._a = np.zeros(n)
        self._e = np.zeros(n)
        self.diagnostics: dict[str, Any] = {}

    def __repr__(self) -> str:
        return f"ComputedTorque({self.robot.name!r}, kp={self.kp.tolist()}, kv={self.kv.tolist()})"

    @property
    def damping_ratio(self) -> np.ndarray:
        """``Kv / (2 sqrt(Kp))`` per joint (1 = critical damping)."""
        return self.kv / (2.0 * np.sqrt(self.kp))

    def torque(
        self, q: Any, v: Any, q_ref: Any, v_ref: Any, a_ref: Any, *, check: bool = True
    ) -> np.ndarray:
        """Joint torques (N m), shape (nv,), tracking ``(q_ref, v_ref, a_ref)``.

        Args:
            q: Measured configuration (rad), shape (nq,).
            v: Measured joint velocity (rad/s), shape (nv,).
            q_ref: Desired configuration (rad), shape (nq,).
            v_ref: Desired joint velocity (rad/s), shape (nv,).
            a_ref: Desired joint acceleration, the feed-forward (rad/s^2), shape (nv,).
            check: Validate the inputs (shapes, NaN); a loop that produces its own arrays may
                pass False.
        """
        if check:
            r = self.robot
            q, v = r.check_configuration(q), r.check_velocity(v)
            q_ref = r.check_configuration(q_ref, "q_ref")
            v_ref, a_ref = r.check_velocity(v_ref, "v_ref"), r.check_velocity(a_ref, "a_ref")
        e = pin.difference(self.model, q, q_ref)  # q_ref - q on the configuration manifold
        a = self._a
        np.subtract(v_ref, v, out=self._e)
        np.multiply(self.kv, self._e, out=a)
        a += self.kp * e
        a += a_ref
        tau = pin.rnea(self.model, self.data, q, v, a).copy()
        self.diagnostics = {
            "error_norm": float(np.linalg.norm(e)),
            "commanded_acceleration": a.copy(),
        }
        return tau


class TrajectoryTracker:
    """A simulation policy: computed torque tracking a planned joint trajectory.

    Args:
        controller: The computed-torque law.
        trajectory: The joint reference (e.g. ``avoidance.plan(...).trajectory``).

    Calling it as ``tracker(t, q, v)`` returns the torque (N m) for time ``t`` (s).
    """

    def __init__(self, controller: ComputedTorque, trajectory: JointTrajectory) -> None:
        self.controller = controller
        self.trajectory = trajectory
        self.diagnostics: dict[str, Any] = {}

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (N m), shape (nv,), at time ``t`` (s) for the measured state ``(q, v)``."""
        q_ref, v_ref, a_ref = self.trajectory.sample(t)
        tau = self.controller.torque(q, v, q_ref, v_ref, a_ref, check=False)
        self.diagnostics = {"joint_error": self.controller.diagnostics["error_norm"]}
        return tau
