"""The simulator as a producer of recordings: an episode log and a ROS bag.

Simulated episodes written in the two formats a robot's recordings come in, so that
import, training on logs and replay can be tried (and are tested) without a robot.
The readers are :mod:`navfail.data.logs` and :mod:`navfail.data.bags`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from navfail.checks import ConfigError, check_choice, check_output_path
from navfail.data.logs import POSE, EpisodeLog, Mission, label_log


def log_from_episodes(ep, cfg, source: str = "navfail simulator") -> EpisodeLog:
    """A simulated dataset as an episode log: the simulator as one producer of the format.

    ``clearance`` is the true clearance (the label source), ``clearance_reading`` the
    noisy clearance channel where the config's sensing has one (``paper``), and
    ``severity`` the simulator's own labels. Under ``sensing: sensed`` the simulator
    labels near-misses from what the beams see; the log's rule reads ``clearance``, so
    its labels are the ``paper`` ones (documented in ``docs/logs.md``).
    """
    from navfail.data.simulated import label_episodes

    cols = {"t": ep.step.astype(np.float64) * cfg.world.dt}
    for c in POSE:
        cols[c] = getattr(ep, c).astype(np.float64)
    cols["v_cmd"] = ep.v_cmd.astype(np.float64)
    cols["omega_cmd"] = ep.omega_cmd.astype(np.float64)
    cols["clearance"] = ep.min_distance.astype(np.float64)
    if cfg.sensing == "paper":
        cols["clearance_reading"] = ep.clearance.astype(np.float64)
    cols["contact"] = ep.min_distance < cfg.labels.collision_m
    log = EpisodeLog(
        ids=[int(k) for k in range(ep.n_episodes)], offsets=ep.offsets.astype(np.int64),
        columns=cols, readings=ep.readings.astype(np.float64), dt=float(cfg.world.dt),
        beam_angles_deg=tuple(float(a) for a in cfg.sensors.angles_deg),
        max_range=float(cfg.sensors.max_range),
        missions=[Mission(tuple(cfg.world.start), tuple(cfg.world.goal))] * ep.n_episodes,
        v_max=float(cfg.robot.v_max), source=source)
    log.columns["severity"] = (label_episodes(ep, cfg) if cfg.sensing == "paper"
                               else label_log(log, cfg.labels)).astype(np.int8)
    return log


STORAGES = ("mcap", "sqlite3", "ros1")


def check_bag_target(path: str | Path, storage: str, field: str = "path") -> Path:
    """Where :func:`write_bag` may write: a known storage, a name that does not exist
    (a bag is never overwritten) and, for ROS 1, a ``.bag`` file name."""
    p = Path(path)
    check_choice(f"{field}_storage" if field != "path" else "storage", storage, STORAGES)
    if p.exists():
        raise ConfigError(f"{field}: {p} exists; a bag is never overwritten, choose a new "
                          "name")
    if storage == "ros1" and p.suffix != ".bag":
        raise ConfigError(f"{field}: a ROS 1 bag is a file ending in .bag, got {p}")
    check_output_path(field, p if storage == "ros1" else p / "metadata.yaml")
    return p


def write_bag(ep, cfg, path: str | Path, storage: str = "sqlite3", *, odom_hz: float = 20.0,
              jitter_s: float = 0.002, rays: int = 72, gap_s: float = 5.0, seed: int = 0,
              t0_s: float = 1.7e9) -> Path:
    """Simulated episodes as one bag (``storage``: ROS 2 ``sqlite3`` or ``mcap``, or a ROS 1
    ``ros1`` file ending in ``.bag``), episodes
    ``gap_s`` apart, written with ``rosbags``' own writer: a bag to try the import on
    without a robot, and the tests' fixture.

    Topics: ``/odom`` (Odometry at ``odom_hz``: the pose and twist linearly
    interpolated between simulator ticks, unwrapped yaw), ``/scan`` (LaserScan at the
    tick rate, ``rays`` rays over 360 degrees: each simulated beam on the ray at its
    angle, the other rays of its sector longer, out of range, NaN or +inf; a
    simulated reading at the maximum range is no echo, +inf), ``/cmd_vel``
    (Twist), ``/clearance`` (Float32, the true clearance), ``/bumper`` (Bool, in
    contact) and ``/plan`` (Path, start to goal). Header stamps carry a uniform jitter
    of +-``jitter_s``.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    check_bag_target(path, storage)
    plugins = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}
    ros1 = storage == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    serialize = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    T = ts.types
    rng = np.random.default_rng(seed)
    dt = float(cfg.world.dt)
    max_range = float(cfg.sensors.max_range)
    beams = np.radians(np.asarray(cfg.sensors.angles_deg, dtype=np.float64))
    inc = 2.0 * math.pi / rays
    ray_angle = -math.pi + inc * np.arange(rays)
    beam_ray = [int(np.argmin(np.abs(np.angle(np.exp(1j * (ray_angle - b)))))) for b in beams]
    if len(set(beam_ray)) != len(beam_ray) or \
            np.abs(ray_angle[beam_ray] - beams).max() > 1e-9:
        raise ConfigError(f"rays: {rays} rays over 360 degrees do not hit every beam angle "
                          f"{list(cfg.sensors.angles_deg)} exactly")

    def stamp(t: float):
        ns = round(t * 1e9)
        return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def header(t: float, frame: str):
        extra = {"seq": 0} if ros1 else {}
        return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame, **extra)

    def point(x: float, y: float):
        return T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)

    def quat(yaw: float):
        return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                 w=math.cos(yaw / 2))

    def vec(x: float, z: float = 0.0):
        return T["geometry_msgs/msg/Vector3"](x=float(x), y=0.0, z=float(z))

    out = Path(path)
    cov = np.zeros(36, dtype=np.float64)
    with (Writer1(out) if ros1 else Writer(out, version=9,
                                          storage_plugin=plugins[storage])) as w:
        con = {name: w.add_connection(topic, typ, typestore=ts) for name, topic, typ in (
            ("odom", "/odom", "nav_msgs/msg/Odometry"),
            ("scan", "/scan", "sensor_msgs/msg/LaserScan"),
            ("cmd", "/cmd_vel", "geometry_msgs/msg/Twist"),
            ("clearance", "/clearance", "std_msgs/msg/Float32"),
            ("contact", "/bumper", "std_msgs/msg/Bool"),
            ("path", "/plan", "nav_msgs/msg/Path"))}

        def put(name: str, t_stamp: float, msg) -> None:
            typ = con[name].msgtype
            w.write(con[name], round((t_stamp + 0.001) * 1e9), serialize(msg, typ))

        base = t0_s
        for k in range(ep.n_episodes):
            rows = ep.episode_slice(k)
            n = rows.stop - rows.start
            tt = base + dt * np.arange(n)
            x, y = ep.x[rows].astype(np.float64), ep.y[rows].astype(np.float64)
            yaw = np.unwrap(ep.theta[rows].astype(np.float64))
            v, om = ep.v[rows].astype(np.float64), ep.omega[rows].astype(np.float64)
            sx, sy = cfg.world.start
            gx, gy = cfg.world.goal
            poses = [T["geometry_msgs/msg/PoseStamped"](
                header=header(tt[0], "odom"), pose=T["geometry_msgs/msg/Pose"](
                    position=point(px, py), orientation=quat(0.0)))
                for px, py in ((sx, sy), (gx, gy))]
            put("path", tt[0] - dt, T["nav_msgs/msg/Path"](header=header(tt[0] - dt, "odom"),
                                                           poses=poses))
            to = tt[0] + np.arange(round((n - 1) * dt * odom_hz) + 1) / odom_hz
            for t in to:
                ts_j = t + rng.uniform(-jitter_s, jitter_s)
                q = np.interp(t, tt, yaw)
                put("odom", ts_j, T["nav_msgs/msg/Odometry"](
                    header=header(ts_j, "odom"), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=T["geometry_msgs/msg/Pose"](
                            position=point(np.interp(t, tt, x), np.interp(t, tt, y)),
                            orientation=quat(q)), covariance=cov),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](
                            linear=vec(np.interp(t, tt, v)),
                            angular=vec(0.0, np.interp(t, tt, om))), covariance=cov)))
            r_sim = ep.readings[rows].astype(np.float64)
            for i in range(n):
                ts_j = tt[i] + rng.uniform(-jitter_s, jitter_s)
                ranges = np.full(rays, np.inf, dtype=np.float32)
                for b, j in enumerate(beam_ray):
                    val = r_sim[i, b]
                    # the sector's other rays: longer returns, dropouts and junk
                    for d in (-2, -1, 1, 2):
                        kind = rng.integers(4)
                        ranges[(j + d) % rays] = (
                            val + 0.3 + rng.random() if kind == 0 else
                            np.nan if kind == 1 else 0.01 if kind == 2 else max_range + 3.0)
                    ranges[j] = np.inf if val >= max_range - 1e-6 else val
                put("scan", ts_j, T["sensor_msgs/msg/LaserScan"](
                    header=header(ts_j, "laser"), angle_min=-math.pi,
                    angle_max=-math.pi + inc * (rays - 1), angle_increment=inc,
                    time_increment=0.0, scan_time=dt, range_min=0.05, range_max=max_range,
                    ranges=ranges, intensities=np.zeros(0, dtype=np.float32)))
                put("clearance", ts_j, T["std_msgs/msg/Float32"](
                    data=float(ep.min_distance[rows.start + i])))
                put("contact", ts_j, T["std_msgs/msg/Bool"](
                    data=bool(ep.min_distance[rows.start + i] < cfg.labels.collision_m)))
                put("cmd", ts_j, T["geometry_msgs/msg/Twist"](
                    linear=vec(ep.v_cmd[rows.start + i]),
                    angular=vec(0.0, ep.omega_cmd[rows.start + i])))
            base = tt[-1] + gap_s
    return out
