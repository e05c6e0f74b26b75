"""Small hand-made logs in the phone loggers' and KITTI's layouts, written from a simulated drive
so their exact values are known."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

#: The epoch (s) the fixtures' clocks start at: 2024-10-21 14:46:28.25 UTC.
EPOCH = 1729521988.25
#: Body FRD -> the phone's axes (x right, y top, z out of the screen) for a phone lying flat,
#: top edge forwards: the inverse of fuzzynav.readers.android.FLAT_PHONE.
BODY_TO_PHONE = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _fixes(log, t: np.ndarray) -> pd.DataFrame:
    ref = log.reference
    out = {"t": t}
    for column in ("lat", "lon", "alt", "speed"):
        out[column] = np.interp(t, ref["t"], ref[column])
    out["course"] = np.interp(t, ref["t"], np.unwrap(ref["course"]))
    return pd.DataFrame(out)


def write_kitti(folder: Path, log) -> Path:
    """A KITTI raw OXTS folder: one data file per IMU sample."""
    data = folder / "oxts" / "data"
    data.mkdir(parents=True)
    fix = _fixes(log, log.t)
    ns = np.round((EPOCH + log.t) * 1e9).astype(np.int64)
    stamps = pd.to_datetime(ns, unit="ns")
    (folder / "oxts" / "timestamps.txt").write_text(
        "\n".join(
            f"{s:%Y-%m-%d %H:%M:%S}.{n % 1_000_000_000:09d}"
            for s, n in zip(stamps, ns, strict=True)
        )
        + "\n"
    )
    flu = np.array([1.0, -1.0, -1.0])
    for k in range(len(log)):
        acc, gyr = log.acc[k] * flu, log.gyr[k] * flu
        vn = fix["speed"][k] * np.cos(fix["course"][k])
        ve = fix["speed"][k] * np.sin(fix["course"][k])
        values = [fix["lat"][k], fix["lon"][k], fix["alt"][k], 0, 0, 0, vn, ve, 0, 0, 0]
        values += [*acc, *acc, *gyr, *gyr, 0.1, 0.05, 4, 10, 5, 5, 6]
        (data / f"{k:010d}.txt").write_text(" ".join(f"{v:.12g}" for v in values) + "\n")
    return folder


def _phone(log, values: np.ndarray) -> np.ndarray:
    return values @ BODY_TO_PHONE.T


def write_sensorlogger(path: Path, log, *, gyro_offset_s: float = 0.01) -> Path:
    """A Sensor Logger zip (Android): TotalAcceleration, Gyroscope (sampled ``gyro_offset_s``
    later, as separate sensors are), Magnetometer, Location at 1 Hz and Metadata."""
    ns = np.round((EPOCH + log.t) * 1e9).astype(np.int64)

    def table(times, values):
        return pd.DataFrame(
            {
                "time": times,
                "seconds_elapsed": (times - ns[0]) * 1e-9,
                "z": values[:, 2],
                "y": values[:, 1],
                "x": values[:, 0],
            }
        ).to_csv(index=False)

    gyro_t = log.t + gyro_offset_s
    gyro = np.column_stack([np.interp(gyro_t, log.t, log.gyr[:, k]) for k in range(3)])
    fix_t = np.arange(0.0, log.t[-1], 1.0)
    fix = _fixes(log, fix_t)
    location = pd.DataFrame(
        {
            "time": np.round((EPOCH + fix_t) * 1e9).astype(np.int64),
            "seconds_elapsed": fix_t,
            "latitude": fix["lat"],
            "longitude": fix["lon"],
            "altitude": fix["alt"],
            "speed": fix["speed"],
            "bearing": np.degrees(fix["course"]) % 360.0,
            "horizontalAccuracy": 3.0,
        }
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("TotalAcceleration.csv", table(ns, _phone(log, log.acc)))
        archive.writestr(
            "Gyroscope.csv",
            table(np.round((EPOCH + gyro_t) * 1e9).astype(np.int64), _phone(log, gyro)),
        )
        archive.writestr("Magnetometer.csv", table(ns, _phone(log, log.mag)))
        archive.writestr("Location.csv", location.to_csv(index=False))
        archive.writestr("Metadata.csv", "version,device name,platform\n1.40,Pixel 7,android\n")
    return path


def write_phyphox(folder: Path, log) -> Path:
    """A phyphox export folder: Accelerometer ("Acceleration with g"), Gyroscope, Location and
    meta/time.csv putting the experiment on the Unix clock."""
    folder.mkdir(parents=True)
    acc, gyr = _phone(log, log.acc), _phone(log, log.gyr)
    pd.DataFrame(
        {"Time (s)": log.t, **{f"Acceleration {a} (m/s^2)": acc[:, k] for k, a in enumerate("xyz")}}
    ).to_csv(folder / "Accelerometer.csv", index=False)
    pd.DataFrame(
        {"Time (s)": log.t, **{f"Gyroscope {a} (rad/s)": gyr[:, k] for k, a in enumerate("xyz")}}
    ).to_csv(folder / "Gyroscope.csv", index=False)
    fix_t = np.arange(0.0, log.t[-1], 1.0)
    fix = _fixes(log, fix_t)
    pd.DataFrame(
        {
            "Time (s)": fix_t,
            "Latitude (°)": fix["lat"],
            "Longitude (°)": fix["lon"],
            "Height (m)": fix["alt"],
            "Velocity (m/s)": fix["speed"],
            "Direction (°)": np.degrees(fix["course"]) % 360.0,
            "Horizontal Accuracy (m)": 3.0,
        }
    ).to_csv(folder / "Location.csv", index=False)
    (folder / "meta").mkdir()
    (folder / "meta" / "time.csv").write_text(
        f'"event","experiment time","system time","system time text"\n'
        f'"START",0.000000000E0,{EPOCH:.3f},"2024-10-21 14:46:28.250 UTC+00:00"\n'
    )
    return folder
