"""The reference controllers say what they are; the oracle is the DR-MPC's construction with
perfect knowledge at the same per-step budget (issue 17)."""

import pytest

from scenarios.loop.controllers import CONTROLLERS, build_controller, controller_lines
from scenarios.loop.feeds import LearnedSetFeed, OracleFeed
from scenarios.schema.config import load_scenario


@pytest.mark.parametrize("stage_margins", [None, "feedback"])
def test_the_oracle_is_the_drmpc_with_alpha_star_and_the_whole_beta_for_the_noise(
        stage_margins):
    sc = load_scenario("three_zones")
    if stage_margins is not None:
        sc = sc.model_copy(update={"controller": sc.controller.model_copy(
            update={"stage_margins": stage_margins, "beta": 0.1})})
    dr = build_controller("drmpc", sc)
    oracle = build_controller("oracle", sc)
    a, b = dr.policy.controller.cfg, oracle.policy.controller.cfg
    assert isinstance(oracle.feed, OracleFeed) and isinstance(dr.feed, LearnedSetFeed)
    assert b.risk == "noise-quantile" and a.risk == "split"
    assert (b.beta, b.stage_margins, b.horizon) == (a.beta, a.stage_margins, a.horizon)
    same = build_controller("oracle-quantile", sc).policy.controller.cfg
    assert same == b


def test_every_controller_has_a_description_the_report_shows():
    for spec in CONTROLLERS.values():
        assert len(spec.description) > 20, spec.name
    lines = controller_lines(["oracle", "drmpc", "oracle", "not-a-controller"])
    assert len(lines) == 2
    assert lines[0].startswith("- `oracle`: ") and "alpha*" in lines[0]
    assert "per run" in lines[0]
