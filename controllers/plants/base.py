"""The plant a simulation drives: what ``simulate`` steps and what the controller measures.

A :class:`Plant` holds the arm's true state. Every control period the simulation reads
:meth:`~Plant.measure` (what the controller sees: the true state, or a delayed and noisy one),
asks the controller for a torque, and calls :meth:`~Plant.step` with it, held constant over the
period (zero-order hold). The recording keeps the true state (:meth:`~Plant.state`).

:class:`PinocchioPlant` is armguard's own: the controller's model, Pinocchio's ABA, one of two
stated integrators:

- ``"rk4"``: classical fourth-order Runge-Kutta on (q, v), configurations stepped with
  ``pinocchio.integrate``;
- ``"euler"``: semi-implicit (symplectic) Euler, ``v += h a``, then ``q = q (+) h v``;

``substeps`` integration steps per control period. A subclass changes the model it integrates
or adds a joint torque (:meth:`PinocchioPlant.joint_torque`, e.g. friction):
:class:`~controllers.plants.MismatchedPlant` does both.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["INTEGRATORS", "PinocchioPlant", "Plant", "check_substeps"]

INTEGRATORS = ("rk4", "euler")


def check_substeps(substeps: Any) -> int:
    """``substeps`` if it is an integer >= 1 (integration steps per control period).

    Raises:
        InvalidParameter: it is not.
    """
    if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
        raise InvalidParameter("substeps", substeps, "an integer >= 1")
    return substeps


@runtime_checkable
class Plant(Protocol):
    """What :func:`~controllers.simulate` needs of a plant.

    Attributes:
        name: A short name for results and tables (``"exact"``, ``"mismatch"``, ``"mujoco"``).
    """

    name: str

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from configuration ``q`` (rad, (nq,)) and velocity ``v`` (rad/s, (nv,))."""

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Advance ``dt`` (s) with the joint torque ``tau`` (N m, (nv,)) held."""

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The true ``(q, v)`` now (copies)."""

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """The ``(q, v)`` the controller reads now (copies)."""

    def describe(self) -> dict[str, Any]:
        """What this plant is, JSON-serialisable (recorded in a result's metadata)."""


class PinocchioPlant:
    """The arm simulated on a Pinocchio model by ABA: by default the controller's own.

    Args:
        robot: The arm (its model, unless ``model`` is given).
        integrator: ``"rk4"`` or ``"euler"`` (semi-implicit).
        substeps: Integration steps per control period (>= 1).
        model: The model to integrate (default ``robot.model``), same joints as the robot's.

    Attributes:
        name: ``"exact"`` (the controller's own model).
        model: The model integrated.
    """

    name = "exact"

    def __init__(
        self,
        robot: Robot,
        *,
        integrator: str = "rk4",
        substeps: int = 1,
        model: pin.Model | None = None,
    ) -> None:
        if integrator not in INTEGRATORS:
            raise InvalidParameter("integrator", integrator, "'rk4' or 'euler'")
        self.robot, self.integrator = robot, integrator
        self.substeps = check_substeps(substeps)
        self.model = robot.model if model is None else model
        self.data = self.model.createData()
        self._step = _rk4 if integrator == "rk4" else _euler
        self.q, self.v = robot.q0.copy(), np.zeros(robot.nv)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.robot.name!r}, integrator={self.integrator!r})"

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from ``(q, v)`` (rad, rad/s)."""
        self.q, self.v = np.array(q, dtype=float), np.array(v, dtype=float)

    def joint_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """A joint torque the plant adds to the command (N m, (nv,)), or None (this one)."""
        return None

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Integrate ``dt`` (s) in ``substeps`` steps with ``tau`` (N m) held."""
        h = dt / self.substeps
        for _ in range(self.substeps):
            self.q, self.v = self._step(self._acceleration, self.model, self.q, self.v, tau, h)

    def _acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        extra = self.joint_torque(q, v)
        applied = tau if extra is None else tau + extra
        return pin.aba(self.model, self.data, q, v, applied).copy()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The true ``(q, v)``."""
        return self.q.copy(), self.v.copy()

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What the controller reads: the true state."""
        return self.q.copy(), self.v.copy()

    def describe(self) -> dict[str, Any]:
        """``{"plant": name, "integrator": ..., "substeps": ...}``."""
        return {"plant": self.name, "integrator": self.integrator, "substeps": self.substeps}


def _euler(acc, model, q, v, tau, h):
    v = v + h * acc(q, v, tau)
    return pin.integrate(model, q, v * h), v


def _rk4(acc, model, q, v, tau, h):
    k1v = v
    k1a = acc(q, v, tau)
    q2 = pin.integrate(model, q, 0.5 * h * k1v)
    k2v = v + 0.5 * h * k1a
    k2a = acc(q2, k2v, tau)
    q3 = pin.integrate(model, q, 0.5 * h * k2v)
    k3v = v + 0.5 * h * k2a
    k3a = acc(q3, k3v, tau)
    q4 = pin.integrate(model, q, h * k3v)
    k4v = v + h * k3a
    k4a = acc(q4, k4v, tau)
    dq = (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    dv = (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    return pin.integrate(model, q, dq), v + dv
