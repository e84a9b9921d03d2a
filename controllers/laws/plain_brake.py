"""The plain brake: computed torque toward rest, clipped at the torque limits.

``tau = clip(M (-k v) + h, -limit, limit)`` (:func:`avoidance.stops.brake.plain_brake_torque`):
the law adversarial searches run from a start state to tell whether some controller can keep
the arm clear of an obstacle (``armguard falsify``), and the safety gate's first backup where
no path's stop holds (:mod:`controllers.online.single_step.gate`). It knows no obstacle and no joint
limit. ``controllers.run(scenario, "plain-brake")`` runs it; ``"observed-brake"`` runs it with the
on-line forms' disturbance observer (their default bandwidth and bound), the witness on a plant
that is not the model, where the plain brake compensates the model's gravity and the arm sinks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.stops.brake import plain_brake_torque
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["PlainBrake"]


class PlainBrake:
    """A simulation policy: the plain brake (the module docstring).

    Args:
        robot: The arm (its model, and its effort limits unless ``torque_limit`` is given).
        gain: ``k`` (1/s).
        torque_limit: The limits (N m), (nv,); default the model's effort limits.
        observer: A disturbance observer (:func:`controllers.online.observer.make_observer`)
            whose estimate corrects the model's bias torque, or None (the plain brake).
    """

    def __init__(
        self, robot: Robot, gain: float = 60.0, torque_limit=None, observer: Any = None
    ) -> None:
        self.robot, self.gain = robot, as_scalar("gain", gain, low=0.0, low_open=True)
        limit = robot.effort_limit if torque_limit is None else torque_limit
        self.limit = np.broadcast_to(np.asarray(limit, dtype=float), (robot.nv,)).copy()
        self.model, self.data = robot.model, robot.model.createData()
        self.observer = observer

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (N m), shape (nv,), at the state ``(q, v)``."""
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(self.model, self.data, q, v)
        if self.observer is not None:
            h = self.observer.correct(M, h, v, t)
        tau = plain_brake_torque(M, h, v, self.gain, self.limit)
        if self.observer is not None:
            self.observer.applied(tau)
        return tau
