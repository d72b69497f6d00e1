"""Per-step risk of the DR-MPC with ``stage_margins = "feedback"`` where it rides the edge."""

import pytest
from riding_cases import riding_violations
from scipy.stats import binom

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
    first = SEED_BASE + seed_offset * STRIDE
    n, k = riding_violations("feedback", BETA, range(first, first + N_SEEDS))
    assert n >= 800, n
    assert k <= binom.ppf(1 - FALSE_ALARM_EACH, n, HIGH), (k, n)
    assert k >= binom.ppf(FALSE_ALARM_EACH, n, LOW), (k, n)
    assert 0 < k / n < 1
