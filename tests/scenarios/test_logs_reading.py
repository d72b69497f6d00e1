"""drmpc learn on logs written independently: CSV, Parquet, bags; conversions, resampling, gaps.

The logs come from ``independent_log.py`` (its own unicycle, no noise, the road parameter
switching from (0, 0) to (4, 0) at 1.5 s), so the weights are known: ``alpha* = (1, 0, 0)``
then ``(0.6, 0.4, 0)`` (e = 4 is 0.4 of the predictor e = 10). Without noise the sum-to-one
least squares recovers alpha* up to rounding once the window holds only the new road.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scenarios.logs import learn_from_log, load_robot_file
from scenarios.logs.bag import yaw
from scenarios.logs.trajectory import RecordedRun, resample
from scenarios.loop.build import build_learner

sys.path.insert(0, str(Path(__file__).resolve().parent))
import independent_log as il  # noqa: E402

ALPHA_AFTER = np.array([0.6, 0.4, 0.0])


@pytest.fixture(scope="module")
def rows():
    return il.simulate(3.0)


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "robot.toml"
    path.write_text(il.ROBOT_TOML)
    return path


@pytest.fixture(scope="module")
def csv_log(rows, tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "drive.csv"
    il.write_csv(path, rows)
    return path


def test_csv_log_gives_the_true_alpha_and_detects_the_switch(csv_log, robot):
    res = learn_from_log(csv_log, robot)
    assert res.alpha.shape == (3000, 3)
    assert np.max(np.abs(res.alpha[-1] - ALPHA_AFTER)) < 1e-6
    before = res.t < 1.5
    assert np.max(np.abs(res.alpha[before][-1] - [1.0, 0.0, 0.0])) < 1e-6
    assert res.change_t.size >= 1 and abs(res.change_t[0] - 1.5) < 0.2
    assert res.segments[0]["resampled"] is False and not res.gaps


def test_body_velocity_columns_are_converted_with_r_and_R(rows, robot, tmp_path, csv_log):
    path = tmp_path / "body.csv"
    il.write_csv(path, rows, body=True)
    body = learn_from_log(path, robot)
    wheels = learn_from_log(csv_log, robot)
    assert np.max(np.abs(body.alpha[-1] - ALPHA_AFTER)) < 1e-6
    assert np.max(np.abs(body.alpha[-1] - wheels.alpha[-1])) < 1e-9
    assert any("v_left = (v - R omega) / r" in n for n in body.notes)


def test_parquet_log_equals_the_csv_log(csv_log, robot, tmp_path):
    frame = pd.read_csv(csv_log)
    path = tmp_path / "drive.parquet"
    frame.to_parquet(path, index=False, row_group_size=700)
    a = learn_from_log(path, robot)
    b = learn_from_log(csv_log, robot)
    np.testing.assert_array_equal(a.alpha, b.alpha)


def test_a_log_at_half_the_step_is_resampled(robot, tmp_path):
    rows = il.simulate(3.0, h=5e-4)
    path = tmp_path / "fast.csv"
    il.write_csv(path, rows)
    res = learn_from_log(path, robot)
    assert res.segments[0]["resampled"] is True
    assert len(res.t) == 3000
    # Euler at 0.5 ms taken as Euler at 1 ms: a model error of order h, not of alpha
    assert np.max(np.abs(res.alpha[-1] - ALPHA_AFTER)) < 0.02


def test_resampling_rule_by_hand():
    t = np.array([0.0, 0.0015, 0.0035])
    X = np.array([[0.0, 0.0, 0.0], [3.0, 1.5, 0.3], [7.0, 3.5, 0.7]])
    D = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    seg = resample(RecordedRun("hand", t, X, D), 0, 2, 1e-3)
    np.testing.assert_allclose(seg.t, [0.0, 0.001, 0.002, 0.003])
    # linear in time between the samples
    np.testing.assert_allclose(seg.X[:, 0], [0.0, 2.0, 4.0, 6.0])
    np.testing.assert_allclose(seg.X[:, 2], [0.0, 0.2, 0.4, 0.6])
    # held: the speeds of the last sample at or before each grid time
    np.testing.assert_array_equal(seg.D, [[1.0, 2.0], [1.0, 2.0], [3.0, 4.0]])


def test_a_gap_empties_the_window(rows, robot, tmp_path):
    kept = rows[:1000] + rows[1200:]            # 0.2 s missing after t = 0.999 s
    path = tmp_path / "gap.csv"
    il.write_csv(path, kept)
    res = learn_from_log(path, robot)
    assert len(res.gaps) == 1 and res.gaps[0] == pytest.approx((0.999, 1.2))
    assert len(res.segments) == 2 and res.segment[-1] == 1
    # after the gap, the learner is a fresh one fed the data after the gap only
    fresh = build_learner(load_robot_file(robot))
    after = np.array(rows[1200:])
    for k in range(len(after) - 1):
        fresh.update(after[k, 1:4], after[k, 4:6], after[k + 1, 1:4])
    np.testing.assert_array_equal(res.alpha[-1], fresh.alpha)
    assert len(res.t) == 999 + len(after) - 1


def _write_bag(rows, path, storage: str) -> None:
    """An Odometry + Twist bag of the rows, written with rosbags directly."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    with Writer(path, version=9, storage_plugin=plugin) as w:
        odom = w.add_connection("/robot/odom", "nav_msgs/msg/Odometry", typestore=ts)
        cmd = w.add_connection("/robot/cmd", "geometry_msgs/msg/Twist", typestore=ts)
        vec = T["geometry_msgs/msg/Vector3"]
        t0 = 1_700_000_000 * 10**9                   # a real clock: seconds since 1970
        for k, (_, x, y, th, vl, vr) in enumerate(rows):
            ns = t0 + k * 1_000_000
            v = 0.5 * il.R_WHEEL * (vl + vr)
            om = 0.5 * il.R_WHEEL / il.R_AXLE * (vr - vl)
            w.write(cmd, ns, ts.serialize_cdr(T["geometry_msgs/msg/Twist"](
                linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=om)),
                "geometry_msgs/msg/Twist"))
            header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=ns // 10**9, nanosec=ns % 10**9), frame_id="odom")
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)))
            msg = T["nav_msgs/msg/Odometry"](
                header=header, child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose,
                                                               covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=vec(x=v, y=0.0, z=0.0),
                                                       angular=vec(x=0.0, y=0.0, z=om)),
                    covariance=np.zeros(36)))
            w.write(odom, ns, ts.serialize_cdr(msg, "nav_msgs/msg/Odometry"))


