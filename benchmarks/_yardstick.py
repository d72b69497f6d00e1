"""A yardstick of the host's speed, for the benchmark scripts (``from _yardstick import ...``).

The shared development machine's speed drifts by up to 1.8x in CPU time within a minute
(issue 22), so absolute CPU figures do not reproduce from one run to the next. Every
benchmark therefore also measures this fixed problem, which does not depend on drmpc's code,
before and after its own measurements in the same process, and prints its figures as ratios
to it beside the absolute ones.

The problem (issue 22): Clarabel solving a fixed random MPC-shaped QP, N = 20 stages of a
double-integrator chain in the plane (4 states: position and velocity on two axes; 2 inputs:
the accelerations), box bounds on every state and input, 60 sparse general inequalities on
stage positions (random half-planes, two non-zeros each, every one satisfied at the
start), quadratic tracking cost; seeded, so the same problem in every process. One
measurement is the thread CPU time (``time.thread_time``) of building a fresh Clarabel
solver and solving; the yardstick is the median over ``repeats`` of them (about 2.5 ms on a
quiet host).

Usage::

    ys = Yardstick()          # measures once ("before")
    ...                       # the benchmark
    ys.measure()              # "after"
    print(ys.describe())      # both, and the value the ratios use (their mean)
    ratio = cpu_seconds / ys.value
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

__all__ = ["Yardstick", "yardstick_problem", "yardstick_once"]

N, NX, NU, N_GENERAL = 20, 4, 2, 60
DT = 0.1
SEED = 20261225


def yardstick_problem(seed: int = SEED) -> tuple:
    """Return ``(P, q, A, b, cones)`` of the yardstick QP in Clarabel's standard form.

    Variables ``z = (x_1..x_N, u_0..u_{N-1})`` (120); ``x_0`` is fixed in the right-hand side.
    Rows: 80 dynamics equalities, 240 box bounds, 60 general inequalities (380 in all).
    """
    rng = np.random.default_rng(seed)
    Ad = np.eye(NX)
    Ad[0, 2] = Ad[1, 3] = DT
    Bd = np.zeros((NX, NU))
    Bd[0, 0] = Bd[1, 1] = 0.5 * DT * DT
    Bd[2, 0] = Bd[3, 1] = DT
    nx_all, nu_all = N * NX, N * NU
    n = nx_all + nu_all
    x0 = np.array([0.0, 0.0, 1.0, 0.2])

    def xi(j: int) -> int:          # column of x_j (j >= 1)
        return (j - 1) * NX

    def ui(j: int) -> int:          # column of u_j
        return nx_all + j * NU

    # dynamics: x_{j+1} - A x_j - B u_j = 0 (x_0 moved to b)
    E = sp.lil_matrix((nx_all, n))
    b_eq = np.zeros(nx_all)
    for j in range(N):
        r = j * NX
        E[r:r + NX, xi(j + 1):xi(j + 1) + NX] = np.eye(NX)
        E[r:r + NX, ui(j):ui(j) + NU] = -Bd
        if j == 0:
            b_eq[r:r + NX] = Ad @ x0
        else:
            E[r:r + NX, xi(j):xi(j) + NX] = -Ad
    # box bounds
    hi = np.concatenate([np.tile([20.0, 5.0, 3.0, 3.0], N), np.full(nu_all, 2.0)])
    lo = -np.concatenate([np.tile([5.0, 5.0, 3.0, 3.0], N), np.full(nu_all, 2.0)])
    I_n = sp.identity(n, format="csc")
    # general inequalities: a . p_j <= c on random stages, a random unit normal
    G = sp.lil_matrix((N_GENERAL, n))
    c = np.empty(N_GENERAL)
    for k in range(N_GENERAL):
        j = int(rng.integers(1, N + 1))
        angle = rng.uniform(0.0, 2.0 * np.pi)
        a = np.array([np.cos(angle), np.sin(angle)])
        G[k, xi(j)] = a[0]
        G[k, xi(j) + 1] = a[1]
        c[k] = a @ x0[:2] + rng.uniform(0.5, 3.0)     # satisfied at the start
    A = sp.vstack([E.tocsc(), I_n, -I_n, G.tocsc()], format="csc")
    b = np.concatenate([b_eq, hi, -lo, c])
    # cost: track a moving target on the positions, penalize velocities and inputs
    diag = np.concatenate([np.tile([10.0, 10.0, 0.1, 0.1], N), np.full(nu_all, 0.5)])
    P = sp.diags(diag, format="csc")
    target = np.zeros(n)
    for j in range(1, N + 1):
        target[xi(j):xi(j) + 2] = (0.3 * j, 1.0 + 0.5 * np.sin(0.3 * j))
    q = -diag * target
    cones = [clarabel.ZeroConeT(nx_all), clarabel.NonnegativeConeT(2 * n + N_GENERAL)]
    return P, q, A, b, cones


_PROBLEM = None


def yardstick_once() -> float:
    """Thread CPU seconds of one fresh Clarabel solver built and solved on the yardstick QP."""
    global _PROBLEM
    if _PROBLEM is None:
        _PROBLEM = yardstick_problem()
    P, q, A, b, cones = _PROBLEM
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    c0 = time.thread_time()
    sol = clarabel.DefaultSolver(P, q, A, b, cones, settings).solve()
    cpu = time.thread_time() - c0
    if str(sol.status) != "Solved":
        raise RuntimeError(f"the yardstick QP did not solve: {sol.status}")
    return cpu


class Yardstick:
    """Medians of the yardstick, measured at construction and at each :meth:`measure`.

    Parameters
    ----------
    repeats : int
        Solves per measurement (the median is kept); 60 take about 0.15 s.
    """

    def __init__(self, repeats: int = 60) -> None:
        self.repeats = int(repeats)
        self.medians: list[float] = []
        yardstick_once()          # first-call costs (imports, allocations) not measured
        self.measure()

    def measure(self) -> float:
        """Measure once more; return this measurement's median (thread CPU s)."""
        m = float(np.median([yardstick_once() for _ in range(self.repeats)]))
        self.medians.append(m)
        return m

    @property
    def value(self) -> float:
        """The mean of the measurements' medians (s): what the ratios divide by."""
        return float(np.mean(self.medians))

    def ratio(self, cpu_seconds: float) -> float:
        """``cpu_seconds`` in yardsticks."""
        return cpu_seconds / self.value

    def describe(self) -> str:
        """One line: every measurement (ms), their spread and the value used."""
        ms = ", ".join(f"{1e3 * m:.3f}" for m in self.medians)
        spread = max(self.medians) / min(self.medians)
        return (f"yardstick (Clarabel, fresh solver, fixed MPC-shaped QP; thread-CPU median of "
                f"{self.repeats}): {ms} ms (max/min {spread:.2f}); ratios use "
                f"{1e3 * self.value:.3f} ms")
