"""What a single-step tick sends: the QP's answer, checked, or the fallback ladder's.

:func:`answer` takes the solver's result: a *solved* answer is trusted to OSQP's tolerance, the
unconstrained optimum as it is (its rows were checked exactly), any other usable one is checked
row by row (:func:`~controllers.online.fallback.accept`). When none can be used,
:func:`fall_back` descends the ladder: the relaxed QP (distance and joint rows softened, the
rows in conflict reported), then the brake. Either way the tick's figures are stored for its
report.
"""

from __future__ import annotations

from time import perf_counter
from typing import TYPE_CHECKING

import numpy as np

from avoidance.qp.workspace import SOLVED, SOLVED_INACCURATE, UNCONSTRAINED
from controllers.online.fallback import accept, brake_torque, failure, relaxed_step
from controllers.online.report import TickFigures

if TYPE_CHECKING:
    from controllers.online.single_step.controller import SingleStepAvoidance

__all__ = ["CHECKED", "answer", "fall_back"]

#: Statuses used if their rows hold: inaccurate, the iteration or the time limit.
CHECKED = (SOLVED_INACCURATE, 7, 8)
_TRUSTED = (SOLVED, UNCONSTRAINED)  # OSQP's solved, or the cost's minimum holding every row


def answer(
    ctl: SingleStepAvoidance, result, M, h, v, started: float, tick: tuple
) -> tuple[np.ndarray, float]:
    """The tick's torque and figures: the QP's answer, or the fallback's; and its end time.

    A *solved* answer is trusted to OSQP's tolerance, the unconstrained optimum as it is
    (its rows were checked exactly); any other usable one is checked row by row
    (:func:`~controllers.online.fallback.accept`). ``tick`` is ``(rows on, nearest
    distance, task error)``.
    """
    rows_on, nearest, task_error = tick
    trusted = result.status in _TRUSTED
    if trusted:
        ok, violation, bad = True, result.primal_residual / ctl.s.violation_tolerance, ()
    else:
        ok, violation, bad = accept(result, ctl.assembly, usable=CHECKED)
    if not ok:
        tau, step, primary = fall_back(ctl, result, violation, bad, M, h, v)
        level = ctl._count(step.level)
        t6 = perf_counter()
        figures = TickFigures(
            status=level,
            fallback=step.level,
            osqp_status=step.result.name,
            primary_status=primary,
            iterations=step.iterations,
            solve_time=step.solve_time,
            update_time=result.update_time,
            tick_time=t6 - started,
            violation=step.violation,
            inaccurate=1,
            rows_on=rows_on,
            rows_binding=0,
            min_distance=nearest,
            task_error=task_error,
            conflicts=step.conflicts,
            pair_state=ctl.fill.state,
        )
        ctl._store(figures)
        return tau, t6
    tau = np.empty(ctl.n)
    binding = ctl.fill.finish(M, result.x, h, result.y, tau)
    ctl.acceleration = result.x
    ctl.failures["qp"] += 1
    ctl.ticks += 1
    t6 = perf_counter()
    figures = TickFigures(
        status=0,
        fallback="qp",
        osqp_status=result.name,
        primary_status="",
        iterations=result.iterations,
        solve_time=result.solve_time,
        update_time=result.update_time,
        tick_time=t6 - started,
        violation=violation,
        inaccurate=0 if trusted else 1,
        rows_on=rows_on,
        rows_binding=binding,
        min_distance=nearest,
        task_error=task_error,
        conflicts=(),
        pair_state=ctl.fill.state,
    )
    ctl._store(figures)
    return tau, t6


def fall_back(ctl: SingleStepAvoidance, result, worst: float, bad: list, M, h, v) -> tuple:
    """The relaxed QP, then the brake; returns ``(tau, outcome, why the QP was not used)``."""
    why = result.name
    if result.finite and result.status != -1:
        why = f"{result.name}, rows missed by {worst:.3g} tolerances"
    ctl.workspace.warm_start(ctl._zero, np.zeros(ctl.n_rows))  # no stale start after it
    M = np.triu(M) + np.triu(M, 1).T  # Pinocchio's CRBA: the upper triangle
    ctl.assembly.relaxed_from_data()
    step = relaxed_step(ctl.relaxed, ctl.assembly)
    if ctl.strict:  # the rows missed, or with no answer to check those that give way
        raise failure(why, result, ctl.assembly, bad, step.conflicts)
    step = step._replace(
        iterations=result.iterations + step.result.iterations,
        solve_time=result.solve_time + step.result.solve_time,
    )
    if step.x is not None:
        tau = M @ step.x + h
    else:
        tau = brake_torque(M, h, v, ctl.s.brake_gain, np.full(ctl.n, np.inf))
    tau = np.clip(tau, -ctl.torque_limit, ctl.torque_limit)
    ctl.acceleration = np.linalg.solve(M, tau - h)
    return tau, step, why
