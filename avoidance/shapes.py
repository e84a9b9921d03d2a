"""Convex solids as obstacles: boxes, capsules, cylinders and convex meshes.

Each keeps points (with radii) clear of it, as :class:`~avoidance.geometry.Wall` and
:class:`~avoidance.geometry.Sphere` do, so every controller and check that takes obstacles takes
them. A solid is placed by a rotation ``R`` (its body axes in world axes) and a centre; it
may translate, ``motion(t)`` (m, (3,)) being its displacement at time ``t`` (s) from where it is
given, with ``motion_rate(t)`` (m/s) or central differences of it (step
:data:`~avoidance.geometry.FD_STEP`), and turn about its centre, ``turn(t)`` (3, 3)
(:mod:`avoidance.turns`; the terms with a turn are in :mod:`avoidance.convex_solid`).

The signed distance of a point is exact everywhere (negative inside, to the nearest face). With
``x`` the point in body axes, each solid gives the distance of ``x``, its gradient ``g`` and its
Hessian ``H`` (1/m, (3, 3)); along a point motion ``(p, p_dot, p_ddot)`` relative to the solid's
(``w = p_dot - motion_rate``)::

    d_dot = g . w,    d_ddot = g . (p_ddot - motion_acceleration) + w^T H w.

Outside, ``H = (I - g g^T - Pi) / rho``, with ``rho`` the distance to the closest point and
``Pi`` the projection on the directions the closest point slides along (two on a face, one on
an edge, none at a vertex); a cylinder's side and rim curve as well (their ``H`` is written out
below). Inside, the nearest face is flat (``H = 0``) except a capsule's or cylinder's round side.
:class:`ConvexMesh` asks coal (Pinocchio's collision library) for the distance and closest point
and reads the closest feature off the hull's facet planes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import coal
import numpy as np
from scipy.spatial import ConvexHull, QhullError

from avoidance.convex_solid import _EYE, _TINY, ConvexSolid, _outside_hessian
from robots.errors import InvalidParameter
from robots.validate import as_scalar, as_vector

__all__ = ["Box", "Capsule", "ConvexMesh", "ConvexSolid", "Cylinder"]


class Box(ConvexSolid):
    """A box: ``|x_i| <= half_extents_i`` in its body axes.

    Args:
        center: Its centre (m), (3,).
        half_extents: Half its side lengths along its body axes (m, > 0), (3,).
        rotation: Its body axes in world axes, (3, 3); None: the world's.
        motion, motion_rate, turn, turn_rate: A translation and a turn about the centre in
            time (see :class:`ConvexSolid`).
        name: A label.

    Example:
        A table top 1.2 x 0.8 m, 4 cm thick, its top at 0.4 m:
        ``Box((0.5, 0, 0.38), (0.6, 0.4, 0.02))``.
    """

    def __init__(
        self,
        center: Any,
        half_extents: Any,
        rotation: Any = None,
        *,
        motion: Callable[[float], Any] | None = None,
        motion_rate: Callable[[float], Any] | None = None,
        turn: Callable[[float], Any] | None = None,
        turn_rate: Callable[[float], Any] | None = None,
        name: str = "box",
    ) -> None:
        moves = dict(motion=motion, motion_rate=motion_rate, turn=turn, turn_rate=turn_rate)
        super().__init__(center, rotation, **moves, name=name)
        self.half_extents = as_vector("half_extents", half_extents, 3)
        if np.any(self.half_extents <= 0.0):
            raise InvalidParameter("half_extents", half_extents, "three lengths > 0 (m)")
        self.half_extents.setflags(write=False)
        self._shape_arguments = dict(
            center=self.center, half_extents=self.half_extents, rotation=rotation
        )

    @property
    def bounding_radius(self) -> float:
        """See :attr:`ConvexSolid.bounding_radius`."""
        return float(np.linalg.norm(self.half_extents))

    def __repr__(self) -> str:
        c, e = (", ".join(f"{x:g}" for x in v) for v in (self.center, self.half_extents))
        return f"Box(center=({c}), half_extents=({e}){self._motion_text()}, name={self.name!r})"

    def body_distance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`ConvexSolid.body_distance`."""
        e = self.half_extents
        excess = np.abs(x) - e
        outside = np.any(excess > 0.0, axis=1)
        delta = x - np.clip(x, -e, e)  # from the closest point (zero inside)
        rho = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        n = len(x)
        g, H = np.zeros((n, 3)), np.zeros((n, 3, 3))
        # inside: the nearest face's plane
        face = np.argmax(excess, axis=1)
        rows = np.arange(n)
        d = np.where(outside, rho, excess[rows, face])
        g[rows, face] = np.where(np.asarray(x[rows, face]) >= 0.0, 1.0, -1.0)
        if np.any(outside):
            o = outside & (rho > _TINY)
            g[o] = delta[o] / rho[o, None]
            free = (excess[o] <= 0.0).astype(float)  # the axes the closest point slides along
            slide = free[:, :, None] * _EYE
            H[o] = _outside_hessian(g[o], slide, rho[o])
        return d, g, H


