"""Cross-check a Pinocchio :class:`~robots.Robot` against a closed form of :mod:`robots.analytic`.

Used by ``armguard check`` (the demo of the models) and by anyone who edits a URDF and wants to
know that it still is the thesis's arm. Every quantity is compared at every given state, and the
largest absolute disagreement is reported per quantity.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from robots.analytic import CrsThreeDof, PlanarTwoLink
from robots.robot import Robot

__all__ = ["CheckRow", "crosscheck", "random_states"]

QUANTITIES = (
    ("fk", "tool position (m)"),
    ("jacobian", "tool Jacobian, world axes"),
    ("tool_jacobian", "tool Jacobian, tool axes (force Jacobian)"),
    ("mass_matrix", "mass matrix M (CRBA)"),
    ("coriolis", "C(q, v) v (nle - g)"),
    ("gravity", "gravity G"),
    ("inverse_dynamics", "inverse dynamics (RNEA)"),
    ("forward_dynamics", "forward dynamics (ABA)"),
    ("ik", "IK on every branch, then FK (m)"),
)


@dataclass(frozen=True)
class CheckRow:
    """The largest disagreement of one quantity over the states checked."""

    quantity: str
    description: str
    max_error: float
    states: int

    def passed(self, tol: float) -> bool:
        """True if the disagreement is within ``tol``."""
        return bool(self.max_error <= tol)


def random_states(
    n: int, nq: int, rng: np.random.Generator, *, speed: float = 3.0
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``n`` seeded states ``(q, v, a)``: q in [-pi, pi], v and a in [-speed, speed]."""
    return [
        (
            rng.uniform(-np.pi, np.pi, nq),
            rng.uniform(-speed, speed, nq),
            rng.uniform(-speed, speed, nq),
        )
        for _ in range(n)
    ]


def crosscheck(
    robot: Robot,
    oracle: PlanarTwoLink | CrsThreeDof,
    states: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> list[CheckRow]:
    """Compare ``robot`` (Pinocchio) with ``oracle`` (closed forms) at every state.

    Args:
        robot: The Pinocchio model, e.g. ``robots.load("planar_2link")``.
        oracle: The matching closed form, e.g. ``robots.analytic.planar_2link``.
        states: ``(q, v, a)`` triples, each of shape (n,).

    Returns:
        One :class:`CheckRow` per quantity of :data:`QUANTITIES`.
    """
    worst = dict.fromkeys((key for key, _ in QUANTITIES), 0.0)
    count = 0

    def note(key: str, a: np.ndarray, b: np.ndarray) -> None:
        worst[key] = max(worst[key], float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))

    for q, v, a in states:
        count += 1
        note("fk", robot.ee_position(q), oracle.fk(q))
        note("jacobian", robot.ee_jacobian(q), oracle.jacobian(q))
        note(
            "tool_jacobian",
            robot.frame_jacobian(q, robot.ee_frame, "local")[:3],
            oracle.tool_jacobian(q),
        )
        note("mass_matrix", robot.mass_matrix(q), oracle.mass_matrix(q))
        note("coriolis", robot.nonlinear_effects(q, v) - robot.gravity(q), oracle.coriolis(q, v))
        note("gravity", robot.gravity(q), oracle.gravity(q))
        tau = robot.inverse_dynamics(q, v, a)
        note("inverse_dynamics", tau, oracle.inverse_dynamics(q, v, a))
        note("forward_dynamics", robot.forward_dynamics(q, v, tau), a)
        target = oracle.fk(q)
        for q_ik in oracle.ik(target).values():
            note("ik", robot.ee_position(q_ik), target)
    return [CheckRow(key, text, worst[key], count) for key, text in QUANTITIES]
