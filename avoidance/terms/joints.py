"""The joint rows: position limits as a second-order barrier and as bounds, velocity limits.

- :class:`JointBarrier`: on the applied acceleration, the barrier of gains ``(b0, b1)`` (1/s) that
  keeps every joint within its position limits (:func:`~avoidance.terms.formulas.
  joint_barrier_lower` and ``_upper``);
- :class:`NextTickVelocity`: on the applied acceleration, the velocity after one tick within
  the velocity limits, ``(-v_max - v) / dt <= a <= (v_max - v) / dt``;
- :class:`JointPositionBounds`, :class:`JointVelocityBounds`: the knots' displacements and
  velocities of a horizon within the limits.

All read the tick's ``state.q`` (rad) and ``state.v`` (rad/s); limits are arrays of shape
(nv,), ``inf`` where there is none. A model whose nq differs from nv has no position rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from avoidance.qp.pieces import Entries, Rows, Soft, diagonal_entries
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block
from avoidance.terms import formulas

__all__ = ["JointBarrier", "JointPositionBounds", "JointVelocityBounds", "NextTickVelocity"]


class _JointRows(Rows):
    """Identity rows on some blocks, one per joint and block; constant entries."""

    def __init__(
        self,
        name: str,
        blocks: Sequence[Block],
        joints: Sequence[str],
        *,
        soft: Soft | None = None,
        tolerance: float = np.inf,
    ) -> None:
        super().__init__(sum(b.size for b in blocks))
        self.name, self.blocks, self.joints = name, list(blocks), list(joints)
        self.soft, self._tolerance = soft, float(tolerance)

    def entries(self) -> Entries:
        """The identity on each block, one after the other."""
        parts, r = [], 0
        for b in self.blocks:
            parts.append(diagonal_entries(b, r))
            r += b.size
        rows = np.concatenate([p[0] for p in parts])
        return Entries(rows, np.concatenate([p[1] for p in parts]), np.ones(len(rows)))

    def tolerance(self) -> float:
        """See :meth:`Rows.tolerance`."""
        return self._tolerance

    def label(self, row: int) -> str:
        """``"joint_barrier[shoulder]"``, or with the stage for several blocks."""
        n = len(self.joints)
        if len(self.blocks) == 1:
            return f"{self.name}[{self.joints[row]}]"
        return f"{self.name}[stage {row // n}, {self.joints[row % n]}]"


class JointBarrier(_JointRows):
    """The second-order barrier on the position limits ``q_min``, ``q_max`` (rad)."""

    def __init__(
        self,
        block: Block,
        joints: Sequence[str],
        q_min: np.ndarray,
        q_max: np.ndarray,
        gains: tuple[float, float],
        *,
        limited: bool = True,
        **kw: Any,
    ) -> None:
        super().__init__(kw.pop("name", "joint_barrier"), [block], joints, **kw)
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        self.b0, self.b1 = gains
        self.limited = limited and bool(np.any(np.isfinite(self.q_min) | np.isfinite(self.q_max)))

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """Where a limit exists, the barrier's bound; elsewhere none."""
        if not self.limited:
            return np.full(self.size, -np.inf), np.full(self.size, np.inf)
        q, v, b0, b1 = state.q, state.v, self.b0, self.b1
        with np.errstate(invalid="ignore"):
            lo = formulas.joint_barrier_lower(q, v, self.q_min, b0, b1)
            hi = formulas.joint_barrier_upper(q, v, self.q_max, b0, b1)
        lower = np.where(np.isfinite(self.q_min), lo, -np.inf)
        return lower, np.where(np.isfinite(self.q_max), hi, np.inf)


class NextTickVelocity(_JointRows):
    """The velocity after one tick ``dt`` (s) within ``v_max`` (rad/s)."""

    def __init__(
        self, block: Block, joints: Sequence[str], v_max: np.ndarray, dt: float, **kw: Any
    ) -> None:
        super().__init__(kw.pop("name", "next_tick_velocity"), [block], joints, **kw)
        self.v_max, self.dt = np.asarray(v_max, float), float(dt)

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """``(-v_max - v) / dt`` and ``(v_max - v) / dt`` (inf where there is no limit)."""
        v = state.v
        return (-self.v_max - v) / self.dt, (self.v_max - v) / self.dt


class JointPositionBounds(_JointRows):
    """Every knot's joint displacement ``delta_k`` within ``q_min - q .. q_max - q``."""

    def __init__(
        self, knots: Sequence[Block], joints: Sequence[str], q_min: np.ndarray, q_max: np.ndarray
    ) -> None:
        super().__init__("joint_position", knots, joints)
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """The limits relative to the measured ``state.q``."""
        count = len(self.blocks)
        if state.q.shape != self.q_min.shape:  # nq != nv: no position limits
            return np.full(self.size, -np.inf), np.full(self.size, np.inf)
        return np.tile(self.q_min - state.q, count), np.tile(self.q_max - state.q, count)


class JointVelocityBounds(_JointRows):
    """Every knot's joint velocity within ``+-v_max`` (rad/s)."""

    def __init__(self, knots: Sequence[Block], joints: Sequence[str], v_max: np.ndarray) -> None:
        super().__init__("joint_velocity", knots, joints)
        self._upper = np.tile(np.asarray(v_max, float), len(knots))

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """The velocity limits at every knot."""
        return -self._upper, self._upper
