"""A campaign folder received from someone else (issue 21): tampered, booby-trapped, damaged.

The threat: a user runs ``drmpc report`` (or resumes with ``drmpc compare``) on a folder
that someone else wrote, and that someone edited ``campaign.json`` or a run's files, or
planted pipes, devices and symlinks in it. Every case starts from a real campaign (``drmpc
compare`` of a tiny scenario, 2 controllers x 2 seeds) copied to a fresh folder, with a
folder of the user's own files beside it (the victim).

What must hold:

* tampering (names that are paths, numbers out of range, pipes, devices, huge files,
  symlinks leading out): exit code 2, one line naming the file and what is wrong, within
  seconds, and nothing in the campaign or the victim's folder moved, created or changed;
* damage a crash or a bad editor can leave in a regular file of a run (NaN, a string flag,
  a rate above 1, a truncated file): the run is quarantined inside the campaign with a
  warning naming the file and field, the report is built from the other runs, and the
  victim's folder is untouched.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.cli import app

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from corpus_checks import assert_one_line, snapshot  # noqa: E402

runner = CliRunner()

TINY = """\
name = "tiny"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [2.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.2
"""


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """A finished campaign of 4 runs (nominal, drmpc x seeds 0, 1)."""
    root = tmp_path_factory.mktemp("pristine")
    (root / "tiny.toml").write_text(TINY)
    out = root / "campaign"
    result = runner.invoke(app, ["compare", str(root / "tiny.toml"), "--controllers",
                                 "nominal,drmpc", "--seeds", "2", "--scheduler",
                                 "synchronous", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture
def folders(pristine, tmp_path):
    """(campaign copy, the victim's folder of own files) for one case."""
    out = tmp_path / "received"
    shutil.copytree(pristine, out, symlinks=True)
    victim = tmp_path / "home"
    (victim / "thesis").mkdir(parents=True)
    (victim / "thesis" / "chapter1.tex").write_text("my work")
    (victim / ".bashrc").write_text("export PATH=...")
    (victim / "settings.json").write_text('{"theme": "dark"}')
    shutil.copytree(pristine / "runs", victim / "seed_copy")   # a folder that looks like runs
    return out, victim


# ----------------------------------------------------------------------- the attacker's kit
def manifest(out: Path) -> dict:
    return json.loads((out / "campaign.json").read_text())


def write_manifest(out: Path, data: dict | str) -> None:
    text = data if isinstance(data, str) else json.dumps(data)
    (out / "campaign.json").write_text(text)


def set_run_field(field, value):
    def tamper(out, victim):
        data = manifest(out)
        data["runs"][1][field] = value
        write_manifest(out, data)
    return tamper


def set_header(field, value):
    def tamper(out, victim):
        data = manifest(out)
        data[field] = value
        write_manifest(out, data)
    return tamper


def relative_to_victim(out: Path, victim: Path, what: str) -> str:
    """A path from the run folder's place to the victim's ``what``."""
    return os.path.relpath(victim / what, out / "runs" / "x" / "y")


def controller_escapes(out, victim):
    data = manifest(out)
    data["runs"][0]["controller"] = relative_to_victim(out, victim, "thesis")
    write_manifest(out, data)


def name_escapes(out, victim):
    data = manifest(out)
    data["runs"][0]["name"] = os.path.relpath(victim / "thesis", out / "runs")
    write_manifest(out, data)


def digest_escapes(out, victim):
    data = manifest(out)
    data["runs"][0]["digest"] = "/../../../../" + str(victim)
    write_manifest(out, data)


def a_run(out: Path, controller: str = "nominal", seed: int = 0) -> Path:
    return next((out / "runs").glob(f"*/{controller}/seed_{seed:04d}"))


def replace_with_fifo(name):
    def tamper(out, victim):
        path = a_run(out) / name
        path.unlink()
        os.mkfifo(path)
    return tamper


def replace_with_link(name, target):
    def tamper(out, victim):
        path = a_run(out) / name if "/" not in name else out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
        dest = target if target.startswith("/dev") else str(victim / target)
        path.symlink_to(dest)
    return tamper


def top_link(name, target):
    def tamper(out, victim):
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
        path.symlink_to(victim / target)
    return tamper


def huge(name, size=3 << 30):
    def tamper(out, victim):
        path = out / name if name == "campaign.json" else a_run(out) / name
        with open(path, "r+b") as fh:   # sparse: no disk used
            fh.truncate(size)
    return tamper


def run_folder_links_out(out, victim):
    run = a_run(out)
    shutil.rmtree(run)
    run.symlink_to(next((victim / "seed_copy").glob("*/nominal/seed_0000")))


def scenario_folder_links_out(out, victim):
    folder = next((out / "runs").iterdir())
    shutil.rmtree(folder)
    folder.symlink_to(next((victim / "seed_copy").iterdir()))


def runs_links_out(out, victim):
    shutil.rmtree(out / "runs")
    (out / "runs").symlink_to(victim / "seed_copy")


def quarantine_links_out_and_a_run_is_damaged(out, victim):
    (out / "quarantine").symlink_to(victim / "thesis")
    (a_run(out) / "metrics.json").write_text('{"scenario": "tiny", "contr')


def deeply_nested_manifest(out, victim):
    write_manifest(out, "[" * 200_000 + "]" * 200_000)


def not_utf8_manifest(out, victim):
    (out / "campaign.json").write_bytes(b'{"format": 1, "runs": ["\xff\xfe"]}')


def manifest_is_a_folder(out, victim):
    (out / "campaign.json").unlink()
    (out / "campaign.json").mkdir()


def output_is(name, kind):
    def tamper(out, victim):
        path = out / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
        if kind == "folder":
            path.mkdir()
            (path / "keep.txt").write_text("x")
        elif kind == "fifo":
            os.mkfifo(path)
        else:
            path.write_text("a file where a folder belongs")
    return tamper


def drop_manifest_and(field, value):
    def tamper(out, victim):
        (out / "campaign.json").unlink()
        path = a_run(out) / "metrics.json"
        data = json.loads(path.read_text())
        data[field] = value
        path.write_text(json.dumps(data))
    return tamper


# (id, tamper, words the error line must hold)
REFUSED = [
    ("controller-climbs-to-victim", controller_escapes, ["campaign.json", "controller"]),
    ("controller-absolute", set_run_field("controller", "/etc"), ["controller", "/etc"]),
    ("controller-with-slash", set_run_field("controller", "nominal/../../x"),
     ["controller"]),
    ("controller-empty", set_run_field("controller", ""), ["controller"]),
    ("controller-dotdot", set_run_field("controller", ".."), ["controller"]),
    ("controller-a-number", set_run_field("controller", 7), ["controller"]),
    ("name-climbs-to-victim", name_escapes, ["campaign.json", "name"]),
    ("name-absolute", set_run_field("name", "/tmp"), ["name"]),
    ("name-with-nul", set_run_field("name", "tiny\x00x"), ["name"]),
    ("name-with-newline", set_run_field("name", "tiny\nerror: fake"), ["name"]),
    ("name-too-long", set_run_field("name", "t" * 300), ["name"]),
    ("digest-is-a-path", digest_escapes, ["digest"]),
    ("digest-short", set_run_field("digest", "abc"), ["digest"]),
    ("digest-upper-case", set_run_field("digest", "A" * 64), ["digest"]),
    ("seed-fractional", set_run_field("seed", 1.5), ["seed", "1.5"]),
    ("seed-float-integral", set_run_field("seed", 1.0), ["seed", "1.0"]),
    ("seed-negative", set_run_field("seed", -1), ["seed", "-1"]),
    ("seed-string", set_run_field("seed", "1"), ["seed"]),
    ("seed-bool", set_run_field("seed", True), ["seed", "True"]),
    ("seed-huge", set_run_field("seed", 2**70), ["seed"]),
    ("seed-null", set_run_field("seed", None), ["seed"]),
    ("beta-nan", set_run_field("beta", float("nan")), ["beta", "nan"]),
    ("beta-above-one", set_run_field("beta", 2.0), ["beta"]),
    ("beta-string", set_run_field("beta", "0.1"), ["beta"]),
    ("scenario-empty", set_run_field("scenario", ""), ["scenario"]),
    ("runs-an-object", set_header("runs", {"a": 1}), ["runs"]),
    ("runs-of-numbers", set_header("runs", [1, 2]), ["runs[0]"]),
    ("code-version-path", set_header("code_version", "../../x"), ["code_version"]),
    ("wall-limit-negative", set_header("wall_limit", -5), ["wall_limit"]),
    ("wall-limit-nan", set_header("wall_limit", float("nan")), ["wall_limit"]),
    ("format-unknown", set_header("format", 99), ["campaign.json", "format"]),
    ("manifest-deeply-nested", deeply_nested_manifest, ["campaign.json"]),
    ("manifest-not-utf8", not_utf8_manifest, ["campaign.json", "UTF-8"]),
    ("manifest-empty", lambda out, victim: write_manifest(out, ""), ["campaign.json"]),
    ("manifest-a-folder", manifest_is_a_folder, ["campaign.json", "folder"]),
    ("manifest-a-pipe", lambda out, victim: (os.unlink(out / "campaign.json"),
                                             os.mkfifo(out / "campaign.json")),
     ["campaign.json", "pipe"]),
    ("manifest-to-dev-zero", top_link("campaign.json", "/dev/zero"), ["campaign.json"]),
    ("manifest-links-to-victim", top_link("campaign.json", "settings.json"),
     ["campaign.json", "outside"]),
    ("manifest-huge", huge("campaign.json"), ["campaign.json", "bytes"]),
    ("metrics-a-pipe", replace_with_fifo("metrics.json"), ["metrics.json", "pipe"]),
    ("metrics-to-dev-zero", replace_with_link("metrics.json", "/dev/zero"),
     ["metrics.json"]),
    ("metrics-to-dev-urandom", replace_with_link("metrics.json", "/dev/urandom"),
     ["metrics.json"]),
    ("metrics-links-to-victim", replace_with_link("metrics.json", "settings.json"),
     ["metrics.json", "outside"]),
    ("metrics-huge", huge("metrics.json"), ["metrics.json", "bytes"]),
    ("result-json-a-pipe", replace_with_fifo("result.json"), ["result.json", "pipe"]),
    ("result-npz-a-pipe", replace_with_fifo("result.npz"), ["result.npz", "pipe"]),
    ("result-npz-to-dev-zero", replace_with_link("result.npz", "/dev/zero"),
     ["result.npz"]),
    ("result-npz-huge", huge("result.npz", 5 << 30), ["result.npz", "bytes"]),
    ("run-folder-links-out", run_folder_links_out, ["outside"]),
    ("scenario-folder-links-out", scenario_folder_links_out, ["outside"]),
    ("runs-links-out", runs_links_out, ["runs", "outside"]),
    ("quarantine-links-out", quarantine_links_out_and_a_run_is_damaged,
     ["quarantine", "outside"]),
    ("report-html-links-to-victim", top_link("report.html", ".bashrc"),
     ["report.html", "outside"]),
    ("summary-csv-links-to-victim", top_link("summary.csv", ".bashrc"),
     ["summary.csv", "outside"]),
    ("lock-links-to-victim", top_link(".lock", ".bashrc"), [".lock", "outside"]),
    ("figures-links-to-victim", top_link("figures", "thesis"), ["figures", "outside"]),
    ("scenario-figures-link-to-victim", top_link("figures/tiny", "thesis"),
     ["figures/tiny", "outside"]),
    ("rates-png-links-to-victim", top_link("rates_tiny.png", ".bashrc"),
     ["rates_tiny.png", "outside"]),
    ("report-html-a-folder", output_is("report.html", "folder"), ["report.html", "folder"]),
    ("summary-csv-a-folder", output_is("summary.csv", "folder"), ["summary.csv", "folder"]),
    ("comparison-md-a-pipe", output_is("comparison.md", "fifo"), ["comparison.md", "pipe"]),
    ("figures-a-file", output_is("figures", "file"), ["figures", "file"]),
]


@pytest.mark.parametrize(("tamper", "needles"), [c[1:] for c in REFUSED],
                         ids=[c[0] for c in REFUSED])
def test_a_tampered_folder_is_refused_and_nothing_moves(folders, tamper, needles):
    out, victim = folders
    tamper(out, victim)
    before_out, before_victim = snapshot(out), snapshot(victim)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 2, result.output
    assert_one_line(result.output, ["error:", *needles], "drmpc report")
    assert snapshot(victim) == before_victim
    assert snapshot(out) == before_out     # nothing moved, created or rewritten


RESUME_REFUSED = ["runs-links-out", "metrics-a-pipe", "metrics-to-dev-zero",
                  "run-folder-links-out", "quarantine-links-out",
                  "report-html-links-to-victim", "lock-links-to-victim",
                  "metrics-links-to-victim"]


@pytest.mark.parametrize("case", RESUME_REFUSED)
def test_resuming_a_tampered_folder_is_refused(folders, case, tmp_path):
    out, victim = folders
    tamper, needles = {c[0]: c[1:] for c in REFUSED}[case]
    tamper(out, victim)
    (tmp_path / "tiny.toml").write_text(TINY)
    before_victim = snapshot(victim)
    result = runner.invoke(app, ["compare", str(tmp_path / "tiny.toml"), "--controllers",
                                 "nominal,drmpc", "--seeds", "2", "--scheduler",
                                 "synchronous", "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "error:" in result.output
    assert snapshot(victim) == before_victim


def set_metric(field, value, controller="nominal", raw=None):
    def tamper(out, victim):
        path = a_run(out, controller) / "metrics.json"
        if raw is not None:
            path.write_text(raw)
            return
        data = json.loads(path.read_text())
        data[field] = value
        path.write_text(json.dumps(data))
    return tamper


DAMAGED = [
    ("min-clearance-nan", set_metric("min_clearance", float("nan")), "min_clearance"),
    ("min-clearance-infinite", set_metric("min_clearance", float("-inf")), "min_clearance"),
    ("seed-fractional", set_metric("seed", 0.5), "seed"),
    ("collision-a-string", set_metric("collision", "no"), "collision"),
    ("reached-goal-a-number", set_metric("reached_goal", 1), "reached_goal"),
    ("rate-above-one", set_metric("max_violation_rate", 5.0), "max_violation_rate"),
    ("count-negative", set_metric("violation_count", -3), "violation_count"),
    ("count-fractional", set_metric("binding_count", 2.5), "binding_count"),
    ("more-violations-than-trials", set_metric("violation_count", 10**6), "violation_count"),
    ("per-constraint-lists-differ", set_metric("violation_trials_per_constraint", [1, 2, 3]),
     "violation_count_per_constraint"),
    ("status-counts-negative", set_metric("status_counts", {"optimal": -1}), "status_counts"),
    ("scenario-a-path", set_metric("scenario", "../../../x"), "scenario"),
    ("scenario-renamed", set_metric("scenario", "other"), "metrics.json"),
    ("controller-swapped", set_metric("controller", "drmpc"), "metrics.json"),
    ("time-to-goal-absurd", set_metric("time_to_goal", 1e300), "time_to_goal"),
    ("metrics-a-list", set_metric(None, None, raw="[1, 2]"), "metrics.json"),
    ("metrics-truncated", set_metric(None, None, raw='{"scenario": "ti'), "metrics.json"),
    ("nan-inside-a-list", set_metric("violation_rates", [float("nan")]), "violation_rates"),
]


@pytest.mark.parametrize(("tamper", "field"), [c[1:] for c in DAMAGED],
                         ids=[c[0] for c in DAMAGED])
def test_a_damaged_run_is_quarantined_by_name_and_left_out(folders, tamper, field, caplog):
    from scenarios.campaigns.campaign import load_run_metrics

    out, victim = folders
    tamper(out, victim)
    before_victim = snapshot(victim)
    with caplog.at_level("WARNING", logger="scenarios"):
        rows = load_run_metrics(out)
    assert len(rows) == 3        # the damaged run is not counted, the others are
    warning = " ".join(r.getMessage() for r in caplog.records)
    assert "quarantined" in warning and "metrics.json" in warning and field in warning, warning
    assert snapshot(victim) == before_victim
    assert (out / "quarantine").is_dir()


def test_the_report_of_a_nan_run_is_built_from_the_other_runs(folders):
    out, victim = folders
    set_metric("min_clearance", float("nan"))(out, victim)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert "field 'min_clearance'" in result.output
    import pandas as pd

    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 3    # the NaN run is not in the table while "still counted"


def test_no_manifest_and_a_metrics_name_that_is_a_path(folders):
    out, victim = folders
    drop_manifest_and("scenario", "../../../../thesis")(out, victim)
    before_victim = snapshot(victim)
    result = runner.invoke(app, ["report", str(out)])
    assert "Traceback" not in result.output
    assert snapshot(victim) == before_victim
    assert not list(out.glob("rates_*thesis*"))


def test_an_older_layout_is_named_not_called_missing(tmp_path, pristine):
    out = tmp_path / "old"
    for controller in ("nominal", "drmpc"):
        run = next(pristine.glob(f"runs/*/{controller}/seed_0000"))
        old = out / "runs" / "tiny" / controller / "seed_0000"
        shutil.copytree(run, old)
        data = json.loads((old / "metrics.json").read_text())
        for key in ("scenario_digest", "code_version"):
            data.pop(key)
        (old / "metrics.json").write_text(json.dumps(data))
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 2
    assert_one_line(result.output, ["older drmpc layout", "runs/tiny"], "drmpc report")
    assert "none of the runs" not in result.output


def test_an_older_layout_under_a_manifest_is_named(tmp_path, pristine):
    out = tmp_path / "old"
    shutil.copytree(pristine, out)
    for run in list(out.glob("runs/*/*/seed_*")):
        scenario = run.parent.parent.name.rsplit("-", 1)[0]
        dest = out / "runs-old" / scenario / run.parent.name / run.name
        shutil.copytree(run, dest)
    shutil.rmtree(out / "runs")
    (out / "runs-old").rename(out / "runs")
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 2
    assert_one_line(result.output, ["older drmpc layout", "none of the 4 runs"], "report")
