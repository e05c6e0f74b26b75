"""Loaders for the real drives in ../shared/data that have no reader of fuzzynav's own yet.

The readers issue brings proper readers (comma2k19's numpy layout, ROS bags); until then the
tests and benchmarks build canonical :class:`fuzzynav.SensorLog` objects from the files here, the
way a user would, documented by each folder's PROVENANCE.md. Nothing here is copied from the data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.sensorlog import LogMetadata, SensorLog

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
COMMA = SHARED_DATA / "comma2k19_example1" / "segment" / "processed_log"
NUANCE = SHARED_DATA / "nuance_ruggles_circles" / "data_going_in_circles.csv"

#: The NUANCE GPS stamps lag the IMU stamps by this much (s; PROVENANCE.md, measured there).
NUANCE_GPS_LAG_S = 4.94


def _course(north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Chord course (rad) between consecutive fixes, at the later fix (the first copies it)."""
    course = np.arctan2(np.diff(east), np.diff(north))
    return np.concatenate([course[:1], course])


def comma2k19() -> SensorLog:
    """The comma2k19 RAV4 minute: 104 Hz IMU in [forward, right, down], u-blox reference and CAN
    speed. The magnetometer is left out (its axes are not the IMU's: PROVENANCE.md)."""
    t = np.load(COMMA / "IMU" / "accelerometer" / "t")
    t0 = float(t[0])
    acc = np.load(COMMA / "IMU" / "accelerometer" / "value")
    gyr = np.load(COMMA / "IMU" / "gyro" / "value")
    gnss_t = np.load(COMMA / "GNSS" / "live_gnss_ublox" / "t") - t0
    gnss = np.load(COMMA / "GNSS" / "live_gnss_ublox" / "value")
    reference = pd.DataFrame(
        {
            "t": gnss_t,
            "lat": gnss[:, 0],
            "lon": gnss[:, 1],
            "speed": gnss[:, 2],
            "course": np.radians(gnss[:, 5]),
        }
    )
    can = pd.DataFrame(
        {
            "t": np.load(COMMA / "CAN" / "speed" / "t") - t0,
            "speed": np.load(COMMA / "CAN" / "speed" / "value")[:, 0],
        }
    )
    log = SensorLog.from_arrays(
        t - t0,
        acc,
        gyr,
        reference=reference,
        metadata=LogMetadata(rate_hz=104.0, source=str(COMMA)),
    )
    return SensorLog.from_frames(
        log.imu, reference=log.reference, metadata=log.metadata, speed_reference=can
    )


def nuance() -> SensorLog:
    """The NUANCE car round Ruggles Circle: VN-100 at 40 Hz (z down, x taken as forward), the
    magnetometer in µT, GPS (UTM) shifted onto the IMU clock, speed and course from the fixes."""
    frame = pd.read_csv(NUANCE)
    imu = frame[frame["timestamp_sec_imu"].notna()]
    gps = frame[frame["timestamp_sec_gps"].notna()]
    stamp = imu["timestamp_sec_imu"].to_numpy() + 1e-9 * imu["timestamp_nanosec_imu"].to_numpy()
    t0 = float(stamp[0])
    axes = ("x", "y", "z")
    acc = imu[[f"linear_acceleration_{a}" for a in axes]].to_numpy()
    gyr = imu[[f"angular_velocity_{a}" for a in axes]].to_numpy()
    mag = imu[[f"magnetic_field_{a}" for a in axes]].to_numpy() * 1e6  # T -> µT
    fix_t = (
        gps["timestamp_sec_gps"].to_numpy()
        + 1e-9 * gps["timestamp_nanosec_gps"].to_numpy()
        - t0
        + NUANCE_GPS_LAG_S
    )
    north = gps["utm_northing"].to_numpy() - gps["utm_northing"].iloc[0]
    east = gps["utm_easting"].to_numpy() - gps["utm_easting"].iloc[0]
    step = np.hypot(np.diff(north), np.diff(east)) / np.diff(fix_t)
    reference = pd.DataFrame(
        {
            "t": fix_t,
            "north": north,
            "east": east,
            "speed": np.concatenate([[0.0], step]),
            "course": _course(north, east),
        }
    )
    return SensorLog.from_arrays(
        stamp - t0,
        acc,
        gyr,
        mag,
        reference=reference,
        metadata=LogMetadata(rate_hz=40.0, source=str(NUANCE)),
    )
