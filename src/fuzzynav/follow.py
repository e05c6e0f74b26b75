"""Follow a log as it is recorded: canonical IMU rows in, final estimate rows out.

:func:`follow` reads a CSV with the canonical header (``t acc_x acc_y acc_z gyr_x gyr_y gyr_z``,
``mag_x mag_y mag_z`` optional; SI units: s, m/s², rad/s, µT) from a file that may still be
growing, or from a stream such as standard input, feeds what has arrived to an
:class:`~fuzzynav.estimator.online.OnlineEstimator` and writes each estimate row, as CSV, the
moment it becomes final (the estimator's latency after its sample), flushing after every batch.
A line still being written (no newline yet) waits for the rest. A growing file is read until it
has not grown for ``idle_s`` seconds; a stream until it ends. Memory stays O(window): nothing of
the log is kept once it has been fed.
"""

from __future__ import annotations

import io
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, IMU_TIME, MAG_COLUMNS
from fuzzynav.errors import LogFormatError
from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.online import ONLINE_COLUMNS, OnlineEstimator
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.sensorlog import LogMetadata
from fuzzynav.validation import Origin, check_imu_units

#: Time (s) the first rows span before the estimator starts, to measure the rate (when it is
#: not given) and check the units; well inside the latency, so it delays no row.
PROBE_S = 2.0


@dataclass(frozen=True)
class FollowSettings:
    """How :func:`follow` reads.

    Parameters
    ----------
    rate_hz : float or None
        The log's rate (Hz); None measures it from the first ``PROBE_S`` seconds (median step).
    poll_s : float
        Wait (s) between reads of a file that has no new line.
    idle_s : float
        A growing file that has not grown for this long (s) has ended.
    closing : bool
        Mode ``"closed"``: each moving segment's rows are printed once the stop it reaches has
        closed it (:class:`~fuzzynav.estimator.closing.StopCloser`), not after the fixed latency.
    """

    rate_hz: float | None = None
    poll_s: float = 0.05
    idle_s: float = 5.0
    closing: bool = False


class _Lines:
    """Complete lines of a file that may grow, or of a stream, in batches."""

    def __init__(self, source: IO[str], growing: bool, settings: FollowSettings) -> None:
        self.source, self.growing, self.settings = source, growing, settings
        self.partial = ""
        self.ended = False

    def _read(self) -> str:
        """What has arrived: a file's next bytes ('' at its current end); a stream's next
        bytes once some are there ('' when it ends)."""
        if self.growing:
            return self.source.read(1 << 16)
        try:
            descriptor = self.source.fileno()
        except (AttributeError, OSError, ValueError):  # an in-memory stream
            return self.source.readline()
        return os.read(descriptor, 1 << 16).decode("utf-8", errors="replace")

    def batch(self) -> list[str]:
        """The next complete lines (waiting while a growing file has none); [] at the end."""
        quiet_since = time.monotonic()
        while True:
            chunk = self._read()
            if chunk:
                text = self.partial + chunk
                lines = text.split("\n")
                self.partial = lines.pop()
                if lines:
                    return lines
                quiet_since = time.monotonic()
                continue
            if not self.growing or time.monotonic() - quiet_since >= self.settings.idle_s:
                self.ended = True
                rest, self.partial = self.partial, ""
                return [rest] if rest.strip() else []
            time.sleep(self.settings.poll_s)


def follow(
    source: str | Path | IO[str],
    write: Callable[[str], None],
    *,
    settings: EstimatorSettings | None = None,
    calibration: Calibration | None = None,
    follow_settings: FollowSettings | None = None,
    initial_heading: float = 0.0,
) -> int:
    """Estimate a log as it arrives; ``write`` gets the CSV text of the final rows (a header
    first). Returns the number of rows written.

    Parameters
    ----------
    source : path or text stream
        A canonical IMU CSV that may still be growing, or a stream (``sys.stdin``).

    Raises
    ------
    LogFormatError
        A header without the canonical columns, a line that is not numbers, units that are
        plainly not SI, or what the estimator refuses (times that do not increase, gaps, NaN).
    """
    follow_settings = follow_settings or FollowSettings()
    if isinstance(source, (str, Path)):
        with open(source, encoding="utf-8", newline="") as stream:
            return _follow(stream, str(source), True, write, settings, calibration,
                           follow_settings, initial_heading)  # fmt: skip
    name = getattr(source, "name", "<stream>")
    return _follow(source, str(name), False, write, settings, calibration, follow_settings,
                   initial_heading)  # fmt: skip


