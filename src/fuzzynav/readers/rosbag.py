"""ROS 1 ``.bag`` and ROS 2 (``.db3``/``.mcap`` with ``metadata.yaml``) bags, through ``rosbags``.

What the reader does, once, at the edge (docs/formats.md):

* topics are chosen by message type, the one with the most messages of each, unless named:
  ``sensor_msgs/Imu`` (required), ``sensor_msgs/MagneticField``, ``sensor_msgs/NavSatFix``,
  ``nav_msgs/Odometry`` and ``geometry_msgs/TwistStamped`` (the vehicle's own speed);
* times are the messages' header stamps, or the bag's receive times where the stamps are zero or
  do not increase; ``t`` counts from the first IMU sample;
* REP-103 axes (x forward, y left, z up; east-north-up) become fuzzynav's FRD: y and z change sign;
  the magnetometer goes from tesla to µT and is joined onto the IMU clock by linear interpolation
  (a sample with no magnetometer sample within two of its periods on both sides has no field);
* an IMU in its own frame (``frame_id`` not a base frame, gravity off the z axis) is rotated into
  the vehicle's by the bag's ``/tf_static`` when it has ``base_link`` → IMU; otherwise the
  mounting is estimated from the vehicle's own speed (odometry or twist) by
  :func:`fuzzynav.mounting.mounting_from_speed`, and the run says so;
* NavSatFix fixes with a fix become the reference (lat, lon, alt); their speed and course come
  from chords long enough for the fixes' own noise (:func:`course_from_fixes`); odometry or twist
  speed becomes ``speed_reference``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError, LogFormatError, first_line
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.validation import Origin

SUFFIXES = (".bag", ".db3", ".mcap")
IMU = "sensor_msgs/msg/Imu"
MAG = "sensor_msgs/msg/MagneticField"
FIX = "sensor_msgs/msg/NavSatFix"
ODOM = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/TwistStamped"
TF_STATIC = "/tf_static"
#: Frames that are the vehicle's own (REP-105).
BASE_FRAMES = ("base_link", "base_footprint")
#: REP-103 FLU → FRD.
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Topics:
    """Topics to read (None: chosen by type)."""

    imu: str | None = None
    mag: str | None = None
    fix: str | None = None
    odom: str | None = None
    twist: str | None = None


@dataclass
class _Stream:
    stamp: list[float] = field(default_factory=list)
    received: list[float] = field(default_factory=list)
    rows: list[tuple[float, ...]] = field(default_factory=list)
    frame: str = ""

    def times(self) -> tuple[NDArray[np.float64], bool]:
        """Header stamps, or receive times where those are zero or do not increase."""
        stamp, received = np.asarray(self.stamp), np.asarray(self.received)
        if stamp.size and (stamp > 0).all() and (np.diff(stamp) > 0).all():
            return stamp, True
        return received, False


def _require_rosbags(path: Path):
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise FuzzynavError(
            f"{path}: a ROS bag; reading it needs the optional rosbags package: "
            "pip install 'fuzzynav[ros]'"
        ) from None
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


def bag_location(path: Path) -> Path:
    """What ``rosbags`` opens: a ROS 1 file, or a ROS 2 bag's directory."""
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise LogFormatError(f"{path}: a directory with no metadata.yaml is not a ROS 2 bag")
        return path
    if path.suffix.lower() in (".db3", ".mcap"):
        if not (path.parent / "metadata.yaml").is_file():
            raise LogFormatError(
                f"{path}: a ROS 2 bag file without the metadata.yaml beside it; give the bag's "
                "directory as ROS 2 writes it (ros2 bag reindex can rebuild metadata.yaml)"
            )
        return path.parent
    return path


def _choose(connections, msgtype: str, wanted: str | None, path: Path, required: bool):
    matching = [c for c in connections if c.msgtype == msgtype]
    if wanted is not None:
        named = [c for c in connections if c.topic == wanted]
        if not named:
            topics = ", ".join(sorted({c.topic for c in connections}))
            raise LogFormatError(f"{path}: no topic {wanted!r} (topics: {topics})")
        if named[0].msgtype != msgtype:
            raise LogFormatError(f"{path}: topic {wanted!r} is {named[0].msgtype}, not {msgtype}")
        return named
    if not matching:
        if required:
            found = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in connections))
            raise LogFormatError(
                f"{path}: no {msgtype} topic in the bag (found: {found or 'none'})"
            )
        return []
    by_topic: dict[str, list] = {}
    for c in matching:
        by_topic.setdefault(c.topic, []).append(c)
    best = max(by_topic.values(), key=lambda cs: sum(c.msgcount for c in cs))
    return best


