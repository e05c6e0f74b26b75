"""The estimator's entry point: :func:`estimate` runs the paper's pipeline on a :class:`SensorLog`.

features (eq. 10-12) → fuzzy rating (Table 1) → stop/move (Table 2) → static solution per stop
(eq. 4-6, 13) → attitude while moving (eq. 1-3) → dead reckoning (eq. 7-9); plus the paper's "no
aid" baseline: the same log integrated from the gyros alone from the same initial attitude.
Beyond the paper, Table 1's breakpoints follow the log's vibration and Table 2's stops must pass
physical checks; where the confirmed stops' own accumulated jerk reads above Low, the
breakpoints are raised and Table 2 and the checks run once more (:func:`.adaptation.rest_scale`).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.adaptation import (
    Adaptation,
    adapt_to_vibration,
    motion_shake,
    rate_scatter,
    rest_scale,
)
from fuzzynav.estimator.attitude import moving_segment
from fuzzynav.estimator.baseline import gyro_only
from fuzzynav.estimator.calibration import (
    MIN_HEADING_COVERAGE_DEG,
    Calibration,
    expected_field_for,
    heading_coverage_deg,
)
from fuzzynav.estimator.confirmation import Candidate, confirm_stops
from fuzzynav.estimator.deadreckoning import dead_reckon, track
from fuzzynav.estimator.euler import integrate_gyros
from fuzzynav.estimator.features import Features, compute_features, jerk
from fuzzynav.estimator.frames import estimates_frame
from fuzzynav.estimator.fuzzy import FuzzyEngine, FuzzyOutput
from fuzzynav.estimator.integrity import (
    CIRCLE_LEVELLED,
    GYRO_ATTITUDE,
    LEVELLED,
    MAGNETIC_DRIFT,
    NO_DRIFT_RATE,
    QUALITY_BITS,
    SPEED_AT_ZERO,
    SPEED_LIMITED,
    SPEED_TREND,
    SPEED_UNAIDED,
    TILT_HELD,
    TURN_SPEED,
    combine_drift_rates,
    heading_disagreement,
    heading_drift_sigma,
    hold_tilt,
    level_gyros,
    level_in_circles,
    screen_drift_rates,
)
from fuzzynav.estimator.magdrift import magnetic_yaw_drift
from fuzzynav.estimator.motion import MotionDecision, decide_motion
from fuzzynav.estimator.result import STOP_COLUMNS, Result, check_estimable
from fuzzynav.estimator.selfcal import self_calibrate
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.estimator.smoothing import (
    CLAMP_SHARE,
    MISS_TOLERANCE,
    clamp_breaks,
    close_heading_on_stops,
    close_pitch_and_speed_on_stops,
    speed_trend_pitch,
)
from fuzzynav.estimator.speedaid import SpeedFixes, aid_speed, spin_rests, turn_speed_fixes
from fuzzynav.estimator.startup import initial_attitude, initial_speed, moving_start_tilt
from fuzzynav.estimator.static import StopSolution, solve_stop
from fuzzynav.runs import Segments, intervals, moving_average, samples
from fuzzynav.sensorlog import SensorLog


def estimate(
    log: SensorLog,
    settings: EstimatorSettings | None = None,
    *,
    calibration: Calibration | None = None,
    mode: str = "smoothed",
    progress: Callable[[int, int, float], None] | None = None,
) -> Result:
    """Run the paper's fuzzy expert-rule fusion and the gyro-only baseline on ``log``.

    Parameters
    ----------
    log : SensorLog
        IMU (and magnetometer) in body axes (x forward, y right, z down).
    settings : EstimatorSettings, optional
    calibration : Calibration, optional
        Hard/soft iron and eq. 6, made on another drive of the same installation
        (:func:`fuzzynav.estimator.calibration.calibrate`). Without it the raw
        field is used where its magnitude is plausible.
    mode : {"smoothed", "online", "closed"}
        ``"smoothed"`` (the default, the most accurate for a log on disk) uses the whole log:
        closures on the next stop, bracketing drift rates, the interpolated roll.
        ``"online"`` runs the causal :class:`~fuzzynav.estimator.online.OnlineEstimator` over
        it: every estimate depends only on the samples up to its declared latency after it.
        ``"closed"`` is the online estimate with each moving segment closed on the stop it
        arrives at (:mod:`~fuzzynav.estimator.closing`): the smoothing of one segment at a
        time, in memory bounded by ``online.closing_hold_s``.
    progress : callable, optional
        Called as ``progress(samples done, samples in all, samples per second)``: online after
        every :data:`~fuzzynav.estimator.online.PROGRESS_SAMPLES` samples; smoothed after each
        of its five whole-log stages (the stops found, solved, the moving solution, the
        baseline, the checks), each counted as a fifth of the samples.

    Returns
    -------
    Result

    Raises
    ------
    FuzzynavError
        A log too slow (below ``min_rate_hz``) or shorter than the accumulation window.
    """
    if mode in ("online", "closed"):
        from fuzzynav.estimator.online import estimate_online

        return estimate_online(
            log, settings, calibration=calibration, progress=progress, closing=mode == "closed"
        )
    if mode != "smoothed":
        raise FuzzynavError(f"mode = {mode!r}: choose 'smoothed', 'online' or 'closed'")
    settings = settings or EstimatorSettings()
    check_estimable(log, settings)
    t, rate = log.t, log.metadata.rate_hz
    stage = _StageProgress(len(t), 5, progress)
    notes: list[str] = []
    stops = _detect_stops(log, settings, notes)  # eq. 10-12, Table 1, Table 2, the checks
    stage.done()
    declination, expected = _field_context(log, calibration, notes)
    solutions, calibration, declination = _stop_solutions(  # eq. 4-6, 13 at each stop
        log, stops.segments, settings, calibration, declination, expected, notes
    )
    stage.done()
    initial, gravity0, start_notes = initial_attitude(
        log, solutions[0] if solutions else None, calibration, declination, expected, settings
    )
    notes += start_notes
    if not solutions:
        notes.append("no stop detected: gyro drift is not compensated")
    elif len(solutions) == 1 and solutions[0].start == 0 and solutions[0].end == len(t) - 1:
        notes.append("the vehicle never moved")
    v0, speed_note = initial_speed(log, bool(stops.moving[0]))
    if speed_note:
        notes.append(speed_note)
    reckon = _Reckoning(log, stops.segments, v0, settings)
    fused = _moving_solution(  # eq. 1-3 and 7-9 between the stops, closed on them
        log, stops.segments, solutions, initial, gravity0, settings, reckon, notes
    )
    stage.done()
    unusable = [
        s for s in solutions if s.used and log.mag is not None and not math.isfinite(s.heading)
    ]
    if unusable:
        notes.append(
            _unusable_magnetometer_note(unusable, solutions, fused.attitude[:, 2], calibration)
        )
    baseline = gyro_only(
        t,
        log.acc,
        log.gyr,
        initial,
        gravity0,
        v0,
        non_negative=settings.dead_reckoning.non_negative_speed,
    )
    stage.done()
    disagreement = (
        _integrity_checks(fused, stops.moving, solutions, baseline, reckon, rate, settings, notes)
        if settings.integrity.enabled
        else {}
    )
    stage.done()
    reported = fused.attitude.copy()
    if calibration is not None:  # the sensor's level tilt; eq. 7 above kept the sensor's own
        reported[:, 0] -= calibration.level_roll
        reported[:, 1] -= calibration.level_pitch
    estimates = estimates_frame(
        t, *reported.T, fused.speed, fused.north, fused.east, stops.fuzzy.rating, stops.moving
    )
    estimates["quality"] = fused.quality
    sigma = heading_drift_sigma(t, solutions, settings.integrity)
    sigma[(fused.quality & (NO_DRIFT_RATE | MAGNETIC_DRIFT)) > 0] = np.nan  # not modelled there
    estimates["heading_sigma"] = sigma
    return Result(
        estimates=estimates,
        baseline=baseline,
        stops=_stops_frame(solutions, stops.rejected, t),
        diagnostic_columns=_diagnostics(
            t,
            stops.features,
            stops.forward_jerk,
            stops.fuzzy,
            stops.decision,
            stops.moving,
            fused.turning,
            settings,
        ),
        notes=tuple(notes),
        settings=settings,
        integrity=_integrity_summary(fused.quality, rate, stops.rejected, solutions, disagreement),
        reference=log.reference,
        t0=float(t[0]),
    )


class _StageProgress:
    """``progress(done, total, per second)`` after each of ``stages`` whole-log stages, each a
    like share of the ``samples``."""

    def __init__(
        self, samples: int, stages: int, progress: Callable[[int, int, float], None] | None
    ) -> None:
        self.samples, self.stages, self.progress = samples, stages, progress
        self.finished = 0
        self.start = time.perf_counter()

    def done(self) -> None:
        self.finished += 1
        if self.progress is not None:
            done = self.samples * self.finished // self.stages
            self.progress(done, self.samples, done / max(1e-9, time.perf_counter() - self.start))


@dataclass(frozen=True)
class _Stops:
    """What the detection found: the features, Table 1's rating, Table 2's decision, the
    candidates the checks judged, and the samples that move (all but the confirmed stops)."""

    features: Features
    forward_jerk: NDArray[np.float64]
    fuzzy: FuzzyOutput
    decision: MotionDecision
    candidates: list[Candidate]
    moving: NDArray[np.bool_]

    @functools.cached_property
    def segments(self) -> Segments:
        """The stop/move segmentation every later stage takes, made here once."""
        return Segments(~self.moving)

    @property
    def rejected(self) -> list[Candidate]:
        return [c for c in self.candidates if not c.confirmed]


def _detect_stops(log: SensorLog, settings: EstimatorSettings, notes: list[str]) -> _Stops:
    """Eq. 10-12, Table 1 on the breakpoints scaled to the log's vibration, Table 2 and the
    physical checks; once more on breakpoints raised for the confirmed stops' rest where it reads
    above Low (:func:`.adaptation.rest_scale`). Says what it scaled and rejected in ``notes``."""
    t, acc, gyr, rate = log.t, log.acc, log.gyr, log.metadata.rate_hz
    features = compute_features(t, acc, settings.features)
    scatter = rate_scatter(gyr, rate, settings.vibration.rate_smoothing_s)  # shared by both
    adaptation = adapt_to_vibration(
        gyr, features.accumulated, rate, settings.fuzzy, settings.vibration, scatter
    )
    if adaptation.scale != 1.0:
        quiet = adaptation.scale < 1.0
        notes.append(
            f"a {'quiet' if quiet else 'rough'} vehicle: its moving samples' accumulated jerk "
            f"(median {adaptation.active_level:.2f} m/s² over {adaptation.active_s:.0f} s of "
            f"certain motion) is {'below' if quiet else 'above'} the start of Table 1's High, "
            f"so the membership breakpoints are scaled by {adaptation.scale:.2f}"
        )
    forward_lag = samples(settings.motion.forward_jerk_timescale_s, rate)
    forward_jerk = jerk(t, acc[:, :1], forward_lag)[:, 0]
    shared = scatter if settings.vibration.rate_smoothing_s == 0.2 else None
    shaking = None  # the scatters at 0.2 s, and the log's certain motion's level of them
    if shared is not None:
        force = rate_scatter(acc, rate, settings.vibration.rate_smoothing_s)
        motion = motion_shake(shared, force, rate, settings.vibration)
        shaking = (shared, force, motion if settings.vibration.enabled else None)
    found = _find_stops(log, features.accumulated, forward_jerk, adaptation, settings, shaking)
    at_rest = rest_scale(
        features.accumulated, ~found[3], adaptation, settings.fuzzy, settings.vibration
    )
    if at_rest.scale != adaptation.scale:
        notes.append(
            f"the confirmed stops' accumulated jerk reads above Low at the scale of the motion "
            f"({adaptation.scale:.2f}): the breakpoints are scaled by {at_rest.scale:.2f} so that "
            "the engine's shake at rest reads Low"
        )
        found = _find_stops(log, features.accumulated, forward_jerk, at_rest, settings, shaking)
    stops = _Stops(features, forward_jerk, *found)
    if not stops.decision.decided:
        notes.append("the rating never reached a decision (0.05 or 0.95): treated as moving")
    if stops.rejected:
        notes.append(
            f"{len(stops.rejected)} of {len(stops.candidates)} candidate stops rejected by the "
            "physical checks (stops.csv says why); their samples count as moving"
        )
    return stops


def _field_context(
    log: SensorLog, calibration: Calibration | None, notes: list[str]
) -> tuple[float, float | None]:
    """The declination (rad) the stops' headings add, from the World Magnetic Model at the log's
    place and date (none where eq. 6's bias carries it), and the field's expected size (µT)."""
    wmm = expected_field_for(log)
    declination = wmm[1] if wmm is not None else 0.0
    expected = float(np.linalg.norm(wmm[0])) if wmm is not None else None
    if calibration is not None and not calibration.declination_included:
        declination = 0.0  # eq. 6's bias carries it
    elif wmm is None:
        notes.append(
            "place/date unknown: no World Magnetic Model declination (heading is magnetic)"
        )
    if log.mag is None:
        notes.append("no magnetometer: heading from the drift-compensated gyros only")
    return declination, expected


def _stop_solutions(
    log: SensorLog,
    segments: Segments,
    settings: EstimatorSettings,
    calibration: Calibration | None,
    declination: float,
    expected: float | None,
    notes: list[str],
) -> tuple[list[StopSolution], Calibration | None, float]:
    """Every stop's static solution (eq. 4-6, 13), its drift rate screened and combined; without
    a calibration, the log's own (:func:`.selfcal.self_calibrate`) where its stops allow one.
    Returns the solutions and the calibration and declination they used."""

    def solve(calibration: Calibration | None, declination: float):
        solutions = [
            solve_stop(
                log.t,
                log.acc,
                log.gyr,
                log.mag,
                a,
                b,
                settings=settings.static,
                calibration=calibration,
                expected_field=expected,
                declination=declination,
                rate=log.metadata.rate_hz,
                full_euler=settings.attitude.full_euler,
            )
            for a, b in segments.stops
        ]
        solutions, screened = screen_drift_rates(solutions, settings.integrity)
        solutions, combined = combine_drift_rates(
            solutions, settings.integrity, (float(log.t[0]), float(log.t[-1]))
        )
        return solutions, screened + combined

    solutions, rate_notes = solve(calibration, declination)
    if calibration is None:
        own, note = self_calibrate(
            log, segments.stopped, solutions, declination, settings.self_calibration
        )
        if note:
            notes.append(note)
        if own is not None:
            calibration = own
            declination = declination if own.declination_included else 0.0
            solutions, rate_notes = solve(calibration, declination)
    notes += rate_notes
    return solutions, calibration, declination


class _Reckoning:
    """Eq. 7-9 on an attitude, from the initial speed ``v0`` (m/s), the stops held at zero; the
    clamped speed of a segment no stop ends corrected by the turns' speed fixes
    (:mod:`.speedaid`), once :attr:`fixes` are known. :attr:`aided` marks the samples they
    corrected."""

    def __init__(
        self, log: SensorLog, segments: Segments, v0: float, settings: EstimatorSettings
    ) -> None:
        self.log, self.segments, self.v0, self.settings = log, segments, v0, settings
        self.fixes: pd.DataFrame | None = None
        self.aided = np.zeros(len(log.t), bool)

    def __call__(
        self,
        attitude: NDArray[np.float64],
        gravity: NDArray[np.float64],
        non_negative: bool | None = None,
        max_speed: float = np.inf,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Speed (m/s, at most ``max_speed``), north and east (m)."""
        t, settings = self.log.t, self.settings
        if non_negative is None:
            non_negative = settings.dead_reckoning.non_negative_speed
        speed, north, east = dead_reckon(
            t,
            self.log.acc[:, 0],
            attitude[:, 1],
            attitude[:, 2],
            gravity,
            self.segments,
            non_negative,
            self.v0,
            max_speed=max_speed,
        )
        if self.fixes is None or not len(self.fixes) or not non_negative:
            return speed, north, east
        speed, changed = aid_speed(
            t, speed, self.segments, self.fixes, settings.speed_aid, float(np.median(gravity))
        )
        self.aided[:] = changed
        speed = np.minimum(speed, max_speed)
        return (speed, *track(t, speed, attitude[:, 1], attitude[:, 2]))


@dataclass
class _Moving:
    """The fused solution: attitude (n, 3; rad), the turning flags, gravity (m/s²) and quality
    bits per sample, the drift rates applied (n, 3; rad/s), speed (m/s), north and east (m)."""

    attitude: NDArray[np.float64]
    turning: NDArray[np.bool_]
    gravity: NDArray[np.float64]
    quality: NDArray[np.int16]
    applied: NDArray[np.float64]
    speed: NDArray[np.float64]
    north: NDArray[np.float64]
    east: NDArray[np.float64]


def _moving_solution(
    log: SensorLog,
    segments: Segments,
    solutions: list[StopSolution],
    initial: NDArray[np.float64],
    gravity0: float,
    settings: EstimatorSettings,
    reckon: _Reckoning,
    notes: list[str],
) -> _Moving:
    """Eq. 1-3 between the stops and eq. 7-9 on it; a second pass takes ω_z V (the first pass's
    speed) off f_y; the magnetometer's drift where no stop gave a rate; pitch and speed closed on
    the stops (and a skid-steer vehicle's spins in place); the pitch of a last segment that no
    stop ends levelled on its speed's trend; and where nothing bounds the speed, the roll given
    out carried by the gyros through the curves (:func:`.attitude.moving_segment`)."""
    t, acc, gyr, rate = log.t, log.acc, log.gyr, log.metadata.rate_hz
    passes = (
        2 if settings.attitude.centripetal_correction and not settings.attitude.full_euler else 1
    )
    speed = None
    for _ in range(passes):  # the second pass removes ω_z·V (first-pass speed) from f_y
        attitude, turning, gravity, quality, applied = _fused_attitude(
            t, acc, gyr, segments, solutions, initial, gravity0, settings, rate, speed
        )
        if reckon.fixes is None and settings.speed_aid.enabled:  # the roll gyro less its drift
            open_end = _unaided(t, segments, 0.0)  # the only segment the fixes correct
            reckon.fixes = turn_speed_fixes(
                t, acc, _roll_compensated(gyr, applied), open_end, settings.speed_aid, rate
            )
        speed, north, east = reckon(attitude, gravity)
    reported = None  # the roll given out where nothing bounds the speed (attitude.moving_segment)
    if settings.integrity.enabled and passes == 2:
        unbounded = _unbounded(t, segments, reckon.fixes, settings.integrity.max_unaided_s)
        if unbounded.any():
            reported = _fused_attitude(
                t, acc, gyr, segments, solutions, initial, gravity0, settings, rate, speed,
                unbounded,
            )[0][:, 0]  # fmt: skip
    mag = log.mag
    if settings.integrity.enabled and mag is not None and not any(s.rate_used for s in solutions):
        notes += _magnetic_drift(t, mag, segments, attitude, applied, quality, settings)
        speed, north, east = reckon(attitude, gravity)
    if settings.attitude.pitch_speed_closure and solutions:
        arrivals = {s.start: s.pitch for s in solutions if s.used}

        def unclamped(pitch: NDArray[np.float64]) -> NDArray[np.float64]:
            return reckon(np.column_stack([attitude[:, 0], pitch, attitude[:, 2]]), gravity, False)[
                0
            ]

        spins = spin_rests(
            t, acc, _roll_compensated(gyr, applied), segments.moving, settings.speed_aid, rate
        )
        before = attitude[:, 1].copy()
        close_pitch_and_speed_on_stops(
            t, attitude[:, 1], segments.moves, arrivals, unclamped, gravity, anchors=spins
        )
        if spins:
            notes.append(
                f"the speed was also closed on {len(spins)} turns in place (a skid-steer vehicle "
                "spinning: no speed, its tilt from the accelerometers)"
            )
        speed, north, east = reckon(attitude, gravity)
        broken = [
            (a, b)
            for a, b in segments.moves
            if b + 1 in arrivals and clamp_breaks(speed[a : b + 1], 0.0)
        ]
        if broken:
            for a, b in broken:
                attitude[a : b + 1, 1] = before[a : b + 1]
            speed, north, east = reckon(attitude, gravity)
            notes.append(
                f"the pitch and speed closure of {len(broken)} segment(s) left as before it: "
                f"closed, eq. 7 sat at 0 for more than {CLAMP_SHARE:.0%} of it and did not reach "
                f"rest at its stop (within {MISS_TOLERANCE:g} m/s)"
            )
    if settings.integrity.enabled and settings.integrity.speed_trend and solutions:
        note = _level_open_end(t, segments, attitude, gravity, quality, reckon, settings)
        if note:
            notes.append(note)
            speed, north, east = reckon(attitude, gravity)
    if reported is not None:  # the stages above keep the roll eq. 2 was integrated on: with this
        attitude[:, 0] = reported  # one the magnetometer's trend came out worse (docs)
    return _Moving(attitude, turning, gravity, quality, applied, speed, north, east)


def _level_open_end(
    t: NDArray[np.float64],
    segments: Segments,
    attitude: NDArray[np.float64],
    gravity: NDArray[np.float64],
    quality: NDArray[np.int16],
    reckon: _Reckoning,
    settings: EstimatorSettings,
) -> str:
    """The pitch of the log's last moving segment, if no stop ends it, it lasts
    ``integrity.level_min_s`` or more and its unclamped eq. 7 speed leaves what a land vehicle
    can do (beyond ± ``integrity.max_speed``: proof of a pitch drift), less the drift the speed's
    trend shows (:func:`.smoothing.speed_trend_pitch`; in place, twice, for eq. 7's sin θ); a
    note, or "" if nothing was applied. The trend assumes the true speed has no quadratic trend
    of its own, which a highway cruise's has not but a drive cut in mid-traffic may: where eq. 7
    is still physical, the true speed's own curve can outweigh the drift (a `calibration` drive
    cut 65 s into its motion: tactical speed RMS 0.08 → 1.6 m/s when levelled)."""
    integrity, open_end = settings.integrity, _open_end(segments, t.size)
    if open_end is None:
        return ""
    a, b = open_end
    origin = max(a - 1, 0)
    if t[b] - t[origin] < integrity.level_min_s:
        return ""
    g = float(np.median(gravity[a : b + 1]))
    speed = reckon(attitude, gravity, False)[0][origin : b + 1]
    if np.abs(speed).max() <= integrity.max_speed:
        return ""  # eq. 7 stays within what a land vehicle can do: no sign of a pitch drift
    total = sigma = 0.0
    for k in range(2):
        if k:
            speed = reckon(attitude, gravity, False)[0][origin : b + 1]
        drift, sigma = speed_trend_pitch(
            t[origin : b + 1], speed, g, integrity.speed_trend_significance
        )
        if not drift:
            break
        attitude[a : b + 1, 1] -= drift * (t[a : b + 1] - t[origin])
        total += drift
    if not total:
        return ""
    quality[a : b + 1] |= SPEED_TREND
    return (
        f"pitch drift {math.degrees(total):+.4f} ± {math.degrees(sigma):.4f} °/s from the speed's "
        f"trend over the last {t[b] - t[origin]:.0f} s, which no stop ends (quality bit 1024)"
    )


def _integrity_checks(
    fused: _Moving,
    moving: NDArray[np.bool_],
    solutions: list[StopSolution],
    baseline: pd.DataFrame,
    reckon: _Reckoning,
    rate: float,
    settings: EstimatorSettings,
    notes: list[str],
) -> dict:
    """The fused solution's own physics checked (in place; ``moving`` marks the samples that
    move): the speed limited to ``integrity.max_speed``, the quality bits of what could not be
    trusted, each said in ``notes``; returns how far the fused and gyro-only headings
    disagree."""
    integrity, t, quality = settings.integrity, reckon.log.t, fused.quality
    too_fast = fused.speed > integrity.max_speed
    if too_fast.any():
        fused.speed, fused.north, fused.east = reckon(
            fused.attitude, fused.gravity, max_speed=integrity.max_speed
        )
        quality[too_fast] |= SPEED_LIMITED
        notes.append(
            f"the speed exceeded {integrity.max_speed:g} m/s for {too_fast.sum() / rate:.1f} "
            "s and was limited there (quality bit 8)"
        )
    aided, fixes = reckon.aided, reckon.fixes
    quality[aided] |= TURN_SPEED
    if aided.any():
        notes.append(
            f"the speed of the segment no stop ends was corrected by "
            f"{int(np.sum((fixes.t >= t[aided][0]) & (fixes.t <= t[aided][-1])))} speed "
            f"fixes from turns, f_y = V ω_z (quality bit 512)"
        )
    unaided = _unaided(t, reckon.segments, integrity.max_unaided_s)
    quality[unaided] |= SPEED_UNAIDED
    if unaided.any():
        notes.append(
            f"the speed has no stop to close on for {unaided.sum() / rate:.0f} s (quality bit "
            f"256: more than {integrity.max_unaided_s:g} s into a moving segment no stop "
            "ends); eq. 7's error grows without bound there: treat the speed and track as "
            "uncertain by several m/s; the roll there is the gyros' through curves, closed on "
            "the straight road's (f_y's centripetal part ω_z V would take that speed)"
        )
    at_zero = moving & (fused.speed <= 0.0)
    quality[at_zero] |= SPEED_AT_ZERO
    if at_zero.any():
        notes.append(
            f"the speed is held at 0 m/s for {at_zero.sum() / rate:.1f} s while the vehicle "
            "is marked moving (quality bit 4): eq. 7 went below zero there, a sign of a "
            "pitch error or a missed stop"
        )
    for bit in (GYRO_ATTITUDE, TILT_HELD, LEVELLED, MAGNETIC_DRIFT, CIRCLE_LEVELLED):
        if (quality & bit).any():
            notes.append(
                f"{QUALITY_BITS[bit]}: {(quality & bit > 0).sum() / rate:.1f} s (quality bit {bit})"
            )
    headings = [(s.start, s.heading) for s in solutions if s.used and math.isfinite(s.heading)]
    gap, explained = heading_disagreement(
        t, fused.attitude[:, 2], baseline["yaw"].to_numpy(), fused.applied[:, 2], headings
    )
    disagreement = {
        "max_heading_gap_deg": math.degrees(gap),
        "explained_deg": math.degrees(explained),
        "unexplained": bool(gap > explained + integrity.heading_tolerance),
    }
    if disagreement["unexplained"]:
        notes.append(
            f"the fused and gyro-only headings differ by up to {math.degrees(gap):.1f}°, more "
            f"than the stops' drift rates and magnetometer headings explain "
            f"({math.degrees(explained):.1f}°): treat the fused heading with care"
        )
    return disagreement


def _integrity_summary(
    quality: NDArray[np.int16],
    rate: float,
    rejected: list[Candidate],
    solutions: list[StopSolution],
    disagreement: dict,
) -> dict:
    """What the integrity checks found, for metrics.json and the report (s, deg)."""
    return {
        "rejected_stops": len(rejected),
        "rejected_drift_rates": sum(bool(s.rate_note) for s in solutions),
        "flagged_s": {
            QUALITY_BITS[bit]: float((quality & bit > 0).sum() / rate) for bit in QUALITY_BITS
        },
        "heading_disagreement": disagreement,
    }


def _fused_attitude(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    segments: Segments,
    solutions: list[StopSolution],
    initial: tuple[float, float, float],
    gravity0: float,
    settings: EstimatorSettings,
    rate: float,
    speed: NDArray[np.float64] | None,
    unbounded: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray, NDArray]:
    """Attitude (n, 3), turning flags, the g of eq. 7, the ``quality`` bits and the rates left out
    of the gyros' per sample (n, 3; rad/s, Euler-rate form): the drift compensation (and the
    levelled bias) while moving, the whole rates while stopped (the attitude is held), stop by
    stop."""
    if settings.attitude.full_euler:
        return _full_attitude(t, acc, gyr, segments, solutions, initial, gravity0, settings, rate)
    n = len(t)
    attitude = np.empty((n, 3))
    turning = np.zeros(n, bool)
    gravity = np.full(n, gravity0)
    quality = np.zeros(n, np.int16)
    applied = np.zeros((n, 3))
    state = np.array(initial, float)
    error = (0.0, 0.0, 0.0)
    g = gravity0
    by_start = {s.start: s for s in solutions}
    used = [s for s in solutions if s.used]
    no_drift_rate = not any(s.rate_used for s in used)
    if speed is not None:  # no diverging speed feeds the roll: a speed eq. 7 took beyond the
        # limit is known wrong; its ω_z V would roll the vehicle, and eq. 2 turn the roll to pitch
        speed = np.where(speed < settings.integrity.max_speed, np.maximum(speed, 0.0), 0.0)
    pieces = sorted(
        [(a, b, False) for a, b in segments.moves] + [(s.start, s.end, True) for s in solutions]
    )
    for a, b, is_stop in pieces:
        if is_stop:
            stop = by_start[a]
            if stop.used:
                heading = stop.heading if math.isfinite(stop.heading) else state[2]
                state = np.array([stop.roll, stop.pitch, heading])
                if stop.rate_used:
                    error = stop.compensation
                g = settings.static.gravity or float(np.linalg.norm(acc[a : b + 1].mean(axis=0)))
            attitude[a : b + 1] = state
            gravity[a : b + 1] = g
            applied[a : b + 1] = gyr[a : b + 1]  # held: the gyros' whole rate is left out
            continue
        lo = max(a - 1, 0)
        rates = _segment_error_rate(a, b, used, error, settings.attitude.error_rate_source)
        gyros = gyr[lo : b + 1]
        bias = np.zeros(3)
        if settings.integrity.enabled and no_drift_rate:
            bias, drift = level_gyros(
                t[lo : b + 1], gyros, acc[lo : b + 1], tuple(state), g, settings.integrity
            )
            if bias.any() or any(drift):
                gyros, rates = gyros - bias, (*drift, rates[2])
                quality[a : b + 1] |= LEVELLED
        segment, turns = moving_segment(
            t[lo : b + 1],
            acc[lo : b + 1],
            gyros,
            tuple(state),
            rates,
            g,
            settings.attitude,
            rate,
            None if speed is None else speed[lo : b + 1],
            None if unbounded is None else unbounded[lo : b + 1],
        )
        segment[0] = state  # the stop sample before (or the log's first sample) keeps its value
        if settings.integrity.enabled:
            segment, flags = _guard_segment(segment, turns, t[lo : b + 1], gyros, rates, settings)
            quality[a : b + 1] |= flags[a - lo :]
            if settings.attitude.circle_levelling and (flags & GYRO_ATTITUDE).any():
                levelled_segment, levelled = level_in_circles(
                    t[lo : b + 1],
                    acc[lo : b + 1],
                    gyros,
                    segment,
                    g,
                    2.0 * math.pi,
                    settings.attitude.turn_rate_threshold,
                    rate,
                )
                segment[1:] = levelled_segment[1:]  # the sample before keeps its value
                if levelled:
                    quality[a : b + 1] |= CIRCLE_LEVELLED
        if no_drift_rate:
            quality[a : b + 1] |= NO_DRIFT_RATE
        attitude[lo : b + 1] = segment
        turning[lo : b + 1] = turns
        gravity[a : b + 1] = g
        applied[a : b + 1] = bias + np.asarray(rates)
        state = attitude[b].copy()
    if settings.attitude.heading_closure:
        _close_heading(t, attitude, segments, solutions)
    return attitude, turning, gravity, quality, applied


def _open_end(segments: Segments, n: int) -> tuple[int, int] | None:
    """The first and last sample of the moving segment that no stop ends (the log's last of
    ``n`` samples ends it), if there is one."""
    runs = segments.moves
    return runs[-1] if runs and runs[-1][1] == n - 1 else None


def _unbounded(
    t: NDArray[np.float64], segments: Segments, fixes: SpeedFixes | None, limit: float
) -> NDArray[np.bool_]:
    """Samples whose speed nothing has bounded for ``limit`` s: more than that into a moving
    segment that no stop ends and after its last turn's speed fix (the online pass's "aided")."""
    out = _unaided(t, segments, limit)
    if fixes is not None and len(fixes) and out.any():
        k = np.searchsorted(fixes.t, t, side="right") - 1  # the last fix at or before each sample
        since = np.where(k >= 0, t - fixes.t[np.maximum(k, 0)], np.inf)
        out &= since > limit
    return out


def _unaided(t: NDArray[np.float64], segments: Segments, limit: float) -> NDArray[np.bool_]:
    """Samples more than ``limit`` s into a moving segment that no stop ends."""
    out = np.zeros(t.size, bool)
    if (open_end := _open_end(segments, t.size)) is not None:
        a, b = open_end
        start = t[a - 1] if a > 0 else t[0]
        out[a : b + 1] = t[a : b + 1] - start > limit
    return out


def _magnetic_drift(
    t: NDArray[np.float64],
    mag: NDArray[np.float64],
    segments: Segments,
    attitude: NDArray[np.float64],
    applied: NDArray[np.float64],
    quality: NDArray[np.int16],
    settings: EstimatorSettings,
) -> list[str]:
    """Each moving segment's yaw less the drift the magnetometer's trend shows
    (:mod:`.magdrift`), in place, with ``applied`` and ``quality`` updated; returns the notes."""
    notes = []
    for a, b in segments.moves:
        lo = max(a - 1, 0)
        span = slice(lo, b + 1)
        drift, note = magnetic_yaw_drift(
            t[span], mag[span], attitude[span], settings.magnetic_drift
        )
        if note:
            notes.append(note)
        if drift:
            attitude[a : b + 1, 2] -= drift * (t[a : b + 1] - t[lo])
            applied[a : b + 1, 2] += drift
            quality[a : b + 1] |= MAGNETIC_DRIFT
    return notes


def _longest_turn(turning: NDArray[np.bool_], t: NDArray[np.float64], rate_z) -> float:
    """Largest |heading change| (rad) over one continuous turn."""
    if t.size < 2:
        return 0.0
    turned = rate_z * np.gradient(t)
    return max((abs(float(turned[a : b + 1].sum())) for a, b in intervals(turning)), default=0.0)


def _guard_segment(
    segment: NDArray[np.float64],
    turning: NDArray[np.bool_],
    t: NDArray[np.float64],
    gyr: NDArray[np.float64],
    rates: tuple[float, float, float],
    settings: EstimatorSettings,
) -> tuple[NDArray[np.float64], NDArray[np.int16]]:
    """A moving segment's simplified attitude, or the full eq. 1-3 on the drift-compensated gyros
    where the simplified form left a land vehicle's tilt or a turn outlasted it; roll and pitch
    held at the segment's start where even the gyros leave it. Returns the attitude and the
    ``quality`` bits per sample (index 0 is the sample before the segment)."""
    bound = settings.integrity.max_tilt
    flags = np.zeros(t.size, np.int16)
    long_turn = (
        _longest_turn(turning, t, gyr[:, 2] - rates[2]) > settings.attitude.max_simplified_turn
    )
    if not long_turn and np.abs(segment[:, :2]).max() <= bound:
        return segment, flags
    gyro = integrate_gyros(t, gyr, segment[0], rates)
    flags[1:] |= GYRO_ATTITUDE
    flags[hold_tilt(gyro, bound)] |= TILT_HELD
    return gyro, flags


def _unusable_magnetometer_note(
    unusable: list[StopSolution],
    solutions: list[StopSolution],
    yaw: NDArray[np.float64],
    calibration: Calibration | None,
) -> str:
    """Why the stops' magnetometer was not used, and whether this drive could calibrate it."""
    note = (
        f"magnetometer not used at {len(unusable)} of {sum(s.used for s in solutions)} stops "
        f"({unusable[0].heading_note}); heading carried by the drift-compensated gyros"
    )
    if calibration is not None:
        return note
    coverage = heading_coverage_deg(yaw)
    if coverage < MIN_HEADING_COVERAGE_DEG:
        return (
            f"{note}. This drive's heading covers {coverage:.0f}° of 360°, too little to "
            f"calibrate the magnetometer from it ({MIN_HEADING_COVERAGE_DEG:.0f}° needed): "
            "calibrate it on a drive with full circles (fuzzynav calibrate)"
        )
    return (
        f"{note}. Calibrating it may help: fuzzynav calibrate (this drive covers {coverage:.0f}°)"
    )


def _close_heading(
    t: NDArray[np.float64],
    attitude: NDArray[np.float64],
    segments: Segments,
    solutions: list[StopSolution],
) -> None:
    """Heading closure of the moving segments on the used stops they arrive at (in place)."""
    arrivals = {s.start: s.heading for s in solutions if s.used}
    close_heading_on_stops(t, attitude[:, 2], segments.moves, arrivals)


def _segment_error_rate(
    first: int,
    last: int,
    used: list[StopSolution],
    latest: tuple[float, float, float],
    source: str,
) -> tuple[float, float, float]:
    """Eq. 13's error rate for the moving samples ``first..last``: the latest stop's (the
    paper), or in batch the mean of the stops before and after (the next one's before the
    first stop)."""
    if source == "latest":
        return latest
    before = [s.compensation for s in used if s.rate_used and s.end < first]
    after = [s.compensation for s in used if s.rate_used and s.start > last]
    rates = ([before[-1]] if before else []) + ([after[0]] if after else [])
    if not rates:
        return latest
    return tuple(float(v) for v in np.mean(rates, axis=0))


def _full_attitude(t, acc, gyr, segments, solutions, initial, gravity0, settings, rate):
    """Full eq. 1-3 integration with resets at stops (compiled kernel)."""
    from fuzzynav.estimator._kernels import integrate_full

    n = len(t)
    reset = segments.stopped.copy()
    values = np.full((n, 3), np.nan)
    error = np.zeros((n, 3))
    gravity = np.full(n, gravity0)
    for stop in solutions:
        span = slice(stop.start, stop.end + 1)
        if stop.used:
            values[span] = (stop.roll, stop.pitch, stop.heading)
            if stop.rate_used:
                error[stop.end + 1 :] = stop.compensation
            gravity[stop.start :] = settings.static.gravity or float(
                np.linalg.norm(acc[span].mean(axis=0))
            )
    attitude = integrate_full(t, gyr, error, reset, values, np.array(initial, float))
    quality = np.zeros(n, np.int16)
    if settings.integrity.enabled:
        for a, b in segments.moves:
            lo = max(a - 1, 0)
            segment = attitude[lo : b + 1]  # a view: held in place
            held = hold_tilt(segment, settings.integrity.max_tilt, skip=a - lo)
            quality[lo : b + 1][held] |= TILT_HELD
    if not any(s.rate_used for s in solutions):
        quality[segments.moving] |= NO_DRIFT_RATE
    if settings.attitude.heading_closure:
        _close_heading(t, attitude, segments, solutions)
    rate_z = moving_average(
        gyr[:, 2] - error[:, 2], samples(settings.attitude.turn_smoothing_s, rate)
    )
    turning = np.abs(rate_z) > settings.attitude.turn_rate_threshold
    return attitude, turning, gravity, quality, np.where(segments.stopped[:, None], gyr, error)


def _roll_compensated(gyr: NDArray[np.float64], applied: NDArray[np.float64]) -> NDArray:
    """The gyro rates (rad/s) less the roll drift compensation ``applied``, as the turn fits
    of :mod:`.speedaid` take them."""
    return gyr - np.column_stack([applied[:, 0], np.zeros((len(gyr), 2))])


def _find_stops(
    log: SensorLog,
    accumulated: NDArray[np.float64],
    forward_jerk: NDArray[np.float64],
    adaptation: Adaptation,
    settings: EstimatorSettings,
    shaking: tuple[NDArray[np.float64], NDArray[np.float64], tuple[float, float] | None] | None,
) -> tuple[FuzzyOutput, MotionDecision, list[Candidate], NDArray[np.bool_]]:
    """Table 1 on the adapted breakpoints, Table 2's decision, its candidates tested against
    physics, and the samples that move (all but the confirmed stops). ``shaking`` is the gyro
    and force :func:`.adaptation.rate_scatter` at 0.2 s and the log's certain motion's level of
    them (:func:`.adaptation.motion_shake`), when the caller has them."""
    t, acc = log.t, log.acc
    fuzzy = FuzzyEngine(adaptation.apply(settings.fuzzy)).evaluate(accumulated)
    decision = decide_motion(t, fuzzy.rating, forward_jerk, settings.motion, acc[:, 0])
    candidates = _check_stops(log, decision.moving, settings, adaptation.scale, shaking)
    moving = np.ones(len(t), bool) if candidates else decision.moving.copy()
    for c in candidates:
        if c.confirmed:
            moving[c.start : c.end + 1] = False
    return fuzzy, decision, candidates, moving


def _check_stops(
    log: SensorLog,
    moving: NDArray[np.bool_],
    settings: EstimatorSettings,
    vibration_scale: float = 1.0,
    shaking: tuple[NDArray[np.float64], NDArray[np.float64], tuple[float, float] | None]
    | None = None,
) -> list[Candidate]:
    """Table 2's stops tested against physics (:mod:`.confirmation`); ``shaking`` as
    :func:`_find_stops` takes it."""
    scatter, force, motion = shaking if shaking is not None else (None, None, None)
    candidates = intervals(~moving)
    speed0, tilt0 = None, (0.0, 0.0)
    if moving[0]:
        ref = log.reference
        if ref is not None and "speed" in ref:
            speed0, _ = initial_speed(log, True)
        tilt0 = moving_start_tilt(log, settings)[:2]
    return confirm_stops(
        log.t,
        log.acc,
        log.gyr,
        candidates,
        settings.stop_checks,
        rate_hz=log.metadata.rate_hz,
        initial_speed=speed0,
        initial_tilt=tilt0,
        scatter=scatter,
        vibration_scale=vibration_scale,
        motion=motion,
        force_scatter=force,
    )


def _stops_frame(
    solutions: list[StopSolution], rejected: list[Candidate], t: NDArray[np.float64]
) -> pd.DataFrame:
    """One row per candidate stop, in time order: the confirmed ones with their static
    solution, the rejected ones with ``rejected_because`` and NaN elsewhere."""
    rows = [
        {
            "t_start": s.t_start,
            "t_end": s.t_end,
            "duration": s.t_end - s.t_start,
            "rejected_because": "",
            "used": int(s.used),
            "rate_used": int(s.rate_used),
            "roll": s.roll,
            "pitch": s.pitch,
            "heading": s.heading,
            "magnetic_heading": s.magnetic_heading,
            "field_uT": s.field,
            "field_std_uT": s.field_variation,
            "roll_rate_error": s.error_rate[0],
            "pitch_rate_error": s.error_rate[1],
            "yaw_rate_error": s.error_rate[2],
            "yaw_rate_sigma": s.rate_sigma[2],
            "rate_model": s.rate_model if s.rate_used else "",
            "yaw_rate_applied": s.compensation[2] if s.rate_used else math.nan,
            "heading_source": s.heading_note,
        }
        for s in solutions
    ]
    rows += [
        {
            "t_start": float(t[c.start]),
            "t_end": float(t[c.end]),
            "duration": float(t[c.end] - t[c.start]),
            "rejected_because": c.reason,
            "used": 0,
            "rate_used": 0,
        }
        for c in rejected
    ]
    frame = pd.DataFrame(rows, columns=STOP_COLUMNS)
    return frame.sort_values("t_start", kind="stable").reset_index(drop=True)


def _diagnostics(
    t, features, forward_jerk, fuzzy, decision, moving, turning, settings
) -> dict[str, NDArray]:
    columns = {
        "t": t,
        "AJx": features.accumulated[:, 0],
        "AJy": features.accumulated[:, 1],
        "AJz": features.accumulated[:, 2],
        "forward_jerk": forward_jerk,
        "rating": fuzzy.rating,
    }
    for k in range(fuzzy.rule_strength.shape[1]):
        columns[f"rule_{k + 1}"] = fuzzy.rule_strength[:, k]
    for k, (name, _) in enumerate(settings.fuzzy.output.terms):
        columns[name.lower()] = fuzzy.set_strength[:, k]
    columns["table2_rule"] = decision.rule
    columns["table2_moving"] = decision.moving.astype(np.int8)
    columns["moving"] = moving.astype(np.int8)
    columns["turning"] = turning.astype(np.int8)
    return columns
