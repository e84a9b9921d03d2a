"""Convex hulls and self pairs in the verified stop: exact at samples, a bound between them.

Oracles: the hulls' own vertices followed densely along each path (their polylines' lengths
against the travel bound), and Pinocchio's ``computeDistances`` over the URDF's collision
geometry (its meshes, which the hulls hold) against the obstacles, at 300 configurations along
each stop (``tests/coal_oracle.py``); for self pairs coal's distance between the two hulls at
those configurations. Seeded random stops on the Panda.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from coal_oracle import solid_distances

import robots
from avoidance import Box, Ramp
from avoidance.collision import CollisionPairs
from avoidance.stops import JointPath
from avoidance.stops.geometry_clearance import GeometryClearance
from avoidance.stops.geometry_kernels import interval_travels

TABLE = Box((0.5, 0.0, 0.15), (0.35, 0.45, 0.02), name="table")
BOX = Box((0.45, 0.0, 0.23), (0.05, 0.08, 0.06), name="box")


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _stops(robot, rng, count: int):
    """Random quadratic stops: a start inside the limits, a velocity, the deceleration to rest."""
    model = robot.model
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for _ in range(count):
        q = rng.uniform(lo, hi)
        v = rng.uniform(-1.0, 1.0, model.nv) * rng.uniform(0.2, 1.5)
        T = rng.uniform(0.05, 0.4)
        yield JointPath.quadratic(q, v, -v / T), T  # at rest at s = T


def _dense(robot, path: JointPath, end: float, n: int = 300):
    s = np.linspace(0.0, end, n)
    return s, np.array([path.state(robot.model, x)[0] for x in s])


def test_no_vertex_of_a_hull_moves_farther_than_its_body_s_travel(panda):
    pairs = CollisionPairs(panda, [TABLE])
    side = GeometryClearance(panda.model, pairs)
    g = pairs.geometry
    rng = np.random.default_rng(4)
    data = panda.model.createData()
    worst = 0.0
    for path, end in _stops(panda, rng, 12):
        s = np.linspace(0.0, end, 5)
        bound = np.empty((4, side.count))
        interval_travels(path.starts, path.vel, path.acc, s + path.origin, side.levers, bound)
        for j in range(4):
            _, Q = _dense(panda, path.from_origin(s[j]), s[j + 1] - s[j], 60)
            places = []
            for q in Q:
                pin.forwardKinematics(panda.model, data, q)
                R, p = g.placed(data)
                places.append(
                    [
                        R[k] @ np.asarray(g.shapes[k].points()).T + p[k, :, None]
                        for k in range(len(g))
                    ]
                )
            for k in range(side.count):
                body = int(side.first[k])
                track = np.array([pl[body] for pl in places])  # (n, 3, vertices)
                length = np.linalg.norm(np.diff(track, axis=0), axis=1).sum(axis=0).max()
                assert length <= bound[j, k] * (1 + 1e-9) + 1e-12
                worst = max(worst, length / max(bound[j, k], 1e-12))
    assert worst > 0.2  # the bound is not vacuous: some vertex goes a fair share of it


@pytest.mark.parametrize("seed", [0, 1])
def test_a_stop_s_hull_clearance_is_a_lower_bound_of_the_meshes(panda, seed):
    pairs = CollisionPairs(panda, [TABLE, BOX])
    side = GeometryClearance(panda.model, pairs)
    rng = np.random.default_rng(seed)
    gaps = []
    for path, end in _stops(panda, rng, 10):
        fine, dense = _dense(panda, path, end)
        truth = min(solid_distances(panda, [TABLE, BOX], dense, np.zeros(len(fine))))
        for samples in (2, 5):  # the ends alone: the bound between them does the work
            s = np.linspace(0.0, end, samples)
            Q = np.array([path.state(panda.model, x)[0] for x in s])
            bound = side.along(path, s, Q, lambda x: 0.0 * x, -np.inf)
            assert bound <= truth + 1e-9
        if truth < 0.1:  # computed at the samples, not only from the start's balls
            gaps.append(truth - bound)
    assert gaps and np.median(gaps) < 0.05  # and not a bound that says nothing


def test_the_self_pairs_bound_holds_between_the_samples(panda):
    pairs = CollisionPairs(panda, [TABLE], self_collision=True)
    side = GeometryClearance(panda.model, pairs)
    own = np.flatnonzero(side.own)
    assert len(own) >= 5
    g, request = pairs.geometry, pairs.request
    data = panda.model.createData()
    rng = np.random.default_rng(7)
    checked = 0
    for path, end in _stops(panda, rng, 10):
        s = np.linspace(0.0, end, 2)
        Q = np.array([path.state(panda.model, x)[0] for x in s])
        _, dense = _dense(panda, path, end, 150)
        truth = np.inf
        for q in dense:
            pin.forwardKinematics(panda.model, data, q)
            R, p = g.placed(data)
            for k in own:
                i, j = int(side.first[k]), int(side.second[k])
                Ti, Tj = coal.Transform3s(R[i], p[i]), coal.Transform3s(R[j], p[j])
                d = coal.distance(g.shapes[i], Ti, g.shapes[j], Tj, request, coal.DistanceResult())
                truth = min(truth, d)
        bound = side.along(path, s, Q, lambda x: 0.0 * x, -np.inf)
        assert bound <= truth + 1e-9
        checked += truth < 0.1
    assert checked >= 2


def test_a_moving_box_is_taken_where_it_will_be(panda):
    moving = Box(
        (0.5, 0.0, 0.15), (0.35, 0.45, 0.02), motion=Ramp((0, 0, 0), (0, 0, 0.6), 0.0, 1.0)
    )
    pairs = CollisionPairs(panda, [moving])
    side = GeometryClearance(panda.model, pairs)
    assert side.moving
    rng = np.random.default_rng(11)
    near = 0
    for path, end in _stops(panda, rng, 8):
        s = np.linspace(0.0, end, 2)
        Q = np.array([path.state(panda.model, x)[0] for x in s])
        bound = side.along(path, s, Q, lambda x: 0.3 + 2.0 * x, -np.inf)
        fine, dense = _dense(panda, path, end, 150)
        truth = min(solid_distances(panda, [moving], dense, 0.3 + 2.0 * fine))
        assert bound <= truth + 1e-9
        near += truth < 0.1
    assert near >= 2


def test_a_stop_that_dips_toward_a_slab_between_its_samples_is_bounded_to_second_order(panda):
    """The elbow swings the hand through its lowest point, 4.3 mm over a slab, between samples
    5 cm and 3 cm above it: the planes' bound with its sag stays below the truth, and is tight
    enough to show the stop clear of the slab (a first-order bound, the hand's travel, is not:
    38 mm below the truth with 17 samples)."""
    slab = Box((0.3, 0.0, -0.091), (1.0, 1.0, 0.05), name="slab")
    side = GeometryClearance(panda.model, CollisionPairs(panda, [slab]))
    q = np.array([0, 0.8, 0, -2.0, 0, 1.5, 0.8, 0.02, 0.02])[: panda.model.nq]
    v = np.zeros(panda.model.nv)
    v[3] = -3.0
    path = JointPath.quadratic(q, v, -v / 0.6)
    fine, dense = _dense(panda, path, 0.6, 400)
    truth = np.array(solid_distances(panda, [slab], dense, np.zeros(len(fine))))
    assert 0.003 < truth.min() < min(truth[0], truth[-1]) - 0.02  # a dip, between the ends
    bounds = []
    for K in (2, 5, 17):
        s = np.linspace(0.0, 0.6, K)
        Q = np.array([path.state(panda.model, x)[0] for x in s])
        bounds.append(side.along(path, s, Q, lambda x: 0.0 * x, -np.inf))
        assert bounds[-1] <= truth.min() + 1e-9
    assert bounds[0] < bounds[1] < bounds[2] and truth.min() - bounds[2] < 0.003
    s = np.linspace(0.0, 0.6, 5)
    Q = np.array([path.state(panda.model, x)[0] for x in s])
    shown = side.along(path, s, Q, lambda x: 0.0 * x, 0.0)  # halved down to the floor
    assert 0.0 <= shown <= truth.min() + 1e-9
    assert side.along(path, s, Q, lambda x: 0.0 * x, truth.min() + 1e-4) < truth.min() + 1e-4
