"""The look-ahead QP solved, and the fallback ladder below it.

:func:`descend` solves the QP with OSQP (DAQP where OSQP stalls on the geometry's rows) and,
when its answer cannot be used, goes down the ladder: the single-step rung on the measured
state (a tick), the previous plan shifted to now, the relaxed QP, the brake. The solvers are
set up once by :func:`osqp_options`, :func:`relaxed_problem` and :func:`exact_workspace`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from avoidance.qp import Assembly, RelaxedProblem
from avoidance.qp.active_set import ActiveSetWorkspace
from avoidance.qp.tick_state import TickState
from avoidance.qp.workspace import SOLVED, SOLVED_INACCURATE
from controllers.online.fallback import Outcome, accept, failure, relaxed_step
from controllers.online.horizon.knots import Horizon
from controllers.online.settings import LocalSettings
from controllers.online.tick_tasks import ReferenceTask

if TYPE_CHECKING:
    from controllers.online.horizon.qp import HorizonAvoidance

__all__ = ["descend", "exact_workspace", "osqp_options", "relaxed_problem"]

_SLACK_UNIT = 1e-4  # m: the relaxed fallback's slacks are solved in units of 0.1 mm


def descend(
    ctl: HorizonAvoidance, state: TickState, task: ReferenceTask | None = None
) -> tuple[Outcome, str]:
    """The fallback ladder: the QP, the single-step QP, the previous plan, the relaxed QP.

    The single-step QP on the measured state is tried when ``task`` (the tick's) is given;
    then its own ladder ends the descent. Last comes the brake.
    """
    asm, ws = ctl.assembly, ctl.workspace
    D = asm.scale
    data = Px, q, Ax, lower, upper = asm.data()
    ws.update(q=q, l=lower, u=upper, Px=Px, Ax=Ax)
    ws.warm_start(x=state.plan / D)
    result = ws.solve()
    ok, worst, bad = accept(result, asm, usable=(SOLVED, SOLVED_INACCURATE))
    if not ok and ctl.exact is not None:  # OSQP stalled: the same QP by DAQP
        result, (ok, worst, bad) = _exactly(ctl.exact, asm, data, result, (ok, worst, bad))
    ctl._y = np.array(result.y) if ok else None
    if ok:
        return Outcome(
            "qp",
            np.array(result.x) * D,
            result,
            worst,
            (),
            result.iterations,
            result.solve_time,
        ), ""
    primary = result.name
    if bad:
        primary += ", but rows missed: " + ", ".join(asm.row_name(r) for r in bad[:3])
    if ctl.strict:
        raise failure(primary, result, asm, bad)
    if task is not None and ctl.rung is not None:
        return ctl.rung.outcome(state, task, result, ctl.memory.plan is not None), primary
    if ctl.memory.plan is not None:
        miss, _ = asm.worst_miss(state.plan / D)
        if miss <= 1.0:
            return Outcome(
                "previous", state.plan, result, miss, (), result.iterations, result.solve_time
            ), primary
    step = relaxed_step(ctl.relaxed, asm)
    iterations = result.iterations + step.result.iterations
    solve_time = result.solve_time + step.result.solve_time
    return step._replace(iterations=iterations, solve_time=solve_time), primary


def osqp_options(s: LocalSettings) -> dict[str, Any]:
    """The look-ahead QP's OSQP settings."""
    return dict(
        eps_abs=s.eps_abs,
        eps_rel=s.eps_rel,
        max_iter=s.max_iter,
        polishing=s.polish,
        warm_starting=True,
        adaptive_rho=True,
        rho=s.rho,
        adaptive_rho_interval=s.adaptive_rho_interval,
        check_termination=10,
    )


def relaxed_problem(assembly, a0, workspace, s: LocalSettings, options: dict) -> RelaxedProblem:
    """The relaxed fallback QP on the first stage ``a0``.

    It is tiny and feasible by construction: its own tolerances, and OSQP's infeasibility test
    all but off (deep inside a wall the slacks are huge, and the default tolerances then
    mistake slow progress for a certificate of infeasibility).
    """
    options = dict(options, polishing=False, eps_abs=1e-7, eps_rel=1e-7, max_iter=2000)
    options.update(eps_prim_inf=1e-12, eps_dual_inf=1e-12)
    return RelaxedProblem(
        assembly,
        a0,
        workspace=workspace,
        slack_unit=_SLACK_UNIT,
        usable=(SOLVED,),
        conflict_tolerance=s.check_tolerance,
        **options,
    )


def exact_workspace(assembly: Assembly, horizon: Horizon) -> ActiveSetWorkspace | None:
    """DAQP on the look-ahead QP when it holds the geometry's slots, else None.

    OSQP stalls on those rows where the arm presses on an obstacle: 7,550 iterations on the
    Panda pressed on a table, where DAQP took 10, in 11 ms.
    """
    if horizon.geometry is None:
        return None
    return ActiveSetWorkspace(assembly.P, assembly.A, role="exact")


def _exactly(
    exact: ActiveSetWorkspace, asm: Assembly, data: tuple, result: Any, checked: tuple
) -> tuple:
    """The QP of ``data`` (``asm.data()``'s) by DAQP where OSQP's ``result`` was not accepted.

    Returns DAQP's ``(result, accept(...))`` if accepted (the QP's answer, level ``"qp"``), else
    OSQP's ``result`` and ``checked``.
    """
    Px, q, Ax, lower, upper = data
    exact.update(q=q, l=lower, u=upper, Px=Px, Ax=Ax)
    second = exact.solve()
    again = accept(second, asm, usable=(SOLVED, SOLVED_INACCURATE))
    return (second, again) if again[0] else (result, checked)
