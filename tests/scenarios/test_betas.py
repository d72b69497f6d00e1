"""``drmpc compare --betas``: beta variants, their folders, manifests, resume and tables."""

from __future__ import annotations

import json
import logging

import pandas as pd
import pytest
from typer.testing import CliRunner

from scenarios.campaigns.campaign import (
    MAX_BETAS,
    RunSpec,
    load_run_metrics,
    parse_betas,
    plan_runs,
    run_campaign,
    run_dir,
    run_one,
)
from scenarios.campaigns.integrity import read_manifest
from scenarios.campaigns.runspec import beta_variant_name, resolve, with_beta
from scenarios.campaigns.versioning import scenario_digest
from scenarios.cli import app
from scenarios.errors import CampaignError
from scenarios.schema.config import load_scenario

TOY = """\
name = "{name}"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [2.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.5
[controller]
beta = 0.05
"""


@pytest.fixture
def toy(tmp_path):
    path = tmp_path / "scen" / "toy.toml"
    path.parent.mkdir()
    path.write_text(TOY.format(name="toy"))
    return str(path)


def counted_run(spec, directory):
    """Fake run: records each execution; metrics from the seed and the variant's beta."""
    calls = directory.parents[3] / "calls.log"
    with calls.open("a") as f:
        f.write(f"{spec.scenario_label}:{spec.controller}:{spec.seed}\n")
    return {"collision": False, "beta_seen": spec.config.controller.beta}


def _calls(out):
    path = out / "calls.log"
    return path.read_text().split() if path.exists() else []


# --- parsing ------------------------------------------------------------------------------

def test_parse_betas_forms_and_errors():
    assert parse_betas("0.02,0.05,0.1") == [0.02, 0.05, 0.1]
    assert parse_betas(" 0.1 , 0.2,") == [0.1, 0.2]
    assert parse_betas("0.05,0.05") == [0.05, 0.05]      # repeats: dropped by the plan
    for bad in ("", ",", "a", "0", "1", "-0.1", "1.5", "nan", "inf", "0.1;0.2"):
        with pytest.raises(CampaignError, match="--betas"):
            parse_betas(bad)
    with pytest.raises(CampaignError, match=f"more than {MAX_BETAS}"):
        parse_betas(",".join(["0.1"] * (MAX_BETAS + 1)))


def test_cli_refuses_bad_betas_before_writing(tmp_path, toy):
    out = tmp_path / "never"
    for bad in ("0", "x", "0.5,2"):
        result = CliRunner().invoke(app, ["compare", toy, "--betas", bad, "--seeds", "1",
                                          "--scheduler", "synchronous", "--out", str(out)])
        assert result.exit_code == 2, result.output
        assert "--betas" in result.output and "Traceback" not in result.output
    assert not out.exists()


# --- variants -----------------------------------------------------------------------------

def test_a_beta_variant_replaces_controller_beta_and_the_name_only(toy):
    base = load_scenario(toy)
    variant = with_beta(base, 0.02)
    assert variant.name == "toy-beta0.02" == beta_variant_name("toy", 0.02)
    assert variant.controller.beta == 0.02 and base.controller.beta == 0.05
    assert variant.learner.beta == base.learner.beta
    a, b = base.model_dump(), variant.model_dump()
    assert {k for k in a if a[k] != b[k]} == {"name", "controller"}
    assert {k for k in a["controller"] if a["controller"][k] != b["controller"][k]} == {"beta"}
    # its own digest, also at the scenario's own beta (the name is content)
    assert scenario_digest(variant) != scenario_digest(base)
    assert scenario_digest(with_beta(base, 0.05)) != scenario_digest(base)
    assert scenario_digest(with_beta(base, 0.02)) == scenario_digest(variant)
    # names of nearby betas never coincide (shortest round-tripping repr)
    assert beta_variant_name("toy", 0.1) != beta_variant_name("toy", 0.1 + 1e-12)
    assert beta_variant_name("toy", 1e-5) == "toy-beta1e-05"


