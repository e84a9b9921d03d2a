"""Small symmetric positive definite systems, compiled: the Cholesky factor and its solves.

The tick's linear algebra works on ``n x n`` matrices of 2 to 7 rows (a mass matrix, a QP's
Hessian), where a LAPACK call through numpy costs more than the arithmetic. These run inside
other compiled code (the braking program of :mod:`avoidance.terms.braking`, the unconstrained
optimum of :mod:`avoidance.qp.unconstrained`) and allocate nothing.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["cholesky", "cholesky_inverse", "cholesky_solve"]


@njit(cache=True, nogil=True)
def cholesky(M, L) -> bool:
    """``L L^T = M`` (its upper triangle read) into the lower triangle of ``L``.

    Returns False if ``M`` is not positive definite to working precision (a pivot that is not
    positive, or not a number); ``L`` is then no factor. Its upper triangle is not written.
    """
    n = M.shape[0]
    for j in range(n):
        for i in range(j, n):
            acc = M[j, i]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i != j:
                L[i, j] = acc / L[j, j]
            elif acc > 0.0:
                L[i, j] = math.sqrt(acc)
            else:
                return False
    return True


@njit(cache=True, nogil=True)
def cholesky_solve(L, b, x):
    """``x = (L L^T)^-1 b`` from the lower triangle of ``L`` (``x`` may be ``b``)."""
    n = b.shape[0]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@njit(cache=True, nogil=True)
def cholesky_inverse(L, col, inv):
    """``inv = (L L^T)^-1`` column by column (``col``: scratch, (n,))."""
    n = col.shape[0]
    for j in range(n):
        for i in range(n):
            col[i] = 1.0 if i == j else 0.0
        cholesky_solve(L, col, col)
        for i in range(n):
            inv[i, j] = col[i]
