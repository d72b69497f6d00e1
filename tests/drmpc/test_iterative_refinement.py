"""``MPCConfig.iterative_refinement``: Clarabel without its refinement, checked against it."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc import (
    DRMPC,
    ConfigurationError,
    HalfSpace,
    MPCConfig,
    Obstacle,
    SimpleAmbiguity,
    UnicycleModel,
)

OBSTACLES = [Obstacle((3.0, 0.6), 0.4), Obstacle((5.0, -0.6), 0.4)]
EDGES = [HalfSpace((0, 1), 2.0), HalfSpace((0, -1), 2.0)]


@pytest.mark.parametrize("value", [0, 1, "no", None])
def test_the_setting_is_a_bool(value):
    with pytest.raises(ConfigurationError, match="iterative_refinement"):
        MPCConfig(iterative_refinement=value)


def test_without_refinement_the_plans_agree_within_the_solver_tolerance():
    """Both controllers follow their own closed loop of 40 periods from the same states.

    Each period the refined and the unrefined controller solve the same data (the refined
    one's state, shared); their optimal costs agree to 1e-6 relative and their planned
    positions to 1 mm (the optimum's inputs are only weakly determined at Clarabel's 1e-8
    tolerance; measured: 4e-5 m, 1.4e-3 rad/s and 1e-9 relative in the objective on the
    QPs of three_zones, ``benchmarks/clarabel_settings.py``).
    """
    model = UnicycleModel()
    rng = np.random.default_rng(3)
    ctrls = [DRMPC(model, MPCConfig(horizon=10, beta=0.05, iterative_refinement=flag),
                   OBSTACLES, EDGES) for flag in (True, False)]
    alpha = np.array([0.6, 0.4, 0.0])
    x, d = np.zeros(3), np.zeros(2)
    worst_cost, worst_pos = 0.0, 0.0
    for _ in range(40):
        amb = SimpleAmbiguity(residuals=5e-4 * rng.standard_normal((349, 3)), radius=1e-4,
                              sigma=6e-4)
        ref, fast = (c.solve(x, alpha, amb, np.array([9.0, 0.0]), d) for c in ctrls)
        assert fast.status == ref.status
        worst_cost = max(worst_cost, abs(fast.cost - ref.cost) / max(abs(ref.cost), 1.0))
        worst_pos = max(worst_pos, float(np.max(np.abs(fast.plan_x[:, :2] - ref.plan_x[:, :2]))))
        d = ref.d
        x = model.period_map(x, d, alpha) + 1e-3 * rng.standard_normal(3)
    assert worst_cost < 1e-6
    assert worst_pos < 1e-3
