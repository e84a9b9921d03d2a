"""The verified stop: its bounds against Pinocchio, its stops against the plant that runs them.

Oracles: Pinocchio's forward kinematics differentiated numerically (the levers and the curve's
sag), Pinocchio's RNEA along the continuous stop (the torque limits), a densely sampled stop
(the clearance bound is a lower bound), and the exact plant of ``controllers.simulate`` running
the backup's own command law (a verified stop is what the arm does).
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

import robots
from avoidance import Box, Point, PointSet, Sphere, Wall
from avoidance.paths import Hold
from avoidance.points import point_clearances
from avoidance.stops import JointPath, StopVerifier
from avoidance.stops.brake import plain_brake_torque, roll_out_brake
from avoidance.stops.levers import curvature_bound, lever_bounds
from avoidance.stops.scaling import profile_at, time_at
from controllers import Mismatch, SingleStepAvoidance, SingleStepSettings, simulate
from controllers.plants import make_plant, scaled_model

POINTS = {
    "planar_2link": [Point("tool"), Point("link2")],
    "crs_3dof": [Point("tool"), Point("elbow")],
    "panda": [Point("panda_hand_tcp"), Point("panda_link4"), Point("panda_link6")],
}
ARMS = sorted(POINTS)


@functools.cache
def _robot(name: str) -> robots.Robot:
    return robots.load(name)


def _gate(name: str, obstacles) -> SingleStepAvoidance:
    robot = _robot(name)
    ctl = SingleStepAvoidance(
        robot, obstacles=obstacles, points=POINTS[name], kp=100.0, reference=Hold((0, 0, 0), 1)
    )
    return ctl


def _random_stop(name: str, rng: np.random.Generator):
    """A state and a command's acceleration: the start of a stop along the command's path."""
    robot = _robot(name)
    q = robot.random_configuration(rng)
    v = rng.uniform(-1, 1, robot.nv) * 0.8 * robot.velocity_limit * rng.uniform(0.1, 1.0)
    a = rng.normal(size=robot.nv) * 30.0 * rng.uniform(0.0, 1.0)
    return q, v, a


def _dense(path: JointPath, check, model, n: int = 400):
    """The stop's configurations, velocities and accelerations at ``n`` times along it."""
    out = []
    for e in np.linspace(0.0, check.duration, n):
        s, sd, sdd = profile_at(check.beta, e)
        q, qd, qdd = path.state(model, s)
        out.append((e, q, qd * sd, qd * sdd + qdd * sd * sd))
    return out


@pytest.mark.parametrize("name", ["planar_2link", "crs_3dof", "panda", "ur5"])
def test_levers_bound_the_points_motion_and_its_curvature(name):
    robot = _robot(name)
    model, data, fid = robot.model, robot.model.createData(), robot.ee_frame_id
    R = lever_bounds(model, [fid])[0]
    rng = np.random.default_rng(1)

    def p(q):
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, fid).translation.copy()

    worst_rate, worst_sag = 0.0, 0.0
    for _ in range(200):
        q = robot.random_configuration(rng)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        worst_rate = max(
            worst_rate, float((np.linalg.norm(J, axis=0) / np.maximum(R, 1e-12)).max())
        )
        dq, ddq, h = rng.normal(size=robot.nv), rng.normal(size=robot.nv), 1e-4
        at = [p(pin.integrate(model, q, dq * s + 0.5 * ddq * s * s)) for s in (-h, 0.0, h)]
        second = (at[0] - 2.0 * at[1] + at[2]) / h**2
        bound = curvature_bound(R, np.abs(dq), np.abs(ddq))
        worst_sag = max(worst_sag, float(np.linalg.norm(second) / bound))
    assert worst_rate <= 1.0 + 1e-9
    assert worst_sag <= 1.0 + 1e-6
    assert worst_sag > 0.3  # the bound is not loose by orders of magnitude


