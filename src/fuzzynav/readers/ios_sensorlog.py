"""The iOS "SensorLog" app's CSV export (as in ``../shared/data/cloudpose_dataset1``).

What the reader does, once, at the edge:

* time ``t`` from ``accelerometerTimestamp_sinceReboot(s)``, from 0;
* specific force: iOS reports acceleration in g with the opposite sign (a phone lying face up
  reads z = −1 g), so f = −a · g;
* the phone's axes to body FRD with ``mounting`` (default ``x=-z,y=y,z=x``: landscape on the
  dashboard, screen to the driver: the phone's x points down, z backwards, y right), applied to
  accelerometer, gyro and the raw magnetometer (``locationHeading{X,Y,Z}``, µT);
* the GNSS columns, which repeat between 1 Hz fixes, become the reference: one row per fix at the
  fix's own time (``locationTimestamp_since1970``), ``lat lon alt speed course``; invalid speeds
  (−1) drop the fix, invalid courses (−1) hold the last valid one;
* a CAN-bus CSV (``Time`` wall clock, ``Speed (MPH)``), when given, is joined on the shared wall
  clock (``loggingTime(txt)``) and becomes ``speed_reference`` (m/s), its lag and the export's
  ramps across standstills removed (:mod:`fuzzynav.readers.can`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.conventions import STANDARD_GRAVITY
from fuzzynav.errors import LogFormatError
from fuzzynav.readers.can import read_can_speed, wall_seconds
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.tables import read_table
from fuzzynav.validation import (
    require_columns,
    require_numeric_finite,
)

DEFAULT_MOUNTING = "x=-z,y=y,z=x"
_ACC = [f"accelerometerAcceleration{a}(G)" for a in "XYZ"]
_GYR = [f"gyroRotation{a}(rad/s)" for a in "XYZ"]
_MAG = [f"locationHeading{a}(µT)" for a in "XYZ"]
_TIME = "accelerometerTimestamp_sinceReboot(s)"
_WALL = "loggingTime(txt)"
_FIX = "locationTimestamp_since1970(s)"
_GNSS = [
    "locationLatitude(WGS84)",
    "locationLongitude(WGS84)",
    "locationAltitude(m)",
    "locationSpeed(m/s)",
    "locationCourse(°)",
]


def read_sensorlog(
    path: str | os.PathLike[str],
    *,
    can: str | os.PathLike[str] | None = None,
    mounting: str = DEFAULT_MOUNTING,
    can_lag: float | str = "auto",
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a SensorLog CSV (and optionally the vehicle's CAN CSV) into a :class:`SensorLog`.

    ``can_lag`` (s) is subtracted from the CAN times; ``"auto"`` estimates it (module docstring).
    ``checks`` are the input checks (:class:`fuzzynav.sensorlog.InputChecks`).
    """
    from fuzzynav.mounting import parse_mounting

    path = Path(path)
    frame, origin = read_table(path)
    require_columns(frame, [_TIME, _WALL, *_ACC, *_GYR], origin, what="SensorLog")
    require_numeric_finite(frame, [_TIME, *_ACC, *_GYR], origin)
    has_mag = all(c in frame.columns for c in _MAG)
    c_bs = parse_mounting(mounting)
    t_raw = frame[_TIME].to_numpy(dtype=float)
    t = t_raw - t_raw[0]
    wall = wall_seconds(frame[_WALL])
    if not np.isfinite(wall).all():
        row = int(np.flatnonzero(~np.isfinite(wall))[0])
        raise LogFormatError(f"{path}: {origin.at(row)}, column {_WALL!r} is not a date and time")
    wall_to_t = float(np.median(t - (wall - wall[0])))  # t = wall - wall[0] + wall_to_t

    def body(columns: list[str], scale: float) -> np.ndarray:
        return (frame[columns].to_numpy(dtype=float) * scale) @ c_bs.T

    imu = pd.DataFrame({"t": t})
    groups = [
        (("acc_x", "acc_y", "acc_z"), body(_ACC, -STANDARD_GRAVITY)),
        (("gyr_x", "gyr_y", "gyr_z"), body(_GYR, 1.0)),
    ]
    if has_mag:
        require_numeric_finite(frame, _MAG, origin)
        groups.append((("mag_x", "mag_y", "mag_z"), body(_MAG, 1.0)))
    for names, values in groups:
        for k, name in enumerate(names):
            imu[name] = values[:, k]
    reference, place = _gnss(frame, t, wall, path)
    speed_reference, can_note = None, ""
    if can is not None:
        speed_reference, can_note = read_can_speed(
            Path(can), wall[0], wall_to_t, t, imu["acc_x"].to_numpy(), can_lag
        )
    stamp = pd.to_datetime(frame[_WALL].iloc[0])
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={"acc": "g (iOS sign: -specific force)", "gyr": "rad/s", "mag": "uT"},
        mounting=tuple(tuple(float(v) for v in row) for row in c_bs),
        place=place,
        date=stamp.date(),
        description=f"iOS SensorLog export, mounting {mounting}"
        + (f", CAN speed from {can} ({can_note})" if can is not None else ""),
    )
    return SensorLog.from_frames(
        imu,
        reference=reference,
        metadata=metadata,
        origin=origin,
        reference_origin=origin,
        speed_reference=speed_reference,
        checks=checks,
    )


def _gnss(
    frame: pd.DataFrame, t: np.ndarray, wall: np.ndarray, path: Path
) -> tuple[pd.DataFrame | None, Place | None]:
    if not all(c in frame.columns for c in [_FIX, *_GNSS]):
        return None, None
    gnss = frame[[_FIX, *_GNSS]].apply(pd.to_numeric, errors="coerce")
    fix_time = gnss[_FIX].to_numpy()
    new = np.concatenate([[True], np.diff(fix_time) != 0]) & np.isfinite(fix_time)
    rows = gnss[new].copy()
    if rows.empty:
        return None, None
    # wall clock (local, naive) minus UNIX time: the time zone, rounded to a quarter hour
    zone = float(np.median(wall[new] - fix_time[new]))
    zone = 900.0 * round(zone / 900.0)
    t_fix = rows[_FIX].to_numpy() + zone - wall[0] + float(np.median(t - (wall - wall[0])))
    course = rows["locationCourse(°)"].to_numpy()
    course = np.where(course >= 0, course, np.nan)
    course = pd.Series(course).ffill().to_numpy()
    speed = rows["locationSpeed(m/s)"].to_numpy()
    keep = (
        (speed >= 0) & np.isfinite(course) & np.isfinite(rows["locationLatitude(WGS84)"].to_numpy())
    )
    keep &= np.concatenate([[True], np.diff(t_fix) > 0])
    reference = pd.DataFrame(
        {
            "t": t_fix[keep],
            "lat": rows["locationLatitude(WGS84)"].to_numpy()[keep],
            "lon": rows["locationLongitude(WGS84)"].to_numpy()[keep],
            "alt": rows["locationAltitude(m)"].to_numpy()[keep],
            "speed": speed[keep],
            "course": np.radians(course[keep]),
        }
    )
    if reference.empty:
        return None, None
    first = reference.iloc[0]
    place = Place(float(first["lat"]), float(first["lon"]), float(first["alt"]))
    if not math.isfinite(place.alt_m):
        place = Place(place.lat_deg, place.lon_deg, 0.0)
    return reference, place
