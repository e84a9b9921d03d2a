"""Boxes, capsules, cylinders and convex meshes as obstacles (avoidance.shapes).

Oracles: coal's own distance between a ball at the point and the same solid (an independent
implementation: GJK/EPA), central differences of the distance for the gradient, and central
differences in time along random point motions (the solid moving too) for ``d_dot`` and
``d_ddot``. Points are drawn at random, inside and outside, off the feature boundaries where the
distance is not twice differentiable.
"""

from __future__ import annotations

import coal
import numpy as np
import pytest

from avoidance import Box, Capsule, ConvexMesh, Cylinder, InvalidParameter
from avoidance.convex_solid import _rotation
from avoidance.turns import Swing

_RNG_SEED = 20261217


def _turn(seed: int) -> np.ndarray:
    """A random rotation matrix."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _solids() -> dict[str, tuple[object, object, coal.Transform3s]]:
    """Each solid, its coal twin and the twin's placement."""
    R = _turn(1)
    box = Box((0.3, -0.1, 0.5), (0.2, 0.1, 0.05), R)
    capsule = Capsule((0.1, 0.2, 0.3), (0.4, -0.1, 0.5), 0.06)
    cylinder = Cylinder((0.0, 0.3, 0.2), (1.0, 2.0, 2.0), 0.08, 0.15)
    vertices = np.random.default_rng(2).normal(scale=0.1, size=(40, 3)) + np.full(3, 0.2)
    mesh = ConvexMesh(vertices)
    points = coal.StdVec_Vec3s()
    for v in vertices:
        points.append(v)
    return {
        "box": (box, coal.Box(*(2 * box.half_extents)), coal.Transform3s(R, box.center)),
        "capsule": (
            capsule,
            coal.Capsule(capsule.radius, 2 * capsule.half_length),
            coal.Transform3s(_axis_frame(capsule.axis), capsule.center),
        ),
        "cylinder": (
            cylinder,
            coal.Cylinder(cylinder.radius, 2 * cylinder.half_length),
            coal.Transform3s(cylinder.rotation, cylinder.center),
        ),
        "mesh": (mesh, coal.Convex.convexHull(points, False, None), coal.Transform3s()),
    }


