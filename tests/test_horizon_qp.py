"""The look-ahead QP (HorizonAvoidance, the planner of LocalAvoidance) term by term, its fallbacks
and its input checks."""

from __future__ import annotations

from dataclasses import replace

import fakes
import numpy as np
import pinocchio as pin
import pytest
from finite_differences import jacobian_fd

import robots
from avoidance import Point, PointSet, Sphere, Wall
from avoidance.paths import Hold
from controllers import (
    FALLBACKS,
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    SingleStepSettings,
    simulate,
)
from controllers.online import clearance_criterion
from controllers.online.horizon.qp import HorizonAvoidance
from robots.errors import ArmguardError, InvalidParameter, SolverFailure

WALL = Wall((1.0, 0.0, 0.0), 0.3)


def _planar_at(point=(0.75, 0.0, 0.0)):
    robot = robots.load("planar_2link")
    return robot, robot.analytic.ik_branch(np.array(point), "plus")


def _accel(ctl: HorizonAvoidance) -> np.ndarray:
    """The joint acceleration the last tick applied (rad/s^2)."""
    return ctl.memory.a_applied.copy()


# ----------------------------------------------------------------------------- the criterion H
def test_clearance_criterion_derivative_by_finite_differences():
    rng = np.random.default_rng(0)
    d = rng.uniform(-0.05, 0.2, 12)
    H, dH = clearance_criterion(d, 0.1)
    fd = jacobian_fd(lambda x: np.array([clearance_criterion(x, 0.1)[0]]), d, eps=1e-7)[0]
    np.testing.assert_allclose(dH, fd, atol=1e-6)
    assert H < 0.0 and np.all(dH[d >= 0.1] == 0.0) and np.all(dH[d < 0.1] > 0.0)
    assert clearance_criterion(np.array([0.2, 0.5]), 0.1)[0] == 0.0


CHECKED = {
    "planar_2link": [Point("tool"), Point("link2", radius=0.02)],
    "crs_3dof": [Point("tool"), Point("elbow"), Point("forearm", (0.1, 0.0, 0.0), 0.01)],
    "ur5": [Point("tool0"), Point("wrist_1_link", radius=0.04)],
    "panda": [Point("panda_hand_tcp"), Point("panda_link4", (0.0, 0.0, 0.05), 0.05)],
}


@pytest.mark.parametrize("name", list(CHECKED))
def test_clearance_gradient_by_finite_differences(name):
    robot = robots.load(name)
    obstacles = [Wall((1.0, 0.2, 0.1), 0.05), Sphere((0.3, 0.2, 0.3), 0.1)]
    ctl = HorizonAvoidance(
        robot,
        obstacles=obstacles,
        points=CHECKED[name],
        kp=50.0,
        settings=LocalSettings(influence_distance=2.0, horizon=2),
    )
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = robot.random_configuration(rng)
        H, grad = ctl.clearance(q)
        fd = jacobian_fd(lambda x: np.array([ctl.clearance(x)[0]]), q, model=robot.model)[0]
        assert H < 0.0
        np.testing.assert_allclose(grad, fd, atol=1e-6)


# ----------------------------------------------------------------------------- task terms
@pytest.mark.parametrize("horizon", [1, 10])
def test_met_task_gives_zero_task_acceleration(horizon):
    robot, q = _planar_at()
    s = LocalSettings(horizon=horizon)
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, settings=s)
    x = robot.ee_position(q)
    for k in range(3):
        tau = ctl.torque(q, np.zeros(2), x, t=k * 1e-3)
    assert ctl.diagnostics["fallback"] == "qp"
    np.testing.assert_allclose(_accel(ctl), 0.0, atol=1e-3)
    np.testing.assert_allclose(tau, robot.gravity(q), atol=1e-3)


