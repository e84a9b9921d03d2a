"""The single-step QP: every term against an independent oracle, its rows, fallbacks."""

from __future__ import annotations

import fakes
import numpy as np
import pinocchio as pin
import pytest

from avoidance import Point, Sphere, Wall
from avoidance.paths import Hold
from controllers import (
    FALLBACKS,
    SINGLE_STEP_FALLBACKS,
    SingleStepAvoidance,
    SingleStepSettings,
    SolverFailure,
    run,
    simulate,
)
from controllers.experiments.metrics import point_clearances
from robots.errors import InvalidParameter

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _tool_acceleration(robot, q, v, a):
    """The tool's classical acceleration (m/s^2) from Pinocchio's kinematics (the oracle)."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v, a)
    return pin.getFrameClassicalAcceleration(model, data, robot.ee_frame_id, LWA).linear


def test_in_free_space_the_tool_follows_the_pd_law_exactly(planar):
    """No row on: J a + Jdot v is the Cartesian PD command on the task axes (to 1e-6)."""
    far = Wall((1, 0, 0), -5.0)
    exact = SingleStepSettings(  # the observer's estimate (round-off here) off: the law exactly
        nullspace_weight=1e-10, regularization=1e-12, disturbance_bandwidth=0.0
    )
    ctl = SingleStepAvoidance(
        planar,
        obstacles=[far],
        kp=95.0,
        kv=19.5,
        task_axes=(0, 1),
        torque_limit=1e6,
        settings=exact,
    )
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.5, 2.5)])
        v = rng.uniform(-1, 1, 2)
        x_ref, xd_ref, xdd_ref = rng.uniform(-0.2, 0.2, (3, 3))
        x_ref = x_ref + np.array([1.0, 0.5, 0.0])
        tau = ctl.torque(q, v, x_ref, xd_ref, xdd_ref)
        a = ctl.acceleration
        x = planar.ee_position(q)
        xd = planar.ee_jacobian(q) @ v
        command = xdd_ref + 19.5 * (xd_ref - xd) + 95.0 * (x_ref - x)
        acc = _tool_acceleration(planar, q, v, a)
        np.testing.assert_allclose(acc[:2], command[:2], rtol=1e-5, atol=1e-5)
        # and the torque is the inverse dynamics of that acceleration
        np.testing.assert_allclose(
            tau, pin.rnea(planar.model, planar.model.createData(), q, v, a), atol=1e-9
        )
        assert ctl.diagnostics["rows_on"] == 0


def test_an_active_wall_row_holds_the_barrier(planar):
    """Near the wall and closing: d_dd >= -(a0 + a1) d_dot - a0 a1 d, checked by Pinocchio."""
    wall = Wall((1, 0, 0), 0.8)  # 0.1 m from the tool
    s = SingleStepSettings()
    ctl = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0, torque_limit=1e6)
    q = np.array([-1.0, 2.2])
    J = planar.ee_jacobian(q)
    v = np.linalg.lstsq(J[:2], [-1.0, 0.0], rcond=None)[0]  # the tool towards the wall at 1 m/s
    x = planar.ee_position(q)
    target = x + np.array([-0.5, 0.0, 0.0])  # behind the wall
    ctl.torque(q, v, target)
    assert ctl.diagnostics["rows_on"] == 1
    a = ctl.acceleration
    d = wall.distance(x)
    d_dot = wall.normal @ (J @ v)
    d_ddot = wall.normal @ _tool_acceleration(planar, q, v, a)
    a0, a1 = s.barrier_gains
    assert d_ddot >= -(a0 + a1) * d_dot - a0 * a1 * d - 1e-3
    # the braking row: it still can stop at the deceleration b
    b, k = s.braking_deceleration, s.braking_gain
    root = np.sqrt(2 * b * d)
    assert d_ddot >= -(b * d_dot) / root - k * (d_dot + root) - 1e-3
    assert ctl.diagnostics["pair_state"][0] == 2  # binding: the task pulls through the wall


def test_torque_limits_hold(planar):
    ctl = SingleStepAvoidance(planar, obstacles=[], kp=400.0, torque_limit=[20.0, 5.0])
    tau = ctl.torque([0.3, 1.2], [0.0, 0.0], [1.2, 0.8, 0.0])
    assert np.all(np.abs(tau) <= [20.0 + 1e-9, 5.0 + 1e-9])
    assert ctl.diagnostics["fallback"] == "qp"


def test_the_static_wall_path_equals_the_general_one(planar):
    """Static walls take a matrix shortcut; a 'moving' wall at a constant offset does not."""
    static = Wall((0.6, 0.8, 0), 0.35)
    general = Wall((0.6, 0.8, 0), lambda t: 0.35)
    pts = [Point("tool"), Point("link2", offset=(0.3, 0, 0), radius=0.02)]
    a = SingleStepAvoidance(planar, obstacles=[static], points=pts, kp=95.0)
    b = SingleStepAvoidance(planar, obstacles=[general], points=pts, kp=95.0)
    assert a.fill.walls is not None and b.fill.walls is None
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, v = np.array([rng.uniform(-1, 1), rng.uniform(0.5, 2.5)]), rng.uniform(-1, 1, 2)
        x = planar.ee_position(q) + rng.uniform(-0.3, 0.3, 3)
        np.testing.assert_allclose(a.torque(q, v, x), b.torque(q, v, x), atol=1e-6)
        np.testing.assert_array_equal(a.diagnostics["pair_state"], b.diagnostics["pair_state"])


@pytest.mark.parametrize(
    "obstacle",
    [
        Wall((0.6, 0.8, 0), lambda t: 0.2 + 0.1 * t),
        Sphere((0.8, 0.3, 0.0), 0.1),
        Sphere(lambda t: (0.8, 0.3 + 0.2 * t, 0.0), 0.1),
    ],
)
def test_batched_distance_terms_equal_the_single_ones(obstacle):
    rng = np.random.default_rng(1)
    P, Pd, Pdd = rng.normal(size=(3, 6, 3))
    radii = rng.uniform(0, 0.05, 6)
    d, g, dd, ddd = obstacle.distance_terms_many(P, Pd, Pdd, 0.4, radii)
    for i in range(6):
        one = obstacle.distance_terms(P[i], Pd[i], Pdd[i], 0.4, radii[i])
        np.testing.assert_allclose([d[i], dd[i], ddd[i]], [one[0], one[2], one[3]], atol=1e-12)
        np.testing.assert_allclose(g[i], one[1], atol=1e-12)


def test_points_with_offsets_are_frames_of_a_private_model(planar):
    """A point with an offset gets its own frame: its position and Jacobian match PointSet's."""
    from avoidance import PointSet

    pts = [Point("link2", offset=(0.5, 0.0, 0.0), radius=0.03)]
    ctl = SingleStepAvoidance(planar, obstacles=[Wall((0, 1, 0), -3.0)], points=pts, kp=50.0)
    q, v = np.array([0.4, 0.9]), np.array([0.3, -0.2])
    ctl.torque(q, v, [1.0, 1.0, 0.0])
    ref = PointSet(planar, pts)
    P, J = ref.compute(q)
    np.testing.assert_allclose(ctl.frames.P[1], P[0], atol=1e-12)
    np.testing.assert_allclose(ctl.frames.Jp[1], J[0], atol=1e-12)
    assert planar.model.nframes == ctl.model.nframes - 1  # the robot's model is untouched


