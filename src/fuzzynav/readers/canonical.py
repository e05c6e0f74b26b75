"""A canonical log read in parts, for runs whose memory must not grow with the log.

:func:`open_parts` reads what is small whole (``log.toml``, the reference) and the IMU table
(CSV or Parquet) :data:`PART_ROWS` rows at a time. Every part is validated as a whole log is
(columns, numbers, NaN and inf, increasing times, gaps, sensor ranges; units on the first
part), with the previous part's last row before it so that a step across two parts is checked
too, and messages name the file's line (CSV) or row (Parquet).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from fuzzynav.errors import LogFormatError
from fuzzynav.sensorlog import InputChecks, LogMetadata, SensorLog
from fuzzynav.tables import (
    METADATA_FILE,
    SI_UNITS,
    convert_units,
    find_table,
    imu_table,
    read_metadata,
    read_table_parts,
)
from fuzzynav.validation import Origin, validate_reference_frame

#: Rows per part: 10,000 rows (100 s at 100 Hz) of a canonical IMU table take 0.8 MB as numbers.
PART_ROWS = 10_000


@dataclass(frozen=True)
class LogParts:
    """A canonical log opened for reading in parts (:func:`open_parts`).

    Attributes
    ----------
    imu_path : Path
    metadata : LogMetadata
        From ``log.toml`` (or defaults); ``rate_hz`` is set from the first part as it is read.
    reference : pandas.DataFrame or None
        The validated reference table, read whole (GNSS fixes are few).
    reference_origin : Origin or None
        Where it came from, for messages.
    units : dict
        The file's units of ``acc``, ``gyr``, ``mag``, converted to SI on reading.
    checks : InputChecks
    rows : int
        Rows per part.
    """

    imu_path: Path
    metadata: LogMetadata
    reference: pd.DataFrame | None
    reference_origin: Origin | None
    units: dict[str, str]
    checks: InputChecks
    rows: int = PART_ROWS

    @property
    def estimated_rows(self) -> int:
        """The IMU table's rows, estimated from its size (for progress; exact for Parquet)."""
        if self.imu_path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            return int(pq.ParquetFile(self.imu_path).metadata.num_rows)
        with self.imu_path.open("rb") as handle:
            head = handle.read(1 << 16)
        lines = max(1, head.count(b"\n") - 1)
        return int(self.imu_path.stat().st_size / max(1.0, len(head) / lines))

    def __iter__(self) -> Iterator[SensorLog]:
        """The IMU table's parts as validated logs in SI units (no reference attached), in
        order; every part's ``metadata.rate_hz`` is the first part's."""
        last: pd.DataFrame | None = None  # the previous part's last row, validated
        metadata = self.metadata
        for frame, origin in read_table_parts(self.imu_path, self.rows):
            frame = convert_units(frame, origin, **{f"{k}_unit": self.units[k] for k in SI_UNITS})
            if last is not None:
                frame = pd.concat([last, frame], ignore_index=True)
                origin = replace(origin, first_row=origin.first_row - 1)
            part = SensorLog.from_frames(
                frame,
                metadata=metadata,
                origin=origin,
                check_units=last is None,
                checks=self.checks,
            )
            if last is None:
                metadata = part.metadata
            else:
                part = replace(
                    part, imu=part.imu.iloc[1:].reset_index(drop=True), metadata=metadata
                )
            last = part.imu.iloc[-1:]
            yield part
        if last is None:
            raise LogFormatError(f"{self.imu_path}: no data rows after the header")


def open_parts(
    path: str | os.PathLike[str],
    *,
    reference: str | os.PathLike[str] | None = None,
    units: dict[str, str | None] | None = None,
    checks: InputChecks | None = None,
    rows: int | None = None,
) -> LogParts:
    """Open a canonical log (a directory with ``imu.csv`` or ``imu.parquet``, or the table) to
    read in parts of ``rows`` rows (default :data:`PART_ROWS`); ``reference`` and ``units`` as
    :func:`fuzzynav.read_log`.

    Raises
    ------
    LogFormatError
        No IMU table, an unknown unit, or a reference that is not valid.
    """
    rows = rows or PART_ROWS
    imu_path = imu_table(path)
    if not imu_path.is_file():
        raise LogFormatError(f"{imu_path}: no such file")
    directory = imu_path.parent
    metadata, file_units = read_metadata(directory / METADATA_FILE, default_source=str(imu_path))
    given = {k: v for k, v in (units or {}).items() if v is not None}
    chosen = {k: given.get(k) or file_units.get(k, SI_UNITS[k]) for k in SI_UNITS}
    if chosen != SI_UNITS:
        metadata = replace(metadata, units=chosen)
    ref_path = Path(reference) if reference is not None else find_table(directory, "reference")
    ref = ref_origin = None
    if ref_path is not None:  # in parts too: pandas' parser needs 5x a table's size at once
        tables = list(read_table_parts(ref_path, rows))
        ref_origin = tables[0][1] if tables else Origin(str(ref_path))
        frame = pd.concat([table for table, _ in tables], ignore_index=True) if tables else None
        ref = validate_reference_frame(frame if frame is not None else pd.DataFrame(), ref_origin)
    return LogParts(
        imu_path=imu_path,
        metadata=metadata,
        reference=ref,
        reference_origin=ref_origin,
        units=chosen,
        checks=checks or InputChecks(),
        rows=rows,
    )
