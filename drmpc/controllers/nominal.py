"""Certainty-equivalent MPC on the learned mean model."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drmpc.config import MPCConfig
from drmpc.controllers.base import ConvexMPC, as_vector
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.model import ParametricModel

__all__ = ["NominalMPC"]


class NominalMPC(ConvexMPC):
    """Certainty-equivalent sequential convex MPC: no tightening (``tau = 0``).

    Parameters
    ----------
    model : ParametricModel
        The parameterized model (e.g. :class:`~drmpc.UnicycleModel`).
    cfg : MPCConfig
        Controller settings.
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    fixed_alpha : numpy.ndarray or None
        If given, shape ``(p,)``: the model weights used at every call whatever ``alpha`` is
        passed to ``solve`` (e.g. ``(1, 0, 0)``, the smooth road): a controller that does not
        learn.
    max_moving : int
        Slots for moving obstacles (:class:`~drmpc.controllers.base.BaseMPC`); the nominal
        MPC avoids their predicted (mean) centres, without margin.
    """

    def __init__(
        self,
        model: ParametricModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        fixed_alpha: np.ndarray | None = None,
        *,
        max_moving: int = 0,
    ) -> None:
        super().__init__(model, cfg, obstacles, edges, max_moving=max_moving)
        self.fixed_alpha = (None if fixed_alpha is None
                            else as_vector(fixed_alpha, model.p, "fixed_alpha"))

    def _model_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return alpha if self.fixed_alpha is None else self.fixed_alpha
