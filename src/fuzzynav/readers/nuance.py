"""The NUANCE car's CSV export (Northeastern EECE 5554; ``../shared/data/nuance_ruggles_circles``).

One CSV from a ROS 2 bag of a VectorNav VN-100 (40 Hz) and a GNSS puck (1 Hz); each row is an IMU
sample (GPS columns empty) or a fix (IMU columns empty). What the reader does, once, at the edge:

* IMU rows: ``t`` from ``timestamp_sec_imu + 1e-9 timestamp_nanosec_imu``, from the first sample;
  specific force and rates as they are (the VN-100's axes, z down, x taken as forward); the
  magnetometer from tesla to µT;
* GPS rows: lat, lon, altitude; speed and course from the chord between the neighbouring fixes
  (the puck's errors are smooth over seconds, so short chords hold the course to a few degrees);
* the GPS stamps lag the IMU's (by about 4.9 s on the shared drive): the lag is estimated as the
  shift that best fits the chord courses to the integrated gyro heading, less a constant and a
  drift (:func:`gnss_lag_from_turns`), and removed; a drive with too little turning to show it is
  refused rather than joined on a wrong clock.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog

IMU_STAMP = ("timestamp_sec_imu", "timestamp_nanosec_imu")
GPS_STAMP = ("timestamp_sec_gps", "timestamp_nanosec_gps")
_ACC = [f"linear_acceleration_{a}" for a in "xyz"]
_GYR = [f"angular_velocity_{a}" for a in "xyz"]
_MAG = [f"magnetic_field_{a}" for a in "xyz"]
_FIX = ["latitude", "longitude", "altitude"]
#: Lags searched (s) and the least heading change (rad) that makes one observable.
MAX_LAG_S = 10.0
MIN_TURN = math.radians(90.0)
#: Largest 1σ (s) of a lag that is used.
MAX_LAG_SIGMA_S = 0.2


def looks_like_nuance(header: str) -> bool:
    """Whether a CSV header line is this export's."""
    return all(name in header for name in (*IMU_STAMP, *GPS_STAMP, "utm_easting"))


