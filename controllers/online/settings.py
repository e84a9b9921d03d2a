"""The tuning of the two on-line forms: flat frozen dataclasses, one field validator.

Both classes declare every field with :func:`robots.settings.setting` (what it holds and its
unit) and are checked by :func:`robots.settings.check_settings`. Where the two forms share a
name, it means the same quantity: ``safety_distance``, ``activation_distance``,
``barrier_gains``, ``joint_barrier_gains``, ``influence_distance``, ``nullspace_gain``,
``nullspace_damping``, ``brake_gain``, ``max_iter``, ``rho``.

Renamed in 0.2 (the old names still work, in the constructor and as attributes): the single-step
form's ``braking_time`` is :attr:`SingleStepSettings.activation_time` (the look-ahead time of its
row activation; the look-ahead form's ``braking_time`` is its terminal rows' ``T_b``),
``slack_weight`` is :attr:`SingleStepSettings.acceleration_slack_weight` (per (m/s^2)^2; the
look-ahead form's is per m^2) and ``check_tolerance`` is
:attr:`SingleStepSettings.violation_tolerance` (in the rows' own units; the look-ahead form's is
in metres over one tick).
"""

from __future__ import annotations

from dataclasses import dataclass

from robots.errors import InvalidParameter
from robots.moved import renamed
from robots.settings import aliases, check_settings, setting

__all__ = ["SINGLE_STEP_BRAKING", "LocalSettings", "SingleStepSettings", "tick_settings"]


