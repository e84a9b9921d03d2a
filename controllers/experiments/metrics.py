"""Figures of merit of a run, computed from the recorded ticks.

- ``max_penetration`` (m, >= 0): how far any checked point went past a wall, over the whole run.
- ``min_clearance`` (m): the smallest signed distance of a checked point to a wall.
- ``max_deviation`` (m): the largest distance of the tool from the wall-clipped reference
  during the path (after the hold); with ``task_axes``, only along those axes (a redundant task
  leaves the others free).
- ``rms_tracking_error`` (m): the RMS of that distance during the path.
- ``peak_torque`` (N m): the largest joint torque magnitude over the whole run, and
  ``peak_torque_path`` during the path only (the approach from q = 0 to the path start is a
  step of the reference and needs far more).

Distances are sampled at every control tick, moving obstacles at the tick's time.

A scenario with the URDF's collision geometry adds (:func:`geometry_metrics`, recomputed by
:class:`~avoidance.collision.CollisionPairs` on each geometry of its own, exact at every 5th
tick): ``min_geometry_clearance`` (m), the smallest distance of any geometry to an obstacle
(or, with self-collision, to another link), and ``max_geometry_penetration`` (m, >= 0); one
with a tool orientation adds ``max_orientation_error`` (rad), the largest weighted error
during the path.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.collision import CollisionPairs, urdf_geometry
from avoidance.geometry import Obstacle, Point
from avoidance.paths import Path
from avoidance.points import point_clearances
from avoidance.terms.orientation import orientation_error
from controllers.simulation import SimulationResult
from robots.robot import Robot

__all__ = ["compute_metrics", "geometry_metrics", "point_clearances"]


def compute_metrics(
    robot: Robot,
    result: SimulationResult,
    walls: Sequence[Obstacle],
    points: Sequence[Point] | None,
    clipped_reference: Path,
    path_window: tuple[float, float],
    task_axes: Sequence[int] | None = None,
) -> dict[str, float]:
    """The figures of merit of ``result`` (see the module docstring)."""
    clear = point_clearances(robot, result.q, walls, points, result.t)
    min_clear = float(clear.min()) if clear.size else float("inf")
    t0, t1 = path_window
    in_path = (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)
    target = np.array([clipped_reference.position(t) for t in result.t[in_path]]).reshape(-1, 3)
    diff = result.ee[in_path] - target
    if task_axes is not None and diff.size:
        diff = diff[:, list(task_axes)]
    err = np.linalg.norm(diff, axis=1)
    return {
        "max_penetration": max(0.0, -min_clear),
        "min_clearance": min_clear,
        "max_deviation": float(err.max()) if err.size else 0.0,
        "rms_tracking_error": float(np.sqrt(np.mean(err**2))) if err.size else 0.0,
        "peak_torque": float(np.abs(result.tau).max()) if result.tau.size else 0.0,
        "peak_torque_path": float(np.abs(result.tau[in_path]).max()) if err.size else 0.0,
    }


def geometry_metrics(
    robot: Robot,
    result: SimulationResult,
    obstacles: Sequence[Obstacle],
    geometry: Any,
    self_collision: bool,
    orientation: Any,
    path_window: tuple[float, float],
) -> dict[str, float]:
    """The collision geometry's and the tool orientation's figures (the module docstring)."""
    out: dict[str, float] = {}
    if geometry is not None:
        check = CollisionPairs(
            robot,
            obstacles,
            urdf_geometry(geometry),
            self_collision=self_collision,
            reach=1e9,
            per_link=False,
        )
        zero = np.zeros(robot.nv)
        ticks = range(0, len(result.t), 5)
        closest = min(float(check.terms(result.q[k], zero, result.t[k]).d.min()) for k in ticks)
        out.update(min_geometry_clearance=closest, max_geometry_penetration=max(0.0, -closest))
    if orientation is not None:
        t0, t1 = path_window
        fid = robot.frame_id(robot.ee_frame)
        data = robot.model.createData()
        worst = 0.0
        for t, q in zip(result.t, result.q, strict=True):
            if t0 - 1e-12 <= t <= t1 + 1e-12:
                pin.framesForwardKinematics(robot.model, data, q)
                e = orientation_error(data.oMf[fid].rotation, orientation.at(t))
                worst = max(worst, float(np.sqrt(orientation.weights**2 @ (e * e))))
        out["max_orientation_error"] = worst
    return out
