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

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.qp.pieces import Cost
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block
from avoidance.terms.tasks import TaskTargets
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
    _fixed: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if not callable(self.target):  # a function of time is checked where it is called
            object.__setattr__(self, "_fixed", _rotation("target", self.target))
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
        if self._fixed is not None:
            return self._fixed
        return _rotation(f"target(t={t:g})", self.target(float(t)))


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

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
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


def with_orientation(
    task: TaskTargets,
    orientation: Orientation,
    rotations: np.ndarray,
    jacobians: np.ndarray,
    drift: np.ndarray,
    v: np.ndarray,
    times: np.ndarray,
    plan: np.ndarray,
) -> TaskTargets:
    """``task`` with three rows more: the tool orientation now and at the look-ahead's knots.

    The rows are the tool frame's angular ones (its axes: ``pinocchio.LOCAL``), weighted
    ``(scale w_i)^2`` against the position's metres. Now: ``J_w a = alpha* - drift`` with the
    PD law ``alpha* = kp e - kv omega``; at knot ``k``, linearised about the plan
    (``e(delta) = e_k - J_w,k (delta - delta_k)`` for a small error): ``J_w,k delta = e_k +
    J_w,k delta_k``, and the angular velocity there 0.

    Args:
        task: The position task's targets (:func:`~avoidance.terms.tasks.cartesian_targets`).
        orientation: What is held.
        rotations: The tool frame's rotation now and at the knots, (N+1, 3, 3).
        jacobians: Its angular Jacobians there (1/s per rad/s, tool axes), (N+1, 3, nv).
        drift: Its angular acceleration now at zero joint acceleration (rad/s^2), (3,).
        v: The joint velocity now (rad/s), (nv,).
        times: Now and the knots' times (s), (N+1,).
        plan: The plan's displacements at the knots (rad), (N, nv).
    """
    o = orientation
    errors = np.array(
        [orientation_error(R, o.at(t)) for R, t in zip(rotations, times, strict=True)]
    )
    alpha = o.kp * errors[0] - o.kv * (jacobians[0] @ v)
    knot_jacobians = jacobians[1:]
    knot_targets = errors[1:] + np.einsum("kij,kj->ki", knot_jacobians, plan)
    return TaskTargets(
        np.vstack([task.jacobian, jacobians[0]]),
        np.concatenate([task.weights, (o.weights * o.scale) ** 2]),
        np.concatenate([task.acceleration, alpha - drift]),
        np.concatenate([task.knot_jacobians, knot_jacobians], axis=1),
        np.concatenate([task.knot_positions, knot_targets], axis=1),
        np.concatenate([task.knot_velocities, np.zeros_like(knot_targets)], axis=1),
        task.error,
        task.reference,
    )
