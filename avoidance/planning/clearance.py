"""The clearance of a planned trajectory, checked between the ticks too."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avoidance.geometry import Obstacle, Point, Wall
from avoidance.points import PointSet, obstacle_distances, wall_distances
from avoidance.trajectory import JointTrajectory
from robots.robot import Robot

__all__ = ["needed_clearance", "sag", "still_distances", "trajectory_clearance"]


def trajectory_clearance(
    robot: Robot,
    trajectory: JointTrajectory,
    walls: Sequence[Obstacle],
    points: Sequence[Point] | None = None,
    factor: int = 10,
) -> float:
    """Smallest signed distance (m) of ``points`` to the obstacles ``walls`` along ``trajectory``.

    The obstacles stand still (:meth:`~avoidance.geometry.Obstacle.still_at`): walls, spheres
    and solids.

    It is checked at every tick, and ``factor`` times per tick on the constant-acceleration
    parabolas between ticks wherever a point is within reach of a wall during that tick. An
    interval is refined when the clearance at either end is less than twice the distance
    the point travels over it plus 0.1 mm; farther from the walls no point can reach them
    within one tick.
    """
    if not walls:
        return float("inf")
    pts = PointSet(robot, points)
    pos = np.array([pts.positions_at(q) for q in trajectory.q])  # (N, m, 3)
    d = np.array([still_distances(p, pts.radii, walls).min(axis=1) for p in pos])  # (N, m)
    worst = float(d.min())
    if len(trajectory.t) < 2 or factor <= 1:
        return worst
    travel = np.linalg.norm(np.diff(pos, axis=0), axis=2)  # (N-1, m)
    near = np.minimum(d[:-1], d[1:]) < 2.0 * travel + 1e-4
    s = np.arange(1, factor) / factor * trajectory.dt
    for k in np.flatnonzero(near.any(axis=1)):
        q, v, a = trajectory.q[k], trajectory.v[k], trajectory.a[k]
        for sk in s:
            p = pts.positions_at(q + v * sk + 0.5 * a * sk * sk)
            worst = min(worst, float(still_distances(p, pts.radii, walls).min()))
    return worst


def still_distances(
    positions: np.ndarray, radii: np.ndarray, obstacles: Sequence[Obstacle]
) -> np.ndarray:
    """Signed distances (m) of points (m, (m, 3)) with ``radii`` (m, (m,)) to still obstacles.

    Shape (m, o): the walls' columns first, then the other obstacles' (the order of the
    planner's rows).
    """
    walls = [o for o in obstacles if isinstance(o, Wall)]
    others = [o for o in obstacles if not isinstance(o, Wall)]
    d = wall_distances(positions, radii, walls)
    return np.hstack([d, obstacle_distances(positions, radii, others)]) if others else d


def needed_clearance(
    pk: np.ndarray,
    pm: np.ndarray,
    obstacles: Sequence[Obstacle],
    radii: np.ndarray,
    margin: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The clearance (m) each knot (K+1, m, o) and mid-interval (K, m, o) sample asks for.

    ``margin``, plus the sag of the chords to the neighbouring samples around a rounded
    obstacle: a point whose two samples are ``c`` from an offset surface of curvature radius
    ``rho`` (the obstacle's :attr:`~avoidance.geometry.Obstacle.curvature_radius` plus the
    point's radius; 0 at a box's corner) passes ``sqrt((rho + c)^2 - h^2) - rho`` from it
    half-way, ``h`` half the chord. Zero for a wall. ``pk`` (K+1, m, 3) and ``pm`` (K, m, 3) are
    the points at the knots and mid-intervals (m), ``radii`` (m, (m,)) theirs.
    """
    rho = np.array([[o.curvature_radius + r for o in obstacles] for r in radii])
    base = rho.reshape(len(radii), len(obstacles)) + margin  # (m, o)
    first = np.linalg.norm(pm - pk[:-1], axis=-1)  # (K, m): knot k to mid k
    second = np.linalg.norm(pk[1:] - pm, axis=-1)  # mid k to knot k + 1
    h_knot = np.zeros(pk.shape[:2])
    h_knot[:-1] = 0.5 * first
    h_knot[1:] = np.maximum(h_knot[1:], 0.5 * second)
    return (
        margin + _sag(h_knot, base),
        margin + _sag(0.5 * np.maximum(first, second), base),
    )


def _sag(h: np.ndarray, base: np.ndarray) -> np.ndarray:
    """:func:`sag` of every point's ``h`` (..., m) against its obstacles' ``base`` (m, o)."""
    return sag(h[..., None], base)


def sag(h: np.ndarray, base: np.ndarray) -> np.ndarray:
    """``sqrt(base^2 + h^2) - base`` (m), elementwise (broadcast); an infinite ``base`` gives 0.

    The sag of a chord of half length ``h`` (m) round a surface of curvature radius ``base``.
    """
    h2 = h * h
    denominator = np.sqrt(base * base + h2) + base
    out = np.zeros(np.broadcast_shapes(h2.shape, np.shape(base)))
    return np.divide(h2, denominator, out=out, where=denominator > 0.0)
