r"""A QP's answer without a solver when no row binds: the cost's own minimum, if it holds every row.

For a convex QP ``min 1/2 x' P x + q' x`` subject to ``l <= A x <= u`` with ``P`` positive
definite, the unconstrained minimum ``x* = -P^-1 q`` is the QP's unique optimum whenever it
satisfies every row: the optimality conditions hold with every multiplier 0. Active-set solvers
start from it for that reason (an empty working set). A control tick whose rows are all slack
gets the exact answer this way from one Cholesky factorisation of an ``n x n`` matrix and one
product with ``A``, instead of an OSQP update (the KKT refactorisation) and solve. Tracking a
look-ahead plan that keeps clear of the walls is such a tick nearly always
(:class:`~controllers.LocalAvoidance`: 99 % of the ticks on Fig 4.7, 100 % on ``panda_wall``).

The check is exact: every row within its bounds as computed, no tolerance, so the answer holds
the rows at least as well as a solver's. A cost that is not positive definite to working
precision, or an answer that is not finite, is no answer (the caller solves the QP).

:class:`UnconstrainedOptimum` keeps the scratch of one QP structure (the CSC patterns of ``P``'s
upper triangle and of ``A``); its :meth:`~UnconstrainedOptimum.solve` reads the values in CSC
data order, as :class:`~avoidance.qp.workspace.OsqpWorkspace` takes them.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numba import njit

from avoidance.cholesky import cholesky, cholesky_solve
from robots.errors import InvalidParameter

__all__ = ["UnconstrainedOptimum", "unconstrained_optimum"]


def _pattern(M: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every stored entry of ``M``, in CSC data order (int64)."""
    rows = M.indices.astype(np.int64)
    cols = np.repeat(np.arange(M.shape[1]), np.diff(M.indptr)).astype(np.int64)
    return rows, cols


class UnconstrainedOptimum:
    """The unconstrained minimum of a QP of fixed sparsity, kept when it holds every row.

    Args:
        P: The cost's upper triangle (CSC, ``n x n``): the pattern is kept, not the values.
        A: The constraint matrix (CSC, ``m x n``), likewise.

    Raises:
        InvalidParameter: ``P`` not square, with an entry below its diagonal, or ``A`` of
            another width.
    """

    def __init__(self, P: sp.csc_matrix, A: sp.csc_matrix) -> None:
        n = P.shape[0]
        if P.shape != (n, n) or A.shape[1] != n:
            raise InvalidParameter("P, A", (P.shape, A.shape), "P (n, n) and A (m, n)")
        self.p_rows, self.p_cols = _pattern(P)
        if np.any(self.p_rows > self.p_cols):
            raise InvalidParameter("P", "entries below the diagonal", "its upper triangle only")
        self.a_rows, self.a_cols = _pattern(A)
        self._H, self._L, self._r = np.zeros((n, n)), np.zeros((n, n)), np.zeros(A.shape[0])

    def solve(self, Px, q, Ax, lower, upper, x: np.ndarray) -> bool:
        """``x = -P^-1 q`` into ``x`` (n,); True if it holds every row, so is the QP's answer.

        ``Px`` and ``Ax`` are the values in CSC data order, ``q`` (n,), ``lower`` and
        ``upper`` (m,) the bounds (OSQP's infinity, or ``inf``, for none). On False ``x`` is
        not the answer.
        """
        return unconstrained_optimum(
            Px, self.p_rows, self.p_cols, q, Ax, self.a_rows, self.a_cols, lower, upper,
            self._H, self._L, self._r, x,
        )  # fmt: skip


@njit(cache=True, nogil=True)
def unconstrained_optimum(Px, p_rows, p_cols, q, Ax, a_rows, a_cols, lower, upper, H, L, r, x):
    """The compiled step of :meth:`UnconstrainedOptimum.solve`.

    ``P``'s upper triangle goes into ``H`` (n, n), is factorised into ``L`` (n, n; Cholesky,
    ``P = L L'``), ``x = -(L L')^-1 q``; ``r = A x`` (m,) is compared with the bounds.
    """
    n = x.shape[0]
    for i in range(n):
        for j in range(n):
            H[i, j] = 0.0
    for k in range(Px.shape[0]):
        H[p_rows[k], p_cols[k]] = Px[k]
    if not cholesky(H, L):  # not positive definite (or not a number)
        return False
    cholesky_solve(L, q, x)
    for i in range(n):
        x[i] = -x[i]
        if not math.isfinite(x[i]):
            return False
    for i in range(r.shape[0]):
        r[i] = 0.0
    for k in range(Ax.shape[0]):
        r[a_rows[k]] += Ax[k] * x[a_cols[k]]
    for i in range(r.shape[0]):
        if not (lower[i] <= r[i] <= upper[i]):  # False for a NaN too
            return False
    return True
