"""Segment tables: what a simulated drive does, one manoeuvre per row.

A scenario is an ordered table of segments. Each segment changes one thing smoothly (speed,
heading, road grade or bank) or holds the vehicle still. Users write their own tables in TOML
(``[scenario]`` settings plus ``[[segment]]`` rows) or CSV (one row per segment, columns named
as the :class:`Segment` fields); :func:`scenario_to_toml` writes the same format back.
"""

from __future__ import annotations

import csv
import datetime as _dt
import difflib
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from fuzzynav.errors import ScenarioError
from fuzzynav.sensorlog import Place
from fuzzynav.tomlfile import read_toml

#: Segment kinds and what each one does.
SEGMENT_KINDS: dict[str, str] = {
    "stop": "stand still for `duration` s; `engine` 'idle' (default, vibrating) or 'off'",
    "accelerate": "speed up to `speed` m/s with peak acceleration `accel` m/s² (default 1.5),"
    " built up over `ramp` s (default 1)",
    "cruise": "hold speed and heading for `duration` s or `distance` m",
    "brake": "slow down to `speed` m/s (default 0) with peak deceleration `accel` m/s² (default 2),"
    " built up over `ramp` s (default 1)",
    "turn": "turn `direction` left/right by `angle` deg (default 90) with minimum radius `radius` m"
    " (default 15) or over `duration` s; optional peak `bank` deg of a banked curve; with `ramp` s"
    " the yaw rate builds up over `ramp` s and then holds (circling at a constant radius)",
    "spin": "turn in place (skid-steer vehicles only) `direction` left/right by `angle` deg"
    " (default 90) over `duration` s (default: a peak rate of 45 deg/s)",
    "lane_change": "move sideways by `width` m (default 3.5) to `direction` over `duration` s"
    " (default 5)",
    "grade": "climb/descend: change the road grade to `grade` % over `distance` m or `duration` s",
    "bank": "change the road's bank (cross slope) to `bank` deg over `distance` m or `duration` s",
}

#: Tables of a simulator's ``scenario.toml`` that describe a run, ignored when reading it back as
#: a segment table (so ``--segments OUT/scenario.toml`` reproduces the drive).
SIMULATION_OUTPUT_TABLES = (
    "simulation",
    "earth_field",
    "grade",
    "installation",
    "vehicle",
    "run",
    "disturbance",
    "vibration",
    "gnss",
)

_DEFAULT_PLACE = Place(lat_deg=51.0794, lon_deg=-114.1337, alt_m=1110.0)  # U of Calgary lots
_DEFAULT_DATE = _dt.date(2026, 6, 15)


@dataclass(frozen=True)
class Segment:
    """One row of a segment table; unused fields stay ``None``.

    Parameters
    ----------
    kind : str
        One of :data:`SEGMENT_KINDS`.
    duration : float, optional
        Length of the segment (s).
    speed : float, optional
        Target speed (m/s) of ``accelerate``/``brake``.
    accel : float, optional
        Peak acceleration or deceleration magnitude (m/s²) of ``accelerate``/``brake``.
    distance : float, optional
        Length travelled (m) of ``cruise``/``grade``/``bank``.
    direction : {"left", "right"}, optional
        Side of a ``turn`` or ``lane_change``.
    angle : float, optional
        Heading change magnitude (deg) of a ``turn``.
    radius : float, optional
        Minimum turn radius (m), reached mid-turn.
    grade : float, optional
        Target road grade (%, positive uphill) of a ``grade`` segment.
    bank : float, optional
        Target road bank (deg, positive right side down) of a ``bank`` segment, or the peak bank
        magnitude (deg) of a banked ``turn`` (the low side is inside the turn).
    width : float, optional
        Lateral offset (m) of a ``lane_change``.
    engine : {"idle", "off"}, optional
        Engine state during a ``stop`` (``idle`` vibrates, ``off`` is still).
    roughness : float, optional
        Road roughness multiplier of the driving vibration from this segment on (1 = the real
        reference drive, 0.6 = smooth highway, 2 = rough gravel).
    ramp : float, optional
        Time (s) an ``accelerate``/``brake`` takes to build up (and ease off) its acceleration
        (default 1 s); the jerk peaks at 15/8 · accel / ramp. On a ``turn``, the time the yaw
        rate takes to build up to a constant rate (a circle of radius ``radius``) and to ease off.
    """

    kind: str
    duration: float | None = None
    speed: float | None = None
    accel: float | None = None
    distance: float | None = None
    direction: str | None = None
    angle: float | None = None
    radius: float | None = None
    grade: float | None = None
    bank: float | None = None
    width: float | None = None
    engine: str | None = None
    roughness: float | None = None
    ramp: float | None = None


_FLOAT_FIELDS = tuple(
    f.name for f in fields(Segment) if f.name not in ("kind", "direction", "engine")
)
_FIELD_NAMES = tuple(f.name for f in fields(Segment))


@dataclass(frozen=True)
class Scenario:
    """A drive to simulate: its segments and where/when it happens.

    Parameters
    ----------
    name : str
    description : str
    segments : tuple of Segment
    place : Place
        Start of the drive (WGS84); the navigation frame's origin.
    date : datetime.date
        Date of the drive, for the World Magnetic Model.
    initial_heading_deg : float
        Heading at the start (deg from true north, clockwise).
    roughness : float
        Road roughness at the start (see :class:`Segment`).
    disturbances_per_hour : float
        Mean rate of transient magnetic disturbances (power lines, passing trucks) (1/h).
    initial_speed : float
        Forward speed at the start (m/s); above 0, the log begins while driving.
    vehicle : str
        The vehicle profile the drive is written for (:data:`fuzzynav.sim.vehicles.VEHICLES`);
        a simulation may drive another.
    """

    name: str
    segments: tuple[Segment, ...]
    description: str = ""
    place: Place = _DEFAULT_PLACE
    date: _dt.date = _DEFAULT_DATE
    initial_heading_deg: float = 0.0
    roughness: float = 1.0
    disturbances_per_hour: float = 6.0
    initial_speed: float = 0.0
    vehicle: str = "compact"


