"""report.html: a self-contained page, checked as text and in a real browser.

A tiny campaign (the default scenario cut to 2 s, nominal and drmpc, 2 seeds, in this process)
is run once through ``drmpc compare``. The text checks read the page with BeautifulSoup; the
browser test opens it from the file system in headless Chromium (Debian's ``chromium``, driven
by playwright), takes a screenshot, and asserts: no console error, the tables hold the
numbers of ``comparison.csv`` and ``summary.csv``, every figure has loaded (natural size > 0),
sorting a column sorts it, and clicking a run shows its figures.

Where Chromium or playwright is missing the browser test is skipped with the command to
install them, except with ``DRMPC_REQUIRE_BROWSER=1`` (set by ``.ci/run``): there it fails.
"""

from __future__ import annotations

import base64
import math
import os
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from scenarios.cli import app
from scenarios.reporting.html_report import (
    CampaignView,
    ReportFigure,
    ReportSection,
    comparison_columns,
    drilldown_runs,
    run_id,
)

if os.environ.get("DRMPC_REQUIRE_BROWSER") == "1":
    import bs4  # CI: a missing parser is a failure, not a skip
else:
    bs4 = pytest.importorskip("bs4", reason="beautifulsoup4 comes with the docs extra: "
                                            "pip install -e '.[dev]'")

CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--disable-dev-shm-usage"]
"""Flags for this closed network (no background connections that would be refused)."""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Directory of a finished tiny campaign with its report.html."""
    from scenarios.schema.library import DEFAULT_SCENARIO, library_path

    root = tmp_path_factory.mktemp("html_report")
    text = library_path(DEFAULT_SCENARIO).read_text()
    text = re.sub(r"(?m)^duration = .*$", "duration = 2.0", text)
    text = re.sub(r'(?m)^name = ".*"$', 'name = "tiny"', text)
    scenario = root / "tiny.toml"
    scenario.write_text(text)
    out = root / "cmp"
    result = CliRunner().invoke(app, ["compare", str(scenario), "--controllers",
                                      "nominal,drmpc", "--seeds", "2", "--scheduler",
                                      "synchronous", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def _soup(path: Path):
    return bs4.BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")


def test_compare_writes_a_self_contained_page(campaign):
    page = campaign / "report.html"
    soup = _soup(page)
    images = soup.find_all("img")
    assert images
    for img in images:
        src = img["src"]
        assert src.startswith("data:image/png;base64,"), src[:60]
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    # nothing is fetched: no external script, style sheet or image
    assert not soup.find_all("script", src=True)
    assert not soup.find_all("link", rel="stylesheet")
    assert "http://" not in page.read_text() and "https://" not in page.read_text()
    assert page.stat().st_size < 3_000_000


def test_tables_and_drilldown_cover_every_run(campaign):
    soup = _soup(campaign / "report.html")
    summary = pd.read_csv(campaign / "summary.csv")
    runs = soup.select("table.runs tbody tr")
    assert len(runs) == len(summary) == 4
    for _, r in summary.iterrows():
        rid = run_id("tiny", r["controller"], int(r["seed"]))
        detail = soup.find(id=rid)
        assert detail is not None and detail.has_attr("hidden")
        assert len(detail.find_all("img")) == 4      # map, clearance, learning, solve times
    comparison = soup.select("table.comparison tbody tr")
    assert [row.td.get_text() for row in comparison] == ["nominal", "drmpc"]


def test_drmpc_report_rewrites_the_page(campaign):
    page = campaign / "report.html"
    page.unlink()
    result = CliRunner().invoke(app, ["report", str(campaign)])
    assert result.exit_code == 0, result.output
    assert page.is_file() and "report.html" in (campaign / "report.md").read_text()


def test_a_slot_section_is_rendered_in_place(campaign, monkeypatch, tmp_path):
    import matplotlib.pyplot as plt

    import scenarios.reporting.html_report as html_report
    from scenarios.campaigns.campaign import load_run_metrics
    from scenarios.reporting.tables import aggregate

    seen = []

    def calibration(view: CampaignView):
        seen.append(view)
        fig, ax = plt.subplots(figsize=(2, 1))
        ax.plot([0, 1], [0, 1])
        return ReportSection("Calibration (test)", ["slot text"],
                             [ReportFigure.from_matplotlib(fig, "slot figure")],
                             pd.DataFrame({"beta": [0.05, 0.1], "rate": [0.01, 0.2]}))

    monkeypatch.setattr(html_report, "SLOTS", (calibration, html_report.frontier_section))
    rows = load_run_metrics(campaign)
    out = tmp_path / "copy"
    shutil.copytree(campaign, out)
    html_report.write_html_report(out, rows, aggregate(rows), {}, "test machine", 0.05,
                                  max_drilldown_runs=0)
    soup = _soup(out / "report.html")
    block = soup.select_one("section.slot")
    assert block.h3.get_text() == "Calibration (test)" and "slot text" in block.get_text()
    assert block.find("img")["alt"] == "slot figure"
    assert [td.get_text() for td in block.select("tbody tr")[1].find_all("td")] == ["0.1", "0.2"]
    assert len(seen) == 1 and seen[0].scenario == "tiny" and len(seen[0].rows) == 4
    assert not soup.select("table.runs ~ section.run-detail img")   # drill-down cap 0


def test_drilldown_figures_drawn_in_other_processes_give_the_same_page(campaign, tmp_path):
    # the executor path (drmpc compare hands over its Dask workers, drmpc report a process
    # pool) must not change a byte of the page; a failing executor falls back to this process
    import multiprocessing
    from concurrent.futures import Future, ProcessPoolExecutor

    from scenarios.campaigns.campaign import load_run_metrics
    from scenarios.reporting.html_report import write_html_report
    from scenarios.reporting.tables import aggregate

    rows = load_run_metrics(campaign)
    table = aggregate(rows)
    out = tmp_path / "copy"
    shutil.copytree(campaign, out)
    pages = {}
    write_html_report(out, rows, table, {}, "test machine", 0.05)
    pages["serial"] = (out / "report.html").read_bytes()
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        write_html_report(out, rows, table, {}, "test machine", 0.05, executor=pool)
    pages["pool"] = (out / "report.html").read_bytes()

    class Broken:
        """An executor whose every task fails (a lost worker)."""

        def submit(self, fn, *args):
            future = Future()
            future.set_exception(OSError("worker lost"))
            return future

    write_html_report(out, rows, table, {}, "test machine", 0.05, executor=Broken())
    pages["broken"] = (out / "report.html").read_bytes()
    assert pages["serial"].count(b"data:image/png;base64,") >= 4 * len(rows)
    assert pages["pool"] == pages["serial"] and pages["broken"] == pages["serial"]


class _RecordingExecutor:
    """Runs each task at once in this process; records the run key of every submission and
    of every cancelled future."""

    def __init__(self):
        self.submitted, self.cancelled = [], []

    def submit(self, fn, out, row, dpi):
        from concurrent.futures import Future

        key = (str(row["scenario"]), str(row["controller"]), int(row["seed"]))
        self.submitted.append(key)
        cancelled = self.cancelled

        class Recorded(Future):
            def cancel(self):
                cancelled.append(key)
                return super().cancel()

        future = Recorded()
        future.set_result(fn(out, row, dpi))
        return future


def test_drilldowns_prefetched_in_the_campaign_tail_give_the_same_page(campaign, tmp_path):
    # drmpc compare submits the drill-downs of the runs finished so far once a worker has no
    # run left; the report then takes those it chooses, cancels the others, submits the rest
    from scenarios.campaigns.campaign import load_run_metrics
    from scenarios.reporting.html_report import (
        DrilldownFigures,
        DrilldownPrefetch,
        write_html_report,
    )
    from scenarios.reporting.tables import aggregate

    rows = load_run_metrics(campaign)
    table = aggregate(rows)
    out = tmp_path / "copy"
    shutil.copytree(campaign, out)
    write_html_report(out, rows, table, {}, "test machine", 0.05, max_drilldown_runs=2)
    serial = (out / "report.html").read_bytes()
    final = drilldown_runs(rows, 2)
    assert 0 < len(final) < len(rows)
    key = {id(r): (str(r["scenario"]), str(r["controller"]), int(r["seed"])) for r in rows}
    # finishing order: the runs that are not chosen in the end first
    order = sorted(rows, key=lambda r: key[id(r)] in final)
    for idle_after in (1, len(rows)):
        executor = _RecordingExecutor()
        prefetch = DrilldownPrefetch(out, executor, total=len(rows), idle_after=idle_after,
                                     max_runs=2)
        for k, row in enumerate(order):
            prefetch.add(row)
            if len(rows) - (k + 1) > idle_after:   # before the tail: nothing submitted
                assert executor.submitted == []
        early = list(executor.submitted)
        drilled = DrilldownFigures(out, rows, max_runs=2, executor=executor, prefetch=prefetch)
        write_html_report(out, rows, table, {}, "test machine", 0.05, drilldown=drilled)
        assert (out / "report.html").read_bytes() == serial
        assert set(executor.submitted) == final | set(early)
        assert len(executor.submitted) == len(set(executor.submitted))   # each run once
        assert sorted(executor.cancelled) == sorted(set(early) - final)
    assert set(early) - final   # with idle_after = all runs, a run not chosen was drawn
    with pytest.raises(ValueError, match="another folder or resolution"):
        DrilldownFigures(out, rows, dpi=20, prefetch=DrilldownPrefetch(out, None, 4, 1))


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="a pool needs two CPUs to pay")
def test_drmpc_report_draws_the_drilldowns_in_a_process_pool(campaign, tmp_path, monkeypatch):
    import contextlib

    import scenarios.cli as cli

    out = tmp_path / "copy"
    shutil.copytree(campaign, out)
    assert CliRunner().invoke(app, ["report", str(out)]).exit_code == 0
    serial = (out / "report.html").read_bytes()
    used = []
    real_pool = cli._figure_pool

    @contextlib.contextmanager
    def recorded(n_runs):
        with real_pool(n_runs) as pool:
            used.append((n_runs, pool is not None))
            yield pool

    monkeypatch.setattr(cli, "POOL_MIN_RUNS", 2)   # the tiny campaign has 4 runs
    monkeypatch.setattr(cli, "_figure_pool", recorded)
    result = CliRunner().invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert used == [(4, True)] and (out / "report.html").read_bytes() == serial


def _row(controller, seed, collision=False, reached=True, fallback=0):
    return {"scenario": "s", "controller": controller, "seed": seed, "collision": collision,
            "reached_goal": reached, "fallback_count": fallback}


def test_drilldown_runs_takes_notable_runs_then_whole_lowest_seeds():
    rows = [_row(c, s) for s in range(10) for c in ("nominal", "drmpc")]
    rows[15] = _row("drmpc", 7, collision=True)
    rows[18] = _row("nominal", 9, reached=False)
    chosen = drilldown_runs(rows, limit=7)
    assert ("s", "drmpc", 7) in chosen and ("s", "nominal", 9) in chosen
    # then whole seeds while they fit: seeds 0 and 1 (4 runs) -> 6 in all; seed 2 would be 8
    assert chosen == {("s", "drmpc", 7), ("s", "nominal", 9), ("s", "nominal", 0),
                      ("s", "drmpc", 0), ("s", "nominal", 1), ("s", "drmpc", 1)}
    assert drilldown_runs(rows, limit=0) == set()
    assert len(drilldown_runs(rows, limit=100)) == 20


def test_comparison_columns_put_each_rate_with_its_interval():
    table = pd.DataFrame([{"controller": "a", "n_runs": 3, "collision_rate": 0.0,
                           "collision_ci_low": 0.0, "collision_ci_high": 0.5,
                           "collision_ci": "[0.000, 0.500]", "min_clearance_min": 0.1}])
    cols = comparison_columns(table)
    assert [c[0] for c in cols] == ["controller", "n_runs", "collision_rate",
                                    "min_clearance_min"]
    assert cols[2][3] == "collision" and cols[3][3] is None


# --- the browser ----------------------------------------------------------------------------

def _chromium() -> str:
    path = os.environ.get("DRMPC_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    reasons = []
    if not Path(path).is_file():
        reasons.append("no Chromium (apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        reasons.append("no playwright (pip install -e '.[dev]')")
    if reasons:
        reason = "browser test needs " + " and ".join(reasons)
        if os.environ.get("DRMPC_REQUIRE_BROWSER") == "1":
            pytest.fail(reason + " (DRMPC_REQUIRE_BROWSER=1: CI must run it)", pytrace=False)
        pytest.skip(reason)
    return path


def _number(text: str) -> float:
    text = text.strip().replace("−", "-")
    return math.nan if text in ("–", "") else float(text.split()[0])


def _close(shown: str, expected, scale: float = 1.0) -> bool:
    """``shown`` is ``expected * scale`` rounded to the digits it shows."""
    value = _number(shown)
    if expected is None or (isinstance(expected, float) and math.isnan(expected)):
        return math.isnan(value)
    digits = len(shown.split()[0].split(".")[1]) if "." in shown.split()[0] else 0
    return abs(value - float(expected) * scale) <= 0.5 * 10.0 ** -digits + 1e-12


def test_report_in_headless_chromium(campaign, tmp_path):
    from playwright.sync_api import sync_playwright

    from scenarios.reporting.tables import COMPARISON_COLUMNS

    executable = _chromium()
    comparison = pd.read_csv(campaign / "comparison.csv").set_index("controller")
    summary = pd.read_csv(campaign / "summary.csv")
    messages, page_errors = [], []
    screenshot = tmp_path / "report.png"
    with sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=executable, headless=True,
            args=CHROMIUM_FLAGS, viewport={"width": 1400, "height": 1000})
        try:
            page = browser.new_page()
            page.on("console", lambda m: messages.append((m.type, m.text)))
            page.on("pageerror", lambda e: page_errors.append(str(e)))
            page.goto((campaign / "report.html").as_uri(), wait_until="load")
            page.screenshot(path=str(screenshot), full_page=True)

            # every figure shown on load has been decoded
            visible = page.eval_on_selector_all(
                "img", "els => els.filter(e => e.offsetParent !== null)"
                ".map(e => [e.alt, e.complete, e.naturalWidth, e.naturalHeight])")
            assert len(visible) >= 4                   # rates, map, clearance, solve times
            assert all(ok and w > 0 and h > 0 for _, ok, w, h in visible), visible

            # the comparison table holds comparison.csv's numbers
            heads = page.eval_on_selector_all("table.comparison thead th",
                                              "els => els.map(e => e.innerText.trim())")
            key_of = {head: key for key, head, _ in COMPARISON_COLUMNS}
            cells = page.eval_on_selector_all(
                "table.comparison tbody tr",
                "rows => rows.map(r => Array.from(r.cells, c => c.innerText.trim()))")
            assert [row[0] for row in cells] == ["nominal", "drmpc"]
            checked = 0
            for row in cells:
                expected = comparison.loc[row[0]]
                for head, shown in zip(heads[1:], row[1:], strict=True):
                    if head == "scenario":   # issue 21: the rows name their scenario
                        assert shown == expected["scenario"]
                        continue
                    key = key_of[head.removesuffix(" [95% CI]")]
                    assert _close(shown, expected[key]), (row[0], head, shown, expected[key])
                    interval = re.search(r"\[(.*), (.*)\]", shown)
                    if interval:
                        base = key.removesuffix("_rate")
                        assert _close(interval[1], expected[f"{base}_ci_low"])
                        assert _close(interval[2], expected[f"{base}_ci_high"])
                        checked += 1
            assert checked >= 4            # collision and violation intervals, per controller

            # the table of runs holds summary.csv's numbers
            run_heads = page.eval_on_selector_all("table.runs thead th",
                                                  "els => els.map(e => e.innerText.trim())")
            runs = page.eval_on_selector_all(
                "table.runs tbody tr",
                "rows => rows.map(r => Array.from(r.cells, c => c.innerText.trim()))")
            col = {h: i for i, h in enumerate(run_heads)}
            assert len(runs) == len(summary)
            for row in runs:
                r = summary[(summary["controller"] == row[col["controller"]])
                            & (summary["seed"] == int(row[col["seed"]]))].iloc[0]
                assert row[col["collision"]] == ("yes" if r["collision"] else "no")
                assert _close(row[col["min clearance (cm)"]], r["min_clearance"], 100.0)
                assert _close(row[col["path length (m)"]], r["path_length"])
                assert _close(row[col["max violation rate"]], r["max_violation_rate"])
                assert _close(row[col["solver time (ms)"]], r["solve_time_median"], 1e3)

            # sorting by a numeric column sorts the rows, both ways
            header = page.locator("table.runs thead th button", has_text="min clearance (cm)")
            header.click()
            index = col["min clearance (cm)"]
            values = [_number(r[index]) for r in page.eval_on_selector_all(
                "table.runs tbody tr",
                "rows => rows.map(r => Array.from(r.cells, c => c.innerText.trim()))")]
            assert values == sorted(values)
            header.click()
            values = [_number(r[index]) for r in page.eval_on_selector_all(
                "table.runs tbody tr",
                "rows => rows.map(r => Array.from(r.cells, c => c.innerText.trim()))")]
            assert values == sorted(values, reverse=True)

            # clicking a run opens its drill-down with its figures loaded
            target = run_id("tiny", "drmpc", 1)
            page.click(f'tr[data-run="{target}"]')
            detail = page.locator(f"#{target}")
            assert detail.is_visible()
            figures = detail.locator("img")
            assert figures.count() == 4
            sizes = page.eval_on_selector_all(
                f"#{target} img", "els => els.map(e => [e.alt, e.naturalWidth, "
                                  "e.getBoundingClientRect().width])")
            assert [s[0] for s in sizes] == ["map", "clearance", "learning", "solve times"]
            assert all(w > 0 and shown > 0 for _, w, shown in sizes), sizes
            assert page.locator(".run-detail:not([hidden])").count() == 1
            detail.screenshot(path=str(tmp_path / "run.png"))
        finally:
            browser.close()
    errors = [text for kind, text in messages if kind == "error"]
    assert not errors and not page_errors, (errors, page_errors)
    assert screenshot.stat().st_size > 10_000
    keep = os.environ.get("DRMPC_SCREENSHOT_DIR")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(screenshot, Path(keep) / "report.png")
        shutil.copy(tmp_path / "run.png", Path(keep) / "report_run.png")


def test_the_calibration_slot_pools_the_binding_instants_of_each_controller(tmp_path):
    from scenarios.analysis.metrics import wilson_interval
    from scenarios.reporting.html_report import CampaignView, calibration_section

    def row(controller, kept, viol, gave=0, gave_viol=0, margin=None, model=None):
        return {"controller": controller, "binding_kept_count": kept,
                "binding_kept_violation_count": viol, "gave_way_count": gave,
                "gave_way_violation_count": gave_viol, "stage1_margin_median": margin,
                "stage1_margin_model_median": model}

    rows = [row("nominal", 40, 20, 0, 0), row("nominal", 60, 30),
            row("drmpc", 300, 6, 10, 2, 0.007, 0.0004),
            row("drmpc", 200, 4, 0, 0, 0.009, 0.0002),
            {"controller": "open-loop"}]   # no record of the event: left out
    view = CampaignView(out=tmp_path, scenario="s", rows=rows, table=pd.DataFrame(), beta=0.05)
    section = calibration_section(view)
    t = section.table
    assert list(t.index) == ["nominal", "drmpc"]
    assert t.loc["drmpc", "binding (margin kept)"] == 500 and t.loc["drmpc", "violations"] == 10
    assert t.loc["drmpc", "rate"] == pytest.approx(0.02)
    assert (t.loc["drmpc", "Wilson low"], t.loc["drmpc", "Wilson high"]) == pytest.approx(
        wilson_interval(10, 500))
    assert t.loc["drmpc", "median margin (mm)"] == pytest.approx(8.0)
    assert t.loc["drmpc", "model part (mm)"] == pytest.approx(0.3)
    assert t.loc["drmpc", "margin gave way"] == 10 and t.loc["drmpc", "violations after"] == 2
    assert t.loc["nominal", "rate"] == pytest.approx(0.5)
    assert math.isnan(t.loc["nominal", "median margin (mm)"])
    assert "beta = 0.05" in section.text[0]
    # nothing rode a constraint, or no run recorded the event: no block
    assert calibration_section(CampaignView(out=tmp_path, scenario="s", table=pd.DataFrame(),
                                            rows=[row("drmpc", 0, 0)])) is None
    assert calibration_section(CampaignView(out=tmp_path, scenario="s", table=pd.DataFrame(),
                                            rows=[{"controller": "x"}])) is None