def test_moved_and_rescaled_paths_are_the_plan_moved_and_retimed(planar):
    model, rng = planar.model, np.random.default_rng(2)
    N, h = 16, 0.006
    starts = np.arange(N) * h
    a = rng.normal(size=(N, 2)) * 20.0
    v0, q0 = rng.normal(size=2), rng.normal(size=2)
    dq, vel = np.zeros((N, 2)), np.zeros((N, 2))
    vel[0] = v0
    for k in range(1, N):
        dq[k] = dq[k - 1] + h * vel[k - 1] + 0.5 * h * h * a[k - 1]
        vel[k] = vel[k - 1] + h * a[k - 1]
    plan = JointPath.from_stages(q0, starts, dq, vel, a, N * h)
    at, offset, dv, blend = 0.0137, np.array([0.01, -0.02]), np.array([0.3, -0.1]), 0.02
    q_at, v_at, _ = plan.state(model, at)
    moved = plan.moved_onto(model, at, q_at + offset, v_at + dv, blend)
    for x in (0.0, 0.005, 0.019, 0.021, 0.05, 0.09, 0.15):  # past the plan's end too
        qm, vm, am = moved.state(model, x)
        qp, vp, ap = plan.state(model, at + x) if at + x <= N * h else (None, None, None)
        if qp is None:  # the plan's end velocity held
            q_end, v_end, _ = plan.state(model, N * h)
            qp, vp, ap = q_end + v_end * (at + x - N * h), v_end, 0 * v_end
        inside = x < blend
        corr = dv * x - 0.5 * dv * x * x / blend if inside else 0.5 * dv * blend
        np.testing.assert_allclose(qm, qp + offset + corr, atol=1e-12)
        np.testing.assert_allclose(vm, vp + (dv - dv * x / blend if inside else 0.0), atol=1e-12)
        np.testing.assert_allclose(am, ap - (dv / blend if inside else 0.0), atol=1e-12)
    rate = 0.4  # the rest of the path from 0.02, at 0.4 of its speed: the same configurations
    slow = plan.rescaled(0.02, rate)
    for x in (0.0, 0.01, 0.03, 0.1):
        q_s, v_s, a_s = slow.state(model, x)
        q_p, v_p, a_p = plan.state(model, 0.02 + rate * x)
        np.testing.assert_allclose(q_s, q_p, atol=1e-12)
        np.testing.assert_allclose(v_s, rate * v_p, atol=1e-12)
        np.testing.assert_allclose(a_s, rate * rate * a_p, atol=1e-12)


def test_the_stop_profile_comes_to_rest_at_its_length():
    beta = 37.0
    for e in np.linspace(0.0, 1.0 / beta, 50):
        s, sd, _ = profile_at(beta, e)
        assert sd * sd == pytest.approx(1.0 - 2.0 * beta * s, abs=1e-12)  # w = 1 - 2 beta s
        assert time_at(beta, s) == pytest.approx(e, abs=1e-9)
    assert profile_at(beta, 2.0 / beta) == (0.5 / beta, 0.0, 0.0)


@pytest.mark.parametrize("name", ARMS)
def test_a_verified_stop_is_within_its_torque_limits_all_along(name):
    """RNEA along the continuous stop (not only at the verifier's samples): within the limits,
    the reserve left over (share 0.8) covering what lies between the samples."""
    robot, rng = _robot(name), np.random.default_rng(3)
    ver = _gate(name, [Wall((0, 0, 1), -10.0)]).gatekeeper.verifier
    data, checked, worst = robot.model.createData(), 0, 0.0
    for _ in range(40):
        q, v, a = _random_stop(name, rng)
        path = JointPath.quadratic(q, v, a)
        check = ver.along(path, 0.0, -np.inf, kind="command")
        if check.why:
            continue
        checked += 1
        for _, qs, vs, acc in _dense(path, check, robot.model, 200):
            tau = pin.rnea(robot.model, data, qs, vs, acc)
            worst = max(worst, float(np.max(np.abs(tau) / robot.effort_limit)))
    assert checked >= 20
    assert worst <= 1.0, worst


