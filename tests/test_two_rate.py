"""LocalAvoidance at two rates: plans made beside the loop, a single-step tick tracking them.

Oracles: the look-ahead QP solved every tick (HorizonAvoidance) for latency 0 and a plan every
tick; the schedule's own arithmetic (which tick a plan is asked on, which it is used from, how
old it is); the inline planner for the worker process (the same plans, bit for bit); the wall's
distance for a plan that runs through it.
"""

from __future__ import annotations

import os
import signal
import time
from multiprocessing.connection import wait

import numpy as np
import pinocchio as pin
import pytest

import robots
from avoidance import Wall
from avoidance.paths import Hold, Line
from controllers import (
    JointPlan,
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    simulate,
)
from controllers.experiments.metrics import point_clearances
from controllers.online.horizon.qp import HorizonAvoidance
from controllers.online.two_rate.planners import LIVENESS_CALLS
from robots.errors import InvalidParameter

WALL = Wall((1.0, 0.0, 0.0), 0.3)
DT = 1e-3


@pytest.fixture(scope="module")
def planar():
    return robots.load("planar_2link")


def _start(planar, x=(0.45, 0.2, 0.0)):
    q = planar.analytic.ik_branch(np.array(x), "plus")
    return q, np.zeros(planar.nv)


def _reference():
    """From the start point straight at and behind the wall (x >= 0.3 m is free) in 1 s."""
    return Line((0.45, 0.2, 0.0), (0.25, 0.3, 0.0), 1.0)


def _controller(planar, **kwargs):
    settings = kwargs.pop("settings", None)
    return LocalAvoidance(
        planar, obstacles=[WALL], kp=95.0, reference=_reference(), settings=settings, **kwargs
    )


def test_latency_zero_and_a_plan_every_tick_is_the_horizon_form(planar):
    """With a plan asked and used on every tick from the measured state, the tick tracks the
    plan's first acceleration exactly: the run is the look-ahead QP's solved every tick."""
    q0, v0 = _start(planar)
    every = LocalSettings(replan_ticks=1, plan_latency=0, planner_polish=True)  # as horizon's
    two_rate = _controller(planar, settings=every)
    horizon = HorizonAvoidance(planar, obstacles=[WALL], kp=95.0, reference=_reference())
    a = simulate(planar, two_rate, duration=0.3, q0=q0, v0=v0)
    b = simulate(planar, horizon, duration=0.3, q0=q0, v0=v0)
    assert np.abs(a.q - b.q).max() < 1e-6
    assert np.all(a.diagnostics["plan_age"] == 0.0)  # every tick its own, fresh plan


@pytest.mark.parametrize(("latency", "every"), [(10, 10), (4, 10), (3, 2)])
def test_a_plan_asked_at_tick_k_is_used_from_tick_k_plus_latency(planar, latency, every):
    q0, v0 = _start(planar)
    s = LocalSettings(replan_ticks=every, plan_latency=latency)
    ctl = _controller(planar, settings=s)
    res = simulate(planar, ctl, duration=0.06, q0=q0, v0=v0)
    age = res.diagnostics["plan_age"]
    plans = res.diagnostics["plans"]
    k = np.arange(len(age))
    assert np.all(np.isinf(age[:latency]))  # none before the first is due
    used = k >= latency
    # the plan in use was asked on the last tick j <= k - latency with j % every == 0
    asked = ((k[used] - latency) // every) * every
    assert np.allclose(age[used], (k[used] - asked) * DT, atol=1e-9)
    assert np.all(plans[used] == (k[used] - latency) // every + 1)
    # its start is the predicted state at its due tick: its time stamp says so
    assert ctl.current_plan.t0 == pytest.approx(ctl.current_plan.requested + latency * DT)


def test_inline_runs_are_bit_reproducible(planar):
    q0, v0 = _start(planar)
    runs = [simulate(planar, _controller(planar), duration=0.2, q0=q0, v0=v0) for _ in range(2)]
    assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].tau, runs[1].tau)


