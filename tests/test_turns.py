"""Solids that turn: the turns' rates against finite differences, and every place that sees a
solid (the still solid, its coal twin, the capsule kernels, coal's hulls, the drawings, the cell
file) placed where the turning solid is.

The distance terms of a turning solid are checked against finite differences in
``tests/test_shapes.py`` and the pairs' rates in ``tests/test_collision.py`` and
``tests/test_capsules.py`` (their ``turning`` cases).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from obstacle_kinds import SOLID_KINDS, obstacle_below

import controllers
import robots
from avoidance import Box, InvalidParameter, Line
from avoidance.collision import CapsulePairs, CollisionPairs
from avoidance.collision.twins import coal_twin
from avoidance.motions import ConstantVelocity
from avoidance.turns import Rotation, Spin, Swing
from controllers.scenarios import Scenario
from controllers.viz.solids import solid_outline, solid_placement

NEAR = np.array([0.45, 0.1, 0.45])  # m: the solids are placed 12 cm below this point
TIMES = (0.0, 0.35, 1.2)  # s


def _fd_rate(R, t, h=1e-5):
    return pin.log3(R(t + h) @ R(t - h).T) / (2 * h)


@pytest.mark.parametrize(
    "turn", [Spin((0.0, 0.0, 2.0), 1.5, t0=0.2), Swing((1.0, -1.0, 0.5), 0.7, 1.3, 0.4)]
)
def test_a_fixed_axis_turn_has_its_exact_rates(turn):
    h = 1e-5
    for t in (0.05, 0.5, 0.9):
        R = turn(t)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(turn.rate(t), _fd_rate(turn, t), atol=1e-6)
        alpha = (turn.rate(t + h) - turn.rate(t - h)) / (2 * h)
        np.testing.assert_allclose(turn.acceleration(t), alpha, atol=1e-5)
        axis = turn.axis
        assert np.allclose(R @ axis, axis)  # about its axis
    assert np.array_equal(Spin((0, 0, 1), 1.5, t0=0.2)(0.1), np.eye(3))  # still until t0


def test_a_plain_function_turn_takes_central_differences():
    exact = Swing((0.3, 0.2, 1.0), 0.5, 0.9)
    plain = Rotation("turn", lambda t: exact(t), None)
    for t in (0.1, 0.6):
        np.testing.assert_allclose(plain.at(t), exact(t), atol=1e-15)
        np.testing.assert_allclose(plain.rate(t), exact.rate(t), atol=1e-6)
        np.testing.assert_allclose(plain.acceleration(t), exact.acceleration(t), atol=2e-3)
    given = Rotation("turn", lambda t: exact(t), exact.rate)
    np.testing.assert_allclose(given.rate(0.3), exact.rate(0.3), atol=0.0)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), turn=lambda t: np.eye(2)), "turn(t=0)"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), turn=lambda t: 2 * np.eye(3)), "turn(t=0)"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), turn_rate=lambda t: np.zeros(3)), "turn_rate"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), turn=np.eye(3)), "turn"),
        (lambda: Spin((0, 0, 0), 1.0), "axis"),
        (lambda: Swing((0, 0, 1), 0.3, 0.0), "period"),
    ],
)
def test_bad_turns_say_which_field(make, field):
    with pytest.raises(InvalidParameter) as err:
        solid = make()
        solid.rotation_at(0.0)
    assert err.value.name == field


def _probes(solid, t, n=40):
    rng = np.random.default_rng(3)
    return solid.center_at(t) + rng.normal(scale=0.12, size=(n, 3))


@pytest.mark.parametrize("kind", SOLID_KINDS)
def test_the_still_solid_and_the_coal_twin_are_where_the_turning_solid_is(kind):
    solid = obstacle_below(kind, NEAR, "turning")
    shape, placement = coal_twin(solid)
    probe, request, result = coal.Sphere(1e-9), coal.DistanceRequest(), coal.DistanceResult()
    outside = 0
    for t in TIMES:
        still = solid.still_at(t)
        assert not still.moving
        for p in _probes(solid, t):
            d = solid.distance(p, 0.0, t)
            assert still.distance(p) == pytest.approx(d, abs=1e-12)
            if d > 1e-3:
                result.clear()
                where = coal.Transform3s(np.eye(3), p)
                gap = coal.distance(shape, placement(t), probe, where, request, result)
                assert gap == pytest.approx(d, abs=1e-6)
                outside += 1
    assert outside > 30
    # it does turn: the solid at 1.2 s is not the solid at 0
    p = _probes(solid, 0.0)
    assert np.abs(solid.still_at(1.2).distance(p) - solid.still_at(0.0).distance(p)).max() > 1e-3


@pytest.mark.parametrize("moving", [True, "turning"], ids=["moving", "turning"])
@pytest.mark.parametrize("pairs", [CapsulePairs, CollisionPairs], ids=["capsules", "hulls"])
@pytest.mark.parametrize("kind", SOLID_KINDS)
def test_the_pairs_see_the_moving_solid_where_it_is(kind, pairs, moving):
    panda = robots.load("panda")
    solid = obstacle_below(kind, NEAR, moving)
    q = np.array([0.0, 0.2, 0.0, -1.6, 0.0, 1.8, 0.8])
    turning = pairs(panda, [solid], reach=10.0)
    for t in TIMES[1:]:
        still = pairs(panda, [solid.still_at(t)], reach=10.0)
        a, b = turning.terms(q, np.zeros(7), t), still.terms(q, np.zeros(7), 0.0)
        np.testing.assert_allclose(a.d, b.d, atol=1e-9)
        np.testing.assert_allclose(a.rows, b.rows, atol=1e-9)


@pytest.mark.parametrize("kind", SOLID_KINDS)
def test_the_drawings_turn_with_the_solid(kind):
    solid = obstacle_below(kind, NEAR, "turning")
    for t in TIMES:
        outline = solid_outline(solid, t) + solid.center_at(t)
        d = solid.distance(outline, 0.0, t)
        assert d.max() < 2e-3 and d.min() > -1e-9  # on the skin (a capsule's is sampled)
        if kind == "box":  # the drawing is meshcat's box of the half extents, placed
            corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            T = solid_placement(solid, t, np.eye(4))
            world = (corners * solid.half_extents) @ T[:3, :3].T + T[:3, 3]
            np.testing.assert_allclose(solid.distance(world, 0.0, t), 0.0, atol=1e-12)


def test_a_cell_file_keeps_a_turning_solid(tmp_path):
    door = Box(
        (0.45, 0.3, 0.0),
        (0.2, 0.02, 0.1),
        motion=ConstantVelocity((0.0, 0.0, 0.0), (0.0, -0.05, 0.0)),
        turn=Swing((0.0, 0.0, 1.0), 0.4, 2.0, 0.1),
        name="door",
    )
    sc = Scenario(
        name="door",
        robot="planar2",
        path=Line((0.5, 0.2, 0.0), (0.6, 0.0, 0.0), 1.0),
        walls=(door,),
        kp=100.0,
    )
    path = tmp_path / "door.toml"
    controllers.write_scenario(sc, path)
    back = controllers.read_scenario(path).walls[0]
    assert back.arguments()["turn"] == door.arguments()["turn"]
    p = np.random.default_rng(0).normal(scale=0.2, size=(20, 3)) + door.center
    for t in TIMES:
        assert np.array_equal(back.distance(p, 0.0, t), door.distance(p, 0.0, t))
