"""The robot's collision geometries as coal shapes fixed to its joints, and their self pairs.

:class:`RobotGeometry` takes the URDF's collision geometries (every one, or those named), one
convex hull per link by default (the Panda's hand and its eight finger boxes are one hull),
each with a bounding ball fixed to its link for the broad phase, and places them in the world
from a ``pinocchio.Data``'s joint placements. :func:`self_collision_pairs` chooses which of
them are kept clear of each other (see :mod:`avoidance.collision.pairs`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from avoidance.collision.selection import as_transform, select_geometry, srdf_link_pairs
from avoidance.collision.twins import bounding_ball, link_hull, robot_shape

__all__ = ["RobotGeometry", "self_collision_pairs"]


class RobotGeometry:
    """The robot's collision geometries as coal shapes, each fixed to a joint.

    Args:
        robot: The arm (its ``collision_model`` is read).
        geometry: ``"collision"`` (every collision geometry) or a list of their names.
        per_link: One convex hull of all of a link's geometries; False: each on its own.

    Attributes:
        names: Each geometry's name (a link's hull: its first geometry's, ``"+k"`` more).
        joints: Each one's parent joint, (G,).
        placements: Each one's placement in its joint's frame (``pinocchio.SE3``).
        shapes: Each one's coal shape.
        balls: Each one's bounding ball in its joint's frame: centre (m) and radius, (G, 4).

    Raises:
        InvalidParameter: no collision model, or an unknown geometry name.
    """

    def __init__(
        self, robot: Any, geometry: str | Sequence[str] = "collision", per_link: bool = True
    ) -> None:
        objects = select_geometry(robot, geometry)
        if per_link:
            self._merge(objects)
        else:
            self.names = [g.name for g in objects]
            self.joints = np.array([g.parentJoint for g in objects])
            self.placements = [g.placement for g in objects]
            self.shapes = [robot_shape(g.geometry) for g in objects]
        self.balls = np.array([bounding_ball(s) for s in self.shapes])  # (G, 4)
        self._placement_R = np.array([g.rotation for g in self.placements]).reshape(-1, 3, 3)
        self._placement_p = np.array([g.translation for g in self.placements]).reshape(-1, 3)
        self._moving_joints = sorted({int(j) for j in self.joints})
        self._joint_R = np.tile(np.eye(3), (robot.model.njoints, 1, 1))
        self._joint_p = np.zeros((robot.model.njoints, 3))

    def _merge(self, objects: list) -> None:
        """One geometry per link: the hull of its geometries, named after the first."""
        joints = sorted({int(g.parentJoint) for g in objects})
        groups = [[g for g in objects if g.parentJoint == j] for j in joints]
        self.names = [
            group[0].name if len(group) == 1 else f"{group[0].name}+{len(group) - 1}"
            for group in groups
        ]
        self.joints = np.array(joints)
        self.placements = [pin.SE3.Identity() for _ in joints]
        self.shapes = [
            link_hull([g.geometry for g in group], [g.placement for g in group]) for group in groups
        ]

    def __len__(self) -> int:
        return len(self.names)

    def placed(self, data: Any) -> tuple[np.ndarray, np.ndarray]:
        """Each geometry's world rotation (G, 3, 3) and position (G, 3) (m) from ``data.oMi``."""
        Rj, pj = self._joint_R, self._joint_p
        for j in self._moving_joints:
            M = data.oMi[j]
            Rj[j], pj[j] = M.rotation, M.translation
        Rg, pg = Rj[self.joints], pj[self.joints]
        R = np.matmul(Rg, self._placement_R)
        return R, np.einsum("gij,gj->gi", Rg, self._placement_p) + pg

    def frames(self, model: pin.Model, data: Any, q: np.ndarray) -> list[pin.SE3]:
        """Each geometry's world placement at ``q`` (rad; forward kinematics done here)."""
        pin.forwardKinematics(model, data, q)
        return [data.oMi[int(j)] * p for j, p in zip(self.joints, self.placements, strict=True)]


def self_collision_pairs(
    robot: Any, geometry: RobotGeometry, request: coal.DistanceRequest
) -> tuple[list[tuple[int, int]], str]:
    """The geometry pairs kept clear of each other, and where they come from.

    Pairs on joints that are neither the same nor parent and child, apart at the home
    configuration (``pinocchio.neutral``); where the robot ships an SRDF, only those on the link
    pairs it leaves enabled. Returns the pairs (indices into ``geometry``) and ``"srdf"`` or
    ``"neutral"``.
    """
    model = robot.model
    parents = model.parents
    frames = geometry.frames(model, model.createData(), pin.neutral(model))
    enabled = srdf_link_pairs(robot)
    out = []
    for i in range(len(geometry)):
        for k in range(i + 1, len(geometry)):
            a, b = int(geometry.joints[i]), int(geometry.joints[k])
            if a == b or parents[a] == b or parents[b] == a:
                continue
            if enabled is not None and (min(a, b), max(a, b)) not in enabled:
                continue
            T1, T2 = as_transform(frames[i]), as_transform(frames[k])
            s1, s2 = geometry.shapes[i], geometry.shapes[k]
            if coal.distance(s1, T1, s2, T2, request, coal.DistanceResult()) > 0.0:
                out.append((i, k))
    return out, "neutral" if enabled is None else "srdf"
