"""The thesis's local (on-line) law, the baseline of :class:`~controllers.LocalAvoidance`.

SPEC 5.3, its canonical reconstruction: every update step ``step`` (10 ms in the thesis) the
current Cartesian reference is clipped to the walls, ``x_d = Pi(x_ref(t))`` (the tool point slides
along the wall), ``theta_d = IK(x_d)`` on the current branch, and the joint velocity and
acceleration references are backward differences over the step, held until the next update (the
law is causal: it never looks ahead). Computed torque tracks them at every control tick.

Its error and penetration grow with the update step (SPEC 8's sweep), which is what the
thesis's conclusion on the step size points to.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from avoidance.geometry import Wall
from avoidance.joint_reference import default_branch, solve_ik
from avoidance.paths import Clipped, Path
from controllers.laws.computed_torque import ComputedTorque
from robots.errors import InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["ThesisLocal"]


class ThesisLocal:
    """The thesis-style local law as a simulation policy ``policy(t, q, v) -> tau``.

    Args:
        robot: The arm.
        obstacles: Half-space walls the tool is clipped to.
        kp: Joint position gain of the computed-torque loop (1/s^2).
        kv: Joint velocity gain (1/s); default ``2 sqrt(kp)``.
        reference: The tool reference path (world, m), not pre-modified.
        step: Update step of the law (s, > 0); it is rounded to a whole number of control ticks
            by the simulation.
        branch: IK branch of a thesis arm (default the thesis's); other arms use numerical IK
            from the previous solution.

    Attributes:
        diagnostics: ``{"updated": 1.0 on update ticks, "joint_error": |theta_d - theta| (rad)}``.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        obstacles: Sequence[Wall],
        kp: Any,
        kv: Any = None,
        reference: Path,
        step: float = 0.01,
        branch: str | None = None,
    ) -> None:
        if not isinstance(reference, Path):
            raise InvalidParameter("reference", reference, "an avoidance.Path")
        walls = list(obstacles)
        if not all(isinstance(w, Wall) for w in walls):
            raise InvalidParameter("obstacles", obstacles, "a list of avoidance.Wall")
        self.robot = robot
        self.controller = ComputedTorque(robot, kp=kp, kv=kv)
        self.clipped = Clipped(reference, walls)
        self.step = as_scalar("step", step, low=0.0, low_open=True, high=1.0)
        self.branch = branch or (default_branch(robot) if robot.analytic is not None else None)
        if robot.analytic is not None:
            robot.analytic.ik_branch(self.clipped.start, self.branch)  # validate the branch
        self._next = 0.0
        self._q_d: np.ndarray | None = None
        self._v_d = np.zeros(robot.nv)
        self._a_d = np.zeros(robot.nv)
        self.diagnostics: dict[str, Any] = {}

    def _ik(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        if self.robot.analytic is not None:
            return self.robot.analytic.ik_branch(p, self.branch)
        return solve_ik(self.robot, p, self._q_d if self._q_d is not None else q)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (N m), shape (nv,), at time ``t`` (s) for the measured state (q, v)."""
        updated = t >= self._next - 1e-9
        if updated:
            q_new = self._ik(self.clipped.position(t), q)
            if self._q_d is None:
                v_new = np.zeros_like(self._v_d)
            else:
                v_new = (q_new - self._q_d) / self.step
            self._a_d = (v_new - self._v_d) / self.step if self._q_d is not None else self._a_d
            self._q_d, self._v_d = q_new, v_new
            self._next += self.step
            while self._next <= t + 1e-9:  # a caller that skipped ticks
                self._next += self.step
        tau = self.controller.torque(q, v, self._q_d, self._v_d, self._a_d, check=False)
        self.diagnostics = {
            "updated": 1.0 if updated else 0.0,
            "joint_error": self.controller.diagnostics["error_norm"],
        }
        return tau
