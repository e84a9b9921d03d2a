"""Link capsules in the verified stop: the spheres on their axes, and the boxes' compiled field.

Oracles: the boxes' own distance field (``Box.distance_field``), dense samples of each
capsule's axis, and the capsule rows' pairs (``CapsulePairs``), at seeded random poses.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

import controllers
import robots
from avoidance import Box, Sphere, Wall
from avoidance.collision import CapsulePairs
from avoidance.stops import StopVerifier
from avoidance.stops.cover import capsule_cover
from avoidance.stops.field_kernels import box_clearances, chord_clearance


def test_the_compiled_box_field_and_its_gradient_are_the_box_s_own():
    rng = np.random.default_rng(3)
    boxes = [
        Box(
            rng.normal(size=3),
            rng.uniform(0.05, 0.5, 3),
            Rotation.random(random_state=k).as_matrix(),
        )
        for k in range(3)
    ]
    P = rng.normal(scale=0.8, size=(4, 50, 3))
    radii = rng.uniform(0.0, 0.05, 50)
    out, G = np.full((4, 50, 5), np.nan), np.full((4, 50, 5, 3), np.nan)
    columns = np.array([0, 2, 4])
    box_clearances(
        P,
        columns,
        np.array([b.center for b in boxes]),
        np.array([b.rotation for b in boxes]),
        np.array([b.half_extents for b in boxes]),
        radii,
        out,
        G,
    )
    inside = 0
    for b, col in zip(boxes, columns, strict=True):
        d, g = b.distance_field(P, np.zeros(4))
        np.testing.assert_allclose(out[:, :, col], d - radii[None, :], atol=1e-12)
        np.testing.assert_allclose(G[:, :, col], g, atol=1e-12)
        inside += int(np.sum(d < 0.0))
    assert inside > 0  # points inside a box are in the draw
    assert np.all(np.isnan(out[:, :, [1, 3]]))  # the other columns untouched


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _capsule_clearance(robot, pairs: CapsulePairs, q, obstacle) -> float:
    """The moving capsules' lowest clearance to ``obstacle``, to 1e-10 m.

    The distance to a convex obstacle is convex along a capsule's axis: a bounded scalar
    minimisation finds its lowest.
    """
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    low = np.inf
    for c in pairs.capsules:
        if c.joint == 0:
            continue
        a, b = data.oMi[c.joint].act(c.a), data.oMi[c.joint].act(c.b)

        def along(u, a=a, b=b):
            return float(
                obstacle.distance_field((a + u * (b - a)).reshape(1, 1, 3), np.zeros(1))[0][0, 0]
            )

        best = minimize_scalar(along, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-12})
        ends = min(along(0.0), along(1.0))
        low = min(low, min(best.fun, ends) - c.radius)
    return low


@pytest.mark.parametrize(
    "obstacle",
    [
        Wall((0.0, -0.6, 0.8), 0.35),
        Box((0.45, 0.1, 0.35), (0.1, 0.15, 0.08)),
        Sphere((0.4, -0.2, 0.5), 0.1),
    ],
    ids=["wall", "box", "sphere"],
)
def test_a_capsule_cover_keeps_what_the_capsule_keeps_within_its_error(panda, obstacle):
    """The spheres' clearance is never below the capsule's (they lie inside it), and the
    capsule's is at least theirs less the cover's error; for a wall the two are equal."""
    pairs = CapsulePairs(panda, [obstacle], "collision")
    spacing = 0.01
    cover = capsule_cover(panda.model, [], np.zeros(0), pairs.capsules, spacing)
    assert 0.0 < cover.error <= spacing / 2
    assert np.allclose(cover.blend.sum(axis=1), 1.0)
    limits = np.inf * np.ones(panda.nv)
    ver = StopVerifier(
        cover.model,
        cover.frame_ids,
        cover.radii,
        [obstacle],
        torque_limit=limits,
        q_min=panda.lower_position_limit,
        q_max=panda.upper_position_limit,
        v_max=limits,
        blend=cover.blend,
    )
    rng = np.random.default_rng(7)
    lo, hi = panda.lower_position_limit, panda.upper_position_limit
    P = np.zeros((1, ver.points, 3))
    gaps = []
    for _ in range(30):
        q = lo + rng.uniform(size=panda.nq) * (hi - lo)
        ver.positions(q, P[0])
        spheres = float(ver.clearance.distances(P, np.zeros(1)).min())
        capsule = _capsule_clearance(panda, pairs, q, obstacle)
        assert spheres >= capsule - 1e-7
        assert capsule >= spheres - cover.error - 1e-9
        gaps.append(spheres - capsule)
    if isinstance(obstacle, Wall):
        assert max(gaps) < 1e-9
    else:
        assert max(gaps) > 1e-7  # the spheres leave gaps (second order in the spacing)


def test_the_gate_checks_the_capsules_and_holds_the_cell():
    """panda_table with every link as a capsule (self-collision off): the gate is on, checks
    the capsules' spheres, and the run keeps the capsules off the table and the box."""
    sc = dataclasses.replace(
        controllers.scenarios.get("panda_table"), geometry="capsules", self_collision=False
    )
    r = controllers.run(sc, method="single-step")
    assert r.metrics["min_geometry_clearance"] >= sc.settings.safety_distance - 1e-4
    stops = np.asarray(r.diagnostics["stop_clearance"])
    assert np.all(np.isfinite(stops[10:])) and stops[10:].min() >= 0.0


def test_a_chord_sliding_along_a_face_keeps_the_face_s_clearance():
    """Two samples 10 cm apart, 5 mm above a box's top face: the Lipschitz bound alone gives
    (5 + 5 - 100) / 2 = -45 mm; the supporting planes at the ends give the 5 mm the chord
    keeps all along. Over a box's edge the planes still bound from below (checked densely)."""
    box = Box((0.0, 0.0, -0.05), (0.5, 0.5, 0.05))

    def bound(a, b):
        P = np.array([[a], [b]], dtype=float)  # (K=2, m=1, 3)
        D, G = box.distance_field(P, np.zeros(2))
        out = np.empty(1)
        no_motion = np.zeros((1, 1))
        stages = (np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1)))
        chord_clearance(
            np.array([0.0, 1.0]),
            P,
            D[:, :, None],
            G[:, :, None],
            np.zeros(1, np.bool_),
            np.zeros((1, 1)),
            *stages,
            no_motion,
            D[0][:, None],
            0.0,
            out,
        )
        return out[0]

    assert bound((-0.05, 0.0, 0.005), (0.05, 0.0, 0.005)) == pytest.approx(0.005, abs=1e-12)
    rng = np.random.default_rng(11)
    for _ in range(200):  # chords anywhere near the box, the corners and edges included
        a, b = rng.uniform(-0.7, 0.7, 3), rng.uniform(-0.7, 0.7, 3)
        u = np.linspace(0.0, 1.0, 2001)[:, None]
        dense, _ = box.distance_field((a + u * (b - a))[None], np.zeros(1))
        assert bound(a, b) <= dense.min() + 1e-12