@dataclass(frozen=True)
class LocalSettings:
    """Tuning of :class:`~controllers.LocalAvoidance` (defaults used for every thesis scenario).

    Attributes:
        horizon: Number of knots ``N`` (1: a one-tick QP).
        horizon_step: Spacing ``h`` of the knots (s).
        fine_steps: The first ``fine_steps`` knot intervals are ``fine_step`` long instead
            (finer resolution where the plan is applied, coarser look-ahead after).
        fine_step: Their length (s).
        tracking_weight: Weight of the knot tool-position tracking (1/m^2, per unit horizon time).
        velocity_weight: Weight of the knot tool-velocity tracking relative to the position's
            (s^2): a velocity error of 1 m/s costs as much as a position error of
            ``sqrt(velocity_weight)`` m. It damps the plan, which otherwise would race to a far
            target at the velocity limits.
        acceleration_weight: Weight of the first-stage tool-acceleration PD term ((m/s^2)^-2).
        nullspace_weight: Weight of the gradient-projection term ((rad/s^2)^-2).
        nullspace_gain: ``k_H``, gain on the clearance gradient (1/s^2: rad/s^2 of goal
            acceleration per 1/rad of ``grad_q H``, radians counted as 1).
        nullspace_damping: ``k_d`` (1/s), the self-motion damping.
        influence_distance: ``d_inf`` of the clearance criterion (m).
        regularization: Weight of ``|a_k|^2`` ((rad/s^2)^-2).
        smoothing_weight: Weight of ``|a_0 - a_0(previous tick)|^2`` ((rad/s^2)^-2): it keeps the
            applied acceleration from chattering between ticks.
        max_task_error: The tool error the task acts on is saturated at this norm (m): a
            reference farther away (or jumping through a wall) is shifted, along the whole
            horizon, to this distance from the tool, so it pulls no harder than one this far.
        max_joint_error: The same for the joint-space task (rad).
        task_damping: Damping ``lambda`` of the task pseudo-inverse (m), for ``N``.
        barrier_gains: ``(alpha_0, alpha_1)`` of the wall barrier (1/s).
        joint_barrier_gains: The same for the joint position limits (1/s).
        safety_distance: ``d_s`` (m): the distance every point keeps from every obstacle.
        activation_distance: A (point, obstacle) row is switched on when the predicted distance is
            below this (m); farther rows keep an infinite bound.
        braking_time: ``T_b`` (s) of the terminal rows: at the end of the horizon every point
            must be able to stop before its obstacles at a constant deceleration lasting
            ``T_b``, i.e. ``d_N + (T_b / 2) d_dot_N >= d_s`` (a point racing at a wall is seen
            before the horizon reaches it).
        plan_torque_fraction: The stages after the first plan with this fraction of the torque
            limits (the first, applied, has all of it): the reserve absorbs what the linearised
            plan mispredicts, so that a planned braking can be carried out.
        brake_gain: ``k_b`` of the ``"brake"`` fallback (1/s).
        acceleration_scale: Variable scaling of the QP (rad/s^2): accelerations are solved in
            units of it, velocities of it times ``h``, displacements of it times ``h^2``.
        slack_weight: Cost of the relaxed fallback's slacks (per m^2: its soft rows are
            expressed as distances, or rad^2 for the joint barrier).
        eps_abs: OSQP's absolute tolerance (OSQP's default, 1e-3, lets rows be missed by 1e-4
            and more).
        eps_rel: OSQP's relative tolerance.
        max_iter: OSQP iteration limit per solve.
        rho: OSQP's initial ADMM step.
        adaptive_rho_interval: OSQP adapts rho every this many iterations (a fixed interval, so
            runs are reproducible: OSQP's default adapts on measured time).
        polish: OSQP solution polishing.
        check_tolerance: A solution is rejected when applying its first acceleration for one
            tick would miss a distance or joint-position row by more than this (m or rad).
        torque_tolerance: ... or a torque limit by more than this fraction of ``1 + limit``;
            the torque is then clipped to the limits exactly.
        replan_ticks: :class:`~controllers.LocalAvoidance` asks for a new plan every this many
            control ticks (10 at 1 kHz: 100 plans a second).
        plan_latency: ... and uses it this many ticks after the state it was asked from; the
            plan starts from that state predicted along the plan in use, so that it starts
            where the arm will be (0: at once, the plan made in the asking call).
        max_plan_age: A plan older than this (s, from the state it was planned from) is not
            tracked any more: the tick tracks the reference itself, as the single-step form
            does, until a new plan comes.
        tracking_kp: Stiffness of the tick's tracking of the plan (1/s^2, per joint): the
            tick's task is ``a_plan + kv (v_plan - v) + kp (q_plan - q)``.
        tracking_kv: Its damping (1/s).
        tick_braking_deceleration: ``b`` of the tick's braking row while it tracks a plan
            (m/s^2): the plan already brakes in time for what comes (its knot and terminal rows),
            so the tick's row only catches what the plan did not foresee; the single-step
            form's own 5 m/s^2 would hold the arm back from a plan it can follow. Without a
            plan the tick's rows are the single-step form's.
        braking_share: The share of the torque limits' deceleration the tick's braking row
            counts on (:class:`SingleStepSettings`'s): more than the single-step form's, as the
            plan brakes in time; the rest is the margin for a plant heavier than the model (on
            a plant up to a fraction ``e`` heavier, use at most ``1/(1+e)``). Why 0.8: the
            CHANGELOG.
        planner_polish: OSQP's polishing in :class:`~controllers.LocalAvoidance`'s plans (``polish``
            is :class:`~controllers.online.horizon.qp.HorizonAvoidance`'s own). Off by default:
            the tick's hard rows hold the plan's safety, and a plan is faster without it.
        disturbance_bandwidth: Bandwidth of the tick's disturbance observer (rad/s,
            :mod:`~controllers.online.observer`, :class:`SingleStepSettings`'s); 0: off. The
            look-ahead QP alone (:class:`~controllers.online.horizon.qp.HorizonAvoidance`) has none.
        disturbance_limit: Bound on its estimate, a fraction of each joint's torque limit.
        verified_stop: The tick's safety gate (:class:`SingleStepSettings`'s): every torque sent
            is part of a stop verified on the model, the plan's path the first tried.
        stop_model_error: How much heavier than the model the plant may be, for the gate's
            stops (:class:`SingleStepSettings`'s; 0: the plant is the model).
        stop_torque_share: The share of the torque limits a stop may use
            (:class:`SingleStepSettings`'s).
        state_delay: How many periods old the measured state is (:class:`SingleStepSettings`'s;
            :class:`~controllers.LocalAvoidance` brings the state forward for its plans and its
            tick; :class:`~controllers.online.horizon.qp.HorizonAvoidance` alone does not).
        plan_geometry_pairs: With the geometry as capsules, how many of their pair groups (the
            nearest over the horizon) get rows in the plan, now and at every knot
            (:mod:`~controllers.online.horizon.geometry`); the tick holds every pair. 0: the plan
            sees the points only (as it does with the hulls).
    """

    horizon: int = setting(16, "count")
    horizon_step: float = setting(6e-3, "positive", "s")
    fine_steps: int = setting(0, "count", low=0)
    fine_step: float = setting(2e-3, "positive", "s")
    tracking_weight: float = setting(1e6, "positive", "1/m^2")
    velocity_weight: float = setting(3e-3, "nonnegative", "s^2")
    acceleration_weight: float = setting(1e-4, "nonnegative", "(m/s^2)^-2")
    nullspace_weight: float = setting(1e-2, "nonnegative", "(rad/s^2)^-2")
    nullspace_gain: float = setting(20.0, "nonnegative", "1/s^2")
    nullspace_damping: float = setting(10.0, "nonnegative", "1/s")
    influence_distance: float = setting(0.1, "positive", "m")
    regularization: float = setting(1e-5, "nonnegative", "(rad/s^2)^-2")
    smoothing_weight: float = setting(1e-4, "nonnegative", "(rad/s^2)^-2")
    max_task_error: float = setting(0.05, "positive", "m")
    max_joint_error: float = setting(3.2, "positive", "rad")
    task_damping: float = setting(1e-3, "positive", "m")
    barrier_gains: tuple[float, float] = setting((400.0, 400.0), "gains", "1/s")
    joint_barrier_gains: tuple[float, float] = setting((40.0, 40.0), "gains", "1/s")
    safety_distance: float = setting(0.0, "nonnegative", "m")
    activation_distance: float = setting(0.15, "positive", "m")
    braking_time: float = setting(0.1, "positive", "s")
    plan_torque_fraction: float = setting(0.8, "positive")
    brake_gain: float = setting(20.0, "positive", "1/s")
    acceleration_scale: float = setting(100.0, "positive", "rad/s^2")
    slack_weight: float = setting(1e8, "positive", "1/m^2")
    eps_abs: float = setting(1e-5, "positive")
    eps_rel: float = setting(1e-5, "positive")
    max_iter: int = setting(4000, "count")
    rho: float = setting(0.1, "positive")
    adaptive_rho_interval: int = setting(100, "count")
    polish: bool = setting(True, "flag")
    check_tolerance: float = setting(1e-5, "positive", "m")
    torque_tolerance: float = setting(1e-4, "positive")
    replan_ticks: int = setting(10, "count")
    plan_latency: int = setting(10, "count", low=0)
    max_plan_age: float = setting(0.05, "positive", "s")
    tracking_kp: float = setting(400.0, "positive", "1/s^2")
    tracking_kv: float = setting(40.0, "nonnegative", "1/s")
    tick_braking_deceleration: float = setting(100.0, "positive", "m/s^2")
    braking_share: float = setting(0.8, "fraction")
    planner_polish: bool = setting(False, "flag")
    disturbance_bandwidth: float = setting(150.0, "nonnegative", "rad/s")
    disturbance_limit: float = setting(0.5, "positive")
    plan_geometry_pairs: int = setting(8, "count", low=0)
    verified_stop: bool = setting(True, "flag")
    stop_model_error: float = setting(0.0, "nonnegative")
    stop_torque_share: float = setting(0.8, "fraction")
    state_delay: int = setting(0, "count", "ticks", low=0)

    def __post_init__(self) -> None:
        check_settings(self)
        if self.fine_steps > self.horizon:
            raise InvalidParameter("fine_steps", self.fine_steps, "an integer in [0, horizon]")


