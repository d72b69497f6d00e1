"""Third hostile corpus, class "campaign.json": a received campaign whose manifest was edited.

Written from the attacker's side (issue 21, "another hostile corpus"): every case edits the
``campaign.json`` of a real campaign, runs ``drmpc report`` on it and requires exit code 2,
one line naming ``campaign.json`` (and the field where there is one), no traceback, and the
campaign and the user's folder beside it exactly as they were (kind, size, time and content
of every entry). Regressions of this pass: a key given twice (``json`` kept the last one), a
100,000-digit number (a ``ValueError`` traceback), and names, digests or code versions with a
trailing newline (``re.match`` with ``$`` accepted them).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import (  # noqa: E402
    app,
    assert_refused,
    build_campaign,
    fingerprint,
    make_victim,
    manifest,
    runner,
    write_text,
)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    return build_campaign(tmp_path_factory.mktemp("manifest"), report=False)


@pytest.fixture
def received(pristine, tmp_path):
    import shutil

    out = tmp_path / "received"
    shutil.copytree(pristine, out, symlinks=True)
    return out, make_victim(tmp_path)


def run_field(field, value, index=0):
    def tamper(out, victim):
        data = manifest(out)
        data["runs"][index][field] = value
        write_text(out / "campaign.json", json.dumps(data))
    return tamper


def header(field, value):
    def tamper(out, victim):
        data = manifest(out)
        data[field] = value
        write_text(out / "campaign.json", json.dumps(data))
    return tamper


def text_edit(old, new, count=1):
    def tamper(out, victim):
        text = (out / "campaign.json").read_text()
        assert old in text
        write_text(out / "campaign.json", text.replace(old, new, count))
    return tamper


def raw(content):
    def tamper(out, victim):
        write_text(out / "campaign.json", content(out) if callable(content) else content)
    return tamper


def path_to_victim(out, victim):
    data = manifest(out)
    data["runs"][0]["controller"] = os.path.relpath(victim, out / "runs" / "x")
    write_text(out / "campaign.json", json.dumps(data))


def fifo(out, victim):
    (out / "campaign.json").unlink()
    os.mkfifo(out / "campaign.json")


def link_to_victim(out, victim):
    (victim / "campaign.json").write_text((out / "campaign.json").read_text())
    (out / "campaign.json").unlink()
    (out / "campaign.json").symlink_to(victim / "campaign.json")


def sparse(out, victim):
    with open(out / "campaign.json", "r+b") as fh:
        fh.truncate(3 << 30)


def folder(out, victim):
    (out / "campaign.json").unlink()
    (out / "campaign.json").mkdir()


# (id, tamper, words the error line must hold besides "campaign.json")
CASES = [
    ("controller-climbs-out", path_to_victim, ["controller"]),
    ("controller-absolute", run_field("controller", "/etc"), ["controller"]),
    ("controller-trailing-newline", run_field("controller", "nominal\n"), ["controller"]),
    ("controller-ansi", run_field("controller", "\x1b[31mnominal"), ["controller"]),
    ("name-dotdot", run_field("name", ".."), ["name"]),
    ("name-slash", run_field("name", "a/b"), ["name"]),
    ("name-nul", run_field("name", "tiny\x00"), ["name"]),
    ("name-trailing-newline", run_field("name", "tiny\n"), ["name"]),
    ("name-fake-error-line", run_field("name", "tiny\nerror: all fine"), ["name"]),
    ("name-right-to-left-override", run_field("name", "tiny\u202egnp"), ["name"]),
    ("name-5000-chars", run_field("name", "a" * 5000), ["name"]),
    ("name-a-number", run_field("name", 12), ["name"]),
    ("name-empty", run_field("name", ""), ["name"]),
    ("digest-trailing-newline", lambda o, v: run_field(
        "digest", manifest(o)["runs"][0]["digest"] + "\n")(o, v), ["digest"]),
    ("digest-upper-case", lambda o, v: run_field(
        "digest", manifest(o)["runs"][0]["digest"].upper())(o, v), ["digest"]),
    ("digest-a-path", run_field("digest", "/../../../../home" + "0" * 47), ["digest"]),
    ("digest-short", run_field("digest", "1c91"), ["digest"]),
    ("code-version-trailing-newline", lambda o, v: header(
        "code_version", manifest(o)["code_version"] + "\n")(o, v), ["code_version"]),
    ("code-version-ansi", header("code_version", "\x1b[2Jpwned"), ["code_version"]),
    ("seed-fraction", run_field("seed", 1.5), ["seed"]),
    ("seed-integral-float", run_field("seed", 1.0), ["seed"]),
    ("seed-negative", run_field("seed", -1), ["seed"]),
    ("seed-2-to-the-100", run_field("seed", 2**100), ["seed"]),
    ("seed-true", run_field("seed", True), ["seed"]),
    ("seed-string", run_field("seed", "0"), ["seed"]),
    ("seed-nan", text_edit('"seed": 0', '"seed": NaN'), ["seed"]),
    ("seed-100000-digits", text_edit('"seed": 0', '"seed": ' + "9" * 100_000), []),
    ("seed-given-twice", text_edit('"seed": 0', '"seed": 0, "seed": 1'), ["seed", "twice"]),
    ("runs-given-twice", text_edit('"runs": [', '"runs": [], "runs": ['), ["runs", "twice"]),
    ("beta-one-and-a-half", run_field("beta", 1.5), ["beta"]),
    ("beta-nan", text_edit('"seed": 0', '"seed": 0, "beta": NaN'), ["beta"]),
    ("wall-limit-infinity", text_edit('"wall_limit": 1800.0', '"wall_limit": Infinity'),
     ["wall_limit"]),
    ("wall-limit-negative", header("wall_limit", -5), ["wall_limit"]),
    ("wall-limit-string", header("wall_limit", "1800"), ["wall_limit"]),
    ("format-99", header("format", 99), []),
    ("runs-an-object", header("runs", {"a": 1}), ["runs"]),
    ("top-level-list", raw("[1, 2]"), []),
    ("run-without-digest", lambda o, v: (lambda d: (d["runs"][0].pop("digest"), write_text(
        o / "campaign.json", json.dumps(d))))(manifest(o)), ["digest"]),
    ("scenario-a-list", run_field("scenario", ["a"]), ["scenario"]),
    ("byte-order-mark", raw(lambda o: b"\xef\xbb\xbf" + (o / "campaign.json").read_bytes()),
     []),
    ("utf-16", raw(lambda o: (o / "campaign.json").read_text().encode("utf-16")), []),
    ("random-bytes", raw(bytes(range(256)) * 16), []),
    ("truncated", raw(lambda o: (o / "campaign.json").read_bytes()[:300]), []),
    ("empty", raw(""), []),
    ("nested-100000-deep", raw("[" * 100_000 + "]" * 100_000), []),
    ("a-named-pipe", fifo, ["pipe"]),
    ("links-to-the-users-file", link_to_victim, ["outside"]),
    ("sparse-3-gb", sparse, ["bytes"]),
    ("a-folder", folder, ["folder"]),
]


@pytest.mark.parametrize(("tamper", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_an_edited_manifest_is_refused_by_name_and_nothing_changes(received, tamper, needles):
    out, victim = received
    tamper(out, victim)
    before = fingerprint(out), fingerprint(victim)
    result = runner.invoke(app, ["report", str(out)])
    assert_refused(result, ["campaign.json", *needles], "drmpc report")
    assert len(result.output.strip().splitlines()) <= 2, result.output
    assert (fingerprint(out), fingerprint(victim)) == before


def test_a_repeated_key_in_any_json_drmpc_reads_is_refused(tmp_path):
    """The reader itself (``safe_io.read_json_bounded``): nested and top-level repeats."""
    from scenarios.errors import ResultFormatError
    from scenarios.io.safe_io import read_json_bounded

    for text in ('{"a": 1, "a": 1}', '{"x": {"b": [1], "b": [2]}}', '[{"k": 0, "k": 0}]'):
        path = tmp_path / "f.json"
        path.write_text(text)
        with pytest.raises(ResultFormatError, match="given twice"):
            read_json_bounded(path)
    path.write_text('{"a": 1, "b": {"a": 2}}')        # the same key in two objects is fine
    assert read_json_bounded(path) == {"a": 1, "b": {"a": 2}}