def test_the_worker_process_makes_the_inline_plans_bit_for_bit(planar):
    q0, v0 = _start(planar)
    inline = simulate(planar, _controller(planar), duration=0.2, q0=q0, v0=v0)
    with _controller(planar, planner="worker") as ctl:
        worker = simulate(planar, ctl, duration=0.2, q0=q0, v0=v0)
        pid = ctl.runner.pid
    assert np.array_equal(inline.q, worker.q) and np.array_equal(inline.tau, worker.tau)
    assert worker.diagnostics["plans"][-1] == inline.diagnostics["plans"][-1] > 10
    assert not _alive(pid)  # closed with the controller


def _alive(pid: int) -> bool:
    """Whether the process exists (a reaped one has no /proc entry)."""
    return os.path.exists(f"/proc/{pid}")


def _step(robot, q, v, t, tau):
    """One tick of the exact plant: ABA, then a second-order step of DT."""
    a = pin.aba(robot.model, robot.data, q, v, tau)
    return q + DT * v + 0.5 * DT * DT * a, v + DT * a, t + DT


@pytest.mark.parametrize("mode", ["worker", "realtime"])
def test_a_killed_planner_worker_is_reported_and_restarted(planar, mode):
    q0, v = _start(planar)
    ctl = _controller(planar, planner=mode)
    q, t, statuses, ages = q0.copy(), 0.0, [], []
    try:
        for k in range(400):
            if k == 100:
                os.kill(ctl.runner.pid, signal.SIGKILL)
                # gone, its pipe closed: on a loaded machine the kernel takes up to 100 ms
                # and more to tear a large forked process down after SIGKILL
                assert wait([ctl.runner._process.sentinel], timeout=30.0)
            tau = ctl.torque(q, v, t=t)
            assert np.all(np.isfinite(tau))
            statuses.append(ctl.diagnostics["planner_status"])
            ages.append(ctl.diagnostics["plan_age"])
            if mode == "realtime":
                time.sleep(DT)  # the loop at about 1 kHz: the worker has time to plan
            q, v, t = _step(planar, q, v, t, tau)
        assert ctl.runner.restarts == 1
        died = [k for k, s in enumerate(statuses) if s.startswith("restarted: the planner")]
        assert died and died[0] - 100 <= LIVENESS_CALLS  # noticed within the calls promised
        deadline = time.monotonic() + 30.0  # the new worker, at niceness +10, on a busy machine
        while not np.isfinite(ctl.diagnostics["plan_age"]) and time.monotonic() < deadline:
            tau = ctl.torque(q, v, t=t)
            time.sleep(DT)
            q, v, t = _step(planar, q, v, t, tau)
        assert np.isfinite(ctl.diagnostics["plan_age"])  # plans again after the restart
        assert ctl.diagnostics["fallback"] == "qp"
    finally:
        ctl.close()


class _ThroughTheWall(HorizonAvoidance):
    """A planner whose plans drive the tool at 20 m/s^2 straight into the wall (along -x)."""

    def plan(self, q, v, *args, t=0.0, requested=None, **kwargs):
        J = pin.computeFrameJacobian(
            self.model, self.data, q, self.model.getFrameId("tool"), pin.LOCAL_WORLD_ALIGNED
        )[:2]
        a = np.linalg.solve(J, np.array([-20.0, 0.0]))
        stages = np.tile(a, (self.horizon.N, 1))
        when = t if requested is None else requested
        return JointPlan.from_stages(t, q, v, self.horizon.h, stages, when)


def test_a_plan_through_the_wall_does_not_take_the_arm_through(planar):
    q0, v0 = _start(planar, (0.36, 0.2, 0.0))
    ctl = LocalAvoidance(
        planar,
        obstacles=[WALL],
        kp=95.0,
        reference=Hold((0.36, 0.2, 0.0), 1.0),
        planner_class=_ThroughTheWall,
    )
    res = simulate(planar, ctl, duration=0.4, q0=q0, v0=v0)
    clear = point_clearances(planar, res.q, [WALL], None)
    assert clear.min() >= -0.05e-3
    assert np.isfinite(res.diagnostics["plan_age"][-1])  # it was tracking the plan ...
    assert res.diagnostics["rows_binding"].max() >= 1  # ... and the tick's wall row held it
    assert res.ee[:, 0].min() < 0.301  # the plan did push it all the way to the wall


class _Failing(HorizonAvoidance):
    """A planner that gives its first plan and none after."""

    def plan(self, *args, **kwargs):
        if getattr(self, "_given", False):
            return None
        self._given = True
        return super().plan(*args, **kwargs)


