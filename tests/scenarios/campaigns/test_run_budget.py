"""The run budget in the application: the schema field, the CLI options, the variants, the
instants estimate, the run-level table, and a Monte Carlo check of the ledger's promise."""

import math
import re

import numpy as np
import pytest
from scipy.stats import norm
from typer.testing import CliRunner

from drmpc.risk.ledger import RiskLedger, charge_split
from scenarios.campaigns.run_budget import (
    parse_clearances,
    parse_run_risks,
    reads_run_risk,
    variant_family,
    variant_specs,
    with_clearance,
    with_run_risk,
)
from scenarios.cli import app
from scenarios.errors import CampaignError, ScenarioError
from scenarios.loop.build import mpc_config
from scenarios.loop.run_instants import expected_instants
from scenarios.reporting.run_frontier import clopper_pearson, run_level_table
from scenarios.schema.config import load_scenario, parse_scenario

runner = CliRunner()


def _doc(**controller):
    return {"name": "tiny", "start": {"pose": [0.0, 0.0, 0.0]},
            "goal": {"position": [4.0, 0.0]},
            "road": {"edges": [{"normal": [0.0, 1.0], "offset": 1.0},
                               {"normal": [0.0, -1.0], "offset": 1.0}]},
            "obstacles": [{"center": [2.0, 0.45], "radius": 0.2}],
            "noise": {"kind": "gaussian", "sigma": 0.5},
            "timing": {"duration": 4.0}, "controller": controller}


def test_the_schema_takes_a_run_budget_and_maps_it_onto_the_controller():
    sc = parse_scenario(_doc(run_risk=0.05))
    assert sc.controller.run_risk == 0.05
    cfg = mpc_config(sc)
    assert cfg.run_risk == 0.05 and cfg.run_instants == expected_instants(sc)
    assert mpc_config(parse_scenario(_doc())).run_risk is None      # omitted: per step
    assert load_scenario("three_zones").controller.run_risk == 0.05  # the default map


@pytest.mark.parametrize("value", [0.0, 1.0, 1.5, -0.1, "0.05", True, math.nan])
def test_a_bad_run_budget_is_refused_naming_the_field(value):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_doc(run_risk=value))
    text = str(err.value)
    assert "controller.run_risk" in text and "Traceback" not in text


def test_expected_instants_by_hand():
    """Path y = 0 from x = 0 to 4, one sample per 0.05 m (1 m/s x 50 ms): 81 samples. The
    obstacle (centre (2, 0.45), radius 0.2, body 0.2) is within 0.1 m of the body where
    hypot(x - 2, 0.45) <= 0.5, |x - 2| <= 0.218: x in 1.80..2.20, 9 samples; the edges
    (0.8 m of room) never. 9 x 1.5 = 13.5 -> 14 instants."""
    sc = parse_scenario(_doc(cruise_speed=1.0))
    assert expected_instants(sc) == 14
    far = parse_scenario(_doc(cruise_speed=1.0) | {"obstacles": []})
    assert expected_instants(far) == 10                 # at least MIN_INSTANTS


def test_variants_are_named_run_and_recognised():
    sc = load_scenario("three_zones_goal")
    v = with_run_risk(sc, 0.01)
    assert v.name == "three_zones_goal-risk0.01" and v.controller.run_risk == 0.01
    c = with_clearance(sc, 0.05)
    assert c.name == "three_zones_goal-clear0.05" and c.planner.clearance == 0.05
    assert variant_family(v.name) == variant_family(c.name) == "three_zones_goal"
    assert variant_family("three_zones") == "three_zones"
    assert reads_run_risk("drmpc") and reads_run_risk("oracle")
    assert not reads_run_risk("nominal") and not reads_run_risk("nonlinear")
    from scenarios.campaigns.runspec import plan_runs

    base = plan_runs(["three_zones_goal", "three_zones"], ["nominal", "drmpc"], [0])
    extra = variant_specs(base, [0.01, 0.05], [0.0, 0.1])
    names = sorted((s.scenario_label, s.controller) for s in extra)
    # run budgets for the DR-MPC only (three_zones has 0.05 already: no variant); clearances
    # for the goal-only map only (0 is its own: no variant)
    assert names == [("three_zones-risk0.01", "drmpc"), ("three_zones_goal-clear0.1", "drmpc"),
                     ("three_zones_goal-clear0.1", "nominal"),
                     ("three_zones_goal-risk0.01", "drmpc"),
                     ("three_zones_goal-risk0.05", "drmpc")]


