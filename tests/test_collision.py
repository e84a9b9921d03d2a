"""The robot's collision geometry through coal (avoidance.collision).

Oracles: coal's own distance recomputed from scratch at perturbed states (central differences in
time of the signed distance along random joint motions, the obstacles moving too), for every
pair of shape kinds on the robot side (box, capsule, cylinder, sphere, a mesh's convex hull)
and the obstacle side (half-space, sphere, box, capsule, cylinder, convex mesh); Pinocchio's
kinematics for the witness points; the adjacency of the kinematic tree for the self pairs.
"""

from __future__ import annotations

import types

import coal
import numpy as np
import pinocchio as pin
import pytest
from obstacle_kinds import SOLID_KINDS
from obstacle_kinds import obstacle_below as _obstacle

import robots
from avoidance import Box, InvalidParameter, Wall
from avoidance.collision import CollisionPairs

ROBOT_KINDS = ("box", "capsule", "cylinder", "sphere", "hull")
OBSTACLE_KINDS = ("wall", "sphere", "box", "capsule", "cylinder", "mesh")


def _robot_shape(kind: str):
    shapes = {
        "box": lambda: coal.Box(0.08, 0.05, 0.12),
        "capsule": lambda: coal.Capsule(0.03, 0.15),
        "cylinder": lambda: coal.Cylinder(0.04, 0.12),
        "sphere": lambda: coal.Sphere(0.05),
    }
    if kind in shapes:
        return shapes[kind]()
    points = coal.StdVec_Vec3s()
    for p in np.random.default_rng(3).normal(scale=0.04, size=(30, 3)):
        points.append(p)
    return coal.Convex.convexHull(points, False, None)


def _arm(kind: str) -> types.SimpleNamespace:
    """The Panda's model with one collision geometry of ``kind`` on link 6, turned and offset."""
    panda = robots.load("panda")
    gm = pin.GeometryModel()
    placement = pin.SE3(pin.utils.rpyToMatrix(0.4, -0.3, 0.2), np.array([0.03, -0.02, 0.05]))
    gm.addGeometryObject(pin.GeometryObject(f"link6_{kind}", 6, placement, _robot_shape(kind)))
    return types.SimpleNamespace(model=panda.model, collision_model=gm, name="panda")


def _state(seed: int):
    rng = np.random.default_rng(seed)
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.5]) + rng.normal(scale=0.2, size=7)
    return q, rng.normal(scale=0.8, size=7), rng.normal(scale=3.0, size=7)


def _link6(model, q) -> np.ndarray:
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[6].translation.copy()


MOTIONS = [(kind, moving) for kind in OBSTACLE_KINDS for moving in (False, True)] + [
    (kind, "turning") for kind in SOLID_KINDS
]


@pytest.mark.parametrize(("obstacle", "moving"), MOTIONS, ids=[f"{k}-{m}" for k, m in MOTIONS])
@pytest.mark.parametrize("shape", ROBOT_KINDS)
def test_the_rates_are_coals_distance_along_a_motion(shape, obstacle, moving):
    arm = _arm(shape)
    t0, h = 0.4, 1e-5
    for seed in range(3):
        q0, v, a = _state(seed)
        pairs = CollisionPairs(
            arm, [_obstacle(obstacle, _link6(arm.model, q0), moving)], reach=10.0
        )

        def d(t, q0=q0, v=v, a=a, pairs=pairs):
            s = t - t0
            q = pin.integrate(arm.model, q0, v * s + 0.5 * a * s * s)
            return float(pairs.terms(q, np.zeros(7), t).d[0])

        terms = pairs.terms(q0, v, t0)
        assert terms.near[0]
        slope = (d(t0 + h) - d(t0 - h)) / (2 * h)
        assert terms.d_dot[0] == pytest.approx(slope, abs=2e-5)
        if not moving:  # a still obstacle: d_dot is the row times v
            assert terms.rows[0] @ v == pytest.approx(terms.d_dot[0], abs=1e-12)


def test_a_flat_contact_has_the_exact_second_rate():
    """A box's corner over a wall: the witness is a material point, ``d_ddot`` is exact."""
    arm = _arm("box")
    q0, v, a = _state(7)
    wall = Wall((0.0, 0.0, 1.0), _link6(arm.model, q0)[2] - 0.2)
    pairs = CollisionPairs(arm, [wall], reach=10.0, per_link=False)
    h = 1e-4

    def d(s):
        q = pin.integrate(arm.model, q0, v * s + 0.5 * a * s * s)
        return float(pairs.terms(q, v).d[0])

    terms = pairs.terms(q0, v)
    second = (d(h) - 2 * d(0.0) + d(-h)) / h**2
    assert terms.d_ddot0[0] + terms.rows[0] @ a == pytest.approx(second, abs=1e-4)


