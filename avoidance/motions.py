"""Motions in time that can be written to a file: ramps, sinusoids, constant velocities.

A moving obstacle takes any function of time (``Wall(n, lambda t: ...)``). A function cannot be
written to a cell file (:mod:`controllers.scenarios.cells_file`) and read back, so the usual
motions are classes here, each a callable ``t -> value`` with its exact rate ``rate(t)``. The
value is a scalar (a wall's offset, m) or a 3-vector (a ball's centre, a solid's displacement,
m), as its ``start`` is. An obstacle given one of them takes its rate from it.

- :class:`Ramp`: from ``start`` to ``end`` between two times, at constant speed or along a
  smoothstep (zero speed at both ends); still before and after.
- :class:`ConstantVelocity`: still until ``t0``, then at ``velocity`` for ever.
- :class:`Sinusoid`: ``mean + amplitude sin(2 pi t / period + phase)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["ConstantVelocity", "Motion", "Ramp", "Sinusoid", "own_rate"]


def _value(name: str, value: Any, size: int | None) -> float | np.ndarray:
    """A scalar, or a read-only 3-vector, validated."""
    if size is None:
        return as_scalar(name, value)
    vector = as_vector(name, value, size)
    vector.setflags(write=False)
    return vector


def _size(name: str, value: Any) -> int | None:
    """None for a scalar ``value``, 3 for a 3-vector; anything else is invalid."""
    shape = np.shape(value)
    if shape == ():
        return None
    if shape == (3,):
        return 3
    raise InvalidParameter(name, value, "a scalar (m) or a 3-vector (m)")


class Motion(ABC):
    """A value in time with its exact rate: ``motion(t)`` and ``motion.rate(t)``."""

    @abstractmethod
    def __call__(self, t: float) -> float | np.ndarray:
        """The value at ``t`` (s): m, a scalar or (3,)."""

    @abstractmethod
    def rate(self, t: float) -> float | np.ndarray:
        """Its rate at ``t`` (m/s)."""

    @abstractmethod
    def arguments(self) -> dict[str, Any]:
        """The keyword arguments that rebuild it exactly (``type(m)(**m.arguments())``)."""

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        mine, theirs = self.arguments(), other.arguments()  # type: ignore[attr-defined]
        return all(np.array_equal(mine[k], theirs[k]) for k in mine)

    def __hash__(self) -> int:
        return hash(type(self).__name__)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={np.asarray(v).tolist()!r}" for k, v in self.arguments().items())
        return f"{type(self).__name__}({args})"


class Ramp(Motion):
    """From ``start`` to ``end`` between ``t0`` and ``t1`` (s); still before and after.

    Args:
        start: The value until ``t0`` (m, a scalar or (3,)).
        end: The value from ``t1`` on (m, the same shape).
        t0: When the move starts (s).
        t1: When it ends (s, > ``t0``).
        smooth: Along a smoothstep ``3u^2 - 2u^3`` (zero speed at both ends; peak speed 1.5
            times the mean); False: at constant speed.
    """

    def __init__(self, start: Any, end: Any, t0: float, t1: float, *, smooth: bool = False):
        size = _size("start", start)
        self.start = _value("start", start, size)
        self.end = _value("end", end, size)
        self.t0 = as_scalar("t0", t0)
        self.t1 = as_scalar("t1", t1)
        if not self.t1 > self.t0:
            raise InvalidParameter("t1", t1, f"a time after t0 = {self.t0:g} s")
        if not isinstance(smooth, bool):
            raise InvalidParameter("smooth", smooth, "True or False")
        self.smooth = smooth
        self._change = self.end - self.start

    def _progress(self, t: float) -> float:
        return min(max((t - self.t0) / (self.t1 - self.t0), 0.0), 1.0)

    def __call__(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.__call__`."""
        u = self._progress(t)
        s = u * u * (3.0 - 2.0 * u) if self.smooth else u
        return self.start + self._change * s

    def rate(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.rate`."""
        if not self.t0 < t < self.t1:
            return 0.0 * self._change
        u = self._progress(t)
        ds = 6.0 * u * (1.0 - u) if self.smooth else 1.0
        return self._change * (ds / (self.t1 - self.t0))

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Motion.arguments`."""
        return dict(start=self.start, end=self.end, t0=self.t0, t1=self.t1, smooth=self.smooth)


class ConstantVelocity(Motion):
    """``start`` until ``t0`` (s), then ``start + velocity (t - t0)``.

    Args:
        start: The value until ``t0`` (m, a scalar or (3,)).
        velocity: Its rate from ``t0`` on (m/s, the same shape).
        t0: When it starts moving (s).
    """

    def __init__(self, start: Any, velocity: Any, t0: float = 0.0):
        size = _size("start", start)
        self.start = _value("start", start, size)
        self.velocity = _value("velocity", velocity, size)
        self.t0 = as_scalar("t0", t0)

    def __call__(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.__call__`."""
        return self.start + self.velocity * max(t - self.t0, 0.0)

    def rate(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.rate`."""
        return self.velocity * (1.0 if t > self.t0 else 0.0)

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Motion.arguments`."""
        return dict(start=self.start, velocity=self.velocity, t0=self.t0)


class Sinusoid(Motion):
    """``mean + amplitude sin(2 pi t / period + phase)``.

    Args:
        mean: The value it swings about (m, a scalar or (3,)).
        amplitude: The swing (m, the same shape; per axis for a vector).
        period: Its period (s, > 0).
        phase: Its phase at ``t = 0`` (rad).
    """

    def __init__(self, mean: Any, amplitude: Any, period: float, phase: float = 0.0):
        size = _size("mean", mean)
        self.mean = _value("mean", mean, size)
        self.amplitude = _value("amplitude", amplitude, size)
        self.period = as_scalar("period", period, low=0.0, low_open=True)
        self.phase = as_scalar("phase", phase)
        self._omega = 2.0 * np.pi / self.period

    def __call__(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.__call__`."""
        return self.mean + self.amplitude * np.sin(self._omega * t + self.phase)

    def rate(self, t: float) -> float | np.ndarray:
        """See :meth:`Motion.rate`."""
        return self.amplitude * (self._omega * np.cos(self._omega * t + self.phase))

    def arguments(self) -> dict[str, Any]:
        """See :meth:`Motion.arguments`."""
        return dict(mean=self.mean, amplitude=self.amplitude, period=self.period, phase=self.phase)


def own_rate(motion: Any, rate: Any) -> Any:
    """``rate``, or ``motion``'s own exact rate when it is a :class:`Motion` and none is given."""
    return motion.rate if rate is None and isinstance(motion, Motion) else rate
