"""Obstacles and the robot points kept clear of them.

- :class:`Wall`: a half-space; points with ``n . p >= offset`` are free. The offset may move.
- :class:`Sphere`: a ball; points farther than ``radius`` from its centre are free. The centre
  may move.
- :class:`Point`: a point on the robot (a frame plus an offset), optionally thickened by a radius.
  A link as a capsule is its two end points with the capsule's radius: against a half-space the
  closest point of a segment is one of its ends, so this is exact.

Signed distances (m; negative inside) of a point ``p`` with radius ``r``:

- wall: ``d = n . p - offset(t) - r``, gradient ``n``;
- sphere: ``d = |p - c(t)| - R - r``, gradient ``(p - c) / |p - c|``.

:meth:`Obstacle.distance_terms` also gives the time derivatives a second-order barrier needs:
``d_dot`` and ``d_ddot`` along a point motion ``(p, p_dot, p_ddot)``, with the obstacle's own
motion in them (tested by finite differences).

A moving obstacle takes its position as a function of time ``t`` (s) and, optionally, its rate;
without one the rate and acceleration come from central differences of the position with the
step :data:`FD_STEP`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from avoidance.motions import own_rate
from avoidance.obstacle import FD_STEP, DistanceTerms, Obstacle, Translation, time_function
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["FD_STEP", "Obstacle", "Point", "Sphere", "Translation", "Wall", "tool_point"]


class Wall(Obstacle):
    """A half-space obstacle: points with ``normal . p >= offset`` are free.

    Args:
        normal: Direction into the free side, shape (3,); normalised here (a zero normal is an
            :class:`~robots.errors.InvalidParameter`).
        offset: Signed distance of the wall plane from the world origin along ``normal`` (m),
            or a function ``t -> offset`` (m) for a wall that moves along its normal. A constant
            offset is rescaled with the normal, so ``Wall((2, 0, 0), 0.6)`` is ``x >= 0.3``; a
            moving offset must be given for the unit normal.
        rate: For a moving wall, ``t -> d offset / dt`` (m/s); default central differences.
        name: A label for tables and plots.

    Attributes:
        offset: The offset at ``t = 0`` (m) (for a static wall, the offset).

    Example:
        The thesis's virtual wall ``x >= 0.3 m``: ``Wall((1, 0, 0), 0.3)``; a wall advancing
        at 0.1 m/s: ``Wall((1, 0, 0), lambda t: 0.25 + 0.1 * t)``.
    """

    def __init__(
        self,
        normal: Any,
        offset: Any,
        *,
        rate: Callable[[float], float] | None = None,
        name: str = "wall",
    ) -> None:
        n = as_vector("normal", normal, 3)
        length = float(np.linalg.norm(n))
        if length < 1e-12:
            raise InvalidParameter("normal", normal, "a non-zero 3-vector")
        self.normal = n / length
        self.normal.setflags(write=False)
        self.name = str(name)
        self._arguments = dict(normal=n, offset=offset, rate=rate, name=self.name)
        if callable(offset):
            if abs(length - 1.0) > 1e-9:
                raise InvalidParameter(
                    "normal", normal, "a unit vector when the offset is a function of time"
                )
            self._offset_fn = time_function("offset", offset, None)
            rate = own_rate(offset, rate)
            self._rate_fn = None if rate is None else time_function("rate", rate, None)
            self.offset = self._offset_fn(0.0)
        else:
            if rate is not None:
                raise InvalidParameter("rate", rate, "None for a constant offset")
            self._offset_fn = None
            self._rate_fn = None
            self.offset = as_scalar("offset", offset) / length
            self._arguments["offset"] = as_scalar("offset", offset)

    def arguments(self) -> dict[str, Any]:
        """The keyword arguments that rebuild it exactly (``Wall(**w.arguments())``)."""
        return dict(self._arguments)

    @property
    def moving(self) -> bool:
        """Whether the offset is a function of time."""
        return self._offset_fn is not None

    def __repr__(self) -> str:
        n = ", ".join(f"{x:g}" for x in self.normal)
        off = "<moving>" if self.moving else f"{self.offset:g}"
        return f"Wall(normal=({n}), offset={off}, name={self.name!r})"

    @property
    def curvature_radius(self) -> float:
        """See :attr:`Obstacle.curvature_radius`: a plane's is infinite."""
        return float("inf")

    def still_at(self, t: float) -> Wall:
        """See :meth:`Obstacle.still_at`."""
        return Wall(self.normal, self.offset_at(t), name=self.name) if self.moving else self

    def offset_at(self, t: float) -> float:
        """Offset (m) at time ``t`` (s)."""
        return self.offset if self._offset_fn is None else self._offset_fn(t)

    def rate_at(self, t: float) -> float:
        """Offset rate (m/s) at time ``t`` (s)."""
        if self._offset_fn is None:
            return 0.0
        if self._rate_fn is not None:
            return self._rate_fn(t)
        h = FD_STEP
        return (self._offset_fn(t + h) - self._offset_fn(t - h)) / (2.0 * h)

    def acceleration_at(self, t: float) -> float:
        """Offset acceleration (m/s^2) at time ``t`` (s)."""
        if self._offset_fn is None:
            return 0.0
        h = FD_STEP
        if self._rate_fn is not None:
            return (self._rate_fn(t + h) - self._rate_fn(t - h)) / (2.0 * h)
        f = self._offset_fn
        return (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h)

    def distance(self, p: Any, radius: float = 0.0, t: float = 0.0) -> np.ndarray | float:
        """Signed distance (m) of point(s) ``p`` (shape (3,) or (N, 3)); negative inside."""
        return np.asarray(p) @ self.normal - self.offset_at(t) - radius

    def distance_field(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.distance_field`."""
        if self._offset_fn is None:
            d = p @ self.normal - self.offset
        else:
            d = p @ self.normal - np.array([self._offset_fn(tk) for tk in t])[:, None]
        return d, np.broadcast_to(self.normal, p.shape)

    def distance_terms(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: float = 0.0
    ) -> DistanceTerms:
        """See :meth:`Obstacle.distance_terms`."""
        n = self.normal
        d = float(n @ p) - self.offset_at(t) - radius
        return d, n, float(n @ p_dot) - self.rate_at(t), float(n @ p_ddot) - self.acceleration_at(t)

    def distance_terms_many(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.distance_terms_many`."""
        n = self.normal
        if self._offset_fn is None:
            return (p @ n - (self.offset + radius), self._normals(len(p)), p_dot @ n, p_ddot @ n)
        return (
            p @ n - (self.offset_at(t) + radius),
            self._normals(len(p)),
            p_dot @ n - self.rate_at(t),
            p_ddot @ n - self.acceleration_at(t),
        )

    def _normals(self, m: int) -> np.ndarray:
        cache = getattr(self, "_normal_rows", None)
        if cache is None or len(cache) != m:
            cache = np.tile(self.normal, (m, 1))
            cache.setflags(write=False)
            self._normal_rows = cache
        return cache

    def project(self, p: np.ndarray, clearance: float = 0.0, t: float = 0.0) -> np.ndarray:
        """The closest point of ``p`` (shape (3,) or (N, 3)) at least ``clearance`` m free.

        Points already free by ``clearance`` are returned unchanged (a copy).
        """
        p = np.array(p, dtype=float)
        push = np.maximum(0.0, clearance - self.distance(p, t=t))
        return p + np.multiply.outer(push, self.normal)


class Sphere(Obstacle):
    """A ball obstacle: points farther than ``radius`` from ``center`` are free.

    Args:
        center: Centre (m), shape (3,), or a function ``t -> center`` for a moving ball.
        radius: Radius (m, > 0).
        velocity: For a moving ball, ``t -> d center / dt`` (m/s, shape (3,)); default central
            differences.
        name: A label for tables and plots.

    At the centre itself the gradient is undefined; ``+x`` is used there.
    """

    def __init__(
        self,
        center: Any,
        radius: Any,
        *,
        velocity: Callable[[float], Any] | None = None,
        name: str = "sphere",
    ) -> None:
        self.radius = as_scalar("radius", radius, low=0.0, low_open=True)
        self.name = str(name)
        self._arguments = dict(center=center, radius=self.radius, velocity=velocity, name=self.name)
        if callable(center):
            velocity = own_rate(center, velocity)
            self._motion: Translation | None = Translation("center", center, velocity)
            self.center = self._motion.at(0.0)
        else:
            if velocity is not None:
                raise InvalidParameter("velocity", velocity, "None for a constant centre")
            self._motion = None
            self.center = as_vector("center", center, 3)
            self._arguments["center"] = self.center
        self.center.setflags(write=False)

    def arguments(self) -> dict[str, Any]:
        """The keyword arguments that rebuild it exactly (``Sphere(**s.arguments())``)."""
        return dict(self._arguments)

    @property
    def moving(self) -> bool:
        """Whether the centre is a function of time."""
        return self._motion is not None

    def __repr__(self) -> str:
        c = "<moving>" if self.moving else "(" + ", ".join(f"{x:g}" for x in self.center) + ")"
        return f"Sphere(center={c}, radius={self.radius:g}, name={self.name!r})"

    @property
    def curvature_radius(self) -> float:
        """See :attr:`Obstacle.curvature_radius`: the ball's radius."""
        return self.radius

    def still_at(self, t: float) -> Sphere:
        """See :meth:`Obstacle.still_at`."""
        return Sphere(self.center_at(t), self.radius, name=self.name) if self.moving else self

    def center_at(self, t: float) -> np.ndarray:
        """Centre (m) at time ``t`` (s), shape (3,)."""
        return self.center if self._motion is None else self._motion.at(t)

    def velocity_at(self, t: float) -> np.ndarray:
        """Centre velocity (m/s) at time ``t`` (s), shape (3,)."""
        return np.zeros(3) if self._motion is None else self._motion.rate(t)

    def acceleration_at(self, t: float) -> np.ndarray:
        """Centre acceleration (m/s^2) at time ``t`` (s), shape (3,)."""
        return np.zeros(3) if self._motion is None else self._motion.acceleration(t)

    def distance(self, p: Any, radius: float = 0.0, t: float = 0.0) -> np.ndarray | float:
        """Signed distance (m) of point(s) ``p`` (shape (3,) or (N, 3)); negative inside."""
        return np.linalg.norm(np.asarray(p) - self.center_at(t), axis=-1) - self.radius - radius

    def distance_field(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.distance_field`."""
        if self._motion is None:
            r = p - self.center
        else:
            r = p - np.array([self._motion.at(tk) for tk in t])[:, None, :]
        rho = np.linalg.norm(r, axis=-1)
        safe = np.where(rho > 1e-12, rho, 1.0)
        g = np.where((rho > 1e-12)[..., None], r / safe[..., None], np.array([1.0, 0.0, 0.0]))
        return rho - self.radius, g

    def distance_terms(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: float = 0.0
    ) -> DistanceTerms:
        """See :meth:`Obstacle.distance_terms`."""
        r = p - self.center_at(t)
        rho = float(np.linalg.norm(r))
        g = r / rho if rho > 1e-12 else np.array([1.0, 0.0, 0.0])
        w = p_dot - self.velocity_at(t)
        d_dot = float(g @ w)
        curvature = (float(w @ w) - d_dot * d_dot) / rho if rho > 1e-12 else 0.0
        d_ddot = float(g @ (p_ddot - self.acceleration_at(t))) + curvature
        return rho - self.radius - radius, g, d_dot, d_ddot

    def distance_terms_many(
        self, p: np.ndarray, p_dot: np.ndarray, p_ddot: np.ndarray, t: float, radius: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.distance_terms_many`."""
        r = p - self.center_at(t)
        rho = np.sqrt(np.einsum("ij,ij->i", r, r))
        ok = rho > 1e-12
        safe = np.where(ok, rho, 1.0)
        g = np.where(ok[:, None], r / safe[:, None], np.array([1.0, 0.0, 0.0]))
        w = p_dot - self.velocity_at(t)
        d_dot = np.einsum("ij,ij->i", g, w)
        curvature = np.where(ok, (np.einsum("ij,ij->i", w, w) - d_dot * d_dot) / safe, 0.0)
        d_ddot = np.einsum("ij,ij->i", g, p_ddot - self.acceleration_at(t)) + curvature
        return rho - self.radius - radius, g, d_dot, d_ddot


@dataclass(frozen=True)
class Point:
    """A point on the robot that must stay clear of obstacles.

    Args:
        frame: Name of a frame of the robot's model.
        offset: Position of the point in that frame's axes (m), shape (3,).
        radius: Thickness around the point (m, >= 0): the point is clear when its distance to
            every obstacle is at least ``radius``.
    """

    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str):
            raise InvalidParameter("frame", self.frame, "a frame name (str)")
        off = as_vector("offset", self.offset, 3)
        object.__setattr__(self, "offset", tuple(float(x) for x in off))
        object.__setattr__(self, "radius", as_scalar("radius", self.radius, low=0.0))

    @property
    def label(self) -> str:
        """A short name for tables and plots."""
        if any(self.offset):
            off = ", ".join(f"{x:g}" for x in self.offset)
            return f"{self.frame}+({off})"
        return self.frame


def tool_point(robot: Any) -> Point:
    """The robot's tool point, the only point the thesis keeps clear."""
    return Point(robot.ee_frame)
