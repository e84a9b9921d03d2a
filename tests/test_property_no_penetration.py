"""Property: no checked point ever goes past a wall by more than 0.05 mm, and no NaN.

Hypothesis draws (derandomized, so every run of ``make test`` checks the same cases) a start
state that is clear of the wall and can brake in time, a wall of random normal and offset, and a
reachable reference that is often behind the wall: held still, or a straight move, or a jump
straight through the wall in one tick. 100 cases on the planar arm, 70 on the CRS arm and 30 on
the Panda: 200 closed-loop runs of 0.2 s at 1 ms on the Pinocchio plant, for the look-ahead
``LocalAvoidance`` and again for the single-step ``ReactiveAvoidance``, and the planar arm's
held cases for ``HorizonAvoidance`` (the look-ahead QP alone, solved every tick: with moving and
jumping references this property found cases where it penetrates, pinned below as strict
xfails; ``LocalAvoidance``, whose tick keeps its own hard rows, holds the wall on them). Start
and target configurations of the thesis arms keep |sin q_elbow| >= 0.3, away from the stretched
and folded singularities, where the torque limits leave the tool almost no acceleration along
the arm.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import JumpReference
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
from avoidance import Point, PointSet, Wall
from avoidance.paths import Hold, Line
from controllers import HorizonAvoidance, LocalAvoidance, ReactiveAvoidance, simulate
from controllers.experiments.metrics import point_clearances

PENETRATION = 0.05e-3  # m
_KINDS = ("hold", "line", "jump")  # the references drawn: held, a straight move, a jump
DURATION = 0.2  # s

POINTS = {
    "planar_2link": [Point("tool"), Point("link2")],
    "crs_3dof": [Point("tool"), Point("elbow")],
    "panda": [Point("panda_hand_tcp"), Point("panda_link4"), Point("panda_link6")],
}


@functools.cache
def _robot(name: str) -> robots.Robot:
    return robots.load(name)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _case(name: str, data: st.DataObject, kinds: tuple[str, ...] = _KINDS):
    robot = _robot(name)
    seed = data.draw(st.integers(0, 2**32 - 1), label="seed")
    rng = np.random.default_rng(seed)
    pts = PointSet(robot, POINTS[name])
    # start and target configurations away from the elbow singularities (stretched or folded:
    # there the torque limits leave the tool almost no acceleration along the arm, and no
    # controller can promise to brake), a modest start velocity

    def regular() -> np.ndarray:
        while True:
            q = robot.random_configuration(rng)
            if name == "panda" or abs(np.sin(q[-1])) >= 0.3:
                return q

    q0 = regular()
    v0 = rng.uniform(-1.0, 1.0, robot.nv)
    # a wall: random normal (in the plane for the planar arm), offset leaving every checked
    # point clear by 2-8 cm plus the braking distance of its start speed at 30 m/s^2
    normal = rng.normal(size=3)
    if name == "planar_2link":
        normal[2] = 0.0
    normal = _unit(normal)
    P, J = pts.compute(q0)
    speed_in = np.maximum(-(np.einsum("c,mcn,n->m", normal, J, v0)), 0.0)
    clearance = rng.uniform(0.02, 0.08) + speed_in**2 / 60.0
    offset = float(np.min(P @ normal - clearance))
    wall = Wall(normal, offset)
    # a reachable reference, often behind the wall
    target = pts.positions_at(regular())[0]
    start = P[0].copy()
    kind = data.draw(st.sampled_from(kinds), label="reference")
    if kind == "hold":
        reference = Hold(target, DURATION)
    elif kind == "line":
        reference = Line(start, target, rng.uniform(0.05, 0.3))
    else:  # on the start point for 50 ms, then straight through the wall in one tick
        reference = JumpReference(start, target, 0.05, DURATION)
    return robot, q0, v0, wall, reference


def _check(
    name: str, data: st.DataObject, form: type = LocalAvoidance, kinds: tuple[str, ...] = _KINDS
) -> None:
    robot, q0, v0, wall, reference = _case(name, data, kinds)
    ctl = form(robot, obstacles=[wall], points=POINTS[name], kp=100.0, reference=reference)
    res = simulate(robot, ctl, duration=DURATION, q0=q0, v0=v0)  # raises on NaN
    assert np.all(np.isfinite(res.tau))
    clear = point_clearances(robot, res.q, [wall], POINTS[name])
    assert clear.min() >= -PENETRATION, (
        f"penetration {-clear.min() * 1e3:.4f} mm; fallbacks {ctl.failures}"
    )
    assert ctl.ticks == len(res.t)


def _settings(n: int) -> settings:
    return settings(
        max_examples=n,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )


@_settings(100)
@given(data=st.data())
def test_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data)


# HorizonAvoidance (the look-ahead QP solved every tick, 0.1's LocalAvoidance) on the planar
# arm: held references only. Moving and jumping references have counterexamples (below).
@_settings(100)
@given(data=st.data())
def test_horizon_form_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data, HorizonAvoidance, kinds=("hold",))


class _Fixed:
    """Replays fixed draws in place of hypothesis's ``data``."""

    def __init__(self, *values):
        self.values = list(values)

    def draw(self, strategy, label=None):
        return self.values.pop(0)


