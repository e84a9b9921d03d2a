"""The fixed sparsity of ``"global-optimize"``'s QP over the whole motion, built once.

Variables per tick ``k = 0..K``: ``q_k``, ``u_k = v_k dt`` and (``k < K``) ``w_k = a_k dt^2``,
all in rad, so that the double-integrator rows ``q_{k+1} = q_k + u_k + w_k / 2``,
``u_{k+1} = u_k + w_k`` have unit coefficients and OSQP sees a well-scaled problem. Rows, in
order: the double integrator, rest at the start, joint position limits at every tick, the
linearised distance of every (point, wall) pair at every tick and at the middle of every tick.
The *elastic* variant gives every distance row a slack ``s >= 0`` with an exact L1 penalty.
:class:`OptimizeStructure` builds both CSC structures with their value maps
(:func:`~avoidance.qp.sparse.csc_with_map`).
"""

from __future__ import annotations

import numpy as np

from avoidance.qp.sparse import csc_with_map

__all__ = ["OptimizeStructure"]


class OptimizeStructure:
    """The QP's layout for ``K`` intervals, ``n`` joints and ``pairs`` (point, wall) pairs.

    Attributes:
        nx: Variables of the plain QP.
        n_eq: Equality rows (double integrator and rest).
        n_wall_rows: Distance rows (at the ticks, then at the middles).
        coef_start: Index of the first distance entry among the entries.
        values: The entries' constant values (the distance entries' are rewritten).
        qp: Per mode (``"plain"``, ``"elastic"``): ``P``, ``A`` (CSC) and their value maps.
    """

    def __init__(self, K: int, n: int, pairs: int) -> None:
        self.K, self.n, self.pairs = K, n, pairs
        self.nx = (3 * K + 2) * n
        rows, cols, vals = self._equalities()
        self.n_eq = rows[-1] + 1 if rows else 0
        self._append_limits(rows, cols, vals)
        self.row_wall_knot = rows[-1] + 1 if rows else 0
        self.coef_start = len(vals)
        self._append_walls(rows, cols, vals)
        m = self.row_wall_knot + (2 * K + 1) * pairs
        self.n_wall_rows = m - self.row_wall_knot
        self.n_entries = len(vals)
        self.values = np.array(vals)
        p_rows, p_cols = self._hessian()
        self.triu = np.triu_indices(n)
        self.qp = {
            "plain": self._mode(rows, cols, (m, self.nx), p_rows, p_cols),
            "elastic": self._elastic(rows, cols, m, p_rows, p_cols),
        }

    def iq(self, k: int) -> int:
        """First column of ``q_k``."""
        return k * self.n

    def iu(self, k: int) -> int:
        """First column of ``u_k``."""
        return (self.K + 1) * self.n + k * self.n

    def iw(self, k: int) -> int:
        """First column of ``w_k``."""
        return 2 * (self.K + 1) * self.n + k * self.n

    def _equalities(self) -> tuple[list, list, list]:
        """``q_{k+1} - q_k - u_k - w_k/2 = 0``, ``u_{k+1} - u_k - w_k = 0``; ``u_0 = 0``."""
        rows, cols, vals = [], [], []
        n, r = self.n, 0
        for k in range(self.K):
            for i in range(n):
                rows += [r] * 4
                cols += [self.iq(k + 1) + i, self.iq(k) + i, self.iu(k) + i, self.iw(k) + i]
                vals += [1.0, -1.0, -1.0, -0.5]
                r += 1
            for i in range(n):
                rows += [r] * 3
                cols += [self.iu(k + 1) + i, self.iu(k) + i, self.iw(k) + i]
                vals += [1.0, -1.0, -1.0]
                r += 1
        for i in range(n):  # at rest at the start of the motion
            rows.append(r)
            cols.append(self.iu(0) + i)
            vals.append(1.0)
            r += 1
        return rows, cols, vals

    def _append_limits(self, rows: list, cols: list, vals: list) -> None:
        r = rows[-1] + 1
        for k in range(self.K + 1):
            for i in range(self.n):
                rows.append(r)
                cols.append(self.iq(k) + i)
                vals.append(1.0)
                r += 1

    def _append_walls(self, rows: list, cols: list, vals: list) -> None:
        """Distance rows: ``g' q_k`` at the ticks, ``g' (q_k + u_k/2 + w_k/8)`` between."""
        n, r = self.n, rows[-1] + 1
        for k in range(self.K + 1):
            for _ in range(self.pairs):
                rows += [r] * n
                cols += [self.iq(k) + i for i in range(n)]
                vals += [1.0] * n
                r += 1
        for k in range(self.K):
            for _ in range(self.pairs):
                for base in (self.iq(k), self.iu(k), self.iw(k)):
                    rows += [r] * n
                    cols += [base + i for i in range(n)]
                    vals += [1.0] * n
                r += 1

    def _hessian(self) -> tuple[list, list]:
        """The cost's entries: tracking, acceleration, and every ``u``.

        Tracking is ``J'J`` on the ``q_k`` blocks (upper triangle); every ``u`` carries a tiny
        weight, so that OSQP's scaling sees every column.
        """
        prow, pcol = [], []
        n = self.n
        for k in range(self.K + 1):
            for i in range(n):
                for j in range(i, n):
                    prow.append(self.iq(k) + i)
                    pcol.append(self.iq(k) + j)
        for base, count in ((self.iw, self.K), (self.iu, self.K + 1)):
            for k in range(count):
                for i in range(n):
                    prow.append(base(k) + i)
                    pcol.append(base(k) + i)
        return prow, pcol

    def _mode(self, rows, cols, shape, p_rows, p_cols) -> dict:
        nx = shape[1]
        A, a_perm = csc_with_map(rows, cols, np.ones(len(rows)), shape)
        P, p_perm = csc_with_map(p_rows, p_cols, np.ones(len(p_rows)), (nx, nx))
        return {"P": P, "A": A, "a_perm": a_perm, "p_perm": p_perm, "nx": nx}

    def _elastic(self, rows, cols, m, p_rows, p_cols) -> dict:
        """Every distance row ``j`` with a slack: ``row + s_j >= ...`` and ``s_j >= 0``."""
        e_rows, e_cols = list(rows), list(cols)
        for j in range(self.n_wall_rows):
            e_rows += [self.row_wall_knot + j, m + j]
            e_cols += [self.nx + j, self.nx + j]
        shape = (m + self.n_wall_rows, self.nx + self.n_wall_rows)
        return self._mode(e_rows, e_cols, shape, p_rows, p_cols)