def test_far_pairs_are_a_lower_bound_and_near_pairs_coals():
    panda = robots.load("panda")
    walls = [Wall((0.0, 0.0, 1.0), -0.05, name="floor"), Box((0.5, 0.0, 0.3), (0.1, 0.1, 0.1))]
    loose = CollisionPairs(panda, walls, self_collision=True, reach=0.05)
    exact = CollisionPairs(panda, walls, self_collision=True, reach=100.0)
    for seed in range(4):
        q, v, _ = _state(seed)
        lo, ex = loose.terms(q, v), exact.terms(q, v)
        assert np.all(ex.near) and not np.all(lo.near)
        assert np.all(lo.d <= ex.d + 1e-9)
        np.testing.assert_allclose(lo.d[lo.near], ex.d[lo.near], atol=1e-12)
        np.testing.assert_allclose(lo.rows[lo.near], ex.rows[lo.near], atol=1e-12)


def test_self_pairs_skip_neighbours_and_what_touches_at_home():
    panda = robots.load("panda")
    pairs = CollisionPairs(panda, [], self_collision=True, reach=100.0)
    parents = panda.model.parents
    home = pairs.terms(pin.neutral(panda.model), np.zeros(7))
    assert pairs.count > 0
    for p, (i, k) in enumerate(zip(pairs.first, pairs.second, strict=True)):
        a, b = int(pairs.joints[i]), int(pairs.joints[k])
        assert a != b and parents[a] != b and parents[b] != a
        assert home.d[p] > 0.0
    # the wrist folded into the arm: some self pair comes within 2 cm (or into contact)
    folded = np.array([0.0, 0.2, 0.0, -3.0, 0.0, 0.3, 0.0])
    assert pairs.terms(folded, np.zeros(7)).d.min() < 0.02


def test_a_link_hull_holds_every_geometry_of_the_link():
    """Per link, one hull: its distance is at most each of the link's geometries' own."""
    panda = robots.load("panda")
    floor = [Box((0.3, 0.0, -0.02), (1.0, 1.0, 0.02), name="floor")]
    hulls = CollisionPairs(panda, floor, reach=100.0)
    each = CollisionPairs(panda, floor, reach=100.0, per_link=False)
    assert hulls.count == 7 and each.count == 16  # the hand and its 8 finger boxes: one
    for seed in range(4):
        q, v, _ = _state(seed)
        per_link, per_geometry = hulls.terms(q, v), each.terms(q, v)
        for p, joint in enumerate(hulls.joints[hulls.first]):
            mine = each.joints[each.first] == joint
            assert per_link.d[p] <= per_geometry.d[mine].min() + 1e-9


def test_the_look_ahead_witness_is_a_point_of_the_link_no_nearer_than_the_pair():
    panda = robots.load("panda")
    table = [Box((0.5, 0.0, 0.2), (0.3, 0.4, 0.02), name="table")]
    pairs = CollisionPairs(panda, table, reach=100.0, look_ahead=0.1)
    labels = pairs.labels()
    assert labels[1] == labels[0] + " (ahead)"
    for seed in range(4):
        q, v, _ = _state(seed)
        terms = pairs.terms(q, v)
        now, ahead = terms.d[pairs.kind == 0], terms.d[pairs.kind == 1]
        assert np.all(ahead >= now - 1e-9)  # a point of the geometry: no nearer than its closest
        still = pairs.terms(q, np.zeros(7))  # at rest the look-ahead is the present
        np.testing.assert_allclose(still.d[pairs.kind == 1], still.d[pairs.kind == 0], atol=1e-7)


def test_a_robot_without_collision_geometry_or_a_bad_name_is_refused():
    panda = robots.load("panda")
    with pytest.raises(InvalidParameter) as err:
        CollisionPairs(panda, [], geometry=["panda_link4_0", "no such"])
    assert err.value.name == "geometry" and err.value.value == "no such"
    bare = types.SimpleNamespace(model=panda.model, collision_model=None)
    with pytest.raises(InvalidParameter):
        CollisionPairs(bare, [])
