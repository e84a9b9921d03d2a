"""Every piece of both on-line QPs against an oracle of its own, at random states.

One generic driver: it builds both forms on several arms, obstacles (static and moving walls,
spheres) and points (with offsets and radii), fills their pieces at seeded random states, and
hands every piece to the oracle of its class. The oracles are independent of the pieces' code:

- distance rows: the row against a central finite difference of the pair's distance in the
  joints (PointSet and the obstacle's own ``distance``), the bound against the documented formula
  (barrier, next tick, braking; the tightest of them) with ``d_dot`` and ``d_ddot`` from finite
  differences of the distance along the motion, obstacle motion included;
- knot and terminal rows: finite differences of the distance at the knot's configuration;
- torque rows: Pinocchio's RNEA (``M a = RNEA(q, v, a) - RNEA(q, v, 0)``), and for the planned
  stages the linearisation against RNEA at perturbed points;
- the double integrator: exact integration of held accelerations;
- joint rows: their documented bounds;
- cost terms: the quadratic they fill against the documented cost written out here, the task
  against Pinocchio's tool acceleration, the gradient projection's criterion gradient against
  finite differences.

A piece class that no oracle covers fails the last test: a new row family comes with its check.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
from numpy_tick import numpy_state
from scipy.optimize import linprog

import robots
from avoidance import Point, PointSet, Sphere, Wall
from avoidance.qp import Assembly, Tightest
from avoidance.terms import (
    AccelerationTask,
    BrakingApproach,
    DistanceBarrier,
    DoubleIntegrator,
    GradientProjection,
    JointBarrier,
    JointPositionBounds,
    JointVelocityBounds,
    KnotDistance,
    KnotTracking,
    NextTickDistance,
    NextTickVelocity,
    PlanTorque,
    Regularization,
    Smoothing,
    TerminalBraking,
    TorqueLimits,
    clearance_criterion,
)
from controllers import LocalSettings, SingleStepAvoidance, SingleStepSettings
from controllers.online import PlanMemory
from controllers.online.horizon.qp import HorizonAvoidance
from controllers.online.single_step.fill import FusedFill
from controllers.online.tick_tasks import ToolTask

CASES = {
    "planar_2link": (
        [Point("tool", radius=0.01), Point("link2", (0.3, 0.0, 0.0), 0.02)],
        [Wall((1.0, 0.2, 0.0), 0.2), Sphere((0.6, 0.7, 0.0), 0.1)],
    ),
    "crs_3dof": (
        [Point("tool"), Point("elbow", radius=0.02)],
        [
            Wall((1.0, 0.0, 0.0), lambda t: 0.1 + 0.05 * t, name="moving"),
            Sphere(lambda t: (0.1, 0.2 + 0.1 * t, 0.3), 0.05, name="moving ball"),
        ],
    ),
    "panda": (
        [Point("panda_hand_tcp"), Point("panda_link4", (0.0, 0.05, 0.0), 0.05)],
        [Wall((1.0, 0.0, 0.0), -0.2), Sphere((0.3, 0.2, 0.5), 0.1)],
    ),
}
STATES = 3
ORACLES: dict[type, object] = {}


def oracle(*classes: type):
    def register(fn):
        for cls in classes:
            ORACLES[cls] = fn
        return fn

    return register


@functools.cache
def _robot(name: str) -> robots.Robot:
    return robots.load(name)


def _controller(form: type, name: str):
    points, obstacles = CASES[name]
    extra = {"settings": LocalSettings(horizon=4)} if form is HorizonAvoidance else {}
    return form(_robot(name), obstacles=obstacles, points=points, kp=60.0, **extra)


def _near_state(robot, rng):
    q = robot.random_configuration(rng)
    return q, rng.uniform(-1.0, 1.0, robot.nv)


class Tick:
    """One random state of one controller, and what the oracles need of it."""

    def __init__(self, ctl, rng, state: tuple | None = None):
        self.ctl, self.robot = ctl, ctl.robot
        self.t = float(rng.uniform(0.0, 0.5))
        self.q, self.v = _near_state(self.robot, rng) if state is None else state
        tool = self.robot.ee_position(self.q)
        # within the task error cap (max_task_error, 5 cm): the PD law unsaturated
        self.cart = (tool + rng.uniform(-0.02, 0.02, 3), rng.uniform(-0.2, 0.2, 3), np.zeros(3))
        if isinstance(ctl, HorizonAvoidance):
            plan = np.zeros(ctl.nx)
            plan[: ctl.horizon.N * ctl.n] = rng.uniform(-3.0, 3.0, ctl.horizon.N * ctl.n)
            memory = PlanMemory(plan, self.t - ctl.dt, rng.uniform(-1.0, 1.0, ctl.n))
            task = ToolTask(*self.cart)
            self.state = ctl.horizon.state(self.q, self.v, self.t, memory, task)
        else:
            self.state = numpy_state(ctl, self.q, self.v, self.t, self.cart)
        ctl.assembly.fill(self.state)
        self.points = PointSet(self.robot, ctl.points)

    def distance(self, q, t) -> np.ndarray:
        """Every pair's distance (m) at ``q`` and ``t``, point-major (the oracle's own)."""
        P = self.points.positions_at(q)
        radii = self.points.radii
        return np.array(
            [ob.distance(P[i], radii[i], t) for i in range(len(P)) for ob in self.ctl.obstacles]
        ).reshape(-1)

    def distance_gradient(self, q, t, h=1e-6) -> np.ndarray:
        """d distance / d q by central differences along every joint, (pairs, nv)."""
        model = self.robot.model
        cols = []
        for j in range(self.robot.nv):
            e = np.zeros(self.robot.nv)
            e[j] = h
            plus = self.distance(pin.integrate(model, q, e), t)
            minus = self.distance(pin.integrate(model, q, -e), t)
            cols.append((plus - minus) / (2 * h))
        return np.array(cols).T

    def motion_terms(self, h=1e-5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(d, d_dot, d_ddot at a = 0)`` along ``q(t) = q (+) v t``, obstacles moving too."""
        model = self.robot.model
        at = [
            self.distance(pin.integrate(model, self.q, s * h * self.v), self.t + s * h)
            for s in (-1, 0, 1)
        ]
        return at[1], (at[2] - at[0]) / (2 * h), (at[2] - 2 * at[1] + at[0]) / (h * h)


