"""Write a closed-loop run as a ROS 2 bag (MCAP storage, rosbags' writer).

The bag replays in Foxglove or RViz (fixed frame ``map``; the robot is ``base_link``) and is
a log that ``drmpc learn`` reads back. Topics (:data:`BAG_TOPICS`; times are the run's, from
0, in nanoseconds ``k * round(h * 1e9)`` at plant step ``k``):

* ``/drmpc/state`` (``std_msgs/msg/Float64MultiArray``), every plant step: ``(x, y, theta)``,
  the plant's state exactly (float64, the heading not wrapped): what the run's learner saw;
* ``/drmpc/wheel_speeds`` (``std_msgs/msg/Float64MultiArray``), every plant step but the
  last: ``(v_left, v_right)`` in rad/s, applied from that step to the next;
* ``/odom`` (``nav_msgs/msg/Odometry``), every plant step: the pose (the yaw as a
  quaternion) and the body speeds of the wheel speeds (without the road's effect);
* ``/tf`` (``tf2_msgs/msg/TFMessage``), every plant step: ``map`` to ``base_link``;
* ``/cmd_vel`` (``geometry_msgs/msg/Twist``), every MPC instant: the body speeds of the
  wheel speeds held over the period;
* ``/drmpc/alpha`` and ``/drmpc/alpha_star`` (``std_msgs/msg/Float64MultiArray``), every MPC
  instant: the alpha the controller used, and the zone's true alpha*;
* ``/drmpc/eps_hat`` (``std_msgs/msg/Float64``), every MPC instant with an ambiguity set: its
  radius, metres;
* ``/drmpc/plan`` (``nav_msgs/msg/Path``), every MPC instant with a plan: the planned states;
* ``/drmpc/reference`` (``nav_msgs/msg/Path``), once at 0: the reference path (the
  scenario's, or the planner's first);
* ``/drmpc/map`` (``visualization_msgs/msg/MarkerArray``), once at 0: obstacles (cylinders),
  road edges (lines), zones (outlines and names) and the goal (a sphere).

The wheel speeds of every plant step are the run's per-instant input held over its period,
which is what every MPC controller applies (an open-loop plan's inner steps are not stored
in a result; its bag holds the first input of each period, held). The bag's custom data
(metadata version 9) hold the scenario (JSON), controller and seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from scenarios.reporting.html_report import planned_path_of
from scenarios.reporting.plots._style import scenario_of
from scenarios.schema.bag_kinds import check_bag_support

__all__ = ["BAG_TOPICS", "FRAME", "ROBOT_FRAME", "check_bag_support",
           "write_run_bag"]

FRAME = "map"
"""The fixed frame of every pose and marker."""
ROBOT_FRAME = "base_link"
"""The robot's frame (child of the odometry and the transform)."""

ARRAY = "std_msgs/msg/Float64MultiArray"
BAG_TOPICS = {
    "/drmpc/state": ARRAY,
    "/drmpc/wheel_speeds": ARRAY,
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/drmpc/alpha": ARRAY,
    "/drmpc/alpha_star": ARRAY,
    "/drmpc/eps_hat": "std_msgs/msg/Float64",
    "/drmpc/plan": "nav_msgs/msg/Path",
    "/drmpc/reference": "nav_msgs/msg/Path",
    "/drmpc/map": "visualization_msgs/msg/MarkerArray",
}
"""Topic -> message type of every topic written."""

EDGE_MARGIN = 2.0
"""A road edge is drawn over the run's extent widened by this much, metres."""


