"""Any CSV with a small TOML mapping of its columns, units and axes.

```toml
[columns]            # canonical name = the file's column
t = "time"
acc_x = "ax"         # ... acc_y, acc_z, gyr_x..z, optional mag_x..z
[units]
t = "ms"             # s (default), ms, us, ns
acc = "g"            # m/s^2 (default), g
gyr = "deg/s"        # rad/s (default), deg/s
mag = "gauss"        # uT (default), gauss, mG, nT
[mounting]
axes = "x=-z,y=y,z=x"   # or angles = [roll, pitch, yaw] (deg); default: already body FRD
```
"""

from __future__ import annotations

import os
from pathlib import Path

from fuzzynav.conventions import IMU_COLUMNS
from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import LogMetadata, SensorLog
from fuzzynav.tables import convert_units, read_table
from fuzzynav.tomlfile import read_toml
from fuzzynav.validation import require_columns

_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def read_generic(
    path: str | os.PathLike[str],
    mapping: str | os.PathLike[str],
    *,
    reference: str | os.PathLike[str] | None = None,
) -> SensorLog:
    """Read ``path`` as the TOML ``mapping`` describes (see the module docstring)."""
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
    frame, origin = read_table(path)
    require_columns(frame, list(columns.values()), origin, what="mapped")
    frame = frame.rename(columns={source: name for name, source in columns.items()})
    units = spec.get("units", {})
    time_unit = units.get("t", "s")
    if time_unit not in _TIME_UNITS:
        raise LogFormatError(f"{mapping}: [units] t = {time_unit!r}; use one of s, ms, us, ns")
    frame = convert_units(
        frame,
        origin,
        acc_unit=units.get("acc", "m/s^2"),
        gyr_unit=units.get("gyr", "rad/s"),
        mag_unit=units.get("mag", "uT"),
    )
    if "t" in frame:
        frame["t"] = frame["t"] * _TIME_UNITS[time_unit]
    ref_frame, ref_origin = read_table(reference) if reference is not None else (None, None)
    metadata = LogMetadata(
        rate_hz=float("nan"),
        source=str(path),
        units={
            "acc": units.get("acc", "m/s^2"),
            "gyr": units.get("gyr", "rad/s"),
            "mag": units.get("mag", "uT"),
        },
        description=f"generic CSV read with {mapping}",
    )
    log = SensorLog.from_frames(
        frame, reference=ref_frame, metadata=metadata, origin=origin, reference_origin=ref_origin
    )
    mount = spec.get("mounting", {})
    if "axes" in mount or "angles" in mount:
        text = mount["axes"] if "axes" in mount else ",".join(str(v) for v in mount["angles"])
        log = apply_mounting(log, parse_mounting(text))
    return log
