"""The bag of a run: every message readable by rosbags and by Foxglove's mcap reader.

``drmpc run --bag`` and ``drmpc export`` write the same bag; its topics and message counts
are those documented in :mod:`scenarios.bags.writer`.
"""

import json
import math

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from scenarios.bags import BAG_TOPICS, write_run_bag
from scenarios.cli import app
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import TimingSpec, load_scenario

runner = CliRunner()


def short_three_zones(seconds: float = 1.0):
    sc = load_scenario("three_zones")
    return sc.model_copy(update={"timing": TimingSpec(h=sc.timing.h,
                                                      mpc_period=sc.timing.mpc_period,
                                                      duration=seconds)})


@pytest.fixture(scope="module")
def run_and_bag(tmp_path_factory):
    result = run_scenario(short_three_zones(), "drmpc", 3)
    bag = write_run_bag(result, tmp_path_factory.mktemp("bag") / "bag")
    return result, bag


def expected_counts(result) -> dict:
    K, J = len(result.t) - 1, len(result.d)
    plans = int(np.isfinite(result.plan_x).all(axis=2).any(axis=1).sum())
    return {"/drmpc/state": K + 1, "/drmpc/wheel_speeds": K, "/odom": K + 1, "/tf": K + 1,
            "/cmd_vel": J, "/drmpc/alpha": J, "/drmpc/alpha_star": J,
            "/drmpc/eps_hat": int(np.isfinite(result.eps_hat).sum()), "/drmpc/plan": plans,
            "/drmpc/reference": 1, "/drmpc/map": 1}


def test_every_message_deserializes_with_rosbags(run_and_bag):
    from rosbags.highlevel import AnyReader

    result, bag = run_and_bag
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == BAG_TOPICS
        for conn, ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/drmpc/state":
                k = ns // 1_000_000
                np.testing.assert_array_equal(msg.data, result.x[k])
            elif conn.topic == "/odom":
                k = ns // 1_000_000
                q = msg.pose.pose.orientation
                assert msg.header.frame_id == "map" and msg.child_frame_id == "base_link"
                assert math.atan2(2 * q.w * q.z, 1 - 2 * q.z * q.z) == pytest.approx(
                    math.remainder(result.x[k, 2], 2 * math.pi), abs=1e-12)
            elif conn.topic == "/drmpc/map":
                spaces = {m.ns for m in msg.markers}
                assert {"obstacles", "road_edges", "zones", "goal"} <= spaces
                assert sum(m.ns == "obstacles" for m in msg.markers) == len(result.obstacles)
    assert counts == expected_counts(result)


def test_mcap_file_is_valid_for_foxglove_reader(run_and_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    result, bag = run_and_bag
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts: dict[str, int] = {}
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert {c.topic: s.name for c in summary.channels.values()
                for s in [summary.schemas[c.schema_id]]} == BAG_TOPICS
    assert counts == expected_counts(result)
    assert summary.statistics.message_count == sum(counts.values())


def test_run_bag_option_and_export_write_the_same_topics(tmp_path):
    from rosbags.highlevel import AnyReader

    from scenarios.schema.library import library_path

    sc = tmp_path / "short.toml"
    text = library_path("three_zones").read_text()
    assert "duration = 12.0" in text and 'name = "three_zones"' in text
    sc.write_text(text.replace("duration = 12.0", "duration = 0.5").replace(
        'name = "three_zones"', 'name = "short"'))
    out = tmp_path / "run"
    args = ["run", str(sc), "--seed", "1", "--out", str(out), "--no-figures", "--bag"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (out / "bag" / "metadata.yaml").is_file()
    again = runner.invoke(app, args)          # a second run replaces the bag
    assert again.exit_code == 0, again.output
    export = runner.invoke(app, ["export", str(out), "--out", str(tmp_path / "exported")])
    assert export.exit_code == 0, export.output
    tops = []
    for bag in (out / "bag", tmp_path / "exported"):
        with AnyReader([bag]) as reader:
            tops.append(sorted((c.topic, c.msgcount) for c in reader.connections))
        info = yaml.safe_load((bag / "metadata.yaml").read_text())
        custom = info["rosbag2_bagfile_information"]["custom_data"]
        assert json.loads(custom["drmpc.scenario"])["name"] == "short"
        assert custom["drmpc.seed"] == "1"
    assert tops[0] == tops[1]


def test_export_refuses_a_folder_that_is_no_run(tmp_path):
    (tmp_path / "norun").mkdir()
    (tmp_path / "norun" / "result.json").write_text("{}")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    result = runner.invoke(app, ["export", str(tmp_path / "norun")])
    assert result.exit_code == 2
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "norun" in lines[0] and "Traceback" not in result.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_a_bicycle_run_is_refused_in_one_line(run_and_bag, tmp_path):
    import dataclasses

    result, _ = run_and_bag
    info = json.loads(json.dumps(result.info))
    info["scenario"]["robot"]["kind"] = "bicycle"
    dataclasses.replace(result, info=info).save(tmp_path / "bike")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    export = runner.invoke(app, ["export", str(tmp_path / "bike")])
    assert export.exit_code == 2
    lines = [ln for ln in export.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "'bicycle'" in lines[0] and "differential drive" in lines[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    run = runner.invoke(app, ["run", "bicycle_sand", "--bag", "--out", str(tmp_path / "b")])
    assert run.exit_code == 2 and "--bag" in run.stderr and "'bicycle'" in run.stderr
    assert not (tmp_path / "b").exists()
