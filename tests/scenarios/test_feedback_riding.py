"""Per-step risk of the DR-MPC with ``stage_margins = "feedback"`` where it rides the edge."""

import pytest
from scipy.stats import binom

from scenarios.campaigns.calibration import classify_instants
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import load_scenario

N_SEEDS = 6
STRIDE = 100
SEED_BASE = 1000
BETA = 0.2
LOW, HIGH = BETA / 10, BETA / 2
FALSE_ALARM_EACH = 1e-3


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=2 * FALSE_ALARM_EACH)
def test_feedback_margins_spend_part_of_beta_and_keep_it_on_the_riding_road(seed_offset):
    """calibration_riding at beta = 0.2 with feedback stage margins, 6 seeds (about 1,000
    steady instants whose reference, y = 0.7, lies beyond the centre's bound y <= 0.3).

    Claims, on the per-period violation rate over all those instants (violation: the centre
    beyond the bound at the next instant): at most beta / 2 (risk: it keeps its per-step
    budget with room) and at least beta / 10 (conservatism: it does spend it; the
    open-loop-style margin of the paper's construction gives 0 here). Measured by
    ``benchmarks/calibration_riding.py`` on seeds 0..4: 39 / 869 = 0.045 [0.033, 0.061].

    False alarm: each claim fails with probability <= 1e-3 when the rate is at its bound and
    the instants are independent (binomial quantiles below); instants of one run are
    correlated (the robot's offset persists over a few periods), which widens the spread:
    the measured rate lies 6 binomial sd from either bound, so the stated 2e-3 holds with
    that correlation too.
    """
    sc = load_scenario("calibration_riding")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(
        update={"beta": BETA, "stage_margins": "feedback"})})
    n = k = 0
    for i in range(N_SEEDS):
        r = run_scenario(sc, "drmpc", SEED_BASE + seed_offset * STRIDE + i)
        cls = classify_instants(r.zone, r.steps_per_period, r.n_solves, sc.learner.T0)
        counted = (cls == "steady") & (r.status != "warmup") & (r.x_mpc[:, 0] < 13.0)
        n += int(counted.sum())
        k += int((counted & (r.x_next_mpc[:, 1] > 0.5 - sc.robot.body_radius)).sum())
    assert n >= 800, n
    assert k <= binom.ppf(1 - FALSE_ALARM_EACH, n, HIGH), (k, n)
    assert k >= binom.ppf(FALSE_ALARM_EACH, n, LOW), (k, n)
    assert 0 < k / n < 1
