"""Positions and Jacobians of the robot points kept clear, and their distances to walls.

:class:`PointSet` resolves the points' frames once and fills preallocated arrays from a
Pinocchio ``data`` on which kinematics and joint Jacobians have been computed, so planners and
the control tick share one implementation. A point at offset ``r`` (world axes) from its frame's
origin moves with ``v + w x r``: its Jacobian is ``J_v - [r]x J_w`` (tested by finite differences).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from avoidance.geometry import Obstacle, Point, Wall, tool_point
from robots.robot import Robot

__all__ = ["PointSet", "obstacle_distances", "point_clearances", "wall_distances"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class PointSet:
    """Robot points resolved against one model.

    Args:
        robot: The robot whose frames the points name.
        points: The points; None means the tool point (the thesis's choice).

    Attributes:
        points: The points, in order.
        positions: World positions (m), shape (m, 3), filled by :meth:`update`.
        jacobians: Translational Jacobians in world axes, shape (m, 3, nv).
        radii: The points' radii (m), shape (m,).
    """

    def __init__(self, robot: Robot, points: Sequence[Point] | None = None) -> None:
        self.points = list(points) if points is not None else [tool_point(robot)]
        self.frame_ids = [robot.frame_id(p.frame) for p in self.points]
        self.offsets = np.array([p.offset for p in self.points], dtype=float).reshape(-1, 3)
        self.radii = np.array([p.radius for p in self.points], dtype=float)
        m, nv = len(self.points), robot.nv
        self.positions = np.zeros((m, 3))
        self.jacobians = np.zeros((m, 3, nv))
        self._has_offset = np.any(self.offsets != 0.0, axis=1)
        self._model = robot.model
        self._data = robot.model.createData()

    def __len__(self) -> int:
        return len(self.points)

    def update(self, data: pin.Data) -> None:
        """Fill :attr:`positions` and :attr:`jacobians` from ``data``.

        ``data`` must hold the joint placements and joint Jacobians of the current
        configuration (``pinocchio.computeJointJacobians`` and
        ``pinocchio.updateFramePlacements``).
        """
        model = self._model
        for i, fid in enumerate(self.frame_ids):
            placement = data.oMf[fid]
            J6 = pin.getFrameJacobian(model, data, fid, _LWA)
            J = self.jacobians[i]
            J[:] = J6[:3]
            if self._has_offset[i]:
                r = placement.rotation @ self.offsets[i]
                self.positions[i] = placement.translation + r
                # v_p = v + w x r = J_v qd - r x (J_w qd); r x M row by row:
                Jw = J6[3:]
                J[0] -= r[1] * Jw[2] - r[2] * Jw[1]
                J[1] -= r[2] * Jw[0] - r[0] * Jw[2]
                J[2] -= r[0] * Jw[1] - r[1] * Jw[0]
            else:
                self.positions[i] = placement.translation

    def bias_accelerations(self, data: pin.Data, out: np.ndarray | None = None) -> np.ndarray:
        """Point accelerations at zero joint acceleration, ``Jdot v`` (m/s^2), shape (m, 3).

        ``data`` must hold ``pinocchio.forwardKinematics(model, data, q, v, 0)``. A point at
        world offset ``r`` from its frame accelerates with ``a_o + alpha x r + w x (w x r)``
        (classical accelerations; tested by finite differences).
        """
        model = self._model
        out = np.empty((len(self.points), 3)) if out is None else out
        for i, fid in enumerate(self.frame_ids):
            acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA)
            out[i] = acc.linear
            if self._has_offset[i]:
                placement = pin.updateFramePlacement(model, data, fid)
                r = placement.rotation @ self.offsets[i]
                w = pin.getFrameVelocity(model, data, fid, _LWA).angular
                out[i] += np.cross(acc.angular, r) + np.cross(w, np.cross(w, r))
        return out

    def compute(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run the kinematics at ``q`` on an internal data; returns (positions, jacobians).

        The arrays returned are this object's buffers (overwritten by the next call).
        """
        pin.computeJointJacobians(self._model, self._data, q)
        pin.updateFramePlacements(self._model, self._data)
        self.update(self._data)
        return self.positions, self.jacobians

    def positions_at(self, q: np.ndarray) -> np.ndarray:
        """World positions (m) of the points at ``q``, shape (m, 3) (kinematics only)."""
        model, data = self._model, self._data
        pin.forwardKinematics(model, data, q)
        out = np.empty((len(self.points), 3))
        for i, fid in enumerate(self.frame_ids):
            placement = pin.updateFramePlacement(model, data, fid)
            out[i] = placement.translation + placement.rotation @ self.offsets[i]
        return out


def wall_distances(positions: np.ndarray, radii: np.ndarray, walls: Sequence[Wall]) -> np.ndarray:
    """Signed distances (m) of every point to every wall, shape (m, w); negative inside."""
    if not walls:
        return np.zeros((len(positions), 0))
    normals = np.array([w.normal for w in walls])
    offsets = np.array([w.offset for w in walls])
    return positions @ normals.T - offsets[None, :] - radii[:, None]


def obstacle_distances(
    positions: np.ndarray, radii: np.ndarray, obstacles: Sequence[Obstacle], t: float = 0.0
) -> np.ndarray:
    """Signed distances (m) of every point to every obstacle at time ``t`` (s), shape (m, o)."""
    out = np.zeros((len(positions), len(obstacles)))
    for j, obstacle in enumerate(obstacles):
        out[:, j] = obstacle.distance(positions, t=t) - radii
    return out


def point_clearances(
    robot: Robot,
    q: np.ndarray,
    walls: Sequence[Obstacle],
    points: Sequence[Point] | None,
    t: np.ndarray | None = None,
) -> np.ndarray:
    """Signed distances (m) of every point to every obstacle at every row of ``q``: (N, m, o).

    ``t`` (s, shape (N,)) places moving obstacles; default 0 for every row.
    """
    pts = PointSet(robot, points)
    out = np.zeros((len(q), len(pts), len(walls)))
    for k, qk in enumerate(q):
        out[k] = obstacle_distances(
            pts.positions_at(qk), pts.radii, walls, 0.0 if t is None else float(t[k])
        )
    return out
