"""``drmpc learn`` on a 10-minute log at 1 kHz (600,000 rows): CPU time and peak memory.

``python benchmarks/logs_learn_600k.py [--bag]`` writes a drive of 600 s at h = 1 ms (the
paper's unicycle on a road whose parameter changes every 100 s, with the plant's noise) as
CSV and Parquet into a temporary folder (and, with ``--bag``, as an MCAP bag of ``/odom`` and
``/cmd_vel``), then runs ``drmpc learn`` on each in a fresh process under ``/usr/bin/time -v``
and prints its user + system CPU time, wall time and peak resident memory (targets: 30 s CPU,
1 GiB).
"""

import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

SECONDS = 600.0
H = 1e-3
ROBOT = """\
[robot]
r = 0.15
R = 0.4
[timing]
h = 0.001
mpc_period = 0.05
[learner]
T0 = 300
sigma = 5e-4
"""


def drive(seed: int = 0) -> pd.DataFrame:
    """600,001 rows: a weaving drive, e switching every 100 s, noise h * w (sigma 0.5)."""
    rng = np.random.default_rng(seed)
    n = int(round(SECONDS / H))
    t = np.arange(n + 1) * H
    s = 3.0 * np.sin(2 * np.pi * t / 7.0)
    vl, vr = 8.0 + s, 8.0 - s
    roads = [(0.0, 0.0), (4.0, 0.0), (-6.0, 0.0), (0.0, 3.0), (2.0, -2.0), (0.0, 0.0)]
    e = np.array([roads[min(int(tk // 100.0), 5)] for tk in t[::1000]]).repeat(1000, axis=0)
    w = H * rng.normal(scale=0.5, size=(n, 3))
    X = np.zeros((n + 1, 3))
    x = y = th = 0.0
    r, R = 0.15, 0.4
    for k in range(n):
        u1 = 0.5 * r * (vl[k] + vr[k] + e[k, 0])
        u2 = 0.5 * r / R * (vl[k] - vr[k] + e[k, 1])
        x, y, th = (x + H * math.cos(th) * u1 + w[k, 0], y + H * math.sin(th) * u1 + w[k, 1],
                    th - H * u2 + w[k, 2])
        X[k + 1] = (x, y, th)
    return pd.DataFrame({"t": t, "x": X[:, 0], "y": X[:, 1], "theta": X[:, 2], "v_left": vl,
                         "v_right": vr})


def write_bag(frame: pd.DataFrame, path: Path) -> None:
    """The drive as /odom (Odometry) and /cmd_vel (Twist) at every step, rosbags' writer."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    vec, q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        cmd = w.add_connection("/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        for k, (x, y, th, vl, vr) in enumerate(frame[["x", "y", "theta", "v_left",
                                                     "v_right"]].itertuples(index=False)):
            ns = k * 1_000_000
            tw = T["geometry_msgs/msg/Twist"](linear=vec(x=0.075 * (vl + vr), y=0.0, z=0.0),
                                              angular=vec(x=0.0, y=0.0,
                                                          z=0.1875 * (vr - vl)))
            w.write(cmd, ns, ts.serialize_cdr(tw, tw.__msgtype__))
            msg = T["nav_msgs/msg/Odometry"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                    sec=ns // 10**9, nanosec=ns % 10**9), frame_id="odom"),
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                        orientation=q(x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2))),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw,
                                                                  covariance=np.zeros(36)))
            w.write(odom, ns, ts.serialize_cdr(msg, msg.__msgtype__))


def measure(log: Path, robot: Path, out: Path) -> None:
    drmpc = str(Path(sys.executable).with_name("drmpc"))
    t0 = time.perf_counter()
    proc = subprocess.run(["/usr/bin/time", "-v", drmpc, "learn", str(log), "--robot",
                           str(robot), "--out", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        print(proc.stderr)
        raise SystemExit(proc.returncode)
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", proc.stderr).group(1))
    system = float(re.search(r"System time \(seconds\): ([\d.]+)", proc.stderr).group(1))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    rows = len(pd.read_csv(out / "alpha.csv", usecols=["t"]))
    size = sum(f.stat().st_size for f in log.rglob("*")) if log.is_dir() else log.stat().st_size
    print(f"{log.name:14s} {size / 2**20:8.1f} MB  alpha rows {rows}  "
          f"CPU {user + system:6.2f} s (user {user:.2f}, sys {system:.2f})  wall {wall:6.2f} s"
          f"  peak RSS {rss / 2**20:.3f} GiB")
    print("   ", [ln for ln in proc.stderr.splitlines() if "final alpha" in ln][0])


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        frame = drive()
        robot = tmp / "robot.toml"
        robot.write_text(ROBOT)
        frame.to_csv(tmp / "drive.csv", index=False)
        frame.to_parquet(tmp / "drive.parquet", index=False)
        logs = [tmp / "drive.csv", tmp / "drive.parquet"]
        if "--bag" in sys.argv:
            write_bag(frame, tmp / "drive_bag")
            logs.append(tmp / "drive_bag")
        print(f"{len(frame)} rows, {SECONDS:g} s at h = {H:g} s")
        for log in logs:
            measure(log, robot, tmp / f"out_{log.stem}")


if __name__ == "__main__":
    main()
