"""The bad-log corpus of ``drmpc learn``: logs, bags and robot files that must be refused.

Generated at test time (bags are binary; each case takes milliseconds), not committed:
``test_log_corpus.py`` writes every case into its own folder and runs ``drmpc learn`` on it
in process. Each :class:`Case` starts from a valid short drive (:func:`drive`) and breaks
one thing; ``expect`` holds fragments that the one error line must contain (``{log}`` and
``{robot}`` stand for the files' paths).

The classes:

* ``table``: CSV and Parquet logs: empty, too short, missing or misspelt columns, a value
  that is not a number, NaN and infinities, unsorted and repeated times, ragged rows,
  binary data, a wrong format behind the extension;
* ``units``: mistakes the data reveal: the heading in degrees, wheel speeds in deg/s or rpm,
  times in ms, us or ns;
* ``bag``: files that are not bags, missing topics, topics of another type, messages of the
  wrong length, a quaternion that is not a unit one, repeated times, NaN, a truncated file,
  commands that all come after the poses;
* ``robot``: robot files that are missing, not TOML, with unknown or invalid fields;
* ``options``: ``--max-gap`` and the topics' options misused, an ``--out`` in the way.

``python tests/corpus/make_log_corpus.py DIR`` writes the corpus into DIR to look at.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROBOT = """\
[robot]
r = 0.15
R = 0.4

[timing]
h = 0.001
mpc_period = 0.05

[learner]
T0 = 100
sigma = 5e-4
"""

COLUMNS = ("t", "x", "y", "theta", "v_left", "v_right")


def drive(n: int = 400, h: float = 1e-3) -> np.ndarray:
    """A valid drive: rows ``(t, x, y, theta, v_left, v_right)``, weaving, no noise."""
    r, R = 0.15, 0.4
    rows = np.zeros((n, 6))
    x = y = th = 0.0
    for k in range(n):
        t = k * h
        s = 4.0 * math.sin(2 * math.pi * t / 0.2)
        vl, vr = 8.0 + s, 8.0 - s
        rows[k] = (t, x, y, th, vl, vr)
        u1, u2 = 0.5 * r * (vl + vr), 0.5 * r / R * (vl - vr)
        x, y, th = x + h * math.cos(th) * u1, y + h * math.sin(th) * u1, th - h * u2
    return rows


def write_csv(path: Path, rows, columns=COLUMNS) -> Path:
    lines = [",".join(columns)] + [",".join(repr(float(v)) if isinstance(v, float | np.floating)
                                            else str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_parquet(path: Path, columns: dict) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table(columns), path)
    return path


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def write_bag(path: Path, rows, *, pose: str | None = "state", cmd: str | None = "wheels",
              pose_topic: str = "/drmpc/state", cmd_topic: str = "/drmpc/wheel_speeds",
              pose_len: int = 3, cmd_len: int = 2, quaternion_scale: float = 1.0,
              pose_times=None, cmd_offset_ns: int = 0) -> Path:
    """A bag of the rows with rosbags' writer: the pose and command topics as asked."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _typestore()
    T = ts.types
    times = [int(round(r[0] * 1e9)) for r in rows] if pose_times is None else pose_times

    def array(values):
        return T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
            data=np.asarray(values, dtype=np.float64))

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        kinds = {"state": "std_msgs/msg/Float64MultiArray", "odom": "nav_msgs/msg/Odometry",
                 "string": "std_msgs/msg/String", "wheels": "std_msgs/msg/Float64MultiArray"}
        pc = w.add_connection(pose_topic, kinds[pose], typestore=ts) if pose else None
        cc = w.add_connection(cmd_topic, kinds[cmd], typestore=ts) if cmd else None
        for k, row in enumerate(rows):
            ns = times[k]
            if cc is not None:
                values = [row[4], row[5], 0.0][:cmd_len]
                w.write(cc, ns + cmd_offset_ns, ts.serialize_cdr(array(values), kinds[cmd]))
            if pc is None:
                continue
            if pose == "state":
                msg = array([row[1], row[2], row[3], 0.0][:pose_len])
            elif pose == "string":
                msg = T["std_msgs/msg/String"](data="hello")
            else:
                s = quaternion_scale
                msg = T["nav_msgs/msg/Odometry"](
                    header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                        sec=ns // 10**9, nanosec=ns % 10**9), frame_id="odom"),
                    child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=T["geometry_msgs/msg/Pose"](
                            position=T["geometry_msgs/msg/Point"](x=row[1], y=row[2], z=0.0),
                            orientation=T["geometry_msgs/msg/Quaternion"](
                                x=0.0, y=0.0, z=s * math.sin(row[3] / 2),
                                w=s * math.cos(row[3] / 2))),
                        covariance=np.zeros(36)),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                        covariance=np.zeros(36)))
            w.write(pc, ns, ts.serialize_cdr(msg, kinds[pose]))
    return path


