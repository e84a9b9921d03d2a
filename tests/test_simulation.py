"""The simulation loop: integrators against each other and against energy, saving and loading."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from controllers import SimulationResult, simulate
from controllers.simulation import SimulationDiverged
from robots.errors import InvalidParameter


def _energy(robot, q, v):
    return pin.computeKineticEnergy(robot.model, robot.data, q, v) + pin.computePotentialEnergy(
        robot.model, robot.data, q
    )


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof"])
def test_rk4_conserves_energy_of_the_unactuated_arm(name):
    robot = robots.load(name)
    q0 = np.linspace(0.4, -0.3, robot.nq)
    zero = np.zeros(robot.nv)
    res = simulate(robot, lambda t, q, v: zero, duration=1.0, dt=1e-3, q0=q0)
    e = np.array([_energy(robot, q, v) for q, v in zip(res.q, res.v, strict=True)])
    assert np.ptp(e) < 1e-6 * max(1.0, abs(e[0]))
    euler = simulate(robot, lambda t, q, v: zero, duration=1.0, dt=1e-3, q0=q0, integrator="euler")
    e2 = np.array([_energy(robot, q, v) for q, v in zip(euler.q, euler.v, strict=True)])
    assert np.ptp(e2) > 10 * np.ptp(e)  # first order: visibly worse, and bounded (symplectic)
    assert np.ptp(e2) < 1e-1 * max(1.0, abs(e2[0]))


def test_substeps_converge_to_the_same_motion():
    robot = robots.load("planar_2link")
    tau = np.array([5.0, -1.0])
    coarse = simulate(robot, lambda t, q, v: tau, duration=0.5, dt=1e-3)
    fine = simulate(robot, lambda t, q, v: tau, duration=0.5, dt=1e-3, substeps=4)
    np.testing.assert_allclose(coarse.q, fine.q, atol=1e-9)


def test_saturation_clips_at_the_effort_limit():
    robot = robots.load("planar_2link")
    res = simulate(robot, lambda t, q, v: np.array([1e4, -1e4]), duration=0.01, saturate=True)
    np.testing.assert_allclose(np.abs(res.tau).max(axis=0), robot.effort_limit)


def test_save_and_load_round_trip(tmp_path):
    robot = robots.load("planar_2link")

    class Policy:
        def __init__(self):
            self.diagnostics = {}

        def __call__(self, t, q, v):
            self.diagnostics = {"status": 1, "t2": t * 2}
            return np.zeros(2)

    res = simulate(robot, Policy(), duration=0.05)
    res.metrics = {"max_penetration": 0.0}
    path = res.save(tmp_path / "run.npz")
    back = SimulationResult.load(path)
    for name in ("t", "q", "v", "tau", "ee", "ee_ref"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    np.testing.assert_array_equal(back.diagnostics["t2"], 2 * res.t)
    assert back.metadata["robot"] == "planar_2link" and back.metrics == res.metrics


def test_bad_arguments_and_divergence():
    robot = robots.load("planar_2link")
    zero = lambda t, q, v: np.zeros(2)  # noqa: E731
    for kwargs in (
        {"duration": 0},
        {"duration": 1, "dt": 0},
        {"duration": 1, "dt": 1.0},
        {"duration": 1, "integrator": "rk45"},
        {"duration": 1, "substeps": 0},
        {"duration": 1, "q0": [np.nan, 0]},
    ):
        with pytest.raises(InvalidParameter):
            simulate(robot, zero, **kwargs)
    with pytest.raises(SimulationDiverged, match="torque"):
        simulate(robot, lambda t, q, v: np.array([np.nan, 0.0]), duration=0.01)
