"""The look-ahead plan's collision-geometry slots (``controllers.online.horizon.geometry``).

Oracles: an independent :class:`~avoidance.collision.CapsulePairs` at the knots' configurations
(each distance and row), a brute-force choice of the nearest groups, and the planned knots'
capsule distances recomputed from the plan's joint displacements.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import robots
from avoidance import Box
from avoidance.collision import CapsulePairs
from controllers import LocalAvoidance, LocalSettings
from controllers.online.horizon.geometry import PlanGeometry
from controllers.online.horizon.qp import HorizonAvoidance

SAFETY = 0.005  # m


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _box_under_the_hand(panda, gap: float) -> Box:
    """A 10 cm box ``gap`` (m) under the Panda's hand and fingers at ``q0``."""
    free = CapsulePairs(panda, [])
    free.terms(panda.q0, np.zeros(7))
    hand = [i for i, c in enumerate(free.capsules) if "hand" in c.name or "finger" in c.name]
    low = (free.ends[hand, :, 2] - free.radii[hand, None]).min()
    x0 = panda.ee_position(panda.q0)
    return Box((x0[0], x0[1], low - gap - 0.02), (0.05, 0.05, 0.02))


def test_each_knots_terms_are_the_capsules_and_the_slots_the_nearest_groups(panda):
    box = _box_under_the_hand(panda, 0.02)
    knots = 4
    slots = PlanGeometry(panda, [box], "capsules", True, 5, knots)
    oracle = CapsulePairs(panda, [box], self_collision=True, reach=np.inf)
    rng = np.random.default_rng(0)
    v = rng.normal(scale=0.3, size=7)
    qs = [panda.q0 + rng.normal(scale=0.1, size=7) for _ in range(knots + 1)]
    data = panda.model.createData()
    for k, q in enumerate(qs):
        pin.computeJointJacobians(panda.model, data, q)
        slots.at(k, q, v, 0.1 * k, data)
        expected = oracle.terms(q, v if k == 0 else np.zeros(7), 0.1 * k)
        np.testing.assert_allclose(slots.d[k], expected.d, atol=1e-12)
        np.testing.assert_allclose(slots.rows[k], expected.rows, atol=1e-12)
        if k == 0:
            np.testing.assert_allclose(slots.d_dot, expected.d_dot, atol=1e-12)
    # brute force: each pair's group (its kept row), each group's nearest member over the knots
    oracle.terms(qs[0], v, 0.0)
    source, target, _ = oracle.merged  # the tick's own rule, at the plan's start
    group = np.arange(oracle.count)
    group[source] = target
    nearest = {g: slots.d[:, group == g].min() for g in np.unique(group)}
    best = sorted(nearest, key=lambda g: (nearest[g], g))[: slots.count]
    assert sorted(slots.choose().tolist()) == sorted(best)


def _knot_clearance(panda, box, plan) -> np.ndarray:
    check = CapsulePairs(panda, [box], reach=np.inf)
    knots = [pin.integrate(panda.model, plan.q0, dq) for dq in plan.dq[1:]]
    return np.array([check.terms(q, np.zeros(7)).d.min() for q in knots])


def test_the_plan_keeps_the_capsules_off_what_the_points_do_not_see(panda):
    """No checked point at all: the blind plan takes the hand 37 mm into the box under it."""
    box = _box_under_the_hand(panda, 0.03)
    x0 = panda.ee_position(panda.q0)
    down = dict(x_ref=x0 - np.array([0.0, 0.0, 0.3]), xd_ref=np.array([0.0, 0.0, -1.0]), t=0.0)
    clearances = {}
    for slots in (0, 8):
        s = LocalSettings(plan_geometry_pairs=slots, safety_distance=SAFETY)
        hz = HorizonAvoidance(
            panda, obstacles=[box], points=[], kp=400.0, settings=s, geometry="capsules"
        )
        plan = hz.plan(panda.q0, np.zeros(7), **down)
        assert plan is not None, hz.diagnostics
        clearances[slots] = _knot_clearance(panda, box, plan)
    assert clearances[0].min() < -0.02  # blind: in
    # linearised about the start for the first plan: within 1.5 mm of the safety distance
    assert clearances[8].min() >= SAFETY - 1.5e-3


def test_the_tick_with_capsules_plans_with_them_and_the_hulls_plan_blind(panda):
    box = _box_under_the_hand(panda, 0.03)
    common = dict(obstacles=[box], points=[], kp=100.0, self_collision=True)
    seeing = LocalAvoidance(panda, **common, geometry="capsules")
    blind = LocalAvoidance(panda, **common, geometry="collision")
    assert seeing.planner.horizon.geometry is not None
    assert blind.planner.horizon.geometry is None  # capsules would ask more than the hulls
    assert seeing.planner.horizon.geometry.pairs.capsules == seeing.tick.collision.capsules
