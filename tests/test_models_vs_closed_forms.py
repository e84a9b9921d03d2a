"""Pinocchio (the URDFs) against the closed forms of SPEC, at 250 seeded states per arm, to 1e-9."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import N_STATES, random_states

TOL = 1e-9


@pytest.fixture(params=["planar_2link", "crs_3dof"])
def arm(request, thesis_arms):
    return next(a for a in thesis_arms if a[0] == request.param)


def _states(oracle, seed=1):
    return random_states(N_STATES, oracle.n, seed)


def test_forward_kinematics(arm):
    _, robot, oracle = arm
    for q, _, _ in _states(oracle):
        np.testing.assert_allclose(robot.ee_position(q), oracle.fk(q), atol=TOL, rtol=0)
        T = robot.frame_placement(q, robot.ee_frame).homogeneous
        np.testing.assert_allclose(T, oracle.transform(q), atol=TOL, rtol=0)


def test_elbow_position(arm):
    name, robot, oracle = arm
    elbow_joint = {"planar_2link": "joint2", "crs_3dof": "elbow"}[name]
    jid = robot.model.getJointId(elbow_joint)
    for q, _, _ in _states(oracle):
        pin.forwardKinematics(robot.model, robot.data, q)
        np.testing.assert_allclose(robot.data.oMi[jid].translation, oracle.elbow(q), atol=TOL)


def test_jacobians_world_and_tool_frame(arm):
    _, robot, oracle = arm
    for q, _, _ in _states(oracle):
        np.testing.assert_allclose(robot.ee_jacobian(q), oracle.jacobian(q), atol=TOL, rtol=0)
        local = robot.frame_jacobian(q, robot.ee_frame, "local")[:3]
        np.testing.assert_allclose(local, oracle.tool_jacobian(q), atol=TOL, rtol=0)


def test_jacobian_derivative_is_the_bias_acceleration(arm):
    _, robot, oracle = arm
    for q, v, _ in _states(oracle):
        expected = oracle.jacobian_derivative(q, v) @ v
        np.testing.assert_allclose(robot.ee_bias_acceleration(q, v), expected, atol=TOL, rtol=0)


def test_mass_matrix_coriolis_gravity(arm):
    _, robot, oracle = arm
    model, data = robot.model, robot.data
    for q, v, _ in _states(oracle):
        np.testing.assert_allclose(robot.mass_matrix(q), oracle.mass_matrix(q), atol=TOL, rtol=0)
        np.testing.assert_allclose(robot.gravity(q), oracle.gravity(q), atol=TOL, rtol=0)
        cv = robot.nonlinear_effects(q, v) - robot.gravity(q)
        np.testing.assert_allclose(cv, oracle.coriolis(q, v), atol=TOL, rtol=0)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        np.testing.assert_allclose(C @ v, oracle.coriolis(q, v), atol=TOL, rtol=0)


def test_inverse_and_forward_dynamics(arm):
    _, robot, oracle = arm
    for q, v, a in _states(oracle):
        tau = robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(tau, oracle.inverse_dynamics(q, v, a), atol=TOL, rtol=0)
        # ABA inverts RNEA, and agrees with the closed-form M^-1 (tau - C v - G).
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, atol=TOL, rtol=0)
        np.testing.assert_allclose(oracle.forward_dynamics(q, v, tau), a, atol=TOL, rtol=0)


def test_model_parameters_are_the_thesis_ones(planar, crs):
    m = planar.model
    assert [i.mass for i in m.inertias[1:]] == [1.0, 1.0]
    np.testing.assert_allclose(m.gravity.linear, [0.0, -9.81, 0.0])
    np.testing.assert_allclose(crs.model.armature, [200e-6] * 3)
    np.testing.assert_allclose(crs.model.gravity.linear, [0.0, 0.0, -9.81])
    # The shoulder (D-H frame 0) is 10 in above the floor; at q = 0 the tool is at (20, 0, 10) in.
    np.testing.assert_allclose(crs.ee_position(np.zeros(3)) / 0.0254, [20.0, 0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(planar.ee_position(np.zeros(2)), [2.0, 0.0, 0.0], atol=1e-15)
    for robot in (planar, crs):
        assert np.all(robot.effort_limit > 0) and np.all(np.isfinite(robot.effort_limit))
        assert np.all(robot.velocity_limit > 0)
        assert np.all(robot.lower_position_limit < robot.upper_position_limit)


def test_limits_cover_the_thesis_paths(thesis_arms):
    """The stated speed and torque limits leave room for the thesis's circle paths."""
    for name, robot, oracle in thesis_arms:
        if name == "planar_2link":
            s = np.linspace(0.0, np.pi / 4, 400)
            pts = np.c_[0.5 + 0.25 * np.cos(8 * s), 0.25 * np.sin(8 * s), 0 * s]
            branch = "plus"
        else:
            s = np.linspace(0.0, np.pi / 3, 400)
            pts = np.c_[7 + 2.5 * np.cos(6 * s), 2.5 * np.sin(6 * s), 5 + 0 * s] * 0.0254
            branch = "elbow_up"
        qs = np.array([oracle.ik_branch(p, branch) for p in pts])
        dt = s[1] - s[0]
        v = np.gradient(qs, dt, axis=0)
        a = np.gradient(v, dt, axis=0)
        tau = np.array([robot.inverse_dynamics(*x) for x in zip(qs, v, a, strict=True)])
        assert np.all(np.abs(v).max(axis=0) < robot.velocity_limit), name
        assert np.all(np.abs(tau).max(axis=0) < 0.5 * robot.effort_limit), name
        assert np.all(qs >= robot.lower_position_limit) and np.all(qs <= robot.upper_position_limit)
