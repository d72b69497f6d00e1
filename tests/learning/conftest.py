"""Data for the learning tests: the paper's open-loop unicycle run, any zone sequence."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from learning import unicycle_predictors

H = 1e-3                 # plant step [s]
SIGMA = 0.5 * H          # subGaussian parameter of the additive term h * w (paper)


def mixture(rng: np.random.Generator, size) -> np.ndarray:
    """The paper's noise w: per component 1/2 N(0, 0.5^2) + 1/2 U(-0.5 sqrt 3, 0.5 sqrt 3)."""
    g = rng.normal(0.0, 0.5, size)
    u = rng.uniform(-0.5 * math.sqrt(3), 0.5 * math.sqrt(3), size)
    return np.where(rng.random(size) < 0.5, g, u)


def open_loop(K: int, seed: int, e_of_k=lambda k: (4.0, 0.0), noise: str = "mixture",
              x0=(0.0, 0.0, 0.0)):
    """Open-loop unicycle with the paper's wheel plan (about 10 rad/s), noise ``h * w``.

    Transition k is generated with the road parameter ``e_of_k(k)`` (the true model is
    ``alpha*(e) @ f(x_k, d_k)``, exactly the predictors' span). ``noise``: "mixture" (the
    paper's), "gauss" (N(0, 0.5^2)) or "none".

    Returns
    -------
    pred, X (K + 1, 3), D (K, 2)
    """
    pred = unicycle_predictors()
    rng = np.random.default_rng(seed)
    if noise == "mixture":
        W = H * mixture(rng, (K, 3))
    elif noise == "gauss":
        W = H * rng.normal(0.0, 0.5, (K, 3))
    else:
        W = np.zeros((K, 3))
    X = np.empty((K + 1, 3))
    X[0] = x0
    D = np.empty((K, 2))
    stars: dict = {}
    x = list(map(float, x0))
    Wl = W.tolist()
    p = pred.p
    for k in range(K):
        e = e_of_k(k)
        if e not in stars:
            stars[e] = pred.alpha_star(e).tolist()
        a = stars[e]
        s = 0.5 * math.sin(20e-3 * math.pi * k)
        d = (10.0 - s, 10.0 + s)
        D[k] = d
        F = pred.flat(k, x, d)
        x = [sum(a[i] * F[3 * i + j] for i in range(p)) + Wl[k][j] for j in range(3)]
        X[k + 1] = x
    return pred, X, D


def feed(L, X, D, start=0, stop=None):
    """Feed transitions ``start .. stop - 1`` with their time index."""
    stop = D.shape[0] if stop is None else stop
    for k in range(start, stop):
        L.update(X[k], D[k], X[k + 1], t=k)


@pytest.fixture
def sim():
    """The helpers of this module, for tests that take them as a fixture."""
    return SimpleNamespace(H=H, SIGMA=SIGMA, mixture=mixture, open_loop=open_loop, feed=feed)
