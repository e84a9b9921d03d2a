r"""The look-ahead QP: a horizon of joint accelerations, solved by OSQP, one plan per call.

:class:`HorizonAvoidance` solves one sparse QP over a short horizon of joint accelerations.
Called as a controller (:meth:`~HorizonAvoidance.torque`, 0.1's ``LocalAvoidance``) it applies
the first acceleration through ``tau = RNEA(q, v, a_0)`` and starts again at the next tick from
the measured state (receding horizon, one solve a tick: 1.5-3 ms, longer than a 1 kHz tick).
Called as a planner (:meth:`~HorizonAvoidance.plan`) it returns the whole
:class:`~controllers.online.horizon.plan.JointPlan`, which :class:`~controllers.LocalAvoidance`
makes beside its 1 kHz loop and tracks every tick. With ``horizon=1`` it is the classic
one-tick acceleration QP; with a longer horizon it looks ahead along the known reference and
starts to leave a path that runs into a wall before it gets there, which a one-tick law cannot.

Variables (:class:`~controllers.online.horizon.knots.Horizon`), for knots :math:`k = 1..N` at times
:math:`\tau_1 = dt` and :math:`\tau_k = \tau_{k-1} + h`: the accelerations
:math:`a_0 .. a_{N-1}` (held over each interval), the joint displacements :math:`\delta_k` from
the measured configuration and the velocities :math:`v_k`. The QP is the pieces listed in
:meth:`HorizonAvoidance.pieces`, each from :mod:`avoidance.terms`:

- cost: the tool acceleration tracking the Cartesian PD law
  :math:`\ddot x^* = \ddot x_{ref} + K_v(\dot x_{ref} - \dot x) + K_p(x_{ref} - x)`
  (``AccelerationTask``); the tool position and velocity at every knot tracking the reference
  at the knot's time, moved out of the obstacles (``KnotTracking``; for one wall the thesis's
  clipped path, seen 96 ms ahead); smoothing of the applied acceleration from tick to tick;
  gradient projection :math:`\|N_k (a_k - (k_H \nabla H - k_d v_k))\|^2` at every stage; a small
  regularisation;
- rows (a fixed number: a row not needed keeps an infinite bound, so the sparsity never changes
  and OSQP is set up once): the exact double integrator between knots; for every (point,
  obstacle) pair the linearised distance at every knot, a terminal braking row, the
  second-order barrier and the next-tick distance on :math:`a_0`; torque limits, exact on the
  first stage and the RNEA linearised about the plan on the others (with a reserve); joint
  position limits as a barrier on :math:`a_0` and as bounds at every knot; joint velocities at
  every knot.

The linearisation point is the previous tick's solution shifted by one tick and re-integrated
from the measured state (a real-time iteration); it also warm-starts OSQP.

Fallback (:data:`~controllers.FALLBACKS`), in this order, in the same tick, never a NaN
torque:

- ``"qp"``: accepted when OSQP reports *solved* or *solved inaccurate* and the rows acting on
  the applied acceleration hold to their tolerance;
- ``"single-step"``: the single-step QP of :class:`~controllers.SingleStepAvoidance` on the
  measured state, with its own hard rows, tracking the previous plan's acceleration now (or
  the task, before the first plan); its own ladder ends the descent (its relaxed QP, its
  brake). The shifted plan stays the next tick's linearisation point. A plan made for another
  state is never applied unchecked (0.1 applied it and went into the wall);
- with ``single_step=False``, 0.1's ladder: ``"previous"`` (the last plan shifted, if its
  first acceleration still meets those rows), ``"relaxed"`` (the one-stage QP of
  :mod:`avoidance.qp.relaxed`: the barrier, next-tick and joint-barrier rows softened, the
  torque rows hard; the rows softened in ``diagnostics["conflicts"]``), ``"brake"`` (damped
  gravity compensation within the torque limits).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.geometry import Obstacle, Point
from avoidance.paths import Path
from avoidance.qp import Assembly, WorkspaceFactory
from avoidance.qp.active_set import default_workspace
from avoidance.qp.tick_state import TickState
from avoidance.qp.workspace import SOLVED
from avoidance.terms.orientation import Orientation
from controllers.online.base import OnlineController
from controllers.online.fallback import Outcome, brake_torque
from controllers.online.horizon.geometry import with_plan_geometry
from controllers.online.horizon.knots import Horizon
from controllers.online.horizon.ladder import (
    descend,
    exact_workspace,
    osqp_options,
    relaxed_problem,
)
from controllers.online.horizon.pieces import horizon_pieces
from controllers.online.horizon.plan import JointPlan
from controllers.online.horizon.rung import SingleStepRung
from controllers.online.report import TickFigures
from controllers.online.settings import LocalSettings
from controllers.online.setup import Setup
from controllers.online.single_step.controller import SingleStepAvoidance
from controllers.online.single_step.pieces import checked_orientation
from controllers.online.tick_tasks import TickInputs
from robots.robot import Robot

__all__ = ["HorizonAvoidance", "PlanMemory"]


@dataclass
class PlanMemory:
    """What a tick leaves the next.

    Attributes:
        plan: The plan applied (unscaled variables), None before the first tick or after a brake.
        t: Its time (s).
        a_applied: The acceleration applied (rad/s^2), or None.
    """

    plan: np.ndarray | None = None
    t: float | None = None
    a_applied: np.ndarray | None = None


class HorizonAvoidance(OnlineController):
    """The look-ahead QP on the joint accelerations, solved by OSQP at every call.

    The arguments every on-line controller takes (``robot``, ``obstacles``, ``points``, ``kp``,
    ``kv``, ``dt``, ``reference``, ``task_axes``, ``torque_limit``, ``joint_kp``, ``joint_kv``,
    ``strict``) mean what :meth:`~controllers.online.setup.Setup.check` says, written there
    once.

    Args:
        settings: :class:`LocalSettings`.
        workspace: The QP solver factory (default
            :func:`~avoidance.qp.active_set.default_workspace`: OSQP, DAQP for the relaxed QP).
        single_step: Keep the ``"single-step"`` rung of the ladder (a
            :class:`~controllers.SingleStepAvoidance` on the same arm, obstacles and task, with
            :func:`~controllers.tick_settings` and the single-step braking row). Off in
            :class:`~controllers.LocalAvoidance`'s planner, whose tick is that QP already.
        orientation: The tool orientation held (:class:`~avoidance.terms.orientation.Orientation`).
        geometry, self_collision, capsules: The URDF's geometry: its nearest pairs in the QP.

    Attributes:
        diagnostics: The last tick's :class:`~controllers.online.report.TickReport`.
        single_step: The rung's controller, or None.
        assembly: The horizon QP (:class:`~avoidance.qp.Assembly`).
        horizon: Its knots and variables (:class:`~controllers.online.horizon.knots.Horizon`).
        memory: What the last tick left (:class:`PlanMemory`).
    """

    _report_extra = {"plan_age": 0.0}  # noqa: RUF012 (read only): it plans in the tick itself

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
        strict: bool = False,
        workspace: WorkspaceFactory = default_workspace,
        single_step: bool = True,
        orientation: Orientation | None = None,
        geometry: str | Sequence[str] | None = None,
        self_collision: bool = False,
        capsules: Any = None,
    ) -> None:
        common = dict(obstacles=obstacles, points=points, kp=kp, kv=kv, dt=dt, reference=reference)
        common.update(task_axes=task_axes, torque_limit=torque_limit)
        common.update(joint_kp=joint_kp, joint_kv=joint_kv)
        setup = Setup.check(robot, **common, strict=strict)
        s = LocalSettings() if settings is None else settings
        setup = with_plan_geometry(setup, s, geometry, self_collision, capsules)
        super().__init__(setup, s, LocalSettings)
        self.orientation = checked_orientation(orientation)
        rung = dict(common, orientation=self.orientation, geometry=geometry)  # every pair
        rung.update(self_collision=self_collision)
        self.rung = SingleStepRung(robot, rung, self.s, workspace) if single_step else None
        self.horizon = Horizon(setup, self.s, self.orientation)
        self.model, self.data = robot.model, robot.model.createData()
        costs, rows = self.pieces()
        a0 = self.horizon.a[0]
        self.assembly = Assembly(self.horizon.variables, costs, rows, relaxed_block=a0)
        options = osqp_options(self.s)
        self.workspace = workspace(self.assembly.P, self.assembly.A, role="main", **options)
        self.relaxed = relaxed_problem(self.assembly, a0, workspace, self.s, options)
        self.exact = exact_workspace(self.assembly, self.horizon)
        self.memory = PlanMemory()
        self._y: np.ndarray | None = None

    @property
    def single_step(self) -> SingleStepAvoidance | None:
        """The ``"single-step"`` rung's controller, or None (``single_step=False``)."""
        return None if self.rung is None else self.rung.controller

    def pieces(self) -> tuple[list, list]:
        """The cost terms and row families of the horizon QP (:func:`horizon_pieces`)."""
        return horizon_pieces(self.horizon, self.setup, self.s)

    def __repr__(self) -> str:
        return (
            f"HorizonAvoidance({self.robot.name!r}, obstacles={len(self.obstacles)}, "
            f"points={[p.label for p in self.points]}, kp={self.kp.tolist()}, "
            f"horizon={self.s.horizon})"
        )

    def reset(self) -> None:
        """Forget the previous tick (the next one starts from a straight-line linearisation)."""
        self.memory = PlanMemory()
        if self.single_step is not None:
            self.single_step.reset()

    # ------------------------------------------------------------------ the tick
    samples_reference = False  # the knots sample the path along the horizon

    def _torque_for(self, inputs: TickInputs, started: float) -> np.ndarray:
        outcome, primary, state = self._solve(inputs, rung=True)
        tau = self._apply(outcome, state)
        self._report_tick(outcome, primary, state, perf_counter() - started)
        return tau

    def plan(
        self,
        q: Any,
        v: Any,
        x_ref: Any = None,
        xd_ref: Any = None,
        xdd_ref: Any = None,
        *,
        t: float = 0.0,
        q_ref: Any = None,
        v_ref: Any = None,
        a_ref: Any = None,
        requested: float | None = None,
        check: bool = True,
    ) -> JointPlan | None:
        """The horizon's plan from the state ``(q, v)`` at time ``t`` (s), or None.

        The arguments are :meth:`torque`'s; ``requested``: the time of the measured state it was
        asked from (default ``t``; earlier when ``(q, v)`` is a prediction). Only the QP's own
        answer (level ``"qp"``) is returned; on another level the previous plan stays the
        linearisation point and None comes back (``diagnostics`` says why).
        """
        started = perf_counter()
        inputs = self.inputs(
            q, v, x_ref, xd_ref, xdd_ref, t, q_ref, v_ref, a_ref, check=check, sample=False
        )
        outcome, primary, state = self._solve(inputs)
        plan = None if outcome.level != "qp" else self._planned(outcome, state, requested, started)
        self._report_tick(outcome, primary, state, perf_counter() - started)
        return plan

    def _planned(self, outcome: Outcome, state: TickState, requested, started: float):
        """The QP's answer as a :class:`JointPlan`, kept as the next linearisation point."""
        a = outcome.x[: self.horizon.N * self.n].reshape(self.horizon.N, self.n)
        self.memory = PlanMemory(outcome.x, state.t, a[0].copy())
        when, spent = state.t if requested is None else requested, perf_counter() - started
        return JointPlan.from_stages(state.t, state.q, state.v, self.horizon.h, a, when, spent)

    def _solve(self, inputs: TickInputs, rung: bool = False) -> tuple[Outcome, str, TickState]:
        """The tick's state filled into the QP and the ladder descended.

        With the ``"single-step"`` rung when ``rung`` (a tick, not a plan for another
        controller's tick).
        """
        q, v, t, task = inputs
        state = self.horizon.state(q, v, t, self.memory, task)
        self.assembly.fill(state)
        outcome, primary = descend(self, state, task if rung else None)
        return outcome, primary, state

    def _apply(self, outcome: Outcome, state: TickState) -> np.ndarray:
        """The torque of the level reached, and the memory the next tick starts from."""
        n, memory = self.n, self.memory
        if outcome.x is None:
            self.memory = PlanMemory(None, state.t, None)
            return brake_torque(state.M, state.h, state.v, self.s.brake_gain, self.torque_limit)
        plan = outcome.x
        if len(plan) == n:  # the relaxed QP's first stage
            plan = np.zeros(self.nx)
            plan[:n] = outcome.x
        a0 = plan[:n].copy()
        memory.plan, memory.t, memory.a_applied = plan, state.t, a0
        tau = pin.rnea(self.model, self.data, state.q, state.v, a0)
        return np.clip(tau, -self.torque_limit, self.torque_limit)

    def _report_tick(self, outcome: Outcome, primary: str, state: TickState, elapsed: float):
        asm, result = self.assembly, outcome.result
        level = self._count(outcome.level)
        on, rows_on = asm.pairs_on(self.n_pairs)
        y = self._y if outcome.level == "qp" else None
        pair_state, binding = asm.pair_state(self.n_pairs, on, y)
        inaccurate = int(outcome.level != "qp" or result.status != SOLVED)
        figures = TickFigures(
            status=level,
            fallback=outcome.level,
            osqp_status=result.name,
            primary_status=primary,
            iterations=outcome.iterations,
            solve_time=outcome.solve_time,
            update_time=result.update_time,
            tick_time=elapsed,
            violation=outcome.violation,
            inaccurate=inaccurate,
            rows_on=rows_on,
            rows_binding=binding,
            min_distance=state.pairs.nearest,
            task_error=state.task.error,
            conflicts=outcome.conflicts,
            pair_state=pair_state,
        )
        self._store(figures)

    # ------------------------------------------------------------------ introspection
    def clearance(self, q: Any, t: float = 0.0) -> tuple[float, np.ndarray]:
        """The gradient-projection criterion at ``q`` and time ``t`` (s): ``(H, grad_q H)``.

        ``H`` is :func:`~avoidance.terms.clearance_criterion` over every (point, obstacle) pair;
        its gradient ``sum_i dH/dd_i J_d,i^T`` (shape (nv,), 1/rad) is the term the null-space
        cost ascends.
        """
        return self.horizon.clearance(self.robot.check_configuration(q), t)
