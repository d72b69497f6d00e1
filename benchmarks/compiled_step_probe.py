"""Probe: what one compiled CasADi call for the linearization and the risk recursions would save.

Issue 22's plan for the DR step is one compiled function per controller and shape that does
the linearization, the risk recursions and the QP data in one call. This script measures,
on the shipped shape (N = 10, 2 obstacles + 2 edges, the split rule's "propagated" stage
margins), the part of it that feeds the risk layer:

* the numpy path of today: :meth:`drmpc.ParametricModel.linearize` (one CasADi call and its
  unpacking), :func:`drmpc.risk.noise.stage_covariances`, :func:`drmpc.risk.noise.std_along`,
  :func:`drmpc.risk.model_error.stage_sensitivities` and the directions ``g = S_p^T a`` of
  :func:`drmpc.risk.model_error.model_error_margin`;
* one SX function of ``(x0, d_nom, alpha, normals, sigma)`` that returns the same quantities
  (the same recursions, written once more in CasADi), called with one packed argument.

It prints both CPU times (thread CPU, medians of interleaved rounds) and the largest
differences of the outputs, absolute and relative to each output's largest entry: whether
the compiled form could replace the numpy one bit for bit or only to round-off.

Usage: ``python benchmarks/compiled_step_probe.py [--N 10] [--K 4] [--rounds 8]``
"""

from __future__ import annotations

import argparse
import os
import time

import casadi as ca
import numpy as np

import drmpc
from drmpc.risk.model_error import stage_sensitivities
from drmpc.risk.noise import stage_covariances, std_along


def linearized_map(model: drmpc.ParametricModel, closed_form: bool) -> ca.Function:
    """``(x, d, alpha) -> (x_next, A, B, G)``: the period map and its Jacobians, from the
    model's public symbolic map (:meth:`drmpc.ParametricModel.period_map_expr`), built as the
    model builds its own (one common-subexpression pass over the four outputs)."""
    x = ca.SX.sym("x", model.n)
    d = ca.SX.sym("d", model.n_input)
    alpha = ca.SX.sym("alpha", model.p)
    xk = model.period_map_expr(x, d, alpha, closed_form)
    outs = ca.cse([xk, ca.jacobian(xk, x), ca.jacobian(xk, d), ca.jacobian(xk, alpha)])
    return ca.Function("F_lin", [x, d, alpha], outs)


def compiled(model: drmpc.ParametricModel, N: int, K: int) -> ca.Function:
    """One SX function: the roll-out, Jacobians, propagated covariances and sensitivities."""
    n, nu, p, m = model.n, model.n_input, model.p, model.steps_per_period
    i, k = model.position_components
    size = n + N * nu + p + N * K * 2 + 1
    z = ca.SX.sym("z", size)
    x = z[:n]
    alpha = z[n + N * nu:n + N * nu + p]
    nrm = z[n + N * nu + p:n + N * nu + p + N * K * 2]
    sigma = z[-1]
    lin = linearized_map(model, True)
    s1, s2 = (m - 1) / 2.0, (m - 1) * (2 * m - 1) / (6.0 * m)
    eye = ca.DM.eye(n)
    outs_x, outs_c, outs_std, outs_g = [x], [], [], []
    cov = None
    S = None
    for j in range(N):
        d = z[n + nu * j:n + nu * (j + 1)]
        xn, A, B, G = lin(x, d, alpha)
        outs_c.append(xn - ca.mtimes(A, x) - ca.mtimes(B, d))
        D = A - eye
        Q = sigma * sigma * (m * eye + s1 * (D + D.T) + s2 * ca.mtimes(D, D.T))
        cov = Q if cov is None else ca.mtimes(ca.mtimes(A, cov), A.T) + Q
        S = G if S is None else ca.mtimes(A, S) + G
        P = cov[[i, k], [i, k]]
        Sp = S[[i, k], :]
        for kk in range(K):
            a = ca.vertcat(nrm[(j * K + kk) * 2], nrm[(j * K + kk) * 2 + 1])
            outs_std.append(ca.sqrt(ca.fmax(ca.mtimes([a.T, P, a]), 0.0)))
            outs_g.append(ca.mtimes(a.T, Sp).T)
        x = xn
        outs_x.append(xn)
    out = ca.vertcat(*outs_x[1:], *outs_c, *outs_std, *outs_g)
    return ca.Function("step_probe", [z], [ca.densify(out)])


def numpy_path(model, x0, d_nom, alpha, normals, sigma):
    lin = model.linearize(x0, d_nom, alpha)
    cov = stage_covariances(lin.A, sigma, model.steps_per_period, "propagated")
    std = std_along(cov, normals, model.position_components)
    S = stage_sensitivities(lin.G, lin.A, "propagated")
    Sp = S[:, list(model.position_components), :]
    g = np.einsum("jka,jap->jkp", normals, Sp)
    return lin.x_nom[1:], lin.c, std, g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=10)
    ap.add_argument("--K", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=8)
    args = ap.parse_args()
    N, K = args.N, args.K
    model = drmpc.UnicycleModel()
    rng = np.random.default_rng(0)
    x0 = np.array([0.3, -0.1, 0.2])
    d_nom = 5.0 + 0.5 * rng.standard_normal((N, 2))
    alpha = np.array([0.6, 0.4, 0.0])
    ang = rng.uniform(0, 2 * np.pi, (N, K))
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    sigma = 6e-4
    c0 = time.thread_time()
    fn = compiled(model, N, K)
    build = time.thread_time() - c0

    def compiled_path():
        zz = np.concatenate((x0, d_nom.reshape(-1), alpha, normals.reshape(-1), [sigma]))
        out = fn(zz).full().reshape(-1)
        n = model.n
        o1, o2, o3 = N * n, 2 * N * n, 2 * N * n + N * K
        return (out[:o1].reshape(N, n), out[o1:o2].reshape(N, n),
                out[o2:o3].reshape(N, K), out[o3:].reshape(N, K, model.p))

    ref, new = numpy_path(model, x0, d_nom, alpha, normals, sigma), compiled_path()
    times = {"numpy path": [], "compiled": []}
    for _ in range(args.rounds):
        for key, f in (("numpy path", lambda: numpy_path(model, x0, d_nom, alpha, normals,
                                                            sigma)),
                       ("compiled", compiled_path)):
            t0 = time.thread_time()
            for _ in range(300):
                f()
            times[key].append((time.thread_time() - t0) / 300)
    print(f"load average {os.getloadavg()[0]:.2f}; N = {N}, K = {K}; compiled function built "
          f"in {build:.3f} s CPU")
    for key, v in times.items():
        print(f"  {key:12} {1e6 * np.median(v):7.1f} us per call (thread CPU, median of "
              f"{args.rounds} rounds of 300)")
    for name, a, b in zip(("positions", "c", "std", "g"), ref, new, strict=True):
        diff = float(np.max(np.abs(a - b)))
        scale = float(np.max(np.abs(a))) or 1.0
        print(f"  {name:10} max |numpy - compiled| {diff:.3e} (relative {diff / scale:.3e}); "
              f"bit-identical: {bool(np.array_equal(a, b))}")


if __name__ == "__main__":
    main()
