"""Sliding window of the last T0 transitions with compensated rolling sums.

The window keeps, for each of its (at most) ``capacity`` samples,

* a data row of ``width`` floats in a preallocated numpy ring buffer (read in bulk, in
  window order, when an ambiguity set is built), and
* a tuple of ``n_sums`` per-sample terms whose window sums are maintained incrementally:
  the new sample's terms are added and the evicted sample's terms subtracted, with
  compensated summation in plain floats (no numpy temporaries on the hot path): each addition
  is Knuth's TwoSum, whose exact rounding error is accumulated in a second float.

Compensated summation keeps the rolling error at a few ulps of the sum's magnitude; in
addition the sums are recomputed exactly (``math.fsum`` over the ring) every ``capacity``
pushes, so no error can accumulate over an unbounded run. The amortized cost of a push is
O(width + n_sums), independent of the capacity.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from learning.errors import ConfigurationError

__all__ = ["MAX_WINDOW_BYTES", "RollingWindow"]

#: Largest memory, in bytes, a window may take (1 GiB). A learner whose ``T0`` would need
#: more is refused when it is built (a ConfigurationError naming T0) rather than failing
#: with a MemoryError, or swapping, when the buffer fills.
MAX_WINDOW_BYTES = 2**30


class RollingWindow:
    """Ring buffer of data rows plus rolling, compensated sums of per-sample terms.

    Parameters
    ----------
    capacity : int
        Maximum number of samples kept (the paper's T0).
    width : int
        Number of floats in a data row.
    n_sums : int
        Number of scalar per-sample terms whose window sums are maintained.
    """

    def __init__(self, capacity: int, width: int, n_sums: int) -> None:
        if capacity < 1 or width < 0 or n_sums < 0:
            raise ConfigurationError(
                f"RollingWindow needs capacity >= 1, width >= 0, n_sums >= 0; got "
                f"{capacity}, {width}, {n_sums}")
        self.capacity = int(capacity)
        self.width = int(width)
        self.n_sums = int(n_sums)
        self._rows = np.zeros((self.capacity, self.width))
        self._terms: list[tuple[float, ...] | None] = [None] * self.capacity
        self._s = [0.0] * self.n_sums
        self._c = [0.0] * self.n_sums
        self._next = 0          # ring index of the next write
        self._size = 0          # number of samples held
        self._pushes_since_resum = 0

    @staticmethod
    def bytes_per_sample(width: int, n_sums: int) -> int:
        """Memory one sample takes once the window is full, in bytes.

        The ring-buffer row (``8 width``), the list slot of its terms (8), the tuple of terms
        and its float objects.
        """
        return 8 * int(width) + 8 + sys.getsizeof((0.0,) * int(n_sums)) + 24 * int(n_sums)

    def __len__(self) -> int:
        return self._size

    @property
    def full(self) -> bool:
        """Whether the window holds ``capacity`` samples."""
        return self._size == self.capacity

    def push(self, row: list[float], terms: tuple[float, ...]) -> None:
        """Append one sample, evicting the oldest one when the window is full.

        Parameters
        ----------
        row : list of float, length width
            Data row stored in the ring buffer.
        terms : tuple of float, length n_sums
            The sample's contribution to each rolling sum.
        """
        if len(terms) != self.n_sums:
            raise ValueError(f"push needs {self.n_sums} terms, got {len(terms)}")
        self._rows[self._next] = row
        self._add(terms)

    def push_many(self, rows: np.ndarray, terms: list[tuple[float, ...]]) -> None:
        """:meth:`push` of K samples in order: ``push(rows[k], terms[k])`` for k < K.

        The rolling sums take the same steps as K pushes (the same bits); the rows are
        copied into the ring buffer at once.

        Parameters
        ----------
        rows : numpy.ndarray, shape (K, width)
            Data rows.
        terms : list of tuple of float
            K tuples of ``n_sums`` terms.
        """
        K = len(terms)
        if rows.shape != (K, self.width) or any(len(t) != self.n_sums for t in terms):
            raise ValueError(f"push_many needs rows ({K}, {self.width}) and {K} tuples of "
                             f"{self.n_sums} terms, got rows {rows.shape}")
        cap = self.capacity
        start = self._next
        if K > cap:   # only the last capacity rows stay in the ring
            start, rows = (start + K - cap) % cap, rows[K - cap:]
        first = min(len(rows), cap - start)
        self._rows[start: start + first] = rows[:first]
        self._rows[: len(rows) - first] = rows[first:]
        for t in terms:
            self._add(t)

    def _add(self, terms: tuple[float, ...]) -> None:
        """Add one sample's terms to the rolling sums (the row is already in place)."""
        i = self._next
        s = self._s
        c = self._c
        old = self._terms[i] if self._size == self.capacity else None
        # Knuth's TwoSum: sj + a exactly = tj plus an error term accumulated in c
        # (branch-free); the hot loop of every learner update, written without zip(range)
        # or temporaries (the same operations in the same order as before, bit-identical)
        j = 0
        if old is not None:
            for a, o in zip(terms, old, strict=False):   # lengths checked above
                sj = s[j]
                tj = sj - o             # sj - o, its error err
                bp = tj - sj
                err = (sj - (tj - bp)) - (o + bp)
                t2 = tj + a             # then + a, its error
                bp = t2 - tj
                c[j] += err + ((tj - (t2 - bp)) + (a - bp))
                s[j] = t2
                j += 1
        else:
            for a in terms:
                sj = s[j]
                tj = sj + a
                bp = tj - sj
                c[j] += (sj - (tj - bp)) + (a - bp)
                s[j] = tj
                j += 1
        self._terms[i] = terms
        self._next = i + 1 if i + 1 < self.capacity else 0
        if self._size < self.capacity:
            self._size += 1
        self._pushes_since_resum += 1
        if self._pushes_since_resum >= self.capacity:
            self.resum()

    def resum(self) -> None:
        """Recompute every rolling sum exactly (correctly rounded) from the stored terms."""
        held = [t for t in self._terms if t is not None] if self._size else []
        # one pass to columns, then fsum of each: fsum is correctly rounded, so the order
        # of its terms does not change a bit (and a generator per sum cost most of it)
        columns = list(zip(*held, strict=True)) if held else [()] * self.n_sums
        for j in range(self.n_sums):
            self._s[j] = math.fsum(columns[j])
            self._c[j] = 0.0
        self._pushes_since_resum = 0

    def sums(self) -> list[float]:
        """Return the current window sums of the per-sample terms, list of ``n_sums`` floats."""
        return [a + b for a, b in zip(self._s, self._c, strict=True)]

    def rows(self) -> np.ndarray:
        """Return the data rows of the samples held, oldest first.

        Returns
        -------
        numpy.ndarray, shape (len(self), width)
            A new array (safe to keep).
        """
        if self._size < self.capacity:
            return self._rows[: self._size].copy()
        i = self._next
        return np.concatenate([self._rows[i:], self._rows[:i]], axis=0)

    def matmul(self, C: np.ndarray) -> np.ndarray:
        """Return ``rows[:, :k] @ C`` in window order (oldest first), without copying the rows.

        Parameters
        ----------
        C : numpy.ndarray, shape (k, c)
            Applied to the first ``k <= width`` columns of every row.

        Returns
        -------
        numpy.ndarray, shape (len(self), c)
            A new array. O(len(self) k c), one pass over the ring buffer.
        """
        k = C.shape[0]
        out = np.empty((self._size, C.shape[1]))
        if self._size < self.capacity or self._next == 0:
            np.matmul(self._rows[: self._size, :k], C, out=out)
            return out
        i = self._next
        np.matmul(self._rows[i:, :k], C, out=out[: self.capacity - i])
        np.matmul(self._rows[:i, :k], C, out=out[self.capacity - i:])
        return out

    def ring(self) -> np.ndarray:
        """Return a read-only view of the rows held, in ring order (not window order).

        For order-independent reductions (sums, maxima) without the copy of :meth:`rows`;
        shape ``(len(self), width)``. Valid until the next push.
        """
        view = self._rows[: self._size]
        view = view.view()
        view.setflags(write=False)
        return view

    def column(self, j: int) -> np.ndarray:
        """Return column j of the rows held, in ring order (not window order), shape (len,).

        For order-independent reductions (max, sum) without the copy of :meth:`rows`.
        """
        return self._rows[: self._size, j]

    def terms(self) -> list[tuple[float, ...]]:
        """Return the per-sample terms of the samples held, oldest first (list of tuples)."""
        if self._size < self.capacity:
            # the slots below _size hold terms (None marks an empty slot only)
            return list(self._terms[: self._size])  # type: ignore[arg-type]
        i = self._next                           # full: every slot holds terms
        return self._terms[i:] + self._terms[:i]  # type: ignore[return-value]

    def keep_last(self, k: int) -> None:
        """Drop every sample but the ``k`` most recent ones and re-sum exactly.

        Parameters
        ----------
        k : int
            Number of samples kept (clipped to ``[0, len(self)]``).
        """
        k = max(0, min(int(k), self._size))
        rows = self.rows()[self._size - k:]
        terms = self.terms()[self._size - k:]
        self.clear()
        self._rows[:k] = rows
        self._terms[:k] = terms
        self._size = k
        self._next = k if k < self.capacity else 0
        self.resum()

    def clear(self) -> None:
        """Drop every sample and reset the sums to zero."""
        self._terms = [None] * self.capacity
        self._s = [0.0] * self.n_sums
        self._c = [0.0] * self.n_sums
        self._next = 0
        self._size = 0
        self._pushes_since_resum = 0
