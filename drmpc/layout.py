"""Where each decision variable of the MPC problem sits in one stacked vector ``z``.

``z = (x_1, ..., x_N, d_0, ..., d_{N-1}, slack_1, ..., slack_N)``: the states of stages 1..N
(``x_0`` is the measured state, not a variable), the inputs of periods 0..N-1, and the ``K``
constraint slacks of each stage 1..N, each block in time order, row-major. The cost
(:mod:`drmpc.cost`), the direct Clarabel QP and the IPOPT NLP all use this one ordering.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["DecisionLayout"]


@dataclass(frozen=True)
class DecisionLayout:
    """Sizes and offsets of the blocks of ``z``.

    Attributes
    ----------
    horizon : int
        ``N``.
    n : int
        State dimension.
    n_input : int
        Input dimension.
    n_constraints : int
        ``K`` half-space constraints per stage.
    """

    horizon: int
    n: int
    n_input: int
    n_constraints: int

    @property
    def n_x(self) -> int:
        """Number of state entries ``N n``."""
        return self.horizon * self.n

    @property
    def n_d(self) -> int:
        """Number of input entries ``N n_input``."""
        return self.horizon * self.n_input

    @property
    def n_slack(self) -> int:
        """Number of slacks ``N K``."""
        return self.horizon * self.n_constraints

    @property
    def size(self) -> int:
        """Length of ``z``."""
        return self.n_x + self.n_d + self.n_slack

    def x(self, j: int) -> int:
        """Index of the first component of ``x_j`` (``j = 1..N``)."""
        return self.n * (j - 1)

    def d(self, j: int) -> int:
        """Index of the first component of ``d_j`` (``j = 0..N-1``)."""
        return self.n_x + self.n_input * j

    @property
    def slack0(self) -> int:
        """Index of the first slack."""
        return self.n_x + self.n_d

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split a numeric ``z`` into its blocks.

        Returns
        -------
        X : numpy.ndarray
            ``x_1..x_N``, shape ``(N, n)``.
        D : numpy.ndarray
            ``d_0..d_{N-1}``, shape ``(N, n_input)``.
        S : numpy.ndarray
            Slacks, shape ``(N, K)``.
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        N = self.horizon
        return (z[:self.n_x].reshape(N, self.n),
                z[self.n_x:self.slack0].reshape(N, self.n_input),
                z[self.slack0:].reshape(N, self.n_constraints))

    def stack(self, X: np.ndarray, D: np.ndarray, S: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`split`: ``z`` from ``X (N, n)``, ``D (N, n_input)``, ``S (N, K)``."""
        return np.concatenate([np.ravel(X), np.ravel(D), np.ravel(S)])
