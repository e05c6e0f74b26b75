"""A canonical log estimated online (or closed) in parts: memory that does not grow with the log.

:func:`run_streamed` reads the IMU table :data:`~fuzzynav.readers.canonical.PART_ROWS` rows at a
time (:mod:`fuzzynav.readers.canonical`), feeds each part to one
:class:`~fuzzynav.estimator.online.OnlineEstimator` (in mode ``"closed"`` with its
:class:`~fuzzynav.estimator.closing.StopCloser`, which holds one moving segment) and appends the
rows that became final to ``estimates.csv``, ``baseline.csv`` and ``diagnostics.csv`` as they
come. What the log holds besides is small and read whole (``log.toml``, the reference). An
:class:`~fuzzynav.evaluation.Evaluator` takes the errors at the reference's epochs as the rows
pass; of the rows themselves, a :class:`RowKeeper` keeps only what the stop scores, the truth
scores and the report need:

* every ``stride``-th row, for the figures (about :data:`fuzzynav.report.FIGURE_ROWS`);
* the rows where the vehicle stops or moves off by the estimate's account or the reference's,
  the first and the last, each weighed by the samples up to the next kept row, so the stop
  scores are those of every sample;
* with a truth to score against, the row at each whole second (truth is compared at 1 Hz).

Memory is O(PART_ROWS + the latency's window + the kept rows + the reference): for a 24-h log at
100 Hz with a 1 Hz reference, docs/architecture.md gives the measured peak.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.online import OnlineSummary, split_online, start_online
from fuzzynav.estimator.result import Result, check_estimable, with_placement
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.evaluation import Evaluation, Evaluator
from fuzzynav.geodesy import ANCHOR_EVERY
from fuzzynav.metrics import Metrics
from fuzzynav.readers.canonical import LogParts
from fuzzynav.readers.generic import check_axes_agree
from fuzzynav.report import FIGURE_ROWS
from fuzzynav.scoring import score
from fuzzynav.sensorlog import SensorLog
from fuzzynav.tables import TableWriter, read_table_parts
from fuzzynav.validation import require_overlap

#: The baseline's columns kept beside the estimate's.
BASELINE_KEPT = ("roll", "pitch", "yaw", "speed", "north", "east")
#: Start-up reads the log's first seconds (at least this many, s) ...
HEAD_MIN_S = 10.0
#: ... and on to the reference's first moving fix, but no further than this (s) ...
HEAD_MAX_S = 1800.0
#: ... or this many rows.
HEAD_MAX_ROWS = 200_000

#: Progress callback: samples done, samples expected (an estimate), samples per second.
Progress = Callable[[int, int, float], None]


#: Parts between two returns of the freed heap to the system (:func:`release_free_memory`).
TRIM_EVERY_PARTS = 20


def release_free_memory() -> None:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim``; nothing
    elsewhere). A streamed run frees each part's tables, but the heap they leave fragmented
    held about 20 MB more by the end of a 24-h log."""
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None


class ColumnStore:
    """Rows gathered part by part, one numpy array per column and part: a DataFrame kept per
    part costs tens of kB of pandas' own, which over a day's 870 parts was tens of MB."""

    def __init__(self) -> None:
        self._columns: dict[str, list[NDArray]] = {}

    def append(self, frame: pd.DataFrame) -> None:
        """Keep a copy of ``frame``'s rows (its columns must be the first frame's)."""
        for name in frame.columns:
            self._columns.setdefault(name, []).append(frame[name].to_numpy().copy())

    def columns(self) -> dict[str, NDArray]:
        """Every row kept: one array per column, the parts let go as each is joined."""
        return {name: np.concatenate(self._columns.pop(name)) for name in list(self._columns)}

    def frame(self) -> pd.DataFrame:
        """Every row kept, as one table (of the joined arrays themselves)."""
        return pd.DataFrame(self.columns(), copy=False)