class _Messages:
    """Builders of the messages, on rosbags' ROS 2 Humble type store."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.store.types

    def serialize(self, msg) -> bytes:
        return self.store.serialize_cdr(msg, msg.__msgtype__)

    def header(self, ns: int, frame: str = FRAME):
        T = self.T
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                    nanosec=ns % 1_000_000_000),
            frame_id=frame)

    def array(self, values) -> object:
        T = self.T
        return T[ARRAY](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                        data=np.asarray(values, dtype=np.float64))

    def point(self, x: float, y: float, z: float = 0.0):
        return self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def quaternion(self, theta: float):
        return self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2),
                                                      w=math.cos(theta / 2))

    def pose(self, x: float, y: float, theta: float):
        return self.T["geometry_msgs/msg/Pose"](position=self.point(x, y),
                                                orientation=self.quaternion(theta))

    def vector(self, x: float = 0.0, y: float = 0.0, z: float = 0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def twist(self, v: float, omega: float):
        return self.T["geometry_msgs/msg/Twist"](linear=self.vector(v),
                                                 angular=self.vector(z=omega))

    def odometry(self, ns: int, x, v: float, omega: float):
        T = self.T
        return T["nav_msgs/msg/Odometry"](
            header=self.header(ns), child_frame_id=ROBOT_FRAME,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(*x), covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(v, omega), covariance=np.zeros(36)))

    def tf(self, ns: int, x):
        T = self.T
        transform = T["geometry_msgs/msg/Transform"](
            translation=self.vector(x[0], x[1]), rotation=self.quaternion(x[2]))
        return T["tf2_msgs/msg/TFMessage"](transforms=[T["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns), child_frame_id=ROBOT_FRAME, transform=transform)])

    def path(self, ns: int, poses: np.ndarray):
        T = self.T
        header = self.header(ns)
        return T["nav_msgs/msg/Path"](header=header, poses=[
            T["geometry_msgs/msg/PoseStamped"](header=header, pose=self.pose(*p))
            for p in poses])

    def marker(self, ns: str, ident: int, kind: int, *, pose=(0.0, 0.0, 0.0),
               scale=(1.0, 1.0, 1.0), color=(0.5, 0.5, 0.5, 1.0), points=(), text: str = ""):
        T = self.T
        M = T["visualization_msgs/msg/Marker"]
        return M(
            header=self.header(0), ns=ns, id=ident, type=kind, action=M.ADD,
            pose=self.pose(*pose), scale=self.vector(*scale),
            color=T["std_msgs/msg/ColorRGBA"](r=color[0], g=color[1], b=color[2],
                                              a=color[3]),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False, points=[self.point(*p) for p in points], colors=[],
            texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](
                header=self.header(0), format="", data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text=text, mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](
                filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False)


def _map_markers(msgs: _Messages, result, scenario) -> object:
    M = msgs.T["visualization_msgs/msg/Marker"]
    markers = []
    for i, (cx, cy, rad) in enumerate(result.obstacles):
        markers.append(msgs.marker("obstacles", i, M.CYLINDER, pose=(cx, cy, 0.0),
                                   scale=(2 * rad, 2 * rad, 0.3), color=(0.5, 0.5, 0.5, 0.9)))
    lo = float(np.min(result.x[:, 0])) - EDGE_MARGIN
    hi = float(np.max(result.x[:, 0])) + EDGE_MARGIN
    lo_y = float(np.min(result.x[:, 1])) - EDGE_MARGIN
    hi_y = float(np.max(result.x[:, 1])) + EDGE_MARGIN
    for i, (nx, ny, off) in enumerate(result.edges):
        if abs(ny) >= abs(nx):      # the line n . p = off across the run's x extent
            pts = [(x, (off - nx * x) / ny, 0.0) for x in (lo, hi)]
        else:
            pts = [((off - ny * y) / nx, y, 0.0) for y in (lo_y, hi_y)]
        markers.append(msgs.marker("road_edges", i, M.LINE_STRIP, scale=(0.05, 0.0, 0.0),
                                   color=(0.1, 0.1, 0.1, 1.0), points=pts))
    zones = [] if scenario is None else scenario.zones
    palette = [(0.65, 0.81, 0.89), (0.99, 0.75, 0.44), (0.70, 0.87, 0.54), (0.79, 0.70, 0.84)]
    for i, zone in enumerate(zones):
        vertices = np.asarray(zone.vertices(), dtype=float)
        ring = [(*v, 0.0) for v in vertices] + [(*vertices[0], 0.0)]
        color = (*palette[i % len(palette)], 1.0)
        markers.append(msgs.marker("zones", i, M.LINE_STRIP, scale=(0.04, 0.0, 0.0),
                                   color=color, points=ring))
        cx, cy = vertices.mean(axis=0)
        markers.append(msgs.marker("zone_names", i, M.TEXT_VIEW_FACING, pose=(cx, cy, 0.3),
                                   scale=(0.0, 0.0, 0.3), color=color,
                                   text=f"{zone.name} e=({zone.e[0]:g}, {zone.e[1]:g})"))
    gx, gy = (float(v) for v in result.goal)
    tol = float(result.goal_tolerance)
    markers.append(msgs.marker("goal", 0, M.SPHERE, pose=(gx, gy, 0.0),
                               scale=(2 * tol, 2 * tol, 2 * tol), color=(0.17, 0.63, 0.17, 0.6)))
    return msgs.T["visualization_msgs/msg/MarkerArray"](markers=markers)


def _reference(result, scenario) -> np.ndarray | None:
    """Return the reference path ``(P, 3)`` (heading along the path), or None."""
    path = planned_path_of(result)
    if path is None and scenario is not None and scenario.goal.path is not None:
        path = np.asarray(scenario.goal.path, dtype=float)
    if path is None or len(path) < 2:
        return None
    path = np.asarray(path, dtype=float)[:, :2]
    step = np.diff(path, axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    return np.column_stack((path, np.append(heading, heading[-1])))


def write_run_bag(result, path: str | Path) -> Path:
    """Write the run as a ROS 2 bag folder at ``path`` (MCAP storage; topics: module docs).

    Parameters
    ----------
    result : scenarios.ClosedLoopResult
    path : str or pathlib.Path
        The bag folder to create (it must not exist).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    msgs = _Messages()
    try:
        scenario = scenario_of(result)
    except Exception:  # noqa: BLE001  (an old result's scenario: the bag goes without zones)
        scenario = None
    if scenario is not None:
        check_bag_support(scenario.robot.kind, f"the run of {result.scenario}")
    r = float(scenario.robot.r) if scenario is not None else 0.15
    R = float(scenario.robot.R) if scenario is not None else 0.4
    m = int(result.steps_per_period)
    J = len(result.d)
    X = np.asarray(result.x, dtype=float)
    K = X.shape[0] - 1
    D = np.repeat(np.asarray(result.d, dtype=float), m, axis=0)[:K]
    v = 0.5 * r * (D[:, 0] + D[:, 1])
    omega = 0.5 * r / R * (D[:, 1] - D[:, 0])
    dt = int(round(float(result.h) * 1e9))
    ser = msgs.serialize
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = {topic: writer.add_connection(topic, kind, typestore=msgs.store)
                for topic, kind in BAG_TOPICS.items()}
        writer.set_custom_data("drmpc.scenario", json.dumps(result.info.get("scenario", {})))
        writer.set_custom_data("drmpc.controller", str(result.controller))
        writer.set_custom_data("drmpc.seed", str(int(result.seed)))
        writer.write(conn["/drmpc/map"], 0, ser(_map_markers(msgs, result, scenario)))
        reference = _reference(result, scenario)
        if reference is not None:
            writer.write(conn["/drmpc/reference"], 0, ser(msgs.path(0, reference)))
        for k in range(K + 1):
            ns = k * dt
            xk = X[k].tolist()
            writer.write(conn["/drmpc/state"], ns, ser(msgs.array(X[k])))
            vk, wk = (float(v[k]), float(omega[k])) if k < K else (0.0, 0.0)
            if k < K:
                writer.write(conn["/drmpc/wheel_speeds"], ns, ser(msgs.array(D[k])))
            writer.write(conn["/odom"], ns, ser(msgs.odometry(ns, xk, vk, wk)))
            writer.write(conn["/tf"], ns, ser(msgs.tf(ns, xk)))
            if k % m == 0 and k // m < J:
                _instant(writer, conn, msgs, result, k // m, ns, vk, wk)
    return path


def _instant(writer, conn, msgs: _Messages, result, j: int, ns: int, v: float,
             omega: float) -> None:
    ser = msgs.serialize
    writer.write(conn["/cmd_vel"], ns, ser(msgs.twist(v, omega)))
    writer.write(conn["/drmpc/alpha"], ns, ser(msgs.array(result.alpha[j])))
    writer.write(conn["/drmpc/alpha_star"], ns, ser(msgs.array(result.alpha_star[j])))
    eps_hat = float(result.eps_hat[j])
    if math.isfinite(eps_hat):
        writer.write(conn["/drmpc/eps_hat"], ns,
                     ser(msgs.T["std_msgs/msg/Float64"](data=eps_hat)))
    plan = np.asarray(result.plan_x[j], dtype=float)
    plan = plan[np.isfinite(plan).all(axis=1)]
    if len(plan):
        writer.write(conn["/drmpc/plan"], ns, ser(msgs.path(ns, plan)))
