"""Property: no checked point ever goes past a wall by more than 0.05 mm, and no NaN.

Hypothesis draws (derandomized, so every run of ``make test`` checks the same cases) a start
state that is clear of the wall and can brake in time, a wall of random normal and offset, and a
reachable reference that is often behind the wall: held still, or a straight move, or a jump
straight through the wall in one tick. 40 cases on the planar arm, 30 on the CRS arm and 12 on
the Panda (the cases of ``tests/test_property_adversarial.py``, drawn as floats from anywhere in
the joint limits at speed, are the harder ones now): closed-loop runs of 0.2 s at 1 ms on the
Pinocchio plant, for the look-ahead ``LocalAvoidance`` and again for the single-step
``SingleStepAvoidance``, and 25 of the planar arm's held and jumping cases for
``HorizonAvoidance`` (the look-ahead QP alone, solved every tick; on straight moves it goes in
where its QP stalls, the cases below). The three cases the property once found where the
look-ahead QP went into the wall are ordinary tests below, for every form. Start and target
configurations of the thesis arms keep |sin q_elbow| >= 0.3, away from the stretched
and folded singularities, where the torque limits leave the tool almost no acceleration along
the arm.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import JumpReference
from fast import examples
from hypothesis import HealthCheck, given, settings, target
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

import robots
from avoidance import Point, PointSet, Wall
from avoidance.paths import Hold, Line
from controllers import (
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    SingleStepSettings,
    simulate,
)
from controllers.experiments.metrics import point_clearances
from controllers.online.horizon.qp import HorizonAvoidance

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


def _steered_normal(toward: np.ndarray, seed: int, planar: bool) -> np.ndarray:
    """A unit normal near ``toward`` (the start seen from the target), tilted at random."""
    tilt = np.random.default_rng([seed, 1]).normal(scale=0.3, size=3)
    n = _unit(toward) + tilt
    if planar:
        n[2] = 0.0
    return _unit(n)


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
    margin = rng.uniform(0.02, 0.08)
    offset = float(np.min(P @ normal - margin - speed_in**2 / 60.0))
    wall = Wall(normal, offset)
    # a reachable reference, often behind the wall
    target = pts.positions_at(regular())[0]
    start = P[0].copy()
    kind = data.draw(st.sampled_from(kinds), label="reference")
    if data.draw(st.integers(0, 4), label="steer") > 0:
        # 4 cases in 5: the wall turned to face the start from the target, so that the
        # reference leads the tool at the wall (the same clearance at the start)
        normal = _steered_normal(start - target, seed, name == "planar_2link")
        speed_in = np.maximum(-(np.einsum("c,mcn,n->m", normal, J, v0)), 0.0)
        wall = Wall(normal, float(np.min(P @ normal - margin - speed_in**2 / 60.0)))
    if kind == "hold":
        reference = Hold(target, DURATION)
    elif kind == "line":
        reference = Line(start, target, rng.uniform(0.05, 0.3))
    else:  # on the start point for 50 ms, then straight through the wall in one tick
        reference = JumpReference(start, target, 0.05, DURATION)
    return robot, q0, v0, wall, reference


def _check(
    name: str,
    data: st.DataObject,
    form: type = LocalAvoidance,
    kinds: tuple[str, ...] = _KINDS,
    plant: str = "exact",
    targeted: bool = True,
) -> None:
    robot, q0, v0, wall, reference = _case(name, data, kinds)
    settings = {}
    if plant == "mismatch" and form in (LocalAvoidance, SingleStepAvoidance):
        # the gate's stops counted for a plant up to 20 % heavier (the mismatched plant's)
        kind = LocalSettings if form is LocalAvoidance else SingleStepSettings
        settings = dict(settings=kind(stop_model_error=0.2))
    points = POINTS[name]
    ctl = form(robot, obstacles=[wall], points=points, kp=100.0, reference=reference, **settings)
    res = simulate(robot, ctl, duration=DURATION, q0=q0, v0=v0, plant=plant)  # raises on NaN
    assert np.all(np.isfinite(res.tau))
    clear = point_clearances(robot, res.q, [wall], POINTS[name])
    if targeted and currently_in_test_context():  # steer the search toward the wall
        target(float(-clear.min()), label="closest approach (m, negated)")
    assert clear.min() >= -PENETRATION, (
        f"penetration {-clear.min() * 1e3:.4f} mm; fallbacks {ctl.failures}"
    )
    assert ctl.ticks == len(res.t)


def _settings(n: int) -> settings:
    return settings(
        max_examples=examples(n),
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )


@_settings(40)
@given(data=st.data())
def test_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data)


# HorizonAvoidance (the look-ahead QP solved every tick, 0.1's LocalAvoidance) on the planar
# arm: held and jumping references, the walls steered but the search not targeted at the wall.
# On straight moves this form goes in where its QP stalls (131073/line and 1/line/1 below).
# 12 cases: the superseded form, 1.6 ms a tick and no safety gate, its slowest test (160 s at
# 100 cases, 36 s at 25)
@_settings(12)
@given(data=st.data())
def test_horizon_form_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data, HorizonAvoidance, kinds=("hold", "jump"), targeted=False)


def test_the_look_ahead_form_holds_where_the_horizon_form_goes_in():
    """131073/line: the horizon QP at its iteration cap, its inaccurate answers accepted, carries
    the arm back at the wall at 1.7 m/s, faster than its single-step rung can stop (3.2 mm in on
    an Intel Xeon, 6.9 mm on an AMD EPYC; 5.4 mm before the braking rows took their
    deceleration from the torque limits). ``LocalAvoidance``, whose every tick is the
    single-step QP, holds it."""
    _check("planar_2link", _Fixed(131073, "line", 0), LocalAvoidance)
    with pytest.raises(AssertionError, match="penetration"):
        _check("planar_2link", _Fixed(131073, "line", 0), HorizonAvoidance)


# Found by the horizon form's property on an AMD EPYC (where its QP's arithmetic differs in the
# last bits from the Intel Xeon's that passed it): the horizon QP's answers, accepted after
# 2,900-4,000 iterations, take the tool at the wall at 1.3 m/s and the rung's own QP then has
# no feasible brake (0.23 mm in). The look-ahead form holds both cases, with its plans every 10
# ticks or, as the horizon form plans, every tick from the state measured then: the horizon's
# plan through the single-step QP's hard rows every tick.
@pytest.mark.parametrize("case", [(131073, "line", 0), (1, "line", 1)])
def test_the_look_ahead_form_holds_the_horizon_forms_cases_planning_every_tick(case):
    def every_tick(*args, **kwargs):
        settings = LocalSettings(plan_latency=0, replan_ticks=1)
        return LocalAvoidance(*args, **kwargs, settings=settings)

    _check("planar_2link", _Fixed(*case), LocalAvoidance)
    _check("planar_2link", _Fixed(*case), every_tick)


class _Fixed:
    """Replays fixed draws in place of hypothesis's ``data``."""

    def __init__(self, *values):
        self.values = list(values)

    def draw(self, strategy, label=None):
        return self.values.pop(0)


