"""The cost is described once (drmpc.cost.MPCCost); its cvxpy, Clarabel and CasADi forms agree."""

import casadi as ca
import cvxpy as cp
import numpy as np
import pytest

from drmpc import MPCConfig
from drmpc.backends.cvxpy_ltv import cvxpy_cost
from drmpc.cost import MPCCost
from drmpc.layout import DecisionLayout

CFG = MPCConfig(horizon=5, w_track=10.0, w_terminal=20.0, w_effort=1e-3, w_smooth=0.3,
                w_heading=2.0, w_trust=0.07, slack_penalty=1e3)


def _hand_cost(cfg, X, D, S, reference, heading, d_prev, d_nom, pos, head, trust):
    ref = reference
    """The cost of docs/formulation.md written term by term (the test oracle)."""
    P = X[:, pos]
    J = cfg.w_track * np.sum((P - ref) ** 2) + cfg.w_terminal * np.sum((P[-1] - ref[-1]) ** 2)
    if head is not None:
        J += cfg.w_heading * np.sum((X[:, head] - heading) ** 2)
    J += cfg.w_effort * np.sum(D ** 2)
    J += cfg.w_smooth * (np.sum((D[0] - d_prev) ** 2) + np.sum(np.diff(D, axis=0) ** 2))
    if trust:
        J += cfg.w_trust * np.sum((D - d_nom) ** 2)
    return J + cfg.slack_penalty * np.sum(S)


def _random_case(rng, layout):
    N, n, nu, K = layout.horizon, layout.n, layout.n_input, layout.n_constraints
    X, D = rng.normal(size=(N, n)), 5 * rng.normal(size=(N, nu))
    S = rng.uniform(0, 0.1, size=(N, K))
    data = dict(reference=rng.normal(size=(N, 2)), heading=rng.normal(size=N),
                d_prev=5 * rng.normal(size=nu), d_nom=5 * rng.normal(size=(N, nu)))
    return X, D, S, data


@pytest.mark.parametrize("n, nu, K, pos, head, trust", [
    (3, 2, 4, (0, 1), 2, True),      # the unicycle, convex controllers
    (3, 2, 0, (0, 1), 2, False),     # the unicycle, nonlinear controller, no constraints
    (4, 2, 3, (0, 1), None, True),   # a double integrator: no heading term
    (5, 3, 2, (2, 4), 0, True),      # positions not first
])
def test_cvxpy_clarabel_and_casadi_forms_equal_the_hand_written_cost(n, nu, K, pos, head,
                                                                      trust):
    layout = DecisionLayout(CFG.horizon, n, nu, K)
    cost = MPCCost(CFG, layout, pos, head, trust=trust)
    z_var = cp.Variable(layout.size)
    g_par = cp.Parameter(cost.n_rows)
    expr = cvxpy_cost(cost, z_var, g_par)
    P = cost.clarabel_P().toarray()
    P_full = P + P.T - np.diag(np.diag(P))
    zs, gs = ca.SX.sym("z", layout.size), ca.SX.sym("g", cost.n_rows)
    f_ca = ca.Function("J", [zs, gs], [cost.casadi(zs, gs)])
    rng = np.random.default_rng(n + K)
    for _ in range(10):
        X, D, S, data = _random_case(rng, layout)
        z = layout.stack(X, D, S)
        g = cost.targets(**data)
        ref = _hand_cost(CFG, X, D, S, pos=list(pos), head=head, trust=trust, **data)
        z_var.value, g_par.value = z, g
        q, const = cost.clarabel_q(g)
        forms = {"definition": cost.value(z, g), "cvxpy": float(expr.value),
                 "clarabel": 0.5 * z @ P_full @ z + q @ z + const,
                 "casadi": float(f_ca(z, g))}
        for name, value in forms.items():
            assert value == pytest.approx(ref, rel=1e-12, abs=1e-9), name


def test_a_term_of_weight_zero_is_left_out_of_the_description():
    cfg = MPCConfig(horizon=4, w_heading=0.0, w_trust=0.0)
    cost = MPCCost(cfg, DecisionLayout(4, 3, 2, 1), (0, 1), 2)
    assert [t.name for t in cost.terms] == ["track", "terminal", "effort", "smooth"]
    assert cost.n_rows == 4 * 2 + 2 + 8 + 8


def test_the_clarabel_hessian_is_positive_semidefinite_and_fixed_by_the_weights():
    cost = MPCCost(CFG, DecisionLayout(5, 3, 2, 2), (0, 1), 2)
    P = cost.clarabel_P().toarray()
    P_full = P + P.T - np.diag(np.diag(P))
    assert np.linalg.eigvalsh(P_full).min() >= -1e-12
    assert np.allclose(np.tril(P, -1), 0.0)  # Clarabel reads the upper triangle
