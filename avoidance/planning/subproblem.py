"""The sequential QP's subproblem: the plain or the elastic QP, each on its persistent OSQP.

Each iteration of ``"global-optimize"`` (:mod:`.optimize`) solves the QP linearised at its
iterate: first **plain** (the distance rows hard); where OSQP finds that infeasible, **elastic**
(each distance row given a slack, at ``slack_penalty * dt`` a metre), so that the iterations
go on from a plan that violates the rows least. The two QPs' sparsity is fixed by
:class:`~.structure.OptimizeStructure`; each has one :class:`~avoidance.qp.OsqpWorkspace`, set
up on its first solve and updated, warm-started, after.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from avoidance.planning.structure import OptimizeStructure
from avoidance.qp.workspace import SOLVED, SOLVED_INACCURATE, OsqpWorkspace

__all__ = ["Subproblems"]


class Subproblems:
    """The plain and elastic QPs of one sequential QP.

    Args:
        layout: The QPs' structure (their sparsity and permutations).
        eps: OSQP's absolute and relative tolerances.
        slack_penalty: The elastic QP's cost of a metre of a row's slack (the settings'
            ``slack_penalty`` times ``dt``).
    """

    def __init__(self, layout: OptimizeStructure, eps: float, slack_penalty: float) -> None:
        self.layout, self.eps, self.slack_penalty = layout, eps, slack_penalty
        self.workspaces: dict[str, OsqpWorkspace] = {}

    def solve(self, mode: str, Px, c, Ax, l_vec, u_vec, x0) -> tuple[np.ndarray | None, dict]:
        """Solve the ``"plain"`` or ``"elastic"`` QP: its answer (None: none), and its figures.

        ``Px``, ``Ax``: the cost's and rows' entries in the structure's order; ``c``, ``l_vec``,
        ``u_vec``, ``x0``: the plain QP's cost vector, bounds and warm start (the elastic one's
        slacks are added here).
        """
        L = self.layout
        qp = L.qp[mode]
        n_w = L.n_wall_rows
        if mode == "elastic":
            Ax = np.concatenate([Ax[: L.n_entries], np.ones(2 * n_w)])[qp["a_perm"]]
            c = np.concatenate([c, np.full(n_w, self.slack_penalty)])
            l_vec = np.concatenate([l_vec, np.zeros(n_w)])
            u_vec = np.concatenate([u_vec, np.full(n_w, np.inf)])
            x0 = np.concatenate([x0, np.zeros(n_w)])
        else:
            Ax = Ax[qp["a_perm"]]
        Px = Px[qp["p_perm"]]
        ws = self.workspaces.get(mode)
        if ws is None:
            ws = self.workspaces[mode] = self._workspace(mode, Px, Ax, c, l_vec, u_vec)
        else:
            ws.update(q=c, l=l_vec, u=u_vec, Px=Px, Ax=Ax)
        ws.warm_start(x=x0)
        res = ws.solve()
        x = None
        if res.status in (SOLVED, SOLVED_INACCURATE) and res.finite:
            x = np.array(res.x[: L.nx])
        info: dict[str, Any] = {
            "mode": mode,
            "osqp_status": res.name,
            "osqp_iterations": int(res.iterations),
            "solve_time": float(res.solve_time),
        }
        return x, info

    def _workspace(self, mode: str, Px, Ax, c, l_vec, u_vec) -> OsqpWorkspace:
        qp = self.layout.qp[mode]
        P, A = qp["P"], qp["A"]
        P.data, A.data = Px, Ax
        return OsqpWorkspace(
            P,
            A,
            role=f"plan-{mode}",
            q=c,
            l=l_vec,
            u=u_vec,
            eps_abs=self.eps,
            eps_rel=self.eps,
            max_iter=20000,
            polishing=True,
            warm_starting=True,
            adaptive_rho=True,
        )
