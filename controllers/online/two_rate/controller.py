r"""Look-ahead avoidance in a 1 kHz loop: a plan made beside the loop, tracked every tick.

:class:`LocalAvoidance` runs at two rates, as model-predictive control stacks on real arms do:

- **the plan** (:meth:`~controllers.online.horizon.qp.HorizonAvoidance.plan`, the look-ahead
  QP over 16 knots and 96 ms): asked for every ``replan_ticks`` ticks from the measured state,
  and used ``plan_latency`` ticks later. It starts from the state the arm is predicted to have
  then (the measured state carried along the plan in use), is stamped with its times
  (:class:`~controllers.online.horizon.plan.JointPlan`) and runs in the loop's call, in a worker
  process beside the loop, or in that worker against the wall clock (``planner=``,
  :mod:`.planners`);
- **the tick** (:class:`~controllers.SingleStepAvoidance`'s single-step QP, tens of
  microseconds): every tick it tracks the plan at the current time, the task
  ``a* = a_plan + K_v (v_plan - v) + K_p (q_plan - q)`` (``tracking_kp``, ``tracking_kv``),
  with its own hard rows on the measured state (distances, torque limits, joint limits), so
  that safety never waits for a plan, and a plan that runs into a wall does not take the arm
  in.

The ladder: with no plan yet, or one older than ``max_plan_age``, the tick tracks the reference
itself (the single-step form's behaviour and rows); the tick's own QP falls back as that form's
does (``"qp"``, ``"relaxed"``, ``"brake"``, :data:`~controllers.SINGLE_STEP_FALLBACKS`). A planner
that fails keeps the plan in use; a worker process that dies is started again. ``diagnostics``
adds ``plan_age``, ``plan_time``, ``plan_wait``, ``plans`` and ``planner_status`` to the tick's
report.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from time import perf_counter
from typing import Any

import numpy as np

from avoidance.collision import CapsulePairs
from avoidance.geometry import Obstacle, Point
from avoidance.paths import Path
from avoidance.qp import WorkspaceFactory
from avoidance.qp.active_set import default_workspace
from avoidance.qp.workspace import prefixed_roles
from avoidance.terms.orientation import Orientation
from controllers.online.base import OnlineController
from controllers.online.horizon.plan import JointPlan, PlanRequest, plan_path, tracking
from controllers.online.horizon.qp import HorizonAvoidance, PlanMemory
from controllers.online.report import PlanFigures, TickReport
from controllers.online.settings import (
    SINGLE_STEP_BRAKING,
    LocalSettings,
    SingleStepSettings,
    tick_settings,
)
from controllers.online.setup import Setup
from controllers.online.single_step.controller import SingleStepAvoidance
from controllers.online.single_step.tracked_plan import TrackedPlan
from controllers.online.tick_tasks import PlanAcceleration, ReferenceTask, TickInputs, sampled
from controllers.online.two_rate.planners import MODES, make_planner
from robots.errors import InvalidParameter
from robots.robot import Robot

__all__ = ["LocalAvoidance"]


class LocalAvoidance(OnlineController):
    """On-line avoidance with look-ahead for a 1 kHz loop (the module docstring).

    The arguments every on-line controller takes (``robot``, ``obstacles``, ``points``, ``kp``,
    ``kv``, ``dt``, ``reference``, ``task_axes``, ``torque_limit``, ``joint_kp``, ``joint_kv``,
    ``strict``) mean what :meth:`~controllers.online.setup.Setup.check` says, written there
    once.

    Args:
        settings: :class:`LocalSettings` (the plan's, the schedule and the tracking).
        tick_settings: The tick's :class:`SingleStepSettings` (default :func:`tick_settings`).
        planner: ``"inline"`` (deterministic, the asking call plans), ``"worker"``
            (deterministic, a worker process plans, the due tick waits for it) or
            ``"realtime"`` (the worker, and the tick never waits): :mod:`.planners`.
        workspace: The QP solver factory; the planner's roles are ``"planner.main"`` and
            ``"planner.relaxed"``, the tick's ``"main"`` and ``"relaxed"``.
        planner_class: The planner's class: :class:`HorizonAvoidance` or a subclass (its own
            pieces, e.g. a row family added to the plan).
        tick_class: The tick's class: :class:`SingleStepAvoidance` or a subclass.
        geometry: The URDF's collision geometry kept clear by the tick's hard rows
            (``"collision"``, ``"capsules"`` or a list of names; :class:`SingleStepAvoidance`'s);
            with ``"capsules"`` the plan holds the nearest pairs of the same capsules
            (``settings.plan_geometry_pairs``, :mod:`~controllers.online.horizon.geometry`); with
            the hulls it sees the points only (a plan holding capsules, which hold more than
            the hulls, cannot be kept by a tick that lets the hulls nearer).
        self_collision: The tick keeps those geometries clear of each other too.

    Attributes:
        planner: The look-ahead QP (:class:`~controllers.online.horizon.qp.HorizonAvoidance`).
        tick: The tracking tick (:class:`~controllers.SingleStepAvoidance`).
        runner: Where the plans are made (:mod:`.planners`).
        current_plan: The plan tracked now
            (:class:`~controllers.online.horizon.plan.JointPlan`), or None.
        assembly: The tick's QP.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        obstacles: Sequence[Obstacle],
        points: Sequence[Point] | None = None,
        kp: Any,
        kv: Any = None,
        dt: float = 1e-3,
        reference: Path | None = None,
        task_axes: Sequence[int] | None = None,
        torque_limit: Any = None,
        joint_kp: Any = None,
        joint_kv: Any = None,
        settings: LocalSettings | None = None,
        tick_settings: SingleStepSettings | None = None,
        planner: str = "inline",
        strict: bool = False,
        workspace: WorkspaceFactory = default_workspace,
        planner_class: type[HorizonAvoidance] = HorizonAvoidance,
        tick_class: type[SingleStepAvoidance] = SingleStepAvoidance,
        geometry: str | Sequence[str] | None = None,
        self_collision: bool = False,
        orientation: Orientation | None = None,
    ) -> None:
        common = dict(obstacles=obstacles, points=points, kp=kp, kv=kv, dt=dt, reference=reference)
        common.update(task_axes=task_axes, torque_limit=torque_limit)
        common.update(joint_kp=joint_kp, joint_kv=joint_kv)
        setup = Setup.check(robot, **common, strict=strict)
        super().__init__(setup, LocalSettings() if settings is None else settings, LocalSettings)
        if planner not in MODES:
            raise InvalidParameter("planner", planner, " or ".join(map(repr, MODES)))
        _check_schedule(self.s, self.dt)
        self.mode = planner
        _check_class("planner_class", planner_class, HorizonAvoidance)
        _check_class("tick_class", tick_class, SingleStepAvoidance)
        ticks = _tick_settings(self.s, tick_settings)
        shapes = dict(geometry=geometry, self_collision=self_collision, orientation=orientation)
        self.tick = tick_class(
            robot, **common, settings=ticks, strict=strict, workspace=workspace, **shapes
        )
        plan_settings = replace(self.s, polish=self.s.planner_polish)
        self.planner = planner_class(
            robot,
            **common,
            settings=plan_settings,
            workspace=prefixed_roles(workspace, "planner."),
            single_step=False,
            **_plan_shapes(shapes, self.tick.collision),
        )
        self.collision = self.tick.collision
        self.predictor, self.tick.predicts = self.tick.predictor, False  # here, for both
        self._plan_braking = ticks.braking_deceleration
        self._on_plan: bool | None = None
        self.assembly, self.model = self.tick.assembly, self.tick.model
        self.failures = self.tick.failures
        self._plans_checked(self.tick.gatekeeper)
        self.runner = make_planner(planner, self.planner)
        self._gains, self._flat, self._a_track = tracking(self.model, self.s, self.planner.horizon)
        self._forget()

    def _plans_checked(self, gate: Any) -> None:
        """The planner checks its plans' stops for the gate: replan_ticks + 2 (a late plan)."""
        self.planner.stop_verifier = None if gate is None else gate.verifier
        self.planner.stop_count = self.s.replan_ticks + 2

    def _forget(self) -> None:
        self.current_plan: JointPlan | None = None
        self._waiting: list[JointPlan] = []
        self._k, self._asked, self.ticks, self.plans, self._now = 0, -(10**9), 0, 0, 0.0
        self._plan_time = self._delay = self._elapsed = 0.0
        self._tracking_mode(False)
        self._figures = PlanFigures()
        self._path = _PlanPaths(self.dt)  # the plan as a path for the tick's safety gate
        self._made: tuple | None = None  # (tick, its report), made when read

    def __repr__(self) -> str:
        return (
            f"LocalAvoidance({self.robot.name!r}, obstacles={len(self.obstacles)}, "
            f"points={[p.label for p in self.points]}, kp={self.kp.tolist()}, "
            f"horizon={self.s.horizon}, planner={self.mode!r})"
        )

    @property
    def memory(self) -> PlanMemory:
        """The planner's memory (:class:`PlanMemory`; the worker's own in the worker modes)."""
        return self.planner.memory

    def reset(self) -> None:
        """Forget the plans (a new motion): the next tick starts without one."""
        self.runner.reset()
        self.planner.reset()
        self.tick.reset()
        self._forget()

    def close(self) -> None:
        """Stop the planner's worker process, if any."""
        self.runner.close()

    def __enter__(self) -> LocalAvoidance:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ the tick
    samples_reference = False  # the plans sample the path along their horizon

    def _torque_for(self, inputs: TickInputs, started: float) -> np.ndarray:
        q, v, t, task = inputs
        k, self._now = self._k, t
        self._k += 1
        waited = self._collect(k)  # the plan due now first: the next is predicted along it
        self._ask(k, q, v, t, task)
        if not self.s.plan_latency:
            waited += self._collect(k)
        plan = self._plan_at(t)
        if plan is None:
            self._tracking_mode(False)
            self.tick.stop_plan = None
            tau = self.tick.track(sampled(task, self.reference, t), q, v, t)
            age = np.inf
        else:
            self._tracking_mode(True)
            self.tick.stop_plan = None if self.tick.gatekeeper is None else self._path(plan, t)
            a_track = self._tracking(plan, q, v, t)
            tau = self.tick.track(PlanAcceleration(a_track), q, v, t)
            age = t - plan.requested
        self.ticks += 1
        elapsed = perf_counter() - started - waited
        self._figures = PlanFigures(
            age, self._plan_time, waited, self._delay, self.plans, self.runner.status
        )
        self._elapsed = elapsed
        return tau

    def _ask(self, k: int, q, v, t: float, task: ReferenceTask) -> None:
        """Ask for a plan on the ticks it is due, to start ``plan_latency`` ticks on."""
        s = self.s
        if self.runner.realtime:
            if self.runner.busy or k - self._asked < s.replan_ticks:
                return
        elif k % s.replan_ticks:
            return
        self._asked = k
        base = -1 if self.current_plan is None else self.current_plan.seq
        request = PlanRequest(k, t, s.plan_latency * self.dt, q, v, task, base)
        self.runner.submit(k + s.plan_latency, request)

    def _collect(self, k: int) -> float:
        """Take the plans come in, the newest started by now tracked; the time waited (s)."""
        plans, waited = self.runner.take(k)
        for plan in plans:
            self.plans += 1
            self._plan_time, self._delay = plan.plan_time, self._now - plan.requested
            self._waiting.append(plan)
        while self._waiting and self._waiting[0].t0 <= self._now + 1e-9:
            self.current_plan = self._waiting.pop(0)
        return waited

    def _plan_at(self, t: float) -> JointPlan | None:
        """The plan tracked at ``t`` (s), if it is young enough to track."""
        plan = self.current_plan
        if plan is None or not plan.covers(t) or t - plan.requested > self.s.max_plan_age:
            return None
        return plan

    def _tracking(self, plan: JointPlan, q, v, t: float) -> np.ndarray:
        """The tick's task: the plan's acceleration and a PD law on the state's error (rad/s^2)."""
        return plan.tracking_task(self.model, self._flat, q, v, t, *self._gains, self._a_track)

    def _tracking_mode(self, plan: bool) -> None:
        """The tick's braking row for tracking a plan, or the reference itself.

        With a plan: ``tick_braking_deceleration`` (the plan brakes in time for what comes).
        Without: the single-step form's. (Its null-space term stays on in both: with a plan it
        damps the little self-motion the plan leaves, which the plan's own tracking needs: on
        Fig 4.8 the deviation is 0.4 mm with it, 1.0 mm without.)
        """
        if plan == self._on_plan:
            return
        self._on_plan = plan
        self.tick.set_braking_deceleration(self._plan_braking if plan else SINGLE_STEP_BRAKING)

    # ------------------------------------------------------------------ introspection
    @property
    def diagnostics(self) -> TickReport | dict:
        """The last tick's :class:`~.report.TickReport`, the plan's figures with it."""
        if self._made is None or self._made[0] != self.ticks:
            tick = self.tick.diagnostics
            if not tick:
                return {}
            self._made = (self.ticks, tick.with_plan(self._elapsed, self._figures))
        return self._made[1]

    @property
    def workspace(self):
        """The tick's QP solver."""
        return self.tick.workspace

    @property
    def planner_assembly(self):
        """The plan's QP (:class:`~avoidance.qp.Assembly`)."""
        return self.planner.assembly

    def clearance(self, q: Any, t: float = 0.0) -> tuple[float, np.ndarray]:
        """The gradient-projection criterion at ``q``: ``(H, grad_q H)`` (the planner's)."""
        return self.planner.clearance(q, t)