_ARM_POINTS = {
    "planar_2link": [Point("tool"), Point("link2", offset=(0.3, 0.0, 0.0)), Point("link1")],
    "crs_3dof": [Point("tool"), Point("elbow", offset=(0.05, -0.02, 0.1))],
    "ur5": [
        Point("tool0"),
        Point("forearm_link", offset=(0.1, 0.0, 0.05)),
        Point("upper_arm_link"),
    ],
    "panda": [
        Point("panda_hand_tcp"),
        Point("panda_link4", offset=(0.0, 0.05, 0.0)),
        Point("panda_link6"),
    ],
}


@pytest.mark.parametrize("name", sorted(_ARM_POINTS))
def test_every_points_terms_equal_pinocchio_and_finite_differences(name):
    """The compiled point terms against independent oracles, at random states: positions and
    Jacobians against PointSet (Pinocchio's frame Jacobians), velocities against J v, and the
    classical acceleration at zero joint acceleration against a central difference of the
    point velocity J(q + h v) v along the motion (for the tool, also Pinocchio's own)."""
    import robots
    from avoidance import PointSet

    robot = robots.load(name)
    pts = _ARM_POINTS[name]
    ctl = SingleStepAvoidance(robot, obstacles=[Wall((1, 0, 0), -5.0)], points=pts, kp=50.0)
    ref = PointSet(robot, pts)
    rows = ctl.frames.point_frames
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = robot.random_configuration(rng)
        v = rng.uniform(-1.5, 1.5, robot.nv)
        ctl.torque(q, v, robot.ee_position(q))
        P, J = (x.copy() for x in ref.compute(q))  # PointSet reuses its buffers
        np.testing.assert_allclose(ctl.frames.P[rows], P, atol=1e-12)
        np.testing.assert_allclose(ctl.frames.Jp[rows], J, atol=1e-12)
        np.testing.assert_allclose(ctl.frames.Pd[rows], J @ v, atol=1e-12)
        h = 1e-5
        Jf = ref.compute(pin.integrate(robot.model, q, h * v))[1].copy()  # its buffer
        Jb = ref.compute(pin.integrate(robot.model, q, -h * v))[1].copy()
        np.testing.assert_allclose(ctl.frames.B[rows], (Jf - Jb) @ v / (2 * h), atol=1e-6)
        tool = _tool_acceleration(robot, q, v, np.zeros(robot.nv))
        np.testing.assert_allclose(ctl.frames.B[0], tool, atol=1e-12)


