"""What both closed-form models share: units, angle wrapping, argument checks, dynamics."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_vector

__all__ = [
    "G0",
    "INCH",
    "REACH_RTOL",
    "SINGULAR_ATOL",
    "ClosedFormArm",
    "as_point",
    "branch_error",
    "wrap_angle",
]

INCH = 0.0254  # m
G0 = 9.81  # m/s^2, the thesis prints no value (SPEC 1.1)

# Relative slack for targets that sit on a reach boundary up to rounding.
REACH_RTOL = 1e-9
# A target closer than this to a singular axis (m) leaves an angle undetermined.
SINGULAR_ATOL = 1e-9


def wrap_angle(q: Any) -> np.ndarray:
    """Wrap angles (rad) to the interval (-pi, pi]."""
    q = np.asarray(q, dtype=float)
    return np.pi - np.mod(np.pi - q, 2.0 * np.pi)


def as_point(name: str, p: Any, planar: bool) -> np.ndarray:
    """A world point as shape (3,); the planar arm also takes (x, y)."""
    p = as_vector(name, p, (2, 3) if planar else 3)
    return np.array([p[0], p[1], 0.0]) if p.shape[0] == 2 else p


def branch_error(branch: Any, names: tuple[str, ...], aliases: dict[str, str]) -> InvalidParameter:
    """The error for an unknown IK branch, naming the valid ones."""
    valid = ", ".join(repr(b) for b in (*names, *aliases))
    return InvalidParameter("branch", branch, f"one of {valid}")


class ClosedFormArm:
    """The base of the closed-form arms: their joint vectors checked, and the dynamics.

    A subclass gives ``n`` (its joints) and ``mass_matrix``, ``coriolis`` and ``gravity``;
    the inverse and forward dynamics follow from them.
    """

    n: ClassVar[int]

    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        return as_vector(name, q, self.n)

    def mass_matrix(self, q: Any) -> np.ndarray:
        """Joint-space inertia matrix M(q) (kg m^2), (n, n): the arm's own."""
        raise NotImplementedError

    def coriolis(self, q: Any, v: Any) -> np.ndarray:
        """Centrifugal and Coriolis torques C(q, v) v (N m), (n,): the arm's own."""
        raise NotImplementedError

    def gravity(self, q: Any) -> np.ndarray:
        """Gravity torques G(q) (N m), (n,): the arm's own."""
        raise NotImplementedError

    def inverse_dynamics(self, q: Any, v: Any, a: Any) -> np.ndarray:
        """Joint torques ``tau = M(q) a + C(q, v) v + G(q)`` (N m), shape (n,)."""
        return self.mass_matrix(q) @ self._q(a, "a") + self.coriolis(q, v) + self.gravity(q)

    def forward_dynamics(self, q: Any, v: Any, tau: Any) -> np.ndarray:
        """Joint accelerations ``M^-1 (tau - C v - G)`` (rad/s^2), shape (n,)."""
        rhs = self._q(tau, "tau") - self.coriolis(q, v) - self.gravity(q)
        return np.linalg.solve(self.mass_matrix(q), rhs)