@pytest.mark.parametrize(("speed", "rtol"), [(0.0, 1e-5), (1.0, 1e-2)])
def test_single_step_qp_is_the_cartesian_pd_law_in_free_space(speed, rtol):
    """horizon=1, no obstacle near: J a + Jdot v equals xddot* of the PD law.

    Exactly at rest; moving, to O(h |v|): the knot is linearised at q + h v (h = 6 ms).
    """
    robot, q = _planar_at()
    v = speed * np.array([0.4, -0.7])
    ctl = HorizonAvoidance(
        robot,
        obstacles=[],
        kp=95.0,
        kv=19.5,
        settings=LocalSettings(horizon=1, regularization=1e-9, eps_abs=1e-9, eps_rel=1e-9),
    )
    x_ref, xd_ref, xdd_ref = np.array([0.72, 0.03, 0.0]), np.array([0.1, 0.2, 0.0]), np.zeros(3)
    tau = ctl.torque(q, v, x_ref, xd_ref, xdd_ref)
    a = _accel(ctl)
    np.testing.assert_allclose(tau, robot.inverse_dynamics(q, v, a), atol=1e-9)
    J = robot.ee_jacobian(q)[:3]
    x, xd = robot.ee_position(q), J @ v
    x_star = xdd_ref + 19.5 * (xd_ref - xd) + 95.0 * (x_ref - x)
    achieved = J @ a + robot.ee_bias_acceleration(q, v)
    np.testing.assert_allclose(achieved[:2], x_star[:2], rtol=rtol, atol=rtol)
    # the default regularisation (1e-5) biases it by a few per cent, towards smaller accelerations
    biased = HorizonAvoidance(
        robot, obstacles=[], kp=95.0, kv=19.5, settings=LocalSettings(horizon=1)
    )
    biased.torque(q, v, x_ref, xd_ref, xdd_ref)
    shrunk = J @ _accel(biased) + robot.ee_bias_acceleration(q, v)
    assert np.linalg.norm(shrunk - x_star) < 0.05 * np.linalg.norm(x_star)


def test_active_wall_row_pushes_out():
    """The elbow 1 mm from a wall, swinging into it at 0.3 m/s while the tool task asks to keep
    moving: without the wall the command carries on; with it a distance row binds and the
    elbow's normal acceleration meets the barrier, outwards (the arm folded, so that the
    torque limits allow it)."""
    robot = robots.load("planar_2link")
    q = np.array([1.4, 2.5])
    elbow = PointSet(robot, [Point("link2")])
    p_e, J_e = (x[0].copy() for x in elbow.compute(q))
    wall = Wall((1.0, 0.0, 0.0), p_e[0] - 0.001)
    v = np.array([-0.3 / J_e[0, 0], 0.0])  # the elbow at -0.3 m/s in x
    J = robot.ee_jacobian(q)
    x, xd = robot.ee_position(q), J @ v
    accels = {}
    for label, obstacles in (("free", []), ("guarded", [wall])):
        ctl = HorizonAvoidance(
            robot,
            obstacles=obstacles,
            points=[Point("link2")],
            kp=95.0,
            settings=LocalSettings(horizon=1),
        )
        ctl.torque(q, v, x, xd)  # the task: carry on at the current tool velocity
        a = _accel(ctl)
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q, v, np.zeros(2))
        bias = elbow.bias_accelerations(data)[0]
        accels[label] = (J_e @ a + bias)[0]
        diag = ctl.diagnostics
    d, d_dot = 0.001, (J_e @ v)[0]
    a0, a1 = LocalSettings().barrier_gains
    barrier = -(a0 + a1) * d_dot - a0 * a1 * d
    assert d_dot == pytest.approx(-0.3)
    assert diag["fallback"] == "qp"
    assert accels["free"] < barrier  # the task alone would break the barrier
    assert accels["guarded"] >= barrier - 1e-3  # the row holds
    assert accels["guarded"] > 0.0  # outwards
    assert diag["rows_on"] >= 1
    # over the next tick the elbow stays out (second-order prediction)
    assert d + d_dot * 1e-3 + 0.5 * accels["guarded"] * 1e-6 >= -1e-8


