"""robots.load: every catalogue robot loads offline and falls conserving energy; identities;
clear errors for unknown names, frames and broken URDF files."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

import robots
from robots.errors import ArmguardError, ModelError, UnknownFrame, UnknownRobot


@functools.cache
def _load(name: str) -> robots.Robot:
    return robots.load(name)


@pytest.mark.parametrize("name", robots.available())
def test_model_loads_and_falls_conserving_energy(name):
    robot = _load(name)
    assert robot.name == name
    assert robot.nv >= 2 and robot.q0.shape == (robot.nq,)
    assert robot.model.frames[robot.ee_frame_id].name == robot.ee_frame
    assert robot.visual_model is not None and len(robot.visual_model.geometryObjects) > 0
    rng = np.random.default_rng(7)
    q, v = robot.random_configuration(rng), np.zeros(robot.nv)
    assert np.all(q >= robot.lower_position_limit - 1e-12)
    assert np.all(q <= robot.upper_position_limit + 1e-12)
    # 0.2 s of free fall under gravity (semi-implicit Euler, symplectic, 0.25 ms steps): the
    # energy stays within 1.5 % of what the fall exchanges (measured at most 0.99 %, the
    # pendulum of continuous joints; 0.03-0.15 % the arms); dropping the Coriolis terms from
    # the dynamics makes it 1.9-57 %
    data = robot.model.createData()

    def energy(q, v):
        kinetic = pin.computeKineticEnergy(robot.model, data, q, v)
        return kinetic + pin.computePotentialEnergy(robot.model, data, q)

    dt, start, potential = 2.5e-4, energy(q, v), pin.computePotentialEnergy(robot.model, data, q)
    drift = exchanged = 0.0
    for _ in range(800):
        a = robot.forward_dynamics(q, v, np.zeros(robot.nv))
        v = v + dt * a
        q = robot.integrate(q, v, dt)
        drift = max(drift, abs(energy(q, v) - start))
        fallen = pin.computePotentialEnergy(robot.model, data, q) - potential
        exchanged = max(exchanged, abs(fallen))
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
    assert drift <= 0.015 * exchanged + 1e-9  # J
    p, J = robot.ee_position(q), robot.ee_jacobian(q)
    assert p.shape == (3,) and J.shape == (3, robot.nv)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(J))


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof", "ur5", "panda", "kinova"])
def test_pinocchio_identities(name):
    """nle == rnea(q, v, 0), g == rnea(q, 0, 0), M^-1 == inv(crba), tau = M a + nle."""
    robot = _load(name)
    model, data = robot.model, robot.data
    rng = np.random.default_rng(8)
    zero = np.zeros(robot.nv)
    for _ in range(20):
        q = robot.random_configuration(rng)
        v, a = rng.uniform(-2, 2, robot.nv), rng.uniform(-2, 2, robot.nv)
        nle = robot.nonlinear_effects(q, v)
        np.testing.assert_allclose(nle, robot.inverse_dynamics(q, v, zero), atol=1e-9)
        np.testing.assert_allclose(
            robot.gravity(q), robot.inverse_dynamics(q, zero, zero), atol=1e-9
        )
        M = robot.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=0)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        minv = pin.computeMinverse(model, data, q)
        minv = np.triu(minv) + np.triu(minv, 1).T
        np.testing.assert_allclose(minv @ M, np.eye(robot.nv), atol=1e-8)
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), M @ a + nle, atol=1e-9)


def test_panda_fingers_are_locked_and_ur3_is_a_ur3():
    panda = _load("panda")
    assert panda.nq == panda.nv == 7
    assert not any("finger" in j for j in panda.joint_names)
    # example-robot-data's own table maps "ur3" to the UR5 loader; armguard loads the UR3.
    ur3, ur5 = _load("ur3"), _load("ur5")
    mass = [sum(i.mass for i in r.model.inertias) for r in (ur3, ur5)]
    assert mass[0] < 0.6 * mass[1]


def test_thesis_arms_start_stretched(planar, crs):
    np.testing.assert_array_equal(planar.q0, np.zeros(2))
    np.testing.assert_array_equal(crs.q0, np.zeros(3))


def test_unknown_robot_lists_the_available_names():
    with pytest.raises(UnknownRobot) as info:
        robots.load("ur55")
    err = info.value
    assert isinstance(err, ArmguardError) and isinstance(err, LookupError)
    assert err.name == "ur55" and "ur5" in err.available and "planar_2link" in str(err)


def test_unknown_frame_lists_the_frames():
    with pytest.raises(UnknownFrame) as info:
        robots.load("planar_2link", ee_frame="gripper")
    assert "tool" in info.value.available and "'gripper'" in str(info.value)
    with pytest.raises(UnknownFrame):
        _load("planar_2link").frame_position(np.zeros(2), "nope")


def test_ee_frame_override(planar):
    elbow = robots.load("planar_2link", ee_frame="link2")
    np.testing.assert_allclose(elbow.ee_position([0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-15)


def test_urdf_path_loads(tmp_path):
    from robots.loading import _HERE

    robot = robots.load(str(_HERE / "planar_2link" / "planar_2link.urdf"))
    assert robot.source == "urdf" and robot.ee_frame == "tool"
    np.testing.assert_allclose(robot.ee_position([0.0, 0.0]), [2.0, 0.0, 0.0])


def test_broken_urdf_files_raise_model_errors(tmp_path):
    missing = tmp_path / "missing.urdf"
    with pytest.raises(ModelError, match="no such file"):
        robots.load(str(missing))
    not_xml = tmp_path / "garbage.urdf"
    not_xml.write_text("this is <not xml")
    with pytest.raises(ModelError, match="XML"):
        robots.load(not_xml)
    no_joint = tmp_path / "lonely.urdf"
    no_joint.write_text('<robot name="lonely"><link name="base"/></robot>')
    with pytest.raises(ModelError, match="no movable joint"):
        robots.load(no_joint)
    not_urdf = tmp_path / "svg.urdf"
    not_urdf.write_text("<svg><rect/></svg>")
    with pytest.raises(ModelError):
        robots.load(not_urdf)


def test_each_load_of_an_example_robot_data_arm_is_its_own():
    """The meshes are read once a process; every load still gets its own model and geometry."""
    first, second = robots.load("panda"), robots.load("panda")
    assert first.model is not second.model and first.collision_model is not second.collision_model
    first.model.lowerPositionLimit[0] = -0.1
    first.model.inertias[1].mass = 99.0
    first.collision_model.geometryObjects[0].placement.translation[:] = 1.0
    third = robots.load("panda")
    assert third.model.lowerPositionLimit[0] == second.model.lowerPositionLimit[0] != -0.1
    assert third.model.inertias[1].mass == second.model.inertias[1].mass != 99.0
    placed = third.collision_model.geometryObjects[0].placement.translation
    np.testing.assert_array_equal(
        placed, second.collision_model.geometryObjects[0].placement.translation
    )
    assert not np.allclose(placed, 1.0)
    np.testing.assert_array_equal(third.q0, second.q0)
