"""The MuJoCo plant against Pinocchio: forward dynamics to 1e-6, whole runs to 1e-6 m.

Skipped, saying so, only where the optional ``mujoco`` package is not installed (``make test``
and CI install it with the ``dev`` extra).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("mujoco", reason="the optional package mujoco is not installed")

import robots
from controllers import run
from controllers.plants import PinocchioPlant
from controllers.plants.mujoco_plant import MujocoPlant, mujoco_urdf


@pytest.mark.parametrize("arm", ["planar_2link", "crs_3dof", "panda", "ur5"])
def test_mujoco_accelerations_are_pinocchio_aba(arm):
    robot = robots.load(arm)
    plant = MujocoPlant(robot)
    data = robot.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        tau = 0.3 * robot.effort_limit * rng.normal(size=robot.nv)
        a = pin.aba(robot.model, data, q, v, tau)
        np.testing.assert_allclose(plant.acceleration(q, v, tau), a, atol=1e-6 * (1 + abs(a).max()))


@pytest.mark.parametrize("arm", ["planar_2link", "panda"])
def test_open_loop_steps_follow_the_pinocchio_plant(arm):
    robot = robots.load(arm)
    mj, pn = MujocoPlant(robot), PinocchioPlant(robot)
    rng = np.random.default_rng(1)
    q0 = robot.random_configuration(rng)
    for plant in (mj, pn):
        plant.reset(q0, np.zeros(robot.nv))
    for _ in range(200):  # 0.2 s under a varying torque, RK4 in both
        tau = 0.2 * robot.effort_limit * rng.normal(size=robot.nv)
        mj.step(tau, 1e-3)
        pn.step(tau, 1e-3)
    np.testing.assert_allclose(mj.state()[0], pn.state()[0], atol=1e-6)
    np.testing.assert_allclose(mj.state()[1], pn.state()[1], atol=1e-6)


def test_the_panda_fingers_are_fixed_where_the_model_locks_them():
    robot = robots.load("panda")
    assert set(robot.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    text = mujoco_urdf(robot)
    assert "<visual" not in text and "<collision" not in text
    assert MujocoPlant(robot).model.njnt == robot.nv


@pytest.mark.parametrize("name", ["fig4_7", "fig4_12"])
@pytest.mark.parametrize("method", ["local", "single-step"])
def test_closed_loop_runs_on_mujoco_equal_the_exact_plant(name, method):
    exact, mj = run(name, method), run(name, method, plant="mujoco")
    assert mj.metadata["plant"]["plant"] == "mujoco"
    assert np.abs(mj.ee - exact.ee).max() <= 1e-6
    assert mj.metrics["max_penetration"] <= 0.05e-3