class Capsule(ConvexSolid):
    """A capsule: the points within ``radius`` of the segment from ``a`` to ``b``.

    Args:
        a: One end of its axis (m), (3,).
        b: The other end (m), (3,); ``a == b`` makes a ball.
        radius: Its radius (m, > 0).
        motion, motion_rate, turn, turn_rate: A translation and a turn about the centre in
            time (see :class:`ConvexSolid`).
        name: A label.

    Example:
        A forearm 30 cm long, 5 cm thick: ``Capsule((0.4, -0.15, 0.3), (0.4, 0.15, 0.3), 0.05)``.
    """

    _positions = ("a", "b")

    @property
    def curvature_radius(self) -> float:
        """See :attr:`~avoidance.geometry.Obstacle.curvature_radius`: the capsule's radius."""
        return self.radius

    def __init__(
        self,
        a: Any,
        b: Any,
        radius: Any,
        *,
        motion: Callable[[float], Any] | None = None,
        motion_rate: Callable[[float], Any] | None = None,
        turn: Callable[[float], Any] | None = None,
        turn_rate: Callable[[float], Any] | None = None,
        name: str = "capsule",
    ) -> None:
        a, b = as_vector("a", a, 3), as_vector("b", b, 3)
        moves = dict(motion=motion, motion_rate=motion_rate, turn=turn, turn_rate=turn_rate)
        super().__init__(0.5 * (a + b), None, **moves, name=name)
        self.radius = as_scalar("radius", radius, low=0.0, low_open=True)
        axis = b - a
        self.half_length = 0.5 * float(np.linalg.norm(axis))
        self.axis = axis / (2.0 * self.half_length) if self.half_length > 0.0 else _EYE[2]
        self.axis.setflags(write=False)
        self._shape_arguments = dict(a=a, b=b, radius=self.radius)

    @property
    def bounding_radius(self) -> float:
        """See :attr:`ConvexSolid.bounding_radius`."""
        return self.half_length + self.radius

    @property
    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The axis's ends at ``t = 0`` (m), each (3,)."""
        half = self.half_length * self.axis
        return self.center - half, self.center + half

    def __repr__(self) -> str:
        a, b = (", ".join(f"{x:g}" for x in v) for v in self.ends)
        return (
            f"Capsule(a=({a}), b=({b}), radius={self.radius:g}{self._motion_text()}, "
            f"name={self.name!r})"
        )

    def body_distance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`ConvexSolid.body_distance`."""
        u, h = self.axis, self.half_length
        s = x @ u
        inner = np.abs(s) < h  # the closest point slides along the axis
        delta = x - np.clip(s, -h, h)[:, None] * u
        rho = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        ok = rho > _TINY
        g = np.where(ok[:, None], delta / np.where(ok, rho, 1.0)[:, None], _perpendicular(u))
        slide = inner[:, None, None] * np.outer(u, u)
        H = np.where(ok[:, None, None], _outside_hessian(g, slide, np.where(ok, rho, 1.0)), 0.0)
        return rho - self.radius, g, H


def _perpendicular(u: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector ``u`` (the gradient's choice on an axis)."""
    other = _EYE[0] if abs(u[0]) < 0.9 else _EYE[1]
    w = np.cross(u, other)
    return w / np.linalg.norm(w)