# Found by the property when it drew every kind of reference for the look-ahead QP solved every
# tick (0.1's LocalAvoidance: 39, 18 and 2.9 mm into the wall): OSQP hits its iteration cap for
# tens of ticks (the folded or fast-moving planar arm), the previous-plan fallback carried the
# arm on with a plan made for another state, and the relaxed fallback then let it in. The
# look-ahead QP's ladder now tries the single-step QP on the measured state first
# ("single-step"), and LocalAvoidance's tick is that QP: every form holds the wall on them.
_COUNTEREXAMPLES = [(652, "line"), (171, "line"), (5497, "jump")]
_FORMS = {"local": LocalAvoidance, "horizon": HorizonAvoidance, "single-step": SingleStepAvoidance}


@pytest.mark.parametrize("form", sorted(_FORMS))
@pytest.mark.parametrize(("seed", "kind"), _COUNTEREXAMPLES)
def test_every_form_holds_the_wall_on_the_counterexamples(seed, kind, form):
    _check("planar_2link", _Fixed(seed, kind, 0), _FORMS[form])


# Found by the property on the look-ahead QP when its single-step rung tracked the reference
# (not the plan): the arm folds at its joint-velocity limit and the single-step form's braking
# row (5 m/s^2) asks more than the torque limits give there. The rung tracks the plan now.
# LocalAvoidance keeps 12.7 mm here. The single-step form went 21 mm in on its rows alone; its
# safety gate holds it now (it fails with verified_stop=False). HorizonAvoidance, whose own QP
# takes the tool to 1.6 mm of the wall at 0.43 m/s with the base at its speed limit, goes
# 0.08 mm in since the braking rows count only on what the arm can give with that joint at its
# limit (31.7 m/s^2 at the first relaxed tick): a straight move where its QP lets the arm in
# (README's known limits; it has no gate).
@pytest.mark.parametrize("form", ["local", "single-step"])
def test_both_forms_hold_the_wall_on_a_folding_arm(form):
    _check("planar_2link", _Fixed(53737, "line", 0), _FORMS[form])