@pytest.mark.parametrize("bulk", [True, False], ids=["bulk", "message-by-message"])
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_odometry_and_twist_bag(rows, robot, tmp_path, storage, csv_log, bulk, monkeypatch):
    if not bulk:       # rosbags' decoding of every message, as for a topic of mixed layouts
        import scenarios.logs.cdr as cdr

        monkeypatch.setattr(cdr, "bulk_decode", lambda *args: None)
    bag = tmp_path / "bag"
    _write_bag(rows[:2001], bag, storage)
    res = learn_from_log(bag, robot, pose_topic="/robot/odom", cmd_topic="/robot/cmd")
    assert res.alpha.shape == (2000, 3)
    assert res.segments[0]["resampled"] is False
    table = learn_from_log(csv_log, robot)
    assert np.max(np.abs(res.alpha[-1] - table.alpha[1999])) < 1e-9
    if storage == "mcap":       # a bare .mcap file is a log too
        mcap = next(bag.glob("*.mcap"))
        bare = learn_from_log(mcap, robot, pose_topic="/robot/odom", cmd_topic="/robot/cmd")
        np.testing.assert_array_equal(bare.alpha, res.alpha)


def test_yaw_of_quaternions_by_hand():
    th = np.array([0.0, 0.5, -2.0, 3.0])
    got = yaw(np.zeros(4), np.zeros(4), np.sin(th / 2), np.cos(th / 2))
    np.testing.assert_allclose(got, th, atol=1e-15)
    # a quarter turn about z, written out: (0, 0, sqrt(1/2), sqrt(1/2))
    assert yaw(0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)) == pytest.approx(math.pi / 2)


def test_headings_past_pi_are_unwrapped(rows, robot, tmp_path):
    # the drive turned by 3.34 rad: the heading weaves across pi, and is logged wrapped
    c, s = math.cos(3.34), math.sin(3.34)
    wrapped = [(t, c * x - s * y, s * x + c * y, math.atan2(math.sin(th + 3.34),
                                                           math.cos(th + 3.34)), vl, vr)
               for t, x, y, th, vl, vr in rows]
    assert min(r[3] for r in wrapped) < -3.0 and max(r[3] for r in wrapped) > 3.0
    path = tmp_path / "wrapped.csv"
    il.write_csv(path, wrapped)
    res = learn_from_log(path, robot)
    assert np.max(np.abs(res.alpha[-1] - ALPHA_AFTER)) < 1e-6
    assert res.change_t.size >= 1 and abs(res.change_t[0] - 1.5) < 0.2


