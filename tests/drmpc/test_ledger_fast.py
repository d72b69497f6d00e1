"""``charge_split_fast`` returns ``charge_split``'s float, bit for bit, on every input."""

import math

import numpy as np
import pytest

from drmpc.risk.ledger import charge_split
from drmpc.risk.ledger_fast import charge_split_fast


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def _case(rng, k, levels):
    gaps = rng.normal(0.05, 0.08, k)
    model = np.abs(rng.normal(0.0, 0.03, (levels, k)))
    std = np.abs(rng.normal(0.02, 0.01, k)) + 1e-4
    top = rng.uniform(1e-4, 0.3)
    return gaps, model, std, top * 10.0 ** -np.arange(levels)


def test_random_charges_are_bit_identical():
    """2000 random instants of 1-10 constraints and 1-6 candidate levels (the fast path
    below 8 constraints, the numpy form above), every rule's tail."""
    rng = np.random.default_rng(20261225)
    fast_used = 0
    for trial in range(2000):
        k, n_levels = int(rng.integers(1, 11)), int(rng.integers(1, 7))
        gaps, model, std, levels = _case(rng, k, n_levels)
        tail = ("gaussian", "gaussian", "subgaussian", "chebyshev")[trial % 4]
        want = charge_split(gaps, model, std, levels, tail)
        got = charge_split_fast(gaps, model, std, levels, tail)
        assert isinstance(got, float)
        assert _same(got, want), (trial, got, want)
        fast_used += tail == "gaussian" and k < 8
    assert fast_used > 700


@pytest.mark.parametrize("what", ["tie", "zero_std", "nan_gap", "nan_model", "inf_model",
                                  "empty", "one_level_scalar", "capped", "nan_level",
                                  "inf_gap", "negative_std"])
def test_edge_cases_are_bit_identical(what):
    rng = np.random.default_rng(3)
    gaps, model, std, levels = _case(rng, 4, 6)
    if what == "tie":                       # equal values: the first minimum in both
        model[:] = 0.0
        gaps[:] = 10.0                      # noise 0 at every level: levels decide
        levels = np.array([0.1, 0.01, 0.01, 0.001, 0.001, 0.001])
    elif what == "zero_std":
        std[1] = 0.0
    elif what == "nan_gap":
        gaps[2] = math.nan
    elif what == "nan_model":
        model[3, 1] = math.nan
    elif what == "inf_model":
        model[0, 0] = math.inf
    elif what == "empty":
        gaps, model, std = np.zeros(0), np.zeros((6, 0)), np.zeros(0)
    elif what == "one_level_scalar":
        model, levels = model[0], 0.02
    elif what == "capped":
        gaps[:] = -1.0                      # every noise term near 1: the charge is 1
    elif what == "nan_level":
        levels = levels.copy()
        levels[2] = math.nan
    elif what == "inf_gap":
        gaps[0] = math.inf
    elif what == "negative_std":
        std[0] = -0.01
    want = charge_split(gaps, model, std, levels, "gaussian")
    got = charge_split_fast(gaps, model, std, levels, "gaussian")
    assert _same(got, want), (got, want)
    if what == "capped":
        assert got == 1.0
    if what in ("nan_gap", "nan_model"):
        assert math.isnan(got)


def test_a_hand_computed_charge():
    """One constraint, levels (0.1, 0.01): gap 0.05, margins (0.01, 0.02), s = 0.01:
    ``min(0.1 + Q(4), 0.01 + Q(3)) = 0.01 + Q(3)`` with ``Q(x) = erfc(x / sqrt 2) / 2``."""
    got = charge_split_fast(np.array([0.05]), np.array([[0.01], [0.02]]), np.array([0.01]),
                            np.array([0.1, 0.01]), "gaussian")
    q3 = 0.5 * math.erfc(3.0 / math.sqrt(2.0))
    assert got == pytest.approx(0.01 + q3, rel=1e-9)
    assert q3 == pytest.approx(0.0013498980316301, rel=1e-9)
