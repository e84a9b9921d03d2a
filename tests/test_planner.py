"""The global planner: clearance at every tick and between ticks, whole-arm points, redundancy."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from avoidance import Line, Point, PointSet, Wall, plan, wall_distances
from avoidance.planning import PlanningError, trajectory_clearance
from controllers import scenarios
from robots.errors import ArmguardError, InvalidParameter


def brute_force_clearance(robot, trajectory, walls, points=None, factor=10):
    """Every tick and ``factor`` samples per tick, no shortcut."""
    pts = PointSet(robot, points)
    _, qs = trajectory.fine(factor)
    return min(float(wall_distances(pts.positions_at(q), pts.radii, walls).min()) for q in qs)


@pytest.fixture(scope="module")
def planar():
    return robots.load("planar_2link")


@pytest.fixture(scope="module")
def circle_plans(planar):
    sc = scenarios.get("fig4_5")
    return {
        m: plan(planar, sc.path, sc.walls, method=m, hold=sc.hold, margin=1e-4)
        for m in ("global-clip", "global-optimize")
    }


@pytest.mark.parametrize("method", ["global-clip", "global-optimize"])
def test_plans_clear_the_wall_at_every_tick_and_between_ticks(planar, circle_plans, method):
    p = circle_plans[method]
    walls = scenarios.get("fig4_5").walls
    fine = brute_force_clearance(planar, p.trajectory, walls)
    assert fine >= 0.0
    ticks = min(
        float(wall_distances(planar.ee_position(q)[None], np.zeros(1), walls).min())
        for q in p.trajectory.q
    )
    assert ticks >= p.margin - 1e-6
    assert p.min_clearance == pytest.approx(fine, abs=1e-9)  # the refined check finds the same
    # the hold phase: the path start, at rest
    k = round(1.0 / p.trajectory.dt)
    # (global-optimize may shift the held start by a fraction of a mm to anticipate the
    # velocity step of the reference at the end of the hold)
    np.testing.assert_allclose(planar.ee_position(p.trajectory.q[k]), [0.75, 0, 0], atol=1e-3)
    assert np.all(p.trajectory.v[:k] == 0.0)


def test_optimized_plan_is_a_consistent_double_integrator(circle_plans):
    tr = circle_plans["global-optimize"].trajectory
    dt = tr.dt
    q_next = tr.q[:-1] + tr.v[:-1] * dt + 0.5 * tr.a[:-1] * dt * dt
    v_next = tr.v[:-1] + tr.a[:-1] * dt
    np.testing.assert_allclose(q_next, tr.q[1:], atol=1e-6)
    np.testing.assert_allclose(v_next, tr.v[1:], atol=1e-6)  # rad/s (measured 3e-8)


def test_optimize_is_no_farther_from_the_clipped_path_than_needed(planar, circle_plans):
    """Planned tool path: within margin + 1 mm of the thesis's clipped path everywhere."""
    sc = scenarios.get("fig4_5")
    ref = sc.clipped_reference()
    tr = circle_plans["global-optimize"].trajectory
    err = [
        np.linalg.norm(planar.ee_position(q) - ref.position(t))
        for t, q in zip(tr.t, tr.q, strict=True)
        if t >= sc.hold
    ]
    assert max(err) < 1.1e-3


def test_trajectory_clearance_refinement_matches_brute_force(planar):
    sc = scenarios.get("fig4_6")
    p = plan(planar, sc.path, sc.walls, method="global-clip", hold=0.1)
    assert trajectory_clearance(planar, p.trajectory, sc.walls) == pytest.approx(
        brute_force_clearance(planar, p.trajectory, sc.walls), abs=1e-12
    )


def test_whole_arm_points_planar_elbow(planar):
    """On the circle the elbow of the '+' branch swings down and left; a tilted wall
    (n = (1, 1, 0)/sqrt 2) that the elbow would cross by 3 cm, and the tool never reaches, must
    be kept by both. global-clip refuses the elbow point, global-optimize keeps it clear (every
    point avoids every wall: the thesis's x >= 0.3 m wall, which the elbow must cross, is left
    out), at the price of tool deviation, as the arm is not redundant."""
    sc = scenarios.get("fig4_5")
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    elbow = Point("link2", radius=0.02)
    free = plan(planar, sc.path, [], method="global-optimize", hold=0.2)
    lowest = min(
        float(n @ PointSet(planar, [elbow]).positions_at(q)[0]) - 0.02 for q in free.trajectory.q
    )
    wall = Wall(n, lowest + 0.03)
    points = [Point("tool"), elbow]
    with pytest.raises(InvalidParameter, match="global-optimize"):
        plan(planar, sc.path, [wall], method="global-clip", points=points, hold=0.2)
    p = plan(planar, sc.path, [wall], method="global-optimize", points=points, hold=0.2)
    assert p.status == "solved"
    assert brute_force_clearance(planar, p.trajectory, [wall], points) >= p.margin - 1e-6


@pytest.mark.slow
def test_redundant_panda_keeps_its_elbow_clear_without_losing_the_task():
    panda = robots.load("panda")
    q0 = panda.q0
    p0 = panda.ee_position(q0)
    path = Line(p0, p0 + np.array([0.0, 0.25, 0.0]), 0.4)
    elbow = Point("panda_link4", radius=0.06)
    pts = PointSet(panda, [elbow])
    x_elbow = pts.positions_at(q0)[0, 0]
    wall = Wall((-1, 0, 0), -(x_elbow + 0.06 + 0.01))  # elbow free while x <= x0 + 1 cm
    free = plan(panda, path, [], method="global-optimize", q_start=q0, hold=0.0)
    moved = max(pts.positions_at(q)[0, 0] for q in free.trajectory.q) - x_elbow
    assert moved > 0.03  # unconstrained, the elbow swings forward by more than 1 cm
    guarded = plan(
        panda, path, [wall], method="global-optimize", points=[elbow], q_start=q0, hold=0.0
    )
    assert brute_force_clearance(panda, guarded.trajectory, [wall], [elbow]) >= -1e-7
    err = [
        np.linalg.norm(panda.ee_position(q) - path.position(t))
        for t, q in zip(guarded.trajectory.t, guarded.trajectory.q, strict=True)
    ]
    assert max(err) < 1e-3  # the null space absorbs the wall: the task is kept


def test_bad_plans(planar):
    sc = scenarios.get("fig4_5")
    with pytest.raises(InvalidParameter, match="method"):
        plan(planar, sc.path, sc.walls, method="rrt")
    with pytest.raises(InvalidParameter, match="dt"):
        plan(planar, sc.path, sc.walls, dt=0.0)
    with pytest.raises(InvalidParameter, match="obstacles"):
        plan(planar, sc.path, [0.3])
    with pytest.raises(InvalidParameter, match="nq == nv"):
        plan(robots.load("kinova"), sc.path, sc.walls, method="global-optimize")


def test_impossible_walls_raise_armguard_errors(planar):
    sc = scenarios.get("fig4_5")
    beyond = [Wall((1, 0, 0), 2.5)]  # nothing the arm can reach is free
    for method in ("global-clip", "global-optimize"):
        with pytest.raises(ArmguardError):
            plan(planar, sc.path, beyond, method=method, hold=0.1)
    assert issubclass(PlanningError, ArmguardError)