@dataclass(frozen=True)
class Case:
    """One bad input: ``build(folder)`` writes it and returns the LOG path."""

    id: str
    build: Callable[[Path], Path]
    expect: tuple[str, ...]
    args: tuple[str, ...] = ()
    robot: str = ROBOT
    robot_name: str = "robot.toml"
    extra: dict = field(default_factory=dict)


def _csv(name: str, change: Callable[[np.ndarray], object], columns=COLUMNS):
    def build(folder: Path) -> Path:
        rows = drive()
        out = change(rows)
        return write_csv(folder / name, rows if out is None else out, columns)
    return build


def _text(name: str, data: bytes | str):
    def build(folder: Path) -> Path:
        path = folder / name
        if isinstance(data, bytes):
            path.write_bytes(data)
        else:
            path.write_text(data)
        return path
    return build


def _set(i: int, c: int, value: float):
    def change(rows):
        rows[i, c] = value
    return change


def _scale(c, factor: float):
    def change(rows):
        rows[:, c] *= factor
    return change


def _swap(rows):
    rows[[5, 6]] = rows[[6, 5]]


def _repeat(rows):
    rows[7, 0] = rows[6, 0]


def _rows_as_str(rows):
    out = [list(map(repr, map(float, r))) for r in rows]
    out[12][1] = "abc"
    return out


def _empty_cell(rows):
    out = [list(map(repr, map(float, r))) for r in rows]
    out[20][2] = ""
    return out


def _ragged(rows):
    out = [list(map(repr, map(float, r))) for r in rows]
    out[30].append("1.0")
    return out


def _parquet(name: str, change: Callable[[dict], None]):
    def build(folder: Path) -> Path:
        rows = drive()
        cols = {c: rows[:, i] for i, c in enumerate(COLUMNS)}
        change(cols)
        return write_parquet(folder / name, cols)
    return build


def _bag(name: str = "bag", **kw):
    def build(folder: Path) -> Path:
        rows = kw.pop("rows", None)
        rows = drive() if rows is None else rows
        return write_bag(folder / name, rows, **kw)
    return build


def _bag_rows(change: Callable[[np.ndarray], None], **kw):
    def build(folder: Path) -> Path:
        rows = drive()
        change(rows)
        return write_bag(folder / "bag", rows, **kw)
    return build


