"""A rate pooled over clusters (the runs of a campaign) with a cluster-robust interval.

The per-period violations of one closed-loop run are not independent: they come in short
runs after a give-way, and a run's road and learner state are shared by all its instants. A
binomial (Wilson) interval over the pooled instants then treats ``n`` instants as ``n``
independent trials and is too narrow. Here the runs (seeds) are the clusters:

* the rate is the ratio estimator ``r = sum_i v_i / sum_i n_i`` (``v_i`` events among
  ``n_i`` instants of cluster ``i``, ``k`` clusters);
* its linearized (sandwich) variance, the clusters independent,
  ``V = k / (k - 1) sum_i (v_i - r n_i)^2 / (sum_i n_i)^2``;
* the design effect ``deff = max(1, V / (r (1 - r) / n))`` (never narrower than the
  binomial: a few clusters cannot show under-dispersion reliably) and the effective number of
  instants ``n_eff = n / deff``, reduced further by Korn and Graubard's degrees-of-freedom
  factor ``(z_{1-a/2} / t_{k-1, 1-a/2})^2`` (Korn and Graubard 1998, "Confidence intervals
  for proportions with small expected number of positive counts estimated from survey
  data", Survey Methodology 24(2));
* the Wilson score interval at ``r`` with ``n_eff`` trials.

With no event (``r = 0``) the variance is 0 and ``deff = 1``: the binomial Wilson interval.
The coverage is measured on synthetic clustered Bernoulli data (Markov runs of violations,
heterogeneous clusters) in ``tests/scenarios/analysis/test_cluster_rate.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
from scipy.stats import t as student_t

__all__ = ["ClusterRate", "cluster_rate", "wilson_interval"]


@dataclass(frozen=True)
class ClusterRate:
    """A pooled rate and its intervals.

    Attributes
    ----------
    events, instants : int
        Pooled counts ``sum v_i``, ``sum n_i``.
    clusters : int
        Clusters with at least one instant.
    rate : float
        ``events / instants`` (NaN with no instant).
    lo, hi : float
        Cluster-robust interval (Wilson at the effective sample size).
    wilson_lo, wilson_hi : float
        Per-instant Wilson interval (the instants taken as independent).
    deff : float
        Design effect (>= 1; 1 with no event or one cluster).
    n_eff : float
        Effective number of instants of the cluster interval.
    """

    events: int
    instants: int
    clusters: int
    rate: float
    lo: float
    hi: float
    wilson_lo: float
    wilson_hi: float
    deff: float
    n_eff: float


def wilson_interval(rate: float, n: float, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion ``rate`` observed over ``n`` (real, > 0) trials."""
    if not n > 0:
        return (math.nan, math.nan)
    z = NormalDist().inv_cdf(0.5 + level / 2.0)
    z2 = z * z
    centre = (rate + z2 / (2.0 * n)) / (1.0 + z2 / n)
    half = z / (1.0 + z2 / n) * math.sqrt(rate * (1.0 - rate) / n + z2 / (4.0 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def cluster_rate(events, instants, level: float = 0.95) -> ClusterRate:
    """Pool per-cluster counts into a rate with a cluster-robust interval (module docstring).

    Parameters
    ----------
    events, instants : array_like of int
        Events ``v_i`` and instants ``n_i`` of each cluster, shape ``(k,)``; clusters with no
        instant are ignored.
    level : float
        Two-sided confidence level, in (0, 1).

    Returns
    -------
    ClusterRate

    Raises
    ------
    ValueError
        If the shapes differ, a count is negative, or ``events > instants`` somewhere.
    """
    v = np.asarray(events, dtype=float).ravel()
    n = np.asarray(instants, dtype=float).ravel()
    if v.shape != n.shape:
        raise ValueError(f"events and instants differ in shape: {v.shape} and {n.shape}")
    if (v < 0).any() or (n < 0).any() or (v > n).any():
        raise ValueError("counts must satisfy 0 <= events <= instants in every cluster")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    keep = n > 0
    v, n = v[keep], n[keep]
    k, V, N = int(v.size), float(v.sum()), float(n.sum())
    if N == 0:
        nan = math.nan
        return ClusterRate(0, 0, 0, nan, nan, nan, nan, nan, nan, nan)
    r = V / N
    w_lo, w_hi = wilson_interval(r, N, level)
    deff = 1.0
    if k >= 2 and 0.0 < r < 1.0:
        var = k / (k - 1) * float(np.sum((v - r * n) ** 2)) / (N * N)
        deff = max(1.0, var / (r * (1.0 - r) / N))
    n_eff = N / deff
    if k >= 2:
        z = NormalDist().inv_cdf(0.5 + level / 2.0)
        n_eff *= (z / float(student_t.ppf(0.5 + level / 2.0, k - 1))) ** 2
    lo, hi = wilson_interval(r, n_eff, level)
    return ClusterRate(events=int(V), instants=int(N), clusters=k, rate=r, lo=lo, hi=hi,
                       wilson_lo=w_lo, wilson_hi=w_hi, deff=deff, n_eff=n_eff)