def test_nullspace_term_acts_in_the_null_space_only():
    """Panda (redundant), elbow near a wall: gradient projection moves the joints, not the tool."""
    robot = robots.load("panda")
    q, v = robot.q0.copy(), np.zeros(7)
    wall = Wall((1, 0, 0), -0.2)
    pts = [Point("panda_hand_tcp"), Point("panda_link4")]
    target = robot.ee_position(q) + np.array([0.01, 0.0, 0.0])
    J = robot.ee_jacobian(q)[:3]
    for horizon in (1, 10):
        out = []
        for weight in (0.0, 1e-2):
            ctl = HorizonAvoidance(
                robot,
                obstacles=[wall],
                points=pts,
                kp=100.0,
                torque_limit=1e6,
                settings=LocalSettings(horizon=horizon, nullspace_weight=weight),
            )
            ctl.torque(q, v, target)
            assert ctl.diagnostics["fallback"] == "qp"
            out.append(_accel(ctl))
        da = out[1] - out[0]
        assert np.linalg.norm(da) > 5.0  # the term acts (rad/s^2)
        assert np.linalg.norm(J @ da) < 1e-4 * np.linalg.norm(da)  # ... in the null space
        # and it ascends H: the elbow accelerates away from the wall
        _, grad = ctl.clearance(q)
        assert grad @ da > 0.0


def test_nullspace_term_vanishes_without_redundancy():
    """Planar arm, 2-D task, regular configuration: N = I - J+ J is (almost) zero."""
    robot, q = _planar_at((0.35, 0.2, 0.0))
    out = []
    for weight in (0.0, 1e-2):
        ctl = HorizonAvoidance(
            robot,
            obstacles=[WALL],
            points=[Point("tool"), Point("link2")],
            kp=95.0,
            task_axes=(0, 1),
            settings=LocalSettings(nullspace_weight=weight),
        )
        ctl.torque(q, np.zeros(2), np.array([0.4, 0.2, 0.0]))
        out.append(_accel(ctl))
    assert np.linalg.norm(out[1] - out[0]) < 1e-3 * (1.0 + np.linalg.norm(out[0]))


# ----------------------------------------------------------------------------- structure
def test_fixed_sparsity_and_one_workspace():
    """Rows switch on and off along a run; the OSQP workspaces and the sparsity stay."""
    robot, q = _planar_at((0.6, 0.05, 0.0))
    ref = Hold((0.2, 0.1, 0.0), 1.0)  # behind the wall: the tool runs to it and stays on it
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, reference=ref)
    solver, relaxed, nnz = ctl.workspace, ctl.relaxed.workspace, ctl.assembly.A.nnz
    rows_on = []
    v = np.zeros(2)
    for k in range(400):
        tau = ctl.torque(q, v, t=k * 1e-3)
        rows_on.append(ctl.diagnostics["rows_on"])
        a = robot.forward_dynamics(q, v, tau)
        v = v + 1e-3 * a
        q = pin.integrate(robot.model, q, 1e-3 * v)
    assert min(rows_on) == 0 and max(rows_on) > 0  # switched on during the run
    assert ctl.workspace is solver and ctl.relaxed.workspace is relaxed
    assert ctl.assembly.A.nnz == nnz
    assert ctl.ticks == 400 and ctl.failures["brake"] == 0


# ----------------------------------------------------------------------------- fallbacks
def _near_wall_state():
    robot, q = _planar_at((0.31, 0.1, 0.0))
    J = robot.ee_jacobian(q)[:3]
    v = np.linalg.lstsq(J[:2], np.array([-0.8, 0.3]), rcond=None)[0]
    return robot, q, v


@pytest.mark.parametrize(("rung", "level"), [(True, "single-step"), (False, "relaxed")])
def test_fallback_when_osqp_stops_after_one_iteration(rung, level):
    """The look-ahead QP capped at one iteration: the single-step QP on the measured state
    takes the tick (its own solver is not capped), or without that rung the relaxed QP."""
    robot, q, v = _near_wall_state()
    settings = LocalSettings(max_iter=1)
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, settings=settings, single_step=rung)
    tau = ctl.torque(q, v, np.array([0.2, 0.1, 0.0]))
    d = ctl.diagnostics
    assert d["fallback"] == level and d["status"] == FALLBACKS.index(level)
    assert ctl.failures[level] == 1
    assert "maximum iterations" in d["primary_status"]
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= ctl.torque_limit + 1e-9)
    # the relaxed command still respects the wall over the next tick
    a = _accel(ctl)
    J = robot.ee_jacobian(q)[:3]
    x_next = (
        robot.ee_position(q)[0]
        + (J @ v)[0] * 1e-3
        + 0.5e-6 * (J @ a + robot.ee_bias_acceleration(q, v))[0]
    )
    assert x_next >= 0.3 - 1e-7
    if rung:  # the rung's torque is the single-step controller's own, on the same state
        braking = SingleStepSettings().braking_deceleration  # no plan yet: the task's own
        same = replace(ctl.single_step.s, braking_deceleration=braking)
        alone = SingleStepAvoidance(robot, obstacles=[WALL], kp=95.0, settings=same)
        np.testing.assert_allclose(tau, alone.torque(q, v, np.array([0.2, 0.1, 0.0])), atol=1e-9)