def test_the_pair_rows_bounds_are_the_documented_barriers(planar):
    """Each pair row's bound, recomputed from its definition with numpy from Pinocchio's
    kinematics (the oracle): on when near or closing within the braking time, then
    g J a >= max(barrier, next tick, braking) - g Jdot v; off rows at OSQP's -infinity."""
    from avoidance import PointSet

    walls = [Wall((1, 0, 0), 0.3), Wall((0.6, -0.8, 0), -0.4), Wall((0, 1, 0), -0.9)]
    pts = [Point("tool", radius=0.01), Point("link2", offset=(0.4, 0, 0))]
    s = SingleStepSettings()
    ctl = SingleStepAvoidance(planar, obstacles=walls, points=pts, kp=95.0, settings=s)
    ref = PointSet(planar, pts)
    normals = np.array([w.normal for w in walls])
    offsets = np.array([w.offset for w in walls])
    a0, a1 = s.barrier_gains
    b, k, dt = s.braking_deceleration, s.braking_gain, ctl.dt
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(40):
        q, v = np.array([rng.uniform(-1.5, 0.5), rng.uniform(0.5, 2.5)]), rng.uniform(-2, 2, 2)
        ctl.torque(q, v, planar.ee_position(q) + rng.uniform(-0.4, 0.4, 3))
        P, J = (x.copy() for x in ref.compute(q))  # PointSet reuses its buffers
        h = 1e-6
        Jf = ref.compute(q + h * v)[1].copy()
        drift = (Jf - ref.compute(q - h * v)[1]) @ v / (2 * h)
        d = (P @ normals.T - offsets - ctl.frames.radii[:, None]).ravel()
        dd = (np.einsum("mij,j->mi", J, v) @ normals.T).ravel()
        ddd = (drift @ normals.T).ravel()
        gap = d - s.safety_distance
        closing = np.minimum(dd, 0.0)
        on = d + s.activation_time * closing - closing**2 / (2 * b) < s.activation_distance
        root = np.sqrt(2 * b * np.maximum(gap, 1e-9))
        needed = np.maximum.reduce(
            [
                -(a0 * a1) * gap - (a0 + a1) * dd,
                -2.0 / dt**2 * (gap + dt * dd),
                -(dd * (b / root + k) + k * root),
            ]
        )
        expected = np.where(on, needed - ddd, -1e30)
        np.testing.assert_allclose(
            ctl.assembly.lower[: ctl.n_pairs], expected, rtol=1e-7, atol=1e-4
        )
        assert ctl.diagnostics["rows_on"] == int(on.sum())
        assert ctl.diagnostics["min_distance"] == pytest.approx(d.min(), abs=1e-12)
        seen.update(on.tolist())
    assert seen == {True, False}  # both kinds of row were checked