@functools.cache
def _ticks(form: type, name: str) -> list[Tick]:
    ctl = _controller(form, name)
    rng = np.random.default_rng(list(CASES).index(name) + (10 if form is HorizonAvoidance else 0))
    ticks = []
    for _ in range(STATES):
        tick = Tick(ctl, rng)
        tick.filled = {  # every row family's values and bounds, as this state filled them
            id(p): (p.values.copy(), p.lower.copy(), p.upper.copy()) for p in ctl.assembly.rows
        }
        ticks.append(tick)
    return ticks


# ---------------------------------------------------------------------------------- rows
def _pair_bounds(piece, tick) -> np.ndarray:
    """The documented lower bound of a pair family, from finite-difference pair terms."""
    d, d_dot, d_ddot = tick.motion_terms()
    if isinstance(piece, Tightest):
        return np.max([_pair_bounds(f, tick) for f in piece.families], axis=0)
    gap = d - piece.safety
    if isinstance(piece, DistanceBarrier):
        return -d_ddot - piece.c1 * d_dot - piece.c0 * gap
    if isinstance(piece, NextTickDistance):
        return -d_ddot - 2.0 / piece.dt**2 * (gap + piece.dt * d_dot)
    b = braking_oracle(tick, piece.b)
    root = np.sqrt(2.0 * b * np.maximum(gap, 1e-9))
    return -d_ddot - d_dot * (b / root + piece.k) - piece.k * root


