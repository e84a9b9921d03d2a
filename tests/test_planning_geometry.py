"""The global planner keeping the robot's collision geometry clear (``plan(..., geometry=)``).

Oracle: coal's distance between the URDF's own collision geometries (each on its own, not the
capsules the planner holds them by) and the obstacle, recomputed from the planned joint
positions and sampled 10 times a tick along the plan's constant-acceleration parabolas. The
obstacle is placed where the plan that keeps only the tool clear puts link 2 8 mm into it, so
a planner blind to the links fails.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import brentq

import robots
from avoidance import Box, InvalidParameter, Line, Point, Sphere, plan
from avoidance.collision import CapsulePairs, CollisionPairs

MARGIN = 0.002  # m


@pytest.fixture(scope="module")
def planar():
    robot = robots.load("planar_2link")
    q0 = np.array([0.3, 1.2])
    x0 = robot.ee_position(q0)
    path = Line(x0, x0 + np.array([0.15, -0.15, 0.0]), 0.4)
    blind = plan(robot, path, [], margin=0.0)  # the tool's path, the links unseen
    qm = blind.trajectory.q[len(blind.trajectory.q) // 2]
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, qm)
    elbow, tool = data.oMi[2].translation, robot.ee_position(qm)
    u = (tool - elbow) / np.linalg.norm(tool - elbow)
    return robot, path, blind, 0.5 * (elbow + tool), np.array([-u[1], u[0], 0.0])


def _deepest(robot, trajectory, obstacle) -> float:
    """The URDF geometry's smallest distance to ``obstacle`` along the plan (m), by coal."""
    check = CollisionPairs(robot, [obstacle], reach=1e9, per_link=False)
    zero, worst = np.zeros(robot.nv), np.inf
    s = np.arange(10) / 10 * trajectory.dt
    for q, v, a in zip(trajectory.q[:-1], trajectory.v[:-1], trajectory.a[:-1], strict=True):
        for sk in s:
            worst = min(worst, float(check.terms(q + v * sk + 0.5 * a * sk * sk, zero).d.min()))
    return worst


def _obstacle(kind: str, centre: np.ndarray):
    if kind == "ball":
        return Sphere(centre, 0.03)
    turn = pin.utils.rpyToMatrix(0.0, 0.0, 0.4)
    return Box(centre, (0.03, 0.02, 0.05), turn)


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["outside", "inside"])
@pytest.mark.parametrize("kind", ["ball", "box"])
def test_the_plan_keeps_the_links_geometry_off_an_obstacle_in_their_sweep(planar, kind, side):
    robot, path, blind, middle, across = planar
    samples = blind.trajectory.q[::5]
    capsules = CapsulePairs(robot, [])

    def blind_clearance(offset: float) -> float:
        ob = _obstacle(kind, middle + side * offset * across)
        pairs = CapsulePairs(robot, [ob], capsules=capsules.capsules, reach=np.inf)
        return min(float(pairs.terms(q, np.zeros(2)).d.min()) for q in samples)

    offset = brentq(lambda o: blind_clearance(o) + 0.008, 0.0, 0.3)  # link 2 8 mm in
    obstacle = _obstacle(kind, middle + side * offset * across)
    assert _deepest(robot, blind.trajectory, obstacle) < -0.005  # blind to the links: in
    planned = plan(robot, path, [obstacle], geometry="collision", margin=MARGIN)
    assert planned.status == "solved"
    assert planned.min_clearance >= MARGIN - 1e-6
    assert _deepest(robot, planned.trajectory, obstacle) >= MARGIN - 0.05e-3


def test_points_beside_the_geometry_are_kept_clear_too(planar):
    """A thick tool point (6 cm) that the links' capsules do not hold: the plan with the
    geometry alone takes it 15 mm into the ball; with the point beside, both keep the margin.
    Oracle: the point's closed-form distance to the ball and coal's for the geometry."""
    robot, path, *_ = planar
    middle = path.sample_many(np.array([0.2]))[0][0]
    across = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)  # across the line (it runs along +x -y)
    ball = Sphere(middle + 0.075 * across, 0.03)
    thick = Point("tool", radius=0.06)

    def point_clearance(trajectory) -> float:
        tips = np.array([robot.frame_position(q, "tool") for q in trajectory.q])
        return float((np.linalg.norm(tips - ball.center, axis=1) - 0.03 - 0.06).min())

    alone = plan(robot, path, [ball], geometry="collision", margin=MARGIN)
    assert point_clearance(alone.trajectory) < -0.01  # the geometry alone: the point is in
    both = plan(robot, path, [ball], geometry="collision", points=[thick], margin=MARGIN)
    assert both.status == "solved"
    assert point_clearance(both.trajectory) >= MARGIN - 1e-6
    assert _deepest(robot, both.trajectory, ball) >= MARGIN - 0.05e-3
    assert both.min_clearance <= point_clearance(both.trajectory) + 1e-9  # the point's counted


def test_geometry_is_the_optimizers(planar):
    robot, path, *_ = planar
    ball = Sphere((1.5, 1.0, 0.0), 0.03)
    with pytest.raises(InvalidParameter) as err:
        plan(robot, path, [ball], method="global-clip", geometry="collision")
    assert err.value.name == "geometry"
    with pytest.raises(InvalidParameter) as err:
        plan(robot, path, [ball], self_collision=True)
    assert err.value.name == "self_collision"
