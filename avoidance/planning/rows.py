"""What ``"global-optimize"`` keeps clear: checked points, or the robot's bodies as capsules.

The sequential QP asks, at every knot and mid-interval sample, ``R`` distances at least the
clearance they need, linearised at the iterate: ``d + g (q - q_bar) >= needed``. Two sources of
those rows, one interface (:class:`PointRows`, :class:`CapsuleRows`):

- ``sample(qs)``: the distances (K, R) (m) at configurations ``qs`` (K, n) and what the chord
  sag needs of their motion;
- ``rows(qs)``: the same with the rows ``g`` (K, R, n) (m/rad);
- ``needed(knots, mids)``: the clearance (m) each knot (K+1, R) and mid-interval (K, R) asks
  for: the margin plus the sag of the chords around rounded obstacles
  (:func:`~avoidance.planning.clearance.needed_clearance`);
- ``clearance(trajectory, factor)``: the smallest distance (m) along a trajectory, checked
  ``factor`` times a tick where it is near.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from avoidance.collision.capsule_pairs import CapsulePairs
from avoidance.collision.selection import urdf_geometry
from avoidance.geometry import Obstacle, Point, Wall
from avoidance.planning.clearance import (
    needed_clearance,
    sag,
    still_distances,
    trajectory_clearance,
)
from avoidance.points import PointSet
from avoidance.trajectory import JointTrajectory
from robots.robot import Robot

__all__ = ["CapsuleRows", "PointRows", "RowsSideBySide", "obstacle_rows"]


class PointRows:
    """Every checked point against every (still) obstacle: ``R = m o`` rows a sample.

    Args:
        robot: The arm.
        points: The checked points.
        obstacles: Still obstacles, the walls first (the rows' order).
        margin: The planned clearance (m).
    """

    def __init__(
        self, robot: Robot, points: Sequence[Point], obstacles: Sequence[Obstacle], margin: float
    ) -> None:
        self.robot, self.margin = robot, margin
        self.points = PointSet(robot, points)
        self.walls = [o for o in obstacles if isinstance(o, Wall)]
        self.solids = [o for o in obstacles if not isinstance(o, Wall)]
        self.obstacles = self.walls + self.solids
        self.count = len(self.points) * len(self.obstacles)
        #: The largest point radius (m): the initial guess keeps the tool this much off too.
        self.radius = max(float(self.points.radii.max()), 0.0)

    def sample(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (K, R) (m) at ``qs`` and the points' positions (K, m, 3) (m)."""
        positions = np.array([self.points.positions_at(q) for q in qs])
        radii = self.points.radii
        d = np.array([still_distances(p, radii, self.obstacles).ravel() for p in positions])
        return d.reshape(len(qs), self.count), positions

    def rows(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows (K, R, n) (m/rad), distances (K, R) (m) and positions (K, m, 3) at ``qs``."""
        n = qs.shape[1]
        p = np.zeros((len(qs), len(self.points), 3))
        J = np.zeros((len(qs), len(self.points), 3, n))
        for k, q in enumerate(qs):
            p[k], J[k] = self.points.compute(q)
        g, dist = obstacle_rows(self.walls, self.solids, self.points.radii, p, J)
        return g.reshape(len(qs), self.count, n), dist.reshape(len(qs), self.count), p

    def needed(self, knots: np.ndarray, mids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The clearance (m) the knots (K+1, R) and mid-intervals (K, R) ask for."""
        need_k, need_m = needed_clearance(
            knots, mids, self.obstacles, self.points.radii, self.margin
        )
        return need_k.reshape(len(knots), -1), need_m.reshape(len(mids), -1)

    def clearance(self, trajectory: JointTrajectory, factor: int) -> float:
        """The smallest distance (m) along ``trajectory`` (:func:`trajectory_clearance`)."""
        points = self.points.points
        return trajectory_clearance(self.robot, trajectory, self.obstacles, points, factor)


class CapsuleRows:
    """Every body's capsule against every (still) obstacle, and against the others.

    The rows are :class:`~avoidance.collision.CapsulePairs`' (``R`` pairs): the distance
    between a capsule and an obstacle is smooth where the hulls' closest vertex jumps, which an
    SQP needs. The chord's sag: a point of a capsule moves at most as far as its farther
    moving end, and two capsules' distance is a point's against a capsule of both radii.

    Args:
        robot: The arm (its collision model).
        geometry: ``"collision"``/``"capsules"`` (every collision geometry) or their names.
        self_collision: The self-collision pairs too.
        obstacles: Still obstacles.
        margin: The planned clearance (m).
    """

    def __init__(
        self,
        robot: Robot,
        geometry: Any,
        self_collision: bool,
        obstacles: Sequence[Obstacle],
        margin: float,
    ) -> None:
        self.robot, self.margin, self.obstacles = robot, margin, list(obstacles)
        geometry = urdf_geometry(geometry)
        pairs = CapsulePairs(robot, self.obstacles, geometry, self_collision=self_collision)
        pairs.reach = np.inf  # every pair exact: the plan is off-line
        self.pairs, self.count = pairs, pairs.count
        self.radius = float(pairs.radii.max()) if len(pairs.radii) else 0.0
        first, second, own = pairs.first, pairs.second, pairs.own
        other = np.where(own, pairs.radii[second % len(pairs.radii)], 0.0)
        curvature = np.array(
            [
                np.inf if own[p] else self.obstacles[second[p]].curvature_radius
                for p in range(self.count)
            ]
        )
        rho = np.where(own, pairs.radii[first] + other, curvature + pairs.radii[first])
        self._base = rho + margin  # (R,)

    def _terms(self, qs: np.ndarray, rows: bool):
        n, C = self.robot.nv, len(self.pairs.capsules)
        d, ends = np.empty((len(qs), self.count)), np.empty((len(qs), C, 2, 3))
        g = np.empty((len(qs), self.count, n)) if rows else None
        zero = np.zeros(n)
        for k, q in enumerate(qs):
            terms = self.pairs.terms(q, zero)
            d[k], ends[k] = terms.d, self.pairs.ends
            if rows:
                g[k] = terms.rows
        return d, g, ends

    def sample(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (K, R) (m) at ``qs`` and the capsules' ends (K, C, 2, 3) (m)."""
        d, _, ends = self._terms(qs, False)
        return d, ends

    def rows(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows (K, R, n) (m/rad), distances (K, R) (m) and the ends at ``qs``."""
        d, g, ends = self._terms(qs, True)
        return g, d, ends

    def _reach(self, travel: np.ndarray) -> np.ndarray:
        """Per pair, how far (m) its two sides move apart at most: (..., C) -> (..., R)."""
        p = self.pairs
        out = travel[..., p.first].copy()
        mine = np.flatnonzero(p.own)
        out[..., mine] += travel[..., p.second[mine]]
        return out

    def needed(self, knots: np.ndarray, mids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The clearance (m) the knots (K+1, R) and mid-intervals (K, R) ask for."""
        first = np.linalg.norm(mids - knots[:-1], axis=-1).max(axis=-1)  # (K, C)
        second = np.linalg.norm(knots[1:] - mids, axis=-1).max(axis=-1)
        h_knot = np.zeros(knots.shape[:2])
        h_knot[:-1] = 0.5 * first
        h_knot[1:] = np.maximum(h_knot[1:], 0.5 * second)
        h_mid = 0.5 * np.maximum(first, second)
        base = self._base
        return (
            self.margin + sag(self._reach(h_knot), base),
            self.margin + sag(self._reach(h_mid), base),
        )

    def clearance(self, trajectory: JointTrajectory, factor: int) -> float:
        """The smallest distance (m) along ``trajectory``, checked ``factor`` times a tick.

        Every tick, and ``factor`` times a tick where a pair is within twice its travel (plus
        0.1 mm) of contact.
        """
        if not self.count:
            return float("inf")
        d, ends = self.sample(trajectory.q)
        worst = float(d.min())
        if len(trajectory.t) < 2 or factor <= 1:
            return worst
        travel = self._reach(np.linalg.norm(np.diff(ends, axis=0), axis=-1).max(axis=-1))
        near = np.minimum(d[:-1], d[1:]) < 2.0 * travel + 1e-4
        s = np.arange(1, factor) / factor * trajectory.dt
        for k in np.flatnonzero(near.any(axis=1)):
            q, v, a = trajectory.q[k], trajectory.v[k], trajectory.a[k]
            between = np.array([q + v * sk + 0.5 * a * sk * sk for sk in s])
            worst = min(worst, float(self.sample(between)[0].min()))
        return worst


class RowsSideBySide:
    """The checked points' rows and the capsules' rows in one plan, the points' first.

    What ``plan(..., points=, geometry=)`` keeps clear when both are given.

    Args:
        points: The points' rows (:class:`PointRows`).
        capsules: The capsules' rows (:class:`CapsuleRows`).
    """

    def __init__(self, points: PointRows, capsules: CapsuleRows) -> None:
        self.parts = (points, capsules)
        self.count = points.count + capsules.count
        self.radius = max(points.radius, capsules.radius)
        self._split = points.count

    def sample(self, qs: np.ndarray) -> tuple[np.ndarray, tuple]:
        """Distances (K, R) (m) at ``qs`` and each part's positions."""
        (d1, w1), (d2, w2) = (part.sample(qs) for part in self.parts)
        return np.concatenate([d1, d2], axis=1), (w1, w2)

    def rows(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple]:
        """Rows (K, R, n) (m/rad), distances (K, R) (m) and each part's positions at ``qs``."""
        (g1, d1, w1), (g2, d2, w2) = (part.rows(qs) for part in self.parts)
        return np.concatenate([g1, g2], axis=1), np.concatenate([d1, d2], axis=1), (w1, w2)

    def needed(self, knots: tuple, mids: tuple) -> tuple[np.ndarray, np.ndarray]:
        """The clearance (m) the knots (K+1, R) and mid-intervals (K, R) ask for."""
        (k1, m1), (k2, m2) = (
            part.needed(k, m) for part, k, m in zip(self.parts, knots, mids, strict=True)
        )
        return np.concatenate([k1, k2], axis=1), np.concatenate([m1, m2], axis=1)

    def clearance(self, trajectory: JointTrajectory, factor: int) -> float:
        """The smallest distance (m) along ``trajectory`` of either part."""
        return min(part.clearance(trajectory, factor) for part in self.parts)


def obstacle_rows(
    walls: Sequence[Wall],
    solids: Sequence[Obstacle],
    radii: np.ndarray,
    pts_p: np.ndarray,
    pts_J: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``g`` (K, m, o, n) and distances (K, m, o) of the obstacle rows.

    ``o`` runs over the walls, then the spheres and solids, which stand still; a solid's row is
    its distance's gradient at the point, ``g = grad d^T J``. ``pts_p`` (K, m, 3) and ``pts_J``
    (K, m, 3, n) are the points' positions (m) and Jacobians, ``radii`` (m, (m,)) theirs.
    """
    normals = np.array([w.normal for w in walls]).reshape(-1, 3)
    offsets = np.array([w.offset for w in walls]).reshape(-1)
    g = np.einsum("wc,kmcn->kmwn", normals, pts_J)
    dist = np.einsum("wc,kmc->kmw", normals, pts_p) - offsets - radii[:, None]
    if not solids:
        return g, dist
    still = np.zeros(len(pts_p))
    fields = [solid.distance_field(pts_p, still) for solid in solids]
    g_s = np.stack([np.einsum("kmc,kmcn->kmn", grad, pts_J) for _, grad in fields], axis=2)
    d_s = np.stack([d - radii for d, _ in fields], axis=2)
    return np.concatenate([g, g_s], axis=2), np.concatenate([dist, d_s], axis=2)
