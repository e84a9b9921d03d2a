"""The single-step tick's typed tasks: each is the call it stands for, to the bit.

Oracle: the public ``torque()`` with the same reference (a tool reference; a joint reference;
a joint reference at the state itself, whose PD terms are exactly 0, for a plan's
acceleration), on two fresh controllers fed the same states.
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
from avoidance import Point, Wall
from controllers import SingleStepAvoidance
from controllers.online.tick_tasks import JointTask, PlanAcceleration, ToolTask


def _pair(arm: str):
    robot = robots.load(arm)
    args = dict(obstacles=[Wall((1, 0, 0), -0.05)], points=[Point("tool")], kp=100.0)
    return robot, SingleStepAvoidance(robot, **args), SingleStepAvoidance(robot, **args)


@pytest.mark.parametrize("arm", ["planar_2link", "crs_3dof"])
def test_each_typed_task_is_the_call_it_stands_for(arm):
    robot, public, typed = _pair(arm)
    rng = np.random.default_rng(7)
    for k in range(30):
        q = robot.random_configuration(rng)
        v = rng.normal(scale=0.5, size=robot.nv)
        a, x = rng.normal(size=robot.nv), rng.normal(scale=0.3, size=3)
        t = k * 1e-3
        cases = [
            (dict(x_ref=x, xd_ref=0 * x, xdd_ref=0 * x), ToolTask(x, 0 * x, 0 * x)),
            (dict(q_ref=q + 0.1, v_ref=v, a_ref=a), JointTask(q + 0.1, v, a)),
            (dict(q_ref=q, v_ref=v, a_ref=a), PlanAcceleration(a)),
        ]
        for call, task in cases:
            expected = public.torque(q, v, t=t, **call)
            got = typed.track(task, q, v, t)
            np.testing.assert_array_equal(got, expected)
            assert typed.diagnostics["task_error"] == public.diagnostics["task_error"]
    assert public.ticks == typed.ticks == 90


def test_a_calls_inputs_become_one_typed_task():
    """``inputs()`` turns a call's keyword references into one task value: a joint reference
    wins, then a tool reference, then the controller's path (sampled now, or left to the form)."""
    from avoidance.paths import Hold
    from controllers.online.tick_tasks import PathTask, TickInputs

    robot = robots.load("planar_2link")
    ctl = SingleStepAvoidance(robot, obstacles=[], kp=100.0, reference=Hold((0.5, 0.3, 0.0), 1.0))
    q, v, x = np.array([0.3, 0.6]), np.zeros(2), np.array([0.4, 0.2, 0.0])

    def inputs(sample=True, **refs):
        refs = {k: refs.get(k) for k in ("x_ref", "xd_ref", "xdd_ref", "q_ref", "v_ref", "a_ref")}
        args = (refs["x_ref"], refs["xd_ref"], refs["xdd_ref"], 0.0)
        joint = (refs["q_ref"], refs["v_ref"], refs["a_ref"])
        return ctl.inputs(q, v, *args, *joint, check=True, sample=sample)

    joint = inputs(q_ref=q + 0.1, x_ref=x)
    assert isinstance(joint, TickInputs) and isinstance(joint.task, JointTask)
    np.testing.assert_array_equal(joint.task.v, np.zeros(2))  # a missing rate is 0
    tool = inputs(x_ref=x)
    assert isinstance(tool.task, ToolTask) and np.array_equal(tool.task.xdd, np.zeros(3))
    sampled = inputs()
    assert isinstance(sampled.task, ToolTask)
    np.testing.assert_allclose(sampled.task.x, [0.5, 0.3, 0.0])
    assert inputs(sample=False).task == PathTask()


@pytest.mark.parametrize("kind", ["path", "tool", "joint"])
def test_a_plan_request_crosses_to_the_worker_with_its_task(kind):
    """The worker's codec gives back the request it was given, its task's type and values."""
    from controllers import LocalAvoidance
    from controllers.online.horizon.plan import PlanRequest
    from controllers.online.tick_tasks import PathTask
    from controllers.online.two_rate.planners import Codec

    robot = robots.load("crs_3dof")
    ctl = LocalAvoidance(robot, obstacles=[Wall((1, 0, 0), 0.4)], kp=100.0)
    codec = Codec(ctl.planner)
    rng = np.random.default_rng(3)
    task = {
        "path": PathTask(),
        "tool": ToolTask(*rng.normal(size=(3, 3))),
        "joint": JointTask(*rng.normal(size=(3, robot.nv))),
    }[kind]
    sent = PlanRequest(7, 0.25, 0.01, rng.normal(size=3), rng.normal(size=3), task, 5)
    got = codec.read_request(codec.request(sent))
    assert type(got.task) is type(task) and (got.seq, got.base) == (7, 5)
    for mine, theirs in zip(got.task, task, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(got.q, sent.q)


def test_a_path_task_is_sampled_now_and_the_others_pass_through():
    from avoidance.paths import Line
    from controllers.online.tick_tasks import PathTask, sampled

    line = Line((0.4, 0.0, 0.0), (0.6, 0.2, 0.0), 0.5)
    now = sampled(PathTask(), line, 0.2)
    assert isinstance(now, ToolTask)
    for mine, theirs in zip(now, line.sample(0.2), strict=True):
        np.testing.assert_array_equal(mine, theirs)
    joint = JointTask(np.zeros(2), np.ones(2), np.zeros(2))
    assert sampled(joint, line, 0.2) is joint
