"""Obstacles and robot geometry as coal shapes, and the balls that bound them.

- :func:`coal_twin`: an obstacle's coal shape and its placement in time: a wall a half-space
  (``coal.Halfspace``), a sphere, box, capsule or cylinder the same shape, a convex mesh its hull.
- :func:`obstacle_motion`: an obstacle's velocity and acceleration; :func:`turning`: which turn (a
  turning solid's points each move their own way:
  :meth:`~avoidance.convex_solid.ConvexSolid.point_motion`).
- :func:`robot_shape`: a robot geometry as coal computes with it: a mesh's convex hull (coal
  builds it from the mesh, ``BVHModel.buildConvexHull``), a primitive as it is.
- :func:`bounding_ball`: a ball fixed to the shape that holds it (the broad phase's).
- :func:`link_hull`: one convex hull of all of a link's geometries (:func:`shape_points`: the
  points whose hull holds a shape; round parts sampled and pushed out by :data:`ROUND_MARGIN`).
"""

from __future__ import annotations

from typing import Any

import coal
import numpy as np

from avoidance.geometry import Obstacle, Sphere, Wall
from avoidance.shapes import Box, Capsule, ConvexMesh, ConvexSolid, Cylinder
from robots.errors import InvalidParameter

__all__ = [
    "ROUND_MARGIN",
    "bounding_ball",
    "coal_twin",
    "link_hull",
    "obstacle_motion",
    "robot_shape",
    "shape_points",
    "turning",
]

_EYE = np.eye(3)


def coal_twin(obstacle: Obstacle) -> tuple[Any, Any]:
    """The obstacle as a coal shape and ``t -> coal.Transform3s`` (its placement at ``t`` s)."""
    if isinstance(obstacle, Wall):
        shape = coal.Halfspace(np.asarray(obstacle.normal), 0.0)  # solid: n . x <= 0 placed

        def wall_at(t: float) -> Any:
            return coal.Transform3s(_EYE, obstacle.normal * obstacle.offset_at(t))

        return shape, wall_at
    if isinstance(obstacle, Sphere):
        return coal.Sphere(obstacle.radius), lambda t: coal.Transform3s(_EYE, obstacle.center_at(t))
    if isinstance(obstacle, ConvexSolid):
        shape, axes = _solid_shape(obstacle)
        if not obstacle.turning:
            return shape, lambda t: coal.Transform3s(axes, obstacle.center_at(t))
        from_body = obstacle.rotation.T @ axes  # the shape's axes in the solid's body axes

        def solid_at(t: float) -> Any:
            return coal.Transform3s(obstacle.rotation_at(t) @ from_body, obstacle.center_at(t))

        return shape, solid_at
    raise InvalidParameter(
        "obstacle", obstacle, "a Wall, Sphere, Box, Capsule, Cylinder or ConvexMesh"
    )


def _solid_shape(solid: ConvexSolid) -> tuple[Any, np.ndarray]:
    if isinstance(solid, Box):
        return coal.Box(*(2.0 * solid.half_extents)), solid.rotation
    if isinstance(solid, Capsule):
        return coal.Capsule(solid.radius, 2.0 * solid.half_length), _z_along(solid.axis)
    if isinstance(solid, Cylinder):
        return coal.Cylinder(solid.radius, 2.0 * solid.half_length), solid.rotation
    if isinstance(solid, ConvexMesh):
        return solid._shape, _EYE
    raise InvalidParameter("obstacle", solid, "a Box, Capsule, Cylinder or ConvexMesh")


def _z_along(u: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``u``."""
    x = np.cross(u, _EYE[0] if abs(u[0]) < 0.9 else _EYE[1])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def obstacle_motion(obstacle: Obstacle, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The obstacle's velocity (m/s) and acceleration (m/s^2) at ``t``, each (3,).

    A turning solid's points move each their own way
    (:meth:`~avoidance.convex_solid.ConvexSolid.point_motion`).
    """
    if isinstance(obstacle, Wall):
        n = obstacle.normal
        return obstacle.rate_at(t) * n, obstacle.acceleration_at(t) * n
    if isinstance(obstacle, Sphere | ConvexSolid):
        return obstacle.velocity_at(t), obstacle.acceleration_at(t)
    return np.zeros(3), np.zeros(3)


def turning(obstacles) -> list[int]:
    """The indices of the obstacles that turn (solids with a ``turn``)."""
    return [j for j, ob in enumerate(obstacles) if getattr(ob, "turning", False)]


def robot_shape(shape: Any) -> Any:
    """A robot geometry's coal shape: a mesh's convex hull, a primitive as it is."""
    if isinstance(shape, coal.BVHModelBase):
        shape.buildConvexHull(True, "Qt")
        return shape.convex
    return shape


def bounding_ball(shape: Any) -> tuple[float, float, float, float]:
    """A ball (centre (3,) in the shape's frame, m; radius, m) that holds the shape."""
    if isinstance(shape, coal.Sphere):
        return 0.0, 0.0, 0.0, float(shape.radius)
    if isinstance(shape, coal.Box):
        return 0.0, 0.0, 0.0, float(np.linalg.norm(shape.halfSide))
    if isinstance(shape, coal.Capsule):
        return 0.0, 0.0, 0.0, float(shape.halfLength + shape.radius)
    if isinstance(shape, coal.Cylinder):
        return 0.0, 0.0, 0.0, float(np.hypot(shape.halfLength, shape.radius))
    points = np.asarray(shape.points(), dtype=float).reshape(-1, 3)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return (*centre, float(np.linalg.norm(points - centre, axis=1).max()))


#: Round parts (cylinders, capsules, spheres) enter a link's hull through sampled points pushed
#: out by this factor, so that the hull holds them (the sampling's gap is below 2 %).
ROUND_MARGIN = 1.02


def shape_points(shape: Any) -> np.ndarray:
    """Points (m, (k, 3), in the shape's frame) whose convex hull holds the shape."""
    if isinstance(shape, coal.Box):
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        return corners * np.asarray(shape.halfSide)
    if isinstance(shape, coal.Sphere):
        return _ball_points(float(shape.radius) * ROUND_MARGIN)
    if isinstance(shape, coal.Capsule):
        ball = _ball_points(float(shape.radius) * ROUND_MARGIN)
        h = np.array([0.0, 0.0, float(shape.halfLength)])
        return np.vstack([ball + h, ball - h])
    if isinstance(shape, coal.Cylinder):
        angle = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
        r = float(shape.radius) / np.cos(np.pi / 32)  # the polygon round the circle
        ring = np.column_stack([r * np.cos(angle), r * np.sin(angle), np.zeros(32)])
        h = np.array([0.0, 0.0, float(shape.halfLength)])
        return np.vstack([ring + h, ring - h])
    return np.asarray(robot_shape(shape).points(), dtype=float).reshape(-1, 3)


def _ball_points(radius: float, n: int = 96) -> np.ndarray:
    """``n`` points spread over a sphere (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    return radius * np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def link_hull(shapes: list, placements: list) -> Any:
    """The convex hull (a coal shape in the link's frame) of ``shapes`` at ``placements``."""
    points = coal.StdVec_Vec3s()
    for shape, M in zip(shapes, placements, strict=True):
        for p in shape_points(shape) @ np.asarray(M.rotation).T + np.asarray(M.translation):
            points.append(p)
    return coal.Convex.convexHull(points, False, None)
