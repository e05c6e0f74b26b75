"""Phone logger exports: the "Sensor Logger" app (``sensorlogger``) and phyphox (``phyphox``).

Both write one CSV per sensor, as a zip or a folder:

* Sensor Logger: ``TotalAcceleration.csv`` (specific force, m/s², gravity included; or, where the
  phone has none, ``Accelerometer.csv`` + ``Gravity.csv`` summed), ``Gyroscope.csv`` (rad/s),
  ``Magnetometer.csv`` (µT), ``Location.csv`` (``latitude longitude altitude speed bearing``);
  columns ``time`` (ns since the Unix epoch) and ``x y z``. ``Metadata.csv``'s ``platform`` says
  whether an iPhone wrote it: iOS reports acceleration with the opposite sign (unless the app's
  "Standardise Units & Frames" was on, which ``Metadata.csv`` records as ``standardisation``).
* phyphox ("Acceleration with g", "Gyroscope", "Magnetometer", "Location" experiments):
  ``Accelerometer.csv`` with ``Time (s)`` and ``Acceleration x (m/s^2)`` ...,
  ``Gyroscope.csv`` (``Gyroscope x (rad/s)``), ``Magnetometer.csv`` (``Magnetic field x (µT)``),
  ``Location.csv`` (``Latitude (°) Longitude (°) Height (m) Velocity (m/s) Direction (°)``); times
  from the experiment's start, put on the Unix clock by ``meta/time.csv`` when it is there.

The join: the accelerometer's clock is the IMU clock; the gyro and the magnetometer are
interpolated linearly onto it, and accelerometer samples outside the gyro's span, or more than two
of its periods from a gyro sample, are dropped (a magnetometer that does not cover a sample is left
out with a note). The phone's axes (x right, y to the top edge, z out of the screen) are turned
into the vehicle's as for a phone lying flat, screen up, top edge forwards; a phone mounted
otherwise needs ``--mounting``, or, when the log has a GNSS speed, its mounting is estimated from
it (:func:`fuzzynav.mounting.mounting_from_speed`) and the run says so.
"""

from __future__ import annotations

import io
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.validation import Origin

#: Phone axes (x right, y top, z out of the screen) → body FRD for a phone flat, top forwards.
FLAT_PHONE = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])

_PHYPHOX = {
    "acc": ("Accelerometer.csv", "Acceleration {} (m/s^2)"),
    "gyr": ("Gyroscope.csv", "Gyroscope {} (rad/s)"),
    "mag": ("Magnetometer.csv", "Magnetic field {} (µT)"),
}


class _Files:
    """The per-sensor CSVs of a zip or a folder, by base name."""

    def __init__(self, path: Path) -> None:
        self.path = path
        if path.is_dir():
            self.names = {p.name: p for p in path.rglob("*.csv")}
            self.archive = None
        else:
            try:
                self.archive = zipfile.ZipFile(path)
            except zipfile.BadZipFile:
                raise LogFormatError(f"{path}: not a readable zip archive") from None
            self.names = {Path(n).name: n for n in self.archive.namelist() if n.endswith(".csv")}

    def has(self, name: str) -> bool:
        return name in self.names

    def read(self, name: str) -> tuple[pd.DataFrame, Origin]:
        where = f"{self.path}/{name}" if self.archive else str(self.names[name])
        try:
            if self.archive is not None:
                text = self.archive.read(self.names[name]).decode("utf-8-sig")
                frame = pd.read_csv(io.StringIO(text))
            else:
                frame = pd.read_csv(self.names[name], encoding="utf-8-sig")
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise LogFormatError(f"{where}: not a readable CSV ({exc})") from None
        frame.columns = [str(c).strip().strip('"') for c in frame.columns]
        if len(frame) == 0:
            raise LogFormatError(f"{where}: no data rows, only a header")
        return frame, Origin(where, first_line=2)


def looks_like(path: Path) -> str | None:
    """``sensorlogger``, ``phyphox`` or None for a zip or folder."""
    try:
        files = _Files(path)
    except LogFormatError:
        return None
    if files.has("Gyroscope.csv") and (
        files.has("TotalAcceleration.csv") or files.has("Metadata.csv")
    ):
        return "sensorlogger"
    if files.has("Accelerometer.csv") and files.has("Gyroscope.csv"):
        frame, _ = files.read("Gyroscope.csv")
        return "phyphox" if "Time (s)" in frame.columns else "sensorlogger"
    return None


