"""The two kinds of QP piece: a cost term and a family of constraint rows.

A piece *declares* once, when the controller is built, and *fills* every tick:

- a :class:`Cost` declares the blocks of ``P`` it writes (pairs of variable blocks) and whether
  the relaxed fallback keeps it; every tick it adds its Hessian into the dense blocks and its
  linear term into ``q`` (the cost is ``1/2 x' P x + q' x``);
- a :class:`Rows` family declares its number of rows, its entries (row, column) and their
  constant values if they never change, whether the relaxed fallback may soften it
  (:class:`Soft`: the unit scale and the weight of its slack), its acceptance tolerance, the
  (point, obstacle) pair of each row if it has pairs, and a label per row; every tick it writes
  its entries' values and its bounds into views the :class:`~avoidance.qp.assembly.Assembly`
  gave it.

A piece knows no other piece and no controller: it reads what it needs from the tick's state
(the attributes each piece documents) and its own settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from avoidance.qp.tick_state import TickState
from avoidance.qp.variables import Block

__all__ = ["Cost", "Entries", "Rows", "Soft", "Tightest", "dense_entries", "diagonal_entries"]


@dataclass(frozen=True)
class Soft:
    """How the relaxed fallback softens a row family: ``row * scale + slack * unit`` in bounds.

    Attributes:
        scale: From the row's units to the slack's (e.g. ``1 / (a0 a1)`` turns a barrier row in
            m/s^2 into metres), a scalar or one per row.
        weight: The slack's cost per unit squared (the cost is ``weight * s^2``).
    """

    scale: float | np.ndarray
    weight: float | np.ndarray


class Entries(NamedTuple):
    """A family's entries: its own row index, the global column, constant values or None."""

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray | None = None


def dense_entries(block: Block, count: int, first_row: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``count`` rows from ``first_row``, each over every column of ``block``, row-major."""
    rows = np.repeat(np.arange(first_row, first_row + count), block.size)
    cols = np.tile(block.columns, count)
    return rows, cols


def diagonal_entries(block: Block, first_row: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """One row per column of ``block`` from ``first_row``: the identity on the block."""
    return np.arange(first_row, first_row + block.size), block.columns


class Rows:
    """A family of ``size`` constraint rows ``lower <= A x <= upper`` (see the module docstring).

    Subclasses give :meth:`entries`, :meth:`bounds`, :meth:`fill_values` (unless the entries are
    constant) and usually :meth:`label`, or override :meth:`fill` whole; they may set
    :attr:`soft` and :attr:`pairs`, and override :meth:`tolerance`.

    Attributes:
        name: The family's name, the start of its row labels.
        size: Its number of rows.
        soft: None (hard in the relaxed fallback too) or how the fallback softens it.
        pairs: The (point, obstacle) pair of each row, shape (size,), or None.
        rows: Its rows in the assembly (set by the assembly).
        values: Its filled entries' values, in :meth:`entries` order (a view; set by the
            assembly; unused when the entries are constant).
        lower, upper: Its bounds (views; set by the assembly).
    """

    name = "rows"
    soft: Soft | None = None
    pairs: np.ndarray | None = None

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self.rows = slice(0, 0)
        self.values = np.zeros(0)
        self.lower = np.zeros(0)
        self.upper = np.zeros(0)

    def entries(self) -> Entries:
        """The entries, declared once."""
        raise NotImplementedError

    def tolerance(self) -> float | np.ndarray:
        """How far a solution may miss a row, in its units (inf: not checked)."""
        return np.inf

    def label(self, row: int) -> str:
        """A readable name of its row ``row`` (0-based within the family)."""
        return f"{self.name}[{row}]"

    def fill_values(self, state: TickState, out: np.ndarray) -> None:
        """Write this tick's entry values into ``out`` (constant entries: nothing to write)."""

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """This tick's ``(lower, upper)`` bounds, shape (size,) each."""
        raise NotImplementedError

    def fill(self, state: TickState) -> None:
        """Write this tick's values and bounds into :attr:`values`, :attr:`lower`, :attr:`upper`."""
        self.fill_values(state, self.values)
        self.lower[:], self.upper[:] = self.bounds(state)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, rows={self.size})"


class Tightest(Rows):
    """One row family holding the tightest bound of several families with the same entries.

    Each family gives ``bounds(state) -> (lower, upper)``; a row's lower bound is their largest,
    its upper bound their smallest. Its name, soft rule, tolerance and labels are its own; its
    entries, values and pairs are the first family's.

    Args:
        name: The family's name (``"distance"``, ``"joint_limits"``).
        families: The families combined (all with the same entries).
        soft: How the relaxed fallback softens it.
        tolerance: Acceptance tolerance of a row.
    """

    def __init__(
        self, name: str, *families: Rows, soft: Soft | None = None, tolerance: float = np.inf
    ) -> None:
        first = families[0]
        super().__init__(first.size)
        self.name, self.families = name, families
        self.soft, self._tolerance = soft, float(tolerance)
        self.pairs = first.pairs

    def entries(self) -> Entries:
        """The first family's entries."""
        return self.families[0].entries()

    def tolerance(self) -> float:
        """See :meth:`Rows.tolerance`."""
        return self._tolerance

    def label(self, row: int) -> str:
        """The first family's label under this family's name."""
        inner = self.families[0].label(row)
        return self.name + inner[inner.index("[") :] if "[" in inner else f"{self.name}[{row}]"

    def bounds(self, state: TickState) -> tuple[np.ndarray, np.ndarray]:
        """The tightest ``(lower, upper)`` of the families."""
        lower, upper = self.families[0].bounds(state)
        for family in self.families[1:]:
            lo, hi = family.bounds(state)
            lower, upper = np.maximum(lower, lo), np.minimum(upper, hi)
        return lower, upper

    def fill_values(self, state: TickState, out: np.ndarray) -> None:
        """The first family's values."""
        self.families[0].fill_values(state, out)


class Cost:
    """A cost term ``1/2 x' P x + q' x`` over some blocks of the variables.

    Attributes:
        name: Its name.
        relaxed: The relaxed fallback keeps its part on the first stage.
    """

    name = "cost"
    relaxed = False

    def blocks(self) -> list[tuple[Block, Block]]:
        """The (row block, column block) pairs of ``P`` it writes, row block first in order."""
        raise NotImplementedError

    def fill(self, state: TickState, H: np.ndarray, q: np.ndarray) -> None:
        """Add this tick's Hessian into the dense ``H`` (nx, nx) and its linear term into ``q``.

        A diagonal block may be written whole (symmetric); only its upper triangle is read.
        """
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
