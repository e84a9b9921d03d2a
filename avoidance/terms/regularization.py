"""Small terms that keep the QP well posed and the command smooth.

- :class:`Regularization`: ``eps_k |a_k|^2`` on every stage's acceleration;
- :class:`Smoothing`: ``w |a_0 - a_applied|^2``, the applied acceleration kept from chattering
  between ticks (``state.a_applied``, the last tick's, or None).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from avoidance.qp.pieces import Cost
from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block

__all__ = ["Regularization", "Smoothing"]


class Regularization(Cost):
    """``weights[k] |a_k|^2`` on each of ``blocks``; the relaxed fallback keeps it."""

    name = "regularization"
    relaxed = True

    def __init__(self, blocks: Sequence[Block], weights: np.ndarray) -> None:
        self._blocks = list(blocks)
        self.weights = np.broadcast_to(np.asarray(weights, float), (len(self._blocks),))

    def blocks(self) -> list[tuple[Block, Block]]:
        """Each block with itself."""
        return [(b, b) for b in self._blocks]

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """``2 eps_k I`` on each block's diagonal."""
        for b, w in zip(self._blocks, self.weights, strict=True):
            H[b.slice, b.slice].flat[:: b.size + 1] += 2.0 * w  # the block's diagonal


class Smoothing(Cost):
    """``weight |a_0 - a_applied|^2`` on ``block`` (nothing before the first tick)."""

    name = "smoothing"

    def __init__(self, block: Block, weight: float) -> None:
        self.block, self.weight = block, float(weight)

    def blocks(self) -> list[tuple[Block, Block]]:
        """The applied acceleration's block."""
        return [(self.block, self.block)]

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """Its terms, when the last tick applied an acceleration."""
        if self.weight <= 0.0 or state.a_applied is None:
            return
        b = self.block
        H[b.slice, b.slice].flat[:: b.size + 1] += 2.0 * self.weight
        q[self.block.slice] -= 2.0 * self.weight * state.a_applied
