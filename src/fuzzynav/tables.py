"""Reading and writing the canonical tables (CSV, and Parquet when pyarrow is installed).

A log on disk is a directory (or an ``imu.csv`` file) with ``imu.csv``, optionally
``reference.csv`` beside it, and optionally ``log.toml`` holding the metadata. Units are converted
to SI here, once; all writes are atomic.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tomli_w

from fuzzynav.atomic import atomic_path, write_text_atomic
from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS
from fuzzynav.errors import LogFormatError, first_line
from fuzzynav.sensorlog import IDENTITY_MOUNTING, InputChecks, LogMetadata, Place, SensorLog
from fuzzynav.tomlfile import read_toml
from fuzzynav.validation import DEFAULT_MAX_GAP_PERIODS, Origin

#: Accepted source units and their factor to SI (m/s², rad/s, µT).
UNIT_FACTORS: Mapping[str, Mapping[str, float]] = {
    "acc": {"m/s^2": 1.0, "m/s2": 1.0, "g": 9.80665},
    "gyr": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "mag": {
        "uT": 1.0,
        "µT": 1.0,
        "T": 1e6,
        "mT": 1e3,
        "nT": 1e-3,
        "gauss": 100.0,
        "G": 100.0,
        "mG": 0.1,
    },
}
_UNIT_COLUMNS = {"acc": ACC_COLUMNS, "gyr": GYR_COLUMNS, "mag": MAG_COLUMNS}
#: The units fuzzynav works and writes in.
SI_UNITS = {"acc": "m/s^2", "gyr": "rad/s", "mag": "uT"}

#: Float format of written CSV files: 10 significant digits, enough for t up to 10⁵ s at 10 µs.
CSV_FLOAT_FORMAT = "%.10g"
#: Times keep 1 µs whatever their size: a Unix epoch (1.7e9 s) needs 16 digits.
CSV_TIME_FORMAT = "%.6f"


def is_time_column(name: object) -> bool:
    """``t``, ``t_start``, ``t_s``...: the columns written with :data:`CSV_TIME_FORMAT`."""
    return str(name) == "t" or str(name).startswith("t_")


METADATA_FILE = "log.toml"


def read_table(path: str | os.PathLike[str]) -> tuple[pd.DataFrame, Origin]:
    """Read a CSV or Parquet table; return it with its :class:`Origin` for messages."""
    return next(_read_table(Path(path), None))


def read_table_parts(
    path: str | os.PathLike[str], rows: int
) -> Iterator[tuple[pd.DataFrame, Origin]]:
    """Read a CSV or Parquet table ``rows`` rows at a time; each part comes with the
    :class:`Origin` of its first row in the file, so messages name the file's line or row."""
    return _read_table(Path(path), rows)


def _read_table(path: Path, rows: int | None) -> Iterator[tuple[pd.DataFrame, Origin]]:
    if not path.is_file():
        raise LogFormatError(f"{path}: no such file")
    if path.suffix.lower() == ".parquet":
        pq = _parquet(path, "reading")
        try:
            if rows is None:
                yield pq.read_table(path).to_pandas(), Origin(str(path))
                return
            done = 0
            for batch in pq.ParquetFile(path).iter_batches(batch_size=rows):
                yield batch.to_pandas(), Origin(str(path), first_row=done)
                done += batch.num_rows
        except Exception as exc:  # pyarrow raises several types for corrupt files
            raise LogFormatError(f"{path}: not a readable Parquet file ({exc})") from None
        return
    if path.stat().st_size == 0:
        raise LogFormatError(f"{path}: the file is empty; expected a CSV header line and samples")
    layout = sniff_csv(path)
    try:
        parts = pd.read_csv(
            path,
            sep=layout.sep,
            skiprows=layout.skip,
            header=None if layout.names else 0,
            names=layout.names,
            skipinitialspace=True,
            chunksize=rows,
        )
        done = 0
        for frame in [parts] if rows is None else parts:
            frame.columns = [str(c).strip() for c in frame.columns]
            yield frame, Origin(str(path), first_line=layout.first_line, first_row=done)
            done += len(frame)
    except pd.errors.EmptyDataError:
        raise LogFormatError(
            f"{path}: the file has no CSV content; expected a header line and samples"
        ) from None
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise LogFormatError(f"{path}: not a readable CSV file ({first_line(exc)})") from None


@dataclass(frozen=True)
class CsvLayout:
    """How a text table is laid out: its separator, the lines before its data, and its header.

    ``names`` is set when the header is a comment line (``% Time dt accelX ...``, as KITTI and
    the Málaga dataset write it); ``first_line`` is the file line of the first data row.
    """

    sep: str
    skip: int
    names: list[str] | None
    first_line: int


