"""Property: no checked Panda point, and no collision geometry of its URDF, goes into a box or a
capsule by more than 0.05 mm, and no NaN.

Hypothesis draws (derandomized) a start configuration, a solid ahead of the tool (a box of
random size and turn, or a capsule of random axis, 2-8 cm off), and a straight reference through
it; 0.4 s closed-loop at 1 ms on the Pinocchio plant, for both on-line forms. The points'
clearances are recomputed from the recorded joint positions by :mod:`avoidance.shapes`, whose
distances ``tests/test_shapes.py`` checks against coal; the geometry's (the solid 12 cm further
on: the hand is that big) by Pinocchio's own ``computeDistances`` (``tests/coal_oracle.py``),
with a 5 mm safety distance the geometry must mostly keep (at least half of it; all of it, to
0.05 mm, held as capsules, which hold the geometry).
"""

from __future__ import annotations

import functools

import numpy as np
from coal_oracle import solid_distances
from fast import examples
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import robots
from avoidance import Box, Capsule, Line, Point, Swing
from avoidance.collision import CapsulePairs
from controllers import (
    LocalAvoidance,
    LocalSettings,
    SingleStepAvoidance,
    SingleStepSettings,
    simulate,
)
from controllers.experiments.metrics import point_clearances

PENETRATION = 0.05e-3  # m
POINTS = [Point("panda_hand_tcp"), Point("panda_link4"), Point("panda_link6")]
DURATION = 0.4  # s


@functools.cache
def _panda() -> robots.Robot:
    return robots.load("panda")