def test_the_options_parse_and_refuse_bad_values():
    assert parse_run_risks("0.01, 0.05,0.2,0.05") == [0.01, 0.05, 0.2]
    assert parse_clearances("0,0.025,0.1") == [0.0, 0.025, 0.1]
    for bad in ("0", "1", "0.5,2", "abc", "", "nan", "-0.1"):
        with pytest.raises(CampaignError, match="--run-risks"):
            parse_run_risks(bad)
    for bad in ("-0.1", "x", "", "11"):
        with pytest.raises(CampaignError, match="--clearances"):
            parse_clearances(bad)


@pytest.mark.parametrize("option,value", [("--run-risks", "0.5,1.0"), ("--run-risks", "abc"),
                                          ("--run-risks", "0"), ("--clearances", "-1")])
def test_the_cli_rejects_a_bad_option_with_one_line_and_exit_2(option, value, short_scenario,
                                                               tmp_path):
    out = tmp_path / "c"
    r = runner.invoke(app, ["compare", str(short_scenario), option, value, "--out", str(out),
                            "--scheduler", "synchronous"], env={"COLUMNS": "300"})
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and option in lines[0] and "Traceback" not in r.output
    assert not out.exists()                                  # nothing half written


def test_clopper_pearson_by_hand_and_the_run_level_table():
    lo, hi = clopper_pearson(0, 100)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 100))     # 0.0362
    lo, hi = clopper_pearson(100, 100)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 100))
    lo, hi = clopper_pearson(3, 50)              # against scipy's beta quantiles
    from scipy.stats import beta

    assert lo == pytest.approx(beta.ppf(0.025, 3, 48)) and hi == pytest.approx(
        beta.ppf(0.975, 4, 47))
    rows = [{"scenario": "m-risk0.05", "controller": "drmpc", "seed": s,
             "collision": s == 0, "controller_run_risk": 0.05, "planner_clearance": 0.0,
             "run_family": "m", "reached_goal": True, "time_to_goal": 7.0 + s / 100,
             "violation_count_per_constraint": [int(s < 2), 0]} for s in range(100)]
    t = run_level_table(rows)
    (row,) = t.to_dict("records")
    assert (row["n_runs"], row["collisions"], row["period_end_runs"]) == (100, 1, 2)
    assert row["cp_high"] == pytest.approx(clopper_pearson(1, 100)[1])
    assert row["verdict"].startswith("not resolved")      # 1/100: upper bound 0.054 > 0.05
    assert row["family"] == "m" and row["time_to_goal_median"] == pytest.approx(7.495)


STRIDE = 10_000


