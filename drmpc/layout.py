"""Where each decision variable of the MPC problem sits in one stacked vector ``z``.

``z = (x_1, ..., x_N, d_0, ..., d_{N-1}, s^t_1, ..., s^t_N, s^p_1, ..., s^p_N)``: the states
of stages 1..N (``x_0`` is the measured state, not a variable), the inputs of periods
0..N-1, and two slacks for each of the ``K`` constraints of each stage, which impose
``a . p_j <= b - tau + s^t + s^p``: ``0 <= s^t <= tau`` gives the risk margin way first
(penalty ``MPCConfig.slack_penalty``), ``s^p >= 0`` the physical bound ``a . p_j <= b``
(penalty ``MPCConfig.physical_penalty``, much larger); see ``docs/formulation.md`` section 7. Each
block is in time order, row-major. The cost (:mod:`drmpc.cost`), the direct Clarabel QP, the
cvxpy problems and the IPOPT NLP all use this one ordering.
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
    levels : int
        Slack levels per constraint: 2 (``s^t`` and ``s^p``, the default) or 1 (``s^t`` only,
        uncapped: ``a . p_j <= b - tau + s^t``, the margin and the physical bound giving way
        together; the direct Clarabel path solves this smaller problem first and the
        two-level one only when a margin gives way, see
        :class:`drmpc.backends.ClarabelQP`).
    """

    horizon: int
    n: int
    n_input: int
    n_constraints: int
    levels: int = 2

    @property
    def n_x(self) -> int:
        """Number of state entries ``N n``."""
        return self.horizon * self.n

    @property
    def n_d(self) -> int:
        """Number of input entries ``N n_input``."""
        return self.horizon * self.n_input

    @property
    def n_level(self) -> int:
        """Number of slacks of one level, ``N K``."""
        return self.horizon * self.n_constraints

    @property
    def n_slack(self) -> int:
        """Number of slacks ``levels N K`` (tightening level, then physical level)."""
        return self.levels * self.n_level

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
        """Index of the first slack of the tightening level ``s^t``."""
        return self.n_x + self.n_d

    @property
    def physical0(self) -> int:
        """Index of the first slack of the physical level ``s^p`` (``size`` with one level)."""
        return self.slack0 + self.n_level

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Split a numeric ``z`` into its blocks.

        Returns
        -------
        X : numpy.ndarray
            ``x_1..x_N``, shape ``(N, n)``.
        D : numpy.ndarray
            ``d_0..d_{N-1}``, shape ``(N, n_input)``.
        S_t : numpy.ndarray
            Slacks of the first level ``s^t`` (the margin given way, at most ``tau``) (m),
            shape ``(N, K)``.
        S_p : numpy.ndarray
            Slacks of the second level ``s^p`` (beyond the physical bound) (m), shape
            ``(N, K)``; zeros for a one-level layout.
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        N, K = self.horizon, self.n_constraints
        S_p = (z[self.physical0:].reshape(N, K) if self.levels == 2
               else np.zeros((N, K)))
        return (z[:self.n_x].reshape(N, self.n),
                z[self.n_x:self.slack0].reshape(N, self.n_input),
                z[self.slack0:self.physical0].reshape(N, K), S_p)

    def stack(self, X: np.ndarray, D: np.ndarray, S_t: np.ndarray | None = None,
              S_p: np.ndarray | None = None) -> np.ndarray:
        """Inverse of :meth:`split` (missing slacks are zero).

        Parameters
        ----------
        X : numpy.ndarray
            Shape ``(N, n)``.
        D : numpy.ndarray
            Shape ``(N, n_input)``.
        S_t, S_p : numpy.ndarray or None
            Shape ``(N, K)`` each; ``None`` means zeros.

        Returns
        -------
        numpy.ndarray
            ``z``, shape ``(size,)``.
        """
        zeros = np.zeros(self.n_level)
        parts = [np.ravel(X), np.ravel(D), zeros if S_t is None else np.ravel(S_t)]
        if self.levels == 2:
            parts.append(zeros if S_p is None else np.ravel(S_p))
        return np.concatenate(parts)
