"""Checks at the edge: every table is validated once, when it enters the library.

Each failed check raises :class:`~fuzzynav.errors.LogFormatError` with a one-line message naming
the source, the line (for files) or row (in memory), the column, and the fix.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, IMU_REQUIRED, MAG_COLUMNS
from fuzzynav.errors import LogFormatError

#: A gap is a time step longer than this many median sample periods (``max_gap_periods``).
DEFAULT_MAX_GAP_PERIODS = 5.0

# Unit plausibility limits (see docs/data.md). Specific force of a land vehicle has a median
# magnitude close to g; a gyro reading above these is not a land vehicle's rate in rad/s.
_ACC_MEDIAN_RANGE = (7.0, 13.0)  # m/s²: plausible median |f| of a drive
_ACC_IN_G_RANGE = (0.7, 1.3)  # the same figure if the file is in g
_GYR_REST_MAX = 0.2  # rad/s: no MEMS gyro has a bias this large (11 °/s)
_GYR_P99_MAX = 6.0  # rad/s: a land vehicle never turns at 340 °/s
_MAG_GAUSS_MAX = 2.0  # µT: a median field below this is a file in gauss (Earth: 0.25-0.65 G)
_MAG_TESLA_MAX = 0.01  # µT: ... and below this one in tesla (Earth: 2.5e-5 to 6.5e-5 T)
_MAG_NT_MIN = 20_000.0  # µT: a median field above this is a file in nT (Earth: 25,000-65,000 nT)


@dataclass(frozen=True)
class Origin:
    """Where a table came from, so messages can point at a line of a file or a row in memory.

    Parameters
    ----------
    name : str
        File path or a short description such as ``"SensorLog.imu"``.
    first_line : int or None
        File line number of the first data row (2 for a CSV with one header line); ``None`` for
        tables without lines (Parquet, in-memory), which are then addressed by 0-based row.
    first_row : int
        The 0-based row of the table's first row in the whole file (a chunk of a file read in
        parts starts further on).
    """

    name: str
    first_line: int | None = None
    first_row: int = 0

    def at(self, row: int) -> str:
        """Human-readable location of data row ``row`` (0-based, within the table)."""
        if self.first_line is None:
            return f"row {self.first_row + row}"
        return f"line {self.first_line + self.first_row + row}"


def require_columns(
    frame: pd.DataFrame, required: Sequence[str], origin: Origin, *, what: str
) -> None:
    """Fail on the first missing required column, suggesting a near miss among the columns found."""
    present = [str(c) for c in frame.columns]
    for name in required:
        if name in present:
            continue
        lowered = {c.strip().lower(): c for c in present}
        close = difflib.get_close_matches(name, list(lowered), n=1, cutoff=0.6)
        hint = f"rename column {lowered[close[0]]!r} to {name!r}" if close else f"add {name!r}"
        raise LogFormatError(
            f"{origin.name}: {what} column {name!r} is missing "
            f"(found: {', '.join(present) or 'none'}); "
            f"{hint} (canonical columns: {', '.join(required)})"
        )


def require_numeric_finite(frame: pd.DataFrame, columns: Sequence[str], origin: Origin) -> None:
    """Fail on the first non-numeric, NaN or infinite value in ``columns``."""
    for name in columns:
        raw = frame[name]
        values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if not bad.any():
            continue
        row = int(np.flatnonzero(bad)[0])
        cell = raw.iloc[row]
        kind = "empty or NaN" if pd.isna(cell) else f"not a finite number ({cell!r})"
        raise LogFormatError(
            f"{origin.name}: {origin.at(row)}, column {name!r} is {kind}"
            f"{_count_others(int(bad.sum()))}; remove or fill those rows"
        )


def _count_others(total: int) -> str:
    return f" ({total - 1} more rows like it)" if total > 1 else ""


def require_increasing_time(
    t: np.ndarray,
    origin: Origin,
    *,
    max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS,
    column: str = "t",
) -> None:
    """Fail unless ``t`` is strictly increasing and, when ``max_gap_periods`` is set, without gaps.

    Parameters
    ----------
    t : ndarray
        Timestamps (s).
    origin : Origin
        Source of the table, for messages.
    max_gap_periods : float or None
        Largest allowed step, in median sample periods; ``None`` disables the gap check.
    """
    if t.size < 2:
        raise LogFormatError(
            f"{origin.name}: only {t.size} data row(s); a log needs at least 2 samples"
        )
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        k = int(bad[0])
        what = "repeats" if dt[k] == 0.0 else "goes back from"
        raise LogFormatError(
            f"{origin.name}: {origin.at(k + 1)}, column {column!r}: t={t[k + 1]:.6f} s {what} "
            f"the previous row's t={t[k]:.6f} s{_count_others(bad.size)}; "
            f"sort the rows by {column!r} and drop duplicate timestamps"
        )
    if max_gap_periods is None:
        return
    period = float(np.median(dt))
    gaps = np.flatnonzero(dt > max_gap_periods * period)
    if gaps.size:
        shown = ", ".join(
            f"{dt[k]:.3f} s after t={t[k]:.3f} s ({origin.at(int(k) + 1)})" for k in gaps[:3]
        )
        more = f" and {gaps.size - 3} more" if gaps.size > 3 else ""
        raise LogFormatError(
            f"{origin.name}: {gaps.size} gap(s) longer than {max_gap_periods:g} sample periods "
            f"({max_gap_periods * period:.3f} s): {shown}{more}; split the log at the gaps or "
            f"raise max_gap_periods (CLI: --max-gap)"
        )


def _looks_like(
    origin: Origin, columns: Sequence[str], observed: str, unit: str, option: str
) -> LogFormatError:
    flag = "--" + option.replace("_", "-")
    return LogFormatError(
        f"{origin.name}: columns {'/'.join(columns)}: {observed} looks like {unit}; "
        f"convert with {option}='{unit}' (CLI: {flag} {unit})"
    )


def check_imu_units(
    t: np.ndarray, acc: np.ndarray, gyr: np.ndarray, mag: np.ndarray | None, origin: Origin
) -> None:
    """Fail when the accelerometer is plainly in g, the gyro plainly in deg/s, or the magnetometer
    plainly in tesla, gauss or nT, or dead (judged from magnitudes; see docs/data.md).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Timestamps (s).
    acc, gyr : ndarray, shape (n, 3)
        Specific force (expected m/s²) and body rate (expected rad/s).
    mag : ndarray, shape (n, 3) or None
        Magnetic field (expected µT).
    """
    median = float(np.median(np.linalg.norm(acc, axis=1)))
    if _ACC_IN_G_RANGE[0] <= median <= _ACC_IN_G_RANGE[1]:
        raise _looks_like(origin, ACC_COLUMNS, f"median magnitude {median:.3f}", "g", "acc_unit")
    if not _ACC_MEDIAN_RANGE[0] <= median <= _ACC_MEDIAN_RANGE[1]:
        hint = (
            "gravity seems removed (a 'user acceleration'); "
            "fuzzynav needs specific force with gravity"
            if median < 2.0
            else "check the accelerometer's unit"
        )
        raise LogFormatError(
            f"{origin.name}: columns {'/'.join(ACC_COLUMNS)}: median magnitude "
            f"{median:.3f} m/s² is not near g (9.81 m/s²); {hint}"
        )
    gyr_norm = np.linalg.norm(gyr, axis=1)
    rest = _rest_mask(t, acc)
    if rest.any():
        # the quietest tenth: a quiet car circling at a constant rate also looks still to the
        # accelerometer, and may fill most of the still-looking windows
        at_rest = float(np.percentile(gyr_norm[rest], 10.0))
        if at_rest > _GYR_REST_MAX:
            observed = f"magnitude at rest {at_rest:.3f}, far above any MEMS gyro bias,"
            raise _looks_like(origin, GYR_COLUMNS, observed, "deg/s", "gyr_unit")
    p99 = float(np.percentile(gyr_norm, 99.0))
    if p99 > _GYR_P99_MAX:
        observed = f"99th-percentile magnitude {p99:.2f}, no land vehicle's rate in rad/s,"
        raise _looks_like(origin, GYR_COLUMNS, observed, "deg/s", "gyr_unit")
    if mag is not None:
        field = float(np.median(np.linalg.norm(mag, axis=1)))
        if float(np.max(np.abs(mag))) == 0.0:
            raise LogFormatError(
                f"{origin.name}: columns {'/'.join(MAG_COLUMNS)}: the field is 0 on every "
                "sample: a dead or absent magnetometer; leave it out (CLI: --no-mag)"
            )
        if field < _MAG_TESLA_MAX:
            observed = f"median magnitude {field:.3g} (Earth: 25-65 µT)"
            raise _looks_like(origin, MAG_COLUMNS, observed, "T", "mag_unit")
        if field < _MAG_GAUSS_MAX:
            observed = f"median magnitude {field:.3f} (Earth: 25-65 µT)"
            raise _looks_like(origin, MAG_COLUMNS, observed, "gauss", "mag_unit")
        if field > _MAG_NT_MIN:
            observed = f"median magnitude {field:.0f} (Earth: 25-65 µT)"
            raise _looks_like(origin, MAG_COLUMNS, observed, "nT", "mag_unit")


def _rest_mask(t: np.ndarray, acc: np.ndarray, window_s: float = 1.0) -> np.ndarray:
    """Samples in 1-s windows whose accelerometer std is below 0.1 m/s² on every axis."""
    index = np.floor((t - t[0]) / window_s).astype(np.int64)
    frame = pd.DataFrame(acc, columns=list("xyz"))
    std = frame.groupby(index).transform("std").to_numpy()
    counts = np.bincount(index)[index]
    return (counts >= 3) & np.all(std < 0.1, axis=1)


#: Consecutive samples beyond a sensor's range that ``--bridge-spikes`` still bridges.
MAX_SPIKE_SAMPLES = 3
_RANGE_GROUPS = (
    ("acc", "accelerometer", ACC_COLUMNS, "m/s²"),
    ("gyr", "gyro", GYR_COLUMNS, "rad/s"),
    ("mag", "magnetometer", MAG_COLUMNS, "µT"),
)


def screen_spikes(
    frame: pd.DataFrame, origin: Origin, ranges, *, bridge: bool
) -> tuple[pd.DataFrame, str]:
    """Refuse samples beyond a sensor's full scale (``ranges.acc``, ``.gyr``, ``.mag``), or, with
    ``bridge``, replace isolated ones (up to :data:`MAX_SPIKE_SAMPLES` in a row) by linear
    interpolation in time between their neighbours; return the table and what was bridged.

    ``frame`` is a table :func:`validate_imu_frame` returned: float columns, finite, ``t``
    increasing (its unit checks come first: a file in nT or deg/s is not a file of spikes).

    Raises
    ------
    LogFormatError
        A sample beyond range (without ``bridge``), or a run too long to be a spike.
    """
    bridged, out, first = 0, frame, None
    for key, sensor, columns, unit in _RANGE_GROUPS:
        present = [c for c in columns if c in frame.columns]
        if not present:
            continue
        limit = float(getattr(ranges, key))
        values = frame[present].to_numpy(dtype=float)
        beyond = np.abs(values) > limit
        rows = np.flatnonzero(beyond.any(axis=1))
        if rows.size == 0:
            continue
        row = int(rows[0])
        column = present[int(np.argmax(beyond[row]))]
        option = f"--{key}-range" if key != "mag" else "--no-mag"
        if not bridge:
            others = f" ({rows.size} samples in all)" if rows.size > 1 else ""
            value = values[row, present.index(column)]
            raise LogFormatError(
                f"{origin.name}: {origin.at(row)}, column {column!r}: {value:g} "
                f"{unit} is beyond the {sensor}'s ±{limit:g} {unit}, a spike{others}; give "
                f"--bridge-spikes to replace isolated ones by their neighbours, or {option} if "
                "the sensor measures more"
            )
        runs = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
        longest = max(runs, key=len)
        t = frame["t"].to_numpy(dtype=float)
        if len(longest) > MAX_SPIKE_SAMPLES:
            raise LogFormatError(
                f"{origin.name}: {origin.at(int(longest[0]))}: {len(longest)} samples in a row "
                f"beyond the {sensor}'s ±{limit:g} {unit}: not a spike to bridge; cut them out "
                f"(--trim) or check the sensor"
            )
        good = ~beyond.any(axis=1)
        if out is frame:
            out = frame.copy()
        for k, name in enumerate(present):
            column_values = values[:, k].copy()
            column_values[~good] = np.interp(t[~good], t[good], values[good, k])
            out[name] = column_values
        bridged += rows.size
        first = row if first is None else min(first, row)
    note = (
        f"{bridged} spike sample(s) beyond the sensors' range bridged by interpolation (first at "
        f"{origin.at(first)})"
        if bridged
        else ""
    )
    return out, note


def validate_imu_frame(
    frame: pd.DataFrame, origin: Origin, *, max_gap_periods: float | None, check_units: bool
) -> pd.DataFrame:
    """Validate a canonical IMU table and return it as float64 columns in canonical order.

    The magnetometer columns are optional but must come as a complete triple.
    """
    if len(frame) == 0:
        raise LogFormatError(
            f"{origin.name}: no data rows; expected a header line '{','.join(IMU_REQUIRED)}"
            f"[,{','.join(MAG_COLUMNS)}]' followed by samples"
        )
    require_columns(frame, IMU_REQUIRED, origin, what="IMU")
    present_mag = [c for c in MAG_COLUMNS if c in frame.columns]
    if present_mag and len(present_mag) < 3:
        require_columns(frame, MAG_COLUMNS, origin, what="magnetometer")
    columns = [*IMU_REQUIRED, *present_mag]
    require_numeric_finite(frame, columns, origin)
    out = pd.DataFrame({c: pd.to_numeric(frame[c]).to_numpy(dtype=float) for c in columns})
    t = out["t"].to_numpy()
    require_increasing_time(t, origin, max_gap_periods=max_gap_periods)
    if check_units:
        mag = out[list(MAG_COLUMNS)].to_numpy() if present_mag else None
        check_imu_units(
            t, out[list(ACC_COLUMNS)].to_numpy(), out[list(GYR_COLUMNS)].to_numpy(), mag, origin
        )
    return out


def validate_reference_frame(frame: pd.DataFrame, origin: Origin) -> pd.DataFrame:
    """Validate a canonical reference table (GNSS): ``t`` and ``lat lon`` and/or ``north east``.

    Optional columns: ``alt`` (m), ``speed`` (m/s, ≥ 0), ``course`` (rad). Gaps are allowed: GNSS
    outages are real and the evaluation handles them.
    """
    if len(frame) == 0:
        raise LogFormatError(f"{origin.name}: no data rows; expected a header 't,lat,lon,...'")
    require_columns(frame, ["t"], origin, what="reference")
    has_geo = {"lat", "lon"} <= set(frame.columns)
    has_ne = {"north", "east"} <= set(frame.columns)
    if not (has_geo or has_ne):
        require_columns(frame, ["t", "lat", "lon"], origin, what="reference position")
    optional = [c for c in ("alt", "speed", "course") if c in frame.columns]
    columns = ["t", *(["lat", "lon"] if has_geo else []), *(["north", "east"] if has_ne else [])]
    columns += optional
    require_numeric_finite(frame, columns, origin)
    out = pd.DataFrame({c: pd.to_numeric(frame[c]).to_numpy(dtype=float) for c in columns})
    require_increasing_time(out["t"].to_numpy(), origin, max_gap_periods=None)
    if has_geo:
        _require_range(out, "lat", -90.0, 90.0, origin, "degrees of latitude (WGS84)")
        _require_range(out, "lon", -180.0, 180.0, origin, "degrees of longitude (WGS84)")
    if "speed" in out:
        _require_range(out, "speed", 0.0, np.inf, origin, "a non-negative speed in m/s")
    if "course" in out:
        _require_range(
            out,
            "course",
            -2 * np.pi - 1e-9,
            2 * np.pi + 1e-9,
            origin,
            "radians (a course in degrees must be converted: multiply by π/180)",
        )
    return out


def validate_speed_frame(frame: pd.DataFrame, origin: Origin) -> pd.DataFrame:
    """Validate a speed reference (``t speed``, s and m/s ≥ 0), e.g. a vehicle's CAN speed."""
    if len(frame) == 0:
        raise LogFormatError(f"{origin.name}: no data rows; expected a header 't,speed'")
    require_columns(frame, ["t", "speed"], origin, what="speed reference")
    require_numeric_finite(frame, ["t", "speed"], origin)
    out = pd.DataFrame({c: pd.to_numeric(frame[c]).to_numpy(dtype=float) for c in ("t", "speed")})
    require_increasing_time(out["t"].to_numpy(), origin, max_gap_periods=None)
    _require_range(out, "speed", 0.0, np.inf, origin, "a non-negative speed in m/s")
    return out


def _require_range(
    frame: pd.DataFrame, column: str, lo: float, hi: float, origin: Origin, meaning: str
) -> None:
    values = frame[column].to_numpy()
    bad = np.flatnonzero((values < lo) | (values > hi))
    if bad.size:
        row = int(bad[0])
        raise LogFormatError(
            f"{origin.name}: {origin.at(row)}, column {column!r}: {values[row]:g} is out of range; "
            f"expected {meaning}{_count_others(bad.size)}"
        )


def require_overlap(t_ref: np.ndarray, t: np.ndarray, origin: Origin) -> None:
    """A reference with no time inside the log's is another drive's (or another clock's)."""
    if ((t_ref >= t[0]) & (t_ref <= t[-1])).sum() == 0:
        raise LogFormatError(
            f"{origin.name}: its times ({t_ref[0]:.1f}-{t_ref[-1]:.1f} s) do not overlap the "
            f"log's ({t[0]:.1f}-{t[-1]:.1f} s); is it the same drive, on the same clock?"
        )
