"""Evaluation against a reference the way the paper does: GNSS at ~1 Hz (or a CAN speed).

Estimates and reference are put on a common clock at the reference's fixes (the paper downsampled
to its 1 Hz DGPS). The reference heading is the GNSS course while moving, held while stopped (as
the paper); lat/lon go to the local tangent plane with pymap3d, origin shifted to the reference's
position at the estimate's first sample (the estimate's own origin). Speed is scored against the
speed reference (a CAN bus) when the log has one, else the GNSS speed; stops are the reference's
(speed below ``stop_speed`` for at least ``min_stop_s``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.metrics import UNITS as METRIC_UNITS
from fuzzynav.metrics import Metrics, metrics
from fuzzynav.rotations import wrap_angle
from fuzzynav.runs import intervals
from fuzzynav.scoring import StopScores, stop_scores
from fuzzynav.sensorlog import SensorLog


@dataclass(frozen=True)
class EvaluationSettings:
    """How the reference is read.

    Parameters
    ----------
    moving_speed : float
        The GNSS course is a heading reference only above this speed (m/s), or, for a vehicle
        whose reference never reaches it (a robot), above ``slow_fraction`` of its 95th
        percentile speed.
    slow_fraction : float
        See ``moving_speed``.
    stop_speed : float
        The GNSS speed counts the vehicle stopped below this speed (m/s) ...
    measured_stop_speed : float
        ... and a speed the vehicle measured itself (CAN, wheel odometry), which reads zero at
        rest, below this one (m/s) ...
    min_stop_s : float
        ... held for at least this long (s).
    """

    moving_speed: float = 2.0
    slow_fraction: float = 0.5
    stop_speed: float = 0.5
    measured_stop_speed: float = 0.1
    min_stop_s: float = 2.0


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Fused and baseline metrics, stop detection and the error series over time."""

    fused: Metrics
    baseline: Metrics | None
    stops: StopScores
    series: pd.DataFrame
    speed_source: str
    distance: float
    odometry: pd.DataFrame | None = None
    odometry_final: dict[str, float] | None = None

    def to_dict(self) -> dict:
        """metrics.json: the metrics, their units, and each reference stop as a record."""
        stops = asdict(self.stops)
        stops["per_stop"] = [
            {"t_start": a, "t_end": b, "found": hit, "detected_fraction": share}
            for a, b, hit, share in self.stops.per_stop
        ]
        return {
            "fused": self.fused.as_dict(),
            "baseline": self.baseline.as_dict() if self.baseline else None,
            "stops": stops,
            "speed_source": self.speed_source,
            "distance_m": self.distance,
            **(
                {"final_position_vs_odometry_m": self.odometry_final}
                if self.odometry_final is not None
                else {}
            ),
            "units": UNITS,
        }

    def errors_table(self) -> pd.DataFrame:
        """errors.csv: the reference and the errors at each reference epoch, in the units a person
        reads (heading in degrees, speed m/s, position m), fused and ``baseline_``."""
        names = {
            "t": "t_s",
            "heading_ref": "heading_ref_deg",
            "speed_ref": "speed_ref_mps",
            "north_ref": "north_ref_m",
            "east_ref": "east_ref_m",
        }
        for prefix in ("", "baseline_"):
            names |= {
                f"{prefix}heading_error": f"{prefix}heading_error_deg",
                f"{prefix}speed_error": f"{prefix}speed_error_mps",
                f"{prefix}position_error": f"{prefix}position_error_m",
            }
        columns = {}
        for name, values in self.series.items():
            values = values.to_numpy()
            angle = name.startswith(("heading", "baseline_heading"))
            columns[names.get(name, name)] = np.degrees(values) if angle else values
        return pd.DataFrame(columns, copy=False)  # the series' own arrays, but the angles


UNITS = {
    **METRIC_UNITS,
    "final_position_vs_odometry_m": "m (to the end of the vehicle's own track)",
    "epochs": "reference fixes compared",
    "onset_latency_s, stop_latency_s, t_start, t_end": "s",
    "precision, recall, f1, detected_fraction": "fraction of samples",
    "distance_m": "m",
}


