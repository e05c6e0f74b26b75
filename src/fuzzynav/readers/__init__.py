"""Readers for real logs: each maps a source format to the canonical :class:`SensorLog` once.

Formats: ``canonical`` (DESIGN.md's tables, :func:`fuzzynav.read_log`), ``sensorlog`` (the iOS
SensorLog app's CSV export, optionally with a CAN-bus file for speed), ``generic`` (any CSV with a
small TOML mapping of columns, units and axes), ``rosbag`` (ROS 1 and ROS 2 bags, with the
``[ros]`` extra), ``comma2k19`` (a comma2k19 segment folder of numpy arrays), ``nuance`` (the
NUANCE car's IMU + GPS CSV export), ``kitti`` (a KITTI raw drive's OXTS folder),
``sensorlogger`` and ``phyphox`` (phone logger exports, zip or folder). docs/formats.md has what
each reads and one command each.
"""

from __future__ import annotations

import os
from pathlib import Path

from fuzzynav.errors import FuzzynavError
from fuzzynav.readers.rosbag import Topics
from fuzzynav.sensorlog import InputChecks, SensorLog, SensorRanges
from fuzzynav.validation import DEFAULT_MAX_GAP_PERIODS

__all__ = ["FORMATS", "Topics", "detect_format", "given_units", "read"]

FORMATS = (
    "auto",
    "canonical",
    "sensorlog",
    "generic",
    "rosbag",
    "comma2k19",
    "nuance",
    "kitti",
    "sensorlogger",
    "phyphox",
)
#: First bytes of formats fuzzynav knows but does not read, and what to do with them.
UNSUPPORTED = (
    (
        b"ULog",
        "a PX4 ULog file; convert it with pyulog's ulog2csv and read the sensor_combined "
        "CSV with --mapping",
    ),
    (b"\x89HDF", "an HDF5 file; export its IMU datasets to CSV and read them with --mapping"),
    (
        b"SQLite format 3",
        "an SQLite database; a ROS 2 bag is read from its folder with "
        "metadata.yaml, a Sensor Logger export from its zip",
    ),
    (b"\x1f\x8b", "a gzip file; decompress it first"),
    (b"BZh", "a bzip2 file; decompress it first"),
)


def detect_format(path: Path) -> str:
    """Guess a log's format from its name and its first bytes."""
    from fuzzynav.readers.android import looks_like
    from fuzzynav.readers.comma2k19 import segment_root
    from fuzzynav.readers.kitti import oxts_folder
    from fuzzynav.readers.nuance import looks_like_nuance
    from fuzzynav.readers.rosbag import SUFFIXES

    if not path.exists():
        raise FuzzynavError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag"
        if segment_root(path) is not None:
            return "comma2k19"
        if oxts_folder(path) is not None:
            return "kitti"
        return looks_like(path) or "canonical"
    if path.suffix.lower() == ".parquet":
        return "canonical"
    if path.suffix.lower() in SUFFIXES:
        return "rosbag"
    try:
        with path.open("rb") as handle:
            start = handle.read(4096)
    except OSError as exc:
        raise FuzzynavError(f"{path}: cannot be read ({exc.strerror})") from None
    if start.startswith((b"#ROSBAG", b"\x89MCAP")):
        return "rosbag"
    if start.startswith((b"PK\x03\x04", b"PK\x05\x06")):  # a zip, or an empty one
        found = looks_like(path)
        if found is None:
            raise FuzzynavError(
                f"{path}: a zip archive that is neither a Sensor Logger nor a phyphox export; "
                "unzip it and give the log inside"
            )
        return found
    for magic, what in UNSUPPORTED:
        if start.startswith(magic):
            raise FuzzynavError(f"{path}: {what}")
    if b"\x00" in start:
        raise FuzzynavError(
            f"{path}: a binary file, not a text table; fuzzynav reads CSV, Parquet, ROS bags and "
            "the formats of docs/formats.md"
        )
    header = start.decode("utf-8", errors="replace").splitlines()[0] if start else ""
    if "accelerometerAcceleration" in header and "loggingTime" in header:
        return "sensorlog"
    if looks_like_nuance(header):
        return "nuance"
    return "canonical"


def given_units(
    path: str | os.PathLike[str], fmt: str, units: dict[str, str | None] | None
) -> dict[str, str]:
    """The units given for a ``fmt`` log's columns (``t``, ``acc``, ``gyr``, ``mag``; None
    left out), refused where the format fixes them.

    Raises
    ------
    FuzzynavError
        A unit for a format other than canonical and generic, or a time unit for a canonical
        log (its ``t`` is in seconds).
    """
    units = {k: v for k, v in (units or {}).items() if v is not None}
    if units and fmt not in ("canonical", "generic"):
        option = f"--{next(iter(units))}-unit".replace("--t-", "--time-")
        raise FuzzynavError(
            f"{path}: {option} applies to canonical and generic logs; a {fmt} log's units are "
            "fixed by its format"
        )
    if "t" in units and fmt == "canonical":
        raise FuzzynavError(
            f"{path}: --time-unit applies to generic logs (a canonical log's t is in seconds)"
        )
    return units


