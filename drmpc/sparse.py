"""The few sparse-matrix operations of the fixed QP data, on numpy arrays.

The cost matrix ``G`` and Clarabel's ``P`` and ``A`` have fixed patterns with a handful of
non-zeros per row or column. Importing ``scipy.sparse`` for them costs 0.2-0.5 s of CPU in
every process (scipy 1.17's array-API layer imports ``numpy.f2py``), more than building a
controller; these helpers do the same arithmetic in the same order as ``scipy.sparse``'s
compressed formats (so the same bits: ``tests/drmpc/test_sparse.py`` checks it against
scipy), and :class:`CSCMatrix` is what Clarabel's Python interface reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CSCMatrix", "SparseRows", "csc_from_triplets"]


@dataclass(frozen=True, eq=False)
class CSCMatrix:
    """A compressed-sparse-column matrix (canonical: sorted row indices, no duplicates).

    Attributes
    ----------
    shape : tuple of int
        ``(rows, columns)``.
    indptr : numpy.ndarray of int64
        Column pointers, shape ``(columns + 1,)``.
    indices : numpy.ndarray of int64
        Row index of each stored entry, shape ``(nnz,)``.
    data : numpy.ndarray of float
        Stored values (explicit zeros kept), shape ``(nnz,)``.
    """

    shape: tuple[int, int]
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray
    has_canonical_format = True    # read by Clarabel's Python interface

    @property
    def nnz(self) -> int:
        """Number of stored entries."""
        return int(self.data.size)

    def toarray(self) -> np.ndarray:
        """Return the dense matrix, shape ``shape``."""
        out = np.zeros(self.shape)
        cols = np.repeat(np.arange(self.shape[1]), np.diff(self.indptr))
        out[self.indices, cols] = self.data
        return out


def csc_from_triplets(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray,
                      shape: tuple[int, int]) -> tuple[CSCMatrix, np.ndarray]:
    """Return the CSC matrix of COO triplets (explicit zeros kept) and the COO->CSC order.

    Raises
    ------
    ValueError
        If two triplets share a position.
    """
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    order = np.lexsort((rows, cols))
    key = cols[order] * shape[0] + rows[order]
    if np.any(np.diff(key) == 0):
        raise ValueError("duplicate entries in a sparse matrix pattern")
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=shape[1]))]
                            ).astype(np.int64)
    mat = CSCMatrix((int(shape[0]), int(shape[1])), indptr, rows[order],
                    np.asarray(vals, dtype=float)[order])
    return mat, order


class SparseRows:
    """A fixed sparse matrix for products ``M @ x``, row by row as ``scipy.sparse`` does.

    Row ``i`` of the product is ``((0 + v_1 x_{c_1}) + v_2 x_{c_2}) + ...`` over the row's
    entries in increasing column order: ``csr_matrix @ x``'s order, so the same bits.

    Parameters
    ----------
    rows, cols : numpy.ndarray of int
        Positions of the entries (no duplicates).
    vals : numpy.ndarray
        Their values.
    shape : tuple of int
    """

    def __init__(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray,
                 shape: tuple[int, int]) -> None:
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        vals = np.asarray(vals, dtype=float)
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
        if np.any((np.diff(rows) == 0) & (np.diff(cols) == 0)):
            raise ValueError("duplicate entries in a sparse matrix pattern")
        self.shape = (int(shape[0]), int(shape[1]))
        self.rows, self.cols, self.vals = rows, cols, vals
        counts = np.bincount(rows, minlength=self.shape[0])
        width = int(counts.max()) if counts.size else 0
        start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        slot = np.arange(rows.size) - start[rows]
        # padded (rows x width) tables; a missing entry multiplies column 0 by 0.0 and adds
        # an exact zero (x + 0.0 == x)
        self._col = np.zeros((width, self.shape[0]), dtype=np.int64)
        self._val = np.zeros((width, self.shape[0]))
        self._col[slot, rows] = cols
        self._val[slot, rows] = vals

    def transpose(self) -> SparseRows:
        """Return the transposed matrix (its rows are this one's columns)."""
        return SparseRows(self.cols, self.rows, self.vals, self.shape[::-1])

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """Return ``M @ x`` for a vector ``x`` of shape ``(columns,)``."""
        out = np.zeros(self.shape[0])
        for col, val in zip(self._col, self._val, strict=True):
            out += val * x[col]
        return out

    def toarray(self) -> np.ndarray:
        """Return the dense matrix."""
        out = np.zeros(self.shape)
        out[self.rows, self.cols] = self.vals
        return out

    def gram_upper(self, scale: float = 1.0) -> CSCMatrix:
        """Return the upper triangle of ``scale * (M^T M)`` as CSC.

        As ``scipy.sparse.triu(scale * (M.T @ M), format="csc")`` computes it. Entry
        ``(i, j)`` is the sum over the rows ``k`` of ``M`` in increasing order of
        ``M_ki M_kj`` (the order of scipy's sparse product of the CSR transpose and the CSR
        matrix), then scaled; entries of the pattern that are zero are dropped as scipy's
        product drops them.
        """
        n = self.shape[1]
        acc: dict[tuple[int, int], float] = {}
        by_row: dict[int, list[tuple[int, float]]] = {}
        for r, c, v in zip(self.rows.tolist(), self.cols.tolist(), self.vals.tolist(),
                           strict=True):
            by_row.setdefault(r, []).append((c, v))
        # (M^T M)_ij = sum_k M_ki M_kj: row i of M^T visits k in increasing order
        col_entries: dict[int, list[tuple[int, float]]] = {}
        for r, c, v in zip(self.rows.tolist(), self.cols.tolist(), self.vals.tolist(),
                           strict=True):
            col_entries.setdefault(c, []).append((r, v))
        for i in range(n):
            for k, a in sorted(col_entries.get(i, [])):
                for j, b in by_row[k]:
                    if j >= i:
                        acc[(i, j)] = acc.get((i, j), 0.0) + a * b
        keys = [key for key, v in acc.items() if v != 0.0]
        rows = np.array([i for i, _ in keys], dtype=np.int64)
        cols = np.array([j for _, j in keys], dtype=np.int64)
        vals = np.array([scale * acc[key] for key in keys])
        return csc_from_triplets(rows, cols, vals, (n, n))[0]
