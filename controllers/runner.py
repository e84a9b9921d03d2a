"""``controllers.run``: a scenario end to end, from planning to metrics.

Methods (:data:`METHODS`):

- ``"global-clip"``, ``"global-optimize"``: the whole joint trajectory is planned first
  (:func:`avoidance.plan`), then a computed-torque loop tracks it on the Pinocchio plant;
- ``"local"``: :class:`~controllers.LocalAvoidance`, one OSQP solve per tick;
- ``"reactive"``: :class:`~controllers.ReactiveAvoidance`, the single-step QP (the fast form);
- ``"thesis-local"``: the thesis's local law (:class:`~controllers.ThesisLocal`), the
  scenario's reference clipped and inverted every ``update_step``.

The thesis's scenarios start at rest at q = 0, the arm stretched (a singular configuration,
where a Cartesian task is ill-posed). During the first half of the hold phase the local
controller therefore runs its joint-space task towards the IK of the path start (as the thesis's
hold phase does, by computed torque); it switches to the Cartesian task for the rest of the hold,
where it already sees the coming path along its horizon.

The result carries the metrics of :mod:`controllers.metrics` and, for local runs, the solver
figures (fallback counts, median and p99 tick and solve times).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from avoidance.geometry import Wall
from avoidance.joint_reference import JointReference, default_branch, solve_ik
from avoidance.planner import METHODS as GLOBAL_METHODS
from avoidance.planner import OptimizeSettings, plan
from controllers.computed_torque import ComputedTorque, TrajectoryTracker
from controllers.local_avoidance import FALLBACKS, LocalAvoidance, LocalSettings
from controllers.metrics import compute_metrics
from controllers.reactive import REACTIVE_FALLBACKS, ReactiveAvoidance, ReactiveSettings
from controllers.scenarios import Scenario, get
from controllers.simulation import SimulationResult, simulate
from controllers.thesis_local import ThesisLocal
from robots import load
from robots.errors import InvalidParameter
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["LOCAL_METHODS", "METHODS", "ApproachThenTrack", "run", "start_configuration"]

LOCAL_METHODS = ("local", "reactive", "thesis-local")
METHODS = GLOBAL_METHODS + LOCAL_METHODS


def start_configuration(robot: Robot, scenario: Scenario) -> np.ndarray:
    """The configuration (rad) with the tool at the scenario's path start.

    Closed-form IK on the scenario's branch for the thesis arms; numerical IK from the start
    configuration otherwise.
    """
    if robot.analytic is not None:
        ref = JointReference(robot, scenario.path, branch=scenario.branch or default_branch(robot))
        return ref.position(scenario.path.start)
    q0 = robot.q0 if scenario.q0 is None else robot.check_configuration(scenario.q0, "q0")
    return solve_ik(robot, scenario.path.start, q0)


class ApproachThenTrack:
    """A simulation policy: a joint-space approach, then the Cartesian task.

    ``controller``'s joint-space task towards ``q_start`` until ``approach`` s, then its
    Cartesian task along its reference.

    Args:
        controller: The local controller (built with ``reference=``).
        q_start: Joint target of the approach (rad), shape (nq,).
        approach: End of the joint-space phase (s).
    """

    def __init__(
        self, controller: LocalAvoidance | ReactiveAvoidance, q_start: np.ndarray, approach: float
    ) -> None:
        self.controller = controller
        self.q_start = np.asarray(q_start, dtype=float)
        self.approach = float(approach)

    @property
    def diagnostics(self) -> dict[str, Any]:
        """The controller's last diagnostics."""
        return self.controller.diagnostics

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (N m), shape (nv,), at time ``t`` (s)."""
        if t < self.approach:
            return self.controller.torque(q, v, t=t, q_ref=self.q_start, check=False)
        return self.controller.torque(q, v, t=t, check=False)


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
    local_settings: LocalSettings | None = None,
    reactive_settings: ReactiveSettings | None = None,
    update_step: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_interrupt: str = "raise",
) -> SimulationResult:
    """Run ``scenario`` with ``method`` and return the recorded result with its metrics.

    Args:
        scenario: A :class:`~controllers.scenarios.Scenario` or its registered name.
        method: One of :data:`METHODS` (default: the scenario's).
        kp: Override the scenario's position gain (1/s^2); ``kv`` then defaults to
            ``2 sqrt(kp)``.
        kv: Override the scenario's velocity gain (1/s).
        dt: Override the control period (s).
        integrator: Plant integrator, ``"rk4"`` or ``"euler"``.
        saturate: Clip torques at the model's effort limits in the plant.
        margin: Planned clearance (m) for the global planner.
        settings: Tuning of ``"global-optimize"``.
        local_settings: Tuning of ``"local"`` (default: the scenario's).
        reactive_settings: Tuning of ``"reactive"``.
        update_step: Update step of ``"thesis-local"`` (s; default the scenario's, 10 ms).
        progress: ``progress(ticks_done, ticks_total)`` during the simulation (a progress bar).
        on_interrupt: ``"return"``: Ctrl-C stops the simulation and returns the partial result
            (its metrics over what was recorded; ``metadata["interrupted"]``); ``"raise"``: the
            ``KeyboardInterrupt`` goes through (the default).
    """
    sc = get(scenario) if isinstance(scenario, str) else scenario
    method = method or sc.method
    if method not in METHODS:
        raise InvalidParameter("method", method, " or ".join(repr(m) for m in METHODS))
    robot = load(sc.robot)
    dt = sc.dt if dt is None else as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    if kv is None:
        kv = sc.kv if kp is None else None
    kp = sc.kp if kp is None else kp
    walls_only = [w for w in sc.walls if isinstance(w, Wall)]
    reference = sc.reference()
    meta: dict[str, Any] = {"scenario": sc.name, "method": method}
    extra: dict[str, float] = {}
    if method in GLOBAL_METHODS:
        if len(walls_only) != len(sc.walls):
            raise InvalidParameter("method", method, "'local' for a scenario with spheres")
        controller = ComputedTorque(robot, kp=kp, kv=kv)
        planned = plan(
            robot,
            sc.path,
            walls_only,
            method=method,
            points=sc.points,
            dt=dt,
            hold=sc.hold,
            branch=sc.branch,
            margin=margin,
            settings=settings,
        )
        policy: Any = TrajectoryTracker(controller, planned.trajectory)
        extra = {
            "planning_time": planned.planning_time,
            "planned_min_clearance": planned.min_clearance,
        }
        meta.update(
            {
                "kp": controller.kp.tolist(),
                "kv": controller.kv.tolist(),
                "margin": planned.margin,
                "plan_status": planned.status,
                "plan_iterations": planned.iterations,
            }
        )
    elif method == "thesis-local":
        if len(walls_only) != len(sc.walls):
            raise InvalidParameter("method", method, "'local' for a scenario with spheres")
        step = sc.update_step if update_step is None else update_step
        policy = ThesisLocal(
            robot,
            obstacles=walls_only,
            kp=kp,
            kv=kv,
            reference=reference,
            step=step,
            branch=sc.branch,
        )
        meta.update(
            {
                "kp": policy.controller.kp.tolist(),
                "kv": policy.controller.kv.tolist(),
                "update_step": policy.step,
            }
        )
    elif method == "reactive":
        controller = ReactiveAvoidance(
            robot,
            obstacles=sc.walls,
            points=sc.points,
            kp=kp,
            kv=kv,
            dt=dt,
            reference=reference,
            task_axes=sc.task_axes,
            settings=reactive_settings,
        )
        policy = ApproachThenTrack(controller, start_configuration(robot, sc), 0.5 * sc.hold)
        meta.update(
            {
                "kp": controller.kp.tolist(),
                "kv": controller.kv.tolist(),
                "torque_limit": [float(x) for x in controller.torque_limit],
            }
        )
    else:
        controller = LocalAvoidance(
            robot,
            obstacles=sc.walls,
            points=sc.points,
            kp=kp,
            kv=kv,
            dt=dt,
            reference=reference,
            task_axes=sc.task_axes,
            settings=local_settings if local_settings is not None else sc.settings,
        )
        q_start = start_configuration(robot, sc)
        policy = ApproachThenTrack(controller, q_start, 0.5 * sc.hold)
        meta.update(
            {
                "kp": controller.kp.tolist(),
                "kv": controller.kv.tolist(),
                "horizon": controller.s.horizon,
                "horizon_step": controller.s.horizon_step,
                "torque_limit": [float(x) for x in controller.torque_limit],
            }
        )
    started = time.perf_counter()
    result = simulate(
        robot,
        policy,
        duration=sc.duration,
        dt=dt,
        q0=sc.q0,
        integrator=integrator,
        saturate=saturate,
        reference=reference,
        progress=progress,
        on_interrupt=on_interrupt,
    )
    extra["simulation_time"] = time.perf_counter() - started
    result.metrics = compute_metrics(
        robot,
        result,
        sc.walls,
        sc.points,
        sc.clipped_reference(),
        sc.loop,
        task_axes=sc.task_axes if method in ("local", "reactive") else None,
    )
    result.metrics.update(extra)
    if method in ("local", "reactive"):
        result.metrics.update(
            _solver_figures(result, FALLBACKS if method == "local" else REACTIVE_FALLBACKS)
        )
    result.metadata.update(meta)
    return result


def _solver_figures(result: SimulationResult, levels: tuple[str, ...]) -> dict[str, float]:
    d = result.diagnostics
    out: dict[str, float] = {}
    if "status" in d:
        status = d["status"].astype(int)
        for i, name in enumerate(levels[1:], start=1):
            out[f"ticks_{name}"] = int(np.sum(status == i))
        out["solver_failures"] = int(np.sum(status > 0))
    for key in ("tick_time", "solve_time"):
        if key in d and len(d[key]):
            out[f"median_{key}"] = float(np.median(d[key]))
            out[f"p99_{key}"] = float(np.percentile(d[key], 99))
    if "iterations" in d and len(d["iterations"]):
        out["max_iterations"] = int(d["iterations"].max())
    return out
