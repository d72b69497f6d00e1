"""The MPC cost, described once; every backend generates its own form from this description.

With the decision vector ``z`` of :mod:`drmpc.layout`, the cost is

    J(z) = || G z - g ||^2 + c^T z,

``G`` a fixed sparse matrix, ``g`` the data-dependent targets and ``c`` the exact-penalty
weights of the slacks. Stacked rows of ``G z - g`` (each term's rows scaled by ``sqrt(w)``):

=========  ==========================================  ==================================
term       rows (stages j = 1..N, periods l = 0..N-1)  weight
=========  ==========================================  ==================================
track      ``p_j - ref_j``                              ``w_track``
terminal   ``p_N - ref_N``                              ``w_terminal``
heading    ``theta_j - theta_ref_j``                    ``w_heading``
effort     ``d_l``                                      ``w_effort``
smooth     ``d_0 - d_prev``, ``d_l - d_{l-1}``          ``w_smooth``
trust      ``d_l - d_nom_l``                            ``w_trust`` (convex controllers)
=========  ==========================================  ==================================

plus the exact penalties of the two slack levels, ``slack_penalty * sum(s^t) +
physical_penalty * sum(s^p)`` (:mod:`drmpc.layout`). ``p_j`` are the robot's position components and
``theta_j`` its heading component (no heading term for a robot without one). From this one
description :class:`MPCCost` generates Clarabel's ``P``/``q`` blocks (``J = 1/2 z'Pz + q'z +
const``) and the CasADi expression (IPOPT); the cvxpy expression (reference backend) is
:func:`drmpc.backends.cvxpy_ltv.cvxpy_cost`, beside the only module that imports cvxpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from drmpc.config import MPCConfig
from drmpc.layout import DecisionLayout
from drmpc.sparse import CSCMatrix, SparseRows

__all__ = ["CostTerm", "MPCCost"]


@dataclass(frozen=True)
class CostTerm:
    """One squared term of the cost.

    Attributes
    ----------
    name : str
        ``"track"``, ``"terminal"``, ``"heading"``, ``"effort"``, ``"smooth"`` or ``"trust"``.
    weight : float
        Its weight ``w`` (> 0; terms of weight 0 are left out).
    rows : slice
        Its rows in ``G`` and ``g``.
    """

    name: str
    weight: float
    rows: slice


class MPCCost:
    """The tracking cost ``||G z - g||^2 + c^T z`` of one controller.

    Parameters
    ----------
    cfg : MPCConfig
        Weights.
    layout : DecisionLayout
        The ordering of ``z``.
    position_components : tuple of int
        State components of the position (tracked against the reference).
    heading_component : int or None
        State component tracked against the heading reference (``None``: no heading term).
    trust : bool
        Whether to include the trust-region term (sequential convexification only).
    physical_penalty : float or None
        Weight of the physical slacks ``s^p`` (1/m); ``None``: ``cfg.physical_penalty``. A
        problem with the physical level only (the nominal nonlinear MPC) passes
        ``cfg.slack_penalty``: one level needs no priority.
    """

    def __init__(self, cfg: MPCConfig, layout: DecisionLayout,
                 position_components: tuple[int, ...], heading_component: int | None,
                 trust: bool = True, physical_penalty: float | None = None) -> None:
        self.layout = L = layout
        self._args = (cfg, position_components, heading_component, trust, physical_penalty)
        N, nu = L.horizon, L.n_input
        self.position_components = tuple(position_components)
        n_pos = len(self.position_components)
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        terms: list[CostTerm] = []
        n_rows = 0

        def add(name: str, weight: float, entries: list[tuple[np.ndarray, np.ndarray, float]],
                size: int) -> None:
            nonlocal n_rows
            if weight <= 0.0:
                return
            s = np.sqrt(weight)
            for r, c, v in entries:
                rows.append(n_rows + np.asarray(r))
                cols.append(np.asarray(c))
                vals.append(np.full(np.size(r), s * v))
            terms.append(CostTerm(name, float(weight), slice(n_rows, n_rows + size)))
            n_rows += size

        pos = np.array(self.position_components)
        stages = np.arange(1, N + 1)
        x_pos = (L.x(1) + L.n * (stages - 1))[:, None] + pos[None, :]  # (N, n_pos)
        d_all = L.n_x + np.arange(L.n_d)  # d_0..d_{N-1}, row-major
        add("track", cfg.w_track, [(np.arange(N * n_pos), x_pos.ravel(), 1.0)], N * n_pos)
        add("terminal", cfg.w_terminal, [(np.arange(n_pos), x_pos[-1], 1.0)], n_pos)
        if heading_component is not None:
            x_head = L.x(1) + L.n * (stages - 1) + heading_component
            add("heading", cfg.w_heading, [(np.arange(N), x_head, 1.0)], N)
        add("effort", cfg.w_effort, [(np.arange(L.n_d), d_all, 1.0)], L.n_d)
        # smooth: row l is d_l - d_{l-1} (row 0: d_0, its target d_prev)
        add("smooth", cfg.w_smooth, [(np.arange(L.n_d), d_all, 1.0),
                                     (np.arange(nu, L.n_d), d_all[:-nu], -1.0)], L.n_d)
        if trust:
            add("trust", cfg.w_trust, [(np.arange(L.n_d), d_all, 1.0)], L.n_d)
        self.terms = tuple(terms)
        self.n_rows = n_rows
        #: ``G`` (sparse rows: ``G.matvec``, ``G.toarray()``; no ``scipy.sparse``, whose
        #: import costs more than building a controller, see :mod:`drmpc.sparse`)
        self.G = SparseRows(np.concatenate(rows) if rows else np.zeros(0, int),
                            np.concatenate(cols) if cols else np.zeros(0, int),
                            np.concatenate(vals) if vals else np.zeros(0),
                            (n_rows, L.size))
        self.c = np.zeros(L.size)
        self.c[L.slack0:L.physical0] = cfg.slack_penalty
        if L.levels == 2:
            self.c[L.physical0:] = (cfg.physical_penalty if physical_penalty is None
                                    else physical_penalty)
        self._GT = self.G.transpose()
        self._scale = {t.name: np.sqrt(t.weight) for t in self.terms}

    def with_layout(self, layout: DecisionLayout) -> MPCCost:
        """Return the same cost on another layout (e.g. with one slack level)."""
        cfg, pos, head, trust, phys = self._args
        return MPCCost(cfg, layout, pos, head, trust=trust, physical_penalty=phys)

    # ------------------------------------------------------------------ data
    def targets(self, *, reference: np.ndarray, heading: np.ndarray | None,
                d_prev: np.ndarray, d_nom: np.ndarray) -> np.ndarray:
        """Return the targets ``g`` of one solve.

        Parameters
        ----------
        reference : numpy.ndarray
            Reference positions of stages 1..N (m), shape ``(N, n_pos)``.
        heading : numpy.ndarray or None
            Reference headings of stages 1..N (rad), shape ``(N,)`` (unused without heading
            term).
        d_prev : numpy.ndarray
            Input applied in the last period, shape ``(n_input,)``.
        d_nom : numpy.ndarray
            Linearization inputs, shape ``(N, n_input)`` (the trust term's centre).

        Returns
        -------
        numpy.ndarray
            Shape ``(n_rows,)``.
        """
        g = np.zeros(self.n_rows)
        for t in self.terms:
            s = self._scale[t.name]
            if t.name == "track":
                g[t.rows] = s * np.ravel(reference)
            elif t.name == "terminal":
                g[t.rows] = s * np.asarray(reference)[-1]
            elif t.name == "heading":
                g[t.rows] = s * np.asarray(heading)
            elif t.name == "smooth":
                g[t.rows.start:t.rows.start + self.layout.n_input] = s * np.asarray(d_prev)
            elif t.name == "trust":
                g[t.rows] = s * np.ravel(d_nom)
        return g

    # ------------------------------------------------------------------ generated forms
    def value(self, z: np.ndarray, g: np.ndarray) -> float:
        """Return ``J(z)`` for a numeric ``z`` (the definition itself)."""
        r = self.G.matvec(np.asarray(z, dtype=float)) - g
        return float(r @ r + self.c @ z)

    def clarabel_P(self) -> CSCMatrix:
        """Return the upper triangle of ``P = 2 G^T G`` (``J = 1/2 z'Pz + q'z + const``)."""
        return self.G.gram_upper(2.0)

    def clarabel_q(self, g: np.ndarray) -> tuple[np.ndarray, float]:
        """Return ``q = c - 2 G^T g`` and the constant ``g^T g`` of one solve."""
        return self.c - 2.0 * self._GT.matvec(g), float(g @ g)

    def casadi(self, z: Any, g: Any) -> Any:
        """Return the CasADi expression of ``J`` (``z`` and ``g`` SX/MX columns)."""
        G = ca.DM.triplet(self.G.rows.tolist(), self.G.cols.tolist(), self.G.vals.tolist(),
                          *self.G.shape)
        r = ca.mtimes(G, z) - g
        return ca.sumsqr(r) + ca.dot(ca.DM(self.c), z)