def read(
    path: str | os.PathLike[str],
    *,
    fmt: str = "auto",
    reference: str | os.PathLike[str] | None = None,
    can: str | os.PathLike[str] | None = None,
    mapping: str | os.PathLike[str] | None = None,
    mounting: str | None = None,
    topics: Topics | None = None,
    units: dict[str, str | None] | None = None,
    max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS,
    magnetometer: bool = True,
    trim: tuple[float, float] | None = None,
    ranges: SensorRanges | None = None,
    bridge_spikes: bool = False,
    check_axes: bool = True,
) -> SensorLog:
    """Read a log in any supported format, with the mounting applied.

    Parameters
    ----------
    path : path-like
        The log (file or directory).
    fmt : str
        One of :data:`FORMATS`; ``"auto"`` detects it (:func:`detect_format`).
    reference : path-like, optional
        A canonical reference table (canonical and generic logs), or a CAN file for ``sensorlog``.
    can : path-like, optional
        The vehicle's CAN-bus CSV (``sensorlog``): its speed becomes ``speed_reference``.
    mapping : path-like, optional
        The TOML column mapping (``generic``).
    mounting : str, optional
        Sensor axes → body FRD, ``"x=-z,y=y,z=x"`` or ``"roll,pitch,yaw"`` (deg). For
        ``sensorlog`` it replaces the reader's phone mounting, for ``rosbag`` the bag's transform
        or estimate (applied to the IMU's axes after REP-103 → FRD); for the others it is applied
        after reading.
    topics : Topics, optional
        ROS topics to read instead of the automatic choice (``rosbag``).
    units : dict, optional
        ``t``, ``acc``, ``gyr``, ``mag`` units of the file's columns (canonical and generic logs;
        the other formats fix their own units, and giving one is an error).
    max_gap_periods : float or None
        Largest time step allowed, in sample periods (None: any).
    magnetometer : bool
        False leaves the magnetometer out (a dead or unwanted sensor).
    trim : (float, float), optional
        Keep the samples from ``trim[0]`` to ``trim[1]`` seconds after the first.
    ranges : SensorRanges, optional
        The sensors' full scales; samples beyond them are spikes (default: 16 g, 2000 °/s,
        5000 µT).
    bridge_spikes : bool
        Bridge isolated spikes by interpolation (and say so) instead of refusing the log.
    check_axes : bool
        Refuse a log whose gyro and accelerometer disagree on which way is down
        (:func:`fuzzynav.readers.generic.check_axes_agree`); off only for a log whose mounting is
        still to be estimated (``--mounting auto``), which is checked after.
    """
    from fuzzynav.mounting import apply_mounting, parse_mounting

    path = Path(path)
    if fmt not in FORMATS:
        raise FuzzynavError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}")
    if fmt == "auto":
        fmt = "generic" if mapping is not None else detect_format(path)
    units = given_units(path, fmt, units)
    given = {
        "--can": (can is not None, ("sensorlog",)),
        "--reference": (reference is not None, ("canonical", "generic", "sensorlog")),
        "--imu-topic and the other topics": (
            topics is not None and any(vars(topics).values()),
            ("rosbag",),
        ),
    }
    for option, (present, formats) in given.items():
        if present and fmt not in formats:
            raise FuzzynavError(
                f"{path}: {option} applies to {' and '.join(formats)} logs, not to this {fmt} log"
            )
    checks = InputChecks(
        max_gap_periods=max_gap_periods,
        magnetometer=magnetometer,
        ranges=ranges or SensorRanges(),
        bridge_spikes=bridge_spikes,
    )
    if fmt == "rosbag":
        from fuzzynav.readers.rosbag import read_rosbag

        log = read_rosbag(path, topics=topics, mounting=mounting, checks=checks)
        mounting = None  # replaces the bag's transform or estimate rather than adding to it
    elif fmt == "comma2k19":
        from fuzzynav.readers.comma2k19 import read_comma2k19

        log = read_comma2k19(path, checks=checks)
    elif fmt == "kitti":
        from fuzzynav.readers.kitti import read_kitti

        log = read_kitti(path, checks=checks)
    elif fmt in ("sensorlogger", "phyphox"):
        from fuzzynav.readers.android import read_phyphox, read_sensorlogger

        reader = read_sensorlogger if fmt == "sensorlogger" else read_phyphox
        log = reader(path, mounting=mounting, checks=checks)
        mounting = None  # the phone's axes as the user gives them, not added to the default
    elif fmt == "nuance":
        from fuzzynav.readers.nuance import read_nuance

        log = read_nuance(path, checks=checks)
    elif fmt == "sensorlog":
        from fuzzynav.readers.ios_sensorlog import read_sensorlog

        log = read_sensorlog(
            path,
            can=can or reference,
            **({"mounting": mounting} if mounting else {}),
            checks=checks,
        )
        mounting = None  # replaces the phone's default mounting rather than adding to it
    elif fmt == "generic":
        from fuzzynav.readers.generic import read_generic

        if mapping is None:
            raise FuzzynavError(f"{path}: the generic format needs a mapping file (--mapping)")
        log = read_generic(path, mapping, reference=reference, units=units, checks=checks)
    else:
        from fuzzynav.tables import read_log

        log = read_log(
            path,
            reference=reference,
            acc_unit=units.get("acc"),
            gyr_unit=units.get("gyr"),
            mag_unit=units.get("mag"),
            checks=checks,
        )
    if mounting is not None:
        log = apply_mounting(log, parse_mounting(mounting))
    if trim is not None:
        log = log.between(*trim)
    if check_axes:
        from fuzzynav.readers.generic import check_axes_agree

        check_axes_agree(log, str(path))
    return log
