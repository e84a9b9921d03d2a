"""The look-ahead QP's ``"single-step"`` fallback: the single-step QP on the measured state.

When the look-ahead QP's answer cannot be used,
:class:`~controllers.online.horizon.qp.HorizonAvoidance` does not apply a plan made for another
state (0.1 did, and went into the wall). It asks a :class:`~controllers.SingleStepAvoidance` on the
same arm, obstacles and task, with its own hard rows on the measured state:

- with a previous plan, to track that plan's acceleration now (the plan is re-integrated from
  the measured state, so its position and velocity are the arm's), with the braking row of a
  tick that tracks a plan (``tick_braking_deceleration``), as
  :class:`~controllers.LocalAvoidance`'s tick does;
- before the first plan, to track the task itself, with the single-step form's braking row.

Its own ladder ends the descent: its QP (level ``"single-step"``), its relaxed QP
(``"relaxed"``, the rows it softened in ``conflicts``) or its brake (``"brake"``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pinocchio as pin

from avoidance.qp.tick_state import TickState
from avoidance.qp.workspace import SolveResult, WorkspaceFactory, prefixed_roles
from controllers.online.fallback import Outcome
from controllers.online.settings import SINGLE_STEP_BRAKING, LocalSettings, tick_settings
from controllers.online.single_step.controller import SingleStepAvoidance
from controllers.online.tick_tasks import PlanAcceleration, ReferenceTask, sampled
from robots.robot import Robot

__all__ = ["SingleStepRung"]


class SingleStepRung:
    """The rung's controller and the outcome of its tick.

    Args:
        robot: The arm.
        common: The look-ahead controller's shared arguments (obstacles, points, gains...).
        settings: Its :class:`LocalSettings` (the rung's are :func:`tick_settings` of them).
        workspace: Its workspace factory; the rung's roles are prefixed ``"single-step."``.

    Attributes:
        controller: The :class:`~controllers.SingleStepAvoidance`.
    """

    def __init__(
        self,
        robot: Robot,
        common: dict[str, Any],
        settings: LocalSettings,
        workspace: WorkspaceFactory,
    ) -> None:
        # no safety gate: the rung answers only the ticks where the look-ahead QP failed, and
        # a gate must see every command sent to keep its stop
        self.controller = SingleStepAvoidance(
            robot,
            **common,
            settings=replace(tick_settings(settings), verified_stop=False),
            workspace=prefixed_roles(workspace, "single-step."),
        )
        self.plan_braking = settings.tick_braking_deceleration
        self.model, self.data = robot.model, robot.model.createData()

    def outcome(
        self, state: TickState, task: ReferenceTask, result: SolveResult, has_plan: bool
    ) -> Outcome:
        """The rung's tick at the look-ahead QP's ``state`` .

        Args:
            state: The tick's state; its ``plan`` is the previous plan shifted to now.
            task: What the tick's call asked to track.
            result: The look-ahead QP's failed solve (reported as the primary status).
            has_plan: Whether ``state.plan`` comes from a previous plan.

        Returns:
            The outcome; its ``x`` is the shifted plan with the acceleration applied as its
            first stage.
        """
        ctl, q, v, t = self.controller, state.q, state.v, state.t
        if has_plan:
            ctl.set_braking_deceleration(self.plan_braking)
            tau = ctl.track(PlanAcceleration(state.plan[: len(v)]), q, v, t)
        else:
            ctl.set_braking_deceleration(SINGLE_STEP_BRAKING)
            tau = ctl.track(sampled(task, ctl.reference, t), q, v, t)
        d = ctl.diagnostics
        plan = state.plan.copy()
        plan[: len(v)] = pin.aba(self.model, self.data, q, v, tau)
        level = "single-step" if d.fallback == "qp" else d.fallback
        iterations = result.iterations + d.iterations
        solve_time = result.solve_time + d.solve_time
        return Outcome(level, plan, result, d.violation, tuple(d.conflicts), iterations, solve_time)
