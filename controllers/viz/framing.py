"""How a recorded run is framed for playback: its keyframes, the scene's root and the camera.

:func:`keyframes` picks the recorded ticks shown at ``fps`` keyframes per simulated second.
:func:`framing` turns the scene so that gravity points down the screen (the planar arm, whose
gravity is world -y, is shown in its vertical plane), shifts it so that the middle of the
motion sits at the origin, where the camera looks, and places the camera: square on the plane
of a planar motion, else a three-quarter view.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["Framing", "framing", "keyframes", "rotation_between", "wall_axes"]


@dataclass(frozen=True)
class Framing:
    """Where the scene sits in meshcat's world, and where the camera looks from.

    Attributes:
        span: The motion's extent (m): the diagonal of the box holding it, at least 0.2.
        root_transform: Placement of the robot's world in meshcat's world (4 x 4).
        plane_normal: The normal of a planar motion's plane (robot world, (3,)), or None.
        camera: The camera's position (meshcat world, m), (3,).
    """

    span: float
    root_transform: np.ndarray
    plane_normal: np.ndarray | None
    camera: np.ndarray

    @property
    def planar(self) -> bool:
        """Whether the motion lies in a plane (the camera looks square on to it)."""
        return self.plane_normal is not None

    @property
    def centre(self) -> np.ndarray:
        """The robot world's point at meshcat's origin (m), (3,)."""
        return -self.root_transform[:3, :3].T @ self.root_transform[:3, 3]


def keyframes(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """The recorded ticks shown at ``fps`` per second of ``t`` (s), and their times from t[0].

    Raises:
        InvalidParameter: an empty recording.
    """
    if t.size < 1:
        raise InvalidParameter("result", "an empty recording", "at least one tick")
    count = math.floor((t[-1] - t[0]) * fps + 1e-9) + 1
    wanted = t[0] + np.arange(count) / fps
    ticks = np.unique(np.clip(np.searchsorted(t, wanted - 1e-12), 0, t.size - 1))
    return ticks, t[ticks] - t[0]


def framing(robot: Robot, q: np.ndarray, extra: Sequence[np.ndarray]) -> Framing:
    """The framing of the configurations ``q`` (rad, (F, nq)) and ``extra`` points (m, (k, 3))."""
    model, data = robot.model, robot.model.createData()
    joints = []
    for qk in q:
        pin.forwardKinematics(model, data, qk)
        joints.append([m.translation.copy() for m in data.oMi])
    joints = np.asarray(joints).reshape(-1, 3)
    cloud = np.vstack([joints, *extra])
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    centre = 0.5 * (lo + hi)
    span = max(float(np.linalg.norm(hi - lo)), 0.2)
    up = -np.asarray(model.gravity.linear, dtype=float)
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 0 else np.array([0.0, 0.0, 1.0])
    R = rotation_between(up, np.array([0.0, 0.0, 1.0]))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = -R @ centre
    spread = np.linalg.svd(joints - joints.mean(axis=0), compute_uv=True)
    normal = spread[2][-1]
    planar = spread[1][-1] < 1e-6 * max(spread[1][0], 1e-12)
    if planar:
        view = R @ normal
        if view[1] > 0:  # look from the side that keeps the motion's x to the right
            view = -view
    else:
        view = np.array([1.0, -1.4, 0.8])
    camera = 1.2 * span * view / np.linalg.norm(view)
    return Framing(span, T, normal if planar else None, camera)


def wall_axes(normal: np.ndarray, plane_normal: np.ndarray | None) -> np.ndarray:
    """Axes of a wall's slab: x along the wall normal, z along the motion plane's normal."""
    x = normal / np.linalg.norm(normal)
    z = np.array([0.0, 0.0, 1.0]) if plane_normal is None else np.asarray(plane_normal, float)
    z = z - (z @ x) * x
    if np.linalg.norm(z) < 1e-6:  # the wall is parallel to the plane: any z across it
        z = np.cross(x, [1.0, 0.0, 0.0]) if abs(x[0]) < 0.9 else np.cross(x, [0.0, 1.0, 0.0])
    z = z / np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b`` (3 x 3)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    c = float(a @ b)
    if c > 1.0 - 1e-12:
        return np.eye(3)
    if c < -1.0 + 1e-12:  # half turn about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        return pin.AngleAxis(math.pi, axis / np.linalg.norm(axis)).matrix()
    return pin.Quaternion.FromTwoVectors(a, b).matrix()