def _turn(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _shifted(solid, shift: np.ndarray):
    """The box or capsule ``solid`` moved by ``shift`` (m), (3,)."""
    if isinstance(solid, Box):
        return Box(solid.center + shift, solid.half_extents, solid.rotation)
    return Capsule(solid.ends[0] + shift, solid.ends[1] + shift, solid.radius)


def _case(seed: int, kind: str):
    robot, rng = _panda(), np.random.default_rng(seed)
    q0 = robot.random_configuration(rng)
    tool = robot.frame_position(q0, "panda_hand_tcp")
    ahead = rng.normal(size=3)
    ahead /= np.linalg.norm(ahead)
    margin = rng.uniform(0.02, 0.08)
    if kind == "box":
        half = rng.uniform(0.02, 0.12, 3)
        solid = Box(tool, half, _turn(rng))
    else:
        axis = rng.normal(size=3)
        axis -= (axis @ ahead) * ahead  # across the way ahead
        axis *= rng.uniform(0.05, 0.2) / np.linalg.norm(axis)
        solid = Capsule(tool - axis, tool + axis, rng.uniform(0.02, 0.06))
    # slide the solid along the way ahead until the tool is `margin` off it
    depth = -float(solid.distance(tool))
    solid = _shifted(solid, (depth + margin) * ahead)
    reference = Line(tool, tool + (depth + margin + 0.15) * ahead, rng.uniform(0.1, 0.4))
    return robot, q0, solid, reference


def _swinging(solid: Box, seed: int) -> Box:
    """The box ``solid`` swinging about its centre: a random axis, 0.15-0.35 rad, 1.2-2 s."""
    rng = np.random.default_rng(seed + 1)
    swing = Swing(rng.normal(size=3), rng.uniform(0.15, 0.35), rng.uniform(1.2, 2.0))
    return Box(solid.center, solid.half_extents, solid.rotation, turn=swing)


def _check(seed: int, kind: str, form: type) -> None:
    robot, q0, solid, reference = _case(seed, "box" if kind == "swinging box" else kind)
    if kind == "swinging box":
        solid = _swinging(solid, seed)
    start = point_clearances(robot, q0[None], [solid], POINTS)
    assume(start.min() > 0.01)  # every point starts clear
    ctl = form(robot, obstacles=[solid], points=POINTS, kp=100.0, reference=reference)
    res = simulate(robot, ctl, duration=DURATION, q0=q0, v0=np.zeros(robot.nv))
    assert np.all(np.isfinite(res.tau))
    clear = point_clearances(robot, res.q, [solid], POINTS, res.t)
    assert clear.min() >= -PENETRATION, (
        f"{solid!r}: penetration {-clear.min() * 1e3:.4f} mm; fallbacks {ctl.failures}"
    )


_SETTINGS = settings(
    max_examples=examples(8),
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_single_step_form_keeps_the_panda_off_boxes_and_capsules(seed, kind):
    _check(seed, kind, SingleStepAvoidance)


@_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_look_ahead_form_keeps_the_panda_off_boxes_and_capsules(seed, kind):
    _check(seed, kind, LocalAvoidance)


_SWINGING = settings(_SETTINGS, max_examples=examples(5))


@_SWINGING
@given(seed=st.integers(0, 2**32 - 1))
def test_the_single_step_form_keeps_the_panda_off_a_swinging_box(seed):
    _check(seed, "swinging box", SingleStepAvoidance)


@_SWINGING
@given(seed=st.integers(0, 2**32 - 1))
def test_the_look_ahead_form_keeps_the_panda_off_a_swinging_box(seed):
    _check(seed, "swinging box", LocalAvoidance)


SAFETY = 0.005  # m, the geometry family's safety distance
HAND = 0.12  # m: the solid is this much further on for the geometry (the hand's size)


def _geometry_check(seed: int, kind: str, form: type, geometry: str = "collision") -> None:
    robot, q0, solid, reference = _case(seed, "box" if kind == "swinging box" else kind)
    ahead = (reference.p1 - reference.p0) / np.linalg.norm(reference.p1 - reference.p0)
    solid = _shifted(solid, HAND * ahead)
    if kind == "swinging box":
        solid = _swinging(solid, seed)
    reference = Line(reference.p0, reference.p1 + HAND * ahead, reference.duration)
    assume(solid_distances(robot, [solid], q0[None], [0.0]).min() > 0.01)  # it starts clear
    if geometry == "capsules":  # and so do the capsules that hold it
        assume(CapsulePairs(robot, [solid]).terms(q0, np.zeros(robot.nv)).d.min() > 0.01)
    kinds = {SingleStepAvoidance: SingleStepSettings, LocalAvoidance: LocalSettings}
    ctl = form(
        robot,
        obstacles=[solid],
        points=[],
        kp=100.0,
        reference=reference,
        geometry=geometry,
        settings=kinds[form](safety_distance=SAFETY),
    )
    res = simulate(robot, ctl, duration=DURATION, q0=q0, v0=np.zeros(robot.nv))
    assert np.all(np.isfinite(res.tau))
    clear = solid_distances(robot, [solid], res.q[::2], res.t[::2]).min()
    # the capsules hold the geometry: it keeps the whole safety distance
    least = SAFETY - PENETRATION if geometry == "capsules" else SAFETY / 2
    assert clear >= -PENETRATION and clear >= least, (
        f"{solid!r}: {clear * 1e3:.4f} mm off; fallbacks {ctl.failures}"
    )


_GEOMETRY = settings(_SETTINGS, max_examples=examples(6))


@_GEOMETRY
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_single_step_form_keeps_the_panda_geometry_off_boxes_and_capsules(seed, kind):
    _geometry_check(seed, kind, SingleStepAvoidance)


@_GEOMETRY
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_look_ahead_form_keeps_the_panda_geometry_off_boxes_and_capsules(seed, kind):
    _geometry_check(seed, kind, LocalAvoidance)


@_GEOMETRY
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_single_step_form_keeps_the_panda_capsules_off_boxes_and_capsules(seed, kind):
    _geometry_check(seed, kind, SingleStepAvoidance, "capsules")


@_GEOMETRY
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["box", "capsule"]))
def test_the_look_ahead_form_keeps_the_panda_capsules_off_boxes_and_capsules(seed, kind):
    _geometry_check(seed, kind, LocalAvoidance, "capsules")


@_GEOMETRY
@given(seed=st.integers(0, 2**32 - 1))
def test_the_single_step_form_keeps_the_panda_capsules_off_a_swinging_box(seed):
    _geometry_check(seed, "swinging box", SingleStepAvoidance, "capsules")