def _columns(frame: pd.DataFrame, names: list[str], origin: Origin) -> np.ndarray:
    from fuzzynav.validation import require_columns, require_numeric_finite

    require_columns(frame, names, origin, what="sensor")
    require_numeric_finite(frame, names, origin)
    return frame[names].to_numpy(dtype=float)


def _stream(files: _Files, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A Sensor Logger sensor file's times (s, from its ``time`` in ns) and ``x y z``."""
    frame, origin = files.read(name)
    return _columns(frame, ["time"], origin)[:, 0] * 1e-9, _columns(frame, ["x", "y", "z"], origin)


def read_sensorlogger(
    path: str | os.PathLike[str],
    *,
    mounting: str | None = None,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a Sensor Logger export (zip or folder) into a :class:`SensorLog` (module docstring)."""
    path = Path(path)
    files = _Files(path)
    sign, platform = 1.0, "android"
    if files.has("Metadata.csv"):
        meta, _ = files.read("Metadata.csv")
        if "platform" in meta.columns and len(meta):
            platform = str(meta["platform"].iloc[0]).strip().lower()
        standard = "standardisation" in meta.columns and str(
            meta["standardisation"].iloc[0]
        ).strip().lower() in ("true", "1", "yes")
        if platform == "ios" and not standard:
            sign = -1.0
    streams = {}
    for kind, name in (("gyr", "Gyroscope.csv"), ("mag", "Magnetometer.csv")):
        if files.has(name):
            streams[kind] = _stream(files, name)
    if files.has("TotalAcceleration.csv"):
        acc_t, acc = _stream(files, "TotalAcceleration.csv")
        acc = sign * acc
        how = "TotalAcceleration"
    elif files.has("Accelerometer.csv") and files.has("Gravity.csv"):
        acc_t, user = _stream(files, "Accelerometer.csv")
        g_t, g = _stream(files, "Gravity.csv")
        acc = sign * (user + np.column_stack([np.interp(acc_t, g_t, g[:, k]) for k in range(3)]))
        how = "Accelerometer + Gravity"
    else:
        raise LogFormatError(
            f"{path}: no TotalAcceleration.csv (nor Accelerometer.csv with Gravity.csv): turn on "
            "Total Acceleration in Sensor Logger; fuzzynav needs the specific force with gravity"
        )
    if "gyr" not in streams:
        raise LogFormatError(f"{path}: no Gyroscope.csv in the export")
    reference = place = None
    if files.has("Location.csv"):
        frame, origin = files.read("Location.csv")
        reference, place = _location(
            frame, origin, "time", 1e-9, ("latitude", "longitude", "altitude", "speed", "bearing")
        )
    notes = [f"Sensor Logger export ({platform}): {how}"]
    return _assemble(
        path,
        acc_t,
        acc,
        streams,
        reference,
        place,
        notes,
        mounting,
        checks or InputChecks(),
    )


def read_phyphox(
    path: str | os.PathLike[str],
    *,
    mounting: str | None = None,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a phyphox CSV export (zip or folder) into a :class:`SensorLog` (module docstring)."""
    path = Path(path)
    files = _Files(path)
    offset = 0.0
    if files.has("time.csv"):
        meta, origin = files.read("time.csv")
        start = meta[meta.iloc[:, 0].astype(str).str.upper() == "START"]
        if len(start) and meta.shape[1] >= 3:
            offset = float(start.iloc[0, 2]) - float(start.iloc[0, 1])
    data = {}
    for kind, (name, pattern) in _PHYPHOX.items():
        if not files.has(name):
            continue
        frame, origin = files.read(name)
        t = _columns(frame, ["Time (s)"], origin)[:, 0] + offset
        data[kind] = (t, _columns(frame, [pattern.format(a) for a in "xyz"], origin))
    if "acc" not in data or "gyr" not in data:
        raise LogFormatError(
            f"{path}: a phyphox export needs Accelerometer.csv (the 'Acceleration with g' "
            "experiment) and Gyroscope.csv"
        )
    reference = place = None
    if files.has("Location.csv"):
        frame, origin = files.read("Location.csv")
        reference, place = _location(
            frame,
            origin,
            "Time (s)",
            1.0,
            ("Latitude (°)", "Longitude (°)", "Height (m)", "Velocity (m/s)", "Direction (°)"),
            offset,
        )
    acc_t, acc = data.pop("acc")
    notes = ["phyphox export" + (", on the Unix clock by meta/time.csv" if offset else "")]
    return _assemble(
        path, acc_t, acc, data, reference, place, notes, mounting, checks or InputChecks()
    )


def _location(frame, origin, time, scale, names, offset=0.0):
    lat, lon, alt, speed, bearing = names
    t = _columns(frame, [time], origin)[:, 0] * scale + offset
    values = frame[[lat, lon, alt, speed, bearing]].apply(pd.to_numeric, errors="coerce")
    course = values[bearing].where(values[bearing] >= 0).ffill().bfill()
    keep = (values[speed] >= 0) & values[lat].notna() & values[lon].notna() & course.notna()
    keep &= np.concatenate([[True], np.diff(t) > 0])
    if keep.sum() < 2:
        return None, None
    reference = pd.DataFrame(
        {
            "t": t[keep.to_numpy()],
            "lat": values[lat][keep].to_numpy(),
            "lon": values[lon][keep].to_numpy(),
            "alt": values[alt][keep].fillna(0.0).to_numpy(),
            "speed": values[speed][keep].to_numpy(),
            "course": np.radians(course[keep].to_numpy()),
        }
    )
    first = reference.iloc[0]
    return reference, Place(float(first["lat"]), float(first["lon"]), float(first["alt"]))


def _assemble(
    path, acc_t, acc, streams, reference, place, notes, mounting, checks: InputChecks
) -> SensorLog:
    from fuzzynav.mounting import (
        MAX_LEVEL_ANGLE,
        apply_mounting,
        mount_from_speed,
        off_level,
        parse_mounting,
    )

    order = np.argsort(acc_t, kind="stable")
    acc_t, acc = acc_t[order], acc[order]
    keep = np.concatenate([[True], np.diff(acc_t) > 0])
    acc_t, acc = acc_t[keep], acc[keep]
    gyr_t, gyr = streams["gyr"]
    period = float(np.median(np.diff(gyr_t)))
    index = np.clip(np.searchsorted(gyr_t, acc_t), 1, len(gyr_t) - 1)
    nearest = np.minimum(np.abs(acc_t - gyr_t[index - 1]), np.abs(gyr_t[index] - acc_t))
    covered = (acc_t >= gyr_t[0]) & (acc_t <= gyr_t[-1]) & (nearest <= 2.0 * period)
    if covered.sum() < 2:
        raise LogFormatError(f"{path}: the gyro's samples do not overlap the accelerometer's")
    acc_t, acc = acc_t[covered], acc[covered]
    t0 = float(acc_t[0])
    frame = pd.DataFrame({"t": acc_t - t0})
    body_acc = acc @ FLAT_PHONE.T
    body_gyr = (
        np.column_stack([np.interp(acc_t, gyr_t, gyr[:, k]) for k in range(3)]) @ FLAT_PHONE.T
    )
    for k, axis in enumerate("xyz"):
        frame[f"acc_{axis}"] = body_acc[:, k]
    for k, axis in enumerate("xyz"):
        frame[f"gyr_{axis}"] = body_gyr[:, k]
    if "mag" in streams and checks.magnetometer:
        mag_t, mag = streams["mag"]
        if mag_t[0] <= acc_t[0] and mag_t[-1] >= acc_t[-1]:
            joined = np.column_stack([np.interp(acc_t, mag_t, mag[:, k]) for k in range(3)])
            for k, axis in enumerate("xyz"):
                frame[f"mag_{axis}"] = (joined @ FLAT_PHONE.T)[:, k]
        else:
            notes.append("magnetometer left out: it does not cover the IMU's samples")
    if reference is not None:
        reference = reference.assign(t=reference["t"] - t0)
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={"acc": "m/s^2", "gyr": "rad/s", "mag": "uT"},
        place=place,
        date=pd.Timestamp(t0, unit="s").date() if t0 > 1e8 else None,
        description=", ".join(notes),
    )
    log = SensorLog.from_frames(
        frame,
        reference=reference,
        metadata=metadata,
        origin=Origin(f"{path} (accelerometer samples)"),
        checks=checks,
    )
    if mounting is not None:  # the phone's axes as the user gives them
        return apply_mounting(log, parse_mounting(mounting) @ FLAT_PHONE.T)
    tilt = off_level(log)
    if tilt <= MAX_LEVEL_ANGLE:
        return log
    if log.reference is None or "speed" not in log.reference:
        raise LogFormatError(
            f"{path}: the phone does not lie flat with its top edge forwards (gravity is "
            f"{math.degrees(tilt):.0f}° from its screen's normal) and the log has no GNSS speed "
            "to find its mounting from; give --mounting (the phone's axes x right, y top, z out "
            "of the screen, as the vehicle's)"
        )
    ref = log.reference
    return mount_from_speed(
        log, ref["t"].to_numpy(), ref["speed"].to_numpy(), what="the GNSS speed"
    )