def test_a_variant_name_too_long_is_a_clear_error(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(TOY.format(name="x" * 60))
    with pytest.raises(CampaignError, match=r"--betas 0\.02.*shorter name"):
        with_beta(load_scenario(path), 0.02)


def test_resolve_checks_the_beta(toy):
    for bad in (0.0, 1.0, float("nan"), True, "0.1"):
        with pytest.raises(CampaignError, match="beta"):
            resolve(RunSpec(toy, "nominal", 0, beta=bad))
    spec = resolve(RunSpec(toy, "nominal", 0, beta=0.1))
    assert spec.name == "toy-beta0.1" and spec.family == "toy"
    assert spec.config.controller.beta == 0.1
    assert spec.folder.startswith("toy-beta0.1-")
    # a spec given the variant itself is not varied twice
    again = resolve(RunSpec(toy, "nominal", 0, beta=0.1, config=spec.config))
    assert again.key == spec.key and again.name == spec.name


def test_every_beta_has_its_own_runs_and_folders(toy, tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="scenarios"):
        specs = plan_runs([toy], ["nominal", "drmpc"], [0, 1], [0.02, 0.05, 0.1, 0.05])
    assert "--betas: ignored 1 repeated" in caplog.text
    assert len(specs) == 3 * 2 * 2
    assert [s.beta for s in specs[::4]] == [0.02, 0.05, 0.1]
    assert len({s.key for s in specs}) == 12
    # two betas never share a digest nor a run folder, and each run has its own folder
    by_beta = {}
    for s in specs:
        by_beta.setdefault(s.beta, set()).add(s.key[0])
    assert all(len(d) == 1 for d in by_beta.values())
    assert len(set().union(*by_beta.values())) == 3
    folders = {run_dir(tmp_path, s) for s in specs}
    assert len(folders) == 12
    assert len({f.parts[-3] for f in folders}) == 3
    assert {s.family for s in specs} == {"toy"}
    # without --betas: the scenario as it is
    (plain,) = plan_runs([toy], ["nominal"], [0])
    assert plain.beta is None and plain.name == "toy" and plain.config.controller.beta == 0.05
    assert plain.key[0] not in set().union(*by_beta.values())


def test_a_betas_campaign_keeps_beta_in_the_manifest_and_the_metrics(toy, tmp_path):
    out = tmp_path / "out"
    specs = plan_runs([toy], ["a"], [0, 1], [0.02, 0.1])
    run_campaign(specs, out, scheduler="synchronous", run_function=counted_run)
    assert sorted(_calls(out)) == sorted(
        f"toy-beta{b}:a:{s}" for b in ("0.02", "0.1") for s in (0, 1))
    for spec in specs:
        m = json.loads((run_dir(out, spec) / "metrics.json").read_text())
        assert m["scenario"] == f"toy-beta{spec.beta!r}" and m["beta_seen"] == spec.beta
        assert m["controller_beta"] == spec.beta and m["scenario_family"] == "toy"
    manifest = read_manifest(out)
    assert manifest.specs == specs                       # beta included in the equality
    assert [s.family for s in manifest.specs] == ["toy"] * 4
    # resuming: nothing is recomputed, a new beta only runs its own runs
    run_campaign(plan_runs([toy], ["a"], [0, 1], [0.1, 0.02, 0.2]), out,
                 scheduler="synchronous", run_function=counted_run)
    assert sorted(_calls(out)[4:]) == ["toy-beta0.2:a:0", "toy-beta0.2:a:1"]


def test_a_manifest_spec_runs_the_real_variant(toy, tmp_path):
    """The default run function applies the beta to the reloaded file (digest checked)."""
    out = tmp_path / "out"
    (spec,) = plan_runs([toy], ["nominal"], [0], [0.2])
    run_campaign([spec], out, scheduler="synchronous")
    read = read_manifest(out).specs[0]
    assert read.config is None and read.beta == 0.2
    fresh = tmp_path / "fresh"
    m = run_one(read, fresh)
    assert m["scenario"] == "toy-beta0.2" and m["controller_beta"] == 0.2
    assert m["scenario_digest"] == spec.key[0]
    from scenarios.campaigns.integrity import load_result

    assert load_result(run_dir(fresh, read)).beta == 0.2


# --- the command line: resume gives the same tables ----------------------------------------

DETERMINISTIC = ["scenario", "controller", "n_runs", "collision_rate", "collision_ci_low",
                 "collision_ci_high", "max_constraint_violation_rate", "binding_trials",
                 "binding_violation_rate", "min_clearance_min", "reached_rate",
                 "time_to_goal_median", "path_length_median", "path_length_vs_baseline"]
"""Columns of comparison.csv that do not depend on timing (solve times vary run to run)."""


def _compare(out, toy, seeds, extra=()):
    result = CliRunner().invoke(app, ["compare", toy, "--controllers", "nominal,drmpc",
                                      "--seeds", seeds, "--betas", "0.02,0.1", "--scheduler",
                                      "synchronous", "--out", str(out), "--json", *extra])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_a_resumed_betas_campaign_gives_the_same_tables(toy, tmp_path):
    whole = _compare(tmp_path / "whole", toy, "1")
    # the same campaign, killed: only beta 0.02 done, and one of its runs lost; then resumed
    out = tmp_path / "resumed"
    run_campaign(plan_runs([toy], ["nominal", "drmpc"], [0], [0.02]), out,
                 scheduler="synchronous")
    (spec,) = [s for s in read_manifest(out).specs if s.controller == "drmpc"]
    lost = run_dir(out, spec)
    for f in lost.iterdir():
        f.unlink()
    lost.rmdir()
    resumed = _compare(out, toy, "1")
    assert set(whole["frontier"]) == set(resumed["frontier"]) == {"toy"}
    a = pd.DataFrame(whole["frontier"]["toy"])
    b = pd.DataFrame(resumed["frontier"]["toy"])
    assert len(a) == 4 and list(a["beta"]) == [0.02, 0.1, 0.02, 0.1]
    pd.testing.assert_frame_equal(a[["controller", "beta", *DETERMINISTIC[2:]]],
                                  b[["controller", "beta", *DETERMINISTIC[2:]]])
    ca = pd.read_csv(tmp_path / "whole" / "comparison.csv")[DETERMINISTIC]
    cb = pd.read_csv(out / "comparison.csv")[DETERMINISTIC]
    pd.testing.assert_frame_equal(ca, cb)
    assert list(ca["scenario"].unique()) == ["toy-beta0.02", "toy-beta0.1"]
    # drmpc report rebuilds the same frontier from the manifest
    result = CliRunner().invoke(app, ["report", str(out), "--json"])
    assert result.exit_code == 0, result.output
    again = pd.DataFrame(json.loads(result.stdout)["frontier"]["toy"])
    pd.testing.assert_frame_equal(b[["controller", "beta", *DETERMINISTIC[2:]]],
                                  again[["controller", "beta", *DETERMINISTIC[2:]]])
    assert (out / "frontier_toy.png").is_file()
    assert "## Risk-performance frontier: toy" in (out / "report.md").read_text()


def test_rows_of_a_betas_campaign_load_per_variant(toy, tmp_path):
    out = tmp_path / "out"
    run_campaign(plan_runs([toy], ["a", "b"], [0], [0.05, 0.3]), out,
                 scheduler="synchronous", run_function=counted_run)
    rows = load_run_metrics(out)
    assert sorted((r["scenario"], r["controller"]) for r in rows) == [
        ("toy-beta0.05", "a"), ("toy-beta0.05", "b"), ("toy-beta0.3", "a"),
        ("toy-beta0.3", "b")]
