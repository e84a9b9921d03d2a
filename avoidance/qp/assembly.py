"""The QP of a list of pieces: its CSC structure built once from their declarations.

:class:`Assembly` lays the row families out one after the other, unions the cost terms' blocks
of ``P``, builds both CSC matrices once (OSQP keeps that sparsity) and gives each piece views of
its values and bounds. Every tick :meth:`Assembly.fill` asks every piece to fill and
:meth:`Assembly.data` returns what OSQP's ``update`` takes, scaled by the variables' units.

Written once here, for every QP made of pieces: :meth:`~Assembly.row_name`, the soft rows and
their scales (from which :mod:`avoidance.qp.relaxed` derives the relaxed fallback), the
acceptance tolerances and :meth:`~Assembly.misses`, and the binding state
(:meth:`~Assembly.binding`, :meth:`~Assembly.pair_state`) that diagnostics and playback show.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np

from avoidance.qp.pieces import Cost, Rows
from avoidance.qp.sparse import csc_with_map
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block, Variables
from avoidance.qp.workspace import OSQP_INFINITY
from robots.errors import InvalidParameter

__all__ = ["BINDING", "Assembly"]

#: A row is binding when its multiplier exceeds this, relative to ``1 + max |y|``.
BINDING = 1e-8


class Assembly:
    """A QP assembled from pieces (see the module docstring).

    Args:
        variables: The decision vector's blocks.
        costs: The cost terms; those with ``relaxed`` set fill first.
        rows: The row families, in row order.
        relaxed_block: The block the relaxed fallback solves for: the relaxed cost terms' part
            on it is kept after they fill (:attr:`relaxed_hessian`, :attr:`relaxed_linear`).

    Attributes:
        nx: Number of variables.
        n_rows: Number of rows.
        P, A: The CSC matrices (scaled values after :meth:`data`).
        hessian: The dense cost Hessian the costs fill (nx, nx), unscaled.
        linear: The cost's linear term (nx,), unscaled.
        lower, upper: The bounds (n_rows,).
        tolerance: Per row, how far a solution may miss it (inf: not checked).
        scale: The variables' units ``D`` (nx,): ``x = D x_hat``.
    """

    def __init__(
        self,
        variables: Variables,
        costs: Sequence[Cost],
        rows: Sequence[Rows],
        *,
        relaxed_block: Block | None = None,
    ) -> None:
        self.variables = variables
        self.costs = sorted(costs, key=lambda c: not c.relaxed)  # relaxed terms first
        self.rows = list(rows)
        self.nx = variables.size
        self.scale = variables.scale()
        self.relaxed_block = relaxed_block
        self._lay_out_hessian()
        self._lay_out_rows()
        self.hessian = np.zeros((self.nx, self.nx))
        self.linear = np.zeros(self.nx)
        self.relaxed_hessian = np.zeros((0, 0))
        self.relaxed_linear = np.zeros(0)
        self._n_relaxed = sum(1 for c in self.costs if c.relaxed)

    # ------------------------------------------------------------------ structure
    def _lay_out_hessian(self) -> None:
        pairs: dict[tuple[int, int], tuple[Block, Block]] = {}
        for cost in self.costs:
            for bi, bj in cost.blocks():
                if bi.start > bj.start:
                    raise InvalidParameter(
                        "blocks", (bi.name, bj.name), "(row, column) pairs in the upper triangle"
                    )
                pairs[(bi.start, bj.start)] = (bi, bj)
        rows, cols = [], []
        for key in sorted(pairs):
            bi, bj = pairs[key]
            if bi is bj or bi.start == bj.start:
                iu, ju = np.triu_indices(bi.size)
                rows.append(bi.start + iu)
                cols.append(bi.start + ju)
            else:
                rr, cc = np.meshgrid(bi.columns, bj.columns, indexing="ij")
                rows.append(rr.ravel())
                cols.append(cc.ravel())
        self.p_rows = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
        self.p_cols = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
        shape = (self.nx, self.nx)
        self.P, self.p_perm = csc_with_map(
            self.p_rows, self.p_cols, np.ones(len(self.p_rows)), shape
        )
        self.p_scale = self.scale[self.p_rows] * self.scale[self.p_cols]

    def _lay_out_rows(self) -> None:
        rows, cols, values, tolerance = [], [], [], []
        self.starts: list[int] = []
        r, e = 0, 0
        filled = []
        for piece in self.rows:
            entries = piece.entries()
            piece.rows = slice(r, r + piece.size)
            rows.append(np.asarray(entries.rows) + r)
            cols.append(np.asarray(entries.cols))
            count = len(entries.rows)
            values.append(np.zeros(count) if entries.values is None else entries.values)
            filled.append((piece, slice(e, e + count)))
            tol = np.broadcast_to(np.asarray(piece.tolerance(), dtype=float), (piece.size,))
            tolerance.append(tol)
            self.starts.append(r)
            r += piece.size
            e += count
        self.n_rows = r
        self.a_rows = np.concatenate(rows) if rows else np.zeros(0, dtype=int)
        self.a_cols = np.concatenate(cols) if cols else np.zeros(0, dtype=int)
        self.entries = np.concatenate(values) if values else np.zeros(0)
        self.tolerance = np.concatenate(tolerance) if tolerance else np.zeros(0)
        self.lower = np.zeros(r)
        self.upper = np.zeros(r)
        for piece, seg in filled:
            piece.values = self.entries[seg]
            piece.lower = self.lower[piece.rows]
            piece.upper = self.upper[piece.rows]
        shape = (self.n_rows, self.nx)
        self.A, self.a_perm = csc_with_map(self.a_rows, self.a_cols, self.entries, shape)
        self.a_scale = self.scale[self.a_cols]
        self.A.data *= self.a_scale[self.a_perm]
        self._checked = np.flatnonzero(np.isfinite(self.tolerance))

    # ------------------------------------------------------------------ the tick
    def fill(self, state: TickState) -> None:
        """Every piece fills for this tick: the costs (relaxed ones first), then the rows."""
        H, q = self.hessian, self.linear
        H.fill(0.0)
        q.fill(0.0)
        for i, cost in enumerate(self.costs):
            if i == self._n_relaxed and self.relaxed_block is not None:
                self._keep_relaxed_cost()
            cost.fill(state, H, q)
        if self._n_relaxed == len(self.costs) and self.relaxed_block is not None:
            self._keep_relaxed_cost()
        for piece in self.rows:
            piece.fill(state)

    def _keep_relaxed_cost(self) -> None:
        s = self.relaxed_block.slice
        self.relaxed_hessian = self.hessian[s, s].copy()
        self.relaxed_linear = self.linear[s].copy()

    def relaxed_from_data(self) -> None:
        """Keep the relaxed cost from the current data, for a QP whose kernel filled it.

        Every cost term must be marked ``relaxed`` (the whole cost is the relaxed one).
        """
        if self._n_relaxed != len(self.costs) or self.relaxed_block is None:
            raise InvalidParameter("costs", self.costs, "relaxed cost terms only")
        H = np.zeros((self.nx, self.nx))
        rows = self.P.indices
        cols = np.repeat(np.arange(self.nx), np.diff(self.P.indptr))
        H[rows, cols] = self.P.data / (self.scale[rows] * self.scale[cols])
        s = self.relaxed_block.slice
        self.relaxed_hessian = H[s, s]
        self.relaxed_linear = self.linear[s] / self.scale[s]

    def data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Px, q, Ax, l, u)`` for OSQP, scaled (matrices in CSC data order).

        The matrices :attr:`P` and :attr:`A` hold the same values afterwards.
        """
        Px = (self.hessian[self.p_rows, self.p_cols] * self.p_scale)[self.p_perm]
        Ax = (self.entries * self.a_scale)[self.a_perm]
        self.P.data[:] = Px
        self.A.data[:] = Ax
        return Px, self.linear * self.scale, Ax, self.lower, self.upper

    # ------------------------------------------------------------------ reading a solution
    def misses(self, x_hat: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """How far each checked row misses its bounds at ``x_hat``, in units of its tolerance.

        Uses the matrix of the last :meth:`data` (or of the fused kernel that fills :attr:`A`).
        Returns one value per row of ``rows`` (default the checked rows): 0 where it holds.
        """
        rows = self._checked if rows is None else rows
        Ax = self.A @ x_hat
        lo, hi = self.lower[rows], self.upper[rows]
        miss = np.maximum(np.maximum(lo - Ax[rows], Ax[rows] - hi), 0.0)
        return miss / self.tolerance[rows]

    def worst_miss(self, x_hat: np.ndarray, rows: np.ndarray | None = None) -> tuple[float, list]:
        """The worst :meth:`misses` (in tolerances) and the rows missed by more than one."""
        rows = self._checked if rows is None else rows
        miss = self.misses(x_hat, rows)
        if not miss.size:
            return 0.0, []
        return float(miss.max()), rows[miss > 1.0].tolist()

    def binding(self, y: np.ndarray) -> np.ndarray:
        """Rows at a bound in a solution with multipliers ``y``: ``|y| > BINDING (1 + max|y|)``."""
        y = np.abs(y)
        return y > BINDING * (1.0 + (y.max() if y.size else 0.0))

    def pairs_on(self, n_pairs: int) -> tuple[np.ndarray, int]:
        """Which pairs have a row on (a finite lower bound) this tick, and how many rows are on."""
        on = np.zeros(n_pairs, dtype=bool)
        count = 0
        for piece in self.rows:
            if piece.pairs is None:
                continue
            active = piece.lower > -OSQP_INFINITY
            count += int(active.sum())
            on[piece.pairs[active]] = True
        return on, count

    def pair_state(
        self, n_pairs: int, on: np.ndarray, y: np.ndarray | None
    ) -> tuple[np.ndarray, int]:
        """Per (point, obstacle) pair: 0 free, 1 rows on, 2 a row binding; and the binding count.

        Args:
            n_pairs: Number of pairs.
            on: Which pairs have a row switched on, shape (n_pairs,).
            y: The multipliers of the accepted solution, or None (nothing binds).
        """
        state = on.astype(np.int8)
        if y is None or not n_pairs:
            return state, 0
        bound = self.binding(y)
        count = 0
        for piece in self.rows:
            if piece.pairs is None:
                continue
            hit = bound[piece.rows]
            count += int(hit.sum())
            state[piece.pairs[hit]] = 2
        return state, count

    # ------------------------------------------------------------------ naming
    def row_name(self, row: int) -> str:
        """A readable name of row ``row`` (e.g. ``"barrier[tool, wall x = 0.3 m]"``)."""
        if not isinstance(row, (int, np.integer)) or not 0 <= row < self.n_rows:
            raise InvalidParameter("row", row, f"a row index in [0, {self.n_rows})")
        i = bisect.bisect_right(self.starts, int(row)) - 1
        return self.rows[i].label(int(row) - self.starts[i])
