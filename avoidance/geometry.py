"""Obstacles and the robot points kept clear of them.

- :class:`Wall`: a half-space; points with ``n . p >= offset`` are free.
- :class:`Point`: a point on the robot (a frame plus an offset), optionally thickened by a radius.
  A link as a capsule is its two end points with the capsule's radius: against a half-space the
  closest point of a segment is one of its ends, so this is exact.

The signed distance of a point ``p`` with radius ``r`` to a wall is ``n . p - offset - r``
(m; negative inside). Its gradient with respect to ``p`` is ``n``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["Point", "Wall", "tool_point"]


@dataclass(frozen=True, eq=False)
class Wall:
    """A half-space obstacle: points with ``normal . p >= offset`` are free.

    Args:
        normal: Direction into the free side, shape (3,); normalised here (a zero normal is an
            :class:`~robots.errors.InvalidParameter`).
        offset: Signed distance of the wall plane from the world origin along ``normal`` (m).
            The offset is rescaled with the normal, so ``Wall((2, 0, 0), 0.6)`` is ``x >= 0.3``.

    Example:
        The thesis's virtual wall ``x >= 0.3 m``: ``Wall((1, 0, 0), 0.3)``.
    """

    normal: np.ndarray
    offset: float
    name: str = field(default="wall")

    def __init__(self, normal: Any, offset: Any, *, name: str = "wall") -> None:
        n = as_vector("normal", normal, 3)
        length = float(np.linalg.norm(n))
        if length < 1e-12:
            raise InvalidParameter("normal", normal, "a non-zero 3-vector")
        d = as_scalar("offset", offset)
        n = n / length
        n.setflags(write=False)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "offset", d / length)
        object.__setattr__(self, "name", str(name))

    def __repr__(self) -> str:
        n = ", ".join(f"{x:g}" for x in self.normal)
        return f"Wall(normal=({n}), offset={self.offset:g}, name={self.name!r})"

    def distance(self, p: np.ndarray, radius: float = 0.0) -> np.ndarray | float:
        """Signed distance (m) of point(s) ``p`` (shape (3,) or (N, 3)); negative inside."""
        return np.asarray(p) @ self.normal - self.offset - radius

    def project(self, p: np.ndarray, clearance: float = 0.0) -> np.ndarray:
        """The closest point of ``p`` (shape (3,) or (N, 3)) at least ``clearance`` m free.

        Points already free by ``clearance`` are returned unchanged (a copy).
        """
        p = np.array(p, dtype=float)
        push = np.maximum(0.0, clearance - self.distance(p))
        return p + np.multiply.outer(push, self.normal)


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
