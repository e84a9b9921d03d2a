"""Plants that are not the model, and the disturbance observer.

Oracles: Pinocchio identities (CRBA and RNEA of the scaled model against the original's, the
payload's inertia as ``m J^T J`` of the tool point), the plant's own recorded states (the
delay), the friction formula, sample statistics of the seeded noise, the closed form of the
observer's first-order filter, and MuJoCo's forward dynamics against Pinocchio's ABA.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from controllers import (
    Mismatch,
    MismatchedPlant,
    PinocchioPlant,
    Plant,
    SingleStepAvoidance,
    SingleStepSettings,
    make_plant,
    run,
    simulate,
)
from controllers.online.observer import DisturbanceObserver
from controllers.plants import MISMATCHES
from robots.errors import InvalidParameter

ARMS = ("planar_2link", "crs_3dof", "panda")


def _states(robot, rng, n=5):
    for _ in range(n):
        yield robot.random_configuration(rng), rng.normal(size=robot.nv)


@pytest.mark.parametrize("arm", ARMS)
def test_scaled_links_scale_the_inertia_matrix_and_gravity(arm):
    robot = robots.load(arm)
    plant = MismatchedPlant(robot, Mismatch(mass_scale=1.2))
    arm_inertia = np.diag(robot.model.armature)  # the motors' are not the links'
    rng = np.random.default_rng(0)
    for q, _ in _states(robot, rng):
        M = pin.crba(robot.model, robot.model.createData(), q)
        M_plant = pin.crba(plant.model, plant.model.createData(), q)
        np.testing.assert_allclose(
            np.triu(M_plant), np.triu(1.2 * (M - arm_inertia) + arm_inertia), atol=1e-12
        )
        g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        g_plant = pin.computeGeneralizedGravity(plant.model, plant.model.createData(), q)
        np.testing.assert_allclose(g_plant, 1.2 * g, atol=1e-10)


@pytest.mark.parametrize("arm", ARMS)
def test_a_payload_adds_a_point_mass_at_the_tool(arm):
    robot = robots.load(arm)
    plant = MismatchedPlant(robot, Mismatch(payload=0.5))
    rng = np.random.default_rng(1)
    for q, _ in _states(robot, rng):
        M = pin.crba(robot.model, robot.model.createData(), q)
        M_plant = pin.crba(plant.model, plant.model.createData(), q)
        J = robot.ee_jacobian(q)[:3]  # the tool point's translational Jacobian (world)
        np.testing.assert_allclose(np.triu(M_plant - M), np.triu(0.5 * J.T @ J), atol=1e-10)
        g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        g_plant = pin.computeGeneralizedGravity(plant.model, plant.model.createData(), q)
        np.testing.assert_allclose(g_plant - g, -0.5 * J.T @ robot.model.gravity.linear, atol=1e-9)


def test_friction_is_the_stated_formula():
    robot = robots.load("planar_2link")
    plant = MismatchedPlant(robot, Mismatch(viscous=0.5, coulomb=2.0, coulomb_velocity=0.1))
    v = np.array([0.3, -0.02])
    expected = -0.5 * v - 2.0 * np.tanh(v / 0.1)
    np.testing.assert_allclose(plant.joint_torque(robot.q0, v), expected, atol=1e-15)
    # and it acts: the plant's acceleration is ABA's under the command plus that torque
    tau = np.array([1.0, -0.5])
    plant.reset(robot.q0, v)
    a = plant._acceleration(plant.q, plant.v, tau)
    np.testing.assert_allclose(a, robot.forward_dynamics(robot.q0, v, tau + expected), atol=1e-12)


def test_the_exact_plant_is_the_simulation_of_0_1():
    """``plant=None``, ``"exact"`` and a PinocchioPlant give the same run, bit for bit."""
    robot = robots.load("planar_2link")
    policy = _pd(robot)
    runs = [
        simulate(robot, policy, duration=0.05, plant=p)
        for p in (None, "exact", PinocchioPlant(robot), Mismatch())
    ]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.q, runs[0].q)
    assert runs[0].metadata["plant"] == {"plant": "exact", "integrator": "rk4", "substeps": 1}
    assert runs[3].metadata["plant"]["plant"] == "mismatch"


def _pd(robot, q_ref=None):
    q_ref = robot.q0 + 0.3 if q_ref is None else q_ref

    def policy(t, q, v):
        return robot.inverse_dynamics(q, v, 100.0 * (q_ref - q) - 20.0 * v)

    return policy


def test_the_state_arrives_delay_ticks_late():
    robot = robots.load("crs_3dof")
    seen = []

    def policy(t, q, v):
        seen.append((q.copy(), v.copy()))
        return _pd(robot)(t, q, v)

    result = simulate(robot, policy, duration=0.02, plant=Mismatch(delay=3))
    seen_q = np.array([s[0] for s in seen])
    np.testing.assert_array_equal(seen_q[3:], result.q[:-3])
    np.testing.assert_array_equal(seen_q[:3], np.repeat(result.q[:1], 3, axis=0))


def test_the_noise_is_seeded_and_of_the_stated_size():
    robot = robots.load("planar_2link")
    noisy = Mismatch(encoder_noise=1e-3, velocity_noise=2e-2, seed=7)
    plant = MismatchedPlant(robot, noisy)
    plant.reset(robot.q0, np.zeros(2))
    errors_q, errors_v = [], []
    for _ in range(4000):
        plant.step(np.zeros(2), 1e-3)
        q, v = plant.measure()
        q_true, v_true = plant.state()
        errors_q.append(q - q_true)
        errors_v.append(v - v_true)
    assert np.std(errors_q) == pytest.approx(1e-3, rel=0.05)
    assert np.std(errors_v) == pytest.approx(2e-2, rel=0.05)
    again = simulate(robot, _pd(robot), duration=0.05, plant=noisy)
    np.testing.assert_array_equal(
        again.q, simulate(robot, _pd(robot), duration=0.05, plant=noisy).q
    )
    other = simulate(robot, _pd(robot), duration=0.05, plant=Mismatch(encoder_noise=1e-3, seed=8))
    assert not np.array_equal(again.q, other.q)


def test_torque_noise_is_added_to_the_command():
    robot = robots.load("planar_2link")
    plant = MismatchedPlant(robot, Mismatch(torque_noise=0.5, seed=3))
    plant.reset(robot.q0, np.zeros(2))
    draws = np.random.default_rng(3).normal(0.0, 0.5, 2)
    tau = np.array([2.0, 1.0])
    plant.step(tau, 1e-3)
    exact = PinocchioPlant(robot)
    exact.reset(robot.q0, np.zeros(2))
    exact.step(tau + draws, 1e-3)
    np.testing.assert_allclose(plant.state()[0], exact.state()[0], atol=1e-15)


@pytest.mark.parametrize(
    ("given", "field"),
    [
        (dict(mass_scale=0.0), "mass_scale"),
        (dict(payload=-1.0), "payload"),
        (dict(delay=-1), "delay"),
        (dict(delay=1.5), "delay"),
        (dict(viscous=float("nan")), "viscous"),
    ],
)
def test_a_bad_mismatch_names_its_field(given, field):
    with pytest.raises(InvalidParameter, match=rf"^{field}\b"):
        Mismatch(**given)


def test_make_plant_knows_its_names_and_refuses_others():
    robot = robots.load("planar_2link")
    assert isinstance(make_plant("exact", robot), PinocchioPlant)
    assert make_plant("mismatch", robot).mismatch == MISMATCHES["mismatch"]
    assert MISMATCHES["mismatch"] == Mismatch(mass_scale=1.2, viscous=0.5, delay=1)
    mine = PinocchioPlant(robot)
    assert make_plant(mine, robot) is mine and isinstance(mine, Plant)
    with pytest.raises(InvalidParameter, match=r"^plant"):
        make_plant("heavy", robot)


# ----------------------------------------------------------------------------- the observer
def test_the_observer_follows_a_constant_disturbance_as_its_first_order_filter():
    """Model-consistent data with a constant unmodelled torque d: the residual is d every tick,
    and the estimate is ``d (1 - (1 - alpha)^k)`` after k residuals."""
    rng = np.random.default_rng(0)
    n, dt, bandwidth = 3, 1e-3, 50.0
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    h, d, tau = rng.normal(size=n), np.array([1.5, -0.4, 0.2]), rng.normal(size=n)
    obs = DisturbanceObserver(n, dt, bandwidth, np.full(n, 10.0))
    v = np.zeros(n)
    alpha = 1.0 - np.exp(-bandwidth * dt)
    for k in range(200):
        corrected = obs.correct(M, h, v, k * dt)
        np.testing.assert_allclose(obs.estimate, d * (1.0 - (1.0 - alpha) ** k), atol=1e-12)
        np.testing.assert_allclose(corrected, h - obs.estimate, atol=1e-15)
        obs.applied(tau)
        v = v + dt * np.linalg.solve(M, tau - h + d)  # the true arm: M a + h = tau + d


def test_the_observer_is_clipped_at_its_limit():
    obs = DisturbanceObserver(1, 1e-3, 1e4, np.array([0.3]))
    M, h = np.eye(1), np.zeros(1)
    obs.correct(M, h, np.zeros(1), 0.0)
    obs.applied(np.zeros(1))
    obs.correct(M, h, np.array([1.0]), 1e-3)  # a residual of 1000 N m
    assert obs.estimate[0] == pytest.approx(0.3)
    obs.applied(np.zeros(1))
    obs.correct(M, h, np.array([5.0]), 0.5)  # not the next tick: a new motion, nothing seen
    assert obs.estimate[0] == 0.0


def test_on_the_exact_model_the_observer_sees_almost_nothing_and_changes_little():
    """Fig 4.12 on the exact plant: the observer on or off, the same run to 0.1 mm."""
    on = run("fig4_12", "single-step")
    off = run("fig4_12", "single-step", settings=SingleStepSettings(disturbance_bandwidth=0.0))
    assert abs(on.metrics["max_deviation"] - off.metrics["max_deviation"]) < 1e-4
    assert on.metrics["max_penetration"] <= 0.05e-3


def test_the_observer_removes_the_steady_offset_of_a_heavier_arm():
    """The single-step form on Fig 4.12 with a 20 % heavier, damped, late plant: 128 mm off
    without the observer (no integral action), within 1.5x the exact model's + 1 mm with it."""
    exact = run("fig4_12", "single-step").metrics["max_deviation"]
    on = run("fig4_12", "single-step", plant="mismatch").metrics
    off = SingleStepSettings(disturbance_bandwidth=0.0)
    without = run("fig4_12", "single-step", plant="mismatch", settings=off).metrics
    assert on["max_deviation"] <= 1.5 * exact + 1e-3
    assert without["max_deviation"] > 3.0 * exact  # the defect the observer cures
    assert on["max_penetration"] <= 0.05e-3