@pytest.mark.parametrize("obstacle", ["wall", "sphere", "box face"])
@pytest.mark.parametrize("name", ARMS)
def test_the_verified_clearance_is_a_lower_bound_along_the_stop(name, obstacle):
    robot, rng = _robot(name), np.random.default_rng(4)
    points = POINTS[name]
    pts = PointSet(robot, points)
    checked, tight = 0, np.inf
    for _ in range(30):
        q, v, a = _random_stop(name, rng)
        path = JointPath.quadratic(q, v, a)
        free = _gate(name, [Wall((0, 0, 1), -10.0)]).gatekeeper.verifier
        probe = free.along(path, 0.0, -np.inf, kind="command")
        if probe.why:
            continue
        dense = _dense(path, probe, robot.model, 300)
        places = np.array([pts.positions_at(x[1]) for x in dense])  # (K, m, 3)
        if obstacle == "wall":  # a wall the stop passes 0-5 mm from
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            ob = Wall(n, float((places @ n).min()) - rng.uniform(0.0, 0.005))
        elif obstacle == "box face":  # a table-like box whose face the stop passes 0-5 mm from
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            face = float((places @ n).min()) - rng.uniform(0.0, 0.005)
            x = np.cross(rng.normal(size=3), n)
            x /= np.linalg.norm(x)
            axes = np.column_stack([x, np.cross(n, x), n])  # the body z axis along the normal
            below = places[0, 0] - n * (places[0, 0] @ n - face) - n * 0.05
            ob = Box(below, (2.0, 2.0, 0.05), axes)
        else:  # a ball beside the stop's middle
            mid = places[len(places) // 2, 0]
            ob = Sphere(mid + rng.normal(size=3) * 0.05, 0.03)
        ver = _gate(name, [ob]).gatekeeper.verifier
        check = ver.along(path, 0.0, -np.inf, kind="command")
        truth = point_clearances(robot, np.array([x[1] for x in dense]), [ob], points).min()
        assert check.clearance <= truth + 1e-9, (check.clearance, truth)
        checked += 1
        tight = min(tight, truth - check.clearance)
    assert checked >= 15
    # and not loose: the tightest case within a millimetre for a wall (its distance is affine:
    # the chord's sag alone) and a box's face (its supporting plane), 5 mm for a ball (convex:
    # the planes at a chord's ends are looser on a curved face)
    assert tight < (5e-3 if obstacle == "sphere" else 1e-3), tight


@pytest.mark.parametrize("name", ARMS)
def test_the_backup_law_carries_out_the_stop_it_verified(name):
    """A stop verified 1 mm off a wall, run by the gate's own backup command on the exact plant
    (the torque held over each 1 ms period, RK4): the arm keeps the verified clearance to
    0.011 mm and no torque is clipped."""
    robot, rng = _robot(name), np.random.default_rng(5)
    points, pts = POINTS[name], PointSet(robot, POINTS[name])
    m, d = robot.model, robot.model.createData()
    ran, worst = 0, 0.0
    for _ in range(40):
        q, v, a = _random_stop(name, rng)
        path = JointPath.quadratic(q, v, a)
        probe = _gate(name, [Wall((0, 0, 1), -10.0)]).gatekeeper.verifier.along(
            path, 0.0, -np.inf, kind="command"
        )
        if probe.why:
            continue
        n = rng.normal(size=3)
        n[2] = 0.0 if name == "planar_2link" else n[2]
        n /= np.linalg.norm(n)
        dense = np.array([pts.positions_at(x[1]) for x in _dense(path, probe, m, 400)])
        wall = Wall(n, float((dense @ n).min()) - 1e-3)
        gate = _gate(name, [wall]).gatekeeper
        check = gate.verifier.along(path, 0.0, 0.0, kind="command")
        if not check.ok:
            continue
        gate.backup = check
        plant = make_plant(None, robot)
        plant.reset(q, v)
        lowest = np.inf
        for k in range(int(check.duration / 1e-3) + 40):
            qk, vk = plant.state()
            M = pin.crba(m, d, qk)
            M, h = np.triu(M) + np.triu(M, 1).T, pin.nonLinearEffects(m, d, qk, vk)
            tau, _ = gate.law.command(check, qk, vk, k * 1e-3, M, h)
            assert np.all(np.abs(tau) < robot.effort_limit * (1 - 1e-9)), (k, tau)
            plant.step(tau, 1e-3)
            lowest = min(
                lowest, point_clearances(robot, plant.state()[0][None], [wall], points).min()
            )
        ran += 1
        worst = max(worst, check.clearance - lowest)
    assert ran >= 15
    assert worst <= 0.011e-3, worst


def test_the_plain_brake_rolled_out_is_the_brake_the_simulation_runs(planar):
    """The first backup where no path's stop holds: the gate's rollout of the plain brake gives
    the clearance of the same brake run by ``simulate`` on the exact plant."""
    q0, v0 = np.array([2.004, 0.961]), np.array([3.70, 5.54])
    n = np.array([-0.531, 0.848, 0.0]) / np.linalg.norm([-0.531, 0.848])
    points, lim = POINTS["planar_2link"], planar.effort_limit
    m, d = planar.model, planar.model.createData()

    def brake(t, q, v):
        M = pin.crba(m, d, q)
        return plain_brake_torque(
            np.triu(M) + np.triu(M, 1).T, pin.nonLinearEffects(m, d, q, v), v, 60.0, lim
        )

    run = simulate(planar, brake, duration=0.4, q0=q0, v0=v0)
    wall = Wall(n, 0.1)
    truth = point_clearances(planar, run.q, [wall], points).min()
    ver = _gate("planar_2link", [wall]).gatekeeper.verifier
    check = roll_out_brake(ver, q0, v0, 0.0, 0.0, gain=60.0, dt=1e-3)
    assert check.kind == "brake" and check.why in ("", "clearance")
    assert check.clearance <= truth + 1e-9
    assert check.clearance >= truth - 2e-5  # the same rollout, its chord bound aside
    assert 0.15 < check.duration < 0.3  # it comes to rest (the issue: 0.21 s)


def test_told_of_a_heavier_plant_the_brake_is_rolled_out_on_it_too(planar):
    """``stop_model_error = 0.2``: the rollout is the worse of the brake on the model and the
    same law (its gravity error caught) run by ``simulate`` on a plant 20 % heavier, which
    stops farther; no approach is lengthened."""
    q0, v0 = np.array([2.004, 0.961]), np.array([3.70, 5.54])
    points, lim = POINTS["planar_2link"], planar.effort_limit
    m, d = planar.model, planar.model.createData()
    heavy = scaled_model(planar, 1.2, 0.0)
    hd = heavy.createData()

    def brake(t, q, v):
        M = pin.crba(m, d, q)
        h = pin.nonLinearEffects(m, d, q, v)
        h = h + pin.computeGeneralizedGravity(heavy, hd, q) - pin.computeGeneralizedGravity(m, d, q)
        return plain_brake_torque(np.triu(M) + np.triu(M, 1).T, h, v, 60.0, lim)

    run = simulate(planar, brake, duration=0.4, q0=q0, v0=v0, plant=Mismatch(mass_scale=1.2))
    x = point_clearances(planar, run.q, [Wall((1, 0, 0), 0.0)], points)
    assert 10 < np.argmin(x.min(axis=(1, 2))) < 300  # the tool comes closest on the way
    wall = Wall((1, 0, 0), x.min() - 0.005)  # where the heavier arm comes 5 mm from it
    on_heavy = point_clearances(planar, run.q, [wall], points).min()
    on_model = roll_out_brake(
        _gate("planar_2link", [wall]).gatekeeper.verifier, q0, v0, 0.0, 0.0, gain=60.0, dt=1e-3
    ).clearance
    told = dict(settings=SingleStepSettings(stop_model_error=0.2), reference=Hold((0, 0, 0), 1))
    ctl = SingleStepAvoidance(planar, obstacles=[wall], points=points, kp=100.0, **told)
    check = roll_out_brake(ctl.gatekeeper.verifier, q0, v0, 0.0, 0.0, gain=60.0, dt=1e-3)
    assert on_heavy < on_model - 1e-3  # the heavier arm goes farther: the test can tell
    assert check.clearance <= on_heavy + 1e-9
    assert check.clearance >= on_heavy - 2e-5


def test_a_stop_at_rest_needs_torque_for_gravity(planar):
    """An arm too weak for gravity (2 N m) has no stop: held at rest it sags."""
    ver = StopVerifier(
        planar.model,
        [planar.ee_frame_id],
        np.zeros(1),
        [Wall((1, 0, 0), -5.0)],
        torque_limit=np.full(2, 2.0),
        q_min=planar.lower_position_limit,
        q_max=planar.upper_position_limit,
        v_max=planar.velocity_limit,
    )
    held = ver.at_rest(np.array([0.0, 0.3]), 0.0, 0.0)
    assert not held.ok and held.why == "torque limits"
    strong = StopVerifier(
        planar.model,
        [planar.ee_frame_id],
        np.zeros(1),
        [Wall((1, 0, 0), -5.0)],
        torque_limit=planar.effort_limit,
        q_min=planar.lower_position_limit,
        q_max=planar.upper_position_limit,
        v_max=planar.velocity_limit,
    )
    assert strong.at_rest(np.array([0.0, 0.3]), 0.0, 0.0).ok


def test_a_plan_carries_the_stops_the_tick_would_check(planar):
    """The planner checks its plan's stops from every tick that may track it; the tick's gate
    takes them less its state's offset from the plan (a lever bound), where that fits."""
    from avoidance import Circle, thesis_reference
    from controllers import LocalAvoidance
    from controllers.online.horizon.plan import plan_path
    from controllers.online.single_step.tracked_plan import TrackedPlan, offset_stop

    wall = Wall((1, 0, 0), 0.3)
    ctl = LocalAvoidance(
        planar,
        obstacles=[wall],
        kp=95.0,
        reference=thesis_reference(Circle((0.5, 0, 0), 0.25, 8.0), hold=0.05),
    )
    q = planar.analytic.ik_branch(np.array([0.75, 0.0, 0.0]), "plus")
    for k in range(25):
        ctl.torque(q, np.zeros(2), t=k * 1e-3)
    plan, gate = ctl.current_plan, ctl.tick.gatekeeper
    assert plan is not None and plan.stops is not None and len(plan.stops.beta) == 12
    path, reach = plan_path(plan), 0.0
    for j in range(10):  # each from the last one's length, as the planner guesses
        at = (j + 1) * 1e-3
        direct = gate.verifier.along(
            path.from_origin(at), plan.t0 + at, -np.inf, kind="plan", reach=reach
        )
        reach = direct.length
        assert plan.stops.beta[j] == pytest.approx(direct.beta, rel=1e-12)
        assert plan.stops.clearance[j] == pytest.approx(direct.clearance, abs=1e-12)
    t = plan.t0 + 4e-3
    tracked = TrackedPlan(path.from_origin(t + 1e-3 - plan.t0), plan.stops, plan.t0)
    q_p, v_p, _ = tracked.path.state(planar.model, 0.0)
    M = pin.crba(planar.model, planar.model.createData(), q_p)
    gate._fit(-np.inf, M, None)
    on = offset_stop(tracked, t, q_p, v_p, gate)
    assert on is not None and on.clearance == pytest.approx(plan.stops.clearance[4], abs=1e-15)
    dq = np.array([1e-4, -2e-4])
    off = offset_stop(tracked, t, q_p + dq, v_p, gate)
    expected = plan.stops.clearance[4] - (gate.verifier.levers @ np.abs(dq)).max()
    assert off.clearance == pytest.approx(expected, abs=1e-15)
    assert offset_stop(tracked, t, q_p, v_p + 50.0, gate) is None  # too far off: not taken
