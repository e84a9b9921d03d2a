"""The tool orientation task (avoidance.terms.orientation) in the single-step form.

Oracles: finite differences of the tool frame's rotation (Pinocchio's forward kinematics and
log3) for the angular Jacobian and the angular drift the cost is built from; the recorded joint
positions' tool rotations for the closed loop.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

import robots
from avoidance import InvalidParameter, Line, Wall
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Variables
from avoidance.terms import Orientation, OrientationTask, orientation_error
from controllers import SingleStepAvoidance, simulate
from controllers.experiments.metrics import point_clearances

DOWN = np.diag([1.0, -1.0, -1.0])  # the tool's z axis along world -z


@functools.cache
def _panda() -> robots.Robot:
    return robots.load("panda")


def _rotation(q: np.ndarray) -> np.ndarray:
    panda = _panda()
    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, q)
    return data.oMf[panda.frame_id(panda.ee_frame)].rotation.copy()


def _angular_velocity(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The tool's angular velocity (rad/s, its axes) at ``(q, v)``, by finite differences."""
    h, R = 1e-6, _rotation(q)
    return np.column_stack([pin.log3(R.T @ _rotation(q + h * e)) / h for e in np.eye(7)]) @ v


def test_the_cost_is_built_from_the_tool_frames_angular_motion():
    """H and q of the piece against J_omega and the drift by finite differences."""
    panda = _panda()
    a = Variables().add("a0", panda.nv)
    target = pin.utils.rpyToMatrix(0.2, -0.1, 0.4) @ DOWN
    o = Orientation(target, weights=(1.0, 2.0, 0.5), kp=50.0, kv=10.0, scale=0.2)
    task = OrientationTask(a, panda.model, panda.frame_id(panda.ee_frame), o)
    rng = np.random.default_rng(3)
    q, v = panda.q0 + rng.normal(scale=0.2, size=7), rng.normal(scale=0.5, size=7)
    H, lin = np.zeros((7, 7)), np.zeros(7)
    task.fill(TickState(q=q, v=v, t=0.0), H, lin)
    h, R = 1e-6, _rotation(q)
    J = np.column_stack([pin.log3(R.T @ _rotation(q + h * e)) / h for e in np.eye(7)])
    drift = (_angular_velocity(q + v * 1e-4, v) - _angular_velocity(q - v * 1e-4, v)) / 2e-4
    omega = pin.log3(R.T @ _rotation(q + v * 1e-6)) / 1e-6
    assert np.allclose(omega, J @ v, atol=1e-4)
    w2, weight = o.weights**2, 0.5 * o.scale**2
    e = orientation_error(R, target)
    alpha = o.kp * e - o.kv * (J @ v)
    np.testing.assert_allclose(H, 2 * weight * J.T @ (w2[:, None] * J), atol=1e-6)
    np.testing.assert_allclose(lin, 2 * weight * J.T @ (w2 * (drift - alpha)), atol=1e-4)
    assert task.error == pytest.approx(np.sqrt(w2 @ (e * e)))


def _tilted() -> np.ndarray:
    q = _panda().q0.copy()
    q[5] += 0.4  # the wrist bent: the tool 23 degrees off the vertical
    q[6] += 0.3
    return q


@pytest.mark.parametrize("held", [True, False], ids=["held", "free"])
def test_the_tool_turns_to_its_target_and_holds_it_while_the_tool_moves(held):
    panda, q0 = _panda(), _tilted()
    target = pin.utils.rpyToMatrix(0.0, 0.0, 0.3) @ DOWN
    x0 = panda.ee_position(q0)
    reference = Line(x0, x0 + np.array([0.1, 0.15, -0.1]), 1.5)
    wall = Wall((0.0, 0.0, 1.0), x0[2] - 0.12, name="table top")
    orientation = Orientation(target) if held else None
    ctl = SingleStepAvoidance(
        panda, obstacles=[wall], kp=100.0, reference=reference, orientation=orientation
    )
    res = simulate(panda, ctl, duration=2.0, q0=q0)
    errors = np.degrees([np.linalg.norm(orientation_error(_rotation(q), target)) for q in res.q])
    assert errors[0] > 20.0
    if held:
        assert errors[1000:].max() < 1.0  # within a degree from 1 s on
        tool = np.array([panda.ee_position(q) for q in res.q[-200:]])
        assert np.abs(tool - reference.sample(2.0)[0]).max() < 1e-3
        assert ctl.failures["qp"] == ctl.ticks
    else:
        assert errors[1000:].max() > 10.0
    assert point_clearances(panda, res.q, [wall], None).min() >= -0.05e-3


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(target=np.ones((3, 3))), "target"),
        (dict(target=np.diag([1.0, 1.0, -1.0])), "target"),
        (dict(target=DOWN, weights=(0, 0, 0)), "weights"),
        (dict(target=DOWN, kp=0.0), "kp"),
        (dict(target=DOWN, scale=-1.0), "scale"),
    ],
)
def test_bad_orientations_name_the_field(kwargs, field):
    with pytest.raises(InvalidParameter) as err:
        Orientation(**kwargs)
    assert err.value.name == field


