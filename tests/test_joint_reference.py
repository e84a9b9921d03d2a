"""Joint references by analytic IK: derivatives against finite differences, clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from finite_differences import jacobian_fd

import robots
from avoidance import Circle, JointReference, Line, solve_ik
from controllers import scenarios
from robots.errors import InvalidParameter, SingularTargetError, UnreachableError

INCH = 0.0254


@pytest.mark.parametrize(
    ("name", "path"),
    [
        ("planar_2link", scenarios.PLANAR_CIRCLE),
        ("crs_3dof", Circle(np.array([7.0, 0.0, 5.0]) * INCH, 2.5 * INCH, 6.0)),
    ],
)
def test_joint_velocity_and_acceleration_are_the_derivatives_of_ik(name, path):
    robot = robots.load(name)
    ref = JointReference(robot, path)
    for t in np.linspace(0.01, path.duration - 0.01, 15):
        q, qd, qdd = ref.sample(t)
        np.testing.assert_allclose(robot.ee_position(q), path.position(t), atol=1e-12)
        qd_fd = jacobian_fd(lambda x: ref.sample(x[0])[0], np.array([t]))[:, 0]
        qdd_fd = jacobian_fd(lambda x: ref.sample(x[0])[1], np.array([t]))[:, 0]
        np.testing.assert_allclose(qd, qd_fd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(qdd, qdd_fd, rtol=1e-5, atol=1e-5)


def test_spec_path_starts_and_branches():
    planar = robots.load("planar_2link")
    q, _, _ = JointReference(planar, scenarios.PLANAR_CIRCLE).sample(0.0)
    np.testing.assert_allclose(q, [-1.186400, 2.372799], atol=1e-6)  # SPEC 6.3 q_s(+)
    crs = robots.load("crs_3dof")
    path = Circle(np.array([7.0, 0.0, 5.0]) * INCH, 2.5 * INCH, 6.0)
    q, _, _ = JointReference(crs, path).sample(0.0)
    np.testing.assert_allclose(q, [0.0, -0.519711, 2.008378], atol=1e-6)  # elbow-up
    q, _, _ = JointReference(crs, path, branch="elbow_down").sample(0.0)
    assert q[2] < 0


def test_path_leaving_the_workspace_names_the_time():
    planar = robots.load("planar_2link")
    ref = JointReference(planar, Line((1.5, 0, 0), (2.5, 0, 0), 1.0, timing="linear"))
    with pytest.raises(UnreachableError, match=r"leaves the workspace at t = 0\.505"):
        ref.tabulate(np.linspace(0.0, 1.0, 100))  # t = 0.5, the boundary itself, is not sampled


def test_path_through_a_singularity_is_an_error():
    planar = robots.load("planar_2link")
    ref = JointReference(planar, Line((1.0, 0, 0), (2.0, 0, 0), 1.0, timing="linear"))
    with pytest.raises(SingularTargetError, match="singularity at t = 1"):
        ref.sample(1.0)  # fully stretched at the end of the line


def test_arms_without_closed_forms_are_refused_with_a_hint():
    with pytest.raises(InvalidParameter, match="solve_ik"):
        JointReference(robots.load("ur5"), scenarios.PLANAR_CIRCLE)
    with pytest.raises(InvalidParameter, match="branch"):
        JointReference(robots.load("planar_2link"), scenarios.PLANAR_CIRCLE, branch="up")


def test_numerical_ik_reaches_targets_on_any_arm():
    ur5 = robots.load("ur5")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_true = ur5.random_configuration(rng)
        target = ur5.ee_position(q_true)
        q = solve_ik(ur5, target, q_true + rng.normal(0, 0.05, 6))
        np.testing.assert_allclose(ur5.ee_position(q), target, atol=1e-9)
    with pytest.raises(UnreachableError, match="short of it"):
        solve_ik(ur5, np.array([5.0, 0.0, 0.0]), ur5.q0, max_iter=30)


def test_numerical_ik_leaves_a_singular_start():
    """From q = 0 (stretched) towards a point on the arm's line there is no gradient; the
    seeded restarts find the solution, and FK closes on the target."""
    import numpy as np

    import robots
    from avoidance import solve_ik

    arm = robots.load("planar_2link")
    q = solve_ik(arm, np.array([0.7, 0.0, 0.0]), np.zeros(2))
    np.testing.assert_allclose(arm.ee_position(q), [0.7, 0.0, 0.0], atol=1e-9)
    again = solve_ik(arm, np.array([0.7, 0.0, 0.0]), np.zeros(2))
    np.testing.assert_array_equal(q, again)  # seeded: the same answer every call