#: Separators tried in order; whitespace is the fallback.
_SEPARATORS = (",", ";", "\t", "|")
_COMMENTS = ("#", "%", "//")


def sniff_csv(path: Path, *, lines: int = 50) -> CsvLayout:
    """The layout of a CSV, semicolon-, tab- or whitespace-separated file with optional comment
    lines (``#``, ``%``, ``//``) before its header; a header that is itself the last comment line
    is taken when the first line after the comments is numbers."""
    try:
        with path.open(encoding="utf-8-sig", errors="strict") as handle:
            head = [line.rstrip("\r\n") for _, line in zip(range(lines), handle, strict=False)]
    except UnicodeDecodeError:
        return CsvLayout(",", 0, None, 2)  # let pandas say what it cannot read
    comments = 0
    while comments < len(head) and (
        not head[comments].strip() or head[comments].lstrip().startswith(_COMMENTS)
    ):
        comments += 1
    body = [line for line in head[comments:] if line.strip()]
    if not body:
        return CsvLayout(",", comments, None, comments + 2)
    sep = _separator(body)
    first = _split(body[0], sep)
    numeric = all(_is_number(token) for token in first if token)
    if numeric and comments:
        header = head[comments - 1].lstrip()
        for mark in _COMMENTS:
            header = header.removeprefix(mark)
        names = _split(header.strip(), sep if sep != "," or "," in header else r"\s+")
        if len(names) == len(first):
            return CsvLayout(sep, comments, names, comments + 1)
    return CsvLayout(sep, comments, None, comments + 2)


def _separator(body: list[str]) -> str:
    """The separator the first line uses most (a ragged file keeps it, for pandas to report)."""
    counts = [(body[0].count(sep), sep) for sep in _SEPARATORS]
    count, sep = max(counts, key=lambda pair: pair[0])
    return sep if count > 0 else r"\s+"


def _split(line: str, sep: str) -> list[str]:
    import re

    if sep == r"\s+":
        return line.split()
    return [token.strip() for token in re.split(re.escape(sep), line)]


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _parquet(path: Path, verb: str) -> Any:
    """The ``pyarrow.parquet`` module, or a one-line error saying how to get it."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise LogFormatError(
            f"{path}: {verb} Parquet needs pyarrow; pip install 'fuzzynav[parquet]'"
        ) from None
    return pq


def write_table(frame: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write ``frame`` atomically as CSV or, for a ``.parquet`` path, Parquet."""
    with TableWriter(path) as writer:
        writer.write(frame)
    return Path(path)


#: Rows a numeric table is formatted in at a time (about 0.4 MB of text).
_FORMAT_ROWS = 2_000