_SCENARIO_KEYS = (
    "name",
    "description",
    "place",
    "date",
    "initial_heading_deg",
    "roughness",
    "disturbances_per_hour",
    "initial_speed",
    "vehicle",
)


def _unknown(key: str, known: tuple[str, ...], where: str) -> ScenarioError:
    close = difflib.get_close_matches(key, known, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known keys: {', '.join(known)}"
    return ScenarioError(f"{where}: unknown key {key!r}; {hint}")


def make_segment(row: dict[str, Any], where: str) -> Segment:
    """A :class:`Segment` from a mapping (a TOML table or a CSV row), checking keys and types."""
    values: dict[str, Any] = {}
    for key, value in row.items():
        key = str(key).strip()
        if value is None or (isinstance(value, str) and value.strip() == ""):
            continue
        if key not in _FIELD_NAMES:
            raise _unknown(key, _FIELD_NAMES, where)
        if key in _FLOAT_FIELDS:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ScenarioError(f"{where}: {key} = {value!r} is not a number") from None
            if not math.isfinite(value):
                raise ScenarioError(f"{where}: {key} = {value!r} is not finite")
        else:
            value = str(value).strip()
        values[key] = value
    kind = values.get("kind")
    if kind is None:
        raise ScenarioError(f"{where}: missing 'kind' (one of {', '.join(SEGMENT_KINDS)})")
    if kind not in SEGMENT_KINDS:
        close = difflib.get_close_matches(kind, list(SEGMENT_KINDS), n=1)
        hint = f"did you mean {close[0]!r}?" if close else f"use one of {', '.join(SEGMENT_KINDS)}"
        raise ScenarioError(f"{where}: unknown kind {kind!r}; {hint}")
    return Segment(**values)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read a user's segment table from TOML or CSV.

    TOML: an optional ``[scenario]`` table (``name``, ``description``, ``place = {lat_deg, lon_deg,
    alt_m}``, ``date``, ``initial_heading_deg``, ``initial_speed``, ``roughness``,
    ``disturbances_per_hour``, ``vehicle``) and
    ``[[segment]]`` rows. CSV: a header naming :class:`Segment` fields, one row per segment; the
    scenario settings take their defaults (Calgary, 2026-06-15).
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".toml":
        data = read_toml(path, "file", ScenarioError)
        for key in data:
            if key not in ("scenario", "segment", *SIMULATION_OUTPUT_TABLES):
                raise _unknown(key, ("scenario", "segment"), str(path))
        rows = data.get("segment", [])
        settings = data.get("scenario", {})
    elif suffix == ".csv":
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
        settings = {"name": path.stem}
    else:
        raise ScenarioError(f"{path}: segment tables are .toml or .csv files")
    if not rows:
        raise ScenarioError(f"{path}: no segments; add [[segment]] tables (TOML) or rows (CSV)")
    line0 = 2 if suffix == ".csv" else None
    segments = tuple(
        make_segment(row, f"{path}: " + (f"line {line0 + i}" if line0 else f"segment {i + 1}"))
        for i, row in enumerate(rows)
    )
    return _scenario_from_settings(settings, segments, str(path), default_name=path.stem)


def _scenario_from_settings(
    settings: dict[str, Any], segments: tuple[Segment, ...], where: str, *, default_name: str
) -> Scenario:
    for key in settings:
        if key not in _SCENARIO_KEYS:
            raise _unknown(key, _SCENARIO_KEYS, f"{where}: [scenario]")
    kwargs: dict[str, Any] = {"name": str(settings.get("name", default_name))}
    if "description" in settings:
        kwargs["description"] = str(settings["description"])
    if "vehicle" in settings:
        kwargs["vehicle"] = str(settings["vehicle"])
    if "place" in settings:
        try:
            kwargs["place"] = Place(**settings["place"])
        except TypeError:
            raise ScenarioError(
                f"{where}: [scenario] place must be {{lat_deg, lon_deg, alt_m}}"
            ) from None
    if "date" in settings:
        date = settings["date"]
        try:
            kwargs["date"] = date if isinstance(date, _dt.date) else _dt.date.fromisoformat(date)
        except (TypeError, ValueError):
            raise ScenarioError(f"{where}: [scenario] date {date!r} is not YYYY-MM-DD") from None
    for key in ("initial_heading_deg", "roughness", "disturbances_per_hour", "initial_speed"):
        if key in settings:
            kwargs[key] = float(settings[key])
    return Scenario(segments=segments, **kwargs)


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """TOML-ready dictionary in the format :func:`load_scenario` reads."""
    return {
        "scenario": {
            "name": scenario.name,
            "description": scenario.description,
            "place": asdict(scenario.place),
            "date": scenario.date,
            "initial_heading_deg": scenario.initial_heading_deg,
            "roughness": scenario.roughness,
            "disturbances_per_hour": scenario.disturbances_per_hour,
            "initial_speed": scenario.initial_speed,
            "vehicle": scenario.vehicle,
        },
        "segment": [
            {k: v for k, v in asdict(seg).items() if v is not None} for seg in scenario.segments
        ],
    }