class Cylinder(ConvexSolid):
    """A solid cylinder of ``radius`` about ``axis``, ``half_length`` either side of ``center``.

    Args:
        center: The middle of its axis (m), (3,).
        axis: Its axis's direction, (3,); normalised here.
        radius: Its radius (m, > 0).
        half_length: Half its length (m, > 0).
        motion, motion_rate, turn, turn_rate: A translation and a turn about the centre in
            time (see :class:`ConvexSolid`).
        name: A label.

    Example:
        A post 1 m high, 6 cm across, standing on the floor at (0.5, 0.3):
        ``Cylinder((0.5, 0.3, 0.5), (0, 0, 1), 0.03, 0.5)``.
    """

    _directions = ("axis",)

    def __init__(
        self,
        center: Any,
        axis: Any,
        radius: Any,
        half_length: Any,
        *,
        motion: Callable[[float], Any] | None = None,
        motion_rate: Callable[[float], Any] | None = None,
        turn: Callable[[float], Any] | None = None,
        turn_rate: Callable[[float], Any] | None = None,
        name: str = "cylinder",
    ) -> None:
        u = as_vector("axis", axis, 3)
        norm = float(np.linalg.norm(u))
        if norm < _TINY:
            raise InvalidParameter("axis", axis, "a non-zero 3-vector")
        u = u / norm
        frame = np.column_stack([_perpendicular(u), np.cross(u, _perpendicular(u)), u])
        moves = dict(motion=motion, motion_rate=motion_rate, turn=turn, turn_rate=turn_rate)
        super().__init__(center, frame, **moves, name=name)
        self.axis = u
        self.axis.setflags(write=False)
        self.radius = as_scalar("radius", radius, low=0.0, low_open=True)
        self.half_length = as_scalar("half_length", half_length, low=0.0, low_open=True)
        self._shape_arguments = dict(
            center=self.center,
            axis=as_vector("axis", axis, 3),
            radius=self.radius,
            half_length=self.half_length,
        )

    @property
    def bounding_radius(self) -> float:
        """See :attr:`ConvexSolid.bounding_radius`."""
        return float(np.hypot(self.radius, self.half_length))

    def __repr__(self) -> str:
        c, u = (", ".join(f"{x:g}" for x in v) for v in (self.center, self.axis))
        return (
            f"Cylinder(center=({c}), axis=({u}), radius={self.radius:g}, "
            f"half_length={self.half_length:g}{self._motion_text()}, name={self.name!r})"
        )

    def body_distance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`ConvexSolid.body_distance` (the body's z axis is the cylinder's)."""
        Rc, h = self.radius, self.half_length
        z, radial = x[:, 2], x.copy()
        radial[:, 2] = 0.0
        r = np.sqrt(np.einsum("ij,ij->i", radial, radial))
        out = np.where(r > _TINY, r, 1.0)
        across = np.where((r > _TINY)[:, None], radial / out[:, None], _EYE[0])  # radial unit
        side, cap = r - Rc, np.abs(z) - h
        up = np.where(z >= 0.0, 1.0, -1.0)
        n = len(x)
        d, g, H = np.empty(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
        flat = np.diag([1.0, 1.0, 0.0])
        # the side (inside or out, within the caps' planes): an infinite cylinder's terms
        on_side = (cap <= 0.0) & ((side > 0.0) | (side >= cap))
        s = on_side
        d[s], g[s] = side[s], across[s]
        H[s] = (flat - across[s, :, None] * across[s, None, :]) / out[s, None, None]
        # a cap's face (inside or out, within the radius): flat
        c = ~on_side & (side <= 0.0)
        d[c], g[c, 2] = cap[c], up[c]
        # the rim (beyond the caps' planes and the radius): the closest point slides round it
        m = (side > 0.0) & (cap > 0.0)
        if np.any(m):
            delta = np.column_stack([side[m, None] * across[m, :2], cap[m] * up[m]])
            rho = np.sqrt(np.einsum("ij,ij->i", delta, delta))
            g[m] = delta / rho[:, None]
            tangent = np.cross(_EYE[2], across[m])
            slide = (Rc / out[m])[:, None, None] * tangent[:, :, None] * tangent[:, None, :]
            H[m] = _outside_hessian(g[m], slide, rho)
            d[m] = rho
        return d, g, H


class ConvexMesh(ConvexSolid):
    """The convex hull of ``vertices``, its distances from coal.

    Args:
        vertices: Points of the solid in world axes (m), (N, 3), N >= 4, not all in a plane;
            the hull is taken (so any point cloud of the solid will do).
        motion, motion_rate, turn, turn_rate: A translation and a turn about the centre in
            time (see :class:`ConvexSolid`).
        name: A label.

    The distance and closest point come from coal's GJK (EPA inside); the gradient from the
    facet planes active at the closest point (a face: flat; an edge or a vertex: the closest
    point slides along the edge, or stays). Costs a few microseconds a point.
    """

    _positions = ("vertices",)

    def __init__(
        self,
        vertices: Any,
        *,
        motion: Callable[[float], Any] | None = None,
        motion_rate: Callable[[float], Any] | None = None,
        turn: Callable[[float], Any] | None = None,
        turn_rate: Callable[[float], Any] | None = None,
        name: str = "mesh",
    ) -> None:
        V = np.asarray(vertices, dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 4 or not np.all(np.isfinite(V)):
            raise InvalidParameter("vertices", vertices, "an (N, 3) array of finite points, N >= 4")
        try:
            hull = ConvexHull(V)
        except QhullError as exc:
            raise InvalidParameter("vertices", vertices, "points that span a solid") from exc
        centre = V[hull.vertices].mean(axis=0)
        moves = dict(motion=motion, motion_rate=motion_rate, turn=turn, turn_rate=turn_rate)
        super().__init__(centre, None, **moves, name=name)
        self.vertices = V[hull.vertices] - centre  # body axes: about the centre
        self.vertices.setflags(write=False)
        self._shape_arguments = dict(vertices=V.copy())
        planes = hull.equations.copy()
        planes[:, 3] += planes[:, :3] @ centre  # n . x + c <= 0 inside, x about the centre
        self.planes = planes
        points = coal.StdVec_Vec3s()
        for v in self.vertices:
            points.append(v)
        self._shape = coal.Convex.convexHull(points, False, None)
        self._probe = coal.Sphere(0.0)
        self._request = coal.DistanceRequest()
        self._origin = coal.Transform3s()

    @property
    def bounding_radius(self) -> float:
        """See :attr:`ConvexSolid.bounding_radius`."""
        return float(np.linalg.norm(self.vertices, axis=1).max())

    def __repr__(self) -> str:
        return (
            f"ConvexMesh({len(self.vertices)} vertices, centre "
            f"({', '.join(f'{x:g}' for x in self.center)}){self._motion_text()}, "
            f"name={self.name!r})"
        )

    def body_distance(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`ConvexSolid.body_distance`."""
        n = len(x)
        d, g, H = np.empty(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
        heights = x @ self.planes[:, :3].T + self.planes[:, 3]
        for i in range(n):
            top = int(np.argmax(heights[i]))
            if heights[i, top] <= 0.0:  # inside: the nearest facet's plane
                d[i], g[i] = heights[i, top], self.planes[top, :3]
                continue
            closest = self._closest(x[i])
            delta = x[i] - closest
            rho = float(np.linalg.norm(delta))
            d[i], g[i] = rho, delta / rho
            H[i] = _outside_hessian(g[i : i + 1], self._slide(closest)[None], np.array([rho]))[0]
        return d, g, H

    def _closest(self, x: np.ndarray) -> np.ndarray:
        result = coal.DistanceResult()
        where = coal.Transform3s(_EYE, x)
        coal.distance(self._shape, self._origin, self._probe, where, self._request, result)
        return np.array(result.getNearestPoint1())

    def _slide(self, c: np.ndarray) -> np.ndarray:
        """The projection on the directions the closest point ``c`` slides along."""
        scale = max(float(np.abs(self.vertices).max()), 1e-3)
        active = self.planes[np.abs(self.planes[:, :3] @ c + self.planes[:, 3]) < 1e-7 * scale]
        normals = _distinct(active[:, :3])
        if len(normals) == 1:  # a face
            return _EYE - np.outer(normals[0], normals[0])
        if len(normals) == 2:  # an edge
            e = np.cross(normals[0], normals[1])
            e /= np.linalg.norm(e)
            return np.outer(e, e)
        return np.zeros((3, 3))  # a vertex


def _distinct(normals: np.ndarray) -> np.ndarray:
    """The distinct unit normals (qhull splits a face into coplanar triangles)."""
    kept: list[np.ndarray] = []
    for n in normals:
        if all(float(n @ k) < 1.0 - 1e-9 for k in kept):
            kept.append(n)
    return np.array(kept).reshape(-1, 3)