def read_nuance(
    path: str | os.PathLike[str],
    *,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read the NUANCE CSV into a :class:`SensorLog` (module docstring); ``checks`` are the input
    checks (:class:`fuzzynav.sensorlog.InputChecks`)."""
    from fuzzynav.evaluation import reference_positions
    from fuzzynav.tables import read_table
    from fuzzynav.validation import require_columns, require_numeric_finite

    path = Path(path)
    frame, origin = read_table(path)
    require_columns(frame, [*IMU_STAMP, *GPS_STAMP, *_ACC, *_GYR, *_FIX], origin, what="NUANCE")
    imu = frame[frame[IMU_STAMP[0]].notna()].reset_index(drop=True)
    gps = frame[frame[GPS_STAMP[0]].notna()].reset_index(drop=True)
    if len(imu) < 2 or len(gps) < 3:
        raise LogFormatError(f"{path}: {len(imu)} IMU rows and {len(gps)} GPS rows; too few")
    stamp = imu[IMU_STAMP[0]].to_numpy(float) + 1e-9 * imu[IMU_STAMP[1]].to_numpy(float)
    t0 = float(stamp[0])
    out = pd.DataFrame({"t": stamp - t0})
    names = ("acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z")
    columns = dict(zip(names, _ACC + _GYR, strict=True))
    has_mag = all(c in imu.columns for c in _MAG) and imu[_MAG].notna().all().all()
    for name, source in columns.items():
        out[name] = imu[source].to_numpy(float)
    if has_mag:
        for axis, source in zip("xyz", _MAG, strict=True):
            out[f"mag_{axis}"] = imu[source].to_numpy(float) * 1e6  # T -> µT
    require_numeric_finite(gps, [*GPS_STAMP, *_FIX[:2]], origin)
    fix_t = gps[GPS_STAMP[0]].to_numpy(float) + 1e-9 * gps[GPS_STAMP[1]].to_numpy(float) - t0
    keep = np.concatenate([[True], np.diff(fix_t) > 0])
    gps, fix_t = gps[keep].reset_index(drop=True), fix_t[keep]
    north, east = reference_positions(gps.rename(columns={"latitude": "lat", "longitude": "lon"})).T
    # one-fix chords, at their midpoints for the lag; centred two-fix chords at each fix
    chord_t = 0.5 * (fix_t[1:] + fix_t[:-1])
    chord_course = np.arctan2(np.diff(east), np.diff(north))
    chord_speed = np.hypot(np.diff(north), np.diff(east)) / np.diff(fix_t)
    lag = gnss_lag_from_turns(
        out["t"].to_numpy(), out["gyr_z"].to_numpy(), chord_t, chord_course, chord_speed
    )
    ends = np.r_[0, np.arange(len(fix_t) - 2), len(fix_t) - 2]
    later = np.r_[1, np.arange(2, len(fix_t)), len(fix_t) - 1]
    course = np.arctan2(east[later] - east[ends], north[later] - north[ends])
    speed = np.hypot(north[later] - north[ends], east[later] - east[ends]) / (
        fix_t[later] - fix_t[ends]
    )
    if lag is None:
        raise LogFormatError(
            f"{path}: the drive turns too little, or too steadily, to find the GPS clock's lag "
            f"behind the IMU's (at least {math.degrees(MIN_TURN):.0f}° of heading change and a "
            f"turn rate that varies enough for a 1σ of {MAX_LAG_SIGMA_S:g} s)"
        )
    reference = pd.DataFrame(
        {
            "t": fix_t + lag,
            "lat": gps["latitude"].to_numpy(float),
            "lon": gps["longitude"].to_numpy(float),
            "alt": gps["altitude"].to_numpy(float),
            "speed": speed,
            "course": course,
        }
    )
    first = reference.iloc[0]
    stamp0 = pd.Timestamp(t0, unit="s")
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={"acc": "m/s^2", "gyr": "rad/s", "mag": "T"},
        place=Place(float(first["lat"]), float(first["lon"]), float(first["alt"])),
        date=stamp0.date(),
        description=(
            f"NUANCE CSV: VN-100 {'with' if has_mag else 'without'} magnetometer, GPS moved "
            f"{lag:+.2f} s onto the IMU clock (the lag that fits its courses to the gyro heading)"
        ),
    )
    return SensorLog.from_frames(
        out,
        reference=reference,
        metadata=metadata,
        origin=origin,
        checks=checks,
    )


def gnss_lag_from_turns(
    t: NDArray[np.float64],
    yaw_rate: NDArray[np.float64],
    fix_t: NDArray[np.float64],
    course: NDArray[np.float64],
    speed: NDArray[np.float64],
    *,
    min_speed: float = 1.0,
) -> float | None:
    """The time (s) to add to the fixes so their courses best follow the gyro's heading.

    The heading is the integrated yaw rate (rad/s, z down); for each lag in ±:data:`MAX_LAG_S`
    (0.02 s steps) the fixes faster than ``min_speed`` (m/s) are compared with it after removing a
    constant and a linear drift (the unknown initial heading and gyro bias), and the lag of least
    RMS wins. None when those fixes' courses span less than :data:`MIN_TURN`, or when the turn
    rate varies too little for the lag to show (a steady circle turns a lag into a constant): the
    lag's 1σ, the residual RMS over the spread of the detrended turn rate times √(fixes), must be
    below :data:`MAX_LAG_SIGMA_S`.
    """
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * np.diff(t))])
    fast = speed >= min_speed
    if fast.sum() < 5:
        return None
    unwrapped = np.unwrap(course)
    if np.ptp(unwrapped[fast]) < MIN_TURN:
        return None
    best, best_rms = None, math.inf
    for lag in np.arange(-MAX_LAG_S, MAX_LAG_S + 1e-9, 0.02):
        at = fix_t[fast] + lag
        inside = (at >= t[0]) & (at <= t[-1])
        if inside.sum() < 5:
            continue
        gyro = np.interp(at[inside], t, heading)
        residual = np.unwrap(unwrapped[fast][inside] - gyro)
        design = np.column_stack([np.ones(inside.sum()), at[inside]])
        coef, *_ = np.linalg.lstsq(design, residual, rcond=None)
        rms = float(np.sqrt(np.mean((residual - design @ coef) ** 2)))
        if rms < best_rms:
            best, best_rms = float(lag), rms
    if best is None:
        return None
    at = fix_t[fast] + best
    inside = (at >= t[0]) & (at <= t[-1])
    rate = np.interp(at[inside], t, np.gradient(heading, t))
    spread = float(np.std(rate)) * math.sqrt(inside.sum())
    if best_rms >= MAX_LAG_SIGMA_S * spread:
        return None
    return best
