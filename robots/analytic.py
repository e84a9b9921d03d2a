r"""Closed-form models of the two thesis arms, in pure numpy (SPEC sections 1-4).

They exist as independent oracles for the Pinocchio models and for analytic inverse kinematics;
the library's engine is Pinocchio. Everything is SI (m, rad, kg, N m) and in the **world frame**
of the matching URDF model:

- :data:`planar_2link`: the 2-link planar arm, world = the thesis's base frame, the arm in the
  plane z = 0, gravity along -y. Points are 3-vectors (z = 0); inputs may also be given as (x, y).
- :data:`crs_3dof`: the CRS-like articulated arm (waist, shoulder, elbow), Craig's modified D-H
  with :math:`\alpha_1 = -90^\circ` (positive :math:`\theta_2` swings the arm down). World = the
  floor frame of Fig 4.12: the thesis's frame 0 sits at the shoulder, ``base_height`` = l1 above
  the world origin. Gravity along -z.

Dynamics are those of uniform slender rods with the centre of mass at half length, and for the CRS
arm a direct-drive motor inertia (``armature``) on each joint. Two torque equations printed in the
thesis are wrong (SPEC 4.2, 4.3); these follow the physics.

Notation: ``c12 = cos(q1 + q2)``, ``s23 = sin(q2 + q3)``, ... ``coriolis(q, v)`` returns the vector
:math:`C(q, \dot q)\dot q` (Craig's :math:`B(q)[\dot q\dot q] + C(q)[\dot q^2]`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from robots.errors import InvalidParameter, SingularTargetError, UnreachableError
from robots.validate import as_vector

__all__ = ["CrsThreeDof", "PlanarTwoLink", "crs_3dof", "planar_2link", "wrap_angle"]

INCH = 0.0254  # m
G0 = 9.81  # m/s^2, the thesis prints no value (SPEC 1.1)

# Relative slack for targets that sit on a reach boundary up to rounding.
_REACH_RTOL = 1e-9
# A target closer than this to a singular axis (m) leaves an angle undetermined.
_SINGULAR_ATOL = 1e-9


def wrap_angle(q: Any) -> np.ndarray:
    """Wrap angles (rad) to the interval (-pi, pi]."""
    q = np.asarray(q, dtype=float)
    return np.pi - np.mod(np.pi - q, 2.0 * np.pi)


def _point(name: str, p: Any, planar: bool) -> np.ndarray:
    """A world point as shape (3,); the planar arm also takes (x, y)."""
    p = as_vector(name, p, (2, 3) if planar else 3)
    return np.array([p[0], p[1], 0.0]) if p.shape[0] == 2 else p


def _branch_error(branch: Any, names: tuple[str, ...], aliases: dict[str, str]) -> InvalidParameter:
    valid = ", ".join(repr(b) for b in (*names, *aliases))
    return InvalidParameter("branch", branch, f"one of {valid}")


@dataclass(frozen=True)
class PlanarTwoLink:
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

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        return as_vector(name, q, 2)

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
        f = _point("f", f, planar=True)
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
        p = _point("p", p, planar=True)
        reach = (abs(self.l1 - self.l2), self.l1 + self.l2)
        tol = _REACH_RTOL * reach[1]
        if abs(p[2]) > tol:
            raise UnreachableError(
                p, float(np.linalg.norm(p)), reach, abs(p[2]), what="it is out of the plane z = 0"
            )
        x, y = p[0], p[1]
        r = float(np.hypot(x, y))
        if r > reach[1] + tol or r < reach[0] - tol:
            excess = r - reach[1] if r > reach[1] else reach[0] - r
            raise UnreachableError(p, r, reach, excess)
        if r <= _SINGULAR_ATOL:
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
            raise _branch_error(branch, self.branches, {})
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

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> np.ndarray:
        """Joint torques ``tau = M(q) a + C(q, v) v + G(q)`` (N m), shape (2,)."""
        return self.mass_matrix(q) @ self._q(a, "a") + self.coriolis(q, v) + self.gravity(q)

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> np.ndarray:
        """Joint accelerations ``M^-1 (tau - C v - G)`` (rad/s^2), shape (2,)."""
        rhs = self._q(tau, "tau") - self.coriolis(q, v) - self.gravity(q)
        return np.linalg.solve(self.mass_matrix(q), rhs)


@dataclass(frozen=True)
class CrsThreeDof:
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

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        return as_vector(name, q, 3)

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
        f = _point("f", f, planar=False)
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
        p = _point("p", p, planar=False)
        x, y = p[0], p[1]
        z = p[2] - self.l1  # thesis frame 0, at the shoulder
        reach = (abs(self.l2 - self.l3), self.l2 + self.l3)
        tol = _REACH_RTOL * reach[1]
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
        if r <= _SINGULAR_ATOL:
            raise SingularTargetError(p, "with equal links the shoulder is reached with any q2")
        if rho <= _SINGULAR_ATOL:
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
            raise _branch_error(branch, self.branches, self.aliases)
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

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> np.ndarray:
        """Joint torques ``tau = M(q) a + C(q, v) v + G(q)`` (N m), shape (3,)."""
        return self.mass_matrix(q) @ self._q(a, "a") + self.coriolis(q, v) + self.gravity(q)

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> np.ndarray:
        """Joint accelerations ``M^-1 (tau - C v - G)`` (rad/s^2), shape (3,)."""
        rhs = self._q(tau, "tau") - self.coriolis(q, v) - self.gravity(q)
        return np.linalg.solve(self.mass_matrix(q), rhs)


#: The thesis's planar arm with SPEC's parameters (1 m links, 1 kg, g = 9.81).
planar_2link = PlanarTwoLink()
#: The thesis's CRS-like arm with SPEC's parameters (10 in links, 1 kg, 200e-6 kg m^2 motors).
crs_3dof = CrsThreeDof()