def joint_row_bounds(tick) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's acceleration bounds (rad/s^2): the next tick's velocity within its limit,
    and the position barrier ``a >= -(b0 + b1) v - b0 b1 (q - q_min)`` (and at ``q_max``),
    which the velocity row caps where the two cross."""
    ctl, model = tick.ctl, tick.robot.model
    b0, b1 = ctl.s.joint_barrier_gains
    v_max, dt = model.velocityLimit, ctl.dt
    lo, hi = (-v_max - tick.v) / dt, (v_max - tick.v) / dt
    low = -(b0 + b1) * tick.v - b0 * b1 * (tick.q - model.lowerPositionLimit)
    high = -(b0 + b1) * tick.v + b0 * b1 * (model.upperPositionLimit - tick.q)
    return np.maximum(lo, np.minimum(low, hi)), np.minimum(hi, np.maximum(high, lo))


def braking_oracle(tick, b_max: float, joint_rows: bool = True) -> np.ndarray:
    """Each pair's braking deceleration: a linear program's most ``d_ddot`` within the limits.

    ``max g J a + d_ddot0`` subject to ``|M a + h| <= tau_limit`` and every joint's
    acceleration within its joint row's bounds (scipy's HiGHS, on finite-difference pair terms
    and Pinocchio's CRBA and RNEA), then the settings' share of it over the barrier's peak on
    the braking curve (``c1^2 / (2 c0)``), within [0.1, b_max].
    """
    ctl, model = tick.ctl, tick.robot.model
    data = model.createData()
    M = pin.crba(model, data, tick.q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, tick.q, tick.v, np.zeros(model.nv))
    limit = ctl.setup.torque_limit
    _, _, d_ddot0 = tick.motion_terms()
    a0, a1 = ctl.s.barrier_gains
    share = ctl.s.braking_share / max(1.0, (a0 + a1) ** 2 / (2.0 * a0 * a1))
    out = []
    for row, acc in zip(tick.distance_gradient(tick.q, tick.t), d_ddot0, strict=True):
        lp = linprog(
            -row,
            A_ub=np.vstack([M, -M]),
            b_ub=np.r_[limit - h, limit + h],
            bounds=list(zip(*joint_row_bounds(tick), strict=True))
            if joint_rows
            else [(None, None)] * model.nv,
        )
        best = np.inf if lp.status == 3 else acc - lp.fun  # status 3: unbounded (no limit)
        out.append(min(b_max, max(0.1, share * best)))
    return np.array(out)


@oracle(DistanceBarrier, NextTickDistance, BrakingApproach)
def check_pair_rows(piece, tick, values, lower, upper):
    grad = tick.distance_gradient(tick.q, tick.t)
    np.testing.assert_allclose(values.reshape(piece.size, -1), grad, atol=1e-6)
    on = np.isfinite(lower) & (lower > -1e29)
    np.testing.assert_array_equal(on, tick.state.pairs.near)
    np.testing.assert_allclose(lower[on], _pair_bounds(piece, tick)[on], rtol=1e-4, atol=2e-2)
    assert np.all(upper >= 1e29)


def _check_tightest(piece, tick, values, lower, upper):
    if isinstance(piece.families[0], JointBarrier | NextTickVelocity):
        lo, hi = zip(*(_joint_bounds(f, tick) for f in piece.families), strict=True)
        np.testing.assert_allclose(lower, np.clip(np.max(lo, axis=0), -1e30, 1e30), rtol=1e-9)
        np.testing.assert_allclose(upper, np.clip(np.min(hi, axis=0), -1e30, 1e30), rtol=1e-9)
        np.testing.assert_array_equal(values, 1.0)
        return
    check_pair_rows(piece, tick, values, lower, upper)


ORACLES[Tightest] = _check_tightest


def _knot_configurations(tick) -> list[np.ndarray]:
    hz = tick.ctl.horizon
    return [pin.integrate(tick.robot.model, tick.q, tick.state.plan[b.slice]) for b in hz.dq]


@oracle(KnotDistance)
def check_knot_rows(piece, tick, values, lower, upper):
    hz, P = tick.ctl.horizon, piece.names.count
    rows = values.reshape(len(piece.knots), P, -1)
    for k, qk in enumerate(_knot_configurations(tick)):
        tk = tick.t + hz.tau[k]
        np.testing.assert_allclose(rows[k], tick.distance_gradient(qk, tk), atol=1e-6)
        bound = (
            tick.ctl.s.safety_distance
            - tick.distance(qk, tk)
            + rows[k] @ tick.state.plan[hz.dq[k].slice]
        )
        on = lower[k * P : (k + 1) * P] > -np.inf
        np.testing.assert_allclose(lower[k * P : (k + 1) * P][on], bound[on], atol=1e-9)


@oracle(TerminalBraking)
def check_terminal_rows(piece, tick, values, lower, upper):
    qN = _knot_configurations(tick)[-1]
    rows = values.reshape(piece.size, 2, -1)
    tN = tick.t + tick.ctl.horizon.tau[-1]
    np.testing.assert_allclose(rows[:, 0], tick.distance_gradient(qN, tN), atol=1e-6)
    np.testing.assert_allclose(rows[:, 1], piece.half * rows[:, 0], rtol=1e-12)


@oracle(TorqueLimits)
def check_torque_rows(piece, tick, values, lower, upper):
    model, data = tick.robot.model, tick.robot.model.createData()
    M = values.reshape(piece.size, piece.size)
    a = np.random.default_rng(0).uniform(-5, 5, piece.size)
    h = pin.rnea(model, data, tick.q, tick.v, np.zeros(piece.size)).copy()
    np.testing.assert_allclose(M @ a, pin.rnea(model, data, tick.q, tick.v, a) - h, atol=1e-9)
    limit = np.minimum(piece.limit, 1e30)
    np.testing.assert_allclose(np.clip(lower, -1e30, 1e30), np.clip(-limit - h, -1e30, 1e30))
    np.testing.assert_allclose(np.clip(upper, -1e30, 1e30), np.clip(limit - h, -1e30, 1e30))


@oracle(PlanTorque)
def check_plan_torque_rows(piece, tick, values, lower, upper):
    """rows . (a, v, dq) + offset = RNEA(q (+) dq, v, a), to second order about the plan."""
    model, data, n = tick.robot.model, tick.robot.model.createData(), tick.robot.nv
    rows = values.reshape(len(piece.blocks), n, 3 * n)
    offset = piece.limits - upper.reshape(len(piece.blocks), n)  # upper = limit - offset
    rng = np.random.default_rng(1)
    for k, (a_b, v_b, dq_b) in enumerate(piece.blocks):
        x = np.concatenate([tick.state.plan[b.slice] for b in (a_b, v_b, dq_b)])
        dx = 1e-4 * rng.normal(size=3 * n)
        a, v, dq = np.split(x + dx, 3)
        real = pin.rnea(model, data, pin.integrate(model, tick.q, dq), v, a)
        np.testing.assert_allclose(rows[k] @ (x + dx) + offset[k], real, atol=1e-5)


@oracle(DoubleIntegrator)
def check_double_integrator(piece, tick, values, lower, upper):
    asm = tick.ctl.assembly
    rng = np.random.default_rng(2)
    x = np.zeros(asm.nx)
    dq, vk = np.zeros(piece.n), tick.v.copy()
    for k, hk in enumerate(piece.h):  # held accelerations, integrated exactly
        a = rng.uniform(-3, 3, piece.n)
        x[piece.a[k].slice] = a
        dq, vk = dq + hk * vk + 0.5 * hk * hk * a, vk + hk * a
        x[piece.dq[k].slice], x[piece.v[k].slice] = dq, vk
    mine = (asm.a_rows >= piece.rows.start) & (asm.a_rows < piece.rows.stop)
    Ax = np.zeros(piece.size)
    np.add.at(Ax, asm.a_rows[mine] - piece.rows.start, asm.entries[mine] * x[asm.a_cols[mine]])
    np.testing.assert_allclose(Ax, lower, atol=1e-12)
    np.testing.assert_array_equal(lower, upper)


def _joint_bounds(piece, tick) -> tuple[np.ndarray, np.ndarray]:
    q, v = tick.q, tick.v
    if isinstance(piece, NextTickVelocity):
        return (-piece.v_max - v) / piece.dt, (piece.v_max - v) / piece.dt
    if not piece.limited:
        return np.full(piece.size, -np.inf), np.full(piece.size, np.inf)
    b0, b1 = piece.b0, piece.b1
    lo = np.where(np.isfinite(piece.q_min), -(b0 + b1) * v - b0 * b1 * (q - piece.q_min), -np.inf)
    hi = np.where(np.isfinite(piece.q_max), -(b0 + b1) * v + b0 * b1 * (piece.q_max - q), np.inf)
    return lo, hi


@oracle(JointBarrier, NextTickVelocity)
def check_joint_rows(piece, tick, values, lower, upper):
    lo, hi = _joint_bounds(piece, tick)
    np.testing.assert_allclose(lower, lo, rtol=1e-12)
    np.testing.assert_allclose(upper, hi, rtol=1e-12)


@oracle(JointPositionBounds, JointVelocityBounds)
def check_knot_joint_rows(piece, tick, values, lower, upper):
    K = len(piece.blocks)
    if isinstance(piece, JointPositionBounds):
        lo, hi = np.tile(piece.q_min - tick.q, K), np.tile(piece.q_max - tick.q, K)
    else:
        lo, hi = np.tile(-tick.ctl.v_max, K), np.tile(tick.ctl.v_max, K)
    np.testing.assert_array_equal(lower, lo)
    np.testing.assert_array_equal(upper, hi)


# ---------------------------------------------------------------------------------- costs
def _quadratic(cost, tick) -> tuple[np.ndarray, np.ndarray]:
    """The cost's own Hessian and linear term, filled alone (symmetrised)."""
    n = tick.ctl.assembly.nx
    H, q = np.zeros((n, n)), np.zeros(n)
    cost.fill(tick.state, H, q)
    upper = np.triu(H)
    return upper + np.triu(upper, 1).T, q


