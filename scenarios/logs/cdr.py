"""Bulk decoding of a topic's messages when they all have one byte layout (a speed-up only).

rosbags deserializes one message at a time in Python (about 13 us an ``Odometry``); a
10-minute log at 1 kHz has 1.2 million pose and command messages. When every message of a
topic has the same length (its strings, such as ``frame_id``, the same), the fields the
reader needs sit at the same byte offsets in every message, given by the CDR rules
(little-endian, alignment relative to the end of the 4-byte encapsulation header). They are
then read for all messages at once with numpy. The result is checked against rosbags' own
deserialization of :data:`CHECKS` messages spread over the topic; on any difference, or for
any other layout, the caller decodes message by message with rosbags.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHECKS", "bulk_decode"]

CHECKS = 16
"""Messages of a topic (first, last and evenly between) compared with rosbags' decoding."""

_LE = b"\x00\x01"
"""CDR little-endian encapsulation identifier."""


def _u32(raw: bytes, at: int) -> int:
    return int.from_bytes(raw[at: at + 4], "little")


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _after_header(raw: bytes) -> int:
    """Body offset just after a ``std_msgs/Header`` (stamp, frame_id) at the body's start."""
    return 12 + _u32(raw, 4 + 8)


def _layout(msgtype: str, raw: bytes) -> tuple[dict[str, tuple[int, str]], bool] | None:
    """Byte offsets (from the message start) and dtypes of the fields, and whether stamped."""
    B = 4
    if msgtype == "nav_msgs/msg/Odometry":
        o = _align(_after_header(raw), 4)           # child_frame_id
        o = _align(o + 4 + _u32(raw, B + o), 8)     # pose.pose.position
        names = ("x", "y", "z", "qx", "qy", "qz", "qw")
        return {n: (B + o + 8 * i, "<f8") for i, n in enumerate(names)
                if n != "z"}, True
    if msgtype == "geometry_msgs/msg/TwistStamped":
        o = _align(_after_header(raw), 8)
        return {"v": (B + o, "<f8"), "omega": (B + o + 40, "<f8")}, True
    if msgtype == "geometry_msgs/msg/Twist":
        return {"v": (B, "<f8"), "omega": (B + 40, "<f8")}, False
    if msgtype in ("std_msgs/msg/Float64MultiArray", "std_msgs/msg/Float32MultiArray"):
        if _u32(raw, B) != 0:                       # layout.dim not empty: not handled here
            return None
        count = _u32(raw, B + 8)
        wide = msgtype.endswith("Float64MultiArray")
        start = B + (16 if wide else 12)
        size = 8 if wide else 4
        return {f"data{i}": (start + size * i, "<f8" if wide else "<f4")
                for i in range(count)}, False
    return None


def bulk_decode(msgtype: str, raws: list[bytes], deserialize
                ) -> tuple[np.ndarray | None, dict[str, np.ndarray]] | None:
    """Decode every message of a topic at once, or return None (then decode one by one).

    Parameters
    ----------
    msgtype : str
        The topic's message type.
    raws : list of bytes
        The serialized messages (CDR).
    deserialize : callable
        ``deserialize(raw) -> message`` (rosbags'), used to check the result.

    Returns
    -------
    (numpy.ndarray or None, dict of str to numpy.ndarray) or None
        The ``header.stamp`` of each message in nanoseconds (None for a type without a
        header) and each field's values, shape ``(N,)``; for an array type the fields
        ``data0, data1, ...``. None if the layout differs between messages, is not one of
        those handled, or the check against rosbags fails.
    """
    if not raws:
        return None
    length = len(raws[0])
    if raws[0][:2] != _LE or any(len(r) != length for r in raws):
        return None
    try:
        found = _layout(msgtype, raws[0])
    except (IndexError, ValueError):
        return None
    if found is None:
        return None
    fields, stamped = found
    if any(at + np.dtype(kind).itemsize > length for at, kind in fields.values()):
        return None
    block = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), length)
    if not (block[:, :2] == np.frombuffer(_LE, dtype=np.uint8)).all():
        return None
    values = {name: np.ascontiguousarray(block[:, at: at + np.dtype(kind).itemsize]).view(
        kind)[:, 0].astype(float) for name, (at, kind) in fields.items()}
    stamps = None
    if stamped:
        sec = np.ascontiguousarray(block[:, 4:8]).view("<i4")[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(block[:, 8:12]).view("<u4")[:, 0].astype(np.int64)
        stamps = sec * 1_000_000_000 + nsec
    if not _agrees(msgtype, raws, values, stamps, deserialize):
        return None
    return stamps, values


def _expected(msgtype: str, msg) -> dict[str, float]:
    if msgtype == "nav_msgs/msg/Odometry":
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        return {"x": p.x, "y": p.y, "qx": q.x, "qy": q.y, "qz": q.z, "qw": q.w}
    twist = getattr(msg, "twist", msg)
    if hasattr(twist, "linear"):
        return {"v": twist.linear.x, "omega": twist.angular.z}
    return {f"data{i}": float(v) for i, v in enumerate(msg.data)}


def _agrees(msgtype, raws, values, stamps, deserialize) -> bool:
    n = len(raws)
    for i in sorted({int(i) for i in np.linspace(0, n - 1, min(CHECKS, n))}):
        msg = deserialize(raws[i])
        want = _expected(msgtype, msg)
        if set(want) != set(values):
            return False
        for name, value in want.items():
            got = values[name][i]
            if not (got == value or (np.isnan(got) and np.isnan(value))):
                return False
        if stamps is not None:
            header = msg.header
            if stamps[i] != int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec):
                return False
    return True