def test_the_single_step_form_goes_in_on_the_folding_arm_without_its_gate():
    def rows_only(*args, **kwargs):
        return SingleStepAvoidance(
            *args, **kwargs, settings=SingleStepSettings(verified_stop=False)
        )

    with pytest.raises(AssertionError, match="penetration"):
        _check("planar_2link", _Fixed(53737, "line", 0), rows_only)


def test_without_the_single_step_rung_the_counterexample_goes_in():
    """The rung is what holds the wall: the old ladder (qp, previous, relaxed) still fails."""

    def old_ladder(*args, **kwargs):
        return HorizonAvoidance(*args, **kwargs, single_step=False)

    with pytest.raises(AssertionError, match="penetration"):
        _check("planar_2link", _Fixed(171, "line", 0), old_ladder)


# Found by targeted searches on the mismatched plant (other hypothesis seeds): the CRS elbow
# brakes late on a plant 20 % heavier than the model, 0.23 and 0.10 mm in, when the tick counted
# on all of the torque limits' deceleration (braking_share 1.0) at the state it was in, where the
# arm was moving into poses that give less. The tick now counts on 0.8 of what falls to by the
# end of the stop (formulas.braking_along_stop). The last five, from a search of 150 random
# draws per form beyond the suite's: with the observer at 50 rad/s the look-ahead form went 9.5,
# 0.69 and 0.17 mm in (the arm at its joint speed limits, where 0.5 N m s/rad of friction takes
# half of a 5-6 N m joint's torque, followed 20 ms late) and the single-step form 0.063 mm; at
# 150 rad/s (the default) both hold. 2852003033/line/2 then still went 0.69 mm in: the shoulder
# and elbow at their position limits, the braking row counted on what the torque limits alone
# give (38.6 m/s^2, the base alone giving 9); with the joint rows in its program it holds.
@pytest.mark.parametrize(
    ("case", "form"),
    [
        ((5729054, "line", 1), "local"),
        ((5904, "hold", 0), "local"),
        ((3503732972, "line", 0), "local"),
        ((2344944320, "line", 1), "local"),
        ((5952, "line", 0), "local"),
        ((2852003033, "line", 2), "local"),
        ((1940374772, "line", 3), "single-step"),
    ],
)
def test_the_elbow_brakes_in_time_on_a_heavier_plant(case, form):
    _check("crs_3dof", _Fixed(*case), _FORMS[form], plant="mismatch")


@_settings(30)
@given(data=st.data())
def test_crs_arm_never_enters_the_wall(data):
    _check("crs_3dof", data)


@_settings(12)
@given(data=st.data())
def test_panda_never_enters_the_wall(data):
    _check("panda", data)


# the single-step form, on the same cases (it has no look-ahead: only its barrier and
# next-tick rows stand between the point and the wall)
@_settings(40)
@given(data=st.data())
def test_single_step_planar_arm_never_enters_the_wall(data):
    _check("planar_2link", data, SingleStepAvoidance)


@_settings(30)
@given(data=st.data())
def test_single_step_crs_arm_never_enters_the_wall(data):
    _check("crs_3dof", data, SingleStepAvoidance)


@_settings(12)
@given(data=st.data())
def test_single_step_panda_never_enters_the_wall(data):
    _check("panda", data, SingleStepAvoidance)


# the same property on a plant that is not the model (20 % heavier, 0.5 N m s/rad of joint
# damping, the state one tick late): a smaller set, both forms
@pytest.mark.parametrize("form", ["local", "single-step"])
@pytest.mark.parametrize(("arm", "cases"), [("planar_2link", 40), ("crs_3dof", 25), ("panda", 10)])
def test_no_penetration_on_a_mismatched_plant(arm, cases, form):
    @_settings(cases)
    @given(data=st.data())
    def prop(data):
        _check(arm, data, _FORMS[form], plant="mismatch")

    prop()