def test_strict_mode_raises_solver_failure():
    robot, q, v = _near_wall_state()
    ctl = HorizonAvoidance(
        robot, obstacles=[WALL], kp=95.0, strict=True, settings=LocalSettings(max_iter=1)
    )
    with pytest.raises(SolverFailure, match="maximum iterations") as info:
        ctl.torque(q, v, np.array([0.2, 0.1, 0.0]))
    assert isinstance(info.value, ArmguardError) and info.value.iterations == 1


def test_solver_exception_then_the_single_step_rung_and_its_own_ladder():
    """The look-ahead QP fails: the single-step QP takes the tick; that failing too, its relaxed
    QP; with a plan, the rung tracks the plan's acceleration on the measured state."""
    robot, q, v = _near_wall_state()
    fault = fakes.error("injected fault")
    make = fakes.factory(main=fault)
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, workspace=make)
    rung = ctl.single_step  # its OSQP on every tick, so that the fault below is met
    rung.s = replace(rung.s, unconstrained_first=False)
    x = np.array([0.2, 0.1, 0.0])
    ctl.torque(q, v, x)
    assert ctl.diagnostics["fallback"] == "single-step"
    assert "injected fault" in ctl.diagnostics["primary_status"]
    assert ctl.single_step.diagnostics["fallback"] == "qp"
    make.made["single-step.main"].fault = fault
    tau = ctl.torque(q, v, x, t=1e-3)
    d = ctl.diagnostics
    assert d["fallback"] == "relaxed" and ctl.single_step.diagnostics["fallback"] == "relaxed"
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= ctl.torque_limit + 1e-9)
    assert ctl.failures == {"qp": 0, "single-step": 1, "previous": 0, "relaxed": 1, "brake": 0}
    # with a plan to track, the rung's braking row is the plan-tracking tick's
    assert ctl.single_step.fill.pc["brake_b"] == ctl.s.tick_braking_deceleration


def test_solver_exception_then_both_solvers_failing():
    """The old ladder (``single_step=False``): relaxed, previous, brake."""
    robot, q, v = _near_wall_state()
    make = fakes.factory(main=fakes.error("injected fault"))
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, workspace=make, single_step=False)
    tau = ctl.torque(q, v, np.array([0.2, 0.1, 0.0]))
    assert ctl.diagnostics["fallback"] == "relaxed"
    assert "injected fault" in ctl.diagnostics["primary_status"]
    assert np.all(np.isfinite(tau))
    make.made["relaxed"].fault = fakes.error("injected fault")
    tau = ctl.torque(q, v, np.array([0.2, 0.1, 0.0]), t=1e-3)
    assert ctl.diagnostics["fallback"] == "previous"  # the last tick's plan, shifted, still fits
    assert np.all(np.isfinite(tau))
    ctl.reset()  # no plan to fall back on
    tau = ctl.torque(q, v, np.array([0.2, 0.1, 0.0]), t=2e-3)
    assert ctl.diagnostics["fallback"] == "brake"
    expected = robot.nonlinear_effects(q, v) - robot.mass_matrix(q) @ (ctl.s.brake_gain * v)
    np.testing.assert_allclose(tau, np.clip(expected, -ctl.torque_limit, ctl.torque_limit))
    assert ctl.failures == {"qp": 0, "single-step": 0, "previous": 1, "relaxed": 1, "brake": 1}


def test_start_inside_the_wall_reports_the_row_and_recovers():
    robot, q = _planar_at((0.295, 0.1, 0.0))  # 5 mm inside
    ctl = HorizonAvoidance(robot, obstacles=[WALL], kp=95.0, reference=Hold((0.32, 0.1, 0.0), 1.0))
    ctl.torque(q, np.zeros(2), t=0.0)
    d = ctl.diagnostics
    assert d["fallback"] == "relaxed"
    assert any("tool" in c and "wall" in c for c in d["conflicts"])
    res = simulate(robot, ctl, duration=0.4, q0=q)
    status = res.diagnostics["status"]
    assert status[-1] == 0 and np.all(status[-100:] == 0)  # back to the QP
    assert res.ee[-1][0] > 0.3  # out of the wall
    inside = np.flatnonzero(res.ee[:, 0] < 0.3)
    assert np.all(np.diff(res.ee[: inside[-1] + 2, 0]) > 0.0)  # never deeper in on the way out


