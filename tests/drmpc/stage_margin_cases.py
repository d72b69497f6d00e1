"""Shared cases of the stage-margin tests (test_feedback_margins, test_recovery_margins)."""

import numpy as np


class Ellipsoid:
    """``{alpha : ||L^{-1} (alpha - alpha_hat)|| <= 1}``: support ``||L^T g||``."""

    def __init__(self, L):
        self.L = np.asarray(L, dtype=float)

    def support(self, g):
        return np.linalg.norm(np.asarray(g) @ self.L, axis=-1)

    def with_delta(self, delta):
        return self


def plan(unicycle, N, turning):
    """A linearized plan of N stages: driving straight, or turning."""
    d = np.tile([9.0, 7.5] if turning else [8.0, 8.0], (N, 1))
    return unicycle.linearize(np.array([0.0, 0.29, 0.1]), d, np.array([0.6, 0.4, 0.0]))
