"""Any CSV (comma, semicolon, tab or whitespace separated, with ``#``/``%`` comment lines) with a
small TOML mapping of its columns, units and axes.

```toml
[columns]            # canonical name = the file's column
t = "time"
acc_x = "ax"         # ... acc_y, acc_z, gyr_x..z, optional mag_x..z
[units]
t = "ms"             # s (default), ms, us, ns, or "datetime" (date-time text; naive = UTC)
acc = "g"            # m/s^2 (default), g
gyr = "deg/s"        # rad/s (default), deg/s
mag = "T"            # uT (default), T, mT, nT, gauss, mG
[axes]               # a sensor's own axes as the log's, before the mounting (any signed
acc = "x=-x,y=-y,z=-z"   # permutation: here an accelerometer that reports acceleration, -f)
[mounting]
axes = "x=-z,y=y,z=x"   # or angles = [roll, pitch, yaw] (deg); default: already body FRD
[log]                # where and when, for the World Magnetic Model's declination
lat = 42.34
lon = -71.09
alt = 10.0
date = 2024-10-21
```

A time column of date-time text is read as such whatever ``[units] t`` says. After mapping (and
for every format, in :func:`fuzzynav.readers.read`), the gyro and the accelerometer must agree on
which way is down (:func:`check_axes_agree`).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, IMU_COLUMNS, MAG_COLUMNS
from fuzzynav.errors import LogFormatError
from fuzzynav.runs import samples
from fuzzynav.sensorlog import InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.tables import SI_UNITS, UNIT_FACTORS, convert_units, read_table
from fuzzynav.tomlfile import read_toml
from fuzzynav.validation import Origin, require_columns

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "datetime": None}
_SENSORS = {"acc": ACC_COLUMNS, "gyr": GYR_COLUMNS, "mag": MAG_COLUMNS}


def read_generic(
    path: str | os.PathLike[str],
    mapping: str | os.PathLike[str],
    *,
    reference: str | os.PathLike[str] | None = None,
    units: dict[str, str | None] | None = None,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read ``path`` as the TOML ``mapping`` describes (see the module docstring).

    ``units`` (keys ``t``, ``acc``, ``gyr``, ``mag``; None to keep the mapping's) override the
    mapping's ``[units]``, as the command line's ``--time-unit``, ``--acc-unit``... do.
    ``checks`` are the input checks (:class:`fuzzynav.sensorlog.InputChecks`).
    """
    from fuzzynav.mounting import apply_mounting, parse_mounting

    path, mapping = Path(path), Path(mapping)
    spec = read_toml(mapping, "mapping file", LogFormatError)
    columns = spec.get("columns", {})
    unknown = [k for k in columns if k not in IMU_COLUMNS]
    if unknown:
        raise LogFormatError(
            f"{mapping}: [columns] {unknown[0]!r} is not a canonical column "
            f"({', '.join(IMU_COLUMNS)})"
        )
    chosen = {**{"t": "s", **SI_UNITS}, **spec.get("units", {})}
    chosen.update({k: v for k, v in (units or {}).items() if v is not None})
    if chosen["t"] not in TIME_UNITS:
        raise LogFormatError(
            f"{mapping}: [units] t = {chosen['t']!r}; use one of {', '.join(TIME_UNITS)}"
        )
    for sensor in SI_UNITS:
        if chosen[sensor] not in UNIT_FACTORS[sensor]:
            raise LogFormatError(
                f"{mapping}: [units] {sensor} = {chosen[sensor]!r}; use one of "
                f"{', '.join(UNIT_FACTORS[sensor])}"
            )
    frame, origin = read_table(path)
    require_columns(frame, list(columns.values()), origin, what="mapped")
    frame = frame.rename(columns={source: name for name, source in columns.items()})
    if not checks.magnetometer:
        frame = frame.drop(columns=[c for c in MAG_COLUMNS if c in frame.columns])
    frame = convert_units(
        frame, origin, acc_unit=chosen["acc"], gyr_unit=chosen["gyr"], mag_unit=chosen["mag"]
    )
    if "t" in frame:
        frame["t"] = _seconds(frame["t"], chosen["t"], origin)
    for sensor, axes in spec.get("axes", {}).items():
        frame = _remap(frame, sensor, axes, mapping)
    ref_frame, ref_origin = read_table(reference) if reference is not None else (None, None)
    place, date = _place_and_date(spec.get("log", {}), mapping)
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={k: chosen[k] for k in SI_UNITS},
        place=place,
        date=date,
        description=f"generic CSV read with {mapping}",
    )
    log = SensorLog.from_frames(
        frame,
        reference=ref_frame,
        metadata=metadata,
        origin=origin,
        reference_origin=ref_origin,
        checks=checks,
    )
    mount = spec.get("mounting", {})
    if "axes" in mount or "angles" in mount:
        text = mount["axes"] if "axes" in mount else ",".join(str(v) for v in mount["angles"])
        log = apply_mounting(log, parse_mounting(text))
    return log


