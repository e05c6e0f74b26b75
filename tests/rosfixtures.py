"""Tiny ROS bags written with rosbags, with known values, for the reader's tests."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: Epoch of the first message (s): a real date, so the reader's date and the µs survive.
T0 = 1_700_000_000.25
#: IMU rate (Hz) and sample count.
RATE, COUNT = 50.0, 200


def write_bag(
    path: Path,
    *,
    version: int = 1,
    frame_id: str = "base_link",
    imu_topic: str = "/imu/data",
    zero_stamps: bool = False,
    with_mag: bool = True,
    with_fix: bool = True,
    with_odom: bool = True,
    tf_static: tuple[float, float, float, float] | None = None,
    mcap: bool = False,
    with_twist: bool = False,
    acc: tuple[float, float, float] = (0.1, 0.2, 9.8),
    gyr: tuple[float, float, float] = (0.01, -0.02, 0.03),
    mag: tuple[float, float, float] = (20e-6, -5e-6, -40e-6),
) -> Path:
    """A bag of ``COUNT`` IMU samples at ``RATE`` Hz with constant ``acc`` (m/s²), ``gyr`` (rad/s)
    and ``mag`` (T) in REP-103 axes of ``frame_id``; a magnetometer at the IMU's rate; fixes at
    5 Hz moving north at 2 m/s; odometry at 10 Hz at 2 m/s; and, with ``tf_static``, a static
    transform base_link → ``frame_id`` with the quaternion (w, x, y, z)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if version == 1 else Stores.ROS2_HUMBLE)
    types = store.types
    time_type = types["builtin_interfaces/msg/Time"]
    vector = types["geometry_msgs/msg/Vector3"]
    quaternion = types["geometry_msgs/msg/Quaternion"]

    def header(t: float, frame: str):
        sec = math.floor(t)
        stamp = time_type(sec=sec, nanosec=round((t - sec) * 1e9))
        if zero_stamps:
            stamp = time_type(sec=0, nanosec=0)
        if version == 1:
            return types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    cov = np.zeros(9)
    messages = []
    for k in range(COUNT):
        t = T0 + k / RATE
        imu = types["sensor_msgs/msg/Imu"](
            header=header(t, frame_id),
            orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=cov,
            angular_velocity=vector(x=gyr[0], y=gyr[1], z=gyr[2]),
            angular_velocity_covariance=cov,
            linear_acceleration=vector(x=acc[0], y=acc[1], z=acc[2]),
            linear_acceleration_covariance=cov,
        )
        messages.append((imu_topic, imu, t))
        if with_mag:
            field = types["sensor_msgs/msg/MagneticField"](
                header=header(t, frame_id),
                magnetic_field=vector(x=mag[0], y=mag[1], z=mag[2]),
                magnetic_field_covariance=cov,
            )
            messages.append(("/imu/mag", field, t))
        if with_fix and k % 10 == 0:
            status = types["sensor_msgs/msg/NavSatStatus"](status=0, service=1)
            fix = types["sensor_msgs/msg/NavSatFix"](
                header=header(t, "gps"),
                status=status,
                latitude=42.0 + 2.0 * (t - T0) / 111_000.0,
                longitude=-71.0,
                altitude=10.0,
                position_covariance=np.diag([0.01, 0.01, 0.04]).ravel(),
                position_covariance_type=2,
            )
            messages.append(("/fix", fix, t))
        if with_odom and k % 5 == 0:
            point = types["geometry_msgs/msg/Point"](x=2.0 * (t - T0), y=0.0, z=0.0)
            pose = types["geometry_msgs/msg/Pose"](
                position=point, orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
            )
            twist = types["geometry_msgs/msg/Twist"](
                linear=vector(x=2.0, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0)
            )
            odom = types["nav_msgs/msg/Odometry"](
                header=header(t, "odom"),
                child_frame_id="base_link",
                pose=types["geometry_msgs/msg/PoseWithCovariance"](
                    pose=pose, covariance=np.zeros(36)
                ),
                twist=types["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist, covariance=np.zeros(36)
                ),
            )
            messages.append(("/odom", odom, t))
        if with_twist and k % 5 == 0:
            twist = types["geometry_msgs/msg/TwistStamped"](
                header=header(t, "base_link"),
                twist=types["geometry_msgs/msg/Twist"](
                    linear=vector(x=-1.5, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0)
                ),
            )
            messages.append(("/cmd_vel_stamped", twist, t))
    if tf_static is not None:
        w, x, y, z = tf_static
        transform = types["geometry_msgs/msg/TransformStamped"](
            header=header(T0, "base_link"),
            child_frame_id=frame_id,
            transform=types["geometry_msgs/msg/Transform"](
                translation=vector(x=0.0, y=0.0, z=0.0),
                rotation=quaternion(x=x, y=y, z=z, w=w),
            ),
        )
        messages.insert(
            0, ("/tf_static", types["tf2_msgs/msg/TFMessage"](transforms=[transform]), T0)
        )
    if version == 1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
        serialize = store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
        writer = Writer(path, version=8, storage_plugin=plugin)
        serialize = store.serialize_cdr
    with writer:
        connections = {}
        for topic, message, t in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(
                    topic, message.__msgtype__, typestore=store
                )
            writer.write(
                connections[topic], round(t * 1e9), serialize(message, message.__msgtype__)
            )
    return path
