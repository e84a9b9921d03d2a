"""A small dense QP solved exactly by DAQP's dual active-set method, behind the workspace API.

The relaxed fallback QP (:mod:`avoidance.qp.relaxed`) is tiny (the applied acceleration and one
slack per soft row: 30-40 variables) and badly scaled by construction: its slacks cost 10^6 per
unit where the task's Hessian is 10^-4 to 1. OSQP's ADMM then needs thousands of iterations to
reach the corner of the torque box its answer sits on (measured on a Panda hull resting on a
table: 13,175 iterations; within the fallback's 1,600 its answer missed a torque row by 8
tolerances and the tick fell to braking). An active-set method lands on that corner exactly:
DAQP took 20 iterations and 64 us on the same QP.

:class:`ActiveSetWorkspace` has :class:`~avoidance.qp.workspace.OsqpWorkspace`'s methods
(``update`` in CSC data order, ``warm_start``, ``solve`` returning a
:class:`~avoidance.qp.workspace.SolveResult` in OSQP's status vocabulary), so the fallback code
does not know which one it holds; :func:`default_workspace` gives the relaxed role to it and
every other QP to OSQP.
"""

from __future__ import annotations

import time
from typing import Any

import daqp
import numpy as np
import scipy.sparse as sp

from avoidance.qp.workspace import (
    OSQP_INFINITY,
    SOLVED,
    SOLVER_ERROR,
    OsqpWorkspace,
    SolveResult,
    Workspace,
)

__all__ = ["ActiveSetWorkspace", "default_workspace"]

#: DAQP's exit flags in OSQP's status values: optimal (and soft-optimal) is solved, infeasible
#: is primal infeasible, the iteration limit is the maximum iterations reached.
_STATUS = {1: SOLVED, 2: SOLVED, -1: 3, -4: 7}


def _entries(M: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every entry of ``M`` in its CSC data order."""
    cols = np.repeat(np.arange(M.shape[1]), np.diff(M.indptr))
    return M.indices.astype(np.int64), cols


class ActiveSetWorkspace:
    """A dense QP ``min 0.5 x'Px + q'x, l <= Ax <= u`` solved by DAQP (the module docstring).

    Args:
        P: The cost's upper triangle (CSC), its structure fixed.
        A: The constraint matrix (CSC), likewise.
        role: A label, as :class:`~avoidance.qp.workspace.OsqpWorkspace`'s.
        max_iter: DAQP's iteration limit.
        **settings: OSQP settings the caller gives any workspace; not used here.
    """

    def __init__(
        self,
        P: sp.csc_matrix,
        A: sp.csc_matrix,
        *,
        role: str = "main",
        max_iter: int = 1000,
        **settings: Any,
    ) -> None:
        self.role = role
        self.iter_limit = int(max_iter)
        m, n = A.shape
        self._p_rows, self._p_cols = _entries(P)
        self._a_rows, self._a_cols = _entries(A)
        self.H, self.A = np.zeros((n, n)), np.zeros((m, n))
        self.q, self.l, self.u = np.zeros(n), np.full(m, -OSQP_INFINITY), np.full(m, OSQP_INFINITY)
        self._sense = np.zeros(m, dtype=np.int32)
        self.update(Px=P.data, Ax=A.data)

    def __repr__(self) -> str:
        return f"ActiveSetWorkspace(role={self.role!r})"

    def update(
        self,
        q: np.ndarray | None = None,
        l: np.ndarray | None = None,  # noqa: E741 (OSQP's name)
        u: np.ndarray | None = None,
        Px: np.ndarray | None = None,
        Ax: np.ndarray | None = None,
    ) -> None:
        """Replace vectors and matrix values (CSC data order); None keeps a value."""
        if q is not None:
            self.q[:] = q
        if l is not None:
            np.maximum(l, -OSQP_INFINITY, out=self.l)
        if u is not None:
            np.minimum(u, OSQP_INFINITY, out=self.u)
        if Px is not None:
            self.H[self._p_rows, self._p_cols] = Px
            self.H[self._p_cols, self._p_rows] = Px  # the lower triangle too
        if Ax is not None:
            self.A[self._a_rows, self._a_cols] = Ax

    def warm_start(self, x: np.ndarray | None = None, y: np.ndarray | None = None) -> None:
        """Nothing: every solve starts cold.

        The relaxed QP is solved on rare ticks, and a cold start takes tens of iterations on its
        30-40 variables.
        """

    def solve(self) -> SolveResult:
        """Solve; a solver exception is a :data:`SOLVER_ERROR` result."""
        started = time.perf_counter()
        try:
            x, _, flag, info = daqp.solve(
                self.H,
                self.q,
                self.A,
                self.u,
                self.l,
                self._sense.copy(),
                iter_limit=self.iter_limit,
            )
        except Exception as exc:  # a solver fault must not escape the control loop
            error = f"solver raised {type(exc).__name__}: {exc}"
            return SolveResult(SOLVER_ERROR, None, None, 0, 0.0, 0.0, np.inf, error)
        spent = time.perf_counter() - started
        status = _STATUS.get(int(flag), SOLVER_ERROR)
        error = "" if status != SOLVER_ERROR else f"DAQP exit flag {flag}"
        x = np.asarray(x, dtype=float)
        Ax = self.A @ x
        residual = float(np.max(np.maximum(self.l - Ax, Ax - self.u), initial=0.0))
        y = np.asarray(info.get("lam", np.zeros(len(self.l))), dtype=float)
        return SolveResult(
            status, x, y, int(info.get("iterations", 0)), spent, 0.0, residual, error
        )


def default_workspace(
    P: sp.csc_matrix, A: sp.csc_matrix, *, role: str = "main", **settings: Any
) -> Workspace:
    """The controllers' default ``workspace=`` factory.

    DAQP (:class:`ActiveSetWorkspace`) for the relaxed fallback (a role ending in
    ``"relaxed"``), :class:`~avoidance.qp.workspace.OsqpWorkspace` for every other QP.
    """
    if role.endswith("relaxed"):
        return ActiveSetWorkspace(P, A, role=role, max_iter=settings.get("max_iter", 1000))
    return OsqpWorkspace(P, A, role=role, **settings)