def _agrees(cost, tick, f, blocks) -> None:
    """``1/2 x'Hx + q'x`` equals ``f(x) - f(0)`` on the cost's blocks, at random ``x``."""
    H, q = _quadratic(cost, tick)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = np.zeros(len(q))
        for b in blocks:
            x[b.slice] = rng.uniform(-2, 2, b.size)
        expected = f(x) - f(np.zeros(len(q)))
        assert 0.5 * x @ H @ x + q @ x == pytest.approx(expected, rel=1e-8, abs=1e-9)


@oracle(AccelerationTask)
def check_task(cost, tick):
    """weight |W (tool acceleration - x*)|^2, the acceleration from Pinocchio."""
    robot, b, task = tick.robot, cost.block, tick.state.task
    model, data = robot.model, robot.model.createData()
    x_ref, xd_ref, xdd_ref = tick.cart
    J = robot.ee_jacobian(tick.q)[:3]
    s = tick.ctl.setup
    x_star = xdd_ref + s.kv * (xd_ref - J @ tick.v) + s.kp * (x_ref - robot.ee_position(tick.q))
    w = s.axis_weights

    def f(x):
        pin.forwardKinematics(model, data, tick.q, tick.v, x[b.slice])
        frame = robot.ee_frame_id
        acc = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        return cost.weight * float(np.sum(w * (acc.linear - x_star) ** 2))

    np.testing.assert_allclose(task.jacobian, J, atol=1e-12)
    _agrees(cost, tick, f, [b])


