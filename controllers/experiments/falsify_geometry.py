"""Falsification in cells whose shapes are the URDF's collision geometry (hulls or capsules).

:mod:`~controllers.experiments.falsify` places its adversarial wall past where the plain brake
brings the checked points closest, and scores a case by their clearance. In a cell that keeps
the robot's collision geometry clear (``geometry=``), the same is done with the geometry: the
wall goes past the brake's closest approach of any geometry's points toward it (a convex
shape's distance to a plane is its nearest vertex's), and a case scores the geometry's own
clearance to every obstacle (and to its other links, with self-collision) at every tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.collision import CollisionPairs, urdf_geometry
from avoidance.collision.robot_geometry import RobotGeometry
from avoidance.collision.twins import shape_points

__all__ = ["geometry_clearance", "nearest_along"]


def nearest_along(robot: Any, geometry: Any, q_rows: np.ndarray, normal: np.ndarray) -> float:
    """The lowest ``normal . x`` (m) of any point of the geometry over the states ``q_rows``.

    The URDF's collision geometries (``geometry``: a scenario's ``geometry=``; capsules stand for
    what they hold), each as the points whose hull holds it, on its moving link.
    """
    shapes = RobotGeometry(robot, urdf_geometry(geometry), per_link=False)
    moving = [g for g in range(len(shapes)) if shapes.joints[g] != 0]
    local = [shape_points(shapes.shapes[g]) for g in moving]
    data = robot.model.createData()
    low = np.inf
    for q in q_rows:
        pin.forwardKinematics(robot.model, data, q)
        R, p = shapes.placed(data)
        for g, points in zip(moving, local, strict=True):
            low = min(low, float(((points @ R[g].T + p[g]) @ normal).min()))
    return low


def geometry_clearance(robot: Any, case: Any, q_rows: np.ndarray, times: np.ndarray) -> float:
    """The geometry's lowest clearance (m) over every state of a run of the scenario ``case``.

    Coal's distance of every URDF collision geometry to every obstacle (and of the
    self-collision pairs, if the case keeps them), at every state, not one in five as the
    run's own figures take it.
    """
    pairs = CollisionPairs(
        robot,
        case.walls,
        urdf_geometry(case.geometry),
        self_collision=case.self_collision,
        reach=1e9,
        per_link=False,
    )
    zero = np.zeros(robot.nv)
    return min(float(pairs.terms(q, zero, t).d.min()) for q, t in zip(q_rows, times, strict=True))
