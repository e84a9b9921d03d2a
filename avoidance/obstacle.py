"""What every obstacle is: a signed distance to points, its rates, and its motion in time.

:class:`Obstacle` is the interface the rows, the stops and the planner read (distances,
gradients and their time derivatives along a point motion, many points at many times, the
obstacle standing still at a time). :class:`Translation` is a position in time with its rate
and acceleration, from the functions a moving obstacle is given, or from central differences
with the step :data:`FD_STEP` where no rate is given. The obstacles themselves are in
:mod:`avoidance.geometry` (walls, spheres) and :mod:`avoidance.shapes` (the convex solids).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["FD_STEP", "DistanceTerms", "Obstacle", "Translation", "time_function"]

#: Time step (s) of the central differences that give a moving obstacle's rate and acceleration
#: when no rate function is given.
FD_STEP = 1e-4

#: ``(d, g, d_dot, d_ddot)``: a point's distance (m), gradient (3,) and its rates (m/s, m/s^2).
DistanceTerms = tuple[float, np.ndarray, float, float]


def time_function(name: str, value: Any, size: int | None) -> Callable[[float], Any]:
    """Wrap a callable ``t -> value`` so that it validates what it returns."""
    if not callable(value):
        raise InvalidParameter(name, value, "a callable t -> value")

    def checked(t: float) -> Any:
        out = value(float(t))
        if size is None:
            return as_scalar(f"{name}(t={t:g})", out)
        return as_vector(f"{name}(t={t:g})", out, size)

    return checked


class Obstacle(ABC):
    """An obstacle with a signed distance to points, possibly moving in time."""

    name: str

    @property
    @abstractmethod
    def moving(self) -> bool:
        """Whether the obstacle moves."""

    @abstractmethod
    def distance(self, p: Any, radius: float = 0.0, t: float = 0.0) -> np.ndarray | float:
        """Signed distance (m) of point(s) ``p`` (shape (3,) or (N, 3)) at time ``t`` (s)."""

    @property
    def curvature_radius(self) -> float:
        """The smallest radius of curvature of its surface (m).

        0 where it has an edge or a corner (the default, which is always safe), ``inf`` for a
        plane. The global planner samples a motion and needs it: between two samples a point passes
        a rounded obstacle closer than at either sample, by the chord's sag.
        """
        return 0.0

    def still_at(self, t: float) -> Obstacle:
        """The obstacle as it is at time ``t`` (s), standing still (itself if it does not move).

        What off-line planning sees: the obstacles as they are known when it plans.

        Raises:
            InvalidParameter: a moving obstacle of a kind that cannot be stopped (a subclass
                of one's own that does not override this).
        """
        if not self.moving:
            return self
        raise InvalidParameter(
            "obstacles", self, "an obstacle that stands still, or one that defines still_at(t)"
        )

    @abstractmethod
    def distance_field(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances and gradients of many points at many times, for the control tick.

        Args:
            p: Point positions (m), shape (K, m, 3): ``m`` points at each of ``K`` times.
            t: The times (s), shape (K,).

        Returns:
            ``(d, g)``: signed distances of the points' centres (m, radii not subtracted),
            shape (K, m), and their gradients (unit vectors), shape (K, m, 3).
        """

    @abstractmethod
    def distance_terms(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: float = 0.0
    ) -> DistanceTerms:
        """Distance, gradient and rates along a point motion.

        Args:
            p: Point position (m), shape (3,).
            p_dot: Point velocity (m/s), shape (3,).
            p_ddot: Point acceleration (m/s^2), shape (3,).
            t: Time (s).
            radius: Point radius (m).

        Returns:
            ``(d, g, d_dot, d_ddot)``: signed distance (m), its gradient with respect to ``p``
            (unit vector, shape (3,)), and its first and second time derivatives (m/s, m/s^2)
            with the obstacle's motion included. ``d_ddot`` is affine in ``p_ddot`` with
            slope ``g``.
        """

    def distance_terms_many(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`distance_terms` of ``m`` points at once (the single-step tick's batch).

        Args:
            p: Positions (m), shape (m, 3).
            p_dot: Velocities (m/s), shape (m, 3).
            p_ddot: Accelerations (m/s^2), shape (m, 3).
            t: Time (s).
            radius: The points' radii (m), shape (m,).

        Returns:
            ``(d, g, d_dot, d_ddot)`` of shapes (m,), (m, 3), (m,), (m,). This default loops
            over :meth:`distance_terms`; walls and spheres override it with array code.
        """
        rows = [
            self.distance_terms(p[i], p_dot[i], p_ddot[i], t, float(radius[i]))
            for i in range(len(p))
        ]
        d, g, dd, ddd = zip(*rows, strict=True) if rows else ((), (), (), ())
        return (
            np.array(d, dtype=float),
            np.array(g, dtype=float).reshape(-1, 3),
            np.array(dd, dtype=float),
            np.array(ddd, dtype=float),
        )


class Translation:
    """A position in time, ``t -> (3,)`` (m), with its rate and acceleration.

    Args:
        name: The argument's name, for errors.
        position: ``t -> position`` (m, (3,)).
        rate: ``t -> d position / dt`` (m/s, (3,)); None: central differences of ``position``
            (step :data:`FD_STEP`), as is the acceleration (of ``rate`` when it is given).
    """

    def __init__(
        self, name: str, position: Callable[[float], Any], rate: Callable[[float], Any] | None
    ) -> None:
        self._at = time_function(name, position, 3)
        self._rate = None if rate is None else time_function(f"{name}_rate", rate, 3)

    def at(self, t: float) -> np.ndarray:
        """Position (m) at time ``t`` (s), (3,)."""
        return self._at(t)

    def rate(self, t: float) -> np.ndarray:
        """Rate (m/s) at time ``t`` (s), (3,)."""
        if self._rate is not None:
            return self._rate(t)
        h = FD_STEP
        return (self._at(t + h) - self._at(t - h)) / (2.0 * h)

    def acceleration(self, t: float) -> np.ndarray:
        """Acceleration (m/s^2) at time ``t`` (s), (3,)."""
        h = FD_STEP
        if self._rate is not None:
            return (self._rate(t + h) - self._rate(t - h)) / (2.0 * h)
        f = self._at
        return (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h)
