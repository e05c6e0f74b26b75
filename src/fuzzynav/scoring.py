"""Scores of an estimate against truth: attitude, speed and position errors (the
:class:`~fuzzynav.metrics.Metrics` a reference gives too, with the attitude), stop detection.

The paper compares with its DGPS at 1 Hz; :func:`score` does the same against the simulator's
truth (or any table with truth's columns) at whole seconds.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.metrics import Metrics, metrics
from fuzzynav.rotations import wrap_angle
from fuzzynav.runs import intervals


@dataclass(frozen=True)
class StopScores:
    """Stop detection against the true stops.

    Attributes
    ----------
    true_stops, detected_stops : int
    missed : int
        True stops no detected stop overlaps.
    false_stops : int
        Detected stops that overlap no true stop.
    precision, recall, f1 : float
        Sample-level scores of "stopped". Precision is NaN where nothing was detected, recall
        where nothing was stopped, F1 where neither (a drive with no stop, rightly found none).
    onset_latency_s : float
        Median delay (s) from a true move-off to the detected one (negative: early).
    stop_latency_s : float
        Median delay (s) from a true stop to its detection.
    per_stop : tuple
        Each true stop: (t_start, t_end, hit, fraction of it detected as stopped).
    """

    true_stops: int
    detected_stops: int
    missed: int
    false_stops: int
    precision: float
    recall: float
    f1: float
    onset_latency_s: float
    stop_latency_s: float
    per_stop: tuple[tuple[float, float, bool, float], ...] = ()

    def summary(self) -> str:
        """One line for a person: "3/4 found, 0 false, sample F1 0.912, move-onset latency
        +0.42 s, stop latency +1.10 s", with "n/a" for what no stop could measure."""

        def seconds(value: float) -> str:
            return f"{value:+.2f} s" if math.isfinite(value) else "n/a"

        f1 = f"{self.f1:.3f}" if math.isfinite(self.f1) else "n/a"
        return (
            f"{self.true_stops - self.missed}/{self.true_stops} found, {self.false_stops} false, "
            f"sample F1 {f1}, move-onset latency {seconds(self.onset_latency_s)}, "
            f"stop latency {seconds(self.stop_latency_s)}"
        )


def stop_scores(
    t: NDArray[np.float64],
    true_stopped: NDArray[np.bool_],
    detected: NDArray[np.bool_],
    weights: NDArray[np.float64] | None = None,
) -> StopScores:
    """Per-stop hits and misses, false stops, sample-level F1 and latencies.

    ``weights`` (default 1) is the number of samples each row stands for: a run that keeps only
    the rows where either mask changes (and the first and last) weighs each by the samples up
    to the next kept one, and gets the same scores as from every sample.
    """
    w = np.ones(len(t)) if weights is None else np.asarray(weights, float)
    truth_runs, found_runs = intervals(true_stopped), intervals(detected)

    def overlaps(run: tuple[int, int], others: list[tuple[int, int]]) -> list[tuple[int, int]]:
        return [o for o in others if o[0] <= run[1] and run[0] <= o[1]]

    missed = sum(not overlaps(r, found_runs) for r in truth_runs)
    false = sum(not overlaps(r, truth_runs) for r in found_runs)
    tp = float(np.sum(w[true_stopped & detected]))
    found, true = float(w[detected].sum()), float(w[true_stopped].sum())
    precision = tp / found if found > 0 else math.nan  # nothing detected: no precision
    recall = tp / true if true > 0 else math.nan  # nothing to find: no recall
    if found == 0 and true == 0:  # no stop and none detected: nothing to score
        f1 = math.nan
    elif tp == 0:  # every true stop sample missed, or every detected one false
        f1 = 0.0
    else:
        f1 = 2 * precision * recall / (precision + recall)
    onset, stop = [], []
    per_stop = tuple(
        (
            float(t[a]),
            float(t[b]),
            bool(overlaps((a, b), found_runs)),
            float(np.average(detected[a : b + 1], weights=w[a : b + 1])),
        )
        for a, b in truth_runs
    )
    for run in truth_runs:
        match = overlaps(run, found_runs)
        if not match:
            continue
        if run[1] < len(t) - 1:
            onset.append(t[match[-1][1]] - t[run[1]])
        if run[0] > 0:
            stop.append(t[match[0][0]] - t[run[0]])
    return StopScores(
        true_stops=len(truth_runs),
        detected_stops=len(found_runs),
        missed=missed,
        false_stops=false,
        precision=precision,
        recall=recall,
        f1=f1,
        onset_latency_s=float(np.median(onset)) if onset else float("nan"),
        stop_latency_s=float(np.median(stop)) if stop else float("nan"),
        per_stop=per_stop,
    )


def _epochs(t: NDArray[np.float64], rate_hz: float | None) -> NDArray[np.intp]:
    """Rows of a table on the clock ``t`` at whole multiples of 1 / ``rate_hz`` (all if None)."""
    if rate_hz is None:
        return np.arange(len(t))
    epochs = np.arange(np.ceil(t[0] * rate_hz), np.floor(t[-1] * rate_hz) + 1) / rate_hz
    return np.clip(np.searchsorted(t, epochs - 1e-9), 0, len(t) - 1)


