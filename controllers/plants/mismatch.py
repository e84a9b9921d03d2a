"""A plant that is not the controller's model: heavier, with a payload, friction, a late state.

:class:`Mismatch` says how the plant differs (every field 0 or 1 is the exact model);
:class:`MismatchedPlant` simulates it on a copy of the robot's Pinocchio model:

- every link's mass and rotational inertia about its centre of mass scaled by ``mass_scale``
  (the centres of mass stay where they are);
- a point mass ``payload`` (kg) at the tool frame, added to the inertia of the joint that
  carries it;
- joint friction added to the command: viscous ``-viscous v`` and Coulomb
  ``-coulomb tanh(v / coulomb_velocity)`` (smoothed over ``coulomb_velocity`` rad/s, so that
  the integrator stays smooth);
- the torque applied is the command plus Gaussian noise of ``torque_noise`` (N m, per joint,
  drawn every period and held);
- the controller reads the state ``delay`` periods late, with Gaussian noise of
  ``encoder_noise`` (rad) on q and ``velocity_noise`` (rad/s) on v.

The noise is seeded (``seed``): a run is reproducible, and ``reset`` starts the draws again.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from controllers.plants.base import PinocchioPlant
from robots.errors import InvalidParameter
from robots.inertia import heavier_model
from robots.robot import Robot
from robots.settings import check_settings, setting

__all__ = ["Mismatch", "MismatchedPlant", "scaled_model"]


@dataclass(frozen=True)
class Mismatch:
    """How a :class:`MismatchedPlant` differs from the controller's model.

    Attributes:
        mass_scale: Factor on every link's mass and rotational inertia (> 0; 1.2: 20 % heavier).
        payload: Point mass at the tool frame (kg).
        viscous: Viscous joint friction (N m s/rad).
        coulomb: Coulomb joint friction (N m).
        coulomb_velocity: Velocity over which the Coulomb term is smoothed (rad/s).
        delay: Measurement delay (control periods).
        torque_noise: Standard deviation of the torque noise (N m).
        encoder_noise: Standard deviation of the noise on the measured q (rad).
        velocity_noise: Standard deviation of the noise on the measured v (rad/s).
        seed: Seed of the noise.
    """

    mass_scale: float = setting(1.0, "positive")
    payload: float = setting(0.0, "nonnegative", "kg")
    viscous: float = setting(0.0, "nonnegative", "N m s/rad")
    coulomb: float = setting(0.0, "nonnegative", "N m")
    coulomb_velocity: float = setting(0.01, "positive", "rad/s")
    delay: int = setting(0, "count", "ticks", low=0)
    torque_noise: float = setting(0.0, "nonnegative", "N m")
    encoder_noise: float = setting(0.0, "nonnegative", "rad")
    velocity_noise: float = setting(0.0, "nonnegative", "rad/s")
    seed: int = setting(0, "count", low=0)

    def __post_init__(self) -> None:
        check_settings(self)

    @property
    def noisy(self) -> bool:
        """Whether any noise is drawn."""
        return bool(self.torque_noise or self.encoder_noise or self.velocity_noise)


def scaled_model(robot: Robot, mass_scale: float, payload: float) -> pin.Model:
    """A copy of ``robot.model`` with every link's inertia scaled and a payload at the tool.

    Args:
        robot: The arm.
        mass_scale: Factor on each link's mass and rotational inertia (> 0).
        payload: Point mass at ``robot``'s tool frame (kg, >= 0).
    """
    model = heavier_model(robot.model, mass_scale)
    if payload > 0.0:
        frame = model.frames[robot.ee_frame_id]
        point = pin.Inertia(payload, frame.placement.translation.copy(), np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + point
    return model


class MismatchedPlant(PinocchioPlant):
    """The arm with the differences of a :class:`Mismatch`, simulated by Pinocchio's ABA.

    Args:
        robot: The controller's arm; the plant integrates a changed copy of its model.
        mismatch: How the plant differs (default: :class:`Mismatch` ``()``, the exact model).
        integrator: ``"rk4"`` or ``"euler"``.
        substeps: Integration steps per control period.

    Attributes:
        name: ``"mismatch"``.
        mismatch: The :class:`Mismatch`.
    """

    name = "mismatch"

    def __init__(
        self,
        robot: Robot,
        mismatch: Mismatch | None = None,
        *,
        integrator: str = "rk4",
        substeps: int = 1,
    ) -> None:
        mismatch = Mismatch() if mismatch is None else mismatch
        if not isinstance(mismatch, Mismatch):
            raise InvalidParameter("mismatch", mismatch, "a controllers.plants.Mismatch")
        self.mismatch = mismatch
        model = scaled_model(robot, mismatch.mass_scale, mismatch.payload)
        super().__init__(robot, integrator=integrator, substeps=substeps, model=model)
        self._friction = bool(mismatch.viscous or mismatch.coulomb)
        self.reset(self.q, self.v)

    def __repr__(self) -> str:
        return f"MismatchedPlant({self.robot.name!r}, {self.mismatch})"

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start from ``(q, v)``, the arm at that state for the whole delay; the noise again."""
        super().reset(q, v)
        self._rng = np.random.default_rng(self.mismatch.seed)
        self._seen: deque = deque([(self.q.copy(), self.v.copy())], maxlen=self.mismatch.delay + 1)
        self._push()

    def joint_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """The friction torque (N m): ``-viscous v - coulomb tanh(v / coulomb_velocity)``."""
        if not self._friction:
            return None
        m = self.mismatch
        return -m.viscous * v - m.coulomb * np.tanh(v / m.coulomb_velocity)

    def step(self, tau: np.ndarray, dt: float) -> None:
        """Integrate ``dt`` (s) with ``tau`` plus the torque noise held, then measure."""
        if self.mismatch.torque_noise:
            tau = tau + self._rng.normal(0.0, self.mismatch.torque_noise, self.robot.nv)
        super().step(tau, dt)
        self._push()

    def _push(self) -> None:
        m, q, v = self.mismatch, self.q.copy(), self.v.copy()
        if m.encoder_noise:
            q = pin.integrate(self.model, q, self._rng.normal(0.0, m.encoder_noise, self.robot.nv))
        if m.velocity_noise:
            v = v + self._rng.normal(0.0, m.velocity_noise, self.robot.nv)
        self._seen.append((q, v))

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """The state ``delay`` periods ago, with the encoder and velocity noise."""
        q, v = self._seen[0]
        return q.copy(), v.copy()

    def describe(self) -> dict[str, Any]:
        """The plant's name, integrator and every :class:`Mismatch` field."""
        return {**super().describe(), **asdict(self.mismatch)}