# ----------------------------------------------------------------------------- bad input
BAD_SETTINGS = [
    dict(horizon=0),
    dict(horizon=2.5),
    dict(horizon_step=0.0),
    dict(eps_abs=-1.0),
    dict(barrier_gains=(1.0, -1.0)),
    dict(barrier_gains=(1.0,)),
    dict(safety_distance=np.nan),
    dict(max_iter=0),
    dict(fine_steps=20),
    dict(influence_distance=0.0),
]


@pytest.mark.parametrize("kwargs", BAD_SETTINGS)
def test_bad_settings(kwargs):
    with pytest.raises(InvalidParameter, match=next(iter(kwargs))):
        LocalSettings(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(kp=-1.0), "kp"),
        (dict(kp="95"), "kp"),
        (dict(kp=np.inf), "kp"),
        (dict(kp=95.0, kv=(1, 2)), "kv"),
        (dict(kp=95.0, dt=0.0), "dt"),
        (dict(kp=95.0, dt=1.0), "dt"),
        (dict(kp=95.0, task_axes=(0, 3)), "task_axes"),
        (dict(kp=95.0, torque_limit=-5.0), "torque_limit"),
        (dict(kp=95.0, torque_limit=(1.0, 2.0, 3.0)), "torque_limit"),
        (dict(kp=95.0, obstacles=["wall"]), "obstacles"),
        (dict(kp=95.0, reference="circle"), "reference"),
        (dict(kp=95.0, settings={"horizon": 3}), "settings"),
    ],
)
@pytest.mark.parametrize("cls", [HorizonAvoidance, LocalAvoidance])
def test_bad_constructor_arguments(kwargs, field, cls):
    robot = robots.load("planar_2link")
    kwargs = {"obstacles": [WALL], **kwargs}
    with pytest.raises(InvalidParameter, match=field):
        cls(robot, **kwargs)


@pytest.mark.parametrize("cls", [HorizonAvoidance, LocalAvoidance])
def test_bad_tick_inputs(cls):
    robot, q = _planar_at()
    ctl = cls(robot, obstacles=[WALL], kp=95.0)
    cases = [  # (the call, the field it must blame)
        (lambda: ctl.torque(q, np.zeros(2)), "x_ref"),  # no reference at all
        (lambda: ctl.torque(np.array([np.nan, 0.0]), np.zeros(2), np.zeros(3)), "q"),
        (lambda: ctl.torque(q, np.zeros(3), np.zeros(3)), "v"),
        (lambda: ctl.torque(q, np.zeros(2), np.array([np.inf, 0, 0])), "x_ref"),
        (lambda: ctl.torque(q, np.zeros(2), np.zeros(3), xd_ref=(0, 0)), "xd_ref"),
        (lambda: ctl.torque(q, np.zeros(2), q_ref=np.zeros(5)), "q_ref"),
        (lambda: ctl.torque(q, np.zeros(2), np.zeros(3), t=np.nan), "t"),
    ]
    for call, field in cases:
        with pytest.raises(InvalidParameter) as info:
            call()
        assert info.value.name == field, (field, str(info.value))
    assert ctl.ticks == 0  # nothing half-done


def test_row_names_are_readable():
    robot = robots.load("crs_3dof")
    ctl = HorizonAvoidance(
        robot,
        obstacles=[Wall((1, 0, 0), 0.127, name="front")],
        points=[Point("tool"), Point("elbow")],
        kp=45.0,
        settings=LocalSettings(horizon=3),
    )
    names = [ctl.row_name(r) for r in range(ctl.n_rows)]
    assert "knot_distance[knot 2, elbow, front]" in names
    assert "barrier[tool, front]" in names and "next_tick[elbow, front]" in names
    assert "torque[elbow]" in names and "plan_torque[stage 2, waist]" in names
    with pytest.raises(InvalidParameter, match="row"):
        ctl.row_name(ctl.n_rows)