def test_the_kernels_as_plain_python_give_the_same_torques():
    """NUMBA_DISABLE_JIT=1 runs the kernels as Python: the same torques as compiled."""
    import json
    import os
    import subprocess
    import sys

    script = """
import json, sys
import numpy as np
import robots
from avoidance import Point, Wall
from controllers import SingleStepAvoidance
r = robots.load("planar_2link")
ctl = SingleStepAvoidance(r, obstacles=[Wall((1, 0, 0), 0.5), Wall((0, 1, 0), -0.2)],
                        points=[Point("tool"), Point("link2")], kp=95.0)
rng = np.random.default_rng(2)
out = []
for _ in range(20):
    q, v = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)
    out.append(ctl.torque(q, v, r.ee_position(q) + rng.uniform(-0.3, 0.3, 3)).tolist())
json.dump(out, sys.stdout)
"""
    runs = {}
    for jit in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": jit}
        done = subprocess.run(
            [sys.executable, "-c", script],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=300,
        )
        runs[jit] = np.array(json.loads(done.stdout))
    np.testing.assert_allclose(runs["1"], runs["0"], rtol=1e-9, atol=1e-9)
    assert np.ptp(runs["0"]) > 1.0  # the states differ, so do the torques


def test_gradient_projection_moves_the_elbow_away_without_moving_the_tool(crs):
    """CRS arm, 2-D task (y, z): the null-space term pushes the elbow off a ceiling."""
    q = np.array([0.0, -0.9, 1.6])
    elbow = crs.model.getFrameId("elbow")
    p_elbow = crs.frame_position(q, elbow)
    wall = Wall((0, 0, -1), -p_elbow[2] - 0.05, name="ceiling")  # 5 cm over the elbow
    assert wall.distance(crs.ee_position(q)) > 0.05
    pts = [Point("tool"), Point("elbow")]
    base = {
        "obstacles": [wall],
        "points": pts,
        "kp": 45.0,
        "task_axes": (1, 2),
        "torque_limit": 1e6,
    }
    with_gp = SingleStepAvoidance(crs, **base)
    without = SingleStepAvoidance(crs, **base, settings=SingleStepSettings(nullspace_gain=0.0))
    v = np.zeros(3)
    x = crs.ee_position(q)
    with_gp.torque(q, v, x)
    without.torque(q, v, x)
    a1, a0 = with_gp.acceleration, without.acceleration
    J = crs.ee_jacobian(q)
    # soft priority (weight 1e-4): under 1e-3 of the null-space change leaks into the task
    np.testing.assert_allclose(J[1:] @ (a1 - a0), 0.0, atol=1e-3 * np.abs(a1 - a0).max())
    Je = crs.frame_jacobian(q, elbow)[:3]
    assert wall.normal @ (Je @ (a1 - a0)) > 0.0  # the elbow accelerates away from the wall


# ------------------------------------------------------------------ fallbacks
def _inside(planar):
    wall = Wall((1, 0, 0), 1.5)  # the tool at q below is at x ~ 1.1: inside by 0.4 m
    return wall, np.array([0.3, 1.2]), np.zeros(2)


def test_a_start_inside_the_wall_relaxes_and_names_the_row(planar):
    wall, q, v = _inside(planar)
    ctl = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0)
    tau = ctl.torque(q, v, [1.6, 0.0, 0.0])
    d = ctl.diagnostics
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= planar.effort_limit + 1e-9)
    assert d["fallback"] == "relaxed" and d["status"] == FALLBACKS.index("relaxed")
    assert d["conflicts"] == ("distance[tool, " + wall.name + "]",)
    assert "infeasible" in d["primary_status"] or "missed" in d["primary_status"]