def reference_positions(reference: pd.DataFrame) -> NDArray[np.float64]:
    """North/east (m) of the reference fixes: its own columns, or lat/lon to the tangent plane at
    the first fix (pymap3d, WGS84)."""
    if {"north", "east"} <= set(reference.columns):
        return reference[["north", "east"]].to_numpy()
    import pymap3d

    lat, lon = reference["lat"].to_numpy(), reference["lon"].to_numpy()
    alt = reference["alt"].to_numpy() if "alt" in reference else np.zeros_like(lat)
    n, e, _ = pymap3d.geodetic2ned(lat, lon, alt, lat[0], lon[0], alt[0])
    return np.stack([np.asarray(n), np.asarray(e)], axis=1)


def reference_heading(reference: pd.DataFrame, moving_speed: float) -> NDArray[np.float64]:
    """Course (rad) where the reference moves faster than ``moving_speed``, held while slower;
    NaN before the first such fix."""
    if "course" not in reference:
        raise FuzzynavError("the reference has no course column: no heading reference")
    course = reference["course"].to_numpy().astype(float)
    fast = (
        reference["speed"].to_numpy() >= moving_speed
        if "speed" in reference
        else np.ones(course.size, bool)
    )
    return pd.Series(np.where(fast, course, np.nan)).ffill().to_numpy()


def _interp_angle(t: NDArray, t_src: NDArray, angle: NDArray) -> NDArray:
    return wrap_angle(np.interp(t, t_src, np.unwrap(angle)))


def _errors(
    estimates: pd.DataFrame,
    epochs: NDArray,
    heading_ref: NDArray,
    speed_ref: NDArray,
    position_ref: NDArray,
) -> list[tuple[str, NDArray]]:
    """Heading (rad, wrapped), speed (m/s) and 2D position (m) errors at the epochs."""
    t = estimates["t"].to_numpy()
    yaw = _interp_angle(epochs, t, estimates["yaw"].to_numpy())
    north = np.interp(epochs, t, estimates["north"].to_numpy())
    east = np.interp(epochs, t, estimates["east"].to_numpy())
    return [
        ("heading_error", wrap_angle(yaw - heading_ref)),
        ("speed_error", np.interp(epochs, t, estimates["speed"].to_numpy()) - speed_ref),
        ("position_error", np.hypot(north - position_ref[:, 0], east - position_ref[:, 1])),
    ]


def _metrics(errors: dict[str, NDArray], heading_ref: NDArray, distance: float) -> Metrics:
    return metrics(
        np.degrees(errors["heading_error"][np.isfinite(heading_ref)]),
        errors["speed_error"],
        float(errors["position_error"][-1]),
        distance,
    )


def stop_reference(
    log: SensorLog, settings: EvaluationSettings | None = None
) -> tuple[str, NDArray[np.float64], NDArray[np.float64], float]:
    """The speed the true stops are read from: its source (``"speed reference"`` or
    ``"GNSS speed"``), times (s), speeds (m/s), and the speed (m/s) below which it counts the
    vehicle stopped.

    Raises
    ------
    FuzzynavError
        Neither a speed reference nor a reference with speed.
    """
    settings = settings or EvaluationSettings()
    if log.speed_reference is not None:
        t, v = log.speed_reference["t"], log.speed_reference["speed"]
        return "speed reference", t.to_numpy(), v.to_numpy(), settings.measured_stop_speed
    if log.reference is not None and "speed" in log.reference:
        t, v = log.reference["t"], log.reference["speed"]
        return "GNSS speed", t.to_numpy(), v.to_numpy(), settings.stop_speed
    raise FuzzynavError(f"{log.metadata.source}: the reference has no speed")