def test_the_controller_reports_its_estimate():
    """``diagnostics["disturbance"]`` is the largest |estimate| (0 before two ticks); on the
    exact plant it is the integration error (measured 4e-6 N m), on the heavier arm the
    torque its model misses (1.7 N m)."""
    robot = robots.load("planar_2link")
    from avoidance import Wall

    ctl = SingleStepAvoidance(robot, obstacles=[Wall((1, 0, 0), -5.0)], kp=100.0)
    q = robot.q0 + 0.2
    ctl.torque(q, np.zeros(2), np.array([1.0, 1.0, 0.0]))
    assert np.all(ctl.observer.estimate == 0.0)  # nothing seen yet
    assert ctl.diagnostics["disturbance"] == 0.0
    exact = run("fig4_12", "single-step")
    heavy = run("fig4_12", "single-step", plant="mismatch")
    assert exact.metrics["max_disturbance_estimate"] < 1e-3
    assert heavy.metrics["max_disturbance_estimate"] > 0.5
    recorded = heavy.diagnostics["disturbance"]
    assert heavy.metrics["max_disturbance_estimate"] == recorded.max()


def test_without_mujoco_the_plant_says_what_to_install(monkeypatch):
    """``mujoco`` hidden: a MissingDependency (an ArmguardError) naming the extra."""
    import sys

    from robots.errors import ArmguardError, MissingDependency

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now fails
    monkeypatch.delitem(sys.modules, "controllers.plants.mujoco_plant", raising=False)
    with pytest.raises(MissingDependency, match=r"armguard\[mujoco\]") as info:
        make_plant("mujoco", robots.load("planar_2link"))
    assert isinstance(info.value, ArmguardError) and info.value.package == "mujoco"
