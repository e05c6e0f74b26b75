"""KITTI raw OXTS folders: ``oxts/timestamps.txt`` and one ``oxts/data/NNNNNNNNNN.txt`` per sample.

Each data file is one line of 30 numbers (the KITTI raw devkit's ``dataformat.txt``): ``lat lon
alt roll pitch yaw vn ve vf vl vu ax ay az af al au wx wy wz wf wl wu pos_accuracy vel_accuracy
navstat numsats posmode velmode orimode``. What the reader does, once, at the edge:

* ``t`` from ``timestamps.txt`` (``YYYY-MM-DD HH:MM:SS.fffffffff``, UTC), from the first sample;
* specific force ``ax ay az`` (m/s², the vehicle's x front, y left, z top, gravity included: a car
  at rest reads +9.8 on z) and rates ``wx wy wz`` (rad/s) from REP-103-like FLU to fuzzynav's FRD
  (y and z change sign);
* the reference: ``lat lon alt``, speed ``hypot(vn, ve)`` and course ``atan2(ve, vn)`` from the
  unit's own GNSS/INS velocity, at every sample.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.validation import Origin

FIELDS = (
    "lat",
    "lon",
    "alt",
    "roll",
    "pitch",
    "yaw",
    "vn",
    "ve",
    "vf",
    "vl",
    "vu",
    "ax",
    "ay",
    "az",
    "af",
    "al",
    "au",
    "wx",
    "wy",
    "wz",
    "wf",
    "wl",
    "wu",
    "pos_accuracy",
    "vel_accuracy",
    "navstat",
    "numsats",
    "posmode",
    "velmode",
    "orimode",
)
FLU_TO_FRD = np.array([1.0, -1.0, -1.0])


def oxts_folder(path: Path) -> Path | None:
    """The ``oxts`` folder at or inside ``path``, or None."""
    for candidate in (path, path / "oxts"):
        if (candidate / "timestamps.txt").is_file() and (candidate / "data").is_dir():
            return candidate
    return None


def read_kitti(
    path: str | os.PathLike[str],
    *,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a KITTI raw drive's OXTS folder into a :class:`SensorLog` (module docstring).

    ``checks`` are the input checks (:class:`fuzzynav.sensorlog.InputChecks`); the OXTS unit has
    no magnetometer.
    """
    path = Path(path)
    folder = oxts_folder(path)
    if folder is None:
        raise LogFormatError(f"{path}: not a KITTI OXTS folder (no timestamps.txt and data/)")
    stamps_path = folder / "timestamps.txt"
    lines = [line.strip() for line in stamps_path.read_text().splitlines() if line.strip()]
    stamps = pd.to_datetime(pd.Series(lines), errors="coerce", utc=True)
    if stamps.isna().any():
        row = int(np.flatnonzero(stamps.isna().to_numpy())[0])
        raise LogFormatError(
            f"{stamps_path}: line {row + 1}: {lines[row]!r} is not 'YYYY-MM-DD HH:MM:SS.f'"
        )
    files = sorted((folder / "data").glob("*.txt"))
    if len(files) != len(lines):
        raise LogFormatError(
            f"{folder}: {len(lines)} timestamps but {len(files)} data files; a KITTI folder "
            "has one of each per sample"
        )
    if not files:
        raise LogFormatError(f"{folder}: no samples")
    rows = np.empty((len(files), len(FIELDS)))
    for k, file in enumerate(files):
        values = file.read_text().split()
        try:
            rows[k] = [float(v) for v in values]
        except ValueError:
            raise LogFormatError(
                f"{file}: expected {len(FIELDS)} numbers ({' '.join(FIELDS[:6])} ...), "
                f"found {len(values)} fields"
            ) from None
    field = {name: rows[:, k] for k, name in enumerate(FIELDS)}
    epoch = (stamps - pd.Timestamp("1970-01-01", tz="UTC")).dt.total_seconds().to_numpy()
    t = epoch - epoch[0]
    imu = pd.DataFrame({"t": t})
    for k, axis in enumerate("xyz"):
        imu[f"acc_{axis}"] = field[f"a{axis}"] * FLU_TO_FRD[k]
    for k, axis in enumerate("xyz"):
        imu[f"gyr_{axis}"] = field[f"w{axis}"] * FLU_TO_FRD[k]
    reference = pd.DataFrame(
        {
            "t": t,
            "lat": field["lat"],
            "lon": field["lon"],
            "alt": field["alt"],
            "speed": np.hypot(field["vn"], field["ve"]),
            "course": np.arctan2(field["ve"], field["vn"]),
        }
    )
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        place=Place(float(field["lat"][0]), float(field["lon"][0]), float(field["alt"][0])),
        date=stamps.iloc[0].date(),
        description=f"KITTI OXTS folder {folder}: {len(files)} samples, FLU -> FRD",
    )
    return SensorLog.from_frames(
        imu,
        reference=reference,
        metadata=metadata,
        origin=Origin(str(folder / "data")),
        reference_origin=Origin(str(folder / "data")),
        checks=checks,
    )
