r"""The tool's orientation as a task: a target rotation held while the position task runs.

:class:`Orientation` says what is held: a target rotation of the tool frame (constant, or a
function of time), per-axis weights in the tool's own axes (0 frees a rotation about that axis:
``(1, 1, 0)`` keeps a gripper pointing down and lets it turn about its own axis), a PD law and
the cost's scale against the position task. The error is on SO(3),
``e = log3(R^T R_ref)`` (rad, in the tool's axes), and the task asks the tool's angular
acceleration for ``alpha* = kp e - kv omega`` (``omega`` the tool's angular velocity in its
axes): :class:`OrientationTask` is the cost

.. math:: w\,|W (J_\omega a + \dot J_\omega v - \alpha^*)|^2,\qquad w = \text{scale}^2 / 2,

with ``J_omega`` the tool frame's angular Jacobian in its own axes (Pinocchio's LOCAL) and
``J_omega_dot v`` its angular acceleration at zero joint acceleration. ``scale`` (m) is the
length a radian counts for against the position task's metres (0.1: a radian off weighs as
10 cm off). The relaxed fallback keeps it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.qp.pieces import Cost
from avoidance.qp.variables import Block
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["Orientation", "OrientationTask", "orientation_error"]


def _rotation(name: str, value: Any) -> np.ndarray:
    R = np.asarray(value.rotation if isinstance(value, pin.SE3) else value, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise InvalidParameter(name, value, "a (3, 3) rotation matrix or a pinocchio.SE3")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0.0:
        raise InvalidParameter(name, value, "an orthonormal matrix with determinant +1")
    return R


@dataclass(frozen=True)
class Orientation:
    """A target orientation of the tool frame.

    Args:
        target: The tool frame's target rotation in world axes, (3, 3) or a ``pinocchio.SE3``
            (its rotation), or a function ``t -> rotation``.
        weights: Per axis of the tool frame (dimensionless, >= 0, not all 0), (3,).
        kp: The PD law's stiffness (1/s^2, > 0).
        kv: Its damping (1/s); default ``2 sqrt(kp)``.
        scale: The length a radian counts for against the position task (m, > 0).

    Example:
        A gripper pointing down (its z axis along world -z), free to turn about it:
        ``Orientation(np.diag([1.0, -1.0, -1.0]), weights=(1, 1, 0))``.
    """

    target: Any
    weights: Any = (1.0, 1.0, 1.0)
    kp: float = 100.0
    kv: float | None = None
    scale: float = 0.1
    _at: Callable[[float], np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if callable(self.target):
            fn = self.target

            def at(t: float) -> np.ndarray:
                return _rotation(f"target(t={t:g})", fn(float(t)))
        else:
            fixed = _rotation("target", self.target)

            def at(t: float) -> np.ndarray:
                return fixed

        object.__setattr__(self, "_at", at)
        w = as_vector("weights", self.weights, 3)
        if np.any(w < 0.0) or not np.any(w > 0.0):
            raise InvalidParameter("weights", self.weights, "three weights >= 0, not all 0")
        object.__setattr__(self, "weights", w)
        kp = as_scalar("kp", self.kp, low=0.0, low_open=True)
        object.__setattr__(self, "kp", kp)
        kv = 2.0 * np.sqrt(kp) if self.kv is None else as_scalar("kv", self.kv, low=0.0)
        object.__setattr__(self, "kv", float(kv))
        object.__setattr__(self, "scale", as_scalar("scale", self.scale, low=0.0, low_open=True))

    def at(self, t: float) -> np.ndarray:
        """The target rotation (3, 3) at time ``t`` (s)."""
        return self._at(t)


def orientation_error(R: np.ndarray, R_ref: np.ndarray) -> np.ndarray:
    """``log3(R^T R_ref)``: the rotation (rad, (3,), in ``R``'s axes) from ``R`` to ``R_ref``."""
    return np.asarray(pin.log3(np.asarray(R).T @ np.asarray(R_ref)))


class OrientationTask(Cost):
    """The tool orientation cost on the applied acceleration (the module docstring).

    Args:
        block: The applied acceleration's block.
        model: The robot's Pinocchio model (its own data is made here).
        frame: The tool frame's id.
        orientation: What is held.

    Attributes:
        error: The last fill's weighted orientation error ``|W e|`` (rad).
    """

    name = "orientation"
    relaxed = True

    def __init__(self, block: Block, model: Any, frame: int, orientation: Orientation) -> None:
        self.block, self.model, self.frame = block, model, int(frame)
        self.data = model.createData()
        self.o = orientation
        self.w2 = orientation.weights**2
        self.weight = 0.5 * orientation.scale**2
        self.error = 0.0

    def blocks(self) -> list[tuple[Block, Block]]:
        """The applied acceleration's block."""
        return [(self.block, self.block)]

    def fill(self, state: Any, H: np.ndarray, q: np.ndarray) -> None:
        """Its Hessian ``2 w J^T W^2 J`` and linear term ``2 w J^T W^2 (drift - alpha*)``."""
        model, data, fid = self.model, self.data, self.frame
        zero = np.zeros(model.nv)
        pin.forwardKinematics(model, data, state.q, state.v, zero)
        pin.updateFramePlacement(model, data, fid)
        pin.computeJointJacobians(model, data, state.q)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[3:]
        drift = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).angular
        omega = J @ state.v
        e = orientation_error(data.oMf[fid].rotation, self.o.at(state.t))
        self.error = float(np.sqrt(self.w2 @ (e * e)))
        alpha = self.o.kp * e - self.o.kv * omega
        b = self.block.slice
        H[b, b] += 2.0 * self.weight * J.T @ (self.w2[:, None] * J)
        q[b] += 2.0 * self.weight * J.T @ (self.w2 * (drift - alpha))
