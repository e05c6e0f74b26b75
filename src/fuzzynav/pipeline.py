"""One run of a log, as ``fuzzynav run`` does it: read → mount → estimate → evaluate and score →
write → report.

:func:`run` returns a :class:`Run`; :meth:`Run.write` writes its tables, metrics, track and
report. The command line is a thin face over the two. An online run of a canonical log (CSV or
Parquet) is read in parts and its tables written as they come (:mod:`fuzzynav.streaming`), so
its memory does not grow with the log; every other run reads the log whole.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.result import Result
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.evaluation import Evaluation
from fuzzynav.metrics import UNITS as METRIC_UNITS
from fuzzynav.metrics import Metrics, json_text
from fuzzynav.readers.rosbag import Topics
from fuzzynav.scoring import StopScores
from fuzzynav.sensorlog import InputChecks, SensorLog, SensorRanges
from fuzzynav.validation import DEFAULT_MAX_GAP_PERIODS

if TYPE_CHECKING:
    from fuzzynav.sim import SimulatedDrive

MODES = ("smoothed", "online", "closed")
#: The note of a run whose mounting comes from its calibration.
CALIBRATION_MOUNTING = "mounting from the calibration applied"
#: What a person waiting for the first online run should know.
FIRST_ONLINE_RUN = "the first online run after an install compiles the estimator: 30-50 s"


@dataclass(frozen=True)
class ReadOptions:
    """How a log is read: the input options every command that reads one shares
    (docs/formats.md; :func:`fuzzynav.readers.read` has each one's meaning).

    ``mounting`` is a mounting text (``"x=-z,y=y,z=x"`` or ``"roll,pitch,yaw"`` in degrees), or
    ``"auto"`` to estimate it from the drive (:func:`fuzzynav.mounting.auto_mounting`).
    ``units`` maps ``t``, ``acc``, ``gyr``, ``mag`` to the file's units.
    """

    fmt: str = "auto"
    reference: Path | None = None
    can: Path | None = None
    mapping: Path | None = None
    mounting: str | None = None
    topics: Topics | None = None
    units: dict[str, str | None] = field(default_factory=dict)
    max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS
    magnetometer: bool = True
    trim: tuple[float, float] | None = None
    ranges: SensorRanges = field(default_factory=SensorRanges)
    bridge_spikes: bool = False

    @property
    def checks(self) -> InputChecks:
        return InputChecks(
            max_gap_periods=self.max_gap_periods,
            magnetometer=self.magnetometer,
            ranges=self.ranges,
            bridge_spikes=self.bridge_spikes,
        )


class Progress:
    """What a run reports as it goes; the default says nothing. The command line draws a bar."""

    def stage(self, text: str) -> None:
        """A stage starts."""

    def samples(self, done: int, total: int, per_second: float) -> None:
        """Samples estimated so far, of about ``total``, at ``per_second``."""

    def note(self, text: str) -> None:
        """Something a person should read (a choice made, a file not written)."""


def read_mounted(
    path: str | os.PathLike[str],
    options: ReadOptions | None = None,
    settings: EstimatorSettings | None = None,
    progress: Progress | None = None,
) -> tuple[SensorLog, np.ndarray | None, tuple[str, ...]]:
    """Read a log with its mounting applied; ``mounting="auto"`` estimates it from the drive.

    Returns the log, the estimated ``C_bs`` (None unless ``auto``) and what was done, as notes.
    """
    from fuzzynav.readers import read

    options = options or ReadOptions()
    auto = options.mounting == "auto"
    log = read(
        path,
        fmt=options.fmt,
        reference=options.reference,
        can=options.can,
        mapping=options.mapping,
        mounting=None if auto else options.mounting,
        topics=options.topics,
        units=dict(options.units),
        max_gap_periods=options.max_gap_periods,
        magnetometer=options.magnetometer,
        trim=options.trim,
        ranges=options.ranges,
        bridge_spikes=options.bridge_spikes,
        check_axes=not auto,
    )
    if not auto:
        return log, None, ()
    from fuzzynav.mounting import apply_mounting, auto_mounting
    from fuzzynav.readers.generic import check_axes_agree

    (progress or Progress()).stage("estimating the mounting")
    found = auto_mounting(log, settings or EstimatorSettings())
    mounted = apply_mounting(log, found.c_bs)
    check_axes_agree(mounted, str(path))
    return mounted, found.c_bs, (found.describe(),)


def streams(path: str | os.PathLike[str], options: ReadOptions, mode: str, full_rate: bool) -> bool:
    """Whether :func:`run` reads this log in parts: an online or closed run of a canonical log
    that needs nothing of the whole log first (no ``auto`` mounting, trim or spike bridging,
    and truth compared at 1 Hz)."""
    from fuzzynav.readers import detect_format

    if (
        mode not in ("online", "closed")
        or full_rate
        or options.mounting == "auto"
        or options.trim is not None
    ):
        return False
    if options.bridge_spikes or options.mapping is not None or options.can is not None:
        return False
    fmt = options.fmt if options.fmt != "auto" else detect_format(Path(path))
    return fmt == "canonical"


@dataclass(frozen=True, eq=False)
class Run:
    """One log estimated, evaluated and scored (:func:`run`).

    Attributes
    ----------
    source : Path
        The log.
    log : SensorLog
        The log as estimated; a run read in parts keeps only every stride-th IMU row (for the
        figures) with the reference and metadata.
    result : Result
        The estimate; a run read in parts holds the rows its evaluation, scores and figures
        need (:class:`fuzzynav.streaming.RowKeeper`), its tables are on disk already.
    evaluation : Evaluation or None
        Against the log's reference.
    truth : pandas.DataFrame or None
        The simulator's ``truth.csv`` beside a canonical log, when it has one row per sample.
    truth_scores : (Metrics, Metrics) or None
        Fused and gyro-only against it, ``compared`` as said.
    compared : str
        Where truth is compared, for a person to read ("at 1 Hz").
    notes : tuple of str
        What the run did besides the estimate's own notes (mounting applied, truth ignored).
    written : tuple of Path
        Tables already written (a run read in parts), in :meth:`write`'s directory.
    samples : int
    """

    source: Path
    log: SensorLog
    result: Result
    evaluation: Evaluation | None
    truth: pd.DataFrame | None
    truth_scores: tuple[Metrics, Metrics] | None
    compared: str
    notes: tuple[str, ...]
    written: tuple[Path, ...] = ()
    samples: int = 0

    @property
    def streamed(self) -> bool:
        return bool(self.written)

    def write(
        self,
        directory: str | os.PathLike[str],
        *,
        report: bool = True,
        progress: Progress | None = None,
    ) -> list[Path]:
        """Write ``estimates.csv``, ``baseline.csv``, ``stops.csv``, ``diagnostics.csv`` (unless
        already written there), ``track.geojson`` and ``track.gpx`` (a geodetic reference),
        ``metrics.json`` and ``errors.csv`` (a reference or truth) and, with matplotlib, the
        report; each atomically. Returns the files."""
        directory = Path(directory)
        progress = progress or Progress()
        if self.written:
            files = list(self.written)
            if files[0].parent.resolve() != directory.resolve():
                import shutil

                from fuzzynav.atomic import atomic_path

                copies = []
                for table in files:
                    with atomic_path(directory / table.name) as tmp:
                        shutil.copyfile(table, tmp)
                    copies.append(directory / table.name)
                files = copies
        else:
            files = write_tables(self.result, directory)
        from fuzzynav.geodesy import has_geodetic_origin

        if has_geodetic_origin(self.result.reference):
            from fuzzynav.trackexport import write_geojson, write_gpx

            placed = self.result.placed
            name = self.source.name
            files.append(write_geojson(placed, directory / "track.geojson", name))
            files.append(write_gpx(placed, directory / "track.gpx", name))
        scores = None if self.truth_scores is None else (*self.truth_scores, self.compared)
        files += write_metrics(directory, self.evaluation, scores, self.result.integrity)
        if report:
            files += draw_report(
                directory,
                self.log,
                self.result,
                self.evaluation,
                self.truth,
                f"fuzzynav run: {self.source}",
                scores,
                progress,
                apart=self.streamed,
            )
        return files


def run(
    path: str | os.PathLike[str],
    *,
    options: ReadOptions | None = None,
    settings: EstimatorSettings | None = None,
    calibration: Calibration | None = None,
    mode: str = "smoothed",
    full_rate: bool = False,
    stream_to: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
) -> Run:
    """Read, mount, estimate, evaluate against the reference and score against the simulated
    truth beside the log.

    Parameters
    ----------
    path : path-like
        The log, in any format of docs/formats.md.
    options : ReadOptions, optional
    settings : EstimatorSettings, optional
    calibration : Calibration, optional
        Its mounting is applied unless ``options.mounting`` is given.
    mode : {"smoothed", "online", "closed"}
        See :func:`fuzzynav.estimate`.
    full_rate : bool
        Compare with truth at every sample rather than at 1 Hz.
    stream_to : path-like, optional
        A directory: an online or closed run of a canonical log is then read in parts and its tables
        written there as they come (:func:`streams`); :meth:`Run.write` to the same directory
        adds the rest.
    progress : Progress, optional

    Raises
    ------
    FuzzynavError
        What reading, the estimator or the evaluation refuses, in one line.
    """
    if mode not in MODES:
        raise FuzzynavError(f"mode {mode!r}: use one of {', '.join(MODES)}")
    path = Path(path)
    options = options or ReadOptions()
    settings = settings or EstimatorSettings()
    progress = progress or Progress()
    if stream_to is not None and streams(path, options, mode, full_rate):
        return _run_in_parts(
            path, Path(stream_to), options, settings, calibration, progress, mode == "closed"
        )
    progress.stage(f"reading {path}")
    log, _, notes = read_mounted(path, options, settings, progress)
    notes = list(notes)
    from_calibration = _calibration_mounting(options, calibration)
    if from_calibration is not None:
        from fuzzynav.mounting import apply_mounting

        log = apply_mounting(log, from_calibration)
        notes.append(CALIBRATION_MOUNTING)
    progress.stage(
        f"estimating {len(log):,} samples ({log.duration:.0f} s at {log.metadata.rate_hz:.3g} Hz)"
        + (f"; {FIRST_ONLINE_RUN}" if mode != "smoothed" else "")
    )
    from fuzzynav.estimator import estimate

    result = estimate(log, settings, calibration=calibration, mode=mode, progress=progress.samples)
    evaluation = None
    if log.reference is not None:
        from fuzzynav.evaluation import evaluate

        evaluation = evaluate(result.estimates, log, baseline=result.baseline)
    truth = _truth_beside(path)
    scores = None
    if truth is not None and len(truth) != len(result.estimates):
        notes.append(
            f"truth.csv beside the log ignored: {len(truth)} rows for "
            f"{len(result.estimates)} samples"
        )
        truth = None
    if truth is not None:
        from fuzzynav.scoring import score

        rate = None if full_rate else 1.0
        scores = (
            score(result.estimates, truth, rate_hz=rate),
            score(result.baseline, truth, rate_hz=rate),
        )
    compared = compared_at(full_rate, log.metadata.rate_hz)
    return Run(path, log, result, evaluation, truth, scores, compared, tuple(notes), (), len(log))


@dataclass(frozen=True, eq=False)
class Demo:
    """The built-in job (:func:`demo`): the paper's drive simulated (mt9 grade), estimated with a
    calibration from another drive of the same installation, evaluated against its GNSS and
    scored against its truth.

    Attributes
    ----------
    drives : dict
        ``"calibration"`` and ``"paper"``, each a :class:`~fuzzynav.sim.SimulatedDrive`.
    calibration : Calibration
        From the calibration drive.
    result : Result
        The paper drive's estimate.
    evaluation : Evaluation
        Against its simulated GNSS.
    truth_scores : (Metrics, Metrics)
        Fused and gyro-only against its truth, ``compared`` as said.
    compared : str
    stops : StopScores
        The detected stops against the truth's.
    """

    drives: dict[str, SimulatedDrive]
    calibration: Calibration
    result: Result
    evaluation: Evaluation
    truth_scores: tuple[Metrics, Metrics]
    compared: str
    stops: StopScores

    TITLE = "fuzzynav demo: the paper's drive, simulated (mt9 grade)"

    @property
    def drive(self) -> SimulatedDrive:
        """The paper drive."""
        return self.drives["paper"]

    def write(
        self,
        directory: str | os.PathLike[str],
        *,
        report: bool = True,
        progress: Progress | None = None,
    ) -> list[Path]:
        """Write each drive's folder, ``calibration.toml``, the paper drive's tables under
        ``paper/estimates``, ``metrics.json``, ``errors.csv`` and, with matplotlib, the report
        (its page first in what is returned); each atomically."""
        directory = Path(directory)
        for name, simulated in self.drives.items():
            simulated.write(directory / name)
        self.calibration.save(directory / "calibration.toml")
        files = [directory / name for name in self.drives]
        files += [directory / "calibration.toml"]
        files += write_tables(self.result, directory / "paper" / "estimates")
        scores = (*self.truth_scores, self.compared)
        drawn = []
        if report:
            drawn = draw_report(
                directory,
                self.drive.log,
                self.result,
                self.evaluation,
                self.drive.truth,
                self.TITLE,
                scores,
                progress,
            )
        files += write_metrics(directory, self.evaluation, scores, self.result.integrity)
        return drawn + files


def demo(*, full_rate: bool = False, progress: Progress | None = None) -> Demo:
    """The built-in job: simulate the paper's drive and a calibration drive of the same
    installation (sensor seed 0, run seeds 1 and 2), calibrate on the second, estimate the
    first (fused and gyro-only), evaluate it against its GNSS and score it against its truth at
    1 Hz, or at every sample with ``full_rate``."""
    from fuzzynav.estimator import calibrate, estimate
    from fuzzynav.evaluation import evaluate
    from fuzzynav.scoring import score, stop_scores
    from fuzzynav.sim import SimulationSettings, simulate

    progress = progress or Progress()
    drives = {}
    for name, seed in (("calibration", 2), ("paper", 1)):
        progress.stage(f"simulating the {name} drive (sensor seed 0, run seed {seed})")
        drives[name] = simulate(name, SimulationSettings(seed=seed, sensor_seed=0))
    progress.stage("calibrating on the calibration drive")
    cal_drive = drives["calibration"]
    calibration = calibrate(cal_drive.log, stopped=cal_drive.truth["moving"].to_numpy() == 0)
    progress.stage("estimating the paper drive (fused and gyro-only baseline)")
    drive = drives["paper"]
    result = estimate(drive.log, calibration=calibration)
    evaluation = evaluate(result.estimates, drive.log, baseline=result.baseline)
    rate = None if full_rate else 1.0
    scores = (
        score(result.estimates, drive.truth, rate_hz=rate),
        score(result.baseline, drive.truth, rate_hz=rate),
    )
    stops = stop_scores(
        drive.truth["t"].to_numpy(),
        drive.truth["moving"].to_numpy() == 0,
        result.estimates["moving"].to_numpy() == 0,
    )
    compared = compared_at(full_rate, drive.log.metadata.rate_hz)
    return Demo(drives, calibration, result, evaluation, scores, compared, stops)


def compared_at(full_rate: bool, rate_hz: float) -> str:
    """Where errors against truth are taken, for a person to read."""
    return f"at every sample ({rate_hz:g} Hz)" if full_rate else "at 1 Hz"


def _calibration_mounting(
    options: ReadOptions, calibration: Calibration | None
) -> np.ndarray | None:
    """The calibration's mounting ``C_bs``, where it applies: no mounting given to the reader."""
    if calibration is None or calibration.mounting is None or options.mounting is not None:
        return None
    return np.asarray(calibration.mounting)


def calibrate_log(
    path: str | os.PathLike[str],
    options: ReadOptions | None = None,
    settings: EstimatorSettings | None = None,
    progress: Progress | None = None,
) -> Calibration:
    """Read a log (with its mounting, ``auto`` estimated) and calibrate its installation
    (:func:`fuzzynav.estimator.calibrate`: hard and soft iron, eq. 6, level tilt) on the stops
    the estimator finds; an estimated mounting goes into the calibration."""
    from fuzzynav.estimator import calibrate, estimate

    progress = progress or Progress()
    progress.stage(f"reading {path}")
    log, c_bs, notes = read_mounted(path, options, settings, progress)
    for note in notes:
        progress.note(note)
    progress.stage("detecting stops")
    stopped = estimate(log, settings).estimates["moving"].to_numpy() == 0
    progress.stage("fitting")
    calibration = calibrate(log, stopped=stopped)
    if c_bs is None:
        return calibration
    return replace(calibration, mounting=tuple(tuple(float(v) for v in row) for row in c_bs))


def evaluate_files(
    estimates: str | os.PathLike[str],
    reference: str | os.PathLike[str],
    baseline: str | os.PathLike[str] | None = None,
    options: ReadOptions | None = None,
) -> Evaluation:
    """Score an ``estimates.csv`` (and a ``baseline.csv``) against ``reference``: a canonical
    reference table, or a log in any format that has one (read with ``options``).

    Raises
    ------
    FuzzynavError
        A table without the estimate's columns or with values that are not numbers, or a
        reference that does not overlap the estimates.
    """
    from fuzzynav.conventions import ESTIMATE_COLUMNS
    from fuzzynav.evaluation import evaluate
    from fuzzynav.tables import read_table
    from fuzzynav.validation import require_columns, require_numeric_finite

    def table(path: str | os.PathLike[str]) -> pd.DataFrame:
        frame, origin = read_table(path)
        require_columns(frame, list(ESTIMATE_COLUMNS), origin, what="estimates")
        require_numeric_finite(frame, [c for c in ESTIMATE_COLUMNS if c != "rating"], origin)
        return frame

    fused = table(estimates)
    base = table(baseline) if baseline is not None else None
    source = _reference_log(Path(reference), fused["t"].to_numpy(), options or ReadOptions())
    return evaluate(fused, source, baseline=base)


def _reference_log(path: Path, t: np.ndarray, options: ReadOptions) -> SensorLog:
    """What to evaluate against: the log ``path`` names, or, when it is a reference table, a
    log of that reference alone on the estimates' clock ``t``; each file is read once."""
    from fuzzynav.readers import detect_format
    from fuzzynav.runs import nominal_rate
    from fuzzynav.sensorlog import LogMetadata
    from fuzzynav.tables import read_table
    from fuzzynav.validation import require_overlap, validate_reference_frame

    table = None
    if not path.exists():
        table = read_table(path)  # says what is missing
    elif options.fmt == "auto" and options.mapping is None and path.is_file():
        if path.suffix.lower() in (".csv", ".parquet", ".txt"):
            table = read_table(path)
            columns = set(table[0].columns)
            if not ("t" in columns and ({"lat", "lon"} <= columns or {"north", "east"} <= columns)):
                table = table if detect_format(path) == "canonical" else None
        elif detect_format(path) == "canonical":
            table = read_table(path)
    if table is None:
        log = read_mounted(path, options)[0]
        if log.reference is None:
            raise FuzzynavError(f"{path}: the log has no reference to evaluate against")
        return log
    reference, origin = table
    reference = validate_reference_frame(reference, origin)
    t = np.asarray(t, float)
    require_overlap(reference["t"].to_numpy(), t, origin)
    # only the reference is evaluated against; the estimates' clock stands in for the samples
    metadata = LogMetadata(rate_hz=nominal_rate(t) if t.size > 1 else 1.0, source=str(path))
    return SensorLog(imu=pd.DataFrame({"t": t}), metadata=metadata, reference=reference)


def _run_in_parts(
    path: Path,
    out: Path,
    options: ReadOptions,
    settings: EstimatorSettings,
    calibration: Calibration | None,
    progress: Progress,
    closing: bool,
) -> Run:
    from fuzzynav.mounting import apply_mounting, parse_mounting
    from fuzzynav.readers import given_units
    from fuzzynav.readers.canonical import PART_ROWS, open_parts
    from fuzzynav.streaming import run_streamed

    units = given_units(path, "canonical", options.units)
    parts = open_parts(path, reference=options.reference, units=units, checks=options.checks)
    from_calibration = _calibration_mounting(options, calibration)
    notes = [] if from_calibration is None else [CALIBRATION_MOUNTING]
    c_bs = parse_mounting(options.mounting) if options.mounting is not None else from_calibration

    def mounting(part: SensorLog) -> SensorLog:
        return apply_mounting(part, c_bs)

    truth_path = _truth_path(path)
    progress.stage(
        f"estimating {path} {'closed' if closing else 'online'}, read in parts of "
        f"{PART_ROWS:,} samples ({FIRST_ONLINE_RUN})"
    )
    streamed = run_streamed(
        parts,
        out,
        settings=settings,
        calibration=calibration,
        mounting=None if c_bs is None else mounting,
        truth_path=truth_path,
        progress=progress.samples,
        closing=closing,
    )
    if truth_path is not None and streamed.truth_scores is None:
        notes.append("truth.csv beside the log ignored: not one row for each sample")
    return Run(
        path,
        streamed.log,
        streamed.result,
        streamed.evaluation,
        streamed.truth,
        streamed.truth_scores,
        compared_at(False, streamed.log.metadata.rate_hz),
        tuple(notes),
        tuple(streamed.files),
        streamed.samples,
    )


def _truth_path(path: Path) -> Path | None:
    """The simulator's truth.csv next to a canonical log, if there is one."""
    directory = path if path.is_dir() else path.parent
    candidate = directory / "truth.csv"
    return candidate if candidate.is_file() else None


def _truth_beside(path: Path) -> pd.DataFrame | None:
    found = _truth_path(path)
    return pd.read_csv(found) if found is not None else None


def write_tables(result: Result, directory: str | os.PathLike[str]) -> list[Path]:
    """Write an estimate's ``estimates.csv`` (placed: quaternion and, with a geodetic reference,
    lat/lon), ``baseline.csv``, ``stops.csv`` and ``diagnostics.csv``, each atomically."""
    from fuzzynav.tables import write_table

    directory = Path(directory)
    return [
        write_table(result.placed, directory / "estimates.csv"),
        write_table(result.baseline, directory / "baseline.csv"),
        write_table(result.stops, directory / "stops.csv"),
        write_table(result.diagnostics, directory / "diagnostics.csv"),
    ]


def write_metrics(
    out: Path,
    evaluation: Evaluation | None,
    truth_scores: tuple[Metrics, Metrics, str] | None = None,
    integrity: dict | None = None,
) -> list[Path]:
    """``metrics.json`` (against the reference and, with ``truth_scores`` (fused, gyro-only,
    where compared), the simulated truth, and what the integrity checks found) and
    ``errors.csv`` (the errors at each reference fix); the files written."""
    from fuzzynav.atomic import write_text_atomic
    from fuzzynav.tables import write_table

    metrics, files = {}, []
    if evaluation is not None:
        metrics = evaluation.to_dict()
        files.append(write_table(evaluation.errors_table(), out / "errors.csv"))
    if truth_scores is not None:
        fused, base, compared = truth_scores
        metrics["truth"] = {
            "compared": compared,
            "fused": fused.as_dict(),
            "baseline": base.as_dict(),
            "units": METRIC_UNITS,
        }
    if integrity:
        metrics["integrity"] = {**integrity, "units": "s for flagged_s, deg for *_deg"}
    if metrics:
        write_text_atomic(out / "metrics.json", json_text(metrics))
        files.append(out / "metrics.json")
    return files


def draw_report(
    out: Path,
    log: SensorLog,
    result: Result,
    evaluation: Evaluation | None,
    truth: pd.DataFrame | None,
    title: str,
    truth_scores: tuple[Metrics, Metrics, str] | None = None,
    progress: Progress | None = None,
    apart: bool = False,
) -> list[Path]:
    """The HTML report and its figures (the page's path), or, without matplotlib, nothing and
    a note saying how to get them. ``apart`` draws them in a child process, whose memory is
    not added to this one's (a run read in parts)."""
    progress = progress or Progress()
    from importlib.util import find_spec

    if find_spec("matplotlib") is None:  # looked for, not imported: drawn apart, it stays out
        progress.note("no report (matplotlib missing): pip install 'fuzzynav[plot]'")
        return []
    from fuzzynav.report import write_report, write_report_apart

    progress.stage("drawing the report" + (" (in a child process)" if apart else ""))
    paths = (write_report_apart if apart else write_report)(
        out,
        log,
        result,
        evaluation=evaluation,
        truth=truth,
        title=title,
        truth_scores=truth_scores,
    )
    return [paths[-1]]


__all__ = [
    "MODES",
    "Progress",
    "ReadOptions",
    "Run",
    "calibrate_log",
    "evaluate_files",
    "read_mounted",
    "run",
    "streams",
]
