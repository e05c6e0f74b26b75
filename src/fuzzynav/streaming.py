"""A canonical log estimated online in parts: memory that does not grow with the log.

:func:`run_streamed` reads the IMU table :data:`~fuzzynav.readers.canonical.PART_ROWS` rows at a
time (:mod:`fuzzynav.readers.canonical`), feeds each part to one
:class:`~fuzzynav.estimator.online.OnlineEstimator` and appends the rows that became final to
``estimates.csv``, ``baseline.csv`` and ``diagnostics.csv`` as they come. What the log holds
besides is small and read whole (``log.toml``, the reference). Of the rows, a :class:`RowKeeper`
keeps only what the evaluation, the scores and the report need:

* every ``stride``-th row, for the figures (about :data:`FIGURE_ROWS` in all);
* the two rows around each reference epoch, so the errors there are interpolated exactly as
  from every row;
* the rows where the vehicle stops or moves off by the estimate's account or the reference's,
  the first and the last, each weighed by the samples up to the next kept row, so the stop
  scores are those of every sample;
* the row at each whole second (the simulator's truth is compared at 1 Hz).

Memory is O(PART_ROWS + the latency's window + the kept rows): about 60 MB above the
interpreter's for a 24-h log at 100 Hz with a 1 Hz reference (docs/architecture.md).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.estimate import Result, check_estimable, with_placement
from fuzzynav.estimator.online import OnlineSummary, split_online, start_online
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.evaluation import Evaluation, evaluate, stop_reference
from fuzzynav.geodesy import ANCHOR_EVERY
from fuzzynav.readers.canonical import LogParts
from fuzzynav.readers.generic import check_axes_agree
from fuzzynav.scoring import Scores, score
from fuzzynav.sensorlog import SensorLog
from fuzzynav.tables import TableWriter, read_table_parts
from fuzzynav.validation import require_overlap

#: Rows kept for the report's figures, about (every stride-th row).
FIGURE_ROWS = 50_000
#: Start-up reads the log's first seconds (at least this many, s) ...
HEAD_MIN_S = 10.0
#: ... and on to the reference's first moving fix, but no further than this (s) ...
HEAD_MAX_S = 1800.0
#: ... or this many rows.
HEAD_MAX_ROWS = 400_000

#: Progress callback: samples done, samples expected (an estimate), samples per second.
Progress = Callable[[int, int, float], None]


class RowKeeper:
    """The rows of a streamed run that its evaluation, scores and report need (see the module
    docstring), gathered part by part.

    Parameters
    ----------
    stride : int
        Every ``stride``-th row is kept for the figures.
    epochs : ndarray
        The reference's times (s), increasing; empty without a reference.
    slow : callable or None
        ``slow(t)``: where the reference counts the vehicle stopped, at times ``t`` (None: no
        speed to read stops from).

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
        epochs: NDArray[np.float64],
        slow: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None,
    ) -> None:
        self.stride, self.epochs, self.slow = max(1, stride), np.asarray(epochs, float), slow
        self.rows = 0
        self.last_t = -math.inf
        self._last_code: int | None = None
        self._next_second: float | None = None
        self._index: list[NDArray[np.intp]] = []
        self._seconds: list[NDArray[np.intp]] = []
        self._frames: list[pd.DataFrame] = []

    def add(self, frame: pd.DataFrame) -> None:
        """Take one part's final rows (columns ``t``, ``moving`` and any others to keep)."""
        m = len(frame)
        if not m:
            return
        t = frame["t"].to_numpy()
        keep = (self.rows + np.arange(m)) % self.stride == 0
        keep[-1] = True  # the row before the next part's first: its epochs and changes
        if self._last_code is None:
            keep[0] = True
        # both rows around each reference epoch in (the last part's end, this one's]
        inside = self.epochs[(self.epochs > self.last_t) & (self.epochs <= t[-1])]
        after = np.searchsorted(t, inside)
        keep[after] = True
        keep[np.maximum(after - 1, 0)] = True
        # the rows where either account of "stopped" changes, and the row before each
        code = (frame["moving"].to_numpy() == 0).astype(np.int8)
        if self.slow is not None:
            code = code + 2 * self.slow(t).astype(np.int8)
        change = np.flatnonzero(np.diff(code)) + 1
        keep[change] = True
        keep[change - 1] = True
        if self._last_code is not None and code[0] != self._last_code:
            keep[0] = True
        # the row at each whole second, as scoring.score's 1 Hz epochs pick them
        if self._next_second is None:
            self._next_second = math.ceil(t[0])
        seconds = np.arange(self._next_second, math.floor(t[-1] + 1e-9) + 1, dtype=float)
        at = np.searchsorted(t, seconds - 1e-9)
        keep[at] = True
        if seconds.size:
            self._next_second = float(seconds[-1] + 1.0)
        rows = np.flatnonzero(keep)
        self._index.append(self.rows + rows)
        self._seconds.append(self.rows + at)
        self._frames.append(frame.iloc[rows])
        self.rows += m
        self.last_t, self._last_code = float(t[-1]), int(code[-1])

    def kept(self) -> tuple[pd.DataFrame, NDArray[np.intp], NDArray[np.float64]]:
        """The kept rows, their indices among all rows, and the samples each stands for."""
        index = np.concatenate(self._index) if self._index else np.empty(0, np.intp)
        frame = pd.concat(self._frames, ignore_index=True) if self._frames else pd.DataFrame()
        weights = np.diff(np.append(index, self.rows)).astype(float)
        return frame, index, weights

    def second_rows(self) -> NDArray[np.intp]:
        """Indices (among all rows) of the rows at whole seconds, as scoring.score picks them."""
        if not self._seconds:
            return np.empty(0, np.intp)
        first = float(self._frames[0]["t"].iloc[0])
        index = np.concatenate(self._seconds)
        return index[: max(0, math.floor(self.last_t) - math.ceil(first) + 1)]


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
        ``(fused, baseline)`` :class:`~fuzzynav.scoring.Scores` against ``truth.csv`` beside the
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
    truth_scores: tuple[Scores, Scores] | None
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
    est, start_notes, speed_note = start_online(head, settings, calibration)
    metadata, t0, slow = head.metadata, float(head.t[0]), _slow(head)
    del head  # its parts are estimated below, then let go
    summary = OnlineSummary(metadata.rate_hz, start_notes, speed_note)
    expected = parts.estimated_rows
    stride = max(1, round(expected / FIGURE_ROWS))
    keeper = RowKeeper(stride, _epochs(parts.reference), slow)
    figure_imu: list[pd.DataFrame] = []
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
            keeper.add(pd.concat([estimates, baseline.add_prefix("baseline_")], axis=1))

        for part in _chain(buffered, source, prepare):
            figure_imu.append(part.imu.iloc[(-seen) % stride :: stride].copy())
            seen += len(part)
            emit(est.update(part.t, part.acc, part.gyr, part.mag))
            if progress is not None:
                progress(seen, max(expected, seen), seen / (time.perf_counter() - start))
        emit(est.finish(), last=True)
        last_t = keeper.last_t
        if parts.reference is not None:
            require_overlap(
                parts.reference["t"].to_numpy(), np.array([t0, last_t]), parts.reference_origin
            )
        notes, stops, integrity = summary.finish(est.stops)
        writers["stops"].write(stops)
    seconds = time.perf_counter() - start
    kept, index, weights = keeper.kept()
    estimates = kept[[c for c in kept.columns if not c.startswith("baseline_")]]
    baseline = kept[[c for c in kept.columns if c.startswith("baseline_")]]
    baseline = baseline.rename(columns=lambda c: c.removeprefix("baseline_"))
    result = Result(
        estimates=estimates.reset_index(drop=True),
        baseline=baseline.reset_index(drop=True),
        stops=stops,
        diagnostic_columns={c: estimates[c].to_numpy() for c in ("t", "rating", "moving")},
        notes=notes,
        settings=settings,
        integrity=integrity,
        reference=parts.reference,
        t0=t0,
    )
    imu = pd.concat(figure_imu, ignore_index=True)
    log = SensorLog(imu=imu, metadata=metadata, reference=parts.reference)
    evaluation = None
    if parts.reference is not None:
        evaluation = evaluate(result.estimates, log, baseline=result.baseline, weights=weights)
    truth = scores = None
    if truth_path is not None:
        truth, scores = _truth(truth_path, keeper, index, result)
    files = [out / f"{name}.csv" for name in ("estimates", "baseline", "stops", "diagnostics")]
    return Streamed(log, result, evaluation, scores, truth, files, seen, seconds)


