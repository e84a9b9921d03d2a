"""``controllers.run``: a scenario end to end, from planning to metrics.

The methods are those of the registry (:mod:`.methods`): ``"global-clip"`` and
``"global-optimize"`` plan the whole joint trajectory first (:func:`avoidance.plan`), then a
computed-torque loop tracks it on the Pinocchio plant; ``"local"``
(:class:`~controllers.LocalAvoidance`) and ``"single-step"``
(:class:`~controllers.SingleStepAvoidance`) solve a QP every tick; ``"thesis-local"`` is the
thesis's local law (:class:`~controllers.ThesisLocal`).

The thesis's scenarios start at rest at q = 0, the arm stretched (a singular configuration,
where a Cartesian task is ill-posed). During the first half of the hold phase the on-line
controller therefore runs its joint-space task towards the IK of the path start (as the thesis's
hold phase does, by computed torque); it switches to the Cartesian task for the rest of the hold,
where it already sees the coming path along its horizon.

The result carries the metrics of :mod:`controllers.experiments.metrics` and, for the methods
that report fallback levels, the solver figures (ticks per level, median and p99 tick and solve
times).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from controllers.experiments.methods import (
    LOCAL_METHODS,
    METHODS,
    ApproachThenTrack,
    Method,
    RunSetup,
    start_configuration,
    unsupported,
)
from controllers.experiments.methods import method as registered
from controllers.experiments.metrics import compute_metrics, geometry_metrics
from controllers.experiments.scenario_files import resolve_scenario
from controllers.online.report import LEVEL
from controllers.plants import Mismatch, Plant
from controllers.scenarios import Scenario
from controllers.simulation import SimulationResult, simulate
from robots.errors import InvalidParameter
from robots.validate import as_scalar

__all__ = ["LOCAL_METHODS", "METHODS", "ApproachThenTrack", "run", "start_configuration"]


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
    settings: Any = None,
    local_settings: Any = None,
    reactive_settings: Any = None,
    update_step: float | None = None,
    planner: str = "inline",
    progress: Callable[[int, int], None] | None = None,
    on_interrupt: str = "raise",
    plant: str | Plant | Mismatch | None = None,
) -> SimulationResult:
    """Run ``scenario`` with a method and return the recorded result with its metrics.

    Args:
        scenario: A :class:`~controllers.scenarios.Scenario`, its registered name, or the path
            of a scenario file (``.toml``).
        method: One of :data:`METHODS` (default: the scenario's).
        kp: Override the scenario's position gain (1/s^2); ``kv`` then defaults to
            ``2 sqrt(kp)``.
        kv: Override the scenario's velocity gain (1/s).
        dt: Override the control period (s).
        integrator: Plant integrator, ``"rk4"`` or ``"euler"``.
        saturate: Clip torques at the model's effort limits in the plant.
        margin: Planned clearance (m) for the global planner.
        settings: The method's settings (an ``OptimizeSettings``, ``LocalSettings`` or
            ``SingleStepSettings``, as the method takes); default the scenario's, else the
            method's defaults.
        local_settings: The same for ``"local"`` (0.1's keyword).
        reactive_settings: The same for ``"single-step"`` (0.1's keyword).
        update_step: Update step of ``"thesis-local"`` (s; default the scenario's, 10 ms).
        planner: Where ``"local"`` makes its plans: ``"inline"`` (in the loop's call) or
            ``"worker"`` (a worker process; the same result, bit for bit, and tick times that
            are the loop's own call); the worker is stopped at the end of the run.
        progress: ``progress(ticks_done, ticks_total)`` during the simulation (a progress bar).
        on_interrupt: ``"return"``: Ctrl-C stops the simulation and returns the partial result
            (its metrics over what was recorded; ``metadata["interrupted"]``); ``"raise"``: the
            ``KeyboardInterrupt`` goes through (the default).
        plant: The arm the controller drives (:func:`~controllers.simulate`'s ``plant``): a
            name of :data:`~controllers.plants.PLANTS` (default ``"exact"``, the controller's
            own model; ``"mismatch"``: 20 % heavier, 0.5 N m s/rad of joint damping, the state
            a tick late; ``"payload"``: that and 0.5 kg at the tool; ``"mujoco"``), a
            :class:`~controllers.plants.Mismatch` or a :class:`~controllers.plants.Plant`.
            ``metadata["plant"]`` records it.

    Raises:
        InvalidParameter: an unknown method, settings of another method, or a method that
            cannot run the scenario (:func:`~controllers.experiments.methods.unsupported`: the
            thesis's law with spheres or solids, a global planner with collision geometry or
            an orientation task).
    """
    sc = resolve_scenario(scenario)
    m = registered(method or sc.method)
    robot = sc.load_robot()
    dt = sc.dt if dt is None else as_scalar("dt", dt, low=0.0, high=0.1, low_open=True)
    if kv is None:
        kv = sc.kv if kp is None else None
    kp = sc.kp if kp is None else kp
    why = unsupported(m, sc)
    if why is not None:
        raise InvalidParameter("method", m.name, why)
    chosen = _settings(m, sc, settings, local_settings, reactive_settings)
    step = sc.update_step if update_step is None else update_step
    if planner not in ("inline", "worker"):
        raise InvalidParameter("planner", planner, "'inline' or 'worker'")
    setup = RunSetup(sc, robot, m.name, kp, kv, dt, chosen, margin, step, planner)
    built = m.build(setup)
    started = time.perf_counter()
    options = dict(integrator=integrator, saturate=saturate, progress=progress, plant=plant)
    result = _simulate(robot, built.policy, sc, dt, on_interrupt=on_interrupt, **options)
    _record(result, m, sc, robot, built, time.perf_counter() - started)
    return result


def _simulate(robot, policy: Any, sc: Scenario, dt: float, **options: Any) -> SimulationResult:
    """The closed loop of ``policy`` on the scenario; what the policy started is stopped after."""
    try:
        return simulate(
            robot,
            policy,
            duration=sc.duration,
            dt=dt,
            q0=sc.q0,
            v0=sc.v0,
            reference=sc.reference(),
            **options,
        )
    finally:
        _close(policy)


def _close(policy: Any) -> None:
    """Stop what the policy's controller started (a planner's worker process)."""
    close = getattr(getattr(policy, "controller", policy), "close", None)
    if callable(close):
        close()


def _record(result: SimulationResult, m: Method, sc: Scenario, robot, built, elapsed: float):
    """The run's metrics, solver figures and metadata, onto ``result``."""
    axes = sc.task_axes if m.kind == "online" else None
    result.metrics = compute_metrics(
        robot, result, sc.walls, sc.points, sc.clipped_reference(), sc.loop, task_axes=axes
    )
    if m.kind == "online" or sc.geometry is not None:  # a global plan of the geometry too
        orientation = sc.orientation if m.kind == "online" else None
        args = (sc.geometry, sc.self_collision, orientation, sc.loop)
        result.metrics.update(geometry_metrics(robot, result, sc.walls, *args))
    result.metrics.update({**built.figures, "simulation_time": elapsed})
    if m.levels:
        result.metrics.update(_solver_figures(result, m.levels))
    result.metadata.update({"scenario": sc.name, "method": m.name, **built.metadata})


def _settings(m: Method, sc: Scenario, settings: Any, local: Any, single_step: Any) -> Any:
    """The settings the method runs with: given, the scenario's, or None (its defaults)."""
    legacy = {"local": local, "single-step": single_step}.get(m.name)
    given = legacy if legacy is not None else settings
    if given is None:
        return sc.settings_for(m.settings)
    if m.settings is None or not isinstance(given, m.settings):
        valid = f"a {m.settings.__name__}" if m.settings else "None (it takes no settings)"
        raise InvalidParameter("settings", given, f"{valid} for method {m.name!r}")
    return given


def _solver_figures(result: SimulationResult, levels: tuple[str, ...]) -> dict[str, float]:
    d = result.diagnostics
    out: dict[str, float] = {}
    if "status" in d:
        status = d["status"].astype(int)
        for name in levels[1:]:
            out[f"ticks_{name.replace('-', '_')}"] = int(np.sum(status == LEVEL[name]))
        out["solver_failures"] = int(np.sum(status > 0))
    for key in ("tick_time", "solve_time"):
        if key in d and len(d[key]):
            out[f"median_{key}"] = float(np.median(d[key]))
            out[f"p99_{key}"] = float(np.percentile(d[key], 99))
    if "disturbance" in d and len(d["disturbance"]):
        out["max_disturbance_estimate"] = float(d["disturbance"].max())
    if "iterations" in d and len(d["iterations"]):
        out["max_iterations"] = int(d["iterations"].max())
    if "plans" in d and len(d["plans"]) and d["plans"][-1] > 0:  # a planner beside the loop
        age = d["plan_age"]
        out["plans"] = int(d["plans"][-1])
        out["ticks_without_plan"] = int(np.sum(~np.isfinite(age)))
        out["max_plan_age"] = float(np.max(age[np.isfinite(age)]))
        fresh = np.flatnonzero(np.diff(d["plans"], prepend=0) > 0)
        out["median_plan_time"] = float(np.median(d["plan_time"][fresh]))
    return out
