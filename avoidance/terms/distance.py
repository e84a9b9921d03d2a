r"""The distance rows: every (point, obstacle) pair kept at least ``d_s`` from its obstacle.

On the applied (first-stage) acceleration ``a``, one row per pair ``g J a >= bound`` while the
pair is near (:attr:`~avoidance.terms.pairs.PairTerms.near`), each family with its own bound
from :mod:`~avoidance.terms.formulas`:

- :class:`DistanceBarrier`: the second-order barrier :math:`\ddot d + (a_0 + a_1)\dot d +
  a_0 a_1 (d - d_s) \ge 0`;
- :class:`NextTickDistance`: the distance after one tick, to second order, at least ``d_s``;
- :class:`BrakingApproach`: a pair approaches no faster than it can stop at a deceleration;
- :class:`~avoidance.qp.pieces.Tightest` of any of them: one row with the tightest bound.

Along a horizon (the look-ahead form): :class:`KnotDistance`, the distance at every knot
linearised in the knot's joint displacement, and :class:`TerminalBraking`, the last knot able to
stop before its obstacle, :math:`d_N + (T_b/2)\,\dot d_N \ge d_s`.

Each reads the tick's ``state.pairs`` (:class:`~avoidance.terms.pairs.PairTerms`) or
``state.knot_pairs`` (:class:`~avoidance.terms.pairs.KnotPairs`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from avoidance.qp.pieces import Entries, Rows, Soft, dense_entries
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block
from avoidance.terms import formulas
from avoidance.terms.pairs import PairNames

__all__ = [
    "BrakingApproach",
    "DistanceBarrier",
    "KnotDistance",
    "NextTickDistance",
    "PairRows",
    "TerminalBraking",
]


class PairRows(Rows):
    """One row per pair on ``block`` (the applied acceleration): ``g J a >= bound``.

    Args:
        name: The family's name.
        names: The pairs' names.
        block: The first stage's acceleration block.
        safety: ``d_s`` (m).
        soft: How the relaxed fallback softens it (None: hard).
        tolerance: Acceptance tolerance of a row (m/s^2).
    """

    def __init__(
        self,
        name: str,
        names: PairNames,
        block: Block,
        *,
        safety: float = 0.0,
        soft: Soft | None = None,
        tolerance: float = np.inf,
    ) -> None:
        super().__init__(names.count)
        self.name, self.names, self.block = name, names, block
        self.safety, self.soft, self._tolerance = float(safety), soft, float(tolerance)
        self.pairs = np.arange(self.size)

    def entries(self) -> Entries:
        """Each pair's row ``g J`` over the block."""
        return Entries(*dense_entries(self.block, self.size))

    def tolerance(self) -> float:
        """See :meth:`Rows.tolerance`."""
        return self._tolerance

    def label(self, row: int) -> str:
        """``"barrier[tool, wall x = 0.3 m]"``."""
        return f"{self.name}[{self.names.label(row)}]"

    def bound(self, state: TickState) -> np.ndarray:
        """The lower bound of every pair's row (m/s^2), whether near or not."""
        raise NotImplementedError

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``: the bound where the pair is near, no bound elsewhere."""
        lower = np.where(state.pairs.near, self.bound(state), -np.inf)
        return lower, np.full(self.size, np.inf)

    def fill_values(self, state: TickState, out: np.ndarray) -> None:
        """The rows ``g J``."""
        out[:] = state.pairs.rows.reshape(-1)


class DistanceBarrier(PairRows):
    """The second-order barrier of gains ``(a0, a1)`` (1/s) on every pair."""

    def __init__(
        self, names: PairNames, block: Block, gains: tuple[float, float], **kw: Any
    ) -> None:
        super().__init__("barrier", names, block, **kw)
        self.c0, self.c1 = gains[0] * gains[1], gains[0] + gains[1]

    def bound(self, state: TickState) -> np.ndarray:
        """See :func:`~avoidance.terms.formulas.barrier_bound`."""
        p = state.pairs
        return formulas.barrier_bound(p.d - self.safety, p.d_dot, p.d_ddot0, self.c0, self.c1)


class NextTickDistance(PairRows):
    """The distance after one control period ``dt`` (s), to second order, at least ``d_s``."""

    def __init__(self, names: PairNames, block: Block, dt: float, **kw: Any) -> None:
        super().__init__("next_tick", names, block, **kw)
        self.dt = float(dt)

    def bound(self, state: TickState) -> np.ndarray:
        """See :func:`~avoidance.terms.formulas.next_tick_bound`."""
        p = state.pairs
        return formulas.next_tick_bound(p.d - self.safety, p.d_dot, p.d_ddot0, self.dt)


class BrakingApproach(PairRows):
    """An approach no faster than a stop at ``deceleration`` (m/s^2) allows, barrier gain (1/s).

    Where the tick's pairs carry their own deceleration from the torque limits
    (:attr:`~avoidance.terms.pairs.PairTerms.braking`), each pair's is used instead.
    """

    def __init__(
        self, names: PairNames, block: Block, deceleration: float, gain: float, **kw: Any
    ) -> None:
        super().__init__("braking", names, block, **kw)
        self.b, self.k = float(deceleration), float(gain)

    def bound(self, state: TickState) -> np.ndarray:
        """See :func:`~avoidance.terms.formulas.braking_bound`."""
        p = state.pairs
        b = self.b if p.braking is None else p.braking
        return formulas.braking_bound(p.d - self.safety, p.d_dot, p.d_ddot0, b, self.k)


class KnotDistance(Rows):
    """The linearised distance at every knot: ``g J delta_k >= d_s - d_k + g J delta_bar_k``.

    Args:
        names: The pairs' names.
        knots: The knots' joint-displacement blocks ``dq1 .. dqN``.
    """

    name = "knot_distance"

    def __init__(self, names: PairNames, knots: list[Block]) -> None:
        super().__init__(names.count * len(knots))
        self.names, self.knots = names, knots
        self.pairs = np.tile(np.arange(names.count), len(knots))

    def entries(self) -> Entries:
        """Per knot, per pair, the row over the knot's displacement."""
        P = self.names.count
        parts = [dense_entries(b, P, k * P) for k, b in enumerate(self.knots)]
        return Entries(np.concatenate([r for r, _ in parts]), np.concatenate([c for _, c in parts]))

    def label(self, row: int) -> str:
        """``"knot_distance[knot 3, tool, wall x = 0.3 m]"``."""
        k, pair = divmod(row, max(self.names.count, 1))
        return f"{self.name}[knot {k + 1}, {self.names.label(pair)}]"

    def fill(self, state: TickState) -> None:
        """Rows and bounds of ``state.knot_pairs`` (on rows only)."""
        kp = state.knot_pairs
        self.values[:] = kp.rows.reshape(-1)
        self.lower[:] = np.where(kp.on, kp.bound, -np.inf).reshape(-1)
        self.upper[:] = np.inf


