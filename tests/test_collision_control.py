"""The on-line controllers with the robot's collision geometry (``geometry=``).

Oracles: :class:`~avoidance.collision.CollisionPairs` (whose terms ``tests/test_collision.py``
checks against finite differences of coal's distance) for what the tick's QP is filled with,
and Pinocchio's own ``computeDistances`` over the URDF's collision geometry and the obstacle,
from the recorded joint positions, for the closed loop.
"""

from __future__ import annotations

import functools

import coal
import numpy as np
import pinocchio as pin
import pytest

import robots
from avoidance import Box, InvalidParameter, Line
from avoidance.collision import CollisionPairs
from controllers import LocalAvoidance, SingleStepAvoidance, SingleStepSettings, simulate

TABLE = Box((0.5, 0.0, 0.2), (0.3, 0.4, 0.02), name="table")


@functools.cache
def _panda() -> robots.Robot:
    return robots.load("panda")


def _start() -> np.ndarray:
    q = pin.neutral(_panda().model)
    q[3], q[5] = -1.5, 1.5
    return q


def _down_through_the_table(duration: float) -> Line:
    """The tool straight down 0.5 m, through the table's top (at 0.22 m), in ``duration`` s."""
    x0 = _panda().frame_position(_start(), "panda_hand_tcp")
    return Line(x0, x0 + np.array([0.0, 0.1, -0.5]), duration)


def _pinocchio_distances(q_rows: np.ndarray) -> np.ndarray:
    """The smallest distance (m) of every URDF collision geometry to the table, per row of
    ``q_rows``, from Pinocchio's computeDistances (the table added as a geometry)."""
    panda = _panda()
    gm = panda.collision_model.copy()
    box = coal.Box(*(2 * TABLE.half_extents))
    table = gm.addGeometryObject(
        pin.GeometryObject("table", 0, pin.SE3(np.eye(3), TABLE.center), box)
    )
    for g in range(gm.ngeoms - 1):
        if gm.geometryObjects[g].parentJoint != 0:
            gm.addCollisionPair(pin.CollisionPair(g, table))
    data, gdata = panda.model.createData(), gm.createData()
    out = []
    for q in q_rows:
        pin.computeDistances(panda.model, data, gm, gdata, q)
        out.append(min(r.min_distance for r in gdata.distanceResults))
    return np.array(out)


def test_the_tick_is_filled_with_the_collision_pairs_terms():
    panda = _panda()
    ctl = SingleStepAvoidance(
        panda, obstacles=[TABLE], points=[], kp=100.0, geometry="collision", self_collision=True
    )
    oracle = CollisionPairs(
        panda,
        [TABLE],
        self_collision=True,
        reach=ctl.s.activation_distance,
        look_ahead=ctl.s.activation_time,
    )
    rng = np.random.default_rng(0)
    for k in range(3):
        q, v = _start() + rng.normal(scale=0.1, size=7), rng.normal(scale=0.5, size=7)
        ctl.torque(q, v, np.zeros(3), np.zeros(3), np.zeros(3), t=0.1 * k)
        terms, fill = oracle.terms(q, v, 0.1 * k), ctl.fill
        np.testing.assert_allclose(fill.d, terms.d, atol=1e-12)
        np.testing.assert_allclose(fill.gJ, terms.rows, atol=1e-12)
        np.testing.assert_allclose(fill.dd, terms.d_dot, atol=1e-12)
        np.testing.assert_allclose(fill.ddd, terms.d_ddot0, atol=1e-12)
    assert ctl.n_pairs == oracle.count
    assert ctl.row_name(0) == f"distance[{oracle.labels()[0]}]"


@pytest.mark.parametrize("form", ["single-step", "local", "local capsules"])
def test_the_arm_and_hand_stay_off_the_table(form):
    """The tool led 0.5 m down through a table at 0.25 m/s: no URDF geometry goes in.

    With capsules, the look-ahead form's plan holds them too (its slots, DAQP where OSQP
    stalls pressed on the table): no fallback tick.
    """
    panda, reference = _panda(), _down_through_the_table(2.0)
    common = dict(obstacles=[TABLE], points=[], kp=100.0, reference=reference)
    common.update(geometry="collision", self_collision=True)
    if form == "single-step":
        ctl = SingleStepAvoidance(
            panda, **common, settings=SingleStepSettings(safety_distance=0.005)
        )
        floor = 0.005 - 1e-3  # measured 4.61 mm: the faceted hulls' closest points jump
    else:
        if form == "local capsules":
            common["geometry"] = "capsules"
        ctl = LocalAvoidance(panda, **common)
        floor = -0.05e-3
    res = simulate(panda, ctl, duration=2.3, q0=_start(), v0=np.zeros(7))
    assert np.all(np.isfinite(res.tau))
    closest = _pinocchio_distances(res.q[::5]).min()
    assert closest >= floor, f"{closest * 1e3:.3f} mm; fallbacks {ctl.failures}"
    if form == "local capsules":
        assert ctl.failures["relaxed"] == ctl.failures["brake"] == 0, ctl.failures


def test_without_the_geometry_the_hand_goes_into_the_table():
    """The same motion with the tool point only: the case above is not one that holds anyway."""
    panda, reference = _panda(), _down_through_the_table(2.0)
    blind = SingleStepAvoidance(panda, obstacles=[TABLE], kp=100.0, reference=reference)
    res = simulate(panda, blind, duration=2.3, q0=_start(), v0=np.zeros(7))
    assert _pinocchio_distances(res.q[::20]).min() < -0.01


def test_bad_geometry_arguments_are_named():
    panda = _panda()
    with pytest.raises(InvalidParameter) as err:
        SingleStepAvoidance(panda, obstacles=[TABLE], kp=100.0, self_collision=True)
    assert err.value.name == "self_collision"
    with pytest.raises(InvalidParameter) as err:
        SingleStepAvoidance(panda, obstacles=[TABLE], kp=100.0, geometry=["no such link"])
    assert err.value.name == "geometry"
