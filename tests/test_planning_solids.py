"""The global planner against spheres and solids: the plan keeps the points clear of them.

Oracle: each obstacle's distance written out here in closed form (a ball's, a box's, a
capsule's), independent of ``avoidance.shapes``, sampled 20 times per tick along the plan's
constant-acceleration parabolas. Each reference goes 10-15 mm into its obstacle, so a planner
that left the obstacle out fails.
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
from avoidance import Box, Capsule, Clipped, ConvexMesh, Cylinder, Line, Sphere, Wall, plan
from avoidance.motions import Ramp
from avoidance.planning.clearance import needed_clearance
from controllers import run, scenarios
from controllers.experiments.methods import method, unsupported

PATH = Line((0.6, -0.12, 0.0), (0.6, 0.12, 0.0), 0.5)  # 0.24 m in 0.5 s, past the obstacle


def _ball(p: np.ndarray) -> float:
    return float(np.linalg.norm(p - np.array([0.625, 0.0, 0.0])) - 0.04)


def _box(p: np.ndarray) -> float:
    x = np.abs(p - np.array([0.63, 0.0, 0.0])) - np.array([0.04, 0.03, 0.1])
    return float(np.linalg.norm(np.maximum(x, 0.0)) + min(x.max(), 0.0))


def _capsule(p: np.ndarray) -> float:
    a, b = np.array([0.64, -0.03, 0.0]), np.array([0.62, 0.03, 0.0])
    s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * (b - a))) - 0.03)


CASES = {
    "sphere": (Sphere((0.625, 0.0, 0.0), 0.04), _ball),
    "box": (Box((0.63, 0.0, 0.0), (0.04, 0.03, 0.1)), _box),
    "capsule": (Capsule((0.64, -0.03, 0.0), (0.62, 0.03, 0.0), 0.03), _capsule),
}


def _sampled(robot, trajectory, distance, per_tick: int = 20) -> float:
    """The smallest oracle distance of the tool along the plan's parabolas (m)."""
    worst = np.inf
    s = np.arange(per_tick) / per_tick * trajectory.dt
    for q, v, a in zip(trajectory.q[:-1], trajectory.v[:-1], trajectory.a[:-1], strict=True):
        for sk in s:
            worst = min(worst, distance(robot.ee_position(q + v * sk + 0.5 * a * sk * sk)))
    return worst


@pytest.mark.parametrize("kind", sorted(CASES))
def test_global_optimize_plans_the_tool_around_a_solid(kind):
    robot = robots.load("planar_2link")
    obstacle, distance = CASES[kind]
    ts = np.linspace(0.0, PATH.duration, 400)
    assert min(distance(PATH.sample(t)[0]) for t in ts) < -9e-3  # the reference goes in
    planned = plan(robot, PATH, [obstacle], method="global-optimize", hold=0.1)
    assert planned.status == "solved"
    assert _sampled(robot, planned.trajectory, distance) >= planned.margin - 1e-7
    assert planned.min_clearance >= planned.margin - 1e-7


def test_a_moving_solid_is_planned_where_it_stands_at_the_start():
    robot = robots.load("planar_2link")
    ball = Sphere(lambda t: np.array([0.625 + 0.5 * t, 0.0, 0.0]), 0.04)  # leaves at 0.5 m/s
    planned = plan(robot, PATH, [ball], method="global-optimize", hold=0.1)
    assert _sampled(robot, planned.trajectory, _ball) >= planned.margin - 1e-7


def test_still_at_is_the_obstacle_as_it_stands_then():
    rng = np.random.default_rng(3)
    shift = Ramp((0.0, 0.0, 0.0), (0.3, -0.2, 0.1), 0.2, 1.2, smooth=True)
    moving = [
        Wall((0.0, 0.0, 1.0), lambda t: 0.1 + 0.2 * t),
        Sphere(lambda t: np.array([0.4, 0.1 * t, 0.2]), 0.05),
        Box((0.5, 0.0, 0.3), (0.1, 0.2, 0.05), motion=shift),
        Capsule((0.3, 0.0, 0.2), (0.3, 0.2, 0.4), 0.04, motion=shift),
        Cylinder((0.4, -0.1, 0.2), (0.0, 1.0, 1.0), 0.05, 0.1, motion=shift),
        ConvexMesh(rng.uniform(-0.1, 0.1, (12, 3)) + 0.3, motion=shift),
    ]
    points = rng.uniform(-0.5, 1.0, (50, 3))
    for obstacle in moving:
        still = obstacle.still_at(0.7)
        assert obstacle.moving and not still.moving
        assert type(still) is type(obstacle)
        np.testing.assert_allclose(
            still.distance(points, t=5.0), obstacle.distance(points, t=0.7), atol=1e-12
        )
        assert still.still_at(3.0) is still


