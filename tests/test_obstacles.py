"""Moving walls, spheres, the distance rates of the barrier and the point bias accelerations.

Every derivative is checked against central differences of the quantity it differentiates.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from finite_differences import jacobian_fd
from test_geometry import ARM_POINTS

import robots
from avoidance import Point, PointSet, Sphere, Wall, obstacle_distances
from robots.errors import InvalidParameter


def _motion(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth point motion p(t) with its exact velocity and acceleration."""
    p = np.array([0.3 + 0.2 * np.sin(2 * t), -0.1 + 0.3 * t * t, 0.05 * np.cos(3 * t)])
    v = np.array([0.4 * np.cos(2 * t), 0.6 * t, -0.15 * np.sin(3 * t)])
    a = np.array([-0.8 * np.sin(2 * t), 0.6, -0.45 * np.cos(3 * t)])
    return p, v, a


OBSTACLES = {
    "static wall": Wall((1.0, 2.0, -0.5), 0.1),
    "moving wall": Wall((0.0, 0.6, 0.8), lambda t: 0.1 + 0.2 * np.sin(1.5 * t)),
    "moving wall with rate": Wall(
        (1.0, 0.0, 0.0), lambda t: 0.2 + 0.1 * t**2, rate=lambda t: 0.2 * t
    ),
    "static sphere": Sphere((0.5, 0.2, 0.1), 0.15),
    "moving sphere": Sphere(lambda t: np.array([0.5 + 0.1 * t, 0.2 * np.cos(t), 0.1]), 0.1),
    "moving sphere with velocity": Sphere(
        lambda t: np.array([0.1 * t**2, 0.0, 0.3]),
        0.05,
        velocity=lambda t: np.array([0.2 * t, 0.0, 0.0]),
    ),
}


@pytest.mark.parametrize("name", list(OBSTACLES))
def test_distance_rates_match_finite_differences(name):
    ob = OBSTACLES[name]
    radius = 0.02
    h = 1e-5
    for t in (0.0, 0.37, 1.2):
        p, v, a = _motion(t)
        d, g, d_dot, d_ddot = ob.distance_terms(p, v, a, t, radius)
        assert d == pytest.approx(float(ob.distance(p, radius, t)), abs=1e-14)

        def dist(s):
            return float(ob.distance(_motion(s)[0], radius, s))

        assert d_dot == pytest.approx((dist(t + h) - dist(t - h)) / (2 * h), abs=1e-7)
        fd2 = (dist(t + 1e-4) - 2 * dist(t) + dist(t - 1e-4)) / 1e-8
        assert d_ddot == pytest.approx(fd2, abs=2e-5)
        # gradient: a unit vector equal to d(distance)/dp
        grad_fd = jacobian_fd(lambda x, t=t: np.array([ob.distance(x, radius, t)]), p)[0]
        np.testing.assert_allclose(g, grad_fd, atol=1e-8)
        assert np.linalg.norm(g) == pytest.approx(1.0)
        # d_ddot is affine in the point acceleration with slope g
        _, _, _, d_ddot0 = ob.distance_terms(p, v, np.zeros(3), t, radius)
        assert d_ddot - d_ddot0 == pytest.approx(float(g @ a), abs=1e-12)


@pytest.mark.parametrize("name", list(OBSTACLES))
def test_distance_field_agrees_with_distance(name):
    ob = OBSTACLES[name]
    rng = np.random.default_rng(3)
    P = rng.uniform(-1, 1, (4, 5, 3))
    times = np.array([0.0, 0.1, 0.5, 2.0])
    d, g = ob.distance_field(P, times)
    for k, t in enumerate(times):
        np.testing.assert_allclose(d[k], ob.distance(P[k], 0.0, t), atol=1e-14)
        for i in range(5):
            np.testing.assert_allclose(
                g[k, i], ob.distance_terms(P[k, i], P[k, i], P[k, i], t)[1], atol=1e-14
            )


def test_moving_wall_rate_from_differences_matches_given_rate():
    given = Wall((1, 0, 0), lambda t: 0.25 + 0.1 * np.sin(t), rate=lambda t: 0.1 * np.cos(t))
    guessed = Wall((1, 0, 0), lambda t: 0.25 + 0.1 * np.sin(t))
    for t in (0.0, 0.7, 3.0):
        assert guessed.rate_at(t) == pytest.approx(given.rate_at(t), abs=1e-9)
        assert guessed.acceleration_at(t) == pytest.approx(-0.1 * np.sin(t), abs=1e-5)
        assert given.acceleration_at(t) == pytest.approx(-0.1 * np.sin(t), abs=1e-7)
    assert given.moving and not Wall((1, 0, 0), 0.3).moving
    assert given.offset == pytest.approx(0.25)


