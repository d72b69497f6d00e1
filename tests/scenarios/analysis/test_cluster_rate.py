"""The cluster-robust interval of a pooled rate (scenarios.analysis.cluster_rate)."""

import math

import numpy as np
import pytest
from scipy.stats import binom, binomtest
from scipy.stats import t as student_t

from scenarios.analysis.cluster_rate import cluster_rate, wilson_interval

STRIDE = 10
REPLICATES = 1000
DESIGNS = (   # clusters, rate, mean run length of the events, gamma shape of the heterogeneity
    (10, 0.05, 3.0, 4.0),
    (16, 0.02, 3.0, 4.0),
    (24, 0.02, 5.0, 2.0),
)
MISS_CLAIM = 0.06          # the cluster upper bound misses (is below the rate) at most this often
WILSON_MISS_CLAIM = 0.15   # the per-instant Wilson upper bound misses at least this often
FALSE_ALARM_EACH = 1e-3 / (2 * len(DESIGNS))


def clustered_counts(rng, k, p, run_length, shape, n_low=100, n_high=250):
    """Events and instants of ``k`` clusters: a stationary two-state Markov chain per cluster.

    Cluster ``i`` has ``n_i`` instants (uniform in ``[n_low, n_high]``) and its own rate
    ``pi_i = p G_i`` (``G_i`` gamma of mean 1 and shape ``shape``; capped at 0.9); started
    in its stationary law, the chain's event indicator has mean ``pi_i`` at every instant
    and events come in runs of mean length ``run_length``. The pooled rate's target
    ``E[sum v] / E[sum n]`` is ``E[pi] = p`` (the cap moves it by less than 1e-9 here).
    """
    n = rng.integers(n_low, n_high + 1, size=k)
    pi = np.minimum(p * rng.gamma(shape, 1.0 / shape, size=k), 0.9)
    stay = 1.0 - 1.0 / run_length
    up = pi / (run_length * (1.0 - pi))
    state = rng.random(k) < pi
    v = np.zeros(k)
    for t in range(int(n.max())):
        v += state * (t < n)
        u = rng.random(k)
        state = np.where(state, u < stay, u < up)
    return v, n


def test_ratio_variance_and_design_effect_by_hand():
    """v = (0, 2, 5), n = (100, 100, 100): r = 7/300, V = 3/2 * sum (v - r n)^2 / 300^2."""
    res = cluster_rate([0, 2, 5], [100, 100, 100])
    r = 7 / 300
    dev = [0 - 100 * r, 2 - 100 * r, 5 - 100 * r]
    V = 1.5 * sum(x * x for x in dev) / 300 ** 2
    deff = V / (r * (1 - r) / 300)
    z, t2 = 1.959963984540054, student_t.ppf(0.975, 2)
    n_eff = 300 / deff * (z / t2) ** 2
    assert res.rate == pytest.approx(r, rel=1e-12)
    assert res.deff == pytest.approx(deff, rel=1e-12)
    assert res.n_eff == pytest.approx(n_eff, rel=1e-12)
    # Wilson at real n: centre and half-width by hand
    c = (r + z * z / (2 * n_eff)) / (1 + z * z / n_eff)
    h = z / (1 + z * z / n_eff) * math.sqrt(r * (1 - r) / n_eff + z * z / (4 * n_eff ** 2))
    assert (res.lo, res.hi) == pytest.approx((c - h, c + h), rel=1e-12)
    assert res.clusters == 3 and res.events == 7 and res.instants == 300


def test_wilson_interval_matches_scipy_at_integer_counts():
    for k, n in ((0, 50), (3, 200), (17, 40), (40, 40)):
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert wilson_interval(k / n, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    res = cluster_rate([3, 14], [100, 100])
    ci = binomtest(17, 200).proportion_ci(method="wilson")
    assert (res.wilson_lo, res.wilson_hi) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_no_event_gives_the_binomial_design_effect_and_a_wider_interval():
    res = cluster_rate([0, 0, 0, 0], [50, 80, 60, 70])
    assert res.rate == 0.0 and res.deff == 1.0 and res.lo == pytest.approx(0.0, abs=1e-15)
    assert res.hi > res.wilson_hi      # the degrees-of-freedom factor widens it


def test_counts_are_checked():
    with pytest.raises(ValueError, match="0 <= events <= instants"):
        cluster_rate([3], [2])
    with pytest.raises(ValueError, match="shape"):
        cluster_rate([1, 2], [3])


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=2 * len(DESIGNS) * FALSE_ALARM_EACH)
def test_cluster_interval_covers_clustered_rates_where_the_binomial_one_does_not(seed_offset):
    """Coverage of the upper bound (the side the riding verdict reads) on clustered data.

    Three designs like calibration_riding's cells (10-24 seeds of 100-250 instants, rates
    0.02-0.05, violations in runs of mean length 3-5, heterogeneous seeds), 1000 replicates
    each. Claims, per design: the cluster bound's miss rate (upper < the true rate) is at
    most 0.06 (nominal 0.025; the variance of a ratio from 10-24 clusters is itself noisy)
    and the per-instant Wilson bound's is at least 0.15 (measured 0.23-0.32 on other seeds:
    the instants' interval is too narrow). Each of the six assertions fails with probability
    <= 1e-3 / 6 when its claim holds at the boundary (binomial quantiles of 1000 replicates,
    which are independent): 1e-3 in total.
    """
    for d, (k, p, L, shape) in enumerate(DESIGNS):
        rng = np.random.default_rng([seed_offset * STRIDE + d, 17])
        miss = wilson_miss = 0
        for _ in range(REPLICATES):
            v, n = clustered_counts(rng, k, p, L, shape)
            res = cluster_rate(v, n)
            miss += res.hi < p
            wilson_miss += res.wilson_hi < p
        assert miss <= binom.ppf(1 - FALSE_ALARM_EACH, REPLICATES, MISS_CLAIM), (d, miss)
        assert wilson_miss >= binom.ppf(FALSE_ALARM_EACH, REPLICATES, WILSON_MISS_CLAIM), (
            d, wilson_miss)
