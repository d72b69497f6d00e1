"""Nominal nonlinear MPC with CasADi and IPOPT: the baseline a practitioner writes first."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from drmpc import backends
from drmpc.backend import Backend, RawSolve, StepData
from drmpc.config import MPCConfig
from drmpc.controllers.base import BaseMPC
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.model import ParametricModel
from drmpc.warm_start import WarmStart, path_warm_start

__all__ = ["NonlinearMPC"]


class NonlinearMPC(BaseMPC):
    """Multiple-shooting nonlinear MPC with the exact (non-convex) obstacle constraints.

    The dynamics are the period map of the model with the learned ``alpha`` (the robot's
    exact closed form when ``sum(alpha) = 1``); obstacles impose
    ``||p_j - c|| >= radius + body_radius - slack``, road edges
    ``a . p_j <= b - body_radius + slack``; the cost is the one of the convex controllers
    without the trust-region term (:class:`drmpc.cost.MPCCost`). IPOPT starts from the
    ``warm_start`` given to ``solve``, else from the previous plan shifted by one period, and
    from the previous multipliers shifted likewise (``warm_start_duals``). No
    tightening: ``tightening`` is zero and ``stage1_*`` report the obstacles' tangent
    half-spaces at the planned stage-1 position (the exact constraint is the disk, which the
    closed loop can check directly). The backend is :class:`drmpc.backends.IpoptNLP`.
    ``MPCConfig.scp_iterations`` is ignored, and so is a ``guide`` path (the disks are
    exact; give a planner's path as ``warm_start`` instead).

    Parameters
    ----------
    model : ParametricModel
        The parameterized model (e.g. :class:`~drmpc.UnicycleModel`).
    cfg : MPCConfig
        Controller settings (``max_iter`` is IPOPT's iteration limit; ``backend`` unused).
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    ipopt_options : mapping or None
        IPOPT options replacing the defaults (see :class:`drmpc.backends.IpoptNLP`), e.g.
        ``{"tol": 1e-10}``.
    warm_start_duals : bool
        Start IPOPT from the previous solution's multipliers shifted by one period (default;
        2-3 iterations instead of 7-8 on the benchmark), retrying cold if that fails.
    """

    def __init__(
        self,
        model: ParametricModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        ipopt_options: Mapping[str, object] | None = None,
        warm_start_duals: bool = True,
    ) -> None:
        self.ipopt_options = dict(ipopt_options or {})
        self.warm_start_duals = bool(warm_start_duals)
        super().__init__(model, cfg, obstacles, edges)

    def _make_backend(self) -> Backend:
        # no margins: one level of slacks, paying slack_penalty (drmpc.backends.ipopt_nlp)
        cost = self._cost(trust=False, physical_penalty=self.cfg.slack_penalty)
        return backends.IpoptNLP(self.model, self.cfg, cost, self.obstacles,
                                 self.edges, ipopt_options=self.ipopt_options,
                                 warm_start_duals=self.warm_start_duals)

    def path_warm_start(self, x0: np.ndarray, poses: np.ndarray,
                        alpha: np.ndarray | None = None) -> WarmStart:
        """Return an initial guess for IPOPT from poses along a planned path.

        :func:`drmpc.warm_start.path_warm_start` for this controller: the poses as states,
        and for the unicycle the wheel speeds that drive them (clipped to the wheel limits).

        Parameters
        ----------
        x0 : numpy.ndarray
            Measured state, shape ``(n,)``.
        poses : numpy.ndarray
            States of stages ``1..N`` along the path, shape ``(N, n)``, e.g.
            :func:`drmpc.planning.reference_states`.
        alpha : numpy.ndarray or None
            Model weights, shape ``(p,)``; ``None``: the first predictor's alone.

        Returns
        -------
        WarmStart
            To pass as ``solve(..., warm_start=...)`` on the period the path is new.

        Raises
        ------
        ShapeError
            If ``x0``, ``poses`` or ``alpha`` has the wrong shape or is not finite.
        """
        return path_warm_start(self, x0, poses, alpha)

    def _iterate(self, step, raw: RawSolve, data: StepData
                 ) -> tuple[RawSolve, StepData, int]:
        """No sequential convex iterations: IPOPT iterates on the nonlinear problem itself."""
        return raw, data, 1

    def _stage1_constraints(self, raw: RawSolve,
                            data: StepData) -> tuple[np.ndarray, np.ndarray]:
        x1 = raw.plan()[0][1] if raw.ok else data.lin.x_nom[1]
        if not np.all(np.isfinite(x1)):
            x1 = data.x0
        normals, offsets = self.constraint_geometry(x1[self._pos][None, :])
        return normals[0], offsets[0]
