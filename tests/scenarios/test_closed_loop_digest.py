"""The unicycle's closed loops are bit-identical to main at 540ef8f (before the robot kinds).

The digests below were printed by ``python tests/scenarios/closed_loop_digest.py`` at commit
540ef8f, before any change of the robot-kind work; they cover the states, inputs, weights,
radii, margins, plans and snapshots of each run (no time measurement). A change that alters
the unicycle's numerics on purpose must say so and print new ones.
"""

from __future__ import annotations

import pytest
from closed_loop_digest import CASES, digest

AT_540EF8F = {
    ("three_zones", "drmpc", 0): "71d168e6a760b064",
    ("three_zones", "sample-average", 1): "968623d20da8d6f3",
    ("slippery_uturn_goal", "drmpc", 2): "96e5da8ebcdb95b1",
    ("noisy_road", "nominal", 3): "7d6b68c199abbef5",
    ("gap_after_change", "drmpc-paper", 4): "6cc661772a943f3a",
}


def test_every_case_has_a_stored_digest():
    assert set(CASES) == set(AT_540EF8F)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def test_closed_loop_is_bit_identical_to_540ef8f(case):
    assert digest(*case) == AT_540EF8F[case]
