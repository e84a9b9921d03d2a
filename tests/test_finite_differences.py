"""Jacobians and dynamic terms against finite differences (one shared helper), on every arm kind."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_states
from finite_differences import jacobian_fd, time_derivative_fd

import robots

FD_TOL = 1e-6  # central differences with eps = 1e-6: truncation ~1e-12, rounding ~1e-10


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof"])
def test_closed_form_jacobians_match_finite_differences(name):
    oracle = getattr(robots.analytic, name)
    for q, v, _ in random_states(40, oracle.n, seed=2):
        np.testing.assert_allclose(oracle.jacobian(q), jacobian_fd(oracle.fk, q), atol=FD_TOL)
        np.testing.assert_allclose(
            oracle.jacobian_derivative(q, v),
            time_derivative_fd(oracle.jacobian, q, v),
            atol=FD_TOL,
        )


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof"])
def test_closed_form_coriolis_from_christoffel(name):
    """C(q, v) v = M_dot v - 1/2 d(v^T M v)/dq, with M differentiated numerically."""
    oracle = getattr(robots.analytic, name)
    for q, v, _ in random_states(40, oracle.n, seed=3):
        m_dot = time_derivative_fd(oracle.mass_matrix, q, v)
        grad = jacobian_fd(lambda x, v=v: v @ oracle.mass_matrix(x) @ v, q)
        np.testing.assert_allclose(oracle.coriolis(q, v), m_dot @ v - 0.5 * grad, atol=FD_TOL)


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof"])
def test_closed_form_gravity_is_the_potential_gradient(name):
    """G = dU/dq with U from Pinocchio's potential energy of the URDF model."""
    oracle = getattr(robots.analytic, name)
    robot = robots.load(name)
    model, data = robot.model, robot.data
    for q, _, _ in random_states(40, oracle.n, seed=4):
        grad = jacobian_fd(lambda x: pin.computePotentialEnergy(model, data, x), q)
        np.testing.assert_allclose(oracle.gravity(q), grad, atol=FD_TOL)


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof", "ur5", "panda", "kinova"])
def test_pinocchio_tool_jacobian_matches_finite_differences(name):
    """Also on kinova, whose continuous joints make nq != nv (steps go through integrate)."""
    robot = robots.load(name)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = robot.random_configuration(rng)
        v = rng.uniform(-1.0, 1.0, robot.nv)
        fd = jacobian_fd(robot.ee_position, q, model=robot.model)
        np.testing.assert_allclose(robot.ee_jacobian(q), fd, atol=FD_TOL)
        # J_dot v, the bias acceleration, as the time derivative of J along v.
        j_dot = time_derivative_fd(robot.ee_jacobian, q, v, model=robot.model)
        np.testing.assert_allclose(robot.ee_bias_acceleration(q, v), j_dot @ v, atol=FD_TOL)


def test_finite_difference_helper_catches_a_wrong_jacobian():
    """The helper is sharp enough to see a sign error in one entry (the test can fail)."""
    oracle = robots.analytic.planar_2link
    q = np.array([0.3, 0.7])
    wrong = oracle.jacobian(q).copy()
    wrong[0, 1] *= -1.0
    assert not np.allclose(wrong, jacobian_fd(oracle.fk, q), atol=FD_TOL)