class TableWriter:
    """A table written in parts, atomically: CSV, or Parquet for a ``.parquet`` path.

    Each :meth:`write` appends rows (the first also writes the header and fixes the columns);
    the file appears under its name only when the ``with`` block ends without an error, so a run
    that fails half-way leaves no half-written table. Times are written with
    :data:`CSV_TIME_FORMAT`, other numbers with :data:`CSV_FLOAT_FORMAT`.

    Examples
    --------
    >>> with TableWriter(directory / "estimates.csv") as out:  # doctest: +SKIP
    ...     for rows in chunks:
    ...         out.write(rows)
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.rows = 0
        self._columns: list[str] | None = None
        self._parquet = self.path.suffix.lower() == ".parquet"
        self._atomic: Any = None
        self._file: Any = None

    def __enter__(self) -> TableWriter:
        if self._parquet:
            _parquet(self.path, "writing")  # fail before anything is written
        self._atomic = atomic_path(self.path)
        tmp = self._atomic.__enter__()
        self._file = tmp if self._parquet else open(tmp, "w", encoding="utf-8", newline="")
        return self

    def __exit__(self, kind, value, traceback) -> None:
        try:
            if isinstance(self._file, Path):  # Parquet with nothing written: an empty table
                self._write_parquet(pd.DataFrame(columns=self._columns or []))
            self._file.close()
        finally:
            self._atomic.__exit__(kind, value, traceback)

    def write(self, frame: pd.DataFrame) -> None:
        """Append ``frame``'s rows (its columns must be the first part's)."""
        columns = [str(c) for c in frame.columns]
        first = self._columns is None
        if first:
            self._columns = columns
        elif columns != self._columns:
            raise ValueError(f"{self.path}: columns {columns} after {self._columns}")
        self.rows += len(frame)
        if self._parquet:
            self._write_parquet(frame)
        elif all(pd.api.types.is_numeric_dtype(dtype) for dtype in frame.dtypes):
            # one % over a block of rows: 1.5x np.savetxt (its same text), 4x pandas' to_csv
            line = ",".join(
                CSV_TIME_FORMAT if is_time_column(c) else CSV_FLOAT_FORMAT for c in frame
            )
            if first:
                self._file.write(",".join(columns) + "\n")
            for a in range(0, len(frame), _FORMAT_ROWS):  # a block at a time: no copy of all
                block = frame.iloc[a : a + _FORMAT_ROWS].to_numpy(dtype=float)
                self._file.write((line + "\n") * len(block) % tuple(block.ravel().tolist()))
        else:
            frame = frame.copy()
            for column in [c for c in frame.columns if is_time_column(c)]:
                if pd.api.types.is_float_dtype(frame[column]):
                    frame[column] = [
                        "" if v != v else CSV_TIME_FORMAT % v for v in frame[column].to_numpy()
                    ]
            frame.to_csv(
                self._file,
                index=False,
                header=first,
                float_format=CSV_FLOAT_FORMAT,
                lineterminator="\n",
            )

    def _write_parquet(self, frame: pd.DataFrame) -> None:
        import pyarrow as pa

        pq = _parquet(self.path, "writing")
        table = pa.Table.from_pandas(frame, preserve_index=False)
        if isinstance(self._file, Path):
            self._file = pq.ParquetWriter(self._file, table.schema)
        self._file.write_table(table.cast(self._file.schema))


def convert_units(
    frame: pd.DataFrame,
    origin: Origin,
    *,
    acc_unit: str = "m/s^2",
    gyr_unit: str = "rad/s",
    mag_unit: str = "uT",
) -> pd.DataFrame:
    """Scale the sensor columns of ``frame`` from the given units to SI (m/s², rad/s, µT)."""
    out = frame.copy()
    for group, unit in (("acc", acc_unit), ("gyr", gyr_unit), ("mag", mag_unit)):
        factors = UNIT_FACTORS[group]
        if unit not in factors:
            raise LogFormatError(
                f"{origin.name}: unknown {group}_unit {unit!r}; use one of {', '.join(factors)}"
            )
        if factors[unit] == 1.0:
            continue
        for name in _UNIT_COLUMNS[group]:
            if name in out.columns:
                numeric = pd.to_numeric(out[name], errors="coerce")
                # keep unparsable cells as they are, so validation can quote them
                out[name] = (numeric * factors[unit]).where(numeric.notna(), out[name])
    return out


def imu_table(path: str | os.PathLike[str]) -> Path:
    """A canonical log's IMU table: ``path`` itself, or the ``imu.csv``/``imu.parquet`` in the
    directory ``path``.

    Raises
    ------
    LogFormatError
        A directory without one.
    """
    path = Path(path)
    if not path.is_dir():
        return path
    found = find_table(path, "imu")
    if found is None:
        raise LogFormatError(f"{path}: no imu.csv or imu.parquet in this directory")
    return found


def find_table(directory: Path, stem: str) -> Path | None:
    """``stem.csv`` or ``stem.parquet`` in ``directory``, if there is one."""
    for suffix in (".csv", ".parquet"):
        candidate = directory / f"{stem}{suffix}"
        if candidate.is_file():
            return candidate
    return None


def read_log(
    path: str | os.PathLike[str],
    *,
    reference: str | os.PathLike[str] | None = None,
    acc_unit: str | None = None,
    gyr_unit: str | None = None,
    mag_unit: str | None = None,
    max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS,
    check_units: bool = True,
    magnetometer: bool = True,
    checks: InputChecks | None = None,
) -> SensorLog:
    """Read a canonical log: a directory with ``imu.csv`` (or ``.parquet``), or the file itself.

    Parameters
    ----------
    path : path-like
        Directory holding ``imu.csv``/``imu.parquet`` (and optionally ``reference.*`` and
        ``log.toml``), or the IMU table file.
    reference : path-like, optional
        Reference table; by default ``reference.csv``/``.parquet`` beside the IMU table if present.
    acc_unit, gyr_unit, mag_unit : str, optional
        Units of the file's sensor columns, converted to SI on reading (see :data:`UNIT_FACTORS`);
        by default those of ``log.toml``'s ``[log.units]``, else SI.
    max_gap_periods : float or None
        Largest allowed time step in median sample periods; ``None`` accepts gaps.
    check_units : bool
        Reject an accelerometer plainly in g, a gyro plainly in deg/s or a magnetometer plainly in
        tesla, gauss or nT (after conversion).
    magnetometer : bool
        False leaves the magnetometer out (``--no-mag``).
    checks : InputChecks, optional
        Replaces ``max_gap_periods`` and ``magnetometer``, and adds the sensors' ranges.

    Returns
    -------
    SensorLog
    """
    imu_path = imu_table(path)
    directory = imu_path.parent
    ref_path = Path(reference) if reference is not None else find_table(directory, "reference")
    frame, origin = read_table(imu_path)
    metadata, file_units = read_metadata(directory / METADATA_FILE, default_source=str(imu_path))
    given = {"acc": acc_unit, "gyr": gyr_unit, "mag": mag_unit}
    units = {k: given[k] or file_units.get(k, SI_UNITS[k]) for k in SI_UNITS}
    frame = convert_units(
        frame, origin, acc_unit=units["acc"], gyr_unit=units["gyr"], mag_unit=units["mag"]
    )
    ref_frame, ref_origin = read_table(ref_path) if ref_path is not None else (None, None)
    if units != SI_UNITS:
        metadata = replace(metadata, units=units)
    return SensorLog.from_frames(
        frame,
        reference=ref_frame,
        metadata=metadata,
        origin=origin,
        reference_origin=ref_origin,
        max_gap_periods=max_gap_periods,
        check_units=check_units,
        magnetometer=magnetometer,
        checks=checks,
    )


def write_log(log: SensorLog, directory: str | os.PathLike[str], *, fmt: str = "csv") -> list[Path]:
    """Write ``imu``, ``reference`` (if any) and ``log.toml`` into ``directory``, each atomically.

    Parameters
    ----------
    log : SensorLog
    directory : path-like
    fmt : {"csv", "parquet"}

    Returns
    -------
    list of Path
        The files written.
    """
    if fmt not in ("csv", "parquet"):
        raise LogFormatError(f"unknown table format {fmt!r}; use 'csv' or 'parquet'")
    directory = Path(directory)
    written = [write_table(log.imu, directory / f"imu.{fmt}")]
    if log.reference is not None:
        written.append(write_table(log.reference, directory / f"reference.{fmt}"))
    written.append(write_metadata(log.metadata, directory / METADATA_FILE))
    return written


def metadata_to_dict(metadata: LogMetadata) -> dict[str, Any]:
    """TOML-ready dictionary of :class:`LogMetadata` (units in key names).

    ``units`` are those of the tables written beside it (SI, as fuzzynav writes them), which a
    reader honours; ``source_units`` those the samples came in.
    """
    out: dict[str, Any] = {
        "rate_hz": float(metadata.rate_hz),
        "source": metadata.source,
        "description": metadata.description,
        "units": dict(SI_UNITS),
        "source_units": dict(metadata.units),
        "mounting_c_bs": [list(map(float, row)) for row in metadata.mounting],
    }
    if metadata.date is not None:
        out["date"] = metadata.date
    if metadata.place is not None:
        out["place"] = {
            "lat_deg": metadata.place.lat_deg,
            "lon_deg": metadata.place.lon_deg,
            "alt_m": metadata.place.alt_m,
        }
    return out


def write_metadata(metadata: LogMetadata, path: str | os.PathLike[str]) -> Path:
    """Write ``log.toml`` atomically."""
    path = Path(path)
    write_text_atomic(path, tomli_w.dumps({"log": metadata_to_dict(metadata)}))
    return path


def read_metadata(path: Path, *, default_source: str) -> tuple[LogMetadata, dict[str, str]]:
    """Read ``log.toml`` if it exists, else metadata naming ``default_source``; with it the
    units of the tables beside it (``[log.units]``, SI by default)."""
    if not path.is_file():
        return LogMetadata(rate_hz=float("nan"), source=default_source), dict(SI_UNITS)
    table = read_toml(path, "metadata file", LogFormatError).get("log", {})
    file_units = table.get("units", {})
    if not isinstance(file_units, dict) or any(
        k not in SI_UNITS or v not in UNIT_FACTORS[k] for k, v in file_units.items()
    ):
        raise LogFormatError(
            f"{path}: [log.units] {file_units!r}: give acc, gyr and mag units among "
            + "; ".join(f"{k}: {', '.join(UNIT_FACTORS[k])}" for k in SI_UNITS)
        )
    place = table.get("place")
    date = table.get("date")
    if isinstance(date, str):
        date = _dt.date.fromisoformat(date)
    mounting = table.get("mounting_c_bs")
    try:
        metadata = LogMetadata(
            rate_hz=float(table.get("rate_hz", float("nan"))),
            source=str(table.get("source", default_source)),
            description=str(table.get("description", "")),
            units=dict(table.get("source_units", {**SI_UNITS, **file_units})),
            mounting=tuple(tuple(float(v) for v in row) for row in np.asarray(mounting, float))
            if mounting is not None
            else IDENTITY_MOUNTING,
            place=Place(**place) if place else None,
            date=date,
        )
    except (TypeError, ValueError) as exc:
        raise LogFormatError(f"{path}: [log] table is malformed ({exc})") from None
    return metadata, {**SI_UNITS, **file_units}
