"""The thesis's CRS-like 3-DOF articulated arm in closed form (SPEC 1-4)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from robots.analytic.common import (
    G0,
    INCH,
    REACH_RTOL,
    SINGULAR_ATOL,
    ClosedFormArm,
    as_point,
    branch_error,
    wrap_angle,
)
from robots.errors import InvalidParameter, SingularTargetError, UnreachableError

__all__ = ["CrsThreeDof", "crs_3dof"]


@dataclass(frozen=True)
class CrsThreeDof(ClosedFormArm):
    """The thesis's 3-DOF articulated (CRS-like) arm (SPEC 1.2, 2.2, 3.2, 4.3).

    Attributes:
        l1: Column height, floor to shoulder (m): the world z of the thesis's frame 0.
        l2: Upper-arm length (m).
        l3: Forearm length (m).
        m1: Column mass (kg); it spins about its own axis and adds no torque.
        m2: Upper-arm mass (kg).
        m3: Forearm mass (kg).
        armature: Motor inertia per joint (kg m^2), direct drive, shape (3,).
        i1zz: Axial inertia of the column (kg m^2).
        g: Gravity (m/s^2), acting along -z.
    """

    l1: float = 10 * INCH
    l2: float = 10 * INCH
    l3: float = 10 * INCH
    m1: float = 1.0
    m2: float = 1.0
    m3: float = 1.0
    armature: tuple[float, float, float] = (200e-6, 200e-6, 200e-6)
    i1zz: float = 0.0
    g: float = G0

    #: Number of joints.
    n: ClassVar[int] = 3
    #: IK branch names. ``front_*``: q1 = atan2(y, x); ``back_*``: q1 + pi (reaching over the
    #: base). ``*_plus``: q3 in [0, pi]; ``*_minus``: q3 in [-pi, 0]. ``front_plus`` is the
    #: elbow-up solution, ``front_minus`` the elbow-down one.
    branches: ClassVar[tuple[str, ...]] = ("front_plus", "front_minus", "back_plus", "back_minus")
    #: Other names accepted by :meth:`ik_branch`.
    aliases: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"elbow_up": "front_plus", "elbow_down": "front_minus"}
    )

    @property
    def base_height(self) -> float:
        """World z of the shoulder, the thesis's frame 0 (m)."""
        return self.l1

    def _reach_terms(self, q: np.ndarray) -> tuple[float, float]:
        """(rho, sigma): horizontal reach and height below the shoulder of the tool (m)."""
        _, q2, q3 = q
        rho = self.l2 * np.cos(q2) + self.l3 * np.cos(q2 + q3)
        sigma = self.l2 * np.sin(q2) + self.l3 * np.sin(q2 + q3)
        return rho, sigma

    # ---------------------------------------------------------------- kinematics
    def fk(self, q: Any) -> np.ndarray:
        """Tool position (world, m), shape (3,), for joint angles ``q`` (rad), shape (3,)."""
        q = self._q(q)
        rho, sigma = self._reach_terms(q)
        return np.array([rho * np.cos(q[0]), rho * np.sin(q[0]), self.l1 - sigma])

    def elbow(self, q: Any) -> np.ndarray:
        """Elbow (joint 3) position (world, m), shape (3,)."""
        q1, q2, _ = self._q(q)
        r = self.l2 * np.cos(q2)
        return np.array([r * np.cos(q1), r * np.sin(q1), self.l1 - self.l2 * np.sin(q2)])

    def transform(self, q: Any) -> np.ndarray:
        """Homogeneous transform of the tool frame {4} in the world, shape (4, 4)."""
        q = self._q(q)
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
        T = np.eye(4)
        T[:3, :3] = [[c1 * c23, -c1 * s23, -s1], [s1 * c23, -s1 * s23, c1], [-s23, -c23, 0.0]]
        T[:3, 3] = self.fk(q)
        return T

    def jacobian(self, q: Any) -> np.ndarray:
        """Tool velocity Jacobian in the world frame, shape (3, 3): ``p_dot = J q_dot``."""
        q = self._q(q)
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
        rho, sigma = self._reach_terms(q)
        l3 = self.l3
        return np.array(
            [
                [-s1 * rho, -c1 * sigma, -c1 * l3 * s23],
                [c1 * rho, -s1 * sigma, -s1 * l3 * s23],
                [0.0, -rho, -l3 * c23],
            ]
        )

    def tool_jacobian(self, q: Any) -> np.ndarray:
        """The velocity Jacobian expressed in the tool frame {4} (Craig's ``4J``), shape (3, 3)."""
        q = self._q(q)
        s3, c3 = np.sin(q[2]), np.cos(q[2])
        rho, _ = self._reach_terms(q)
        return np.array(
            [
                [0.0, self.l2 * s3, 0.0],
                [0.0, self.l2 * c3 + self.l3, self.l3],
                [rho, 0.0, 0.0],
            ]
        )

    def jacobian_derivative(self, q: Any, v: Any) -> np.ndarray:
        """Time derivative of :meth:`jacobian` along joint velocity ``v`` (rad/s), shape (3, 3)."""
        q = self._q(q)
        v1, v2, v3 = self._q(v, "v")
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
        rho, sigma = self._reach_terms(q)
        l2, l3 = self.l2, self.l3
        w23 = v2 + v3
        rho_dot = -(l2 * s2 * v2 + l3 * s23 * w23)
        sigma_dot = l2 * c2 * v2 + l3 * c23 * w23
        return np.array(
            [
                [
                    -c1 * v1 * rho - s1 * rho_dot,
                    s1 * v1 * sigma - c1 * sigma_dot,
                    l3 * (s1 * v1 * s23 - c1 * c23 * w23),
                ],
                [
                    -s1 * v1 * rho + c1 * rho_dot,
                    -c1 * v1 * sigma - s1 * sigma_dot,
                    -l3 * (c1 * v1 * s23 + s1 * c23 * w23),
                ],
                [0.0, -rho_dot, l3 * s23 * w23],
            ]
        )

    def force_to_torque(self, q: Any, f: Any, *, frame: str = "world") -> np.ndarray:
        """Joint torques (N m) that balance a force ``f`` (N), shape (3,), at the tool.

        ``frame="world"`` gives ``tau = 0J^T 0F``; ``frame="tool"`` Craig's ``tau = 4J^T 4F``.
        """
        f = as_point("f", f, planar=False)
        if frame == "world":
            return self.jacobian(q).T @ f
        if frame == "tool":
            return self.tool_jacobian(q).T @ f
        raise InvalidParameter("frame", frame, "'world' or 'tool'")

    def ik(self, p: Any) -> dict[str, np.ndarray]:
        """Every joint solution (rad, wrapped to (-pi, pi]) that puts the tool at ``p``.

        Args:
            p: Target (world, m), shape (3,).

        Returns:
            The four branches of :attr:`branches`, name to q (shape (3,)). On the outer boundary
            the plus and minus branches coincide (q3 = 0).

        Raises:
            UnreachableError: the target's distance from the shoulder is outside
                ``[|l2 - l3|, l2 + l3]``; the error says by how much.
            SingularTargetError: the target is on the waist axis (q1 undetermined) or, with equal
                links, at the shoulder (q2 undetermined).
        """
        p = as_point("p", p, planar=False)
        x, y = p[0], p[1]
        z = p[2] - self.l1  # thesis frame 0, at the shoulder
        reach = (abs(self.l2 - self.l3), self.l2 + self.l3)
        tol = REACH_RTOL * reach[1]
        r = float(np.sqrt(x * x + y * y + z * z))
        if r > reach[1] + tol or r < reach[0] - tol:
            excess = r - reach[1] if r > reach[1] else reach[0] - r
            raise UnreachableError(
                p,
                r,
                reach,
                excess,
                what=(
                    f"its distance {r:.6g} m from the shoulder (0, 0, {self.l1:.6g}) is outside "
                    f"the reachable range [{reach[0]:.6g}, {reach[1]:.6g}] m"
                ),
            )
        rho = float(np.hypot(x, y))
        if r <= SINGULAR_ATOL:
            raise SingularTargetError(p, "with equal links the shoulder is reached with any q2")
        if rho <= SINGULAR_ATOL:
            raise SingularTargetError(
                p, "it is on the waist axis x = y = 0, where the waist angle q1 is undetermined"
            )
        c3 = np.clip((r * r - self.l2**2 - self.l3**2) / (2.0 * self.l2 * self.l3), -1.0, 1.0)
        s3 = np.sqrt(1.0 - c3 * c3)
        out = {}
        heading = np.arctan2(y, x)
        for side, q1, u in (("front", heading, rho), ("back", heading + np.pi, -rho)):
            for elbow, sign in (("plus", 1.0), ("minus", -1.0)):
                q3 = np.arctan2(sign * s3, c3)
                q2 = np.arctan2(-z, u) - np.arctan2(
                    self.l3 * np.sin(q3), self.l2 + self.l3 * np.cos(q3)
                )
                out[f"{side}_{elbow}"] = wrap_angle(np.array([q1, q2, q3]))
        return out

    def ik_branch(self, p: Any, branch: str = "elbow_up") -> np.ndarray:
        """The solution of :meth:`ik` on one branch (a name of :attr:`branches` or an alias)."""
        key = self.aliases.get(branch, branch) if isinstance(branch, str) else branch
        if key not in self.branches:
            raise branch_error(branch, self.branches, self.aliases)
        return self.ik(p)[key]

    # ------------------------------------------------------------------ dynamics
    def _inertia_terms(self) -> tuple[float, float, float]:
        a = (self.m2 / 3.0 + self.m3) * self.l2**2
        b = self.m3 * self.l2 * self.l3
        d = self.m3 * self.l3**2 / 3.0
        return a, b, d

    def _dm11(self, q: np.ndarray) -> tuple[float, float]:
        """Partial derivatives of M11 with respect to q2 and q3."""
        a, b, d = self._inertia_terms()
        _, q2, q3 = q
        dq2 = -a * np.sin(2 * q2) - b * np.sin(2 * q2 + q3) - d * np.sin(2 * q2 + 2 * q3)
        dq3 = -b * np.cos(q2) * np.sin(q2 + q3) - d * np.sin(2 * q2 + 2 * q3)
        return dq2, dq3

    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space inertia matrix M(q) (kg m^2), shape (3, 3), armature included."""
        q = self._q(q)
        a, b, d = self._inertia_terms()
        jm = np.asarray(self.armature, dtype=float)
        c2, c3, c23 = np.cos(q[1]), np.cos(q[2]), np.cos(q[1] + q[2])
        m11 = jm[0] + self.i1zz + a * c2**2 + b * c2 * c23 + d * c23**2
        m22 = jm[1] + a + d + b * c3
        m23 = d + 0.5 * b * c3
        m33 = jm[2] + d
        return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])

    def coriolis(self, q: Any, v: Any) -> np.ndarray:
        """Centrifugal and Coriolis torques C(q, v) v (N m), shape (3,)."""
        q = self._q(q)
        v1, v2, v3 = self._q(v, "v")
        dq2, dq3 = self._dm11(q)
        h = 0.5 * self.m3 * self.l2 * self.l3 * np.sin(q[2])
        return np.array(
            [
                dq2 * v1 * v2 + dq3 * v1 * v3,
                -0.5 * dq2 * v1**2 - 2.0 * h * v2 * v3 - h * v3**2,
                -0.5 * dq3 * v1**2 + h * v2**2,
            ]
        )

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques G(q) (N m), shape (3,); zero on the vertical waist axis."""
        q = self._q(q)
        c2, c23 = np.cos(q[1]), np.cos(q[1] + q[2])
        g3 = -self.g * 0.5 * self.m3 * self.l3 * c23
        g2 = -self.g * (0.5 * self.m2 + self.m3) * self.l2 * c2 + g3
        return np.array([0.0, g2, g3])


#: The thesis's CRS-like arm with SPEC's parameters (10 in links, 1 kg, 200e-6 kg m^2 motors).
crs_3dof = CrsThreeDof()
