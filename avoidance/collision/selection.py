"""Which collision geometry a controller keeps clear, and the kinematic facts about it.

- :func:`select_geometry`: the robot's collision geometry objects that ``geometry=`` names;
- :func:`joint_supports`: which velocity columns move each joint's body;
- :func:`srdf_link_pairs`: the self-collision pairs the robot's SRDF leaves enabled;
- :func:`as_transform`: a placement as coal takes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import coal
import numpy as np

from robots.errors import InvalidParameter

__all__ = ["as_transform", "joint_supports", "select_geometry", "srdf_link_pairs", "urdf_geometry"]


def urdf_geometry(geometry: Any) -> Any:
    """The URDF geometry a controller's ``geometry=`` keeps clear: ``"capsules"`` holds all of it.

    What an independent check of a run measures (the geometry itself, not its capsules).
    """
    return "collision" if isinstance(geometry, str) and geometry == "capsules" else geometry


def select_geometry(robot: Any, geometry: str | Sequence[str]) -> list:
    """The robot's collision geometry objects that ``geometry`` names."""
    gm = getattr(robot, "collision_model", None)
    if gm is None or gm.ngeoms == 0:
        raise InvalidParameter("geometry", geometry, "a robot with collision geometry")
    objects = list(gm.geometryObjects)
    if isinstance(geometry, str):
        if geometry != "collision":
            raise InvalidParameter(
                "geometry", geometry, '"collision" or a list of names (controllers: "capsules" too)'
            )
        return objects
    known = {g.name: g for g in objects}
    for name in geometry:
        if name not in known:
            raise InvalidParameter("geometry", name, f"one of {sorted(known)}")
    return [known[name] for name in geometry]


def joint_supports(model: Any) -> np.ndarray:
    """``S[j, c]`` 1.0 where velocity column ``c`` moves joint ``j``'s body (joint 0: none)."""
    S = np.zeros((model.njoints, model.nv))
    for j in range(1, model.njoints):
        k = j
        while k > 0:
            jm = model.joints[k]
            S[j, jm.idx_v : jm.idx_v + jm.nv] = 1.0
            k = model.parents[k]
    return S


def as_transform(T: Any) -> Any:
    """``T`` as a ``coal.Transform3s`` (a ``pinocchio.SE3`` converted)."""
    return T if isinstance(T, coal.Transform3s) else coal.Transform3s(T.rotation, T.translation)


def srdf_link_pairs(robot: Any) -> set[tuple[int, int]] | None:
    """The (joint, joint) pairs the robot's collision model ships, or None if it ships none.

    example-robot-data's loaders add every pair and remove the ones the robot's SRDF disables.
    """
    gm = robot.collision_model
    if gm is None or len(gm.collisionPairs) == 0:
        return None
    joints = [g.parentJoint for g in gm.geometryObjects]
    return {
        (min(joints[p.first], joints[p.second]), max(joints[p.first], joints[p.second]))
        for p in gm.collisionPairs
    }