# Issue 33's adversarial cases: a start from which a plain brake (computed torque a = -60 v,
# clipped at the torque limits) keeps clear, the wall placed a margin beyond where that brake
# comes closest, and a straight reference 5 cm behind the wall in 0.15 s. On the rows alone
# both forms went "relaxed" and through the wall; with the safety gate every command is part of
# a verified stop. The first case is the issue's own; the issue gives no wall normal for the
# second (nearly stretched), so its normal is one a scan found taking both rows-only forms
# 58-59 mm in; the third is a CRS case (the rows alone keep 0.13 mm) that a random search found
# taking the look-ahead form 3.4 mm in while the gate sampled a plan's stop too sparsely for its
# torque (the stop ended between two samples, the backup then clipped at the base's 5 N m).
_ISSUE_CASES = {  # arm, q0 (rad), v0 (rad/s), wall normal, brake margin (m), reference time (s)
    "planar regular": ("planar_2link", (2.004, 0.961), (3.7, 5.54), (-0.531, 0.848, 0), 14.8e-3,
                       0.15),
    "planar stretched": ("planar_2link", (-1.38, -0.093), (5.84, 5.61), (-0.259, -0.966, 0),
                         19.4e-3, 0.15),
    "crs fast elbow": (
        "crs_3dof",
        (-2.1347572561981796, 0.45383130469519184, -0.7290922997838258),
        (-1.7328146730193406, 1.826264999293024, 4.621418279869747),
        (0.4741513877934176, -0.7777884430485867, 0.41258405121093983),
        0.006341551205161351,
        0.18563905707930478,
    ),
}  # fmt: skip


def _brake_run(robot: robots.Robot, q0, v0, duration: float = 0.4):
    """The plain brake of issue 33: computed torque ``a = -60 v``, clipped at the limits."""
    import pinocchio as pin

    model, data, limit = robot.model, robot.model.createData(), robot.effort_limit

    def brake(t, q, v):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        return np.clip(M @ (-60.0 * v) + pin.nonLinearEffects(model, data, q, v), -limit, limit)

    return simulate(robot, brake, duration=duration, q0=q0, v0=v0)


def _issue_case(name: str):
    arm, q0, v0, normal, margin, duration = _ISSUE_CASES[name]
    robot = _robot(arm)
    q0, v0 = np.array(q0), np.array(v0)
    brake = _brake_run(robot, q0, v0)
    pts = PointSet(robot, POINTS[arm])
    places = np.array([pts.positions_at(q) for q in brake.q])
    normal = _unit(np.array(normal, dtype=float))
    wall = Wall(normal, float((places @ normal).min()) - margin)
    x0 = robot.ee_position(q0)
    reference = Line(x0, x0 - normal * (x0 @ normal - wall.offset + 0.05), duration)
    return robot, q0, v0, wall, reference, brake


@pytest.mark.parametrize("form", ["local", "single-step"])
@pytest.mark.parametrize("case", sorted(_ISSUE_CASES))
def test_the_issue_s_adversarial_cases_stay_out(case, form):
    robot, q0, v0, wall, reference, brake = _issue_case(case)
    points = POINTS[robot.name]
    # a controller can keep out: the plain brake does, within the joint limits
    assert point_clearances(robot, brake.q, [wall], points).min() >= 0.0
    lo, hi = robot.lower_position_limit, robot.upper_position_limit
    assert np.all((brake.q >= lo) & (brake.q <= hi))
    ctl = _FORMS[form](robot, obstacles=[wall], points=points, kp=100.0, reference=reference)
    res = simulate(robot, ctl, duration=0.4, q0=q0, v0=v0)
    clear = point_clearances(robot, res.q, [wall], points).min()
    assert clear >= -PENETRATION, f"{clear * 1e3:.3f} mm"
    assert np.all(np.abs(res.tau) <= robot.effort_limit * (1.0 + 1e-9))


@pytest.mark.parametrize("case", ["planar regular", "planar stretched"])
def test_the_issue_s_cases_go_in_on_the_rows_alone(case):
    """The same cases without the gate (``verified_stop=False``): both forms go in, the relaxed
    rung taking the arm through the wall (the issue: 228 and 360 mm on the first)."""
    robot, q0, v0, wall, reference, _ = _issue_case(case)
    points = POINTS[robot.name]
    for form, kind in ((SingleStepAvoidance, SingleStepSettings), (LocalAvoidance, LocalSettings)):
        ctl = form(
            robot,
            obstacles=[wall],
            points=points,
            kp=100.0,
            reference=reference,
            settings=kind(verified_stop=False),
        )
        res = simulate(robot, ctl, duration=0.4, q0=q0, v0=v0)
        assert point_clearances(robot, res.q, [wall], points).min() < -0.02
