"""Joint references from Cartesian paths: analytic IK on a chosen branch, or numerical IK.

- :class:`JointReference`: for the thesis arms (closed-form IK): ``q = IK(p)``,
  ``q_dot = J^-1 p_dot`` and ``q_ddot = J^-1 (p_ddot - J_dot q_dot)``, all analytic.
- :func:`solve_ik`: damped Newton IK of the tool point for any arm, from an initial guess;
  :func:`ik_along` chains it along samples so the solution stays on one branch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from avoidance.paths import Path
from avoidance.trajectory import JointTrajectory
from robots.errors import InvalidParameter, SingularTargetError, UnreachableError
from robots.robot import Robot

__all__ = ["JointReference", "default_branch", "ik_along", "solve_ik"]

#: A task Jacobian whose smallest singular value is below this (m/rad) is singular.
SINGULAR_SIGMA = 1e-6


def default_branch(robot: Robot) -> str:
    """The thesis's IK branch of a thesis arm: planar ``"plus"``, CRS ``"elbow_up"``."""
    if robot.analytic is None:
        raise InvalidParameter("robot", robot.name, "an arm with a closed-form IK")
    return "plus" if robot.analytic.n == 2 else "elbow_up"


class JointReference:
    """The joint reference of a Cartesian ``path`` by analytic IK on one branch.

    Args:
        robot: A thesis arm (``robot.analytic`` set): ``planar_2link`` or ``crs_3dof``.
        path: The tool path (world, m).
        branch: IK branch (:attr:`robots.analytic.PlanarTwoLink.branches`, ...); default the
            thesis's.

    Raises:
        InvalidParameter: the robot has no closed-form IK, or the branch is unknown.
    """

    def __init__(self, robot: Robot, path: Path, *, branch: str | None = None) -> None:
        if robot.analytic is None:
            raise InvalidParameter(
                "robot",
                robot.name,
                "an arm with a closed-form IK (planar_2link, crs_3dof); use solve_ik/ik_along",
            )
        self.robot = robot
        self.oracle = robot.analytic
        self.path = path
        self.branch = branch or default_branch(robot)
        self.oracle.ik_branch(path.start, self.branch)  # validates the branch name early
        self._rows = slice(0, 2) if self.oracle.n == 2 else slice(0, 3)

    def position(self, p: np.ndarray, t: float = float("nan")) -> np.ndarray:
        """IK of one point (m) on the branch; errors name the time ``t`` (s) if given."""
        try:
            return self.oracle.ik_branch(p, self.branch)
        except UnreachableError as exc:
            when = f"at t = {t:.6g} s " if np.isfinite(t) else ""
            raise UnreachableError(
                exc.point,
                exc.distance,
                exc.reach,
                exc.excess,
                what=f"the path leaves the workspace {when}(distance {exc.distance:.6g} m, "
                f"reachable [{exc.reach[0]:.6g}, {exc.reach[1]:.6g}] m)",
            ) from None

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q_dot, q_ddot) at time ``t`` (s): rad, rad/s, rad/s^2."""
        p, v, a = self.path.sample(t)
        q = self.position(p, t)
        J = self.oracle.jacobian(q)[self._rows]
        sigma = np.linalg.svd(J, compute_uv=False)[-1]
        if sigma < SINGULAR_SIGMA:
            raise SingularTargetError(
                p, f"the path crosses a singularity at t = {t:.6g} s (sigma_min {sigma:.2e})"
            )
        qd = np.linalg.solve(J, v[self._rows])
        bias = self.oracle.jacobian_derivative(q, qd)[self._rows] @ qd
        qdd = np.linalg.solve(J, a[self._rows] - bias)
        return q, qd, qdd

    def tabulate(self, times: Any) -> JointTrajectory:
        """The reference at uniformly spaced ``times`` (s) as a :class:`JointTrajectory`."""
        times = np.asarray(times, dtype=float)
        rows = [self.sample(float(t)) for t in times]
        q, v, a = (np.array(x) for x in zip(*rows, strict=True))
        return JointTrajectory(times, q, v, a)


def solve_ik(
    robot: Robot,
    target: np.ndarray,
    q_init: np.ndarray,
    *,
    frame: str | None = None,
    tol: float = 1e-10,
    max_iter: int = 200,
    damping: float = 1e-8,
) -> np.ndarray:
    """Configuration putting ``frame``'s origin (default the tool) at ``target`` (m).

    Damped Newton steps from ``q_init``; for a redundant arm the minimum-norm step keeps the
    solution near ``q_init``. If they stall (a singular start gives no gradient) or do not
    converge, up to five restarts from seeded perturbations of ``q_init``. Raises
    :class:`UnreachableError` if the residual does not fall below ``tol`` (m), with the residual
    as the excess.
    """
    fid = robot.frame_id(frame) if frame else robot.ee_frame_id
    model, data = robot.model, robot.data
    start = np.array(q_init, dtype=float)
    target = np.asarray(target, dtype=float)
    err = np.inf
    rng = np.random.default_rng(0)  # seeded: the same restarts every call
    for attempt in range(6):
        # a start on a singularity (an arm stretched towards the target) gives no gradient:
        # the later attempts start from seeded perturbations of q_init
        q = start if attempt == 0 else pin.integrate(model, start, rng.normal(0.0, 0.3, model.nv))
        for _ in range(max_iter):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            err_vec = target - data.oMf[fid].translation
            err = float(np.linalg.norm(err_vec))
            if err < tol:
                return q
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            JJt = J @ J.T + damping * np.eye(3)
            dq = J.T @ np.linalg.solve(JJt, err_vec)
            if float(np.linalg.norm(dq)) < 1e-12:
                break  # stalled
            q = pin.integrate(model, q, dq)
    reach = (0.0, float("inf"))
    raise UnreachableError(
        target,
        float(np.linalg.norm(target)),
        reach,
        err,
        what=f"numerical IK stopped {err:.3g} m short of it",
    )


def ik_along(robot: Robot, targets: np.ndarray, q_start: np.ndarray) -> np.ndarray:
    """Numerical IK of the tool at each of ``targets`` (N, 3), each from the previous solution."""
    out = np.zeros((len(targets), robot.nq))
    q = np.asarray(q_start, dtype=float)
    for k, p in enumerate(targets):
        q = solve_ik(robot, p, q)
        out[k] = q
    return out