# Found by the property when it drew every kind of reference for the look-ahead QP solved every
# tick: it hits OSQP's iteration cap for tens of ticks (the folded or fast-moving planar arm),
# the previous-plan fallback carries the arm on, and the relaxed fallback then lets it into the
# wall. LocalAvoidance, whose tick holds its own hard rows on the measured state whatever the
# plan, and the single-step form hold the wall on the same cases.
_COUNTEREXAMPLES = [(171, "line"), (5497, "jump")]
# 652/line went 39 mm in at 0.1; it keeps clear now (0.010 mm), by round-off, not by a fix: the
# QPs agree with 0.1's to 1e-13 until tick 36, where OSQP hits its iteration cap and the two
# runs part. It stays here as an ordinary test of a hard case.
_HARD = [(652, "line")]


@pytest.mark.parametrize(("seed", "kind"), _COUNTEREXAMPLES + _HARD)
def test_local_avoidance_holds_the_wall_on_those_cases(seed, kind):
    _check("planar_2link", _Fixed(seed, kind))


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="known: the horizon form penetrates")
@pytest.mark.parametrize(("seed", "kind"), _COUNTEREXAMPLES)
def test_horizon_form_counterexamples(seed, kind):
    _check("planar_2link", _Fixed(seed, kind), HorizonAvoidance)


@pytest.mark.parametrize(("seed", "kind"), _HARD)
def test_horizon_form_on_a_hard_case(seed, kind):
    _check("planar_2link", _Fixed(seed, kind), HorizonAvoidance)


@pytest.mark.parametrize(("seed", "kind"), _COUNTEREXAMPLES + _HARD)
def test_the_reactive_form_holds_the_wall_on_those_cases(seed, kind):
    _check("planar_2link", _Fixed(seed, kind), ReactiveAvoidance)


@_settings(70)
@given(data=st.data())
def test_crs_arm_never_enters_the_wall(data):
    _check("crs_3dof", data)


@_settings(30)
@given(data=st.data())
def test_panda_never_enters_the_wall(data):
    _check("panda", data)


# the single-step reactive form, on the same cases (it has no look-ahead: only its barrier and
# next-tick rows stand between the point and the wall)
@_settings(100)
@given(data=st.data())
def test_reactive_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data, ReactiveAvoidance)


@_settings(70)
@given(data=st.data())
def test_reactive_crs_arm_never_enters_the_wall(data):
    _check("crs_3dof", data, ReactiveAvoidance)


@_settings(30)
@given(data=st.data())
def test_reactive_panda_never_enters_the_wall(data):
    _check("panda", data, ReactiveAvoidance)
