"""The clearance of a planned trajectory, checked between the ticks too."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avoidance.geometry import Point, Wall
from avoidance.points import PointSet, wall_distances
from avoidance.trajectory import JointTrajectory
from robots.robot import Robot

__all__ = ["trajectory_clearance"]


def trajectory_clearance(
    robot: Robot,
    trajectory: JointTrajectory,
    walls: Sequence[Wall],
    points: Sequence[Point] | None = None,
    factor: int = 10,
) -> float:
    """Smallest signed distance (m) of ``points`` to ``walls`` along ``trajectory``.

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
    d = np.array([wall_distances(p, pts.radii, walls).min(axis=1) for p in pos])  # (N, m)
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
            worst = min(worst, float(wall_distances(p, pts.radii, walls).min()))
    return worst