def test_the_curvature_radii_are_the_rounded_surfaces_ones():
    assert Wall((1.0, 0.0, 0.0), 0.3).curvature_radius == np.inf
    assert Sphere((0.0, 0.0, 0.0), 0.07).curvature_radius == 0.07
    assert Capsule((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.02).curvature_radius == 0.02
    assert Box((0.0, 0.0, 0.0), (0.1, 0.1, 0.1)).curvature_radius == 0.0  # its corners
    assert Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.1, 0.2).curvature_radius == 0.0


def test_global_clip_refuses_solids_and_the_planner_refuses_non_obstacles():
    robot = robots.load("planar_2link")
    with pytest.raises(robots.InvalidParameter, match=r"obstacles=.*walls only for 'global-clip'"):
        plan(robot, PATH, [CASES["sphere"][0]], method="global-clip")
    with pytest.raises(robots.InvalidParameter, match=r"obstacles=.*avoidance obstacles"):
        plan(robot, PATH, [(1.0, 0.0, 0.0)], method="global-optimize")


def test_which_methods_run_which_scenarios():
    optimize, clip = method("global-optimize"), method("global-clip")
    assert unsupported(optimize, scenarios.get("sphere_obstacle")) is None
    assert "walls only" in unsupported(clip, scenarios.get("sphere_obstacle"))
    assert "orientation task" in unsupported(optimize, scenarios.get("panda_table"))
    assert unsupported(optimize, scenarios.get("panda_fold")) is None  # geometry: as capsules
    assert "collision geometry" in unsupported(clip, scenarios.get("panda_fold"))
    assert unsupported(optimize, scenarios.get("fig4_7")) is None
    with pytest.raises(robots.InvalidParameter, match=r"method='global-optimize'.*orientation"):
        run("panda_table", "global-optimize")


def test_a_path_clipped_out_of_a_solid_lands_at_the_clearance():
    ball, distance = CASES["sphere"]
    walls_only = Clipped(PATH, [ball], clearance=0.01)
    clipped = Clipped(PATH, [ball], clearance=0.01, solids=True)
    for t in np.linspace(0.0, PATH.duration, 60):
        p = PATH.sample(t)[0]
        np.testing.assert_array_equal(walls_only.sample(t)[0], p)  # the thesis's: walls only
        c, v, _ = clipped.sample(t)
        if distance(p) < 0.01:
            assert distance(c) == pytest.approx(0.01, abs=1e-12)
            normal = (c - np.array([0.625, 0.0, 0.0])) / np.linalg.norm(c - (0.625, 0.0, 0.0))
            assert abs(normal @ v) < 1e-12  # no speed into the ball
        else:
            np.testing.assert_array_equal(c, p)


@pytest.mark.parametrize("half_chord", [1e-4, 2e-3, 1e-2])
def test_samples_that_ask_for_the_sag_keep_the_chord_between_them_clear(half_chord):
    """Two samples at the clearance asked for, a chord apart past a ball: the chord's middle is
    at exactly ``margin`` (the sag rule is tight); a wall asks for the margin alone."""
    margin, point_radius = 2e-5, 0.02
    ball, wall = Sphere((0.0, 0.0, 0.0), 0.05), Wall((0.0, 1.0, 0.0), -0.2)
    h = half_chord
    knots = np.array([[[-2 * h, 0.1, 0.0]], [[2 * h, 0.1, 0.0]]])  # chords 2h: their length counts
    middle = np.array([[[0.0, 0.1, 0.0]]])
    needed, _ = needed_clearance(knots, middle, [ball, wall], np.array([point_radius]), margin)
    rho = ball.radius + point_radius
    need = needed[0, 0, 0]
    height = np.sqrt((rho + need) ** 2 - h**2)  # both ends of the chord at ``need`` from the ball
    assert np.hypot(h, height) - rho == pytest.approx(need, abs=1e-15)
    assert height - rho == pytest.approx(margin, abs=1e-12)  # the middle, at the margin
    assert needed[0, 0, 1] == margin
