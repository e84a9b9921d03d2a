r"""The dynamics rows: the horizon's double integrator and the torque limits.

- :class:`DoubleIntegrator`: the exact steps of a held acceleration between knots,
  :math:`\delta_{k+1} = \delta_k + h_k v_k + h_k^2 a_k / 2`, :math:`v_{k+1} = v_k + h_k a_k`,
  from :math:`\delta_0 = 0` and the measured velocity (constant entries; the first stage's
  right-hand side is the measured ``state.v``);
- :class:`TorqueLimits`: the applied stage's torque exactly, :math:`\tau = M(q) a + h(q, v)`
  within the limits (``state.M``, ``state.h``);
- :class:`PlanTorque`: the planned stages' torque, the RNEA linearised about the plan in
  :math:`(a_k, v_k, \delta_k)` (``state.torque_rows``, ``state.torque_offset``), within a share
  of the limits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avoidance.qp.pieces import Entries, Rows, dense_entries
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block

__all__ = ["DoubleIntegrator", "PlanTorque", "TorqueLimits"]


class DoubleIntegrator(Rows):
    """The knots tied by exact double-integrator steps (see the module docstring).

    Args:
        accelerations: Blocks ``a0 .. a(N-1)``.
        displacements: Blocks ``dq1 .. dqN``.
        velocities: Blocks ``v1 .. vN``.
        steps: The interval lengths ``h_k`` (s), (N,).
        joints: Joint names, for labels.
    """

    name = "dynamics"

    def __init__(
        self,
        accelerations: Sequence[Block],
        displacements: Sequence[Block],
        velocities: Sequence[Block],
        steps: np.ndarray,
        joints: Sequence[str],
    ) -> None:
        self.n = accelerations[0].size
        super().__init__(2 * self.n * len(accelerations))
        self.a, self.dq, self.v = list(accelerations), list(displacements), list(velocities)
        self.h, self.joints = np.asarray(steps, float), list(joints)
        self._rhs = np.zeros(self.size)

    def entries(self) -> Entries:
        """Per stage: ``dq_{k+1} - dq_k - h v_k - h^2/2 a_k`` then ``v_{k+1} - v_k - h a_k``."""
        rows, cols, vals = [], [], []

        def entry(r: int, c: int, value: float) -> None:
            rows.append(r)
            cols.append(c)
            vals.append(value)

        n = self.n
        for k, hk in enumerate(self.h):
            r = 2 * n * k
            for i in range(n):
                entry(r + i, self.dq[k].start + i, 1.0)
                entry(r + i, self.a[k].start + i, -0.5 * hk * hk)
                if k > 0:
                    entry(r + i, self.dq[k - 1].start + i, -1.0)
                    entry(r + i, self.v[k - 1].start + i, -hk)
                entry(r + n + i, self.v[k].start + i, 1.0)
                entry(r + n + i, self.a[k].start + i, -hk)
                if k > 0:
                    entry(r + n + i, self.v[k - 1].start + i, -1.0)
        return Entries(np.array(rows), np.array(cols), np.array(vals))

    def label(self, row: int) -> str:
        """``"dynamics[stage 2, velocity, elbow]"``."""
        stage, i = divmod(row, 2 * self.n)
        kind = "position" if i < self.n else "velocity"
        return f"{self.name}[stage {stage}, {kind}, {self.joints[i % self.n]}]"

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """Equalities: the first stage carries ``h_0 v`` and ``v``, the others 0."""
        rhs, n = self._rhs, self.n
        rhs[:n] = self.h[0] * state.v
        rhs[n : 2 * n] = state.v
        return rhs, rhs


class TorqueLimits(Rows):
    """``-tau_max - h <= M a <= tau_max - h`` on the applied acceleration ``block``.

    Args:
        block: The applied acceleration.
        limit: ``tau_max`` (N m), (nv,), ``inf`` where there is none.
        joints: Joint names, for labels.
        tolerance: Acceptance tolerance (N m), a scalar or (nv,).
    """

    name = "torque"

    def __init__(
        self,
        block: Block,
        limit: np.ndarray,
        joints: Sequence[str],
        *,
        tolerance: float | np.ndarray = np.inf,
    ) -> None:
        super().__init__(block.size)
        self.block, self.limit, self.joints = block, np.asarray(limit, float), list(joints)
        self._tolerance = tolerance

    def entries(self) -> Entries:
        """The mass matrix: every row over the block."""
        return Entries(*dense_entries(self.block, self.size))

    def tolerance(self) -> float | np.ndarray:
        """See :meth:`Rows.tolerance`."""
        return self._tolerance

    def label(self, row: int) -> str:
        """``"torque[shoulder]"``."""
        return f"{self.name}[{self.joints[row]}]"

    def fill_values(self, state: TickState, out: np.ndarray) -> None:
        """The symmetric mass matrix ``state.M`` (kg m^2), row-major."""
        out[:] = state.M.reshape(-1)

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """The limits less the nonlinear effects ``state.h`` (N m)."""
        return -self.limit - state.h, self.limit - state.h


class PlanTorque(Rows):
    """The planned stages' torques within ``limits`` (N m), (stages, nv), linearised.

    Per stage ``k`` the row block is ``[dtau/da | dtau/dv | dtau/dq]`` on ``(a_k, v_k,
    dq_k)`` from ``state.torque_rows[k]`` and its offset ``state.torque_offset[k]`` (the torque
    of the linearisation point less the rows times it).
    """

    name = "plan_torque"

    def __init__(
        self,
        accelerations: Sequence[Block],
        velocities: Sequence[Block],
        displacements: Sequence[Block],
        limits: np.ndarray,
        joints: Sequence[str],
    ) -> None:
        self.n = accelerations[0].size if accelerations else len(joints)
        super().__init__(self.n * len(accelerations))
        self.blocks = list(zip(accelerations, velocities, displacements, strict=True))
        self.limits, self.joints = np.asarray(limits, float), list(joints)

    def entries(self) -> Entries:
        """Per stage, per joint row: its acceleration, velocity and displacement columns."""
        rows, cols = [], []
        for k, blocks in enumerate(self.blocks):
            columns = np.concatenate([b.columns for b in blocks])
            rows.append(np.repeat(k * self.n + np.arange(self.n), len(columns)))
            cols.append(np.tile(columns, self.n))
        if not rows:
            return Entries(np.zeros(0, dtype=int), np.zeros(0, dtype=int))
        return Entries(np.concatenate(rows), np.concatenate(cols))

    def label(self, row: int) -> str:
        """``"plan_torque[stage 3, elbow]"``."""
        stage, i = divmod(row, self.n)
        return f"{self.name}[stage {stage + 1}, {self.joints[i]}]"

    def fill_values(self, state: TickState, out: np.ndarray) -> None:
        """The linearised rows, stage by stage."""
        out[:] = state.torque_rows.reshape(-1)

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """The limits less the linearisation's offset."""
        offset = state.torque_offset
        return (-self.limits - offset).reshape(-1), (self.limits - offset).reshape(-1)
