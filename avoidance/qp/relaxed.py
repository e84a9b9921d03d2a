"""The relaxed fallback QP, derived from an assembly's soft rows.

When the QP fails, a controller falls back on a QP that is feasible by construction: only the
first stage's variables (the applied acceleration), the cost terms marked ``relaxed`` on them,
every row family that acts on the first stage alone (the others look ahead and are dropped),
and one slack per row of a soft family (:class:`~avoidance.qp.pieces.Soft`): its row in the
slack's units, ``row * scale + slack * unit``, within the row's bounds, the slack costing
``weight * s^2``. Hard families (the torque rows) stay hard. Nothing here is written for a
particular controller: :class:`RelaxedProblem` reads the declarations.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from avoidance.qp.assembly import Assembly
from avoidance.qp.sparse import csc_with_map
from avoidance.qp.variables import Block
from avoidance.qp.workspace import SolveResult, WorkspaceFactory
from robots.errors import InvalidParameter

__all__ = ["RelaxedOutcome", "RelaxedProblem"]


class RelaxedOutcome(NamedTuple):
    """A relaxed solve.

    Attributes:
        x: The first stage's variables (unscaled), or None if the solve gave nothing usable.
        result: The solve.
        conflicts: The assembly rows whose slack was used.
        slack: The largest slack (in the slacks' units).
    """

    x: np.ndarray | None
    result: SolveResult
    conflicts: list[int]
    slack: float


class RelaxedProblem:
    """The relaxed QP of ``assembly`` on ``block`` (see the module docstring).

    Args:
        assembly: The QP whose fallback this is.
        block: The first stage's block.
        workspace: The workspace factory (``factory(P, A, role="relaxed", **settings)``).
        slack_unit: The unit of the slack variables (they are solved in it).
        usable: OSQP statuses whose solution is used (its hard rows then checked).
        conflict_tolerance: A slack above this (its units) marks its row as given way.
        **settings: OSQP settings of the relaxed workspace.
    """

    def __init__(
        self,
        assembly: Assembly,
        block: Block,
        *,
        workspace: WorkspaceFactory,
        slack_unit: float,
        usable: tuple[int, ...],
        conflict_tolerance: float,
        **settings: Any,
    ) -> None:
        self.assembly, self.block = assembly, block
        self.slack_unit = float(slack_unit)
        self.usable = usable
        self.conflict_tolerance = float(conflict_tolerance)
        self._select_rows()
        self._lay_out()
        self.workspace = workspace(self._P, self._A, role="relaxed", **settings)

    def _select_rows(self) -> None:
        """The soft rows and hard rows on the block alone, and their entries in ``A.data``."""
        asm, b = self.assembly, self.block
        soft, hard, scale, weight = [], [], [], []
        on_block = (asm.a_cols >= b.start) & (asm.a_cols < b.start + b.size)
        for piece in asm.rows:
            here = (asm.a_rows >= piece.rows.start) & (asm.a_rows < piece.rows.stop)
            if np.any(here & ~on_block):
                if piece.soft is not None:
                    raise InvalidParameter("soft", piece.name, "soft rows on the first stage alone")
                continue  # a look-ahead family: not in the relaxed QP
            rows = np.arange(piece.rows.start, piece.rows.stop)
            if piece.soft is None:
                hard.append(rows)
                continue
            soft.append(rows)
            scale.append(np.broadcast_to(np.asarray(piece.soft.scale, float), (piece.size,)))
            weight.append(np.broadcast_to(np.asarray(piece.soft.weight, float), (piece.size,)))
        self.soft_rows = np.concatenate(soft) if soft else np.zeros(0, dtype=int)
        self.hard_rows = np.concatenate(hard) if hard else np.zeros(0, dtype=int)
        self.row_scale = np.concatenate(scale) if scale else np.zeros(0)
        self.slack_weight = np.concatenate(weight) if weight else np.zeros(0)
        #: The hard rows with a finite tolerance: a relaxed answer must meet them.
        self.checked_rows = self.hard_rows[np.isfinite(asm.tolerance[self.hard_rows])]

    def _lay_out(self) -> None:
        asm, b = self.assembly, self.block
        n, ns = b.size, len(self.soft_rows)
        self.nz = n + ns
        local = {int(r): k for k, r in enumerate(self.soft_rows)}
        local.update({int(r): ns + k for k, r in enumerate(self.hard_rows)})
        # where each of the assembly's entries sits in A.data (the CSC data order)
        position = np.empty(len(asm.a_perm), dtype=np.int64)
        position[asm.a_perm] = np.arange(len(asm.a_perm))
        keep = np.flatnonzero(np.isin(asm.a_rows, list(local)))
        self._take = position[keep]  # entries of A.data used, in this order
        row_of = np.array([local[int(r)] for r in asm.a_rows[keep]], dtype=np.int64)
        self._entry_scale = np.ones(len(keep))
        is_soft = row_of < ns
        self._entry_scale[is_soft] = self.row_scale[row_of[is_soft]]
        a_rows = np.concatenate([row_of, np.arange(ns)])
        a_cols = np.concatenate([asm.a_cols[keep] - b.start, n + np.arange(ns)])
        values = np.ones(len(a_rows))
        self._A, self._a_perm = csc_with_map(
            a_rows, a_cols, values, (ns + len(self.hard_rows), self.nz)
        )
        self._slack_entries = np.full(ns, self.slack_unit)
        iu, ju = np.triu_indices(n)
        self._iu, self._ju = iu, ju
        p_rows = np.concatenate([iu, n + np.arange(ns)])
        p_cols = np.concatenate([ju, n + np.arange(ns)])
        self._P, self._p_perm = csc_with_map(
            p_rows, p_cols, np.ones(len(p_rows)), (self.nz, self.nz)
        )
        self._slack_hessian = 2.0 * self.slack_weight * self.slack_unit**2
        self._scale = b.scale

    def solve(self) -> RelaxedOutcome:
        """Solve this tick's relaxed QP (after the assembly filled and gave its data)."""
        asm, n = self.assembly, self.block.size
        sc = self._scale
        Pv = np.concatenate(
            [asm.relaxed_hessian[self._iu, self._ju] * sc * sc, self._slack_hessian]
        )
        q = np.concatenate([asm.relaxed_linear * sc, np.zeros(len(self.soft_rows))])
        Av = np.concatenate([asm.A.data[self._take] * self._entry_scale, self._slack_entries])
        rs = self.row_scale
        lower = np.concatenate([asm.lower[self.soft_rows] * rs, asm.lower[self.hard_rows]])
        upper = np.concatenate([asm.upper[self.soft_rows] * rs, asm.upper[self.hard_rows]])
        ws = self.workspace
        ws.update(q=q, l=lower, u=upper, Px=Pv[self._p_perm], Ax=Av[self._a_perm])
        result = ws.solve()
        if result.status not in self.usable or not result.finite:
            return RelaxedOutcome(None, result, [], np.inf)
        x = np.array(result.x[:n]) * sc
        slack = np.abs(np.asarray(result.x[n:])) * self.slack_unit
        largest = float(slack.max()) if slack.size else 0.0
        used = slack > max(self.conflict_tolerance, 1e-3 * largest)
        return RelaxedOutcome(x, result, self.soft_rows[used].tolist(), largest)
