"""The unicycle's closed loops are bit-identical to the issue-22 re-baseline.

The digests below cover the states, inputs, weights, radii, margins, plans and snapshots of
each run (no time measurement). Until issue 22 they were those of main at 540ef8f (before the
robot kinds); the re-baseline of issue 22 (branch ``speed3``) changed the numerics on purpose
and printed them anew with ``python tests/scenarios/loop/closed_loop_digest.py``: Clarabel's
iterative refinement is off by default (``MPCConfig.iterative_refinement``; the optimum moves
within the solver's tolerance) and the guided half-spaces are the numpy form again (the
compiled ``drmpc.planning.kernel`` is gone; the forms differed by up to 8e-15 a call). Against
main at f28de30 (the code before) the positions of these runs moved by 1e-7 to 2e-5 m
(``gap_after_change`` with the paper's rule, a run that reaches its goal in neither, by
2.7 cm; no fallback in either). A change that alters the unicycle's numerics on purpose must
say so and print new ones.
"""

from __future__ import annotations

import pytest
from closed_loop_digest import CASES, digest

BASELINE = {
    ("three_zones", "drmpc", 0): "a3092a8000e2fc4c",
    ("three_zones", "sample-average", 1): "1ef211725d5bed38",
    ("slippery_uturn_goal", "drmpc", 2): "be278c0a5fd5d5cb",
    ("noisy_road", "nominal", 3): "95112ca5fb73e592",
    ("gap_after_change", "drmpc-paper", 4): "8f56b0a307bb55b3",
}


def test_every_case_has_a_stored_digest():
    assert set(CASES) == set(BASELINE)


#: Two defaults changed on purpose since 540ef8f (issue 17): ``three_zones`` states a run
#: budget (``[controller] run_risk = 0.05``) and the planner's default clearance is 0 (it
#: was 0.1). ``BASELINE`` holds the runs with those two settings put back (``OLD_DEFAULTS``;
#: before issue 22's re-baseline they were 540ef8f's bit for bit); with today's, their
#: digests are ``CHANGED``.
OLD_DEFAULTS = {
    ("three_zones", "drmpc", 0): {("controller", "run_risk"): None},
    ("slippery_uturn_goal", "drmpc", 2): {("planner", "clearance"): 0.1},
}
CHANGED = {
    ("three_zones", "drmpc", 0): "e4bacd1eed6353f6",
    ("slippery_uturn_goal", "drmpc", 2): "06fabd6693bed817",
}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def test_closed_loop_is_bit_identical_to_the_baseline(case):
    assert digest(*case, overrides=OLD_DEFAULTS.get(case)) == BASELINE[case]


@pytest.mark.parametrize("case", sorted(CHANGED), ids=lambda c: f"{c[0]}-{c[1]}")
def test_the_new_defaults_change_only_these_runs_and_reproducibly(case):
    assert digest(*case) == CHANGED[case]
