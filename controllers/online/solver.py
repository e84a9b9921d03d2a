"""The single-step QP answered each tick: the cost's own minimum when it holds every row, else OSQP.

A tick whose rows are all slack has the unconstrained minimum of its cost as its QP's exact
answer (:mod:`avoidance.qp.unconstrained`): :class:`TickSolver` tries that first, reading the
assembly's buffers as the kernels left them, and only when a row would be missed updates OSQP
and solves, warm-started from the last tick's answer if OSQP did not give it (OSQP's own warm
start is then older than that).
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from avoidance.qp.assembly import Assembly
from avoidance.qp.unconstrained import UnconstrainedOptimum
from avoidance.qp.workspace import UNCONSTRAINED, SolveResult, Workspace

__all__ = ["TickSolver"]


class TickSolver:
    """The unconstrained optimum first, OSQP else, for one single-step QP.

    Args:
        assembly: The QP, its buffers filled every tick.
        workspace: Its OSQP workspace.

    Attributes:
        behind: OSQP's last solution is older than the last tick's answer.
    """

    def __init__(self, assembly: Assembly, workspace: Workspace) -> None:
        self.asm, self.workspace = assembly, workspace
        self.optimum = UnconstrainedOptimum(assembly.P, assembly.A)
        self._no_multipliers = np.zeros(assembly.n_rows)  # an unconstrained answer's y
        self.behind = False

    def unconstrained(self) -> SolveResult | None:
        """The QP's answer if the cost's own minimum holds every row, else None.

        The answer's status is :data:`~avoidance.qp.workspace.UNCONSTRAINED`, 0 iterations.
        """
        # a new array, as OSQP's answers are: the answer outlives the tick (the controller's
        # public `acceleration`, a later solve's warm start), and a failed try writes into x
        asm, x = self.asm, np.empty(self.asm.nx)
        if not self.optimum.solve(asm.P.data, asm.linear, asm.A.data, asm.lower, asm.upper, x):
            return None
        self.behind = True
        return SolveResult(UNCONSTRAINED, x, self._no_multipliers, 0, 0.0, 0.0, 0.0)

    def osqp(self, data: tuple, last: np.ndarray) -> tuple[SolveResult, float]:
        """OSQP updated with ``data`` (``(q, l, u, Px, Ax)``) and solved.

        Warm-started from ``last`` (the last tick's answer, with multipliers 0) when that was
        not OSQP's. Returns the result and the time (``perf_counter``) between the update and
        the solve.
        """
        if self.behind:
            self.workspace.warm_start(last, self._no_multipliers)
            self.behind = False
        self.workspace.update(*data)
        between = perf_counter()
        return self.workspace.solve(), between

    def reset(self) -> None:
        """OSQP's warm start at zero (a new motion)."""
        self.workspace.warm_start(np.zeros(self.asm.nx), self._no_multipliers)
        self.behind = False