def test_bad_obstacles():
    with pytest.raises(InvalidParameter, match="radius"):
        Sphere((0, 0, 0), -0.1)
    with pytest.raises(InvalidParameter, match="radius"):
        Sphere((0, 0, 0), 0.0)
    with pytest.raises(InvalidParameter, match="center"):
        Sphere((0, np.nan, 0), 0.1)
    with pytest.raises(InvalidParameter, match="normal"):
        Wall((2, 0, 0), lambda t: 0.3)  # a moving offset needs the unit normal
    with pytest.raises(InvalidParameter, match="rate"):
        Wall((1, 0, 0), 0.3, rate=lambda t: 0.0)
    with pytest.raises(InvalidParameter, match="center"):
        Sphere(lambda t: (0.0, 0.0), 0.1)  # checked when first evaluated, at t = 0
    nan_wall = Wall((1, 0, 0), lambda t: 0.3 if t < 1 else float("nan"))
    with pytest.raises(InvalidParameter, match="offset"):
        nan_wall.offset_at(2.0)


def test_obstacle_distances_of_points_with_radii():
    P = np.array([[0.5, 0, 0], [0.2, 0.1, 0]])
    radii = np.array([0.0, 0.05])
    d = obstacle_distances(P, radii, [Wall((1, 0, 0), 0.3), Sphere((0, 0, 0), 0.1)], t=0.0)
    np.testing.assert_allclose(d[:, 0], [0.2, -0.15])
    np.testing.assert_allclose(d[:, 1], [0.4, np.hypot(0.2, 0.1) - 0.15])


@pytest.mark.parametrize("name", list(ARM_POINTS))
def test_point_bias_accelerations_by_finite_differences(name):
    """``Jdot v`` of every point = d/ds [J(q + s v) v] at s = 0, offsets included."""
    robot = robots.load(name)
    pts = PointSet(robot, ARM_POINTS[name])
    data = robot.model.createData()
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = robot.random_configuration(rng)
        v = rng.uniform(-1.5, 1.5, robot.nv)
        pin.forwardKinematics(robot.model, data, q, v, np.zeros(robot.nv))
        bias = pts.bias_accelerations(data).copy()

        def jv(s, q=q, v=v):
            _, J = pts.compute(pin.integrate(robot.model, q, s * v))
            return np.einsum("mcn,n->mc", J, v)

        h = 1e-6
        fd = (jv(h) - jv(-h)) / (2 * h)
        np.testing.assert_allclose(bias, fd, atol=2e-6)


@pytest.mark.parametrize("name", list(ARM_POINTS))
def test_sphere_distance_jacobians_by_finite_differences(name):
    robot = robots.load(name)
    pts = PointSet(robot, ARM_POINTS[name])
    sphere = Sphere((0.2, -0.3, 0.4), 0.05)
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = robot.random_configuration(rng)
        P, J = pts.compute(q)
        P, J = P.copy(), J.copy()
        _d, g = sphere.distance_field(P[None], np.zeros(1))
        rows = np.einsum("mc,mcn->mn", g[0], J)
        fd = jacobian_fd(
            lambda x: obstacle_distances(pts.positions_at(x), pts.radii, [sphere])[:, 0],
            q,
            model=robot.model,
        )
        np.testing.assert_allclose(rows, fd, atol=1e-7)


def test_points_with_radius_are_spheres_at_their_frames():
    """A point with a radius against a wall: the plane distance of its centre, found by hand
    from the frame's forward kinematics and the unit normal, less its radius."""
    robot = robots.load("planar_2link")
    wall = Wall((1.0, 0.3, 0.0), 0.2)  # normalised: unit normal, offset 0.2 / |(1, 0.3, 0)|
    n = np.array([1.0, 0.3, 0.0]) / np.hypot(1.0, 0.3)
    offset = 0.2 / np.hypot(1.0, 0.3)
    ends = PointSet(robot, [Point("link2", radius=0.03), Point("tool", radius=0.05)])
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = robot.random_configuration(rng)
        centres = [robot.frame_position(q, f) for f in ("link2", "tool")]
        by_hand = [c @ n - offset - r for c, r in zip(centres, (0.03, 0.05), strict=True)]
        got = obstacle_distances(ends.positions_at(q), ends.radii, [wall])[:, 0]
        np.testing.assert_allclose(got, by_hand, atol=1e-12)