class Evaluator:
    """The evaluation of an estimate whose rows come in parts (a log read in parts), against
    ``log``'s reference: :meth:`add` each part's rows, then :meth:`finish`. Only the errors at
    the reference's epochs are kept. :func:`evaluate` is the one-part case.

    Parameters
    ----------
    log : SensorLog
        The reference (and speed reference) and metadata; its IMU table is not used.
    t0 : float
        The estimate's first sample (s), where its track starts at (0, 0).
    settings : EvaluationSettings, optional

    Raises
    ------
    FuzzynavError
        The log has no reference, or one without speed.
    """

    def __init__(self, log: SensorLog, t0: float, settings: EvaluationSettings | None = None):
        self.settings = settings = settings or EvaluationSettings()
        self.log = log
        ref = log.reference
        if ref is None:
            raise FuzzynavError(f"{log.metadata.source}: no reference to evaluate against")
        self.t0 = t0
        self.epochs = ref["t"].to_numpy()
        positions = reference_positions(ref)
        # the estimate starts at (0, 0) at t0: shift the reference there
        origin = np.array([np.interp(t0, ref["t"], positions[:, k]) for k in range(2)])
        self.position_ref = positions - origin
        moving_speed = settings.moving_speed
        if "speed" in ref:
            top = float(np.percentile(ref["speed"], 95))
            if top > 0:
                moving_speed = min(moving_speed, settings.slow_fraction * top)
        self.heading_ref = reference_heading(ref, moving_speed)
        self.source, self.speed_t, self.speed_v, self.threshold = stop_reference(log, settings)
        self.speed_ref = np.interp(self.epochs, self.speed_t, self.speed_v)
        self._last_t = -np.inf
        self._last: dict[str, pd.DataFrame] = {}
        # the epochs compared so far, first to stop - 1: from t0 on, each part's after the last's
        self._first = self._stop = int(np.searchsorted(self.epochs, t0, "left"))
        self._errors: dict[str, list[dict[str, NDArray]]] = {"": [], "baseline_": []}

    def slow(self, t: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Where the speed reference counts the vehicle stopped, at times ``t`` (s)."""
        return np.interp(t, self.speed_t, self.speed_v) < self.threshold

    def add(self, estimates: pd.DataFrame, baseline: pd.DataFrame | None = None) -> None:
        """Take the next rows of the estimate (and of the gyro-only baseline, the same rows)."""
        if not len(estimates):
            return
        t = estimates["t"].to_numpy()
        # the epochs after the last part's, up to the rows' end (the reference's t increases)
        first = self._stop
        self._stop = max(first, int(np.searchsorted(self.epochs, t[-1], "right")))
        used = slice(first, self._stop)
        refs = (self.heading_ref[used], self.speed_ref[used], self.position_ref[used])
        for prefix, solution in (("", estimates), ("baseline_", baseline)):
            if solution is None:
                continue
            rows = solution[["t", "yaw", "speed", "north", "east"]]
            joined = pd.concat([self._last[prefix], rows]) if prefix in self._last else rows
            self._errors[prefix].append(dict(_errors(joined, self.epochs[used], *refs)))
            self._last[prefix] = rows.iloc[-1:]
        self._last_t = float(t[-1])

    def finish(
        self,
        t: NDArray[np.float64],
        detected: NDArray[np.bool_],
        weights: NDArray[np.float64] | None = None,
    ) -> Evaluation:
        """The evaluation, with the stops scored at the times ``t`` (s) where the estimate
        says ``detected`` (stopped); ``weights`` as :func:`~fuzzynav.scoring.stop_scores`.
        Call it once: it lets go of the parts' errors as it joins them.

        Raises
        ------
        FuzzynavError
            Fewer than two reference epochs fell within the estimate.
        """
        used = slice(self._first, self._stop)  # views of the reference's arrays, not copies
        if self._stop - self._first < 2:
            ref = self.log.reference
            raise FuzzynavError(
                f"{self.log.metadata.source}: the reference "
                f"({ref['t'].iloc[0]:.1f}-{ref['t'].iloc[-1]:.1f} s) does not overlap the "
                f"estimates ({self.t0:.1f}-{self._last_t:.1f} s)"
            )
        epochs, heading_ref = self.epochs[used], self.heading_ref[used]
        position_ref = self.position_ref[used]
        distance = float(np.hypot(*np.diff(position_ref, axis=0).T).sum())
        columns = {
            "t": epochs,
            "heading_ref": heading_ref,
            "speed_ref": self.speed_ref[used],
            "north_ref": position_ref[:, 0],
            "east_ref": position_ref[:, 1],
        }
        solutions = {}
        for prefix, parts in self._errors.items():
            if parts:
                errors = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
                parts.clear()  # the parts' arrays go as their joins arrive
                solutions[prefix] = _metrics(errors, heading_ref, distance)
                columns.update((prefix + name, values) for name, values in errors.items())
        series = pd.DataFrame(columns, copy=False)  # in one go, each column's array kept
        # stops at the estimates' rate against the reference speed
        slow = self.slow(t)
        true_stopped = np.zeros_like(slow)
        for a, b in intervals(slow):
            if t[b] - t[a] >= self.settings.min_stop_s:
                true_stopped[a : b + 1] = True
        return Evaluation(
            fused=solutions[""],
            baseline=solutions.get("baseline_"),
            stops=stop_scores(t, true_stopped, detected, weights),
            series=series,
            speed_source=self.source,
            distance=distance,
        )


def evaluate(
    estimates: pd.DataFrame,
    log: SensorLog,
    *,
    baseline: pd.DataFrame | None = None,
    settings: EvaluationSettings | None = None,
) -> Evaluation:
    """Score ``estimates`` (and ``baseline``) against ``log``'s reference (and speed reference,
    and odometry).

    Raises
    ------
    FuzzynavError
        The log has no reference, or the reference does not overlap the estimates.
    """
    t = estimates["t"].to_numpy()
    evaluator = Evaluator(log, float(t[0]), settings)
    evaluator.add(estimates, baseline)
    evaluation = evaluator.finish(t, estimates["moving"].to_numpy() == 0)
    if log.odometry is None:
        return evaluation
    epochs = evaluation.series["t"].to_numpy()
    positions = evaluation.series[["north_ref", "east_ref"]].to_numpy()
    odometry = aligned_odometry(log.odometry, t[0], epochs, positions)
    end = np.array([np.interp(t[-1], odometry["t"], odometry[c]) for c in ("north", "east")])
    odometry_final = {
        name: float(np.hypot(*(solution[["north", "east"]].to_numpy()[-1] - end)))
        for name, solution in (("fused", estimates), ("baseline", baseline))
        if solution is not None
    }
    return replace(evaluation, odometry=odometry, odometry_final=odometry_final)


def aligned_odometry(
    odometry: pd.DataFrame, t0: float, epochs: NDArray, positions: NDArray
) -> pd.DataFrame:
    """The vehicle's own track (``t north east``) shifted to start at (0, 0) at ``t0`` and rotated
    about that start onto the reference ``positions`` at ``epochs`` (least squares; both relative
    to the first sample), so the two can be drawn and compared on one map."""
    track = np.column_stack(
        [
            odometry[c].to_numpy() - np.interp(t0, odometry["t"], odometry[c])
            for c in ("north", "east")
        ]
    )
    at_fixes = np.column_stack([np.interp(epochs, odometry["t"], track[:, k]) for k in range(2)])
    # the angle that best turns the odometry onto the reference (2D Procrustes about the start)
    cross = float(np.sum(at_fixes[:, 0] * positions[:, 1] - at_fixes[:, 1] * positions[:, 0]))
    dot = float(np.sum(at_fixes * positions))
    angle = np.arctan2(cross, dot)
    c, s = np.cos(angle), np.sin(angle)
    north = c * track[:, 0] - s * track[:, 1]
    east = s * track[:, 0] + c * track[:, 1]
    return pd.DataFrame({"t": odometry["t"].to_numpy(), "north": north, "east": east})