def _axis_frame(u: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``u`` (coal's capsules and cylinders lie along z)."""
    x = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


SOLIDS = _solids()


def _points(solid, n: int, seed: int) -> np.ndarray:
    """Random points around the solid, from inside it to 15 cm off, kept off its features'
    boundaries (where the distance's gradient or Hessian jumps)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = solid.center + rng.normal(scale=0.15, size=3)
        if _off_boundaries(solid, p):
            out.append(p)
    return np.array(out)


def _off_boundaries(solid, p: np.ndarray, margin: float = 2e-3) -> bool:
    """Whether ``p`` is ``margin`` m clear of where the closest feature changes."""
    shifts = np.random.default_rng(0).normal(size=(12, 3))
    shifts = margin * shifts / np.linalg.norm(shifts, axis=1)[:, None]
    _, _, H = solid.body_distance((np.vstack([p, p + shifts]) - solid.center) @ solid.rotation)
    # the same feature all round (the Hessian barely changes), and not near a round feature's
    # centre (a capsule's or cylinder's axis, where the curvature 1/rho grows without bound)
    same = np.abs(H[1:] - H[0]).max(axis=(1, 2)) < 0.5 * (1.0 + np.abs(H[0]).max())
    return bool(np.all(same) and np.abs(H[0]).max() * margin < 0.1)


@pytest.mark.parametrize("kind", sorted(SOLIDS))
def test_the_distance_is_coals(kind):
    solid, twin, placement = SOLIDS[kind]
    radius = 0.01
    ball, request = coal.Sphere(radius), coal.DistanceRequest()
    for p in _points(solid, 40, 3):
        result = coal.DistanceResult()
        where = coal.Transform3s(np.eye(3), p)
        expected = coal.distance(twin, placement, ball, where, request, result)
        assert solid.distance(p, radius) == pytest.approx(expected, abs=2e-6)


@pytest.mark.parametrize("kind", sorted(SOLIDS))
def test_the_gradient_is_the_distances_slope(kind):
    solid = SOLIDS[kind][0]
    h = 1e-6
    for p in _points(solid, 30, 4):
        _, g, _, _ = solid.distance_terms(p, np.zeros(3), np.zeros(3), 0.0)
        slope = [
            (solid.distance(p + h * e) - solid.distance(p - h * e)) / (2 * h) for e in np.eye(3)
        ]
        np.testing.assert_allclose(g, slope, atol=1e-6)
        assert np.linalg.norm(g) == pytest.approx(1.0)


def _sway(t: float) -> np.ndarray:
    return np.array([0.05 * np.sin(3.0 * t), -0.04 * t, 0.02 * np.cos(5.0 * t)])


def _moving(kind: str, turning: bool = False):
    """The same solid translating along :func:`_sway` (and swinging about its centre)."""
    s = SOLIDS[kind][0]
    moves = dict(motion=_sway, turn=Swing((0.2, -0.5, 1.0), 0.6, 1.3, 0.2) if turning else None)
    if kind == "box":
        return Box(s.center, s.half_extents, s.rotation, **moves)
    if kind == "capsule":
        a, b = s.ends
        return Capsule(a, b, s.radius, **moves)
    if kind == "cylinder":
        return Cylinder(s.center, s.axis, s.radius, s.half_length, **moves)
    return ConvexMesh(s.vertices + s.center, **moves)


def _solid(kind: str, moving: bool | str):
    return _moving(kind, moving == "turning") if moving else SOLIDS[kind][0]


@pytest.mark.parametrize("moving", [False, True, "turning"], ids=["still", "moving", "turning"])
@pytest.mark.parametrize("kind", sorted(SOLIDS))
def test_the_rates_are_the_distances_along_a_motion(kind, moving):
    solid = _solid(kind, moving)
    rng = np.random.default_rng(5)
    h, t0, radius = 1e-4, 0.3, 0.02
    for p0 in _points(SOLIDS[kind][0], 20, 6):
        v, a = rng.normal(scale=0.5, size=3), rng.normal(scale=2.0, size=3)

        def d(t, p0=p0, v=v, a=a):
            s = t - t0
            return solid.distance(p0 + v * s + 0.5 * a * s * s, radius, t)

        body = (p0 - solid.center_at(t0)) @ solid.rotation_at(t0)  # where p0 is in the solid
        if not _off_boundaries(solid, solid.center + solid.rotation @ body, 5e-3):
            continue
        dist, _, d_dot, d_ddot = solid.distance_terms(p0, v, a, t0, radius)
        assert dist == pytest.approx(d(t0), abs=1e-12)
        assert d_dot == pytest.approx((d(t0 + h) - d(t0 - h)) / (2 * h), abs=1e-6)
        assert d_ddot == pytest.approx((d(t0 + h) - 2 * d(t0) + d(t0 - h)) / h**2, abs=2e-4)


@pytest.mark.parametrize("turning", [False, True], ids=["moving", "turning"])
@pytest.mark.parametrize("kind", sorted(SOLIDS))
def test_the_field_and_the_batch_agree_with_one_point(kind, turning):
    solid = _moving(kind, turning)
    P = _points(SOLIDS[kind][0], 6, 7).reshape(2, 3, 3)
    times = np.array([0.0, 0.2])
    d, g = solid.distance_field(P, times)
    for k, t in enumerate(times):
        zeros = np.zeros((3, 3))
        dk, gk, _, _ = solid.distance_terms_many(P[k], zeros, zeros, float(t), np.zeros(3))
        np.testing.assert_allclose(d[k], dk, atol=1e-12)
        np.testing.assert_allclose(g[k], gk, atol=1e-12)
        for i in range(3):
            assert solid.distance(P[k, i], 0.0, float(t)) == pytest.approx(dk[i], abs=1e-12)


def test_a_box_face_edge_and_corner():
    box = Box((0.0, 0.0, 0.0), (0.1, 0.2, 0.3))
    assert box.distance([0.15, 0.0, 0.0]) == pytest.approx(0.05)  # a face
    assert box.distance([0.13, 0.24, 0.0]) == pytest.approx(0.05)  # an edge
    assert box.distance([0.11, 0.22, 0.32]) == pytest.approx(0.03)  # a corner: |(1, 2, 2)| cm
    assert box.distance([0.0, 0.0, 0.25]) == pytest.approx(-0.05)  # inside, nearest the top


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Box((0, 0, 0), (0.1, -0.1, 0.1)), "half_extents"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), np.diag([1.0, 1.0, -1.0])), "rotation"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), np.ones((3, 3))), "rotation"),
        (lambda: Capsule((0, 0, 0), (0, 0, 1), 0.0), "radius"),
        (lambda: Cylinder((0, 0, 0), (0, 0, 0), 0.1, 0.1), "axis"),
        (lambda: Cylinder((0, 0, 0), (0, 0, 1), 0.1, -1.0), "half_length"),
        (lambda: ConvexMesh(np.zeros((3, 3))), "vertices"),
        (
            lambda: ConvexMesh(np.c_[np.random.default_rng(0).normal(size=(9, 2)), np.zeros(9)]),
            "vertices",
        ),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), motion_rate=_sway), "motion_rate"),
        (lambda: Box((0, np.nan, 0), (0.1, 0.1, 0.1)), "center"),
    ],
)
def test_bad_solids_say_which_field(make, field):
    with pytest.raises(InvalidParameter) as err:
        make()
    assert err.value.name == field


def test_a_rotation_is_checked():
    R = _turn(3)
    np.testing.assert_array_equal(_rotation(R), R)
    np.testing.assert_array_equal(_rotation(None), np.eye(3))
