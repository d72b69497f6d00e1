"""The planner's plans on the library's goal-only maps are those of main at 614df74, bit for bit.

The digests below (their first 16 hex digits) were printed by
``python tests/scenarios/loop/planner_digest.py`` with main at 614df74 (``PYTHONPATH`` a checkout
of it), before the planner stopped adding each plan's start to its cached goal graph (it is
frozen now; the start is the plan's own overlay, :mod:`drmpc.planning.search`). A change
that alters plans on purpose must say so and print new ones.
"""

from __future__ import annotations

import pytest
from planner_digest import goal_only_names, scenario_plans

AT_614DF74 = {
    "bicycle_sand": "3aebd48e544b7d2b",  # 43 plans
    "crossing_slippery": "695188383c75f257",  # 42 plans
    "erratic_crosser": "695188383c75f257",  # 42 plans
    "gap_after_change_goal": "674d41753e119a0b",  # 42 plans
    "gap_ahead": "f2681836eb0963ce",  # 43 plans
    "heavy_tail_goal": "8fd671ebcf1ea28e",  # 46 plans
    "narrow_gap": "42ca8cb97cee1c89",  # 43 plans
    "noisy_road_goal": "1ece082514e0ce07",  # 48 plans
    "obstacle_row": "b438181cc0dbb1bd",  # 45 plans
    "oncoming_slow": "9013065c71789863",  # 42 plans
    "paper_open_loop": "db736681006b7373",  # 42 plans
    "rest_near_obstacle": "ba82b2d3d78688db",  # 46 plans
    "slippery_uturn_goal": "95f8f40b521fd119",  # 42 plans
    "stress_gap_change": "506e88ea12ec0512",  # 42 plans
    "stress_noise3x": "8fd671ebcf1ea28e",  # 46 plans
    "stress_slalom": "80fba5c8348b7fbc",  # 52 plans
    "three_zones_goal": "8fd671ebcf1ea28e",  # 46 plans
    "two_crossers": "695188383c75f257",  # 42 plans
    "yaw_slip": "cb193f3a398a3d77",  # 44 plans
    "zone_obstacles": "2fad50e46cea2d22",  # 47 plans
}


def test_every_goal_only_map_has_a_stored_digest():
    assert set(goal_only_names()) == set(AT_614DF74)


@pytest.mark.parametrize("scenario", sorted(AT_614DF74))
def test_plans_are_those_of_614df74(scenario):
    digest, n, _, _ = scenario_plans(scenario)
    assert n >= 41
    assert digest[:16] == AT_614DF74[scenario]
