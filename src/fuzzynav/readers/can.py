"""The vehicle's CAN-bus CSV beside a SensorLog export: its speed as a reference.

Columns ``Time`` (wall clock) and ``Speed (MPH)``; ``Latitude / Y Position (Degrees)`` and
``Longitude / X Position (Degrees)`` when present. What the reader does:

* time on the phone's clock through the shared wall clock;
* **standstills**: the logger records the speed when it changes and its export interpolates
  linearly between the recorded values. A car at rest sends no change until it moves off, so the
  export ramps from 0 at the stop to the first reading after it: on the cloudpose drive from 0 to
  0.28-0.56 m/s over 18-45 s, while the logger's own position, the phone's GNSS speed (0.00 m/s)
  and its accelerometers say the car stood still. Such a ramp (exactly linear for ≥ 2 s from a
  0 reading, over which the logger's position moved less than half the distance the ramp
  implies) is held at 0 until one update interval (1 s, the spacing of the recorded values while
  the car moves) before the first reading after it, and ramps to it over that interval;
* **lag**: a CAN speed is a filtered wheel speed and lags. With ``lag="auto"`` the lag is the shift
  that best correlates the CAN speed's rate with the phone's forward specific force (±2 s), and
  the CAN times are moved back by it (0.30 s on the cloudpose drive, correlation 0.94).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from fuzzynav.errors import LogFormatError
from fuzzynav.tables import read_table
from fuzzynav.validation import require_columns, require_numeric_finite

MPH = 0.44704  # m/s
_LAT = "Latitude / Y Position (Degrees)"
_LON = "Longitude / X Position (Degrees)"
_ROUNDING_MPH = 0.001  # the export's speed resolution
_MIN_RAMP_S = 2.0
_UPDATE_S = 1.0


def wall_seconds(wall: pd.Series) -> np.ndarray:
    """Naive wall-clock timestamps as seconds since 1970 (reading the clock as UTC)."""
    stamps = pd.to_datetime(wall, errors="coerce")
    return ((stamps - pd.Timestamp("1970-01-01")) / pd.Timedelta(seconds=1)).to_numpy(dtype=float)


def read_can_speed(
    path: Path,
    wall0: float,
    wall_to_t: float,
    t: np.ndarray,
    forward_force: np.ndarray,
    lag: float | str = "auto",
) -> tuple[pd.DataFrame, str]:
    """The CAN speed (m/s) on the phone's clock ``t`` (s) and a note of what was done to it.

    ``wall0`` is the phone's first wall-clock time (s since 1970) and ``wall_to_t`` the offset
    from wall clock to ``t``; ``forward_force`` (m/s², body x) finds the lag when it is "auto".
    """
    frame, origin = read_table(path)
    require_columns(frame, ["Time", "Speed (MPH)"], origin, what="CAN")
    if len(frame) < 2:
        raise LogFormatError(
            f"{path}: the CAN file has {len(frame)} data rows; a speed needs 2 or more"
        )
    require_numeric_finite(frame, ["Speed (MPH)"], origin)
    wall = wall_seconds(frame["Time"])
    if not np.isfinite(wall).all():
        row = int(np.flatnonzero(~np.isfinite(wall))[0])
        raise LogFormatError(f"{path}: {origin.at(row)}, column 'Time' is not a date and time")
    can_t = wall - wall0 + wall_to_t
    if can_t.max() <= t[0] or can_t.min() >= t[-1]:
        clock = [pd.Timestamp(w, unit="s").strftime("%Y-%m-%d %H:%M:%S") for w in wall[[0, -1]]]
        start = pd.Timestamp(wall0 - wall_to_t + t[0], unit="s").strftime("%Y-%m-%d %H:%M:%S")
        raise LogFormatError(
            f"{path}: the CAN times ({clock[0]} to {clock[1]}) do not overlap the log "
            f"({start} + {t[-1] - t[0]:.0f} s); is it the same drive?"
        )
    keep = np.concatenate([[True], np.diff(can_t) > 0])
    mph = frame["Speed (MPH)"].to_numpy(dtype=float)[keep]
    can_t = can_t[keep]
    position = None
    if _LAT in frame.columns and _LON in frame.columns:  # evidence only: gaps are no error
        position = frame[[_LAT, _LON]].apply(pd.to_numeric, errors="coerce").to_numpy()[keep]
    ramps = standstill_ramps(can_t, mph, position)
    for first, last in ramps:
        mph[first:last] = np.interp(
            can_t[first:last], [can_t[last] - _UPDATE_S, can_t[last]], [0.0, mph[last]], left=0.0
        )
    speed = pd.DataFrame({"t": can_t, "speed": mph * MPH})
    shift = can_lag(t, forward_force, speed) if lag == "auto" else float(lag)
    speed["t"] = speed["t"] - shift
    notes = [f"lag {shift:+.2f} s removed"]
    if ramps:
        durations = [can_t[b] - can_t[a] for a, b in ramps]
        notes.append(
            f"the export's ramps across {len(ramps)} standstills "
            f"({min(durations):.0f}-{max(durations):.0f} s) held at 0"
        )
    return speed, "; ".join(notes)


def standstill_ramps(
    t: np.ndarray, mph: np.ndarray, position: np.ndarray | None = None
) -> list[tuple[int, int]]:
    """Spans ``(first, last)`` where the export interpolated from a 0 reading to the next one.

    ``first`` is the 0 reading, ``last`` the first reading after the standstill; the samples in
    between lie on the straight line between them within the export's rounding for at least
    2 s. With ``position`` (lat, lon in degrees; NaN where the logger had none) the logger must
    also have moved less than half the distance the ramp implies, where it recorded a position
    at both ends.
    """
    spans = []
    starts = np.flatnonzero((mph[:-1] <= _ROUNDING_MPH / 2) & (mph[1:] > mph[:-1]))
    for first in starts:
        last = _longest_line(t, mph, int(first))
        if t[last] - t[first] < _MIN_RAMP_S:
            continue
        if position is not None and np.isfinite(position[[first, last]]).all():
            implied = 0.5 * (mph[first] + mph[last]) * MPH * (t[last] - t[first])
            if _moved(position[first], position[last]) >= 0.5 * implied:
                continue
        spans.append((int(first), int(last)))
    return spans


def _longest_line(t: np.ndarray, v: np.ndarray, first: int) -> int:
    """The last sample of the longest straight run from ``first`` (galloping, then bisection:
    a run that is straight to some sample is straight to every one before it)."""
    good, step = first + 1, 1
    while good + step < t.size and _linear(t, v, first, good + step):
        good, step = good + step, 2 * step
    bad = min(good + step, t.size)
    while bad - good > 1:
        middle = (good + bad) // 2
        if _linear(t, v, first, middle):
            good = middle
        else:
            bad = middle
    return good


def _linear(t: np.ndarray, v: np.ndarray, first: int, last: int) -> bool:
    span = slice(first, last + 1)
    line = v[first] + (v[last] - v[first]) * (t[span] - t[first]) / (t[last] - t[first])
    return bool(np.abs(line - v[span]).max() <= 1.5 * _ROUNDING_MPH)


def _moved(a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) between two lat/lon points (degrees), flat-earth over a few metres."""
    north = math.radians(b[0] - a[0]) * 6_371_000.0
    east = math.radians(b[1] - a[1]) * 6_371_000.0 * math.cos(math.radians(a[0]))
    return math.hypot(north, east)


def can_lag(t: np.ndarray, forward_force: np.ndarray, speed: pd.DataFrame) -> float:
    """Lag (s) of the CAN speed behind the IMU: the shift maximising the correlation of its rate
    with the forward specific force (both 1-s means), searched over ±2 s in 0.05-s steps."""
    step = 0.05
    grid = np.arange(t[0] + 3.0, t[-1] - 3.0, step)
    if grid.size < 100:
        return 0.0
    kernel = np.ones(round(1.0 / step)) / round(1.0 / step)
    force = np.convolve(np.interp(grid, t, forward_force), kernel, mode="same")
    lags = np.arange(-2.0, 2.0 + step / 2, step)
    scores = []
    for lag in lags:
        rate = np.gradient(np.interp(grid + lag, speed["t"], speed["speed"]), grid)
        scores.append(np.corrcoef(force, np.convolve(rate, kernel, mode="same"))[0, 1])
    return float(lags[int(np.nanargmax(scores))])