@aliases(
    braking_time="activation_time",
    slack_weight="acceleration_slack_weight",
    check_tolerance="violation_tolerance",
)
@dataclass(frozen=True)
class SingleStepSettings:
    """Tuning of :class:`~controllers.SingleStepAvoidance`.

    Attributes:
        nullspace_weight: Weight of the null-space term against the task's 1 (dimensionless).
        nullspace_gain: ``k_g``, gain on the clearance gradient (1/s^2: rad/s^2 of goal
            acceleration per 1/rad of ``grad_q H``, radians counted as 1).
        nullspace_damping: ``k_d`` (1/s).
        posture_gain: ``k_p`` of the posture pull (1/s^2); 0: none. The posture is the first
            configuration the controller sees unless ``posture=`` is given.
        influence_distance: ``d_inf`` of the clearance criterion (m).
        regularization: ``epsilon`` (dimensionless).
        barrier_gains: ``(a0, a1)`` of the second-order distance barrier (1/s).
        joint_barrier_gains: The same for the joint position limits (1/s).
        safety_distance: ``d_s`` (m): the rows keep every pair at least this far.
        activation_distance: A pair's row is on when it is nearer than this (m) ...
        activation_time: ... or would be within this time (s) at its approach speed, plus its
            stopping distance at ``braking_deceleration`` (was ``braking_time``).
        braking_deceleration: The largest ``b`` (m/s^2): a pair approaches no faster than it
            can stop at its own ``b`` (``d_dot >= -sqrt(2 b (d - d_s))``, held as a barrier of
            gain ``braking_gain``), which is this or less where the torque limits give less.
        braking_share: A pair's ``b`` is at most this share of the deceleration that torques
            within the limits give it at the tick's state, divided by the barrier's peak on
            the braking curve, so that no row on the curve asks more than that share (of the
            model's deceleration: a plant heavier than the model has less). See
            :func:`~avoidance.terms.formulas.braking_decelerations` and
            :func:`~avoidance.terms.formulas.braking_peak`.
        braking_gain: ``k`` (1/s) of that barrier.
        brake_gain: Damping of the last fallback (1/s).
        acceleration_slack_weight: Weight of the relaxed fallback's distance slacks (per
            (m/s^2)^2: its soft rows are in m/s^2); its joint slacks weigh 1000 times more: the
            distance rows give way first (was ``slack_weight``).
        eps: OSQP's absolute and relative tolerances.
        max_iter: OSQP's iteration cap.
        rho: OSQP's initial step.
        check_termination: OSQP checks convergence every this many iterations.
        violation_tolerance: A solution other than *solved* that misses a hard row by more than
            this (in the row's units, m/s^2 or rad/s^2: 1e-3 m/s^2 moves a point 5e-10 m in a
            1 ms tick; for a torque row this times ``1 + limit``, N m) counts as failed (was
            ``check_tolerance``).
        disturbance_bandwidth: Bandwidth of the disturbance observer (rad/s,
            :mod:`~controllers.online.observer`): the joint torque the model does not explain,
            estimated and compensated in the torque and the torque rows; 0: off. 150 is a 7 ms
            lag; with a known ``state_delay`` it can be faster (600 on the mismatched plant,
            ``benchmarks/falsify.py``). The figures behind both: the CHANGELOG and
            ``benchmarks/results/robustness.md``.
        disturbance_limit: Bound on that estimate, as a fraction of each joint's torque limit.
        unconstrained_first: Try the cost's own minimum before OSQP: when it holds every row it
            is the QP's answer exactly (every multiplier 0; ``diagnostics["osqp_status"]`` is
            ``"unconstrained optimum"``) and OSQP is neither updated nor run that tick
            (:mod:`avoidance.qp.unconstrained`). False: OSQP every tick.
        verified_stop: Send a torque only when a stop from the state it leads to is verified on
            the model, else the last verified stop's own command
            (:mod:`~controllers.online.single_step.gate`). False: the rows alone.
        stop_torque_share: The share of the torque limits a verified stop may use; the rest is
            the reserve for the feedback that keeps the arm on it.
        stop_samples: The intervals a stop's torque is checked on (its clearance: 2, halved
            where the bound is loose).
        stop_max_time: The longest stop verified (s).
        stop_hold: With obstacles that move, the arm at rest after a stop is checked against
            them for this long too (s).
        stop_model_error: How much heavier than the model the plant may be (a fraction): a
            stop decelerates that much less there, so each pair's approach over a stop is
            counted that much longer, and the plain brake (the first backup) is rolled out on
            the model and on a plant that much heavier, the worse taken (0: the plant is the
            model).
        stop_blend: A plan's path is moved onto the state, its offset in velocity blended out
            over this (s).
        stop_tolerance: A stop is verified down to the level less this (m).
        stop_kp: Stiffness of the PD law that tracks a backup stop (1/s^2).
        stop_kv: Its damping (1/s); ``2 sqrt(stop_kp)`` (critical) is what the stray bound
            assumes.
        plain_brake_gain: ``k`` of the plain brake ``tau = clip(h - M k v)`` (1/s), the first
            backup where no path's stop holds.
        state_delay: How many periods old the measured state is (a known, constant delay):
            the tick brings it forward through the model with the torques sent since, and the
            observer pairs each velocity change with the torque that made it
            (:mod:`~controllers.online.predictor`). 0: the state is now.
    """

    nullspace_weight: float = setting(1e-4, "positive", "(rad/s^2)^-2")
    nullspace_gain: float = setting(20.0, "nonnegative", "1/s^2")
    nullspace_damping: float = setting(10.0, "nonnegative", "1/s")
    posture_gain: float = setting(0.0, "nonnegative", "1/s^2")
    influence_distance: float = setting(0.1, "positive", "m")
    regularization: float = setting(1e-8, "positive", "(rad/s^2)^-2")
    barrier_gains: tuple[float, float] = setting((400.0, 400.0), "gains", "1/s")
    joint_barrier_gains: tuple[float, float] = setting((40.0, 40.0), "gains", "1/s")
    safety_distance: float = setting(0.0, "nonnegative", "m")
    activation_distance: float = setting(0.15, "positive", "m")
    activation_time: float = setting(0.1, "positive", "s")
    braking_deceleration: float = setting(5.0, "positive", "m/s^2")
    braking_share: float = setting(0.5, "fraction")
    braking_gain: float = setting(50.0, "positive", "1/s")
    brake_gain: float = setting(20.0, "positive", "1/s")
    acceleration_slack_weight: float = setting(1e6, "positive", "(m/s^2)^-2")
    eps: float = setting(1e-6, "positive")
    max_iter: int = setting(400, "count")
    rho: float = setting(0.1, "positive")
    check_termination: int = setting(25, "count")
    violation_tolerance: float = setting(1e-3, "positive")
    disturbance_bandwidth: float = setting(150.0, "nonnegative", "rad/s")
    disturbance_limit: float = setting(0.5, "positive")
    unconstrained_first: bool = setting(True, "flag")
    verified_stop: bool = setting(True, "flag")
    stop_torque_share: float = setting(0.8, "fraction")
    stop_samples: int = setting(2, "count")
    stop_max_time: float = setting(2.0, "positive", "s")
    stop_blend: float = setting(0.02, "positive", "s")
    stop_hold: float = setting(0.25, "nonnegative", "s")
    stop_model_error: float = setting(0.0, "nonnegative")
    stop_tolerance: float = setting(1e-5, "nonnegative", "m")
    stop_kp: float = setting(400.0, "positive", "1/s^2")
    stop_kv: float = setting(40.0, "nonnegative", "1/s")
    plain_brake_gain: float = setting(60.0, "positive", "1/s")
    state_delay: int = setting(0, "count", "ticks", low=0)

    def __post_init__(self) -> None:
        check_settings(self)


