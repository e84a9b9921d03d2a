"""What both closed-form models share: units, angle wrapping, argument checks."""

from __future__ import annotations

from typing import Any

import numpy as np

from robots.errors import InvalidParameter
from robots.validate import as_vector

__all__ = ["G0", "INCH", "REACH_RTOL", "SINGULAR_ATOL", "as_point", "branch_error", "wrap_angle"]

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
