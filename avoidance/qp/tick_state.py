"""What a tick's pieces read: the state and what the tick computed from it, as one typed value.

Every piece's ``fill`` (a cost's, a row family's) takes a :class:`TickState`. The single-step
tick fills the first six fields (its own kernels fill the rest of its QP); the look-ahead QP
fills them all, at its knots. A field a form does not compute is None.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["TickState"]


@dataclass(slots=True)
class TickState:
    """One tick's state and what its pieces read of it.

    Attributes:
        q: Configuration (rad), (nq,).
        v: Velocity (rad/s), (nv,).
        t: Time (s).
        M: Joint-space inertia (kg m^2), (nv, nv), symmetric (the look-ahead's: (N, nv, nv),
            one a knot).
        h: Nonlinear effects, the observer's estimate taken off (N m), (nv,) (or one a knot).
        a_applied: The last tick's acceleration (rad/s^2), (nv,), or None.
        plan: The look-ahead's linearisation point, its decision vector (mixed units: the
            variables' blocks), or None.
        pairs: The point-obstacle pairs now (:class:`~avoidance.terms.pairs.PairTerms`).
        knot_pairs: The pairs at the knots (:class:`~avoidance.terms.pairs.KnotPairs`).
        task: The task's targets at the knots (:class:`~avoidance.terms.tasks.TaskTargets`).
        clearance_gradients: The null-space term's clearance gradients, (stages, nv).
        nullspace_jacobians: The task Jacobian a stage's null space is of, (stages, m, nv).
        torque_rows: The torque rows' coefficients (N m per variable), per knot.
        torque_offset: Their offsets (N m), per knot.
        posture_error: The posture pull's error (rad), (nv,), or None.
    """

    q: np.ndarray
    v: np.ndarray
    t: float
    M: np.ndarray | None = None
    h: np.ndarray | None = None
    a_applied: np.ndarray | None = None
    plan: np.ndarray | None = None
    pairs: Any = None
    knot_pairs: Any = None
    task: Any = None
    clearance_gradients: np.ndarray | None = None
    nullspace_jacobians: np.ndarray | None = None
    torque_rows: np.ndarray | None = None
    torque_offset: np.ndarray | None = None
    posture_error: np.ndarray | None = None