class RowKeeper:
    """The rows of a streamed run that its stop scores, truth scores and report need (see the
    module docstring), gathered part by part.

    Parameters
    ----------
    stride : int
        Every ``stride``-th row is kept for the figures.
    slow : callable or None
        ``slow(t)``: where the reference counts the vehicle stopped, at times ``t`` (None: no
        speed to read stops from).
    seconds : bool
        Keep the row at each whole second too (for the truth's 1 Hz scores).

    Attributes
    ----------
    rows : int
        Rows taken so far.
    last_t : float
        The last row's time (s).
    """

    def __init__(
        self,
        stride: int,
        slow: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None,
        seconds: bool = False,
    ) -> None:
        self.stride, self.slow, self.seconds = max(1, stride), slow, seconds
        self.rows = 0
        self.last_t = -math.inf
        self._last_code: int | None = None
        self._next_second: float | None = None
        self._index: list[NDArray[np.intp]] = []
        self._second_index: list[NDArray[np.intp]] = []
        self._store = ColumnStore()

    def add(self, frame: pd.DataFrame) -> None:
        """Take one part's final rows (columns ``t``, ``moving`` and any others to keep)."""
        m = len(frame)
        if not m:
            return
        t = frame["t"].to_numpy()
        keep = (self.rows + np.arange(m)) % self.stride == 0
        keep[-1] = True  # the row before the next part's first, if "stopped" changes there
        # the rows where either account of "stopped" changes, and the row before each
        code = (frame["moving"].to_numpy() == 0).astype(np.int8)
        if self.slow is not None:
            code = code + 2 * self.slow(t).astype(np.int8)
        change = np.flatnonzero(np.diff(code)) + 1
        keep[change] = True
        keep[change - 1] = True
        if self._last_code is None or code[0] != self._last_code:
            keep[0] = True
        if self.seconds:  # the row at each whole second, as scoring.score's 1 Hz epochs
            if self._next_second is None:
                self._next_second = math.ceil(t[0])
            whole = np.arange(self._next_second, math.floor(t[-1] + 1e-9) + 1, dtype=float)
            at = np.searchsorted(t, whole - 1e-9)
            keep[at] = True
            if whole.size:
                self._next_second = float(whole[-1] + 1.0)
            self._second_index.append(self.rows + at)
        rows = np.flatnonzero(keep)
        self._index.append(self.rows + rows)
        self._store.append(frame.iloc[rows])
        self.rows += m
        self.last_t, self._last_code = float(t[-1]), int(code[-1])

    def kept(self) -> tuple[dict[str, NDArray], NDArray[np.intp], NDArray[np.float64]]:
        """The kept rows (one array per column), their indices among all rows, and the samples
        each stands for."""
        index = np.concatenate(self._index) if self._index else np.empty(0, np.intp)
        columns, self._store = self._store.columns(), ColumnStore()
        weights = np.diff(np.append(index, self.rows)).astype(float)
        return columns, index, weights

    def second_rows(self, t0: float) -> NDArray[np.intp]:
        """Indices (among all rows) of the rows at whole seconds from ``t0`` (s, the first
        row's time), as scoring.score picks them."""
        if not self._second_index:
            return np.empty(0, np.intp)
        index = np.concatenate(self._second_index)
        return index[: max(0, math.floor(self.last_t) - math.ceil(t0) + 1)]


@dataclass(frozen=True, eq=False)
class Streamed:
    """What :func:`run_streamed` returns besides the tables it wrote.

    Attributes
    ----------
    log : SensorLog
        The log's reference and metadata, with every ``stride``-th IMU row (for the figures).
    result : Result
        The estimate's kept rows (:class:`RowKeeper`), the stops, notes and integrity record.
    evaluation : Evaluation or None
        Against the reference, from the kept rows (equal to that from every row).
    truth_scores : tuple or None
        ``(fused, baseline)`` :class:`~fuzzynav.metrics.Metrics` against ``truth.csv`` beside the
        log, at 1 Hz.
    truth : pandas.DataFrame or None
        truth.csv's rows at whole seconds, for the figures.
    files : list of Path
        The tables written.
    samples : int
    seconds : float
        The estimate's wall-clock time (s).
    """

    log: SensorLog
    result: Result
    evaluation: Evaluation | None
    truth_scores: tuple[Metrics, Metrics] | None
    truth: pd.DataFrame | None
    files: list[Path]
    samples: int
    seconds: float


