"""Results as ROS 2 bags in MCAP storage, for the tools robotics people use (Foxglove,
``ros2 bag play``): the replay's alerts and the closed loop's example episodes.

:class:`McapBag` writes a rosbag2 folder (``<name>/<name>.mcap`` and its
``metadata.yaml``) under a temporary name and renames it into place only when it is
complete, so a failed run leaves no partial bag; an operating-system error while writing
(a full disk) names the bag and leaves nothing under its name.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np


class McapBag:
    """A ROS 2 bag being written at ``folder`` (its ``.mcap`` file takes the folder's
    name). ``write(topic, seconds, msgtype, **fields)`` adds one message."""

    def __init__(self, folder: Path, topics: dict[str, str]) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.final = Path(folder)
        self.tmp = self.final.parent / f".{self.final.name}.tmp-{os.getpid()}"
        if self.tmp.exists():
            shutil.rmtree(self.tmp)
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.types = self.ts.types
        self.writer = Writer(self.tmp, version=9, storage_plugin=StoragePlugin.MCAP)
        with self._named():
            self.writer.open()
            self.con = {t: self.writer.add_connection(t, m, typestore=self.ts)
                        for t, m in topics.items()}

    @contextlib.contextmanager
    def _named(self) -> Iterator[None]:
        """An operating-system error of the writer as one naming the bag (nothing is left
        under its name)."""
        try:
            yield
        except Exception as e:
            cause = e if isinstance(e, OSError) else e.__cause__ or e.__context__
            if not isinstance(cause, OSError):
                raise
            shutil.rmtree(self.tmp, ignore_errors=True)
            reason = cause.strerror or str(cause) or type(cause).__name__
            raise OSError(cause.errno, f"cannot write it ({reason}); nothing was written "
                          "under that name", str(self.final)) from e

    def write(self, topic: str, seconds: float, msg: Any) -> None:
        con = self.con[topic]
        with self._named():
            self.writer.write(con, max(round(float(seconds) * 1e9), 0),
                              self.ts.serialize_cdr(msg, con.msgtype))

    def stamp(self, seconds: float) -> Any:
        ns = max(round(float(seconds) * 1e9), 0)
        return self.types["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                         nanosec=ns % 10**9)

    def header(self, seconds: float, frame: str) -> Any:
        return self.types["std_msgs/msg/Header"](stamp=self.stamp(seconds), frame_id=frame)

    def close(self, keep: bool = True) -> Path | None:
        """Finish the bag and move it into place (``keep``), or drop it."""
        if not keep:
            with contextlib.suppress(Exception):
                self.writer.close()
            shutil.rmtree(self.tmp, ignore_errors=True)
            return None
        with self._named():
            self.writer.close()
            if self.final.exists():
                shutil.rmtree(self.final)
            name = self.final.name
            (self.tmp / f"{self.tmp.name}.mcap").rename(self.tmp / f"{name}.mcap")
            meta = self.tmp / "metadata.yaml"
            meta.write_text(meta.read_text().replace(f"{self.tmp.name}.mcap", f"{name}.mcap"))
            self.tmp.rename(self.final)
        return self.final


RISK_TOPICS = {"/navfail/risk": "std_msgs/msg/Float32", "/navfail/alert": "std_msgs/msg/Bool"}


def write_risk(bag: McapBag, seconds: float, probability: float, alert: bool) -> None:
    """``/navfail/risk`` (Float32) and ``/navfail/alert`` (Bool) at ``seconds``."""
    T = bag.types
    bag.write("/navfail/risk", seconds, T["std_msgs/msg/Float32"](data=float(probability)))
    bag.write("/navfail/alert", seconds, T["std_msgs/msg/Bool"](data=bool(alert)))


def write_state(bag: McapBag, seconds: float, row: np.ndarray, angles: np.ndarray,
                max_range: float) -> None:
    """``/odom`` (Odometry: pose and velocities) and ``/scan`` (LaserScan of the range
    beams, evenly spaced from the first angle to the last) of one monitor row."""
    T = bag.types
    x, y, th, v, om = (float(row[i]) for i in range(5))
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2),
                                                      w=math.cos(th / 2)))
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=om))
    cov = np.zeros(36, dtype=np.float64)
    bag.write("/odom", seconds, T["nav_msgs/msg/Odometry"](
        header=bag.header(seconds, "odom"), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov)))
    n = len(angles)
    inc = float(angles[-1] - angles[0]) / (n - 1) if n > 1 else 0.0
    bag.write("/scan", seconds, T["sensor_msgs/msg/LaserScan"](
        header=bag.header(seconds, "base_link"), angle_min=float(angles[0]),
        angle_max=float(angles[-1]), angle_increment=inc, time_increment=0.0,
        scan_time=0.0, range_min=0.0, range_max=float(max_range),
        ranges=np.asarray(row[5:5 + n], dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32)))


OBSTACLE_TOPICS = {"/navfail/obstacles": "visualization_msgs/msg/MarkerArray"}
#: Marker colours (r, g, b, a) by obstacle kind: solid, glass, moving disc.
_KIND_COLOURS = {0: (0.5, 0.5, 0.5, 1.0), 1: (0.3, 0.8, 1.0, 0.35), 2: (1.0, 0.55, 0.0, 1.0)}


def write_obstacles(bag: McapBag, seconds: float, rows: np.ndarray) -> None:
    """The obstacles ``rows`` (centre x, y, radius, kind: 0 solid, 1 glass, >= 2 a moving
    disc) as cylinders on ``/navfail/obstacles``: grey, glass translucent blue, moving
    discs orange (``navfail.sim.slots``' obstacle columns)."""
    T = bag.types
    header = bag.header(seconds, "map")
    markers = []
    for i, (x, y, r, kind) in enumerate(np.asarray(rows, np.float64)):
        c = _KIND_COLOURS[min(int(kind), 2)]
        markers.append(T["visualization_msgs/msg/Marker"](
            header=header, ns="obstacles", id=i, type=3, action=0,  # CYLINDER, ADD
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.25),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
            scale=T["geometry_msgs/msg/Vector3"](x=2 * float(r), y=2 * float(r), z=0.5),
            color=T["std_msgs/msg/ColorRGBA"](r=c[0], g=c[1], b=c[2], a=c[3]),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False, points=[], colors=[], texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](
                header=header, format="", data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                           data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False))
    bag.write("/navfail/obstacles", seconds, T["visualization_msgs/msg/MarkerArray"](
        markers=markers))
