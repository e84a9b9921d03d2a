"""Meshcat geometry for the convex solids of :mod:`avoidance.shapes`.

:func:`solid_geometry` gives a solid's meshcat object in its body axes; :func:`solid_placement`
its world transform at a time. Boxes are meshcat boxes; cylinders meshcat cylinders (meshcat's
lie along their y axis, turned onto the body's z here); capsules and convex meshes triangle
meshes of their hulls.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

from avoidance.shapes import Box, Capsule, ConvexMesh, ConvexSolid, Cylinder
from controllers.viz.meshcat_import import mg

__all__ = ["solid_geometry", "solid_outline", "solid_placement"]

#: meshcat's cylinder axis (y) onto the body's z: a quarter turn about x.
_Y_TO_Z = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0, 0, 0, 1.0]]
)


def solid_geometry(solid: ConvexSolid) -> tuple[Any, np.ndarray]:
    """The solid's meshcat geometry and its fixed transform (4, 4) in the body's axes."""
    if isinstance(solid, Box):
        return mg.Box(list(2.0 * solid.half_extents)), np.eye(4)
    if isinstance(solid, Cylinder):
        return mg.Cylinder(2.0 * solid.half_length, solid.radius), _Y_TO_Z
    if isinstance(solid, Capsule):
        return _hull_mesh(_capsule_points(solid)), np.eye(4)
    if isinstance(solid, ConvexMesh):
        return _hull_mesh(np.asarray(solid.vertices)), np.eye(4)
    raise TypeError(f"no drawing for {type(solid).__name__}")


def solid_outline(solid: ConvexSolid, t: float = 0.0) -> np.ndarray:
    """Points (m, world axes, about the solid's centre) whose hull is the solid's at ``t`` (s).

    Returns (k, 3): the solid turned as it is at ``t`` (its translation is left out).
    """
    points = _outline(solid)
    if not solid.turning:
        return points
    return points @ (solid.rotation_at(t) @ solid.rotation.T).T


def _outline(solid: ConvexSolid) -> np.ndarray:
    """:func:`solid_outline` at ``t = 0``."""
    if isinstance(solid, Box):
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        return (corners * solid.half_extents) @ solid.rotation.T
    if isinstance(solid, Capsule):
        return _capsule_points(solid)
    if isinstance(solid, Cylinder):
        angle = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
        ring = np.column_stack([np.cos(angle), np.sin(angle), np.zeros(48)]) * solid.radius
        h = np.array([0.0, 0.0, solid.half_length])
        return np.vstack([ring + h, ring - h]) @ solid.rotation.T
    return np.asarray(solid.vertices)


def solid_placement(solid: ConvexSolid, t: float, fixed: np.ndarray) -> np.ndarray:
    """The world transform (4, 4) of the solid's drawing at time ``t`` (s)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = solid.rotation_at(t), solid.center_at(t)
    return T @ fixed


def _capsule_points(capsule: Capsule, n: int = 16) -> np.ndarray:
    """Points on the capsule's skin about its centre: each end's outer half-ball."""
    u = np.random.default_rng(0).normal(size=(n * n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    along = u @ capsule.axis
    u[along < 0.0] -= 2.0 * along[along < 0.0, None] * capsule.axis  # all toward +axis
    half, r = capsule.half_length * capsule.axis, capsule.radius
    return np.vstack([r * u + half, -r * u - half])


def _hull_mesh(points: np.ndarray) -> Any:
    """The hull of ``points`` as triangles on its own vertices."""
    hull = ConvexHull(points)
    index = np.full(len(points), -1)
    index[hull.vertices] = np.arange(len(hull.vertices))
    return mg.TriangularMeshGeometry(points[hull.vertices], index[hull.simplices])
