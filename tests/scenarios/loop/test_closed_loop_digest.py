"""The unicycle's closed loops are bit-identical to main at 540ef8f (before the robot kinds).

The digests below were printed by ``python tests/scenarios/loop/closed_loop_digest.py`` at commit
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


#: Two defaults changed on purpose since 540ef8f (issue 17): ``three_zones`` states a run
#: budget (``[controller] run_risk = 0.05``) and the planner's default clearance is 0 (it
#: was 0.1). With those two settings put back, the runs are 540ef8f's bit for bit
#: (``OLD_DEFAULTS``); with today's, their digests are ``CHANGED``.
OLD_DEFAULTS = {
    ("three_zones", "drmpc", 0): {("controller", "run_risk"): None},
    ("slippery_uturn_goal", "drmpc", 2): {("planner", "clearance"): 0.1},
}
CHANGED = {
    ("three_zones", "drmpc", 0): "1c970cda130e40f4",
    ("slippery_uturn_goal", "drmpc", 2): "cd552ef64867e4e0",
}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def test_closed_loop_is_bit_identical_to_540ef8f(case):
    assert digest(*case, overrides=OLD_DEFAULTS.get(case)) == AT_540EF8F[case]


@pytest.mark.parametrize("case", sorted(CHANGED), ids=lambda c: f"{c[0]}-{c[1]}")
def test_the_new_defaults_change_only_these_runs_and_reproducibly(case):
    assert digest(*case) == CHANGED[case]
