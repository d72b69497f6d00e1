"""Per-step risk after zone changes with the reserve for jumps of the road (``jump_reserve``)."""

import pytest

from scenarios.campaigns.calibration import classify_instants
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import load_scenario

N_SEEDS = 6
STRIDE = 100
SEED_BASE = 3000
BETA = 0.02
HIGH, LOW = 0.065, BETA / 5


def zones_after_change(stage_margins, jump_reserve, beta, seeds):
    """Run the DR-MPC on ``calibration_zones``; count its after-change instants beyond the edge.

    Returns ``(n, k)``: the instants classed ``after`` (within T0 plant steps of a change,
    the border not inside the period), solved, whose reference (y = 0.7) lies beyond the
    centre's bound ``y <= 0.3``, and those whose next instant has the centre beyond it.
    """
    sc = load_scenario("calibration_zones")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={
        "beta": beta, "stage_margins": stage_margins, "jump_reserve": jump_reserve})})
    bound = 0.5 - sc.robot.body_radius
    n = k = 0
    for seed in seeds:
        r = run_scenario(sc, "drmpc", seed)
        cls = classify_instants(r.zone, r.steps_per_period, r.n_solves, sc.learner.T0)
        counted = (cls == "after") & (r.status != "warmup") & (r.x_mpc[:, 0] > 1.5)
        n += int(counted.sum())
        k += int((counted & (r.x_next_mpc[:, 1] > bound)).sum())
    return n, k


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=1e-2)
def test_jump_reserve_bounds_the_after_change_rate_and_still_spends_beta(seed_offset):
    """calibration_zones at beta = 0.02, ``"recovery"`` with the jump reserve, 6 seeds (about
    670 after-change instants).

    Measured by ``benchmarks/calibration_riding.py`` (docs/formulation.md 4.11): after a
    change the rate was 11/464 = 0.024 (seeds 0..3, exploration) and 14/448 = 0.031 (seeds
    2000..2003) with the reserve, 0.098, 0.084 and 0.091 (seeds 1000..1023) without it.
    Claims: the rate is at most 0.065 (about 3 beta: a bound on the risk the reserve leaves,
    not beta itself, which it does not meet here) and at least beta / 5 (the reserve does
    not push the robot off the edge for good). False alarm: the instants of a run are
    correlated (design effect about 2.2 measured), so about 300 effective instants; at a
    true rate of 0.03 the standard deviation is about 0.0098 and each threshold lies 2.6-3.6
    of them away (normal approximation): together about 5e-3, stated as 1e-2.
    """
    first = SEED_BASE + seed_offset * STRIDE
    n, k = zones_after_change("recovery", True, BETA, range(first, first + N_SEEDS))
    assert n >= 500, n
    assert k <= HIGH * n, (k, n)
    assert k >= LOW * n, (k, n)