def run_streamed(
    parts: LogParts,
    out: Path,
    *,
    settings: EstimatorSettings | None = None,
    calibration: Calibration | None = None,
    mounting: Callable[[SensorLog], SensorLog] | None = None,
    truth_path: Path | None = None,
    progress: Progress | None = None,
    closing: bool = False,
) -> Streamed:
    """Estimate a canonical log online, part by part, writing ``estimates.csv``,
    ``baseline.csv``, ``stops.csv`` and ``diagnostics.csv`` into ``out`` as they come; then
    evaluate against the reference and score against ``truth_path`` (the simulator's
    ``truth.csv``) from the kept rows.

    Parameters
    ----------
    parts : LogParts
        From :func:`fuzzynav.readers.canonical.open_parts`.
    out : Path
        The directory to write into (a staging directory: the tables appear whole or not at
        all).
    mounting : callable, optional
        Applied to every part (``--mounting`` given, or the calibration's).
    progress : callable, optional
        Called after every part (:data:`Progress`).
    closing : bool
        Mode ``"closed"``: each moving segment closed on the stop it arrives at
        (:class:`~fuzzynav.estimator.closing.StopCloser`), which holds one segment's rows.

    Raises
    ------
    FuzzynavError
        What validating a part, the estimator or the evaluation refuses; the message names the
        file's line or row.
    """
    settings = settings or EstimatorSettings()
    start = time.perf_counter()
    source = iter(parts)

    def prepare(part: SensorLog) -> SensorLog:
        """Mounted, and its gyro and accelerometer agreeing on which way is down."""
        part = part if mounting is None else mounting(part)
        check_axes_agree(part, str(parts.imu_path))
        return part

    head, buffered = _head(source, parts.reference, prepare)
    check_estimable(head, settings)
    est, start_notes, speed_note = start_online(head, settings, calibration, closing=closing)
    if head.reference is not parts.reference:
        start_notes += (
            f"start-up read the log's first {head.duration:.0f} s only, before the reference's "
            "first moving fix: the initial heading is what the fixes within them give",
        )
    metadata, t0 = head.metadata, float(head.t[0])
    head = replace(head, reference=parts.reference)
    evaluator = Evaluator(head, t0) if parts.reference is not None else None
    del head  # its parts are estimated below, then let go
    summary = OnlineSummary(metadata.rate_hz, start_notes, speed_note)
    expected = parts.estimated_rows
    stride = max(1, round(expected / FIGURE_ROWS))
    keeper = RowKeeper(stride, evaluator.slow if evaluator else None, truth_path is not None)
    figure_imu = ColumnStore()
    seen = 0
    with ExitStack() as stack:
        writers = {
            name: stack.enter_context(TableWriter(out / f"{name}.csv"))
            for name in ("estimates", "baseline", "diagnostics", "stops")
        }
        unplaced: list[pd.DataFrame] = []

        def emit(frame: pd.DataFrame, last: bool = False) -> None:
            summary.add(frame)
            estimates, baseline, diagnostics = split_online(frame)
            # placed in whole blocks of the track's anchors, as the whole log would be
            unplaced.append(estimates)
            waiting = pd.concat(unplaced, ignore_index=True)
            ready = len(waiting) if last else len(waiting) // ANCHOR_EVERY * ANCHOR_EVERY
            writers["estimates"].write(with_placement(waiting[:ready], parts.reference, t0))
            unplaced[:] = [waiting[ready:]]
            writers["baseline"].write(baseline)
            writers["diagnostics"].write(pd.DataFrame(diagnostics))
            if evaluator is not None:
                evaluator.add(estimates, baseline)
            base = baseline[list(BASELINE_KEPT)].add_prefix("baseline_")
            keeper.add(pd.concat([estimates, base], axis=1))

        for count, part in enumerate(_chain(buffered, source, prepare), start=1):
            figure_imu.append(part.imu.iloc[(-seen) % stride :: stride])
            seen += len(part)
            emit(est.update(part.t, part.acc, part.gyr, part.mag))
            if count % TRIM_EVERY_PARTS == 0:
                release_free_memory()
            if progress is not None:
                progress(seen, max(expected, seen), seen / (time.perf_counter() - start))
        emit(est.finish(), last=True)
        if parts.reference is not None:
            require_overlap(
                parts.reference["t"].to_numpy(),
                np.array([t0, keeper.last_t]),
                parts.reference_origin,
            )
        notes, stops, integrity = summary.finish(est.stops, est.closer)
        writers["stops"].write(stops)
    seconds = time.perf_counter() - start
    release_free_memory()  # before the kept rows are joined and evaluated
    kept, index, weights = keeper.kept()
    estimates = pd.DataFrame(
        {c: v for c, v in kept.items() if not c.startswith("baseline_")}, copy=False
    )
    baseline = pd.DataFrame(
        {"t": kept["t"], **{c: kept[f"baseline_{c}"] for c in BASELINE_KEPT}}, copy=False
    )
    result = Result(
        estimates=estimates,
        baseline=baseline,
        stops=stops,
        diagnostic_columns={c: estimates[c].to_numpy() for c in ("t", "rating", "moving")},
        notes=notes,
        settings=settings,
        integrity=integrity,
        reference=parts.reference,
        t0=t0,
    )
    imu = figure_imu.frame()
    log = SensorLog(imu=imu, metadata=metadata, reference=parts.reference)
    evaluation = None
    if evaluator is not None:
        moving = result.estimates["moving"].to_numpy()
        evaluation = evaluator.finish(result.estimates["t"].to_numpy(), moving == 0, weights)
    truth = scores = None
    if truth_path is not None:
        truth, scores = _truth(truth_path, keeper, index, result, t0)
    files = [out / f"{name}.csv" for name in ("estimates", "baseline", "stops", "diagnostics")]
    return Streamed(log, result, evaluation, scores, truth, files, seen, seconds)


