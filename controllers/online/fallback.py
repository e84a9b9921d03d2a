"""The steps of the fallback ladder both on-line forms climb down (:data:`~.report.FALLBACKS`).

- :func:`accept`: whether a solve's answer may be used: a usable status, finite, and the rows
  acting on the applied acceleration met to their tolerance (an answer the form trusts, OSQP's
  *solved* in the single-step form, is not checked again);
- :func:`relaxed_step`: the relaxed QP (:class:`~avoidance.qp.relaxed.RelaxedProblem`), its
  hard rows checked, the rows it softened named;
- :func:`brake_torque`: damped gravity compensation within the torque limits, the last level;
- :func:`failure`: the :class:`~robots.errors.SolverFailure` of ``strict`` mode.

The level reached and its figures travel in an :class:`Outcome`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from avoidance.qp.assembly import Assembly
from avoidance.qp.relaxed import RelaxedProblem
from avoidance.qp.workspace import SOLVER_ERROR, SolveResult
from robots.errors import SolverFailure

__all__ = ["Outcome", "accept", "brake_torque", "failure", "relaxed_step"]


class Outcome(NamedTuple):
    """The level a tick reached.

    Attributes:
        level: Its name (``"qp"``, ``"previous"``, ``"relaxed"``, ``"brake"``).
        x: The variables to apply (unscaled; for ``"relaxed"`` the first stage's), or None.
        result: The last solve.
        violation: The worst miss of the checked rows, in tolerances (inf for ``"brake"``).
        conflicts: The rows the relaxed QP softened, by name.
        iterations: Iterations of every solve of the tick.
        solve_time: OSQP's solve time of every solve of the tick (s).
    """

    level: str
    x: np.ndarray | None
    result: SolveResult
    violation: float
    conflicts: tuple[str, ...] = ()
    iterations: int = 0
    solve_time: float = 0.0


def accept(
    result: SolveResult,
    assembly: Assembly,
    usable: tuple[int, ...],
    trusted: tuple[int, ...] = (),
) -> tuple[bool, float, list[int]]:
    """Whether ``result`` may be applied: ``(ok, worst miss in tolerances, rows missed)``.

    Args:
        result: The solve (its ``x`` in the assembly's scaled variables).
        assembly: The QP it solved (its matrix holds this tick's values).
        usable: Statuses whose answer is checked against the rows.
        trusted: Statuses whose answer is used without that check.
    """
    if result.status in trusted and result.finite:
        return True, 0.0, []
    if result.status not in usable or not result.finite:
        return False, np.inf, []
    worst, bad = assembly.worst_miss(result.x)
    return worst <= 1.0, worst, bad


def relaxed_step(relaxed: RelaxedProblem, assembly: Assembly) -> Outcome:
    """The relaxed QP's outcome: ``"relaxed"``, or ``"brake"`` (no ``x``) if it failed.

    It fails when it gives nothing usable or its answer misses a hard row. Its ``violation``
    is the worst miss of every checked row, in tolerances, as the QP's: the soft rows it gave
    way on are among them.
    """
    out = relaxed.solve()
    if out.x is None:
        return Outcome("brake", None, out.result, np.inf)
    block = relaxed.block
    x_hat = np.zeros(assembly.nx)
    x_hat[block.slice] = out.x / block.scale
    hard, _ = assembly.worst_miss(x_hat, relaxed.checked_rows)
    if hard > 1.0:
        text = "relaxed solution misses the torque rows"
        return Outcome("brake", None, out.result._replace(status=SOLVER_ERROR, error=text), np.inf)
    worst, _ = assembly.worst_miss(x_hat)
    names = tuple(assembly.row_name(r) for r in out.conflicts)
    return Outcome("relaxed", out.x, out.result, worst, names)


def brake_torque(
    M: np.ndarray, h: np.ndarray, v: np.ndarray, gain: float, limit: np.ndarray
) -> np.ndarray:
    """``tau = h - M (gain v)`` (N m) clipped to ``+-limit``: damped gravity compensation."""
    return np.clip(h - M @ (gain * v), -limit, limit)


def failure(
    why: str,
    result: SolveResult,
    assembly: Assembly,
    bad: list[int],
    softened: tuple[str, ...] = (),
) -> SolverFailure:
    """The error ``strict`` mode raises, naming the rows missed.

    Those are ``bad`` (row indices), or, with no answer to check (an infeasible QP), the rows
    the relaxed QP softened (``softened``, by name).
    """
    rows = [assembly.row_name(r) for r in bad] if bad else list(softened)
    return SolverFailure(why, result.iterations, rows)
