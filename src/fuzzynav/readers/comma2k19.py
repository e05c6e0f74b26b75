"""The comma2k19 segment layout (as in ``../shared/data/comma2k19_example1``).

A segment is a folder of numpy arrays without the ``.npy`` suffix, each sensor a ``t`` (s since
the device booted, shared by all sensors) and a ``value``:

* ``processed_log/IMU/accelerometer`` and ``gyro`` (m/s², rad/s, already [forward, right, down],
  the gyro bias-corrected by Android): the IMU table, ``t`` from its first sample;
* ``processed_log/IMU/magnetometer`` (µT, whatever the README says) joined onto the IMU clock,
  but only when its axes are the IMU's: the angle between the mean field and gravity must be
  within :data:`MAX_DIP_ERROR` of the World Magnetic Model's at the first fix (on the example
  segment it is 125° against the model's 29°, and the magnetometer is left out with a note);
* ``processed_log/GNSS/live_gnss_ublox`` (lat, lon, speed, UTC ms, altitude, bearing in deg):
  the reference;
* ``processed_log/CAN/speed`` (m/s): the speed reference.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.validation import Origin

#: Largest difference (rad) between the field's measured and modelled angle to gravity.
MAX_DIP_ERROR = math.radians(20.0)
_IMU = Path("processed_log") / "IMU"


def segment_root(path: Path) -> Path | None:
    """The segment folder at or inside ``path`` (``path`` itself, its ``segment``, or the
    ``processed_log``'s parent), or None if it is not one."""
    for candidate in (path, path / "segment", path.parent):
        if (candidate / _IMU / "accelerometer" / "t").is_file():
            return candidate
    return None


def _array(root: Path, *parts: str) -> np.ndarray:
    path = root.joinpath("processed_log", *parts)
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise LogFormatError(f"{path}: missing from the comma2k19 segment") from None
    except (OSError, ValueError) as exc:
        raise LogFormatError(f"{path}: not a numpy array ({exc})") from None


def read_comma2k19(
    path: str | os.PathLike[str],
    *,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a comma2k19 segment into a :class:`SensorLog` (module docstring); ``checks`` are the
    input checks (:class:`fuzzynav.sensorlog.InputChecks`)."""
    from fuzzynav.geomagnetism import earth_field

    path = Path(path)
    root = segment_root(path)
    if root is None:
        raise LogFormatError(
            f"{path}: not a comma2k19 segment (no processed_log/IMU/accelerometer/t in it)"
        )
    t = _array(root, "IMU", "accelerometer", "t")
    acc = _array(root, "IMU", "accelerometer", "value")
    gyr_t = _array(root, "IMU", "gyro", "t")
    gyr = _array(root, "IMU", "gyro", "value")
    if gyr_t.shape != t.shape or not np.array_equal(gyr_t, t):
        gyr = np.column_stack([np.interp(t, gyr_t, gyr[:, k]) for k in range(3)])
    t0 = float(t[0])
    frame = pd.DataFrame({"t": t - t0})
    for k, axis in enumerate("xyz"):
        frame[f"acc_{axis}"] = acc[:, k]
    for k, axis in enumerate("xyz"):
        frame[f"gyr_{axis}"] = gyr[:, k]
    notes = ["comma2k19 segment: IMU [forward, right, down]"]
    gnss = _array(root, "GNSS", "live_gnss_ublox", "value")
    gnss_t = _array(root, "GNSS", "live_gnss_ublox", "t") - t0
    reference = pd.DataFrame(
        {
            "t": gnss_t,
            "lat": gnss[:, 0],
            "lon": gnss[:, 1],
            "alt": gnss[:, 4],
            "speed": gnss[:, 2],
            "course": np.radians(gnss[:, 5]),
        }
    )
    reference = reference[np.concatenate([[True], np.diff(gnss_t) > 0])]
    place = Place(float(gnss[0, 0]), float(gnss[0, 1]), float(gnss[0, 4]))
    date = pd.Timestamp(float(gnss[0, 3]) / 1000.0, unit="s").date()
    mag_dir = root / _IMU / "magnetometer"
    if (mag_dir / "value").is_file():
        mag_t = _array(root, "IMU", "magnetometer", "t") - t0
        mag = _array(root, "IMU", "magnetometer", "value")
        field = earth_field(place.lat_deg, place.lon_deg, place.alt_m, date)
        expected = 0.5 * math.pi - field.inclination  # between the field and down
        down = -acc.mean(axis=0)
        mean = mag.mean(axis=0)
        measured = math.acos(float(down @ mean / np.linalg.norm(down) / np.linalg.norm(mean)))
        if abs(measured - expected) <= MAX_DIP_ERROR:
            for k, axis in enumerate("xyz"):
                frame[f"mag_{axis}"] = np.interp(frame["t"], mag_t, mag[:, k])
            notes.append("magnetometer µT")
        else:
            notes.append(
                f"magnetometer left out: its field is {math.degrees(measured):.0f}° from gravity "
                f"where the World Magnetic Model gives {math.degrees(expected):.0f}°, so its axes "
                "are not the IMU's"
            )
    can_t = _array(root, "CAN", "speed", "t") - t0
    can = _array(root, "CAN", "speed", "value").reshape(len(can_t), -1)[:, 0]
    speed = pd.DataFrame({"t": can_t, "speed": np.abs(can)})
    speed = speed[np.concatenate([[True], np.diff(can_t) > 0])]
    notes += ["u-blox reference", "CAN speed"]
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        place=place,
        date=date,
        description=", ".join(notes),
    )
    return SensorLog.from_frames(
        frame,
        reference=reference,
        metadata=metadata,
        speed_reference=speed,
        origin=Origin(str(root / _IMU)),
        checks=checks,
    )