def _head(
    source: Iterator[SensorLog],
    reference: pd.DataFrame | None,
    prepare: Callable[[SensorLog], SensorLog],
) -> tuple[SensorLog, list[SensorLog]]:
    """The log's start for start-up (its first :data:`HEAD_MIN_S`, on to the reference's first
    fix at 2 m/s or more, within :data:`HEAD_MAX_S` and :data:`HEAD_MAX_ROWS`), and the parts
    read for it, still to be estimated. A head cut short of that fix carries the reference up
    to its own end only (the gyros it would carry the course back by are not all there)."""
    buffered: list[SensorLog] = []
    needed = end = math.inf
    rows, complete = 0, True
    for part in source:
        buffered.append(prepare(part))
        rows += len(part)
        if len(buffered) == 1:
            t0 = float(part.t[0])
            needed = t0 + HEAD_MIN_S
            if reference is not None and "speed" in reference:
                fast = reference["t"][(reference["speed"] >= 2.0) & (reference["t"] >= t0)]
                last = float(reference["t"].iloc[-1])
                needed = max(needed, (float(fast.iloc[0]) if len(fast) else last) + 1.0)
            end = min(needed, t0 + HEAD_MAX_S)
        if part.t[-1] >= end or rows >= HEAD_MAX_ROWS:
            complete = False  # more of the log follows
            break
    imu = pd.concat([p.imu for p in buffered], ignore_index=True)
    last = float(imu["t"].iloc[-1])
    if reference is not None and not complete and last < needed:  # cut short
        reference = reference[reference["t"] <= last].reset_index(drop=True)
    head = replace(buffered[0], imu=imu, reference=reference)
    return head, buffered


def _chain(
    buffered: list[SensorLog],
    source: Iterator[SensorLog],
    prepare: Callable[[SensorLog], SensorLog],
) -> Iterator[SensorLog]:
    while buffered:  # the head's parts, let go once estimated
        yield buffered.pop(0)
    for part in source:
        yield prepare(part)


def _truth(
    path: Path, keeper: RowKeeper, index: NDArray[np.intp], result: Result, t0: float
) -> tuple[pd.DataFrame | None, tuple[Metrics, Metrics] | None]:
    """truth.csv's rows at whole seconds and its last, read in parts, and the scores of the
    kept rows against them (None if it does not have one row per sample)."""
    seconds = keeper.second_rows(t0)
    wanted = np.append(seconds, keeper.rows - 1)
    parts, rows, distance = [], 0, 0.0
    previous = None
    for frame, _ in read_table_parts(path, 200_000):
        local = wanted[(wanted >= rows) & (wanted < rows + len(frame))] - rows
        parts.append(frame.iloc[local])
        track = frame[["north", "east"]].to_numpy()
        if previous is not None:
            track = np.vstack([previous, track])
        distance += float(np.hypot(*np.diff(track, axis=0).T).sum())
        previous = track[-1:]
        rows += len(frame)
    if rows != keeper.rows:
        return None, None
    truth = pd.concat(parts, ignore_index=True)
    at = np.searchsorted(index, wanted)  # every wanted row is a kept one
    fused = result.estimates.iloc[at].reset_index(drop=True)
    base = result.baseline.iloc[at].reset_index(drop=True)
    epochs = np.arange(seconds.size)
    return truth.iloc[:-1], (
        score(fused, truth, rate_hz=None, epochs=epochs, distance=distance),
        score(base, truth, rate_hz=None, epochs=epochs, distance=distance),
    )
