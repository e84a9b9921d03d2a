"""The one registry of methods: what runs a scenario, with which settings, reporting what.

A :class:`Method` says, for one name (``"global-clip"``, ``"global-optimize"``, ``"local"``,
``"single-step"``, ``"thesis-local"``): its kind, its settings type, the fallback levels it reports,
what its compute figure measures, whether it takes walls only, and the function that builds the
simulation policy for a scenario. :func:`controllers.run`, the sweeps, the comparison and the
``armguard`` command read it instead of branching on names; :func:`register_method` adds one.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from avoidance.geometry import Wall
from avoidance.joint_reference import JointReference, default_branch, solve_ik
from avoidance.planning import OptimizeSettings, plan
from controllers.laws import ComputedTorque, PlainBrake, ThesisLocal, TrajectoryTracker
from controllers.online import (
    FALLBACKS,
    SINGLE_STEP_FALLBACKS,
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    SingleStepSettings,
)
from controllers.online.horizon.qp import HorizonAvoidance
from controllers.online.observer import make_observer
from controllers.scenarios import Scenario
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = [
    "LOCAL_METHODS",
    "METHODS",
    "RENAMED_METHODS",
    "ApproachThenTrack",
    "Built",
    "Method",
    "RunSetup",
    "canonical_method",
    "method",
    "method_names",
    "register_method",
    "start_configuration",
]


@dataclass(frozen=True)
class RunSetup:
    """What a method builds from: the scenario and the run's choices.

    Attributes:
        scenario: The scenario.
        robot: Its robot.
        method: The method's name.
        kp: Position gain (1/s^2).
        kv: Velocity gain (1/s), or None for ``2 sqrt(kp)``.
        dt: Control period (s).
        settings: The method's settings (None: its defaults).
        margin: Planned clearance of the global methods (m), or None.
        update_step: The thesis law's update step (s).
        planner: Where ``"local"`` makes its plans (``"inline"``, ``"worker"``; see
            :mod:`controllers.online.two_rate.planners`).
    """

    scenario: Scenario
    robot: Robot
    method: str
    kp: Any
    kv: Any
    dt: float
    settings: Any
    margin: float | None
    update_step: float
    planner: str = "inline"


class Built(NamedTuple):
    """A method built for a run: the policy, what the run records, extra figures (SI)."""

    policy: Any
    metadata: dict
    figures: dict


@dataclass(frozen=True)
class Method:
    """One way to run a scenario (see the module docstring).

    Attributes:
        name: Its name.
        kind: ``"global"`` (planned, then tracked), ``"online"`` (a QP every tick) or
            ``"law"`` (the thesis's local law).
        settings: Its settings type, or None.
        levels: The fallback levels it reports (``diagnostics["status"]`` indexes
            :data:`~controllers.FALLBACKS`); empty if none.
        compute: What its compute figure is: ``"planning"``, ``"tick"`` or ``"loop"``.
        walls_only: It takes walls only (no spheres or solids).
        build: ``build(setup) -> Built``.
        description: One line.
        baseline: A yardstick, not a method to put on an arm: it does not hold the walls on
            known cases (the look-ahead QP alone, the thesis's law) or ignores them (the
            brakes).
    """

    name: str
    kind: str
    settings: type | None
    levels: tuple[str, ...]
    compute: str
    walls_only: bool
    build: Callable[[RunSetup], Built]
    description: str
    baseline: bool = False


_REGISTRY: dict[str, Method] = {}


def unsupported(m: Method, scenario: Any) -> str | None:
    """Why method ``m`` cannot run ``scenario`` (what would, for the error), or None if it can.

    The thesis's local law takes walls only; the global planners take every obstacle and track
    the tool position only, so a scenario with an orientation task is the on-line forms';
    ``"global-optimize"`` keeps the collision geometry clear (as capsules), the thesis's
    projection (``"global-clip"``) the tool point only.
    """
    if m.walls_only and not all(isinstance(w, Wall) for w in scenario.walls):
        return "'local' or 'single-step' for a scenario with spheres or solids (walls only)"
    if m.kind == "global" and scenario.orientation is not None:
        return (
            "'local' or 'single-step' for a scenario with an orientation task (the global "
            "planners track the tool position)"
        )
    if m.kind == "global" and scenario.geometry is not None and m.name != "global-optimize":
        return "'global-optimize', 'local' or 'single-step' for a scenario with collision geometry"
    return None


def register_method(m: Method, *, replace: bool = False) -> Method:
    """Add ``m`` to the registry (``replace=True`` to overwrite a name)."""
    if not isinstance(m, Method):
        raise InvalidParameter("method", m, "a controllers.experiments.methods.Method")
    if m.name in _REGISTRY and not replace:
        raise InvalidParameter("method.name", m.name, "a name not yet registered")
    _REGISTRY[m.name] = m
    return m


#: Methods renamed in 0.3 (old -> new): the old name still runs, with a DeprecationWarning.
RENAMED_METHODS = {"reactive": "single-step"}


def canonical_method(name: Any) -> Any:
    """``name``, or the name a renamed method has now (with a DeprecationWarning)."""
    if isinstance(name, str) and name in RENAMED_METHODS:
        new = RENAMED_METHODS[name]
        warnings.warn(
            f"method {name!r} is {new!r} since armguard 0.3; the old name is kept for one release",
            DeprecationWarning,
            stacklevel=3,
        )
        return new
    return name


def method(name: str) -> Method:
    """The method called ``name`` (or renamed from it: :data:`RENAMED_METHODS`).

    Raises:
        InvalidParameter: an unknown name, naming the ones there are.
    """
    name = canonical_method(name)
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise InvalidParameter("method", name, " or ".join(repr(m) for m in _REGISTRY)) from None


def method_names() -> list[str]:
    """Every registered method's name."""
    return list(_REGISTRY)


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
        controller: The on-line controller (built with ``reference=``).
        q_start: Joint target of the approach (rad), shape (nq,).
        approach: End of the joint-space phase (s).
    """

    def __init__(self, controller: Any, q_start: np.ndarray, approach: float) -> None:
        self.controller = controller
        self.q_start = np.asarray(q_start, dtype=float)
        self.approach = float(approach)

    @property
    def diagnostics(self) -> Any:
        """The controller's last diagnostics."""
        return self.controller.diagnostics

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (N m), shape (nv,), at time ``t`` (s)."""
        if t < self.approach:
            return self.controller.torque(q, v, t=t, q_ref=self.q_start, check=False)
        return self.controller.torque(q, v, t=t, check=False)


# ---------------------------------------------------------------------------------- builders
def _walls(run: RunSetup) -> list[Wall]:
    """The scenario's walls: all the thesis's local law sees."""
    return [w for w in run.scenario.walls if isinstance(w, Wall)]


def _geometry(sc: Any) -> dict[str, Any]:
    """The planner's ``geometry=`` arguments of a scenario with collision geometry (none else)."""
    if sc.geometry is None:
        return {}
    return {"geometry": sc.geometry, "self_collision": sc.self_collision}


def _planned(run: RunSetup) -> Built:
    """Plan the whole trajectory (:func:`avoidance.plan`), then track it by computed torque."""
    sc, robot = run.scenario, run.robot
    controller = ComputedTorque(robot, kp=run.kp, kv=run.kv)
    planned = plan(
        robot,
        sc.path,
        sc.walls,
        method=run.method,
        points=sc.points if sc.geometry is None else None,
        dt=run.dt,
        hold=sc.hold,
        branch=sc.branch,
        margin=run.margin,
        settings=run.settings,
        **_geometry(sc),
    )
    meta = {
        "kp": controller.kp.tolist(),
        "kv": controller.kv.tolist(),
        "margin": planned.margin,
        "plan_status": planned.status,
        "plan_iterations": planned.iterations,
    }
    figures = {
        "planning_time": planned.planning_time,
        "planned_min_clearance": planned.min_clearance,
    }
    return Built(TrajectoryTracker(controller, planned.trajectory), meta, figures)


def _thesis_law(run: RunSetup) -> Built:
    """The thesis's local law: the reference clipped and inverted every update step."""
    sc = run.scenario
    policy = ThesisLocal(
        run.robot,
        obstacles=_walls(run),
        kp=run.kp,
        kv=run.kv,
        reference=sc.reference(),
        step=run.update_step,
        branch=sc.branch,
    )
    meta = {
        "kp": policy.controller.kp.tolist(),
        "kv": policy.controller.kv.tolist(),
        "update_step": policy.step,
    }
    return Built(policy, meta, {})


def _plain_brake(run: RunSetup) -> Built:
    """The plain brake from the start state (issue 33's test of a start that can keep clear)."""
    policy = PlainBrake(run.robot)
    return Built(policy, {"gain": policy.gain}, {})


def _observed_brake(run: RunSetup) -> Built:
    """The plain brake with the on-line forms' disturbance observer (their defaults)."""
    s, robot = SingleStepSettings(), run.robot
    observer = make_observer(
        s.disturbance_bandwidth, s.disturbance_limit, robot.nv, run.dt, robot.effort_limit
    )
    policy = PlainBrake(robot, observer=observer)
    return Built(policy, {"gain": policy.gain}, {})


def _online(cls: type) -> Callable[[RunSetup], Built]:
    """An on-line form: a joint-space approach for half the hold, then the Cartesian task."""

    def build(run: RunSetup) -> Built:
        sc, robot = run.scenario, run.robot
        extra = {"planner": run.planner} if cls is LocalAvoidance else {}
        if sc.geometry is not None:
            if cls is HorizonAvoidance:
                why = "local or single-step: the look-ahead QP alone has no collision geometry"
                raise InvalidParameter("method", "horizon", why)
            extra.update(geometry=sc.geometry, self_collision=sc.self_collision)
        if sc.orientation is not None:
            extra.update(orientation=sc.orientation)
        controller = cls(
            robot,
            **extra,
            obstacles=sc.walls,
            points=sc.points,
            kp=run.kp,
            kv=run.kv,
            dt=run.dt,
            reference=sc.reference(),
            task_axes=sc.task_axes,
            settings=run.settings,
        )
        policy = ApproachThenTrack(controller, start_configuration(robot, sc), 0.5 * sc.hold)
        meta = {
            "kp": controller.kp.tolist(),
            "kv": controller.kv.tolist(),
            "torque_limit": [float(x) for x in controller.torque_limit],
        }
        if hasattr(controller.s, "horizon"):
            meta.update(horizon=controller.s.horizon, horizon_step=controller.s.horizon_step)
        return Built(policy, meta, {})

    return build


for _m in (
    Method(
        "global-clip",
        "global",
        None,
        (),
        "planning",
        True,
        _planned,
        "the thesis's global technique: the clipped path, IK, computed torque",
    ),
    Method(
        "global-optimize",
        "global",
        OptimizeSettings,
        (),
        "planning",
        False,
        _planned,
        "trajectory optimisation over the whole motion (a sequential QP), then tracking",
    ),
    Method(
        "local",
        "online",
        LocalSettings,
        SINGLE_STEP_FALLBACKS,
        "tick",
        False,
        _online(LocalAvoidance),
        "look-ahead plans beside the loop, tracked every tick (LocalAvoidance)",
    ),
    Method(
        "horizon",
        "online",
        LocalSettings,
        FALLBACKS,
        "tick",
        False,
        _online(HorizonAvoidance),
        "the look-ahead QP alone, solved every tick (HorizonAvoidance, 0.1's local): goes into "
        "the wall on straight moves where its QP stalls",
        baseline=True,
    ),
    Method(
        "single-step",
        "online",
        SingleStepSettings,
        SINGLE_STEP_FALLBACKS,
        "tick",
        False,
        _online(SingleStepAvoidance),
        "the single-step QP every tick (SingleStepAvoidance)",
    ),
    Method(
        "thesis-local",
        "law",
        None,
        (),
        "loop",
        True,
        _thesis_law,
        "the thesis's local law: clip and invert every update step",
        baseline=True,
    ),
    Method(
        "plain-brake",
        "law",
        None,
        (),
        "loop",
        False,
        _plain_brake,
        "computed torque toward rest within the torque limits, blind to obstacles",
        baseline=True,
    ),
    Method(
        "observed-brake",
        "law",
        None,
        (),
        "loop",
        False,
        _observed_brake,
        "the plain brake with the on-line forms' disturbance observer (a plant not the model)",
        baseline=True,
    ),
):
    register_method(_m)

#: The built-in methods, in this order.
METHODS = tuple(method_names())
#: Those that avoid on-line (the thesis's local law among them).
LOCAL_METHODS = tuple(m for m in METHODS if _REGISTRY[m].kind != "global")
