r"""Gradient projection: the arm's self-motion spent on moving away from the obstacles.

The clearance criterion (:func:`clearance_criterion`)

.. math:: H = -\tfrac12 \sum_i \left(\frac{d^{inf} - d_i}{d^{inf}}\right)^2
          \quad\text{over the pairs with } d_i < d^{inf}

is 0 when every pair is farther than ``d_inf`` and decreases smoothly (C1) as a pair comes
closer; its joint gradient is :math:`\sum_i (\partial H / \partial d_i)\, g_i J_i`
(:func:`clearance_gradient`). :class:`GradientProjection` asks every stage's acceleration to
ascend it, with damping of the self-motion:

.. math:: w_k \lVert N_k (a_k - (k_H \nabla H_k - k_d v_k + k_p e_{posture})) \rVert^2

with :math:`N_k = I - J^+ J` from the damped pseudo-inverse of the stage's task Jacobian
(``projected=True``: the term acts in the task's null space only), or :math:`N = I` with a weight
far below the task's (``projected=False``: the single-step form's soft priority).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avoidance.qp.pieces import Cost
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block
from avoidance.terms import formulas

__all__ = ["GradientProjection", "clearance_criterion", "clearance_gradient"]


def clearance_criterion(d: np.ndarray, influence: float) -> tuple[float, np.ndarray]:
    """The criterion ``H`` of distances ``d`` (m) and its derivative ``dH/dd`` (1/m).

    Returns:
        ``(H, dH/dd)``, the second of the shape of ``d``.
    """
    d = np.asarray(d, dtype=float)
    gap = np.maximum(influence - d, 0.0) / influence
    return -0.5 * float(np.sum(gap * gap)), formulas.clearance_weight(d, influence)


def clearance_gradient(d: np.ndarray, rows: np.ndarray, influence: float) -> np.ndarray:
    """``grad_q H`` (1/rad) of distances ``d`` (m), (..., P), and rows ``g J``, (..., P, nv)."""
    return np.einsum("...p,...pn->...n", formulas.clearance_weight(d, influence), rows)


class GradientProjection(Cost):
    """The gradient-projection term on every stage (see the module docstring).

    Reads ``state.v`` (rad/s), ``state.clearance_gradients`` (stages, nv), and, when
    ``projected``, ``state.nullspace_jacobians`` (stages, m, nv): the task Jacobian of each
    stage, whose null space the term acts in; with a posture gain, ``state.posture_error``
    (rad), (nv,).

    Args:
        stages: Per stage, its acceleration block and its velocity block (None for the first
            stage, whose velocity is the measured one).
        weights: ``w_k`` per stage.
        gain: ``k_H`` (rad/s^2 per unit of grad H).
        damping: ``k_d`` (1/s).
        projected: Project on the task's null space (else ``N = I``).
        task_damping: ``lambda`` of the damped pseudo-inverse.
        posture_gain: ``k_p`` of a pull towards a posture (1/s^2).
        relaxed: The relaxed fallback keeps it.
    """

    name = "gradient_projection"

    def __init__(
        self,
        stages: Sequence[tuple[Block, Block | None]],
        weights: np.ndarray,
        *,
        gain: float,
        damping: float,
        projected: bool = True,
        task_damping: float = 1e-3,
        posture_gain: float = 0.0,
        relaxed: bool = False,
    ) -> None:
        self.stages = list(stages)
        self.weights = np.broadcast_to(np.asarray(weights, float), (len(self.stages),))
        self.gain, self.damping, self.projected = float(gain), float(damping), projected
        self.lam2 = float(task_damping) ** 2
        self.posture_gain, self.relaxed = float(posture_gain), relaxed
        self._eyes: dict = {}  # identities by size, made once

    def blocks(self) -> list[tuple[Block, Block]]:
        """Each stage's acceleration block; for later stages also (a_k, v_k) and (v_k, v_k)."""
        out = []
        for a, v in self.stages:
            out.append((a, a))
            if v is not None:
                out += [(a, v), (v, v)]
        return out

    def _projector(self, J: np.ndarray) -> np.ndarray:
        m, n = J.shape
        eyes = self._eyes.get((m, n))
        if eyes is None:
            eyes = self._eyes[(m, n)] = (self.lam2 * np.eye(m), np.eye(n))
        return eyes[1] - J.T @ np.linalg.solve(J @ J.T + eyes[0], J)

    def _identity(self, n: int) -> np.ndarray:
        eye = self._eyes.get(n)
        if eye is None:
            eye = self._eyes[n] = np.eye(n)
        return eye

    def _goal(self, state: TickState, k: int) -> np.ndarray:
        goal = self.gain * state.clearance_gradients[k]
        if self.posture_gain:
            goal = goal + self.posture_gain * state.posture_error
        return goal

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """Per stage, ``B = 2 w N'N`` and its terms."""
        kd = self.damping
        for k, (a, v) in enumerate(self.stages):
            if self.projected:
                Nk = self._projector(state.nullspace_jacobians[k])
                B = 2.0 * self.weights[k] * (Nk.T @ Nk)
            else:
                B = 2.0 * self.weights[k] * self._identity(a.size)
            goal = self._goal(state, k)
            H[a.slice, a.slice] += B
            if v is None:
                q[a.slice] += B @ (kd * state.v - goal)
                continue
            H[a.slice, v.slice] += kd * B
            H[v.slice, v.slice] += kd * kd * B
            q[a.slice] -= B @ goal
            q[v.slice] -= kd * (B @ goal)
