"""Monte Carlo: stage-1 violation rates of a road-edge chance constraint in closed loop.

The robot is asked to track a path beyond the road edge, so the edge constraint is active at
every step. Plant = the model (alpha = (1, 0, 0)) plus i.i.d. Gaussian noise h w per plant
step, w ~ N(0, 0.5^2 I). Each step the controllers get T = 300 fresh one-step residual atoms
drawn from the true noise (an oracle feed, so the empirical law is the only approximation).
"""

import numpy as np

from drmpc import (
    DRMPC,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    SampleAverageMPC,
    SimpleAmbiguity,
    UnicycleModel,
)

ALPHA = np.array([1.0, 0.0, 0.0])
SIGMA = 0.5


def _closed_loop_violation_rate(ctrl, model, steps, seed):
    rng = np.random.default_rng(seed)
    x = np.array([0.0, 0.9, 0.0])
    d = np.array([6.0, 6.0])
    viol = 0
    for k in range(steps):
        atoms = model.h * SIGMA * rng.standard_normal((300, 3))
        amb = SimpleAmbiguity(atoms=atoms, center=np.zeros(3), radius=2e-5)
        path = np.column_stack([x[0] + 0.05 * np.arange(ctrl.cfg.horizon + 1),
                                np.full(ctrl.cfg.horizon + 1, 1.5)])
        sol = ctrl.solve(x, ALPHA, amb, path, d)
        d = sol.d
        for _ in range(model.m):  # the true plant: noise at every plant step
            x = model.step(x, d, ALPHA) + model.h * SIGMA * rng.standard_normal(3)
        if k >= 10:  # after the approach to the edge
            # the chance constraint: the realized centre against the untightened offsets
            bound = sol.stage1_offsets + sol.tightening[0]
            viol += bool(np.any(sol.stage1_normals @ x[:2] > bound))
    return viol / (steps - 10)


def test_stage1_violation_rates_order_nominal_above_beta_above_sample_average_above_dr():
    model = UnicycleModel()
    beta = 0.1
    cfg = MPCConfig(horizon=10, beta=beta, backend="clarabel", w_heading=0.0)
    edges = [HalfSpace((0, 1), 1.2)]
    n = 300
    rates = {cls.__name__: _closed_loop_violation_rate(cls(model, cfg, [], edges), model,
                                                        n + 10, seed=5)
             for cls in (NominalMPC, SampleAverageMPC, DRMPC)}
    # Nominal plans on the edge: it violates far more often than beta (measured 0.197).
    assert rates["NominalMPC"] > beta
    # CVaR_beta <= 0 under the empirical law of the true period noise implies a violation
    # probability <= beta up to the atoms' sampling error; 0.1 + 3 sqrt(0.1 * 0.9 / 300) = 0.152
    # is a 3-sigma binomial bound (the steps are nearly independent: fresh noise each period).
    assert rates["SampleAverageMPC"] <= beta + 3 * np.sqrt(beta * (1 - beta) / n)
    # The Wasserstein margin can only reduce it (measured: sample average 0.007, DR 0.0).
    assert rates["DRMPC"] <= rates["SampleAverageMPC"]