class _PlanPaths:
    """The plan a tick tracks, as its safety gate takes it, made once per plan."""

    def __init__(self, dt: float) -> None:
        self.dt, self.plan, self.path = dt, None, None

    def __call__(self, plan: JointPlan, t: float) -> TrackedPlan:
        """The plan's path (from the end of the tick at ``t``, s), its stops and start."""
        if self.plan is not plan:
            self.plan, self.path = plan, plan_path(plan)
        return TrackedPlan(self.path.from_origin(t + self.dt - plan.t0), plan.stops, plan.t0)


def _check_class(field: str, given: Any, base: type) -> None:
    if not (isinstance(given, type) and issubclass(given, base)):
        raise InvalidParameter(field, given, f"controllers.{base.__name__} or a subclass")


def _check_schedule(s: LocalSettings, dt: float) -> None:
    """``max_plan_age`` long enough for a plan to be young when it is used, or refused."""
    needed = (s.plan_latency + s.replan_ticks) * dt
    if s.max_plan_age < needed:
        raise InvalidParameter(
            "max_plan_age",
            s.max_plan_age,
            f"at least (plan_latency + replan_ticks) * dt = {needed:g} s, or no plan is "
            "ever young enough",
        )


def _tick_settings(s: LocalSettings, given: SingleStepSettings | None) -> SingleStepSettings:
    if given is None:
        return tick_settings(s)
    if not isinstance(given, SingleStepSettings):
        raise InvalidParameter("tick_settings", given, "a controllers.SingleStepSettings")
    return given


def _plan_shapes(shapes: dict, collision: Any) -> dict:
    """The plan's geometry: the tick's capsules (the same bodies), none with the hulls."""
    if not isinstance(collision, CapsulePairs):
        return dict(orientation=shapes["orientation"])
    return dict(shapes, capsules=collision.capsules)