@oracle(KnotTracking)
def check_knot_tracking(cost, tick):
    task, c_v = tick.state.task, cost.velocity_weight
    for k, qk in enumerate(_knot_configurations(tick)):
        np.testing.assert_allclose(
            task.knot_jacobians[k], tick.robot.ee_jacobian(qk)[:3], atol=1e-10
        )
    w = task.weights

    def f(x):
        out = 0.0
        for k, (dq, v) in enumerate(zip(cost.dq, cost.v, strict=True)):
            J = task.knot_jacobians[k]
            e_p = J @ x[dq.slice] - task.knot_positions[k]
            e_v = J @ x[v.slice] - task.knot_velocities[k]
            out += cost.weights[k] * (np.sum(w * e_p**2) + c_v * np.sum(w * e_v**2))
        return out

    _agrees(cost, tick, f, [*cost.dq, *cost.v])


@oracle(GradientProjection)
def check_gradient_projection(cost, tick):
    """The criterion's gradient by finite differences; the term as documented."""
    state, ctl = tick.state, tick.ctl
    infl = ctl.s.influence_distance
    g = tick.distance_gradient(tick.q, tick.t)
    d = tick.distance(tick.q, tick.t)
    np.testing.assert_allclose(
        state.clearance_gradients[0], clearance_criterion(d, infl)[1] @ g, atol=1e-6
    )

    def f(x):
        out = 0.0
        for k, (a, v) in enumerate(cost.stages):
            goal = cost.gain * state.clearance_gradients[k]
            if cost.posture_gain:
                goal = goal + cost.posture_gain * state.posture_error
            vk = state.v if v is None else x[v.slice]
            r = x[a.slice] - (goal - cost.damping * vk)
            if cost.projected:
                J = state.nullspace_jacobians[k]
                N = np.eye(len(r)) - J.T @ np.linalg.inv(J @ J.T + cost.lam2 * np.eye(len(J))) @ J
                r = N @ r
            out += cost.weights[k] * float(r @ r)
        return out

    blocks = [b for stage in cost.stages for b in stage if b is not None]
    _agrees(cost, tick, f, blocks)