def _truncated(folder: Path) -> Path:
    bag = write_bag(folder / "whole", drive())
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    path = folder / "truncated.mcap"
    path.write_bytes(data[: len(data) // 2])
    return path


def _repeated_bag_times(folder: Path) -> Path:
    rows = drive()
    times = [int(round(r[0] * 1e9)) for r in rows]
    times[9] = times[8]
    return write_bag(folder / "bag", rows, pose_times=times)


def _in_the_way(folder: Path) -> Path:
    (folder / "out").write_text("a file where the output folder should go\n")
    return write_csv(folder / "good.csv", drive())


def _good_csv(folder: Path) -> Path:
    return write_csv(folder / "good.csv", drive())


DEG = 180.0 / math.pi
CASES = [
    # ------------------------------------------------------------------ table
    Case("csv-empty-file", _text("empty.csv", b""), ("{log}", "empty file")),
    Case("csv-header-only", _text("header.csv", ",".join(COLUMNS) + "\n"),
         ("{log}", "0 samples")),
    Case("csv-one-row", _text("one.csv", ",".join(COLUMNS) + "\n0,0,0,0,1,1\n"),
         ("{log}", "1 sample", "at least two")),
    Case("csv-missing-x", _csv("nox.csv", lambda r: np.delete(r, 1, axis=1),
                               ("t", "y", "theta", "v_left", "v_right")),
         ("{log}", "missing column x")),
    Case("csv-missing-wheels", _csv("nowheels.csv", lambda r: r[:, :4], COLUMNS[:4]),
         ("{log}", "missing columns v_left, v_right (or v, omega)")),
    Case("csv-v-without-omega", _csv("v.csv", lambda r: r[:, :5], (*COLUMNS[:4], "v")),
         ("{log}", "v_left, v_right")),
    Case("csv-misspelt-theta", _csv("Theta.csv", lambda r: None,
                                    ("t", "x", "y", "Theta", "v_left", "v_right")),
         ("{log}", "missing column theta", "Theta")),
    Case("csv-not-a-number", _csv("abc.csv", _rows_as_str), ("{log}", "x: not a number",
                                                             "abc")),
    Case("csv-nan-x", _csv("nanx.csv", _set(10, 1, math.nan)), ("{log}", "x: nan at row 10")),
    Case("csv-nan-v-left", _csv("nanv.csv", _set(50, 4, math.nan)),
         ("{log}", "v_left: nan at row 50")),
    Case("csv-inf-theta", _csv("inf.csv", _set(3, 3, math.inf)), ("{log}", "theta: inf at row 3")),
    Case("csv-nan-t", _csv("nant.csv", _set(100, 0, math.nan)), ("{log}", "t: nan at row 100")),
    Case("csv-empty-cell", _csv("cell.csv", _empty_cell), ("{log}", "y: nan at row 20")),
    Case("csv-unsorted", _csv("unsorted.csv", _swap), ("{log}", "t: not sorted", "row 6")),
    Case("csv-duplicated-t", _csv("dup.csv", _repeat),
         ("{log}", "t: duplicated timestamp", "rows 6 and 7")),
    Case("csv-ragged", _csv("ragged.csv", _ragged), ("{log}", "not a CSV table of numbers")),
    Case("csv-binary", _text("binary.csv", bytes(range(256)) * 8), ("{log}",)),
    Case("csv-nan-everywhere", _csv("allnan.csv", _scale(slice(None), math.nan)),
         ("{log}", "nan at row 0", "more rows")),
    Case("log-unknown-extension", _text("drive.txt", "t,x\n"), ("{log}", "not a log")),
    Case("log-missing", lambda folder: folder / "nothere.csv", ("{log}", "no such file")),
    # ------------------------------------------------------------------ units
    Case("units-theta-degrees", _csv("deg.csv", _scale(3, DEG)),
         ("{log}", "theta: looks like degrees")),
    Case("units-wheels-deg-per-s", _csv("degs.csv", _scale(slice(4, 6), DEG)),
         ("{log}", "v_left, v_right", "deg/s")),
    Case("units-wheels-rpm", _csv("rpm.csv", _scale(slice(4, 6), 60 / (2 * math.pi))),
         ("{log}", "v_left, v_right", "rpm")),
    Case("units-t-milliseconds", _csv("ms.csv", _scale(0, 1e3)),
         ("{log}", "t looks like milliseconds")),
    Case("units-t-microseconds", _csv("us.csv", _scale(0, 1e6)),
         ("{log}", "t looks like microseconds")),
    Case("units-t-nanoseconds", _csv("ns.csv", _scale(0, 1e9)),
         ("{log}", "t looks like nanoseconds")),
    # ------------------------------------------------------------------ parquet
    Case("parquet-empty-file", _text("empty.parquet", b""), ("{log}", "empty file")),
    Case("parquet-not-parquet", _text("text.parquet", "t,x,y\n1,2,3\n"),
         ("{log}", "not a Parquet file")),
    Case("parquet-missing-theta", _parquet("notheta.parquet", lambda c: c.pop("theta")),
         ("{log}", "missing column theta")),
    Case("parquet-string-column",
         _parquet("str.parquet", lambda c: c.update(x=np.array(["a"] * len(c["x"])))),
         ("{log}", "x: holds string, not numbers")),
    Case("parquet-nan", _parquet("nan.parquet", lambda c: c["y"].__setitem__(7, math.nan)),
         ("{log}", "y: nan at row 7")),
    Case("parquet-degrees", _parquet("deg.parquet", lambda c: c.update(theta=c["theta"] * DEG)),
         ("{log}", "theta: looks like degrees")),
    # ------------------------------------------------------------------ bag
    Case("bag-empty-mcap", _text("empty.mcap", b""), ("{log}", "empty file")),
    Case("bag-text-mcap", _text("text.mcap", "this is not a bag\n" * 20),
         ("{log}", "not a ROS 2 bag")),
    Case("bag-empty-folder", lambda folder: (folder / "bagdir").mkdir() or folder / "bagdir",
         ("{log}", "not a ROS 2 bag")),
    Case("bag-truncated", _truncated, ("{log}",)),
    Case("bag-no-pose-topic", _bag(pose=None), ("{log}", "missing topic", "/drmpc/state",
                                                "/odom")),
    Case("bag-no-cmd-topic", _bag(cmd=None), ("{log}", "missing topic", "/drmpc/wheel_speeds",
                                              "/cmd_vel")),
    Case("bag-named-topic-missing", _bag(), ("{log}", "missing topic /nope", "--pose-topic"),
         args=("--pose-topic", "/nope")),
    Case("bag-pose-topic-wrong-type", _bag(pose="string", pose_topic="/odom"),
         ("{log}", "topic /odom", "std_msgs/msg/String")),
    Case("bag-state-of-two-values", _bag(pose_len=2),
         ("{log}", "/drmpc/state", "data has 2 values, not 3")),
    Case("bag-wheels-of-three-values", _bag(cmd_len=3),
         ("{log}", "/drmpc/wheel_speeds", "data has 3 values, not 2")),
    Case("bag-quaternion-not-unit", _bag(pose="odom", pose_topic="/odom", quaternion_scale=2.0),
         ("{log}", "/odom", "not a unit quaternion")),
    Case("bag-repeated-times", _repeated_bag_times, ("{log}", "duplicated timestamp")),
    Case("bag-nan-state", _bag_rows(_set(15, 2, math.nan)),
         ("{log}", "/drmpc/state y: nan at row 15")),
    Case("bag-commands-after-poses", _bag(cmd_offset_ns=10**9),
         ("{log}", "no pose has a command")),
    Case("bag-theta-degrees", _bag_rows(_scale(3, DEG)), ("{log}", "looks like degrees")),
    # ------------------------------------------------------------------ robot
    Case("robot-missing", _good_csv, ("--robot", "no such file"), robot_name=""),
    Case("robot-not-toml", _good_csv, ("{robot}", "not valid TOML"), robot="[robot\nr = 1\n"),
    Case("robot-unknown-table", _good_csv, ("{robot}", "field 'robt': unknown field"),
         robot="[robt]\nr = 0.15\n"),
    Case("robot-unknown-key", _good_csv, ("{robot}", "field 'robot.radius'", "unknown field"),
         robot="[robot]\nradius = 0.15\n[learner]\nsigma = 5e-4\n"),
    Case("robot-negative-r", _good_csv, ("{robot}", "field 'robot.r'"),
         robot="[robot]\nr = -0.15\n[learner]\nsigma = 5e-4\n"),
    Case("robot-no-sigma", _good_csv, ("{robot}", "field 'learner.sigma'", "missing"),
         robot="[robot]\nr = 0.15\n"),
    Case("robot-h-not-dividing", _good_csv, ("{robot}", "field 'timing.mpc_period'"),
         robot="[timing]\nh = 0.003\n[learner]\nsigma = 5e-4\n"),
    Case("robot-bicycle", _good_csv, ("{robot}", "field 'robot.kind'", "'bicycle'"),
         robot="[robot]\nkind = \"bicycle\"\n[learner]\nsigma = 5e-4\n"),
    Case("robot-bad-noise", _good_csv, ("{robot}", "field 'noise"),
         robot="[noise]\nkind = \"gaussian\"\nsigma = -1.0\n"),
    # ------------------------------------------------------------------ options
    Case("option-every-interval-a-gap", _good_csv, ("{log}", "no transition left"),
         args=("--max-gap", "0.0005")),
    Case("option-negative-max-gap", _good_csv, ("--max-gap",), args=("--max-gap", "-1")),
    Case("option-topic-for-a-table", _good_csv, ("{log}", "--pose-topic", "for bags"),
         args=("--pose-topic", "/odom")),
    Case("option-out-is-a-file", _in_the_way, ("--out", "is a file")),
]
"""Every case of the corpus."""


def write_case(case: Case, folder: Path) -> tuple[Path, Path]:
    """Write ``case`` into ``folder``; return its LOG and robot-file paths."""
    folder.mkdir(parents=True, exist_ok=True)
    log = case.build(folder)
    robot = folder / (case.robot_name or "no-robot.toml")
    if case.robot_name:
        robot.write_text(case.robot)
    return log, robot


if __name__ == "__main__":
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "log_corpus")
    for case in CASES:
        write_case(case, root / case.id)
    print(f"wrote {len(CASES)} cases into {root}")
