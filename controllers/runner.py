"""``controllers.run``: a scenario end to end, from planning to metrics.

Global methods plan the whole joint trajectory first (:func:`avoidance.plan`), then a
computed-torque loop tracks it on the Pinocchio plant; the result carries the metrics of
:mod:`controllers.metrics`, the planning time and the plan's figures in its metadata.
"""

from __future__ import annotations

import time
from typing import Any

from avoidance.planner import METHODS as GLOBAL_METHODS
from avoidance.planner import OptimizeSettings, plan
from controllers.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.metrics import compute_metrics
from controllers.scenarios import Scenario, get
from controllers.simulation import SimulationResult, simulate
from robots import load
from robots.errors import InvalidParameter

__all__ = ["METHODS", "run"]

METHODS = GLOBAL_METHODS


def run(
    scenario: Scenario | str,
    method: str | None = None,
    *,
    kp: Any = None,
    kv: Any = None,
    dt: float | None = None,
    integrator: str = "rk4",
    saturate: bool = False,
    margin: float | None = None,
    settings: OptimizeSettings | None = None,
) -> SimulationResult:
    """Run ``scenario`` with ``method`` and return the recorded result with its metrics.

    Args:
        scenario: A :class:`~controllers.scenarios.Scenario` or its registered name.
        method: ``"global-clip"`` or ``"global-optimize"`` (default: the scenario's).
        kp: Override the scenario's position gain (1/s^2); ``kv`` then defaults to
            ``2 sqrt(kp)``.
        kv: Override the scenario's velocity gain (1/s).
        dt: Override the control period (s).
        integrator: Plant integrator, ``"rk4"`` or ``"euler"``.
        saturate: Clip torques at the model's effort limits.
        margin: Planned clearance (m) for the global planner.
        settings: Tuning of ``"global-optimize"``.
    """
    sc = get(scenario) if isinstance(scenario, str) else scenario
    method = method or sc.method
    if method not in METHODS:
        raise InvalidParameter("method", method, " or ".join(repr(m) for m in METHODS))
    robot = load(sc.robot)
    dt = sc.dt if dt is None else dt
    if kv is None:
        kv = sc.kv if kp is None else None
    controller = ComputedTorque(robot, kp=sc.kp if kp is None else kp, kv=kv)
    planned = plan(
        robot, sc.path, sc.walls, method=method, points=sc.points, dt=dt, hold=sc.hold,
        branch=sc.branch, margin=margin, settings=settings,
    )  # fmt: skip
    started = time.perf_counter()
    result = simulate(
        robot, TrajectoryTracker(controller, planned.trajectory), duration=sc.duration, dt=dt,
        q0=sc.q0, integrator=integrator, saturate=saturate, reference=sc.reference(),
    )  # fmt: skip
    sim_time = time.perf_counter() - started
    result.metrics = compute_metrics(
        robot, result, sc.walls, sc.points, sc.clipped_reference(), sc.loop
    )
    result.metrics.update({
        "planning_time": planned.planning_time,
        "simulation_time": sim_time,
        "planned_min_clearance": planned.min_clearance,
    })  # fmt: skip
    result.metadata.update({
        "scenario": sc.name, "method": method, "kp": controller.kp.tolist(),
        "kv": controller.kv.tolist(), "margin": planned.margin, "plan_status": planned.status,
        "plan_iterations": planned.iterations,
    })  # fmt: skip
    return result