@oracle(Regularization)
def check_regularization(cost, tick):
    def f(x):
        return sum(
            w * float(x[b.slice] @ x[b.slice])
            for b, w in zip(cost._blocks, cost.weights, strict=True)
        )

    _agrees(cost, tick, f, cost._blocks)


@oracle(Smoothing)
def check_smoothing(cost, tick):
    applied = tick.state.a_applied
    if applied is None:
        applied = np.zeros(cost.block.size)

    def f(x):
        return cost.weight * float(np.sum((x[cost.block.slice] - applied) ** 2))

    _agrees(cost, tick, f, [cost.block])


# ---------------------------------------------------------------------------------- driver
FORMS = (HorizonAvoidance, SingleStepAvoidance)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("form", FORMS, ids=lambda f: f.__name__)
def test_every_piece_against_its_oracle(form, name):
    for tick in _ticks(form, name):
        asm = tick.ctl.assembly
        for piece in asm.rows:
            values, lower, upper = tick.filled[id(piece)]
            ORACLES[type(piece)](piece, tick, values, lower, upper)
        for cost in asm.costs:
            ORACLES[type(cost)](cost, tick)


@pytest.mark.parametrize("name", list(CASES))
def test_the_fused_kernels_give_the_pieces_own_data(name):
    """The single-step form's kernels fill its QP as its pieces' numpy fill does."""
    ctl = _controller(SingleStepAvoidance, name)
    rng = np.random.default_rng(7)
    for _ in range(STATES):
        q, v = _near_state(ctl.robot, rng)
        t = float(rng.uniform(0.0, 0.5))
        cart = (
            ctl.robot.ee_position(q) + rng.uniform(-0.1, 0.1, 3),
            rng.uniform(-0.2, 0.2, 3),
            np.zeros(3),
        )
        ctl.torque(q, v, *cart, t=t)
        asm = ctl.assembly
        kernel = [x.copy() for x in (asm.P.data, asm.linear, asm.A.data, asm.lower, asm.upper)]
        asm.fill(numpy_state(ctl, q, v, t, cart))
        Px, qv, Ax, lower, upper = asm.data()
        for mine, theirs in zip((Px, qv, Ax, lower, upper), kernel, strict=True):
            mine = np.clip(mine, -1e30, 1e30)
            np.testing.assert_allclose(theirs, mine, rtol=1e-10, atol=1e-9)