#: The single-step form's braking deceleration (m/s^2): the braking row of a tick that tracks
#: the reference itself (no plan to brake in time for what is ahead).
SINGLE_STEP_BRAKING = SingleStepSettings().braking_deceleration


def tick_settings(s: LocalSettings) -> SingleStepSettings:
    """The tracking tick's settings: the look-ahead form's rows, the single-step form's solver.

    The tick's own gradient-projection term (used while it tracks the reference itself) is on
    when the plan's is (``nullspace_weight > 0``), with the plan's gain.
    """
    on = s.nullspace_weight > 0.0
    return SingleStepSettings(
        nullspace_gain=s.nullspace_gain if on else 0.0,
        nullspace_damping=s.nullspace_damping if on else 0.0,
        barrier_gains=s.barrier_gains,
        joint_barrier_gains=s.joint_barrier_gains,
        safety_distance=s.safety_distance,
        activation_distance=s.activation_distance,
        influence_distance=s.influence_distance,
        brake_gain=s.brake_gain,
        braking_deceleration=s.tick_braking_deceleration,
        braking_share=s.braking_share,
        disturbance_bandwidth=s.disturbance_bandwidth,
        disturbance_limit=s.disturbance_limit,
        verified_stop=s.verified_stop,
        stop_model_error=s.stop_model_error,
        stop_torque_share=s.stop_torque_share,
        state_delay=s.state_delay,
    )


#: 0.2's name of :class:`SingleStepSettings`, kept for one release (a DeprecationWarning).
__getattr__ = renamed(__name__, {"ReactiveSettings": "SingleStepSettings"})
