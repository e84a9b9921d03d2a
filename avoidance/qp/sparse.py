"""Sparse matrices with a fixed structure whose values are rewritten in place.

OSQP keeps the sparsity of ``P`` and ``A`` from ``setup``; every later ``update(Px=, Ax=)`` must
give the values in the matrix's CSC data order. :func:`csc_with_map` builds the matrix from a
list of (row, column) entries and returns the permutation from that list's order to the CSC data
order, so callers fill values in whatever order is natural to them and permute once.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

__all__ = ["csc_with_map"]


def csc_with_map(
    rows: Sequence[int] | np.ndarray,
    cols: Sequence[int] | np.ndarray,
    vals: Sequence[float] | np.ndarray,
    shape: tuple[int, int],
) -> tuple[sp.csc_matrix, np.ndarray]:
    """A CSC matrix of the given structure and the map from entry order to CSC data order.

    Every (row, column) pair must appear once. ``M.data = values[perm]`` then updates the
    matrix (and OSQP, through ``update(Px=values[perm])``) from values given in the order of
    ``rows, cols``; explicit zeros stay in the structure.
    """
    idx = np.arange(1, len(rows) + 1, dtype=float)
    M = sp.csc_matrix((idx, (np.asarray(rows), np.asarray(cols))), shape=shape)
    M.sort_indices()
    if M.nnz != len(idx):
        raise ValueError("csc_with_map: an entry (row, column) is given twice")
    perm = M.data.astype(np.int64) - 1
    M.data = np.asarray(vals, dtype=float)[perm]
    return M, perm