def test_the_kernels_fill_their_declared_pieces_and_refuse_another_order():
    """The kernels' pieces are found by what they are, not by position; listed out of order,
    the fill refuses the assembly."""
    ctl = _controller(SingleStepAvoidance, next(iter(CASES)))
    kernels, asm = ctl.kernel_pieces, ctl.assembly
    assert [r is k for r, k in zip(asm.rows, kernels.rows, strict=True)] == [True] * 3
    assert all(c is k for c, k in zip(asm.costs, kernels.costs, strict=False))
    swapped = [kernels.torque, kernels.distance, kernels.joint_limits]
    with pytest.raises(AssertionError, match="kernels' pieces first"):
        bad = Assembly(asm.variables, list(kernels.costs), swapped)
        FusedFill(bad, kernels, ctl.frames, ctl.setup, ctl.s)


def test_every_piece_class_has_an_oracle():
    used = set()
    for form in FORMS:
        for name in CASES:
            asm = _controller(form, name).assembly
            for piece in [*asm.rows, *asm.costs]:
                used.add(type(piece))
                used.update(type(f) for f in getattr(piece, "families", ()))
    missing = sorted(cls.__name__ for cls in used if cls not in ORACLES)
    assert not missing, f"pieces without an oracle here: {missing}"


def _check_braking(tick, ctl) -> int:
    """The pieces' and the kernels' ``b`` against the linear program's; returns how many
    pairs had a joint row binding the program.

    The kernels' dual simplex and HiGHS agree where the joint rows bind the program too.
    """
    expected = braking_oracle(tick, 1e3)
    free = braking_oracle(tick, 1e3, joint_rows=False)
    assert np.all(expected < 1e3)  # the limits, not the cap
    binds = ~np.isclose(expected, free, rtol=1e-9, atol=1e-9)
    got = tick.state.pairs.braking
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-3)
    ctl.torque(tick.q, tick.v, *tick.cart, t=tick.t)
    np.testing.assert_allclose(ctl.fill.brake, got, rtol=1e-10)
    return int(binds.sum())


def _braking_controller(name: str) -> SingleStepAvoidance:
    """A cap no torque limit reaches (1000 m/s^2): the limits decide every pair's ``b``."""
    points, obstacles = CASES[name]
    settings = SingleStepSettings(braking_deceleration=1e3)
    return SingleStepAvoidance(
        _robot(name), obstacles=obstacles, points=points, kp=60.0, settings=settings
    )


@pytest.mark.parametrize("name", list(CASES))
def test_each_pair_brakes_with_what_the_torque_limits_give(name):
    """Per pair, the braking row's ``b`` is the linear program's, in the pieces and the kernels:
    the most ``d_ddot`` within the torque limits and the joint rows (:func:`_check_braking`)."""
    ctl, rng = _braking_controller(name), np.random.default_rng(3)
    for _ in range(STATES):
        _check_braking(Tick(ctl, rng), ctl)


def test_a_joint_at_its_limits_gives_no_braking():
    """The CRS arm with its shoulder and elbow at their position limits and the base turning,
    as on 2852003033/line/2 of a no-penetration search (where the tick counted on 38.6 m/s^2
    that the torque limits alone give, and the arm braked at 9): ``b`` is the program's with
    the joint rows, and for the tool and the ball a twentieth of the torque limits' alone."""
    ctl = _braking_controller("crs_3dof")
    state = (np.array([-2.09, 3.11, 2.93]), np.array([-2.5, 0.6, 0.3]))
    tick = Tick(ctl, np.random.default_rng(0), state)
    assert _check_braking(tick, ctl) >= 1
    free = braking_oracle(tick, 1e3, joint_rows=False)
    assert tick.state.pairs.braking[1] < free[1] / 20.0
