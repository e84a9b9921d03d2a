"""Property: from any start a plain brake keeps clear, neither on-line form enters an obstacle.

The cases are ``armguard falsify``'s (``controllers.experiments.falsify.case_from``), drawn by
hypothesis as floats in the unit box, not as one integer seed, so that ``target()`` steers the
search toward the wall and a failure shrinks to a small case: the start anywhere inside the
joint limits (stretched and folded poses included) at up to 0.8 of the velocity limits, a wall
facing the tool's start velocity 0-20 mm past where the plain brake comes closest, a reference
through it. Only viable cases run (``assume``): the plain brake from the start keeps clear of
every obstacle, within the joint limits, and comes to rest. Each run is checked for:

- no checked point more than 0.05 mm past any obstacle, the relaxed rung's ticks included;
- every torque sent within the effort limits;
- and, in its own property, a wall that moves toward the arm and stops, the brake kept clear
  of it as it moves; and an arm whose target is on the free side gets there.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from fast import examples
from hypothesis import HealthCheck, assume, given, settings, target
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

import controllers
from avoidance import Point, Wall
from avoidance.motions import Ramp
from avoidance.paths import Hold, Line, Sequence
from avoidance.points import PointSet, point_clearances
from controllers.experiments.falsify import case_from, dimensions
from controllers.online.report import LEVEL
from controllers.scenarios.registry import get

PENETRATION = 0.05e-3  # m
CELLS = {"planar_2link": "fig4_7", "crs_3dof": "fig4_12", "panda": "panda_wall"}


@functools.cache
def _cell(arm: str):
    sc = get(CELLS[arm])
    return sc, sc.load_robot()


def _settings(n: int) -> settings:
    return settings(
        max_examples=examples(n),
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


def _unit_box(arm: str):
    return st.lists(
        st.floats(0.0, 1.0, allow_nan=False),
        min_size=dimensions(_cell(arm)[1]),
        max_size=dimensions(_cell(arm)[1]),
    )


def _run_case(case, form: str):
    robot = case.load_robot()
    res = controllers.run(case, method=form)
    walls, points = list(case.walls), list(case.points) if case.points else None
    clear = point_clearances(robot, res.q, walls, points, res.t).min(axis=(1, 2))
    return robot, res, clear


def _check(arm: str, x: list[float], form: str) -> None:
    sc, _ = _cell(arm)
    case, info = case_from(sc, x)
    assume(case is not None)
    robot, res, clear = _run_case(case, form)
    if currently_in_test_context():
        target(float(-clear.min()), label=f"closest approach, {form} (m, negated)")
    relaxed = res.diagnostics["status"] == LEVEL["relaxed"]
    assert clear.min() >= -PENETRATION, (
        f"{-clear.min() * 1e3:.4f} mm in; the brake keeps {info['brake_clearance'] * 1e3:.2f} mm"
    )
    if relaxed.any():  # the relaxed rung's commands: the states they led to kept clear too
        after = np.flatnonzero(relaxed) + 1
        assert clear[after[after < len(clear)]].min() >= -PENETRATION
    assert np.all(np.abs(res.tau) <= robot.effort_limit * (1.0 + 1e-9))


@_settings(15)
@given(x=_unit_box("planar_2link"))
def test_the_look_ahead_form_keeps_a_fast_planar_arm_out(x):
    _check("planar_2link", x, "local")


@_settings(15)
@given(x=_unit_box("planar_2link"))
def test_the_single_step_form_keeps_a_fast_planar_arm_out(x):
    _check("planar_2link", x, "single-step")


@_settings(10)
@given(x=_unit_box("crs_3dof"))
def test_both_forms_keep_a_fast_crs_arm_out(x):
    _check("crs_3dof", x, "local")
    _check("crs_3dof", x, "single-step")


@_settings(2)
@given(x=_unit_box("panda"))
def test_both_forms_keep_a_fast_panda_out(x):
    _check("panda", x, "local")
    _check("panda", x, "single-step")


def _moving(case, robot, advance: float, until: float):
    """The case's wall advancing ``advance`` m toward the arm over ``[0, until]`` s, then still,
    placed so that the plain brake keeps the margin it kept of the still wall."""
    wall = case.walls[-1]
    brake = controllers.run(dataclasses.replace(case, walls=case.walls[:-1]), method="plain-brake")
    pts = PointSet(robot, list(case.points) if case.points else None)
    d = np.array([(pts.positions_at(q) @ wall.normal - pts.radii).min() for q in brake.q])
    move = Ramp(0.0, advance, 0.0, until)
    ahead = np.array([float(move(t)) for t in brake.t])
    margin = float((d - wall.offset).min())  # what the brake kept of the still wall
    offset0 = float((d - ahead).min()) - margin
    moving = Wall(wall.normal, lambda t: offset0 + float(move(t)), name="advancing wall")
    return dataclasses.replace(case, walls=(*case.walls[:-1], moving))


@_settings(8)
@given(x=_unit_box("planar_2link"), advance=st.floats(0.0, 0.03), until=st.floats(0.05, 0.3))
def test_both_forms_keep_out_of_a_wall_that_advances_then_stops(x, advance, until):
    sc, robot = _cell("planar_2link")
    case, _ = case_from(sc, x)
    assume(case is not None)
    case = _moving(case, robot, advance, until)
    for form in ("local", "single-step"):
        _, _, clear = _run_case(case, form)
        assert clear.min() >= -PENETRATION, f"{form}: {-clear.min() * 1e3:.4f} mm in"


@_settings(6)
@given(
    u=st.lists(st.floats(0.05, 0.95), min_size=2, max_size=2),
    angle=st.floats(0.0, 2 * np.pi),
    gap=st.floats(0.005, 0.02),
    room=st.floats(0.02, 0.08),
)
def test_an_arm_whose_target_is_on_the_free_side_gets_there(u, angle, gap, room):
    """Started at rest, the reference on the free side ``gap`` short of a wall ``room`` past the
    tool: the gate's stops must not hold the arm back from it."""
    sc, robot = _cell("planar_2link")
    lo, hi = robot.lower_position_limit, robot.upper_position_limit
    q0 = lo + np.array(u) * (hi - lo)
    assume(abs(np.sin(q0[1])) > 0.2)  # the elbow bent: the tool can move along the normal
    x0 = robot.ee_position(q0)
    n = np.array([np.cos(angle), np.sin(angle), 0.0])
    wall = Wall(n, float(x0 @ n) - room)
    target_point = x0 - n * (room - gap)
    assume(np.linalg.norm(target_point[:2]) < 1.9)  # within reach
    case = dataclasses.replace(
        sc,
        q0=tuple(q0),
        v0=None,
        hold=0.0,
        walls=(wall,),
        points=(Point("tool"),),
        path=Sequence([Line(x0, target_point, 0.3), Hold(target_point, 0.7)]),
    )
    for form in ("local", "single-step"):
        res = controllers.run(case, method=form)
        assert res.metrics["max_penetration"] <= PENETRATION
        error = np.linalg.norm(res.ee[-1] - target_point)
        assert error < 3e-3, f"{form}: {error * 1e3:.2f} mm short of the target"