def _follow(
    stream: IO[str],
    name: str,
    growing: bool,
    write: Callable[[str], None],
    settings: EstimatorSettings | None,
    calibration: Calibration | None,
    follow_settings: FollowSettings,
    initial_heading: float,
) -> int:
    lines = _Lines(stream, growing, follow_settings)
    header: list[str] | None = None
    line_no = 0
    pending: list[NDArray[np.float64]] = []
    estimator: OnlineEstimator | None = None
    written = 0
    columns: list[int] = []
    has_mag = False
    write(",".join(ONLINE_COLUMNS) + "\n")
    while not lines.ended:
        batch = lines.batch()
        data: list[str] = []
        first = line_no + 1  # the file line of batch[0]
        for line in batch:
            line_no += 1
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            if header is None:
                header = [c.strip() for c in text.split(",")]
                columns, has_mag = _columns(header, name)
                continue
            data.append(text)
        if data:
            pending.append(_parse(data, batch, first, header, columns, name))
        rows = np.concatenate(pending) if pending else np.empty((0, len(columns)))
        probed = len(rows) > 1 and rows[-1, 0] - rows[0, 0] >= PROBE_S
        if estimator is None and (probed or (lines.ended and len(rows))):
            estimator = _start(rows, name, has_mag, settings, calibration, follow_settings,
                               initial_heading)  # fmt: skip
        if estimator is not None and len(rows):
            pending = []
            mag = rows[:, 7:10] if has_mag else None
            written += _emit(estimator.update(rows[:, 0], rows[:, 1:4], rows[:, 4:7], mag), write)
    if header is None:
        raise LogFormatError(f"{name}: no header line; expected {','.join(_required())}")
    if estimator is None:
        raise LogFormatError(f"{name}: no data rows after the header")
    return written + _emit(estimator.finish(), write)


def _parse(
    data: list[str], batch: list[str], first: int, header: list[str], columns: list[int], name: str
) -> NDArray[np.float64]:
    """The rows of ``data`` (the non-comment lines of ``batch``, whose first line is file line
    ``first``) as numbers, in the order t, acc, gyr[, mag]."""
    try:
        table = np.array([line.split(",") for line in data], dtype=float)
        if table.ndim == 2 and table.shape[1] == len(header):
            return table[:, columns]
    except ValueError:
        pass
    for offset, line in enumerate(batch):  # find the line that is not numbers, to name it
        text = line.strip()
        if not text or text.startswith("#") or text == ",".join(header):
            continue
        fields = text.split(",")
        try:
            if len(fields) != len(header):
                raise ValueError
            [float(v) for v in fields]
        except ValueError:
            raise LogFormatError(
                f"{name}: line {first + offset}: {text[:60]!r} is not {len(header)} numbers "
                f"under the header {','.join(header)}"
            ) from None
    raise LogFormatError(f"{name}: lines {first}-{first + len(batch) - 1} are not a table")


def _required() -> tuple[str, ...]:
    return (IMU_TIME, *ACC_COLUMNS, *GYR_COLUMNS)


def _columns(header: list[str], name: str) -> tuple[list[int], bool]:
    """Indices of t, acc, gyr (and mag, when all three are there) in the header."""
    missing = [c for c in _required() if c not in header]
    if missing:
        raise LogFormatError(
            f"{name}: the header lacks {', '.join(missing)}; follow needs the canonical columns "
            f"{','.join(_required())} ({','.join(MAG_COLUMNS)} optional), in SI units"
        )
    has_mag = all(c in header for c in MAG_COLUMNS)
    wanted = [*_required(), *(MAG_COLUMNS if has_mag else ())]
    return [header.index(c) for c in wanted], has_mag


def _start(
    rows: NDArray[np.float64],
    name: str,
    has_mag: bool,
    settings: EstimatorSettings | None,
    calibration: Calibration | None,
    follow_settings: FollowSettings,
    initial_heading: float,
) -> OnlineEstimator:
    """The estimator, with the rate measured on the first rows and their units checked."""
    t = rows[:, 0]
    rate = follow_settings.rate_hz
    if rate is None:
        steps = np.diff(t)
        if steps.size == 0 or not np.isfinite(steps).all() or np.median(steps) <= 0:
            raise LogFormatError(
                f"{name}: cannot measure the rate from the first {len(t)} rows (times "
                f"{t[:3].tolist()}...); give it (--rate HZ)"
            )
        rate = 1.0 / float(np.median(steps))
    if not math.isfinite(rate) or rate <= 0:
        raise LogFormatError(f"{name}: rate {rate!r} Hz is not a positive number")
    if np.isfinite(rows).all():
        check_imu_units(
            t, rows[:, 1:4], rows[:, 4:7], rows[:, 7:10] if has_mag else None, Origin(name, 2)
        )
    metadata = LogMetadata(rate_hz=rate, source=name)
    return OnlineEstimator(
        settings,
        calibration,
        metadata=metadata,
        initial_heading=initial_heading,
        closing=follow_settings.closing,
    )


def _emit(frame, write: Callable[[str], None]) -> int:
    """Write the rows of ``frame`` as CSV: 9 significant digits, whole numbers for the flags,
    empty fields for NaN (as ``estimates.csv``)."""
    if len(frame):
        buffer = io.StringIO()
        formats = ["%d" if frame[c].dtype.kind in "iu" else "%.9g" for c in frame.columns]
        np.savetxt(buffer, frame.to_numpy(float), fmt=formats, delimiter=",")
        write(buffer.getvalue().replace("nan", ""))
    return len(frame)
