"""One OSQP workspace: set up once, updated in place, warm-started, solved; a typed result.

Every QP armguard solves goes through :class:`OsqpWorkspace`: the horizon QP and the relaxed
fallback of :class:`~controllers.LocalAvoidance`, the single-step QP of
:class:`~controllers.SingleStepAvoidance` and the sequential QP of the global planner. OSQP is set
up once with the problem's fixed sparsity; every later solve only updates the values
(``update``), warm starts (OSQP keeps its last solution; ``warm_start`` replaces it) and solves.

:meth:`OsqpWorkspace.solve` returns a :class:`SolveResult` whose ``status`` is OSQP's status
value, named in one vocabulary (:data:`STATUS_NAMES`, OSQP's own words) wherever armguard reports
it, plus :data:`SOLVER_ERROR` when the solver raised. A Ctrl-C that OSQP caught during the solve
comes back as ``KeyboardInterrupt`` (:mod:`avoidance.interrupts`), never as a failed solve.

A controller takes a *workspace factory* (``workspace=``), called as
``factory(P, A, role=..., **settings)``; tests pass a fake one to inject faults.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import numpy as np
import osqp
import scipy.sparse as sp

from avoidance.interrupts import raise_if_interrupted

__all__ = [
    "OSQP_INFINITY",
    "SOLVED",
    "SOLVED_INACCURATE",
    "SOLVER_ERROR",
    "STATUS_NAMES",
    "UNCONSTRAINED",
    "OsqpWorkspace",
    "SolveResult",
    "Workspace",
    "WorkspaceFactory",
    "prefixed_roles",
    "status_name",
]

#: OSQP's infinity: bounds beyond it are clipped to it.
OSQP_INFINITY = 1e30
SOLVED = int(osqp.SolverStatus.OSQP_SOLVED)
SOLVED_INACCURATE = int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
#: The status of a solve whose solver raised an exception (``SolveResult.error`` says what).
SOLVER_ERROR = -1
#: Not OSQP's: the cost's own minimum held every row, so it is the QP's answer exactly, with
#: every multiplier 0, and no solver ran (:mod:`avoidance.qp.unconstrained`).
UNCONSTRAINED = 100
#: Every status, in OSQP's own words (and :data:`UNCONSTRAINED`'s).
STATUS_NAMES = {
    1: "solved",
    2: "solved inaccurate",
    3: "primal infeasible",
    4: "primal infeasible inaccurate",
    5: "dual infeasible",
    6: "dual infeasible inaccurate",
    7: "maximum iterations reached",
    8: "run time limit reached",
    9: "problem non convex",
    10: "interrupted by user",
    11: "unsolved",
    SOLVER_ERROR: "solver error",
    UNCONSTRAINED: "unconstrained optimum",
}


def status_name(status: int) -> str:
    """The name of an OSQP status value (``"solved"``, ``"maximum iterations reached"``...)."""
    return STATUS_NAMES.get(int(status), f"status {status}")


class SolveResult(NamedTuple):
    """What one solve gave.

    Attributes:
        status: OSQP's status value (:data:`STATUS_NAMES`), or :data:`SOLVER_ERROR`.
        x: The primal solution (in the workspace's variables), or None after an error.
        y: The multipliers of the rows (negative: a lower bound holding), or None.
        iterations: ADMM iterations.
        solve_time: OSQP's own time of the solve and polish (s), without the update.
        update_time: OSQP's own time of the updates since the previous solve (s): the KKT
            refactorisation when the matrices changed.
        primal_residual: OSQP's primal residual (the rows' worst miss, in their units).
        error: What the solver raised, for :data:`SOLVER_ERROR`.
    """

    status: int
    x: np.ndarray | None
    y: np.ndarray | None
    iterations: int
    solve_time: float
    update_time: float
    primal_residual: float
    error: str = ""

    @property
    def name(self) -> str:
        """The status in words (the error's text for a solver error)."""
        return self.error if self.status == SOLVER_ERROR else status_name(self.status)

    @property
    def solved(self) -> bool:
        """OSQP reports *solved*: the rows hold to its tolerance."""
        return self.status == SOLVED

    @property
    def finite(self) -> bool:
        """A primal solution exists and every entry is finite."""
        x = self.x
        if x is None:
            return False
        if x.size <= 64:  # a Python loop is faster than numpy on a few entries
            return all(map(math.isfinite, x.tolist()))
        return bool(np.isfinite(x).all())


class Workspace(Protocol):
    """What a controller needs of a QP solver (:class:`OsqpWorkspace`, or a test's fake)."""

    def update(
        self,
        q: np.ndarray | None = None,
        l: np.ndarray | None = None,  # noqa: E741 (OSQP's name)
        u: np.ndarray | None = None,
        Px: np.ndarray | None = None,
        Ax: np.ndarray | None = None,
    ) -> None:
        """Replace the values (matrices in CSC data order)."""

    def warm_start(self, x: np.ndarray | None = None, y: np.ndarray | None = None) -> None:
        """Replace the start of the next solve."""

    def solve(self) -> SolveResult:
        """Solve with the current values."""


WorkspaceFactory = Callable[..., Workspace]
_new = tuple.__new__


def prefixed_roles(factory: WorkspaceFactory, prefix: str) -> WorkspaceFactory:
    """``factory`` with the roles it is given prefixed by ``prefix`` (``"planner."``).

    The workspaces of a controller built inside another are told from its own by their roles.
    """

    def make(P, A, *, role: str = "main", **settings: Any):
        return factory(P, A, role=prefix + role, **settings)

    return make


#: OSQP adapts rho every this many iterations unless told otherwise (never by time).
ADAPTIVE_RHO_INTERVAL = 25


class OsqpWorkspace:
    """A persistent OSQP solver of one QP structure (see the module docstring).

    Args:
        P: The cost's upper triangle (CSC); its structure is kept, its values are the first.
        A: The constraint matrix (CSC), likewise.
        role: A label (``"main"``, ``"relaxed"``...), for a fake to tell the QPs apart.
        q, l, u: The first linear term and bounds (default 0 and no bound).
        clip_bounds: Clip bounds to OSQP's infinity in :meth:`update` (False for a caller that
            keeps them finite itself, on the hot path).
        **settings: OSQP settings (``eps_abs``, ``max_iter``...; ``verbose`` is False;
            ``adaptive_rho_interval`` :data:`ADAPTIVE_RHO_INTERVAL` unless given).
    """

    def __init__(
        self,
        P: sp.csc_matrix,
        A: sp.csc_matrix,
        *,
        role: str = "main",
        q: np.ndarray | None = None,
        l: np.ndarray | None = None,  # noqa: E741
        u: np.ndarray | None = None,
        clip_bounds: bool = True,
        **settings: Any,
    ) -> None:
        m, n = A.shape
        # OSQP's automatic rho interval is a fraction of the measured setup time: the same QP
        # would take other iterations on a slower or busier machine. A fixed one keeps every
        # run reproducible.
        settings.setdefault("adaptive_rho_interval", ADAPTIVE_RHO_INTERVAL)
        self.role = role
        self.clip_bounds = clip_bounds
        self.solver = osqp.OSQP()
        self.solver.setup(
            P,
            np.zeros(n) if q is None else q,
            A,
            np.full(m, -np.inf) if l is None else l,
            np.full(m, np.inf) if u is None else u,
            verbose=False,
            **settings,
        )
        self._ext = self.solver._solver  # the C solver: updates without the wrapper's copies
        self._polish = bool(settings.get("polishing", False))
        self._refused = ""  # why OSQP refused the last update (it then keeps the old data)

    def __repr__(self) -> str:
        return f"OsqpWorkspace(role={self.role!r})"

    def update(
        self,
        q: np.ndarray | None = None,
        l: np.ndarray | None = None,  # noqa: E741
        u: np.ndarray | None = None,
        Px: np.ndarray | None = None,
        Ax: np.ndarray | None = None,
    ) -> None:
        """Replace vectors and matrix values (CSC data order); None keeps a value."""
        if self.clip_bounds:
            lower = None if l is None else np.maximum(l, -OSQP_INFINITY)
            upper = None if u is None else np.minimum(u, OSQP_INFINITY)
        else:
            lower, upper = l, u
        refused = 0
        if q is not None or lower is not None or upper is not None:
            refused = self._ext.update_data_vec(q, lower, upper)
        if Px is not None or Ax is not None:
            refused = self._ext.update_data_mat(Px, None, Ax, None) or refused
        if refused:  # kept until the next solve, which it fails
            self._refused = _refusal(lower, upper)

    def warm_start(self, x: np.ndarray | None = None, y: np.ndarray | None = None) -> None:
        """Start the next solve from ``x`` (and ``y``); OSQP otherwise starts from its last."""
        self._ext.warm_start(x, y)

    def update_settings(self, **settings: Any) -> None:
        """Change OSQP settings that may change after setup (``max_iter``, ``eps_abs``...)."""
        self.solver.update_settings(**settings)

    def solve(self) -> SolveResult:
        """Solve; a solver exception is a :data:`SOLVER_ERROR` result, a Ctrl-C is raised.

        So is a solve after an update OSQP refused (a lower bound above an upper one: OSQP
        then keeps the last values and would answer the last problem).
        """
        ext = self._ext
        if self._refused:  # OSQP kept the last data: its answer would be the last tick's
            error, self._refused = self._refused, ""
            return SolveResult(SOLVER_ERROR, None, None, 0, 0.0, 0.0, np.inf, error)
        try:
            ext.solve()
        except Exception as exc:  # a solver fault must not escape the control loop
            error = f"solver raised {type(exc).__name__}: {exc}"
            return SolveResult(SOLVER_ERROR, None, None, 0, 0.0, 0.0, np.inf, error)
        info = ext.info
        status = info.status_val
        raise_if_interrupted(status)  # Ctrl-C during the solve: OSQP caught it
        solution = ext.solution
        solve_time = info.solve_time + info.polish_time if self._polish else info.solve_time
        figures = (
            status,
            solution.x,
            solution.y,
            info.iter,
            solve_time,
            info.update_time,
            info.prim_res,
            "",
        )
        return _new(SolveResult, figures)  # a NamedTuple without its argument parsing


def _refusal(lower: np.ndarray | None, upper: np.ndarray | None) -> str:
    """Why OSQP refused an update (it validates the data and keeps the old on error)."""
    if lower is not None and upper is not None and np.any(lower > upper):
        rows = np.flatnonzero(lower > upper)[:3].tolist()
        return f"OSQP refused the update: lower bound above the upper in rows {rows}"
    return "OSQP refused the update (its data validation failed)"
