"""The robot's bodies as capsules that hold their collision geometry.

A capsule (the points within ``radius`` of a segment) is the cheapest shape whose distance to
the shapes of a cell has a closed form or a one-dimensional convex search: the single-step tick
computes every pair with compiled kernels (:mod:`avoidance.collision.capsule_kernels`) where the
convex hulls need one coal call a pair. It holds the geometry it replaces, so a capsule kept
clear keeps the geometry clear, by a margin that is the capsule's excess volume.

- :func:`fit_capsule`: the capsule of least volume (searched) that holds a set of points.
- :func:`link_capsules`: one capsule per body (URDF link) holding all of the body's collision
  geometries (the Panda: seven links, the hand and each finger), cached per robot.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from scipy.optimize import minimize

from avoidance.collision.twins import shape_points
from robots.errors import InvalidParameter

__all__ = ["LinkCapsule", "fit_capsule", "link_capsules"]


@dataclass(frozen=True)
class LinkCapsule:
    """A capsule fixed to a joint's frame.

    Attributes:
        name: The body's name (its URDF link).
        joint: The Pinocchio joint it moves with (0: the fixed base).
        a: One end of its axis in the joint's frame (m), (3,).
        b: The other end (m), (3,).
        radius: Its radius (m).
        geometries: The collision geometries it holds.
    """

    name: str
    joint: int
    a: np.ndarray
    b: np.ndarray
    radius: float
    geometries: tuple[str, ...]

    @property
    def length(self) -> float:
        """Its axis's length (m)."""
        return float(np.linalg.norm(self.b - self.a))

    @property
    def volume(self) -> float:
        """Its volume (m^3)."""
        r = self.radius
        return float(np.pi * r * r * self.length + 4.0 / 3.0 * np.pi * r**3)


@njit(cache=True)
def _capsule_about(points: np.ndarray, origin: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The least capsule about the line ``x`` = (theta, phi, two offsets) that holds ``points``.

    Its radius is the farthest point's distance from the line; its ends are as close together
    as that radius allows. Returns ``[volume, a (3), b (3), radius]``.
    """
    st, ct, sp, cp = np.sin(x[0]), np.cos(x[0]), np.sin(x[1]), np.cos(x[1])
    u = np.array([st * cp, st * sp, ct])
    e1 = np.cross(u, np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0]))
    e1 /= np.sqrt(e1 @ e1)
    c = origin + x[2] * e1 + x[3] * np.cross(u, e1)
    n = points.shape[0]
    s, across = np.empty(n), np.empty(n)
    for k in range(n):
        w = points[k] - c
        s[k] = w @ u
        off = w - s[k] * u
        across[k] = np.sqrt(off @ off)
    r = across.max()
    lo, hi = np.inf, -np.inf
    for k in range(n):
        room = np.sqrt(max(r * r - across[k] * across[k], 0.0))
        lo, hi = min(lo, s[k] + room), max(hi, s[k] - room)
    if lo > hi:  # a ball holds them
        lo = hi = 0.5 * (lo + hi)
    out = np.empty(8)
    out[0] = np.pi * r * r * (hi - lo) + 4.0 / 3.0 * np.pi * r**3
    out[1:4], out[4:7], out[7] = c + lo * u, c + hi * u, r
    return out


def fit_capsule(points: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """The capsule of least volume found that holds every point.

    The axis's direction and place are searched (Nelder-Mead from the points' principal axes);
    for a given axis the radius and ends are exact.

    Args:
        points: Points (m), (N, 3), N >= 1.

    Returns:
        ``(a, b, radius)``: the axis's ends (m, each (3,)) and the radius (m), every point
        within ``radius`` of the segment.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(P) or not np.all(np.isfinite(P)):
        raise InvalidParameter("points", points, "finite points (N >= 1, 3)")
    origin = P.mean(axis=0)
    starts = [np.array([0.0, 0.0, 0.0, 0.0])]
    if len(P) > 1:
        for u in np.linalg.svd(P - origin)[2]:
            u = u if u[2] >= 0.0 else -u
            starts.append(
                np.array([np.arccos(np.clip(u[2], -1.0, 1.0)), np.arctan2(u[1], u[0]), 0, 0])
            )
    options = dict(xatol=1e-7, fatol=1e-12, maxiter=4000)
    best = None
    for x0 in starts:
        found = minimize(
            lambda x: _capsule_about(P, origin, np.asarray(x, dtype=float))[0],
            x0,
            method="Nelder-Mead",
            options=options,
        )
        if best is None or found.fun < best.fun:
            best = found
    out = _capsule_about(P, origin, best.x)
    return out[1:4].copy(), out[4:7].copy(), float(out[7])


#: Fitted capsules by the bytes of the points they hold (a fit takes about 0.1 s).
_FITTED: dict[bytes, tuple[np.ndarray, np.ndarray, float]] = {}


def link_capsules(robot: Any, objects: Sequence[Any]) -> tuple[LinkCapsule, ...]:
    """One capsule per body holding its collision geometries ``objects``.

    Args:
        robot: The arm (its model names the bodies).
        objects: ``pinocchio.GeometryObject`` items of its collision model; those of one body
            (the same parent frame) share a capsule, placed in the body's joint frame.
    """
    bodies: dict[tuple[int, int], list] = {}
    for g in objects:
        bodies.setdefault((int(g.parentJoint), int(g.parentFrame)), []).append(g)
    out = []
    for (joint, frame), group in bodies.items():
        cloud = np.vstack(
            [
                shape_points(g.geometry) @ np.asarray(g.placement.rotation).T
                + np.asarray(g.placement.translation)
                for g in group
            ]
        )
        key = hashlib.sha1(np.ascontiguousarray(cloud).tobytes()).digest()
        if key not in _FITTED:
            _FITTED[key] = fit_capsule(cloud)
        a, b, r = _FITTED[key]
        frames = robot.model.frames  # a geometry without a parent frame: named after itself
        name = frames[frame].name if 0 <= frame < len(frames) else group[0].name
        out.append(LinkCapsule(name, joint, a.copy(), b.copy(), r, tuple(g.name for g in group)))
    return tuple(out)
