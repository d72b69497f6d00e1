"""Per-step risk of the DR-MPC with ``stage_margins = "recovery"`` where it rides the edge."""

import pytest
from riding_cases import riding_violations
from scipy.stats import binom

N_SEEDS = 5
STRIDE = 100
SEED_BASE = 2000
BETA = 0.2
LOW, HIGH = BETA / 5, BETA
FALSE_ALARM_EACH = 1e-3


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=2 * FALSE_ALARM_EACH)
def test_recovery_margins_keep_beta_and_spend_at_least_a_fifth_of_it(seed_offset):
    """calibration_riding at beta = 0.2 with recovery stage margins, 5 seeds (about 870
    steady instants whose reference, y = 0.7, lies beyond the centre's bound y <= 0.3).

    Issue 17's per-step target on one riding cell, both halves: the per-period violation
    rate over all those instants (violation: the centre beyond the bound at the next
    instant) is not above beta (risk) and not below beta / 5 (conservatism). Measured by
    ``benchmarks/calibration_riding.py`` (docs/formulation.md 4.10): recovery 51/870 = 0.059
    on seeds 0..4 and 83/1740 = 0.048 on seeds 1000..1009 (``"propagated"`` 0.044 and 0.037,
    ``"period"`` 0.075 and 0.074).

    False alarm: each claim fails with probability <= 1e-3 when the rate is at its bound and
    the instants are independent (binomial quantiles: with about 870 instants the lower
    claim fails below a rate of about 0.02, the upper above about 0.24). Instants of one run
    are correlated over a few periods (violations come in short runs after a give-way),
    which widens the spread; the measured rates lie more than 4 binomial sd inside both
    thresholds, so the stated 2e-3 holds with that correlation too.
    """
    first = SEED_BASE + seed_offset * STRIDE
    n, k = riding_violations("recovery", BETA, range(first, first + N_SEEDS))
    assert n >= 700, n
    assert k <= binom.ppf(1 - FALSE_ALARM_EACH, n, HIGH), (k, n)
    assert k >= binom.ppf(FALSE_ALARM_EACH, n, LOW), (k, n)
