"""Walls, points and the point/distance Jacobians, checked by finite differences on four arms."""

from __future__ import annotations

import numpy as np
import pytest
from finite_differences import jacobian_fd

import robots
from avoidance import Point, PointSet, Wall, wall_distances
from robots.errors import InvalidParameter, UnknownFrame


def test_wall_normalises_and_measures():
    w = Wall((2.0, 0.0, 0.0), 0.6)
    np.testing.assert_allclose(w.normal, [1, 0, 0])
    assert w.offset == pytest.approx(0.3)
    assert w.distance(np.array([0.25, 5.0, -1.0])) == pytest.approx(-0.05)
    np.testing.assert_allclose(w.project(np.array([0.25, 5.0, -1.0])), [0.3, 5.0, -1.0])
    np.testing.assert_allclose(w.project(np.array([0.9, 0, 0])), [0.9, 0, 0])
    tilted = Wall((1.0, 1.0, 0.0), 0.0)
    assert tilted.distance(np.array([1.0, 0.0, 0.0])) == pytest.approx(1 / np.sqrt(2))


@pytest.mark.parametrize("normal", [(0, 0, 0), (1e-15, 0, 0), (np.nan, 1, 0), "x", (1, 0)])
def test_bad_walls(normal):
    with pytest.raises(InvalidParameter, match="normal"):
        Wall(normal, 0.3)


def test_bad_points():
    with pytest.raises(InvalidParameter, match="radius"):
        Point("tool", radius=-0.01)
    with pytest.raises(InvalidParameter, match="offset"):
        Point("tool", offset=(0, 0))
    with pytest.raises(UnknownFrame):
        PointSet(robots.load("planar_2link"), [Point("wrist")])


ARM_POINTS = {
    "planar_2link": [Point("tool"), Point("link2", radius=0.03), Point("link1", (0.5, 0.02, 0.0))],
    "crs_3dof": [Point("tool"), Point("forearm", (0.1, 0.0, 0.01), 0.01), Point("upper_arm")],
    "ur5": [Point("tool0"), Point("wrist_1_link", (0.0, 0.05, 0.02), 0.05)],
    "panda": [Point("panda_link4", (0.0, 0.0, 0.05), 0.06), Point("panda_hand_tcp")],
}


@pytest.mark.parametrize("name", list(ARM_POINTS))
def test_point_jacobians_and_distance_jacobians_by_finite_differences(name):
    robot = robots.load(name)
    pts = PointSet(robot, ARM_POINTS[name])
    walls = [Wall((1, 0.3, -0.2), 0.1), Wall((0, 0, 1), -0.5)]
    normals = np.array([w.normal for w in walls])
    rng = np.random.default_rng(11)
    for _ in range(8):
        q = robot.random_configuration(rng)
        pos, jac = pts.compute(q)
        pos, jac = pos.copy(), jac.copy()
        fd = jacobian_fd(lambda x: pts.positions_at(x).ravel(), q, model=robot.model)
        np.testing.assert_allclose(jac.reshape(-1, robot.nv), fd, atol=1e-7)
        # The distance Jacobian is n^T J_p; compare with d(distance)/dq numerically.
        d_fd = jacobian_fd(
            lambda x: wall_distances(pts.positions_at(x), pts.radii, walls).ravel(),
            q,
            model=robot.model,
        )
        d_jac = np.einsum("wc,mcn->mwn", normals, jac).reshape(-1, robot.nv)
        np.testing.assert_allclose(d_jac, d_fd, atol=1e-7)
        np.testing.assert_allclose(pts.positions_at(q), pos, atol=1e-14)


def test_offset_point_jacobian_sign_error_would_be_caught():
    """v + w x r, not v + r x w: flipping the sign of the offset term breaks the FD check."""
    robot = robots.load("crs_3dof")
    pts = PointSet(robot, [Point("forearm", (0.1, 0.05, 0.02))])
    q = np.array([0.3, -0.4, 1.1])
    _, jac = pts.compute(q)
    J6 = robot.frame_jacobian(q, "forearm")
    r = robot.frame_placement(q, "forearm").rotation @ np.array([0.1, 0.05, 0.02])
    wrong = J6[:3] + np.cross(r, J6[3:], axisb=0).T
    fd = jacobian_fd(lambda x: pts.positions_at(x)[0], q)
    assert np.allclose(jac[0], fd, atol=1e-7) and not np.allclose(wrong, fd, atol=1e-3)
