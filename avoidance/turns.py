"""Rotations in time: a solid obstacle that turns about its centre, with its exact rates.

A solid (:class:`~avoidance.convex_solid.ConvexSolid`) may turn as well as translate: ``turn(t)``
is a rotation matrix (3, 3, world axes) applied about the solid's centre at ``t``, after its own
``rotation``; its world axes at ``t`` are ``turn(t) @ rotation``. The usual turns are classes
here, about a fixed axis through the centre, each with its exact angular velocity and
acceleration, and each can be written to a cell file:

- :class:`Spin`: still until ``t0``, then at a constant angular speed for ever;
- :class:`Swing`: an angle ``amplitude sin(2 pi t / period + phase)`` (a swinging door, a
  person's forearm).

Any other callable ``t -> (3, 3)`` is taken too, its angular velocity ``turn_rate(t)`` (rad/s,
(3,), world axes) or central differences of it (:class:`Rotation`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.motions import Motion
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["FixedAxisTurn", "Rotation", "Spin", "Swing"]

#: Time step (s) of the central differences of a turn given as a plain function.
TURN_STEP = 1e-4


def _unit_axis(value: Any) -> np.ndarray:
    u = as_vector("axis", value, 3)
    norm = float(np.linalg.norm(u))
    if norm < 1e-12:
        raise InvalidParameter("axis", value, "a non-zero 3-vector (its direction is the axis)")
    u = u / norm
    u.setflags(write=False)
    return u


class FixedAxisTurn(Motion):
    """A turn about a fixed unit ``axis`` (world axes) by an angle ``theta(t)`` (rad).

    ``turn(t)`` is the rotation matrix (3, 3), ``rate(t)`` the angular velocity
    ``theta_dot(t) axis`` (rad/s, (3,)) and ``acceleration(t)`` ``theta_ddot(t) axis``
    (rad/s^2, (3,)), all exact.
    """

    axis: np.ndarray

    def angle(self, t: float) -> float:
        """The angle (rad) at ``t`` (s)."""
        raise NotImplementedError

    def angle_rates(self, t: float) -> tuple[float, float]:
        """The angle's first and second rates (rad/s, rad/s^2) at ``t`` (s)."""
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        """The rotation (3, 3) at ``t`` (s)."""
        return pin.exp3(self.angle(t) * self.axis)

    def rate(self, t: float) -> np.ndarray:
        """The angular velocity (rad/s, (3,), world axes) at ``t`` (s)."""
        return self.angle_rates(t)[0] * self.axis

    def acceleration(self, t: float) -> np.ndarray:
        """The angular acceleration (rad/s^2, (3,), world axes) at ``t`` (s)."""
        return self.angle_rates(t)[1] * self.axis


class Spin(FixedAxisTurn):
    """Still until ``t0`` (s), then about ``axis`` at ``speed`` (rad/s, right-handed) for ever.

    Args:
        axis: The axis's direction (world axes), (3,); normalised.
        speed: The angular speed (rad/s), either sign.
        t0: When it starts turning (s).
    """

    def __init__(self, axis: Any, speed: float, t0: float = 0.0):
        self.axis = _unit_axis(axis)
        self.speed = as_scalar("speed", speed)
        self.t0 = as_scalar("t0", t0)

    def angle(self, t: float) -> float:
        """See :meth:`FixedAxisTurn.angle`."""
        return self.speed * max(t - self.t0, 0.0)

    def angle_rates(self, t: float) -> tuple[float, float]:
        """See :meth:`FixedAxisTurn.angle_rates`."""
        return (self.speed if t > self.t0 else 0.0), 0.0

    def arguments(self) -> dict[str, Any]:
        """See :meth:`~avoidance.motions.Motion.arguments`."""
        return dict(axis=self.axis, speed=self.speed, t0=self.t0)


class Swing(FixedAxisTurn):
    """About ``axis`` by ``amplitude sin(2 pi t / period + phase)`` (rad).

    Args:
        axis: The axis's direction (world axes), (3,); normalised.
        amplitude: The swing's amplitude (rad).
        period: Its period (s, > 0).
        phase: Its phase at ``t = 0`` (rad).
    """

    def __init__(self, axis: Any, amplitude: float, period: float, phase: float = 0.0):
        self.axis = _unit_axis(axis)
        self.amplitude = as_scalar("amplitude", amplitude)
        self.period = as_scalar("period", period, low=0.0, low_open=True)
        self.phase = as_scalar("phase", phase)
        self._omega = 2.0 * np.pi / self.period

    def angle(self, t: float) -> float:
        """See :meth:`FixedAxisTurn.angle`."""
        return self.amplitude * np.sin(self._omega * t + self.phase)

    def angle_rates(self, t: float) -> tuple[float, float]:
        """See :meth:`FixedAxisTurn.angle_rates`."""
        w, x = self._omega, self._omega * t + self.phase
        return self.amplitude * w * np.cos(x), -self.amplitude * w * w * np.sin(x)

    def arguments(self) -> dict[str, Any]:
        """See :meth:`~avoidance.motions.Motion.arguments`."""
        return dict(axis=self.axis, amplitude=self.amplitude, period=self.period, phase=self.phase)


def _checked_rotation(name: str, value: Any, t: float) -> np.ndarray:
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise InvalidParameter(f"{name}(t={t:g})", value, "a finite (3, 3) rotation matrix")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0.0:
        raise InvalidParameter(f"{name}(t={t:g})", value, "an orthonormal matrix, determinant +1")
    return R


class Rotation:
    """A rotation in time, ``t -> (3, 3)``, with its angular velocity and acceleration.

    Args:
        name: The argument's name, for errors.
        turn: ``t -> R`` (3, 3), a :class:`FixedAxisTurn` (exact rates) or any callable.
        rate: ``t -> omega`` (rad/s, (3,), world axes); None: the turn's own (a
            :class:`FixedAxisTurn`) or central differences of ``turn`` (step
            :data:`TURN_STEP`), as is the acceleration (of ``rate`` when it is given).
    """

    def __init__(
        self, name: str, turn: Callable[[float], Any], rate: Callable[[float], Any] | None
    ) -> None:
        if not callable(turn):
            raise InvalidParameter(name, turn, "a callable t -> (3, 3) rotation, e.g. a Spin")
        if rate is not None and not callable(rate):
            raise InvalidParameter(f"{name}_rate", rate, "None or a callable t -> (3,) (rad/s)")
        self.name, self._turn, self._rate = name, turn, rate
        self._exact = isinstance(turn, FixedAxisTurn) and rate is None

    def at(self, t: float) -> np.ndarray:
        """The rotation (3, 3) at ``t`` (s)."""
        return _checked_rotation(self.name, self._turn(float(t)), t)

    def rate(self, t: float) -> np.ndarray:
        """The angular velocity (rad/s, (3,), world axes) at ``t`` (s)."""
        if self._exact:
            return self._turn.rate(t)  # type: ignore[attr-defined]
        if self._rate is not None:
            return as_vector(f"{self.name}_rate(t={t:g})", self._rate(float(t)), 3)
        h = TURN_STEP
        return pin.log3(self.at(t + h) @ self.at(t - h).T) / (2.0 * h)

    def acceleration(self, t: float) -> np.ndarray:
        """The angular acceleration (rad/s^2, (3,), world axes) at ``t`` (s)."""
        if self._exact:
            return self._turn.acceleration(t)  # type: ignore[attr-defined]
        h = TURN_STEP
        return (self.rate(t + h) - self.rate(t - h)) / (2.0 * h)