def test_without_a_young_enough_plan_the_tick_tracks_the_reference(planar):
    q0, v0 = _start(planar)
    target = np.array([0.4, 0.3, 0.0])
    s = LocalSettings(max_plan_age=0.03)
    ctl = LocalAvoidance(
        planar,
        obstacles=[WALL],
        kp=95.0,
        reference=Hold(target, 2.0),
        settings=s,
        planner_class=_Failing,
    )
    res = simulate(planar, ctl, duration=1.0, q0=q0, v0=v0)
    age = res.diagnostics["plan_age"]
    k = np.arange(len(age))
    assert np.all(np.isfinite(age[(k >= 10) & (k * DT <= 0.03)]))  # the one plan, while young
    assert np.all(np.isinf(age[k * DT > 0.031]))  # then the reference itself, never a stall
    assert np.linalg.norm(res.ee[-1] - target) < 1e-3
    assert ctl.diagnostics["planner_status"].startswith("no plan")


def test_the_tick_brakes_for_the_plan_and_without_it_as_the_single_step_form(planar):
    q0, v = _start(planar)
    ctl = _controller(planar)
    pc = ctl.tick.fill.pc
    ctl.torque(q0, v, t=0.0)  # no plan yet
    single_step = SingleStepAvoidance(planar, obstacles=[WALL], kp=95.0)
    assert pc["brake_b"][0] == single_step.s.braking_deceleration
    for k in range(1, 11):
        ctl.torque(q0, v, t=k * DT)
    assert np.isfinite(ctl.diagnostics["plan_age"])
    assert pc["brake_b"][0] == ctl.s.tick_braking_deceleration


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(settings=LocalSettings(max_plan_age=0.01)), "max_plan_age"),
        (dict(planner="threads"), "planner"),
        (dict(planner_class=SingleStepAvoidance), "planner_class"),
        (dict(tick_class=HorizonAvoidance), "tick_class"),
        (dict(tick_settings=LocalSettings()), "tick_settings"),
    ],
)
def test_bad_two_rate_arguments(planar, kwargs, field):
    with pytest.raises(InvalidParameter, match=field):
        LocalAvoidance(planar, obstacles=[WALL], kp=95.0, **kwargs)


def test_a_plan_samples_its_own_double_integrator(planar):
    """JointPlan.sample against the closed form of piecewise-constant accelerations."""
    rng = np.random.default_rng(3)
    h = np.array([0.006, 0.006, 0.004])
    a = rng.normal(size=(3, 2))
    q0, v0 = rng.normal(size=2), rng.normal(size=2)
    plan = JointPlan.from_stages(1.0, q0, v0, h, a, 0.99)
    for s in (0.0, 0.003, 0.006, 0.0071, 0.0159, 0.016):
        q, v, _ = plan.sample(planar.model, 1.0 + s)
        qq, vv, left = q0.copy(), v0.copy(), s
        for hk, ak in zip(h, a, strict=True):
            u = min(left, hk)
            qq, vv, left = qq + vv * u + 0.5 * ak * u * u, vv + ak * u, left - u
        assert np.allclose(q, qq, atol=1e-12) and np.allclose(v, vv, atol=1e-12)
    assert plan.covers(1.016) and not plan.covers(1.0161)
    assert np.array_equal(plan.sample(planar.model, 5.0)[0], plan.sample(planar.model, 1.016)[0])


