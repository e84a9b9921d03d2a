"""Obstacles of every kind placed near a point of the arm, for the collision tests."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance import Box, Capsule, ConvexMesh, Cylinder, Sphere, Wall

__all__ = ["obstacle_below"]


def _sway(t: float) -> np.ndarray:
    return np.array([0.04 * np.sin(2.0 * t), 0.03 * t, -0.02 * np.cos(3.0 * t)])


def obstacle_below(kind: str, near: np.ndarray, moving: bool = False):
    """An obstacle of ``kind`` some centimetres below the point ``near``, moving or not."""
    motion = _sway if moving else None
    c = near + np.array([0.0, 0.0, -0.12])
    if kind == "wall":
        n = np.array([0.0, 0.3, 1.0]) / np.hypot(0.3, 1.0)
        if moving:
            return Wall(n, lambda t: float(n @ c + 0.02 * np.sin(t)))
        return Wall(n, float(n @ c))
    if kind == "sphere":
        return Sphere((lambda t: c + _sway(t)) if moving else c, 0.05)
    if kind == "box":
        return Box(c, (0.06, 0.04, 0.03), pin.utils.rpyToMatrix(0.2, 0.1, 0.7), motion=motion)
    if kind == "capsule":
        return Capsule(c - np.r_[0.1, 0.02, 0.0], c + np.r_[0.1, 0.0, 0.03], 0.03, motion=motion)
    if kind == "cylinder":
        return Cylinder(c, (1.0, 0.2, 0.1), 0.04, 0.1, motion=motion)
    vertices = np.random.default_rng(4).normal(scale=0.04, size=(25, 3)) + c
    return ConvexMesh(vertices, motion=motion)
