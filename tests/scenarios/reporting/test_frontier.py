"""The risk-performance frontier: its numbers, report.md, report.html (text and browser).

A campaign over two scenarios x three betas x three controllers x 6 seeds is run with a fake
run function whose metrics are drawn from the seed (collisions, binding steps and their
violations, time to goal), so that the rates differ between betas and controllers. The
frontier is checked against counts made independently from ``summary.csv``.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pandas as pd
import pytest

from scenarios.campaigns.campaign import load_run_metrics, plan_runs, run_campaign
from scenarios.reporting.frontier import families, frontier_table, plot_frontier
from scenarios.reporting.report import write_campaign_outputs

if os.environ.get("DRMPC_REQUIRE_BROWSER") == "1":
    import bs4
else:
    bs4 = pytest.importorskip("bs4", reason="beautifulsoup4 comes with the docs extra: "
                                            "pip install -e '.[dev]'")

TOY = """\
name = "{name}"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [{goal}, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.5
"""
BETAS = (0.02, 0.05, 0.1)
CONTROLLERS = ("nominal", "drmpc", "oracle")
SEEDS = range(6)


def fake_run(spec, directory):
    """Metrics of a pretend run, drawn from (scenario, controller, beta, seed)."""
    key = [int(spec.seed), CONTROLLERS.index(spec.controller), int(1000 * spec.beta),
           len(spec.family)]
    rng = np.random.default_rng(key)
    bind = int(rng.integers(0, 40))
    viol = int(rng.binomial(bind, spec.beta))
    reached = bool(rng.random() < 0.8)
    return {
        "collision": bool(rng.random() < 0.3), "min_clearance": float(rng.normal(0.05, 0.05)),
        "max_violation_rate": 0.0, "violation_rates": [0.0],
        "violation_count": viol, "violation_trials": 100,
        "violation_count_per_constraint": [viol], "violation_trials_per_constraint": [100],
        "binding_count": bind, "binding_violation_count": viol,
        "reached_goal": reached, "time_to_goal": float(rng.uniform(5, 8)) if reached else None,
        "path_length": float(rng.uniform(11, 12)), "cost": 1.0, "control_effort": 1.0,
        "fallback_count": 0, "status_counts": {"optimal": 10}, "run_wall_time": 0.1,
        "solve_time_median": 1e-3, "wall_time_median": 1e-3, "wall_time_p95": 2e-3,
        "alpha_error_mean": 0.0, "eps_hat_median": 0.0,
    }


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("frontier")
    files = []
    for name, goal in (("alpha", 2.0), ("bravo", 3.0)):
        path = root / f"{name}.toml"
        path.write_text(TOY.format(name=name, goal=goal))
        files.append(str(path))
    specs = plan_runs(files, list(CONTROLLERS), list(SEEDS), list(BETAS))
    out = root / "out"
    run_campaign(specs, out, scheduler="synchronous", run_function=fake_run)
    import matplotlib

    matplotlib.use("Agg")
    write_campaign_outputs(out, specs, "test machine")
    return out


def test_the_frontier_matches_counts_from_the_summary(campaign):
    rows = load_run_metrics(campaign)
    assert set(families(rows)) == {"alpha", "bravo"}
    summary = pd.read_csv(campaign / "summary.csv")
    for family in ("alpha", "bravo"):
        table = frontier_table(rows, family)
        assert len(table) == len(BETAS) * len(CONTROLLERS)
        assert list(table["controller"]) == [c for c in CONTROLLERS for _ in BETAS]
        assert list(table["beta"]) == list(BETAS) * len(CONTROLLERS)
        for _, r in table.iterrows():
            mine = summary[(summary["scenario"] == f"{family}-beta{r['beta']!r}")
                           & (summary["controller"] == r["controller"])]
            assert len(mine) == len(SEEDS) == r["n_runs"]
            assert (mine["scenario_family"] == family).all()
            assert (mine["controller_beta"] == r["beta"]).all()
            assert r["collision_rate"] == mine["collision"].sum() / len(mine)
            bind, viol = mine["binding_count"].sum(), mine["binding_violation_count"].sum()
            assert r["binding_trials"] == bind
            assert r["binding_violation_rate"] == pytest.approx(viol / bind)
            assert r["reached_rate"] == mine["reached_goal"].mean()
            assert r["time_to_goal_median"] == pytest.approx(mine["time_to_goal"].median())
            # Wilson 95% bounds, by the closed form (z = 1.959964)
            z, n, k = 1.959963984540054, len(mine), mine["collision"].sum()
            p = k / n
            centre = (p + z * z / (2 * n)) / (1 + z * z / n)
            half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
            assert r["collision_ci_low"] == pytest.approx(max(0.0, centre - half), abs=1e-9)
            assert r["collision_ci_high"] == pytest.approx(min(1.0, centre + half), abs=1e-9)
    # the rates do differ between betas (the test can fail)
    table = frontier_table(rows, "alpha")
    assert table["binding_violation_rate"].nunique() > 3


def test_a_family_needs_two_betas_and_plain_runs_are_no_family():
    rows = [{"scenario": "s-beta0.1", "controller": "a", "scenario_family": "s",
             "controller_beta": 0.1}, {"scenario": "t", "controller": "a"}]
    assert families(rows) == {}
    rows.append({"scenario": "s-beta0.2", "controller": "a", "scenario_family": "s",
                 "controller_beta": 0.2})
    assert families(rows) == {"s": {"s-beta0.1": 0.1, "s-beta0.2": 0.2}}


def test_report_md_shows_the_frontier_table_and_figure(campaign):
    text = (campaign / "report.md").read_text()
    rows = load_run_metrics(campaign)
    for family in ("alpha", "bravo"):
        assert f"## Risk-performance frontier: {family}" in text
        assert f"![frontier](frontier_{family}.png)" in text
        png = campaign / f"frontier_{family}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        block = text.split(f"## Risk-performance frontier: {family}")[1].split("## ")[0]
        lines = [line for line in block.splitlines() if line.startswith("| ")][1:]
        table = frontier_table(rows, family)
        assert len(lines) == len(table)
        for line, (_, r) in zip(lines, table.iterrows(), strict=True):
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert cells[0] == r["controller"] and cells[1] == r["scenario"]
            assert float(cells[2]) == r["beta"]
            assert cells[4] == f"{r['collision_rate']:.2f}" and cells[5] == r["collision_ci"]
            assert cells[6] == f"{r['binding_violation_rate']:.3f}"
            assert cells[7] == r["binding_violation_ci"]
    # the frontier comes before the per-beta sections, which keep their own tables
    assert text.index("Risk-performance frontier: alpha") < text.index("## alpha-beta0.02")
    assert "## bravo-beta0.1" in text
    # several betas: the header does not claim one
    assert "Chance constraints are imposed with beta" not in text


def _soup(campaign):
    return bs4.BeautifulSoup((campaign / "report.html").read_text(encoding="utf-8"),
                             "html.parser")


def _frontier_blocks(soup):
    return [s for s in soup.select("section.slot")
            if s.h3 and s.h3.get_text().startswith("risk-performance frontier")]


def test_report_html_has_the_frontier_under_the_first_variant(campaign):
    soup = _soup(campaign)
    blocks = _frontier_blocks(soup)
    assert len(blocks) == 2 * len(BETAS)        # one per scenario section of the page
    full = [b for b in blocks if b.find("img") is not None]
    assert [b.h3.get_text() for b in full] == ["risk-performance frontier: alpha",
                                               "risk-performance frontier: bravo"]
    pointers = [b.get_text(" ", strip=True) for b in blocks if b.find("img") is None]
    assert all("is shown under alpha-beta0.02" in t or "is shown under bravo-beta0.02" in t
               for t in pointers) and len(pointers) == 4
    rows = load_run_metrics(campaign)
    for block, family in zip(full, ("alpha", "bravo"), strict=True):
        table = frontier_table(rows, family)
        heads = [th.get_text(strip=True) for th in block.select("thead th")]
        # every table of the report says which controller and scenario a row is (issue 21)
        assert heads[:5] == ["controller", "scenario", "beta", "runs", "collision rate"]
        body = block.select("tbody tr")
        assert len(body) == len(table)
        col = {h: i for i, h in enumerate(heads)}
        for tr, (_, r) in zip(body, table.iterrows(), strict=True):
            cells = [td.get_text(strip=True) for td in tr.find_all("td")]
            assert cells[col["controller"]] == r["controller"]
            assert cells[col["scenario"]] == r["scenario"]
            assert float(cells[col["beta"]]) == r["beta"]
            assert float(cells[col["collision rate"]]) == pytest.approx(
                r["collision_rate"], rel=5e-4)
            assert float(cells[col["violation rate when binding"]]) == pytest.approx(
                r["binding_violation_rate"], rel=5e-4)
            assert cells[col["95% CI (collisions)"]] == r["collision_ci"]
            assert cells[col["95% CI (when binding)"]] == r["binding_violation_ci"]
            shown = cells[col["time to goal (s)"]]
            assert float(shown) == pytest.approx(r["time_to_goal_median"], rel=5e-4)


def test_the_frontier_figure_draws_every_controller():
    rows = [{"scenario": f"s-beta{b!r}", "controller": c, "seed": 0, "collision": False,
             "scenario_family": "s", "controller_beta": b} for b in BETAS for c in ("a", "b")]
    table = pd.DataFrame([{"family": "s", "scenario": r["scenario"],
                           "controller": r["controller"], "beta": r["controller_beta"],
                           "n_runs": 5, "collision_rate": 0.2, "collision_ci_low": 0.05,
                           "collision_ci_high": 0.6, "binding_violation_rate": r["controller_beta"],
                           "binding_violation_ci_low": 0.0, "binding_violation_ci_high": 0.3,
                           "time_to_goal_median": 6.0} for r in rows])
    fig = plot_frontier(table)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert labels == ["a", "b"]
    assert re.search("s: risk-performance frontier", fig._suptitle.get_text())
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_frontier_in_headless_chromium(campaign, tmp_path):
    from test_report_html import CHROMIUM_FLAGS, _chromium

    executable = _chromium()
    from playwright.sync_api import sync_playwright

    messages, errors = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=executable, headless=True,
            args=CHROMIUM_FLAGS, viewport={"width": 1400, "height": 1000})
        try:
            page = browser.new_page()
            page.on("console", lambda m: messages.append((m.type, m.text)))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto((campaign / "report.html").as_uri(), wait_until="load")
            sizes = page.eval_on_selector_all(
                "section.slot img", "els => els.map(e => [e.alt, e.complete, e.naturalWidth])")
            assert [s[0] for s in sizes] == ["risk-performance frontier: alpha",
                                             "risk-performance frontier: bravo"]
            assert all(ok and w > 0 for _, ok, w in sizes), sizes
            rows = page.eval_on_selector_all(
                "section.slot table tbody tr",
                "rows => rows.map(r => Array.from(r.cells, c => c.innerText.trim()))")
            assert len(rows) == 2 * len(BETAS) * len(CONTROLLERS)
            # the slot table sorts like the others
            header = page.locator("section.slot table thead th button", has_text="beta").first
            header.click()
            first = page.eval_on_selector_all(
                "section.slot table", "ts => Array.from(ts[0].tBodies[0].rows, "
                                      "r => r.cells[2].innerText.trim())")
            assert [float(b) for b in first] == sorted(float(b) for b in first)
        finally:
            browser.close()
    assert not [t for k, t in messages if k == "error"] and not errors, (messages, errors)
