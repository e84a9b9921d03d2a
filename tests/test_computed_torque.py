"""Computed torque on a perfect model: the error obeys e'' + Kv e' + Kp e = 0."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from avoidance import JointTrajectory
from controllers import ComputedTorque, TrajectoryTracker, simulate
from robots.errors import InvalidParameter


def _step_response(robot, kp, kv, e0, dt=1e-4, duration=1.5):
    ctrl = ComputedTorque(robot, kp=kp, kv=kv)
    q_ref = np.full(robot.nv, 0.3)
    zero = np.zeros(robot.nv)
    result = simulate(
        robot,
        lambda t, q, v: ctrl.torque(q, v, q_ref, zero, zero),
        duration=duration,
        dt=dt,
        q0=q_ref - e0,
    )
    return result.t, q_ref - result.q  # e(t), shape (N, nv)


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof"])
def test_critically_damped_error_decay(name):
    robot = robots.load(name)
    kp = 100.0
    w = np.sqrt(kp)
    e0 = np.linspace(0.2, -0.1, robot.nv)
    t, e = _step_response(robot, kp, None, e0)
    expected = np.outer((1.0 + w * t) * np.exp(-w * t), e0)  # zeta = 1
    np.testing.assert_allclose(e, expected, atol=2e-3 * np.abs(e0).max())
    # critically damped: no overshoot, the error never changes sign
    assert np.all(e * np.sign(e0) >= -1e-6)


def test_underdamped_gains_give_the_predicted_oscillation():
    robot = robots.load("planar_2link")
    kp, kv = 100.0, 4.0  # zeta = 0.2
    w, zeta = np.sqrt(kp), kv / (2 * np.sqrt(kp))
    wd = w * np.sqrt(1 - zeta**2)
    e0 = np.array([0.1, 0.05])
    t, e = _step_response(robot, kp, kv, e0)
    env = np.exp(-zeta * w * t)
    expected = np.outer(env * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)), e0)
    np.testing.assert_allclose(e, expected, atol=2e-3 * np.abs(e0).max())
    assert e[:, 0].min() < -0.04 * e0[0]  # it overshoots, as zeta < 1 must


def test_default_kv_is_critical_damping_and_gains_validate():
    robot = robots.load("crs_3dof")
    ctrl = ComputedTorque(robot, kp=45)
    np.testing.assert_allclose(ctrl.kv, 2 * np.sqrt(45))
    np.testing.assert_allclose(ctrl.damping_ratio, 1.0)
    per_joint = ComputedTorque(robot, kp=[10, 20, 30], kv=[1, 2, 3])
    np.testing.assert_allclose(per_joint.kp, [10, 20, 30])
    for bad in (0, -1, np.nan, np.inf, "100", [1, 2], None):
        with pytest.raises(InvalidParameter, match="kp"):
            ComputedTorque(robot, kp=bad)
    with pytest.raises(InvalidParameter, match="kv"):
        ComputedTorque(robot, kp=10, kv=-2)


def test_torque_is_one_rnea_call_and_equals_the_closed_form():
    robot = robots.load("planar_2link")
    oracle = robot.analytic
    ctrl = ComputedTorque(robot, kp=95, kv=19.5)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, v, qr, vr, ar = (rng.uniform(-2, 2, 2) for _ in range(5))
        a_cmd = ar + 19.5 * (vr - v) + 95 * (qr - q)
        expected = oracle.mass_matrix(q) @ a_cmd + oracle.coriolis(q, v) + oracle.gravity(q)
        np.testing.assert_allclose(ctrl.torque(q, v, qr, vr, ar), expected, atol=1e-9)
    with pytest.raises(InvalidParameter, match="q_ref"):
        ctrl.torque([0, 0], [0, 0], [np.nan, 0], [0, 0], [0, 0])


def _double_integrator_reference(dt):
    n = round(0.4 / dt)
    a = np.zeros((n, 2))
    a[: n // 4] = [20.0, -10.0]
    a[n // 4 : n // 2] = [-20.0, 10.0]
    q = np.zeros((n, 2))
    v = np.zeros((n, 2))
    q[0] = [0.3, 0.5]
    for k in range(n - 1):
        q[k + 1] = q[k] + v[k] * dt + 0.5 * a[k] * dt**2
        v[k + 1] = v[k] + a[k] * dt
    return JointTrajectory(np.arange(n) * dt, q, v, a)


def _tracking_error(robot, traj, feed_forward=True):
    if not feed_forward:
        traj = JointTrajectory(traj.t, traj.q, traj.v, 0 * traj.a)
    tracker = TrajectoryTracker(ComputedTorque(robot, kp=100), traj)
    result = simulate(robot, tracker, duration=traj.duration, dt=traj.dt, q0=traj.q[0])
    assert "joint_error" in result.diagnostics
    return np.abs(result.q - traj.q).max()


def test_tracker_follows_a_double_integrator_reference_to_first_order_in_dt():
    """With the acceleration feed-forward the only error left is the zero-order hold's, O(dt)."""
    robot = robots.load("planar_2link")
    coarse = _double_integrator_reference(1e-3)
    err = _tracking_error(robot, coarse)
    assert err < 0.01 * _tracking_error(robot, coarse, feed_forward=False)
    ratio = _tracking_error(robot, _double_integrator_reference(5e-4)) / err
    assert 0.4 < ratio < 0.6