def _seconds(column: pd.Series, unit: str, origin: Origin) -> pd.Series:
    """Times in s: numbers scaled by ``unit``, or date-time text as seconds of the Unix epoch."""
    numeric = pd.to_numeric(column, errors="coerce")
    if unit != "datetime" and numeric.notna().all():
        return numeric * TIME_UNITS[unit]
    if unit != "datetime" and numeric.notna().mean() > 0.5:
        return numeric * TIME_UNITS[unit]  # a few bad cells: validation quotes them
    stamps = pd.to_datetime(column, errors="coerce", utc=True, format="mixed")
    if stamps.isna().any():
        row = int(np.flatnonzero(stamps.isna().to_numpy())[0])
        raise LogFormatError(
            f"{origin.name}: {origin.at(row)}, column 't': {column.iloc[row]!r} is neither a "
            "number nor a date and time"
        )
    epoch = pd.Timestamp("1970-01-01", tz="UTC")
    return pd.Series((stamps - epoch).dt.total_seconds().to_numpy(), index=column.index)


def _remap(frame: pd.DataFrame, sensor: str, text: str, mapping: Path) -> pd.DataFrame:
    """Apply ``[axes] sensor = "x=-x,y=z,z=y"``: each log axis as a signed axis of the sensor."""
    if sensor not in _SENSORS:
        raise LogFormatError(f"{mapping}: [axes] {sensor!r}; use acc, gyr or mag")
    matrix = np.zeros((3, 3))
    parts = [p.strip() for p in str(text).split(",")]
    for part in parts:
        left, _, right = part.partition("=")
        right = right.strip()
        sign = -1.0 if right.startswith("-") else 1.0
        right = right.lstrip("+-").strip()
        if left.strip() not in ("x", "y", "z") or right not in ("x", "y", "z"):
            raise LogFormatError(
                f"{mapping}: [axes] {sensor} = {text!r}: {part!r} is not like 'x=-y'"
            )
        matrix["xyz".index(left.strip()), "xyz".index(right)] = sign
    if len(parts) != 3 or sorted(np.abs(matrix).sum(axis=0)) != [1, 1, 1]:
        raise LogFormatError(
            f"{mapping}: [axes] {sensor} = {text!r}: map each of x, y, z once to one sensor axis"
        )
    names = list(_SENSORS[sensor])
    if not all(n in frame.columns for n in names):
        return frame
    values = frame[names].apply(pd.to_numeric, errors="coerce").to_numpy() @ matrix.T
    out = frame.copy()
    out[names] = values
    return out


def _place_and_date(table: dict, mapping: Path) -> tuple[Place | None, _dt.date | None]:
    place = date = None
    try:
        if "lat" in table or "lon" in table:
            lat, lon = float(table["lat"]), float(table["lon"])
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise ValueError(f"lat {lat:g}, lon {lon:g} are not degrees on the Earth")
            place = Place(lat, lon, float(table.get("alt", 0.0)))
        if "date" in table:
            value = table["date"]
            date = value if isinstance(value, _dt.date) else _dt.date.fromisoformat(str(value))
    except (KeyError, TypeError, ValueError) as exc:
        raise LogFormatError(
            f"{mapping}: [log] needs lat and lon in degrees and date as YYYY-MM-DD ({exc})"
        ) from None
    return place, date


def check_axes_agree(log: SensorLog, name: str, *, turn_rate: float = math.radians(3.0)) -> None:
    """Fail when the gyro and the accelerometer disagree on which way is down.

    A land vehicle turns about the vertical: the gyro's rates while turning (1-s means faster
    than ``turn_rate``, rad/s) lie along gravity, and turning right (ω about down > 0) pushes the
    accelerometer to the right (f_y = V ω_z > 0 while driving forwards). Says nothing when the log
    turns for less than 10 s.
    """
    from fuzzynav.runs import moving_average

    length = samples(1.0, log.metadata.rate_hz)  # 1-s means
    rates = moving_average(log.gyr, length)
    force = moving_average(log.acc, length)
    turning = np.linalg.norm(rates, axis=1) > turn_rate
    if turning.sum() < 10 * length:
        return
    down = -log.acc.mean(axis=0)
    down /= np.linalg.norm(down)
    _, vectors = np.linalg.eigh(rates[turning].T @ rates[turning])
    axis = vectors[:, -1]
    angle = math.degrees(math.acos(min(1.0, abs(float(axis @ down)))))
    if angle > 45.0:
        k_gyro, k_acc = int(np.argmax(np.abs(axis))), int(np.argmax(np.abs(down)))
        raise LogFormatError(
            f"{name}: the gyro turns about its {'xyz'[k_gyro]} axis but gravity is on the "
            f"accelerometer's {'xyz'[k_acc]} ({angle:.0f}° apart): the two sensors' axes "
            "disagree; fix them with [axes] in a generic mapping, or give --mounting"
        )
    yaw = rates[turning] @ down
    lateral = force[turning, 1]
    product = lateral * yaw
    independent = turning.sum() / length
    z = float(product.mean() / (product.std() / math.sqrt(independent) + 1e-12))
    if z < -5.0:
        raise LogFormatError(
            f"{name}: in turns the accelerometer's y and the gyro's rate about down have opposite "
            "signs (a right turn must push the sensor right): the sensor faces backwards (give "
            "--mounting, e.g. '0,0,180') or one of its axes is mirrored (fix [axes] in a generic "
            "mapping)"
        )