def test_the_command_writes_alpha_csv_and_the_rest(csv_log, robot, tmp_path):
    from typer.testing import CliRunner

    from scenarios.cli import app

    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["learn", str(csv_log), "--robot", str(robot), "--out",
                                      str(out)])
    assert result.exit_code == 0, result.output
    alpha = pd.read_csv(out / "alpha.csv")
    assert list(alpha.columns) == ["t", "alpha_1", "alpha_2", "alpha_3"]
    assert len(alpha) == 3000          # one row per learner step (3001 samples)
    np.testing.assert_allclose(alpha["t"], np.arange(1, 3001) * 1e-3, atol=1e-12)
    api = learn_from_log(csv_log, robot)
    np.testing.assert_array_equal(alpha[["alpha_1", "alpha_2", "alpha_3"]].to_numpy(),
                                  api.alpha)
    np.testing.assert_array_equal(pd.read_parquet(out / "alpha.parquet")["alpha_2"],
                                  api.alpha[:, 1])
    radius = pd.read_csv(out / "radius.csv")
    assert list(radius.columns) == ["t", "window", "radius", "eps", "gamma", "H"]
    assert len(radius) == 60           # once per 50 steps
    changes = pd.read_parquet(out / "changes.parquet")
    np.testing.assert_array_equal(changes["t"], api.change_t)
    page = (out / "report.html").read_text()
    assert page.count('src="data:image/png;base64,') == 3
    assert "http://" not in page and "https://" not in page
    assert "No gap" in (out / "report.md").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.partial")]


def test_a_failure_while_writing_leaves_the_output_folder_as_it_was(csv_log, robot, tmp_path,
                                                                    monkeypatch):
    from typer.testing import CliRunner

    import scenarios.logs.outputs as outputs
    from scenarios.cli import app

    out = tmp_path / "out"
    out.mkdir()
    (out / "alpha.csv").write_text("t,alpha_1\n0.5,1.0\n")

    def broken(res, directory, *, figures=True):
        (Path(directory) / "alpha.csv").write_text("half")
        raise OSError("disk full")

    monkeypatch.setattr(outputs, "write_learning_outputs", broken)
    result = CliRunner().invoke(app, ["learn", str(csv_log), "--robot", str(robot), "--out",
                                      str(out), "--no-figures"])
    assert result.exit_code == 2 and "disk full" in result.stderr
    assert (out / "alpha.csv").read_text() == "t,alpha_1\n0.5,1.0\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def _serialized(kind: str, count: int, frame=lambda k: "odom"):
    """``count`` messages of a type, serialized by rosbags, with known values."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    vec = T["geometry_msgs/msg/Vector3"]
    out = []
    for k in range(count):
        header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
            sec=1_700_000_000 + k, nanosec=1000 * k), frame_id=frame(k))
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=0.1 * k, y=1.0, z=2.0),
                                             angular=vec(x=3.0, y=4.0, z=-0.2 * k))
        if kind == "geometry_msgs/msg/TwistStamped":
            msg = T[kind](header=header, twist=twist)
        elif kind == "std_msgs/msg/Float32MultiArray":
            msg = T[kind](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                          data=np.array([0.5 * k, -1.25], dtype=np.float32))
        else:
            th = 0.01 * k
            msg = T[kind](
                header=header, child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.3 * k, y=-0.7 * k, z=9.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](
                            x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2))),
                    covariance=np.arange(36.0)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                                  covariance=np.ones(36)))
        out.append(bytes(ts.serialize_cdr(msg, kind)))
    return out, (lambda raw, kind=kind: ts.deserialize_cdr(raw, kind))


@pytest.mark.parametrize("kind", ["nav_msgs/msg/Odometry", "geometry_msgs/msg/TwistStamped",
                                  "std_msgs/msg/Float32MultiArray"])
def test_bulk_decoding_equals_rosbags_message_by_message(kind):
    from scenarios.logs.cdr import bulk_decode

    raws, deserialize = _serialized(kind, 40)
    stamps, fields = bulk_decode(kind, raws, deserialize)
    for k, raw in enumerate(raws):
        msg = deserialize(raw)
        if kind == "std_msgs/msg/Float32MultiArray":
            assert stamps is None
            assert [fields["data0"][k], fields["data1"][k]] == msg.data.tolist()
            continue
        assert stamps[k] == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        if kind == "nav_msgs/msg/Odometry":
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            assert (fields["x"][k], fields["y"][k], fields["qz"][k], fields["qw"][k]) == (
                p.x, p.y, q.z, q.w)
        else:
            assert (fields["v"][k], fields["omega"][k]) == (msg.twist.linear.x,
                                                            msg.twist.angular.z)


def test_bulk_decoding_declines_messages_of_several_layouts():
    from scenarios.logs.cdr import bulk_decode

    raws, deserialize = _serialized("nav_msgs/msg/Odometry", 10,
                                    frame=lambda k: "odom" if k < 5 else "odometry_frame")
    assert bulk_decode("nav_msgs/msg/Odometry", raws, deserialize) is None