def test_a_controller_refuses_what_is_not_an_orientation():
    with pytest.raises(InvalidParameter) as err:
        SingleStepAvoidance(_panda(), obstacles=[], kp=100.0, orientation=DOWN)
    assert err.value.name == "orientation"


# ---------------------------------------------------------------- the look-ahead form's knots


def test_the_knot_rows_are_the_orientation_error_linearised_about_the_plan():
    """``with_orientation``'s knot rows: ``J_w,k delta = e_k + J_w,k delta_k`` means the error at
    ``q + delta`` is ``e_k - J_w,k (delta - delta_k)`` to first order, for a small error
    (oracle: ``log3`` at the displaced configurations)."""
    from avoidance.terms.orientation import with_orientation
    from avoidance.terms.tasks import TaskTargets

    panda = robots.load("panda")
    model, data, fid = panda.model, panda.model.createData(), panda.frame_id(panda.ee_frame)
    rng = np.random.default_rng(4)
    q = panda.q0 + rng.normal(scale=0.2, size=7)
    plan = rng.normal(scale=0.005, size=(2, 7))
    R, Jw = np.zeros((3, 3, 3)), np.zeros((3, 3, 7))
    for k, dq in enumerate([np.zeros(7), *plan]):
        pin.computeJointJacobians(model, data, pin.integrate(model, q, dq))
        pin.updateFramePlacements(model, data)
        R[k], Jw[k] = data.oMf[fid].rotation, pin.getFrameJacobian(model, data, fid, pin.LOCAL)[3:]
    target = R[0] @ pin.exp3(rng.normal(scale=0.01, size=3))
    o = Orientation(target, weights=(1.0, 0.5, 1.0), scale=0.2)
    none = TaskTargets(*(np.zeros(s) for s in ((0, 7), 0, 0, (2, 0, 7), (2, 0), (2, 0))), 0.0)
    rows = with_orientation(none, o, R, Jw, np.zeros(3), np.zeros(7), np.zeros(3), plan)
    np.testing.assert_allclose(rows.weights, (o.weights * o.scale) ** 2)
    for k in range(2):
        for _ in range(3):
            step = 1e-3 * rng.normal(size=7)
            pin.framesForwardKinematics(model, data, pin.integrate(model, q, plan[k] + step))
            e = orientation_error(data.oMf[fid].rotation, target)
            predicted = rows.knot_positions[k] - rows.knot_jacobians[k] @ (plan[k] + step)
            moved = np.linalg.norm(Jw[k + 1] @ step)
            assert np.linalg.norm(e - predicted) < 0.03 * moved + 1e-6, (k, e, predicted)


def test_the_look_ahead_form_holds_the_gripper_down_on_panda_wall():
    """``LocalAvoidance(orientation=)``: the knots hold it (29.9 degrees off without)."""
    import dataclasses

    from controllers import run, scenarios

    sc = scenarios.get("panda_wall")
    down = Orientation(np.diag([1.0, -1.0, -1.0]), scale=0.3)
    robot = sc.load_robot()
    data, fid = robot.model.createData(), robot.frame_id(robot.ee_frame)
    worst = {}
    for label, o in (("held", down), ("free", None)):
        result = run(dataclasses.replace(sc, orientation=o), "local")
        errors = []
        for t, q in zip(result.t, result.q, strict=True):
            if sc.loop[0] <= t <= sc.loop[1]:
                pin.framesForwardKinematics(robot.model, data, q)
                errors.append(np.linalg.norm(orientation_error(data.oMf[fid].rotation, down.at(t))))
        worst[label] = np.degrees(max(errors))
        assert result.metrics["max_penetration"] <= 0.05e-3
        assert result.metrics["max_deviation"] < 1e-3 and result.metrics["solver_failures"] == 0
    assert worst["held"] < 1.0 and worst["free"] > 10.0, worst
