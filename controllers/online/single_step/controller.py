r"""The single-step avoidance QP: the fast form, for loops at 1 kHz and more.

:class:`SingleStepAvoidance` solves, every control tick, one small QP on the joint accelerations
``a`` (nv variables) with one persistent OSQP workspace, and returns ``tau = M a + h`` (equal to
Pinocchio's RNEA at ``(q, v, a)``; tested). It is the form pink and mink have (one step, no
look-ahead), on the acceleration level, with hard rows. Its pieces (:meth:`pieces`, from
:mod:`avoidance.terms`, the same classes as the look-ahead form's):

- cost: the task ``1/2 |S (J a + Jdot v - x*)|^2``, the Cartesian PD acceleration on the task
  axes ``S`` (or a joint PD law when a joint reference is given); the null-space term
  ``w/2 |a - a_n|^2`` with ``a_n = k_g grad_q H - k_d v (+ k_p (q_posture - q))``, gradient
  projection on the clearance criterion with a weight far below the task's, so that it acts in
  the task's null space (and an optional posture pull, the "posture task" of pink and mink); a
  tiny regularisation;
- one row per (point, obstacle) pair, on when the pair is near or closing in: the tightest of
  the second-order barrier, the next-tick distance and the braking row (the same row vector
  ``g J``, so one row with the largest lower bound); torque limits; one row per joint with the
  tightest of the position barrier and the next tick's velocity limit.

The tick is written for speed: frame ids resolved once (:class:`~.frames.PointFrames`), one
Pinocchio pass for every point's Jacobian and acceleration, the arithmetic in compiled calls
(:mod:`controllers.online.single_step.kernels`) writing the assembly's buffers in place, fixed
sparsity. When the cost's own minimum holds every row it is the answer, exactly, and OSQP is not
called (:mod:`~controllers.online.solver`); else OSQP's C solver is updated in place and
warm-started from the last answer. A *solved* answer is trusted to OSQP's tolerance, any other is
checked row by row; should it fail, the ladder goes on in the same tick: ``"relaxed"``
(:mod:`avoidance.qp.relaxed`: distance and joint rows softened, the rows in conflict
reported) and then ``"brake"``.

For a look-ahead that brakes in time for what comes (and tracks far better near walls), use
:class:`~controllers.LocalAvoidance`; this class trades that for a tick of tens of microseconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from time import perf_counter
from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.geometry import Obstacle, Point
from avoidance.paths import Path
from avoidance.qp import Assembly, Block, RelaxedProblem, Variables
from avoidance.qp.active_set import default_workspace
from avoidance.qp.workspace import SOLVED, WorkspaceFactory
from avoidance.terms.orientation import Orientation
from controllers.online.base import OnlineController
from controllers.online.frames import PointFrames
from controllers.online.observer import make_observer
from controllers.online.predictor import make_predictor
from controllers.online.settings import SingleStepSettings
from controllers.online.setup import Setup
from controllers.online.single_step import kernels
from controllers.online.single_step.answer import CHECKED, answer
from controllers.online.single_step.fill import FusedFill
from controllers.online.single_step.gate import Gatekeeper
from controllers.online.single_step.pieces import (
    checked_orientation,
    orientation_costs,
    single_step_pieces,
)
from controllers.online.solver import TickSolver
from controllers.online.tick_tasks import (
    JointTask,
    PlanAcceleration,
    TickInputs,
    TickTask,
    ToolTask,
)
from robots.moved import renamed
from robots.robot import Robot
from robots.validate import as_scalar

__all__ = ["SingleStepAvoidance"]


class SingleStepAvoidance(OnlineController):
    """Single-step acceleration-level avoidance QP on OSQP (the module docstring).

    The arguments every on-line controller takes (``robot``, ``obstacles``, ``points``, ``kp``,
    ``kv``, ``dt``, ``reference``, ``task_axes``, ``torque_limit``, ``joint_kp``, ``joint_kv``,
    ``strict``, ``geometry``, ``self_collision``) mean what
    :meth:`~controllers.online.setup.Setup.check` says, written there once.

    Args:
        posture: Configuration of the posture pull (default the first q seen).
        settings: :class:`SingleStepSettings`.
        workspace: The QP solver factory (default
            :func:`~avoidance.qp.active_set.default_workspace`: OSQP, DAQP for the relaxed QP).
        orientation: The tool frame's orientation held too (:class:`~avoidance.terms.Orientation`).

    Attributes:
        diagnostics: The last tick's :class:`~controllers.online.report.TickReport`.
        acceleration: The joint acceleration (rad/s^2) of the last torque, (nv,).
        phase_times: Wall time (s) of the last tick's phases, in :attr:`PHASES` order.
        assembly: The QP (:class:`~avoidance.qp.Assembly`), its buffers filled by the kernels.
    """

    #: The phases timed in :attr:`phase_times`; on a tick the unconstrained optimum answers,
    #: ``osqp_update`` is 0 and ``osqp_solve`` is that step's time.
    PHASES = ("kinematics", "distances", "qp_build", "osqp_update", "osqp_solve", "torque")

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
        posture: Any = None,
        settings: SingleStepSettings | None = None,
        strict: bool = False,
        workspace: WorkspaceFactory = default_workspace,
        geometry: str | Sequence[str] | None = None,
        self_collision: bool = False,
        orientation: Orientation | None = None,
    ) -> None:
        common = dict(obstacles=obstacles, points=points, kp=kp, kv=kv, dt=dt, reference=reference)
        common.update(task_axes=task_axes, torque_limit=torque_limit, strict=strict)
        settings = SingleStepSettings() if settings is None else settings
        reach, look = (
            getattr(settings, k, 0.0) for k in ("activation_distance", "activation_time")
        )
        ahead = dict(reach=reach, look_ahead=look)  # a bad settings type: refused below
        geometry = dict(geometry=geometry, self_collision=self_collision, **ahead)
        setup = Setup.check(robot, **common, joint_kp=joint_kp, joint_kv=joint_kv, **geometry)
        super().__init__(setup, settings, SingleStepSettings)
        self.posture = None if posture is None else robot.check_configuration(posture, "posture")
        self._posture_given = self.posture
        self._pull = bool(self.s.posture_gain)  # a posture pull: its error is needed
        self.frames = PointFrames(robot, self.points)
        self.model, self.data = self.frames.model, self.frames.data
        self.orientation = checked_orientation(orientation)
        self.variables = Variables()
        self.a = self.variables.add("a0", self.n)
        #: The pieces the compiled kernels fill (:func:`single_step_pieces`).
        self.kernel_pieces = single_step_pieces(setup, self.s, self.a)
        self.assembly = Assembly(self.variables, *self.pieces(), relaxed_block=self.a)
        self.fill = FusedFill(self.assembly, self.kernel_pieces, self.frames, setup, self.s)
        s = self.s
        args = (s.disturbance_bandwidth, s.disturbance_limit, self.n, self.dt, self.torque_limit)
        self.observer = make_observer(*args)
        self.predictor = make_predictor(self.model, self.dt, s.state_delay, self.observer)
        self.sensing = self.predictor or self.observer  # what corrects h and hears the torque
        self.workspace, self.relaxed = _workspaces(workspace, self.assembly, self.a, self.s)
        self.solver = TickSolver(self.assembly, self.workspace)
        self.phase_times = np.zeros(len(self.PHASES))
        self.acceleration = np.zeros(self.n)
        self.gatekeeper = Gatekeeper.made_for(self.frames, setup, self.s)
        self.stop_plan = None  # the plan tracked, as a path for the gate (LocalAvoidance's)
        _warm_up(self)

    def pieces(self) -> tuple[list, list]:
        """The single-step QP's cost terms and row families, the kernels' own first.

        After :func:`single_step_pieces`' come those the kernels do not fill (the tool's
        orientation).
        """
        kernels = self.kernel_pieces
        return [*kernels.costs, *orientation_costs(self.robot, self.a, self.orientation)], list(
            kernels.rows
        )

    def __repr__(self) -> str:
        return (
            f"SingleStepAvoidance({self.robot.name!r}, obstacles={len(self.obstacles)}, "
            f"points={[p.label for p in self.points]}, kp={self.kp.tolist()})"
        )

    def reset(self) -> None:
        """Forget the warm start, the posture seen and the gate's stop (a new motion)."""
        self.solver.reset()
        self.posture, self.ticks = self._posture_given, 0
        self.fill.forget()
        for part in (self.observer, self.gatekeeper, self.predictor):
            if part is not None:
                part.reset()

    def set_braking_deceleration(self, b: float) -> None:
        """The braking row's deceleration ``b`` (m/s^2, > 0) from the next tick (no rebuild)."""
        self.fill.set_braking(as_scalar("b", b, low=0.0, low_open=True))

    # ------------------------------------------------------------------ the tick
    def _torque_for(self, inputs: TickInputs, started: float) -> np.ndarray:
        return self.track(inputs.task, inputs.q, inputs.v, inputs.t, started)

    def track(self, task: TickTask, q, v, t: float, started: float | None = None) -> np.ndarray:
        """Joint torques (N m), (nv,), for a typed ``task`` (:mod:`~.tick_tasks`) at ``(q, v)``.

        The tick itself, its inputs taken as they are (checked, and brought to now where the
        state is late); ``started`` (s, ``perf_counter``): when the call began, for its time.
        """
        started = perf_counter() if started is None else started
        if self.posture is None:
            self.posture = np.array(q, dtype=float)
        M, h = self._kinematics(q, v)
        h = h if self.sensing is None else self.sensing.correct(M, h, v, t)
        t1 = perf_counter()
        rows_on, nearest = self.fill.pairs(t, M, h)
        t2 = perf_counter()
        posture_error = pin.difference(self.model, q, self.posture) if self._pull else self._zero
        task_error = self.fill.qp(q, v, M, h, task, nearest, posture_error)
        if not self.fill.fused:  # pieces added after the kernels' own fill themselves
            self.fill.extras(q, v, t, M, h, self.acceleration)
        t3 = perf_counter()
        result = self.solver.unconstrained() if self.s.unconstrained_first else None
        if result is None:
            result, t4 = self.solver.osqp(self.fill.data, self.acceleration)
        else:
            t4 = t3  # no update: the unconstrained answer's time counts as the solve's
        t5 = perf_counter()
        tau, t6 = answer(self, result, M, h, v, started, (rows_on, nearest, task_error))
        if self.gatekeeper is not None:
            tau, self.acceleration = _gated(self, q, v, t, tau, M, h)
            t6 = perf_counter()
            self._tick = self._tick._replace(tick_time=t6 - started)  # the gate's part too
        _phases(self.phase_times, started, t1, t2, t3, t4, t5, t6)
        if self.sensing is not None:
            self.sensing.applied(tau)
        return tau

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every frame's terms from one Pinocchio pass; ``(M, h)`` (M's upper triangle set)."""
        self.frames.update(q, v, kernels)
        model, data = self.model, self.data
        return pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)


def _warm_up(ctl: SingleStepAvoidance) -> None:
    """Run every kernel of ``ctl`` once at rest (numba compiles it now, not in a tick)."""
    q, zero, zero3 = pin.neutral(ctl.model), ctl._zero, ctl._zero3
    M, h = ctl._kinematics(q, zero)
    ctl.fill.pairs(0.0, M, h)
    for task in (ToolTask(zero3, zero3, zero3), JointTask(q, zero, zero), PlanAcceleration(zero)):
        ctl.fill.qp(q, zero, M, h, task, np.inf, zero)
    ctl.fill.finish(M, zero, h, np.zeros(ctl.n_rows), np.zeros(ctl.n))
    ctl.solver.unconstrained()
    ctl.solver.reset()
    ctl.fill.forget()
    if ctl.gatekeeper is not None:
        ctl.gatekeeper.warm_up(q, M, h)
    if ctl.observer is not None:
        ctl.observer.correct(M, h, zero, 0.0)
        ctl.observer.reset()


def _phases(times: np.ndarray, t0, t1, t2, t3, t4, t5, t6) -> None:
    """The phases' wall times (s) into ``times`` (6,) from the tick's time stamps (s)."""
    times[0], times[1], times[2] = t1 - t0, t2 - t1, t3 - t2
    times[3], times[4], times[5] = t4 - t3, t5 - t4, t6 - t5


def _gated(ctl: SingleStepAvoidance, q, v, t: float, tau, M, h) -> tuple[np.ndarray, np.ndarray]:
    """The tick's torque through its safety gate: ``(tau, acceleration)`` to send."""
    bias = None if ctl.observer is None else ctl.observer.estimate
    k = ctl.fill.point_pairs  # the points' clearances this tick, point-major: (m, o)
    near = ctl.fill.d[:k].reshape(len(ctl.points), -1) if k else None
    plan = ctl.stop_plan
    return ctl.gatekeeper.gate(q, v, t, ctl.acceleration, tau, M, h, plan, bias, near)


def _workspaces(
    workspace: WorkspaceFactory, asm: Assembly, a: Block, s: SingleStepSettings
) -> tuple:
    """The single-step QP's workspace and its relaxed fallback, set up once."""
    main = workspace(
        asm.P,
        asm.A,
        role="main",
        clip_bounds=False,
        eps_abs=s.eps,
        eps_rel=s.eps,
        max_iter=s.max_iter,
        rho=s.rho,
        polishing=False,
        warm_starting=True,
        adaptive_rho_interval=25,
        check_termination=s.check_termination,
    )
    relaxed = RelaxedProblem(
        asm,
        a,
        workspace=workspace,
        slack_unit=1.0,
        usable=(SOLVED, *CHECKED),
        conflict_tolerance=s.violation_tolerance,
        eps_abs=s.eps,
        eps_rel=s.eps,
        max_iter=4 * s.max_iter,
        rho=s.rho,
        polishing=True,
        eps_prim_inf=1e-12,
        eps_dual_inf=1e-12,
    )
    return main, relaxed


#: 0.2's name of :class:`SingleStepAvoidance`, kept for one release (a DeprecationWarning).
__getattr__ = renamed(__name__, {"ReactiveAvoidance": "SingleStepAvoidance"})
