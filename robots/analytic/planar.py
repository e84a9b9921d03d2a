"""The thesis's 2-link planar arm in closed form (SPEC 1-4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from robots.analytic.common import (
    G0,
    REACH_RTOL,
    SINGULAR_ATOL,
    ClosedFormArm,
    as_point,
    branch_error,
    wrap_angle,
)
from robots.errors import InvalidParameter, SingularTargetError, UnreachableError

__all__ = ["PlanarTwoLink", "planar_2link"]


@dataclass(frozen=True)
class PlanarTwoLink(ClosedFormArm):
    """The thesis's 2-link planar arm (SPEC 1.1, 2.1, 3.1, 4.2).

    Attributes:
        l1: Link 1 length (m).
        l2: Link 2 length (m).
        m1: Link 1 mass (kg).
        m2: Link 2 mass (kg).
        g: Gravity (m/s^2), acting along -y.
    """

    l1: float = 1.0
    l2: float = 1.0
    m1: float = 1.0
    m2: float = 1.0
    g: float = G0

    #: Number of joints.
    n: ClassVar[int] = 2
    #: IK branch names: ``"plus"`` has q2 in [0, pi], ``"minus"`` its mirror image.
    branches: ClassVar[tuple[str, ...]] = ("plus", "minus")

    # ---------------------------------------------------------------- kinematics
    def fk(self, q: Any) -> np.ndarray:
        """Tool position (world, m), shape (3,), for joint angles ``q`` (rad), shape (2,)."""
        q1, q2 = self._q(q)
        return np.array(
            [
                self.l1 * np.cos(q1) + self.l2 * np.cos(q1 + q2),
                self.l1 * np.sin(q1) + self.l2 * np.sin(q1 + q2),
                0.0,
            ]
        )

    def elbow(self, q: Any) -> np.ndarray:
        """Elbow (joint 2) position (world, m), shape (3,)."""
        q1, _ = self._q(q)
        return np.array([self.l1 * np.cos(q1), self.l1 * np.sin(q1), 0.0])

    def transform(self, q: Any) -> np.ndarray:
        """Homogeneous transform of the tool frame {3} in the world, shape (4, 4)."""
        q1, q2 = self._q(q)
        c12, s12 = np.cos(q1 + q2), np.sin(q1 + q2)
        T = np.eye(4)
        T[:2, :2] = [[c12, -s12], [s12, c12]]
        T[:3, 3] = self.fk((q1, q2))
        return T

    def jacobian(self, q: Any) -> np.ndarray:
        """Tool velocity Jacobian in the world frame, shape (3, 2): ``p_dot = J q_dot``."""
        q1, q2 = self._q(q)
        s1, c1 = np.sin(q1), np.cos(q1)
        s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
        return np.array(
            [
                [-self.l1 * s1 - self.l2 * s12, -self.l2 * s12],
                [self.l1 * c1 + self.l2 * c12, self.l2 * c12],
                [0.0, 0.0],
            ]
        )

    def tool_jacobian(self, q: Any) -> np.ndarray:
        """The velocity Jacobian expressed in the tool frame {3} (Craig's ``3J``), shape (3, 2)."""
        _, q2 = self._q(q)
        s2, c2 = np.sin(q2), np.cos(q2)
        return np.array([[self.l1 * s2, 0.0], [self.l1 * c2 + self.l2, self.l2], [0.0, 0.0]])

    def jacobian_derivative(self, q: Any, v: Any) -> np.ndarray:
        """Time derivative of :meth:`jacobian` along joint velocity ``v`` (rad/s), shape (3, 2)."""
        q1, q2 = self._q(q)
        v1, v2 = self._q(v, "v")
        s1, c1 = np.sin(q1), np.cos(q1)
        s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
        w12 = v1 + v2
        return np.array(
            [
                [-self.l1 * c1 * v1 - self.l2 * c12 * w12, -self.l2 * c12 * w12],
                [-self.l1 * s1 * v1 - self.l2 * s12 * w12, -self.l2 * s12 * w12],
                [0.0, 0.0],
            ]
        )

    def force_to_torque(self, q: Any, f: Any, *, frame: str = "world") -> np.ndarray:
        """Joint torques (N m) that balance a force ``f`` (N) at the tool: ``tau = J^T f``.

        Args:
            q: Joint angles (rad), shape (2,).
            f: Force at the tool, shape (3,) or (2,) (in-plane components).
            frame: ``"world"`` (``tau = 0J^T 0F``) or ``"tool"`` (Craig's ``tau = 3J^T 3F``).
        """
        f = as_point("f", f, planar=True)
        if frame == "world":
            return self.jacobian(q).T @ f
        if frame == "tool":
            return self.tool_jacobian(q).T @ f
        raise InvalidParameter("frame", frame, "'world' or 'tool'")

    def ik(self, p: Any) -> dict[str, np.ndarray]:
        """Every joint solution (rad, wrapped to (-pi, pi]) that puts the tool at ``p``.

        Args:
            p: Target (world, m), shape (3,) with z = 0, or (2,).

        Returns:
            ``{"plus": q, "minus": q}``: q2 in [0, pi] and its mirror image. On the outer
            boundary both are the same stretched configuration.

        Raises:
            UnreachableError: ``p`` is out of the plane or out of the annulus
                ``|l1 - l2| <= |p| <= l1 + l2``; the error says by how much.
            SingularTargetError: ``p`` is the base point with equal links (q1 undetermined).
        """
        p = as_point("p", p, planar=True)
        reach = (abs(self.l1 - self.l2), self.l1 + self.l2)
        tol = REACH_RTOL * reach[1]
        if abs(p[2]) > tol:
            raise UnreachableError(
                p, float(np.linalg.norm(p)), reach, abs(p[2]), what="it is out of the plane z = 0"
            )
        x, y = p[0], p[1]
        r = float(np.hypot(x, y))
        if r > reach[1] + tol or r < reach[0] - tol:
            excess = r - reach[1] if r > reach[1] else reach[0] - r
            raise UnreachableError(p, r, reach, excess)
        if r <= SINGULAR_ATOL:
            raise SingularTargetError(
                p, "with equal links the base point is reached with q2 = pi and any q1"
            )
        c2 = np.clip((r * r - self.l1**2 - self.l2**2) / (2.0 * self.l1 * self.l2), -1.0, 1.0)
        s2 = np.sqrt(1.0 - c2 * c2)
        out = {}
        for name, sign in (("plus", 1.0), ("minus", -1.0)):
            q2 = np.arctan2(sign * s2, c2)
            q1 = np.arctan2(y, x) - np.arctan2(self.l2 * np.sin(q2), self.l1 + self.l2 * np.cos(q2))
            out[name] = wrap_angle(np.array([q1, q2]))
        return out

    def ik_branch(self, p: Any, branch: str = "plus") -> np.ndarray:
        """The solution of :meth:`ik` on one branch (``"plus"`` or ``"minus"``)."""
        if branch not in self.branches:
            raise branch_error(branch, self.branches, {})
        return self.ik(p)[branch]

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space inertia matrix M(q) (kg m^2), shape (2, 2)."""
        _, q2 = self._q(q)
        l1, l2, m1, m2 = self.l1, self.l2, self.m1, self.m2
        c2 = np.cos(q2)
        m11 = m1 * l1**2 / 3.0 + m2 * (l1**2 + l2**2 / 3.0 + l1 * l2 * c2)
        m12 = m2 * (l2**2 / 3.0 + 0.5 * l1 * l2 * c2)
        m22 = m2 * l2**2 / 3.0
        return np.array([[m11, m12], [m12, m22]])

    def coriolis(self, q: Any, v: Any) -> np.ndarray:
        """Centrifugal and Coriolis torques C(q, v) v (N m), shape (2,)."""
        _, q2 = self._q(q)
        v1, v2 = self._q(v, "v")
        h = 0.5 * self.m2 * self.l1 * self.l2 * np.sin(q2)
        return np.array([-2.0 * h * v1 * v2 - h * v2**2, h * v1**2])

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques G(q) (N m), shape (2,)."""
        q1, q2 = self._q(q)
        l1, l2, m1, m2, g = self.l1, self.l2, self.m1, self.m2, self.g
        c1, c12 = np.cos(q1), np.cos(q1 + q2)
        return np.array(
            [g * ((0.5 * m1 + m2) * l1 * c1 + 0.5 * m2 * l2 * c12), g * 0.5 * m2 * l2 * c12]
        )


#: The thesis's planar arm with SPEC's parameters (1 m links, 1 kg, g = 9.81).
planar_2link = PlanarTwoLink()