def _stamp(header) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def read_rosbag(
    path: str | os.PathLike[str],
    *,
    topics: Topics | None = None,
    mounting: str | None = None,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a ROS bag into a :class:`SensorLog` (module docstring).

    Parameters
    ----------
    path : path-like
        A ROS 1 ``.bag``, or a ROS 2 bag directory (or its ``.db3``/``.mcap`` file).
    topics : Topics, optional
        Topics to read instead of the automatic choice.
    mounting : str, optional
        The IMU's axes (after REP-103 → FRD) to the body's, as for ``--mounting``; replaces the
        bag's transform and the estimate from the vehicle's speed.
    checks : InputChecks, optional
        The input checks (:class:`fuzzynav.sensorlog.InputChecks`).
    """
    from fuzzynav.mounting import (
        MAX_LEVEL_ANGLE,
        apply_mounting,
        mount_from_speed,
        off_level,
        parse_mounting,
    )

    path = Path(path)
    topics = topics or Topics()
    any_reader, typestore = _require_rosbags(path)
    location = bag_location(path)
    streams = {k: _Stream() for k in ("imu", "mag", "fix", "odom", "twist")}
    statics: list = []
    try:
        with any_reader([location], default_typestore=typestore) as reader:
            chosen = {
                "imu": _choose(reader.connections, IMU, topics.imu, path, True),
                "mag": _choose(reader.connections, MAG, topics.mag, path, False),
                "fix": _choose(reader.connections, FIX, topics.fix, path, False),
                "odom": _choose(reader.connections, ODOM, topics.odom, path, False),
                "twist": _choose(reader.connections, TWIST, topics.twist, path, False),
            }
            kind = {c.id: k for k, cs in chosen.items() for c in cs}
            wanted = [c for cs in chosen.values() for c in cs]
            wanted += [c for c in reader.connections if c.topic == TF_STATIC]
            for connection, received, raw in reader.messages(connections=wanted):
                message = reader.deserialize(raw, connection.msgtype)
                if connection.topic == TF_STATIC and connection.id not in kind:
                    statics.extend(message.transforms)
                    continue
                _collect(streams[kind[connection.id]], message, kind[connection.id], received)
    except FuzzynavError:
        raise
    except Exception as exc:  # rosbags raises its own types for damaged or foreign files
        raise LogFormatError(f"{path}: not a readable ROS bag ({first_line(exc)})") from None
    imu = streams["imu"]
    if len(imu.rows) < 2:
        raise LogFormatError(f"{path}: the IMU topic {chosen['imu'][0].topic} has no samples")
    t_abs, stamped = imu.times()
    order = np.argsort(t_abs, kind="stable")
    t_abs = t_abs[order]
    values = np.asarray(imu.rows, dtype=float)[order]
    keep = np.concatenate([[True], np.diff(t_abs) > 0])
    t_abs, values = t_abs[keep], values[keep]
    t0 = float(t_abs[0])
    acc = values[:, 0:3] @ FLU_TO_FRD.T
    gyr = values[:, 3:6] @ FLU_TO_FRD.T
    frame = pd.DataFrame({"t": t_abs - t0})
    for k, axis in enumerate("xyz"):
        frame[f"acc_{axis}"] = acc[:, k]
    for k, axis in enumerate("xyz"):
        frame[f"gyr_{axis}"] = gyr[:, k]
    notes = [f"IMU {chosen['imu'][0].topic} ({'header stamps' if stamped else 'bag times'})"]
    if streams["mag"].rows and checks.magnetometer:
        mag_t, _ = streams["mag"].times()
        field = np.asarray(streams["mag"].rows, dtype=float) * 1e6 @ FLU_TO_FRD.T
        joined = _join(mag_t - t0, field, frame["t"].to_numpy())
        if np.isfinite(joined).all():
            for k, axis in enumerate("xyz"):
                frame[f"mag_{axis}"] = joined[:, k]
            notes.append(f"magnetometer {chosen['mag'][0].topic}")
        else:
            notes.append(
                f"magnetometer {chosen['mag'][0].topic} left out: it does not cover the IMU's "
                "samples"
            )
    reference, place = _reference(streams["fix"], t0)
    if reference is not None:
        notes.append(f"reference {chosen['fix'][0].topic}")
    elif streams["odom"].rows:
        reference = _odometry_reference(streams["odom"], t0)
        notes.append(
            f"reference {chosen['odom'][0].topic} in its own frame (no GNSS): headings are "
            "from the odometry's x axis, not from north"
        )
        if "mag_x" in frame:
            frame = frame.drop(columns=["mag_x", "mag_y", "mag_z"])
            notes.append("magnetometer left out: its north is not the odometry frame's")
    speed_reference = None
    for name in ("odom", "twist"):
        if streams[name].rows and speed_reference is None:
            speed_t, _ = streams[name].times()
            speed = np.asarray(streams[name].rows, dtype=float)[:, 0]
            speed_reference = pd.DataFrame({"t": speed_t - t0, "speed": np.abs(speed)})
            signed = (speed_t - t0, speed)
            notes.append(f"speed {chosen[name][0].topic}")
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={"acc": "m/s^2", "gyr": "rad/s", "mag": "T"},
        place=place,
        date=pd.Timestamp(t0, unit="s").date(),
        description="ROS bag: " + ", ".join(notes),
    )
    log = SensorLog.from_frames(
        frame,
        reference=reference,
        metadata=metadata,
        speed_reference=speed_reference,
        origin=Origin(f"{path} {chosen['imu'][0].topic}"),
        checks=checks,
    )
    if streams["odom"].rows:
        odom_t, _ = streams["odom"].times()
        pose = np.asarray(streams["odom"].rows, dtype=float)
        # REP-103's odom frame (x, y left) as north/east axes of its own (east = -y)
        track = pd.DataFrame({"t": odom_t - t0, "north": pose[:, 1], "east": -pose[:, 2]})
        log = replace(log, odometry=track[np.concatenate([[True], np.diff(odom_t) > 0])])
    if mounting is not None:
        return apply_mounting(log, parse_mounting(mounting))
    transform = _static_transform(statics, imu.frame)
    if transform is not None:
        return apply_mounting(log, FLU_TO_FRD @ transform @ FLU_TO_FRD).noted(
            f"mounting from /tf_static (base_link → {imu.frame})"
        )
    if off_level(log) <= MAX_LEVEL_ANGLE:
        return log
    if speed_reference is None:
        raise LogFormatError(
            f"{path}: the IMU's frame {imu.frame!r} is not the vehicle's (gravity is "
            f"{_gravity_axis(log)}), the bag has no /tf_static for it and no odometry to "
            "estimate it from; give --mounting (an axis mapping or three angles)"
        )
    return mount_from_speed(log, *signed, what=_speed_name(chosen))


def _speed_name(chosen: dict) -> str:
    """What the vehicle's own speed came from, for messages."""
    for name in ("odom", "twist"):
        if chosen[name]:
            return f"the speed of {chosen[name][0].topic}"
    return "the reference speed"


def _collect(stream: _Stream, message, kind: str, received: int) -> None:
    header = message.header
    stream.stamp.append(_stamp(header))
    stream.received.append(1e-9 * received)
    stream.frame = stream.frame or header.frame_id.lstrip("/")
    if kind == "imu":
        a, w = message.linear_acceleration, message.angular_velocity
        stream.rows.append((a.x, a.y, a.z, w.x, w.y, w.z))
    elif kind == "mag":
        m = message.magnetic_field
        stream.rows.append((m.x, m.y, m.z))
    elif kind == "fix":
        cov = message.position_covariance
        horizontal = math.sqrt(0.5 * (cov[0] + cov[4])) if message.position_covariance_type else 0
        stream.rows.append(
            (
                message.latitude,
                message.longitude,
                message.altitude,
                message.status.status,
                horizontal,
            )
        )
    elif kind == "odom":
        p, q = message.pose.pose.position, message.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        stream.rows.append((message.twist.twist.linear.x, p.x, p.y, yaw))
    else:
        stream.rows.append((message.twist.linear.x,))


def _join(t_from: NDArray, values: NDArray, t_to: NDArray) -> NDArray[np.float64]:
    """Linear interpolation onto ``t_to``; NaN where no sample lies within two periods."""
    period = float(np.median(np.diff(t_from))) if len(t_from) > 1 else math.inf
    out = np.column_stack([np.interp(t_to, t_from, values[:, k]) for k in range(values.shape[1])])
    index = np.searchsorted(t_from, t_to)
    before = np.abs(t_to - t_from[np.clip(index - 1, 0, len(t_from) - 1)])
    after = np.abs(t_from[np.clip(index, 0, len(t_from) - 1)] - t_to)
    out[(np.minimum(before, after) > 2 * period)] = np.nan
    return out


def _odometry_reference(stream: _Stream, t0: float) -> pd.DataFrame:
    """The odometry as a reference in its own frame: x as "north", y left so east = -y, its yaw
    (counter-clockwise from x) as a course clockwise from x."""
    t, _ = stream.times()
    rows = np.asarray(stream.rows, dtype=float)
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, rows = t[keep] - t0, rows[keep]
    course = np.remainder(-rows[:, 3] + np.pi, 2 * np.pi) - np.pi
    return pd.DataFrame(
        {
            "t": t,
            "north": rows[:, 1],
            "east": -rows[:, 2],
            "speed": np.abs(rows[:, 0]),
            "course": course,
        }
    )


def _reference(stream: _Stream, t0: float) -> tuple[pd.DataFrame | None, Place | None]:
    if not stream.rows:
        return None, None
    t_fix, _ = stream.times()
    rows = np.asarray(stream.rows, dtype=float)
    good = (rows[:, 3] >= 0) & np.isfinite(rows[:, :2]).all(axis=1)
    good &= np.concatenate([[True], np.diff(t_fix) > 0])
    if good.sum() < 2:
        return None, None
    t_fix, rows = t_fix[good] - t0, rows[good]
    from fuzzynav.evaluation import reference_positions

    fixes = pd.DataFrame({"lat": rows[:, 0], "lon": rows[:, 1]})
    north, east = reference_positions(fixes).T
    noise = float(np.median(rows[:, 4])) if (rows[:, 4] > 0).any() else 2.0
    speed, course = course_from_fixes(t_fix, north, east, noise)
    reference = pd.DataFrame(
        {
            "t": t_fix,
            "lat": rows[:, 0],
            "lon": rows[:, 1],
            "alt": rows[:, 2],
            "speed": speed,
            "course": course,
        }
    )
    alt = float(rows[0, 2]) if math.isfinite(rows[0, 2]) else 0.0
    return reference, Place(float(rows[0, 0]), float(rows[0, 1]), alt)


def course_from_fixes(
    t: NDArray[np.float64],
    north: NDArray[np.float64],
    east: NDArray[np.float64],
    noise: float,
    *,
    chord_sigmas: float = 10.0,
    max_window_s: float = 10.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Speed (m/s) and course (rad) at each fix from the shortest centred chord at least
    ``chord_sigmas`` times the fixes' horizontal 1σ ``noise`` (m) long (so the course is good to
    about √2/``chord_sigmas`` rad, 8° at 10) and at most ``max_window_s`` wide; a fix with no such
    chord (a stop, a crawl) holds the last course, and its speed is the longest chord's."""
    n = len(t)
    speed = np.zeros(n)
    course = np.full(n, np.nan)
    need = chord_sigmas * noise
    for i in range(n):
        lo = hi = i
        while True:
            grow_lo = lo > 0 and t[i] - t[lo - 1] <= 0.5 * max_window_s
            grow_hi = hi < n - 1 and t[hi + 1] - t[i] <= 0.5 * max_window_s
            if not (grow_lo or grow_hi):
                break
            lo, hi = lo - grow_lo, hi + grow_hi
            chord = math.hypot(north[hi] - north[lo], east[hi] - east[lo])
            if chord >= need:
                course[i] = math.atan2(east[hi] - east[lo], north[hi] - north[lo])
                break
        if hi > lo:
            chord = math.hypot(north[hi] - north[lo], east[hi] - east[lo])
            speed[i] = chord / (t[hi] - t[lo])
    course = pd.Series(course).ffill().bfill().fillna(0.0).to_numpy()
    return speed, course


def _static_transform(transforms: list, frame: str) -> NDArray[np.float64] | None:
    """Rotation (IMU frame → base frame, REP-103 axes) from ``/tf_static``, if it has one."""
    for tf in transforms:
        if tf.child_frame_id.lstrip("/") == frame and tf.header.frame_id.lstrip("/") in BASE_FRAMES:
            q = tf.transform.rotation
            return _rotation(q.w, q.x, q.y, q.z)
    return None


def _rotation(w: float, x: float, y: float, z: float) -> NDArray[np.float64]:
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _gravity_axis(log: SensorLog) -> str:
    mean = -log.acc.mean(axis=0)  # FRD: gravity is where −f points
    k = int(np.argmax(np.abs(mean)))
    return f"on {'+-'[int(mean[k] < 0)]}{'xyz'[k]} after REP-103 → FRD, not +z"