def _head(
    source: Iterator[SensorLog],
    reference: pd.DataFrame | None,
    prepare: Callable[[SensorLog], SensorLog],
) -> tuple[SensorLog, list[SensorLog]]:
    """The log's start for start-up (its first :data:`HEAD_MIN_S`, on to the reference's first
    fix at 2 m/s or more, within :data:`HEAD_MAX_S` and :data:`HEAD_MAX_ROWS`), and the parts
    read for it, still to be estimated."""
    buffered: list[SensorLog] = []
    end = None
    rows = 0
    for part in source:
        buffered.append(prepare(part))
        rows += len(part)
        t0 = float(buffered[0].t[0])
        if end is None:
            end = t0 + HEAD_MIN_S
            if reference is not None and "speed" in reference:
                fast = reference["t"][(reference["speed"] >= 2.0) & (reference["t"] >= t0)]
                last = float(reference["t"].iloc[-1])
                end = max(end, (float(fast.iloc[0]) if len(fast) else last) + 1.0)
            end = min(end, t0 + HEAD_MAX_S)
        if part.t[-1] >= end or rows >= HEAD_MAX_ROWS:
            break
    imu = pd.concat([p.imu for p in buffered], ignore_index=True)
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


def _epochs(reference: pd.DataFrame | None) -> NDArray[np.float64]:
    return np.empty(0) if reference is None else reference["t"].to_numpy()


def _slow(head: SensorLog) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
    """Where the reference's speed counts the vehicle stopped, as :func:`evaluate` reads it."""
    if head.reference is None:
        return None
    try:
        _, speed_t, speed_v, threshold = stop_reference(head)
    except FuzzynavError:
        return None
    return lambda t: np.interp(t, speed_t, speed_v) < threshold


def _truth(
    path: Path, keeper: RowKeeper, index: NDArray[np.intp], result: Result
) -> tuple[pd.DataFrame | None, tuple[Scores, Scores] | None]:
    """truth.csv's rows at whole seconds and its last, read in parts, and the scores of the
    kept rows against them (None if it does not have one row per sample)."""
    seconds = keeper.second_rows()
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
