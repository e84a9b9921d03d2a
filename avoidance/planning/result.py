"""What the global planner returns: a :class:`Plan`, or a :class:`PlanningError`."""

from __future__ import annotations

from dataclasses import dataclass, field

from avoidance.trajectory import JointTrajectory
from robots.errors import ArmguardError

__all__ = ["METHODS", "Plan", "PlanningError"]

#: The global (off-line) methods.
METHODS = ("global-clip", "global-optimize")


class PlanningError(ArmguardError):
    """The planner could not find a trajectory clear of the obstacles.

    Attributes:
        method: The method that failed.
        status: The QP solver's status, or what went wrong.
        min_clearance: The best clearance reached (m; negative is inside a wall).
        history: Per SQP iteration, as in :attr:`Plan.history`.
    """

    def __init__(
        self, method: str, status: str, min_clearance: float, history: list | None = None
    ) -> None:
        self.method = method
        self.status = status
        self.min_clearance = float(min_clearance)
        self.history = list(history or [])
        super().__init__(
            f"{method}: no trajectory clear of the obstacles ({status}; best clearance "
            f"{min_clearance * 1e3:.4g} mm)"
        )


@dataclass(frozen=True)
class Plan:
    """A planned joint trajectory and how it was obtained.

    Attributes:
        trajectory: Hold phase then the motion, on the control grid.
        method: ``"global-clip"`` or ``"global-optimize"``.
        margin: Clearance planned for (m).
        planning_time: Wall-clock time of :func:`~avoidance.plan` (s).
        iterations: SQP iterations (0 for ``"global-clip"``).
        min_clearance: Smallest distance of a checked point to a wall along the trajectory,
            at every tick and ``check_factor`` times finer (m).
        status: ``"solved"`` or what stopped the iterations.
        history: Per SQP iteration: OSQP status, iterations, solve time (s), worst violation
            of the distance constraints (m) and largest joint step (rad).
    """

    trajectory: JointTrajectory
    method: str
    margin: float
    planning_time: float
    iterations: int
    min_clearance: float
    status: str
    history: list[dict] = field(default_factory=list)
