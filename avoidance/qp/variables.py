"""The decision vector of a QP as named blocks (``a0``, ``dq1``, ``v1``...), each with a scale.

A block is a run of columns: the accelerations of a stage, the joint displacements of a knot.
Pieces declare their entries by block, so no piece knows where another's columns are. Each
block has a scale: the QP is solved in ``x_hat = x / scale`` (every block of the horizon QP moves
the cost alike), and :meth:`Variables.scale` is the per-column vector ``D`` with ``x = D x_hat``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robots.errors import InvalidParameter

__all__ = ["Block", "Variables"]


@dataclass(frozen=True)
class Block:
    """A run of ``size`` columns from ``start``, in units of ``scale``.

    Attributes:
        name: Its name (``"a0"``...).
        start: Its first column.
        size: Its number of columns.
        scale: The unit of its solved variable (``x = scale * x_hat``).
    """

    name: str
    start: int
    size: int
    scale: float = 1.0
    #: Its columns as a slice (made once: pieces index with it every tick).
    slice: slice = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "slice", slice(self.start, self.start + self.size))

    @property
    def columns(self) -> np.ndarray:
        """Its columns, shape (size,)."""
        return np.arange(self.start, self.start + self.size)


class Variables:
    """Named blocks laid out one after the other, in the order they are added."""

    def __init__(self) -> None:
        self._blocks: dict[str, Block] = {}
        self.size = 0

    def add(self, name: str, size: int, scale: float = 1.0) -> Block:
        """Append a block of ``size`` columns; returns it."""
        if name in self._blocks:
            raise InvalidParameter("block", name, "a name not used by another block")
        block = Block(name, self.size, size, float(scale))
        self._blocks[name] = block
        self.size += size
        return block

    def __getitem__(self, name: str) -> Block:
        try:
            return self._blocks[name]
        except KeyError:
            raise InvalidParameter("block", name, ", ".join(self._blocks)) from None

    def __iter__(self):
        return iter(self._blocks.values())

    def scale(self) -> np.ndarray:
        """The unit of every column, shape (size,): ``x = scale * x_hat``."""
        out = np.empty(self.size)
        for b in self._blocks.values():
            out[b.slice] = b.scale
        return out