@pytest.mark.parametrize("arm", ["planar_2link", "panda"])
def test_the_compiled_tracking_task_is_the_plan_sampled_on_the_lie_group(arm):
    """The tick's task ``a_p + kv (v_p - v) + kp (q_p - q)`` by the compiled kernel (a vector
    space) equals the one from JointPlan.sample and Pinocchio's difference (the path a Lie
    group takes), inside the stages, at their seams and clamped past the plan's ends; the
    kernel's error is |q_p - q|; the arms integrate by addition, a continuous joint does not."""
    from controllers.online.horizon.plan import sampled_by_addition
    from controllers.online.single_step import kernels

    robot = robots.load(arm)
    model, n = robot.model, robot.nv
    rng = np.random.default_rng(11)
    h = np.array([0.006, 0.006, 0.004, 0.008])
    plan = JointPlan.from_stages(
        2.0, robot.q0 + rng.normal(0, 0.2, n), rng.normal(size=n), h, rng.normal(size=(4, n)), 2.0
    )
    q, v, kp, kv = robot.q0 + rng.normal(0, 0.2, n), rng.normal(size=n), 400.0, 40.0
    out = np.zeros(n)
    assert sampled_by_addition(model)
    assert np.allclose(pin.integrate(model, q, v), q + v, rtol=0.0, atol=1e-14)
    for t in (1.9, 2.0, 2.003, 2.006, 2.0119, 2.012, 2.02, 2.024, 2.5):
        on_group = plan.tracking_task(model, False, q, v, t, kp, kv, None)
        flat = plan.tracking_task(model, True, q, v, t, kp, kv, out)
        q_p, v_p, a_p = plan.sample(model, t)
        e = pin.difference(model, q, q_p)
        assert np.allclose(on_group, a_p + kv * (v_p - v) + kp * e, rtol=0.0, atol=1e-12)
        assert np.allclose(flat, on_group, rtol=0.0, atol=1e-9)
        error = kernels.plan_task(
            plan.stage_starts, plan.a, plan.dq, plan.vel, plan.q0, plan.offset(t), q, v, kp, kv, out
        )
        assert error == pytest.approx(np.linalg.norm(e), abs=1e-12)
    wheel = pin.Model()
    wheel.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    assert not sampled_by_addition(wheel)


def test_controllers_run_with_the_worker_stops_it_and_checks_its_argument():
    from controllers import run

    a, b = run("fig4_12"), run("fig4_12", planner="worker")
    assert np.array_equal(a.q, b.q)  # the same plans used, bit for bit
    # received: the worker's last answer, asked for near the end and not yet due, may be in
    # or not when the run stops (seen 305 against 304 with both cores busy)
    assert abs(b.metrics["plans"] - a.metrics["plans"]) <= 1
    assert b.metrics["ticks_without_plan"] == 10
    assert b.metrics["max_plan_age"] <= 0.019 + 1e-9
    with pytest.raises(InvalidParameter, match="planner"):
        run("fig4_12", planner="threads")


def test_no_tick_compiles_anything_in_a_fresh_process():
    """Every compiled kernel a tick calls is compiled (or loaded) when the controller is made.

    In a fresh interpreter, numba's dispatchers are watched through the ticks of both forms,
    tracking a plan (made inline, and in the worker process) and not, with the disturbance
    observer on: a kernel first compiled in a tick costs it 10-300 ms, hundreds of a 1 kHz
    loop's deadlines (a plan from the worker with other array flags than an inline one would
    need a second compilation).
    """
    import json
    import subprocess
    import sys

    script = """
import json, sys
import numpy as np
import numba.core.dispatcher as dispatcher
import robots
from avoidance import Wall
from avoidance.paths import Line
from controllers import LocalAvoidance, SingleStepAvoidance
r = robots.load("planar_2link")
q = r.analytic.ik_branch(np.array([0.45, 0.2, 0.0]), "plus")
common = dict(obstacles=[Wall((1.0, 0.0, 0.0), 0.3)], kp=95.0,
              reference=Line((0.45, 0.2, 0.0), (0.25, 0.3, 0.0), 1.0))
local = LocalAvoidance(r, **common)
worker = LocalAvoidance(r, **common, planner="worker")
single_step = SingleStepAvoidance(r, **common)
seen = []
compile_for_args = dispatcher._DispatcherBase._compile_for_args
def watched(self, *args, **kwargs):
    seen.append(self.py_func.__name__)
    return compile_for_args(self, *args, **kwargs)
dispatcher._DispatcherBase._compile_for_args = watched
for ctl in (local, worker, single_step):
    for k in range(40):
        ctl.torque(q, np.zeros(2), t=k * 1e-3)
ages = [local.diagnostics["plan_age"], worker.diagnostics["plan_age"]]
worker.close()
json.dump({"compiled": seen, "plan_age": max(ages)}, sys.stdout)
"""
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=300
    )
    out = json.loads(done.stdout)
    assert out["plan_age"] < 0.05  # the last ticks tracked a plan
    assert out["compiled"] == []