@pytest.mark.statistical(false_alarm=2e-3)
def test_a_toy_closed_loop_keeps_its_run_budget_and_spends_it(seed_offset):
    """Monte Carlo of the ledger's promise on a system where the charge is exact.

    1-D robot x_{t+1} = x_t + u_t + w_t, w ~ N(0, s^2), constraint x <= 0, rate limit
    |u| <= 0.05: it starts 0.5 away and rides the constraint at the ledger's level (target
    -z_{1-beta} s), the charge the exact tail probability at the planned gap
    (charge_split, no model term). 40 instants, delta = 0.05, 3000 runs. Claims: the rate of
    runs with a violation is at most delta (union bound), and at least 0.7 times the mean
    spent, less three standard errors (the bound is nearly tight for rare events: the
    ledger spends what it promises).
    The per-run violations are independent Bernoulli(p): with p <= E[spent] <= delta, the
    first claim fails by chance with probability <= 1e-3 (delta + 3.1 sd); the second, for
    p >= 0.9 E[spent] (true here: violations at distinct instants are nearly disjoint),
    with probability <= 1e-3 as well: the test is one-sided at 0.9 E[spent] - 3.1 sd(0.9
    E[spent]). (A fixed 0.7 E[spent] was asserted before; at E[spent] = 0.05 that is above
    0.9 E - 3.1 sd = 0.654 E, and its false-alarm rate was about 6e-3, not 1e-3.)"""
    rng = np.random.default_rng(seed_offset * STRIDE + 17)
    delta, s, T, runs = 0.05, 0.01, 40, 3000
    ledger = RiskLedger(delta=delta, instants=T, reach=0.05)
    violated, spent = np.zeros(runs, bool), np.zeros(runs)
    for i in range(runs):
        state, x = ledger.start(), -0.5
        for _ in range(T):
            alloc = ledger.allocate(state, np.array([[-x]]))
            target = -norm.isf(float(alloc.beta[0, 0])) * s
            plan = x + float(np.clip(target - x, -0.05, 0.05))
            state = ledger.charge(state, alloc, charge_split([-plan], [0.0], [s], 0.0,
                                                             "gaussian"))
            x = plan + s * rng.standard_normal()
            violated[i] |= x > 0.0
        spent[i] = state.spent
    rate, mean_spent = violated.mean(), spent.mean()
    sd = math.sqrt(delta * (1 - delta) / runs)
    assert mean_spent <= delta + 1e-12
    assert rate <= delta + 3.1 * sd, (rate, mean_spent)
    p_low = 0.9 * mean_spent
    assert rate >= p_low - 3.1 * math.sqrt(p_low * (1 - p_low) / runs), (rate, mean_spent)
    assert mean_spent >= 0.5 * delta             # it rides: most of the budget is spent


def test_a_library_scenario_has_a_ledger_per_instant():
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import run_scenario

    sc = load_scenario("three_zones")
    data = sc.model_dump()
    data["timing"]["duration"] = 2.0
    short = type(sc).model_validate(data)
    r = run_scenario(short, "drmpc", seed=0)
    ledger = {k: v for k, v in r.extra.items() if k.startswith("ledger_")}
    assert set(ledger) >= {"ledger_rate", "ledger_remaining", "ledger_spent", "ledger_charge"}
    solved = np.isfinite(ledger["ledger_remaining"])
    assert solved.sum() >= 30
    rem, spent = ledger["ledger_remaining"][solved], ledger["ledger_spent"][solved]
    np.testing.assert_allclose(rem + spent, 0.05, atol=1e-12)   # nothing lost or created
    assert np.all(np.diff(spent) >= 0)
    m = run_metrics(r)
    assert m["ledger_spent"] == pytest.approx(spent[-1]) and not m["ledger_overspent"]
    nominal = run_scenario(short, "nominal", seed=0)
    assert not any(k.startswith("ledger_") for k in nominal.extra)
    assert re.match(r"^three_zones", sc.name)


def test_the_run_level_report_section_is_written_only_with_budgets_or_clearances(tmp_path):
    from scenarios.reporting.run_frontier import run_level_markdown

    def row(scenario, controller, seed, **kw):
        return {"scenario": scenario, "controller": controller, "seed": seed,
                "collision": False, "reached_goal": True, "time_to_goal": 7.0 + seed / 10,
                "violation_count_per_constraint": [0], "scenario_digest": "0" * 64,
                "run_family": "m", "controller_run_risk": None, "planner_clearance": 0.0} | kw

    plain = [row("m", "nominal", s) for s in range(3)]
    assert run_level_markdown(tmp_path, plain) == []           # nothing to say
    rows = plain + [row("m-risk0.05", "drmpc", s, controller_run_risk=0.05) for s in range(3)]
    rows += [row("m-clear0.1", "nominal", s, planner_clearance=0.1) for s in range(3)]
    lines = run_level_markdown(tmp_path, rows)
    text = "\n".join(lines)
    assert "per-run collision rate against delta" in text and "Clopper-Pearson" in text
    assert (tmp_path / "run_frontier_m.png").is_file() and "run_frontier_m.png" in text
    assert "m-risk0.05" in text and "[0.000, 0.708]" in text    # 0 of 3: 1 - 0.025^(1/3)
