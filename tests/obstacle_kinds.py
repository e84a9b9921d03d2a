"""Obstacles of every kind placed near a point of the arm, for the collision tests."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from avoidance import Box, Capsule, ConvexMesh, Cylinder, Sphere, Wall
from avoidance.turns import Swing

__all__ = ["SOLID_KINDS", "obstacle_below", "turned"]

#: The kinds that can turn (a wall and a ball look the same turned).
SOLID_KINDS = ("box", "capsule", "cylinder", "mesh")


def _sway(t: float) -> np.ndarray:
    return np.array([0.04 * np.sin(2.0 * t), 0.03 * t, -0.02 * np.cos(3.0 * t)])


def turned(moving: bool | str) -> dict:
    """The keywords of a solid's turn when ``moving`` is ``"turning"`` (a swing of 0.5 rad)."""
    if moving == "turning":
        return dict(turn=Swing((0.3, 1.0, -0.2), 0.5, 1.7, phase=0.4))
    return {}


def obstacle_below(kind: str, near: np.ndarray, moving: bool | str = False):
    """An obstacle of ``kind`` some centimetres below the point ``near``.

    ``moving``: False (still), True (translating) or ``"turning"`` (translating and swinging
    about its centre: a solid kind only).
    """
    motion = _sway if moving else None
    if moving == "turning" and kind not in SOLID_KINDS:
        raise ValueError(f"a {kind} does not turn")
    c = near + np.array([0.0, 0.0, -0.12])
    if kind == "wall":
        n = np.array([0.0, 0.3, 1.0]) / np.hypot(0.3, 1.0)
        if moving:
            return Wall(n, lambda t: float(n @ c + 0.02 * np.sin(t)))
        return Wall(n, float(n @ c))
    if kind == "sphere":
        return Sphere((lambda t: c + _sway(t)) if moving else c, 0.05)
    if kind == "box":
        turn = pin.utils.rpyToMatrix(0.2, 0.1, 0.7)
        return Box(c, (0.06, 0.04, 0.03), turn, motion=motion, **turned(moving))
    if kind == "capsule":
        a, b = c - np.r_[0.1, 0.02, 0.0], c + np.r_[0.1, 0.0, 0.03]
        return Capsule(a, b, 0.03, motion=motion, **turned(moving))
    if kind == "cylinder":
        return Cylinder(c, (1.0, 0.2, 0.1), 0.04, 0.1, motion=motion, **turned(moving))
    vertices = np.random.default_rng(4).normal(scale=0.04, size=(25, 3)) + c
    return ConvexMesh(vertices, motion=motion, **turned(moving))