class TerminalBraking(Rows):
    """The last knot able to stop before its obstacle: ``d_N + (T_b / 2) d_dot_N >= d_s``.

    At a constant deceleration lasting ``braking_time`` (s) the point stops ``T_b d_dot / 2``
    beyond where it is; the row is on when that is nearer than ``activation`` (m) or the
    pair's last knot row is on.
    """

    name = "terminal"

    def __init__(
        self,
        names: PairNames,
        last: Block,
        last_velocity: Block,
        braking_time: float,
        activation: float,
    ) -> None:
        super().__init__(names.count)
        self.names, self.last, self.last_velocity = names, last, last_velocity
        self.half = 0.5 * float(braking_time)
        self.activation = float(activation)
        self.pairs = np.arange(self.size)

    def entries(self) -> Entries:
        """Per pair, its row over the last displacement, then over the last velocity."""
        n = self.last.size
        rows = np.repeat(np.arange(self.size), 2 * n)
        cols = np.tile(np.concatenate([self.last.columns, self.last_velocity.columns]), self.size)
        return Entries(rows, cols)

    def label(self, row: int) -> str:
        """``"terminal[tool, wall x = 0.3 m]"``."""
        return f"{self.name}[{self.names.label(row)}]"

    def fill(self, state: TickState) -> None:
        """From the last knot of ``state.knot_pairs`` and the plan's last velocity."""
        kp = state.knot_pairs
        last = kp.rows[-1]
        self.values[:] = np.concatenate([last, self.half * last], axis=1).reshape(-1)
        v_last = state.plan[self.last_velocity.slice]
        stop = kp.d[-1] + self.half * (last @ v_last)
        on = (stop < self.activation) | kp.on[-1]
        self.lower[:] = np.where(on, kp.bound[-1], -np.inf)
        self.upper[:] = np.inf
