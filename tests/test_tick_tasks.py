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
from controllers import ReactiveAvoidance
from controllers.online.tick_tasks import JointTask, PlanAcceleration, ToolTask


def _pair(arm: str):
    robot = robots.load(arm)
    args = dict(obstacles=[Wall((1, 0, 0), -0.05)], points=[Point("tool")], kp=100.0)
    return robot, ReactiveAvoidance(robot, **args), ReactiveAvoidance(robot, **args)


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