def test_strict_mode_raises_a_solver_failure_naming_the_rows(planar):
    wall, q, v = _inside(planar)
    ctl = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0, strict=True)
    with pytest.raises(SolverFailure, match="primal infeasible") as err:
        ctl.torque(q, v, [1.6, 0.0, 0.0])
    # no answer to check: the rows named are those that must give way (the tool's distance
    # to the wall it starts 0.4 m inside), as the relaxed fallback's conflicts name them
    assert err.value.rows == ["distance[tool, wall]"]
    assert err.value.iterations > 0
    relaxed = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0)
    relaxed.torque(q, v, [1.6, 0.0, 0.0])
    assert list(relaxed.diagnostics["conflicts"]) == err.value.rows


@pytest.mark.parametrize("fault", ["raise", "max_iter"])
def test_solver_faults_fall_back_in_the_same_tick_and_recover(planar, fault):
    wall = Wall((1, 0, 0), 0.3)
    limit = {"max_iter": 1} if fault == "max_iter" else {}
    settings = SingleStepSettings(unconstrained_first=False, **limit)  # OSQP every tick
    make = fakes.factory(
        main=fakes.error("solver raised RuntimeError: injected") if fault == "raise" else None
    )
    ctl = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0, settings=settings, workspace=make)
    q, v = np.array([-1.1, 2.3]), np.zeros(2)
    tau = ctl.torque(q, v, [0.2, 0.0, 0.0])
    assert np.all(np.isfinite(tau))
    d = ctl.diagnostics
    if fault == "max_iter":  # one ADMM step: accepted, since every row it acts on holds
        assert d["inaccurate"] == 1 and d["fallback"] == "qp" and d["violation"] <= 1.0
    else:
        assert d["fallback"] == "relaxed" and d["conflicts"] == ()
    if fault == "raise":
        assert "injected" in ctl.diagnostics["primary_status"]
        make.made["main"].fault = None
        ctl.torque(q, v, [0.2, 0.0, 0.0])
        assert ctl.diagnostics["fallback"] == "qp"  # recovered on the next tick


def test_the_brake_is_damped_gravity_compensation(planar):
    """Both QPs fail: the torque is h - M (k v), within the limits."""
    make = fakes.factory(main=fakes.error(), relaxed=fakes.error("relaxed too"))
    every = fakes.osqp_every_tick(SingleStepAvoidance)
    ctl = SingleStepAvoidance(
        planar, obstacles=[Wall((1, 0, 0), 0.3)], kp=95.0, workspace=make, **every
    )
    q, v = np.array([-1.1, 2.3]), np.array([0.4, -0.3])
    tau = ctl.torque(q, v, [0.2, 0.0, 0.0])
    expected = planar.nonlinear_effects(q, v) - planar.mass_matrix(q) @ (20.0 * v)
    np.testing.assert_allclose(
        tau, np.clip(expected, -planar.effort_limit, planar.effort_limit), atol=1e-9
    )
    assert ctl.diagnostics["fallback"] == "brake"
    assert ctl.failures["brake"] == 1


def test_closed_loop_on_the_thesis_circle_never_enters_the_wall():
    result = run("fig4_7", "single-step")
    assert result.metrics["max_penetration"] <= 0.05e-3
    assert result.metrics["solver_failures"] == 0
    assert result.metadata["method"] == "single-step"
    levels = {FALLBACKS[int(s)] for s in np.unique(result.diagnostics["status"])}
    assert levels == {"qp"} and levels <= set(SINGLE_STEP_FALLBACKS)