def aligned_heading_rms(estimates: pd.DataFrame, truth: pd.DataFrame) -> float:
    """Heading RMS error (deg) at 1 Hz with the heading aligned to truth at the first epoch, as
    the kept-aside drives are measured against GNSS: what the estimate adds after start-up."""
    index = _epochs(truth["t"].to_numpy(), 1.0)
    error = estimates["yaw"].to_numpy()[index] - truth["yaw"].to_numpy()[index]
    return float(np.degrees(np.sqrt(np.mean(wrap_angle(error - error[0]) ** 2))))


def score(
    estimates: pd.DataFrame,
    truth: pd.DataFrame,
    *,
    rate_hz: float | None = 1.0,
    epochs: NDArray[np.intp] | None = None,
    distance: float | None = None,
) -> Metrics:
    """Errors of ``estimates`` against ``truth`` (both with DESIGN.md's columns, same clock).

    ``rate_hz`` = 1 compares at whole seconds as the paper did with its 1 Hz DGPS; None compares
    every sample. Heading errors are wrapped to (-180°, 180°]. The final position is the last
    rows'. A run that keeps only some rows (a log read in parts, :mod:`fuzzynav.streaming`)
    gives the rows to compare, ``epochs``, in place of ``rate_hz``, and the truth's path length
    ``distance`` (m), which its rows alone would shorten.
    """
    index = _epochs(truth["t"].to_numpy(), rate_hz) if epochs is None else epochs
    est = estimates.iloc[index]
    tru = truth.iloc[index]
    end = truth.iloc[-1]
    final = float(
        np.hypot(
            estimates["north"].iloc[-1] - end["north"], estimates["east"].iloc[-1] - end["east"]
        )
    )
    if distance is None:
        distance = float(np.hypot(np.diff(truth["north"]), np.diff(truth["east"])).sum())
    return metrics(
        np.degrees(wrap_angle(est["yaw"].to_numpy() - tru["yaw"].to_numpy())),
        est["speed"].to_numpy() - tru["speed"].to_numpy(),
        final,
        distance,
        pitch_deg=np.degrees(est["pitch"].to_numpy() - tru["pitch"].to_numpy()),
        roll_deg=np.degrees(est["roll"].to_numpy() - tru["roll"].to_numpy()),
    )


@dataclass(frozen=True)
class Robustness:
    """What issue 8's robustness matrix asks of one drive (degrees, m/s, m).

    Attributes
    ----------
    false_stops : int
        Detected stops that overlap no true stop.
    missed_stops : int
        True stops of at least ``min_stop_s`` that no detected stop overlaps.
    long_stops : int
        True stops of at least ``min_stop_s``.
    heading_rms_deg, gyro_heading_rms_deg : float
        Heading RMS error of the fused estimate and of the gyro-only baseline, at 1 Hz.
    aligned_heading_rms_deg, aligned_gyro_heading_rms_deg : float
        The same with each heading aligned to truth at the first epoch
        (:func:`aligned_heading_rms`): both share the start-up heading, so this is what the
        fusion, or the gyros, add to it; the acceptance compares these.
    pitch_max_deg, roll_max_deg : float
        Largest |pitch| and |roll| error of the fused estimate, at 1 Hz.
    gyro_pitch_max_deg, gyro_roll_max_deg : float
        The same for the gyro-only baseline.
    speed_rms : float
        Speed RMS error of the fused estimate (m/s), at 1 Hz.
    final_position : float
        Final 2D position error of the fused estimate (m).
    """

    false_stops: int
    missed_stops: int
    long_stops: int
    heading_rms_deg: float
    gyro_heading_rms_deg: float
    aligned_heading_rms_deg: float
    aligned_gyro_heading_rms_deg: float
    pitch_max_deg: float
    roll_max_deg: float
    gyro_pitch_max_deg: float
    gyro_roll_max_deg: float
    speed_rms: float
    final_position: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def robustness(
    estimates: pd.DataFrame,
    baseline: pd.DataFrame,
    truth: pd.DataFrame,
    *,
    min_stop_s: float = 3.0,
) -> Robustness:
    """Score a fused estimate and its gyro-only baseline against truth for the robustness matrix.

    A true stop counts as missed only if it lasts ``min_stop_s`` (s) or more; shorter ones may
    be found or not, but a detected stop that overlaps no true stop at all is false.
    """
    t = truth["t"].to_numpy()
    stopped = truth["moving"].to_numpy() == 0
    stops = stop_scores(t, stopped, estimates["moving"].to_numpy() == 0)
    long = [(a, b, hit) for a, b, hit, _ in stops.per_stop if b - a >= min_stop_s - 1e-9]
    fused, gyro = score(estimates, truth), score(baseline, truth)
    return Robustness(
        false_stops=stops.false_stops,
        missed_stops=sum(not hit for *_, hit in long),
        long_stops=len(long),
        heading_rms_deg=fused.heading_rms_deg,
        gyro_heading_rms_deg=gyro.heading_rms_deg,
        aligned_heading_rms_deg=aligned_heading_rms(estimates, truth),
        aligned_gyro_heading_rms_deg=aligned_heading_rms(baseline, truth),
        pitch_max_deg=fused.pitch_max_deg,
        roll_max_deg=fused.roll_max_deg,
        gyro_pitch_max_deg=gyro.pitch_max_deg,
        gyro_roll_max_deg=gyro.roll_max_deg,
        speed_rms=fused.speed_rms,
        final_position=fused.final_position,
    )
