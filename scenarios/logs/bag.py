"""Read a ROS 2 bag (a bag folder, sqlite3 or MCAP, or a bare ``.mcap`` file) with rosbags.

Two topics make the run:

* the **pose** topic (``--pose-topic``): ``nav_msgs/msg/Odometry`` (``pose.pose.position``
  x, y and the yaw of ``pose.pose.orientation``), or a ``std_msgs/msg/Float64MultiArray``
  of three values ``(x, y, theta)`` (what ``drmpc export`` writes on ``/drmpc/state``: the
  plant's states exactly, the heading unwrapped);
* the **command** topic (``--cmd-topic``): ``geometry_msgs/msg/Twist`` or ``TwistStamped``
  (``linear.x`` m/s, ``angular.z`` rad/s, converted to wheel speeds with the robot's ``r``
  and ``R`` as the tables' ``v, omega``), or a ``std_msgs/msg/Float64MultiArray`` (or
  ``Float32MultiArray``) of two wheel speeds ``(v_left, v_right)`` in rad/s.

Defaults: the pose topic is ``/drmpc/state`` if the bag has it, else ``/odom``; the command
topic ``/drmpc/wheel_speeds`` if the bag has it, else ``/cmd_vel``.

Times: a message's ``header.stamp`` where its type has a header and the topic's stamps are
not all zero, else the time it was logged; in seconds from the first pose. Alignment: one
sample per pose message; its wheel speeds are those of the last command at or before it
(zero-order hold; of several commands with the same time, the last one logged). Poses before
the first command are dropped. Then the rules of :mod:`scenarios.logs.trajectory` apply.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from scenarios.errors import printable
from scenarios.logs import cdr
from scenarios.logs.errors import LogError
from scenarios.logs.trajectory import RecordedRun

__all__ = ["CMD_TOPICS", "POSE_TOPICS", "is_bag", "read_bag"]

POSE_TOPICS = ("/drmpc/state", "/odom")
"""Pose topics tried in turn when ``--pose-topic`` is not given."""
CMD_TOPICS = ("/drmpc/wheel_speeds", "/cmd_vel")
"""Command topics tried in turn when ``--cmd-topic`` is not given."""

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
ARRAYS = ("std_msgs/msg/Float64MultiArray", "std_msgs/msg/Float32MultiArray")
POSE_TYPES = (ODOMETRY, ARRAYS[0], ARRAYS[1])
CMD_TYPES = (TWIST, TWIST_STAMPED, *ARRAYS)


def is_bag(path: Path) -> bool:
    """Whether ``path`` is read as a bag: a folder, or a ``.mcap`` or ``.db3`` file."""
    return path.is_dir() or path.suffix.lower() in (".mcap", ".db3")


def yaw(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, qw: np.ndarray) -> np.ndarray:
    """Yaw (rotation about z) of unit quaternions, radians in (-pi, pi]."""
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def read_bag(path: Path, robot, pose_topic: str | None = None,
             cmd_topic: str | None = None) -> RecordedRun:
    """Read the pose and command topics of a ROS 2 bag (see the module's rules).

    Parameters
    ----------
    path : pathlib.Path
        A bag folder (``metadata.yaml`` and its storage files) or an ``.mcap`` file.
    robot : scenarios.schema.config.RobotSpec
        ``r`` and ``R`` convert Twist commands.
    pose_topic, cmd_topic : str, optional
        Topic names; default the first of :data:`POSE_TOPICS` and :data:`CMD_TOPICS` present.

    Returns
    -------
    RecordedRun
        Not yet checked (:func:`scenarios.logs.trajectory.check_run`).

    Raises
    ------
    LogError
        Naming the bag and the topic: not a bag, a topic missing or of another type, a
        message of the wrong length, no message.
    """
    where = printable(str(path))
    if path.is_file() and path.stat().st_size == 0:
        raise LogError(f"{where}: empty file (not a ROS 2 bag)")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as err:  # noqa: BLE001  (rosbags raises several kinds for a bad file)
        raise LogError(f"{where}: not a ROS 2 bag: {_short(err)}") from None
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        pose = _choose(where, topics, pose_topic, POSE_TOPICS, POSE_TYPES, "--pose-topic")
        cmd = _choose(where, topics, cmd_topic, CMD_TOPICS, CMD_TYPES, "--cmd-topic")
        tp, P = _read_topic(reader, where, pose, topics[pose], _pose_values)
        tc, C = _read_topic(reader, where, cmd, topics[cmd], _cmd_values)
    finally:
        reader.close()
    if (np.diff(tc) < 0).any():
        i = int(np.nonzero(np.diff(tc) < 0)[0][0])
        raise LogError(f"{where}: topic {cmd}: not sorted: message {i + 1} has an earlier "
                       f"time than message {i}")
    hold = np.searchsorted(tc, tp, side="right") - 1
    keep = hold >= 0
    notes = [f"Read the bag {where}: poses from {pose} ({topics[pose]}, {len(tp)} messages), "
             f"commands from {cmd} ({topics[cmd]}, {len(tc)} messages), each pose with the "
             "last command at or before it."]
    if not keep.any():
        raise LogError(f"{where}: topic {cmd}: its first message comes after the last pose "
                       f"of {pose}: no pose has a command")
    if not keep.all():
        notes.append(f"{int((~keep).sum())} poses before the first command were dropped.")
    tp, P, hold = tp[keep], P[keep], hold[keep]
    D = C[hold]
    if topics[cmd] in (TWIST, TWIST_STAMPED):
        r, R = float(robot.r), float(robot.R)
        D = np.column_stack(((D[:, 0] - R * D[:, 1]) / r, (D[:, 0] + R * D[:, 1]) / r))
        notes.append(f"The commands were Twist (v, omega), converted to wheel speeds with r = "
                     f"{robot.r:g} m, R = {robot.R:g} m.")
    t = (tp - tp[0]).astype(float) * 1e-9
    notes.append(f"Times in seconds from the first pose, {tp[0]} ns.")
    names = (f"{pose} time", f"{pose} x", f"{pose} y", f"{pose} yaw",
             f"{cmd} v_left", f"{cmd} v_right")
    if topics[cmd] in (TWIST, TWIST_STAMPED):
        names = (*names[:4], f"{cmd} linear.x", f"{cmd} angular.z")
    return RecordedRun(where, t, P, D, names, tuple(notes))


def _short(err: BaseException) -> str:
    text = str(err).strip().split("\n")[0] or type(err).__name__
    return printable(text)[:200]


def _choose(where: str, topics: dict[str, str], given: str | None, defaults: tuple[str, ...],
            types: tuple[str, ...], option: str) -> str:
    listing = ", ".join(f"{printable(t)} ({m})" for t, m in sorted(topics.items())[:10]) \
        or "none"
    if given is None:
        found = [t for t in defaults if t in topics]
        if not found:
            raise LogError(f"{where}: missing topic: none of {', '.join(defaults)} is in the "
                           f"bag (give {option}; the bag has: {listing})")
        given = found[0]
    elif given not in topics:
        raise LogError(f"{where}: missing topic {printable(given)} ({option}); the bag has: "
                       f"{listing}")
    if topics[given] not in types:
        raise LogError(f"{where}: topic {printable(given)}: of type {topics[given]}, not one "
                       f"of {', '.join(types)}")
    return given


CHUNK = 50_000
"""Messages decoded at once (bounded memory: an ``Odometry`` is 724 bytes)."""


def _read_topic(reader, where: str, topic: str, msgtype: str, values) -> tuple[np.ndarray,
                                                                               np.ndarray]:
    """Return the times (ns) and values of every message of ``topic``, decoded in chunks."""
    conns = [c for c in reader.connections if c.topic == topic]
    stamps, logged, rows = [], [], []
    raws: list[bytes] = []

    def flush() -> None:
        first = len(logged) - len(raws)
        s, r = _decode(reader, where, topic, msgtype, values, raws, first)
        stamps.append(s)
        rows.append(r)
        raws.clear()

    try:
        for _conn, t_log, raw in reader.messages(connections=conns):
            logged.append(int(t_log))
            raws.append(bytes(raw))
            if len(raws) >= CHUNK:
                flush()
    except LogError:
        raise
    except Exception as err:  # noqa: BLE001  (a truncated or corrupt message or chunk)
        raise LogError(f"{where}: topic {printable(topic)}: cannot read message "
                       f"{len(logged)}: {_short(err)}") from None
    if raws:
        flush()
    if not logged:
        raise LogError(f"{where}: topic {printable(topic)}: no message")
    stamp = np.concatenate(stamps)
    t = stamp if stamp.any() else np.array(logged, dtype=np.int64)
    return t, np.concatenate(rows)


def _decode(reader, where: str, topic: str, msgtype: str, values, raws: list[bytes],
            first: int) -> tuple[np.ndarray, np.ndarray]:
    """Stamps (ns, 0 without a header) and values of a chunk of messages."""
    def deserialize(raw):
        return reader.deserialize(raw, msgtype)

    try:
        bulk = cdr.bulk_decode(msgtype, raws, deserialize)
    except Exception:  # noqa: BLE001  (a corrupt message: decoded one by one below, named)
        bulk = None
    if bulk is not None:
        stamp, fields = bulk
        stamp = np.zeros(len(raws), dtype=np.int64) if stamp is None else stamp
        return stamp, _bulk_values(fields, where, topic, values, first)
    stamp_list, rows = [], []
    try:
        for i, raw in enumerate(raws):
            msg = deserialize(raw)
            header = getattr(msg, "header", None)
            stamp_list.append(0 if header is None else
                              int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec))
            rows.append(values(msg, where, topic, first + i))
    except LogError:
        raise
    except Exception as err:  # noqa: BLE001  (a truncated or corrupt message)
        raise LogError(f"{where}: topic {printable(topic)}: cannot read message "
                       f"{first + len(rows)}: {_short(err)}") from None
    return np.array(stamp_list, dtype=np.int64), np.array(rows, dtype=float).reshape(len(raws),
                                                                                   -1)


def _bulk_values(fields: dict[str, np.ndarray], where: str, topic: str, values,
                 first: int) -> np.ndarray:
    """Return the rows ``values`` would give, from bulk-decoded fields (the same checks)."""
    if "qw" in fields:
        q = [fields[k] for k in ("qx", "qy", "qz", "qw")]
        norm = np.sqrt(sum(c * c for c in q))
        bad = ~(np.abs(norm - 1.0) < 1e-3)
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            raise LogError(f"{where}: topic {printable(topic)}: message {first + i}: "
                           f"pose.pose.orientation is not a unit quaternion (norm "
                           f"{norm[i]:.6g})")
        return np.column_stack((fields["x"], fields["y"], yaw(*q)))
    if "omega" in fields:
        return np.column_stack((fields["v"], fields["omega"]))
    want = 3 if values is _pose_values else 2
    what = "x, y, theta" if want == 3 else "v_left, v_right"
    if len(fields) != want:
        raise LogError(f"{where}: topic {printable(topic)}: message {first}: data has "
                       f"{len(fields)} values, not {want} ({what})")
    return np.column_stack([fields[f"data{i}"] for i in range(want)])


def _pose_values(msg, where: str, topic: str, i: int) -> tuple[float, float, float]:
    if hasattr(msg, "pose"):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if not abs(norm - 1.0) < 1e-3:
            raise LogError(f"{where}: topic {printable(topic)}: message {i}: "
                           f"pose.pose.orientation is not a unit quaternion (norm {norm:.6g})")
        return p.x, p.y, float(yaw(q.x, q.y, q.z, q.w))
    data = msg.data
    if len(data) != 3:
        raise LogError(f"{where}: topic {printable(topic)}: message {i}: data has "
                       f"{len(data)} values, not 3 (x, y, theta)")
    return float(data[0]), float(data[1]), float(data[2])


def _cmd_values(msg, where: str, topic: str, i: int) -> tuple[float, float]:
    twist = getattr(msg, "twist", msg)
    if hasattr(twist, "linear"):
        return twist.linear.x, twist.angular.z
    data = msg.data
    if len(data) != 2:
        raise LogError(f"{where}: topic {printable(topic)}: message {i}: data has "
                       f"{len(data)} values, not 2 (v_left, v_right)")
    return float(data[0]), float(data[1])