def test_a_moving_sphere_is_kept_clear(planar):
    ball = Sphere(lambda t: (0.9 - 0.2 * t, 0.45, 0.0), 0.08, name="ball")
    pts = [Point("tool", radius=0.02), Point("link2", offset=(0.5, 0, 0), radius=0.02)]
    q0 = np.array([-0.2, 1.2])
    target = planar.ee_position(q0)
    ctl = SingleStepAvoidance(
        planar, obstacles=[ball], points=pts, kp=100.0, reference=Hold(target, 1.0)
    )
    res = simulate(planar, ctl, duration=1.0, q0=q0)
    clear = point_clearances(planar, res.q, [ball], pts, res.t)
    assert clear.min() >= -0.05e-3


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"kp": "fast"}, "kp"),
        ({"kp": -1.0}, "kp"),
        ({"dt": 0.0}, "dt"),
        ({"obstacles": ["wall"]}, "obstacles[0]"),
        ({"settings": {"eps": 1}}, "settings"),
        ({"torque_limit": [1.0]}, "torque_limit"),
        ({"task_axes": (0, 0)}, "task_axes"),
    ],
)
def test_bad_arguments_name_the_field(planar, kwargs, field):
    args = {"obstacles": [], "kp": 10.0, **kwargs}
    with pytest.raises(InvalidParameter) as err:
        SingleStepAvoidance(planar, **args)
    assert field in str(err.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"eps": 0.0}, "eps"),
        ({"max_iter": 0}, "max_iter"),
        ({"barrier_gains": (1.0,)}, "barrier_gains"),
        ({"braking_deceleration": float("nan")}, "braking_deceleration"),
    ],
)
def test_bad_settings_name_the_field(kwargs, field):
    with pytest.raises(InvalidParameter) as err:
        SingleStepSettings(**kwargs)
    assert field in str(err.value)


def test_no_reference_at_all_is_an_error(planar):
    ctl = SingleStepAvoidance(planar, obstacles=[], kp=10.0)
    with pytest.raises(InvalidParameter, match="x_ref"):
        ctl.torque([0.1, 0.2], [0.0, 0.0])
    with pytest.raises(InvalidParameter, match="q"):
        ctl.torque([np.nan, 0.2], [0.0, 0.0], [1.0, 0.0, 0.0])


def test_a_joint_reference_is_tracked_in_free_space(planar):
    ctl = SingleStepAvoidance(planar, obstacles=[], kp=10.0, joint_kp=50.0, torque_limit=1e6)
    q, v = np.array([0.2, 0.5]), np.array([0.1, 0.0])
    q_ref = np.array([0.4, 0.9])
    ctl.torque(q, v, q_ref=q_ref)
    a_star = 50.0 * (q_ref - q) - 2 * np.sqrt(50.0) * v
    s = ctl.s
    a_null = -s.nullspace_damping * v  # no obstacle: no clearance gradient
    w = s.nullspace_weight
    expected = (a_star + w * a_null) / (1.0 + w + s.regularization)  # the QP's minimiser
    np.testing.assert_allclose(ctl.acceleration, expected, rtol=1e-6, atol=1e-6)


def test_without_torque_limits_the_bounds_stay_at_osqps_infinity(planar):
    """An infinite limit is OSQP's infinity (1e30), never beyond it; the torque is the one a
    huge finite limit gives, to OSQP's tolerance."""
    wall = Wall((1, 0, 0), 0.8)
    free = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0, torque_limit=np.inf)
    huge = SingleStepAvoidance(planar, obstacles=[wall], kp=95.0, torque_limit=1e12)
    rng = np.random.default_rng(8)
    solved = 0
    for _ in range(40):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.5, 2.5)])
        v = rng.uniform(-1, 1, 2)
        x_ref = np.array([0.9, 0.4, 0.0]) + rng.uniform(-0.2, 0.2, 3)
        a, b = free.torque(q, v, x_ref), huge.torque(q, v, x_ref)
        bounds = np.concatenate([free.assembly.lower, free.assembly.upper])
        assert np.all(np.abs(bounds) <= 1e30)
        assert free.diagnostics["fallback"] == huge.diagnostics["fallback"]
        solved += free.diagnostics["fallback"] == "qp"
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-3)  # OSQP's tolerance, 1e-6 scaled
    assert solved >= 10
