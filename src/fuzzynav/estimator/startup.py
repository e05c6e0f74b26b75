"""Start-up (part 7): attitude and speed at a log's first sample.

A log that starts at a stop takes the stop's static solution. One that starts moving takes its
tilt from the accelerometers averaged over the first second (less the reference's forward and
centripetal acceleration when a reference is given); its heading comes from the reference course
if there is one, else from the magnetometer, else zero; its speed from the reference, else 0. Each
choice is reported.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.euler import tilt_from_specific_force
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.estimator.static import StopSolution, field_heading
from fuzzynav.sensorlog import SensorLog


def start_course(
    log: SensorLog,
    yaw_bias: float = 0.0,
    min_speed: float = 2.0,
    slow_speed: float = 0.5,
    agreement: float = math.radians(3.0),
) -> tuple[float, str] | None:
    """The reference course at the log's first sample (rad) and how it was found, or None.

    Only fixes at ``min_speed`` (m/s) or faster have a course. Fixes that bracket the first
    sample are interpolated; otherwise the first such fix after it is carried back to the first
    sample by the yaw the gyros turned in between (less ``yaw_bias``, rad/s). A fix before the
    log is never taken as if it were at its start.

    A log with no fix that fast (a slow robot) takes the first fix at ``slow_speed`` or faster
    whose course the next two fixes confirm: at 1 m/s a course is as good as the receiver's
    velocity noise over 1 m/s, so it is used only where the three courses, less the yaw the gyros
    turned between them, agree within ``agreement`` (rad).
    """
    ref = log.reference
    if ref is None or "course" not in ref:
        return None
    t0 = float(log.t[0])
    ref = ref[ref["t"] >= t0 - 2.0] if "speed" in ref else ref
    speed = ref["speed"].to_numpy() if "speed" in ref else np.full(len(ref), np.inf)
    times, courses = ref["t"].to_numpy(), ref["course"].to_numpy()
    rate = log.gyr[:, 2] - yaw_bias
    turned = cumulative_trapezoid(rate, log.t)

    def yaw_at(when: float) -> float:
        return float(np.interp(when, log.t, turned))

    fast = speed >= min_speed
    t, course = times[fast], courses[fast]
    before, after = t[t <= t0], t[t >= t0]
    how = ""
    if after.size:
        k = int(np.searchsorted(t, after[0]))
        if before.size and after[0] - before[-1] <= 2.0:  # consecutive fixes around the start
            j = k - 1 if t[k] > t0 else k
            gap = math.remainder(course[k] - course[j], 2 * math.pi)
            share = 0.0 if t[k] == t[j] else (t0 - t[j]) / (t[k] - t[j])
            return course[j] + share * gap, "the reference course interpolated at the first sample"
        fix_t, fix_course = t[k], course[k]
    else:
        slow = np.flatnonzero((speed >= slow_speed) & (times >= t0))
        confirmed = [
            k
            for k in slow
            if k + 2 < len(times)
            and speed[k + 1] >= slow_speed
            and speed[k + 2] >= slow_speed
            and times[k + 2] - times[k] <= 4.0
            and all(
                abs(
                    math.remainder(
                        courses[m] - courses[k] - (yaw_at(times[m]) - yaw_at(times[k])),
                        2 * math.pi,
                    )
                )
                <= agreement
                for m in (k + 1, k + 2)
            )
        ]
        if not confirmed:
            return None
        k = confirmed[0]
        fix_t, fix_course = times[k], courses[k]
        how = f" (a slow fix, {speed[k]:.1f} m/s, its course confirmed by the next two)"
    carried = yaw_at(fix_t) - yaw_at(t0)
    return (
        float(math.remainder(fix_course - carried, 2 * math.pi)),
        f"the reference course at {fix_t - t0:.1f} s{how}, less the {math.degrees(carried):.1f}° "
        "the gyros turned before it",
    )


def initial_attitude(
    log: SensorLog,
    first_stop: StopSolution | None,
    calibration: Calibration | None,
    declination: float,
    expected: float | None,
    settings: EstimatorSettings,
) -> tuple[tuple[float, float, float], float, list[str]]:
    """Start-up (part 7): attitude at the first sample, the gravity used, and what was chosen."""
    notes = []
    starts_stopped = first_stop is not None and first_stop.used and first_stop.start == 0
    bias = float(log.gyr[: first_stop.end + 1, 2].mean()) if starts_stopped else 0.0
    found = start_course(log, bias)
    course = None if found is None else found[0]
    if starts_stopped:
        roll, pitch = first_stop.roll, first_stop.pitch
        tilt_note = "tilt from the initial stop"
        heading = first_stop.heading
        heading_note = first_stop.heading_note
        force = log.acc[first_stop.start : first_stop.end + 1].mean(axis=0)
    else:
        second = log.t <= log.t[0] + 1.0
        roll, pitch, force, tilt_note = moving_start_tilt(log, settings)
        heading, heading_note = float("nan"), ""
        uncalibrated_ok = settings.static.use_uncalibrated_magnetometer
        if course is None and log.has_magnetometer and (calibration is not None or uncalibrated_ok):
            mean_field = log.mag[second].mean(axis=0)
            if calibration is not None:
                mean_field = calibration.apply(mean_field[None, :])[0]
            reference = calibration.field_magnitude if calibration is not None else expected
            off = abs(np.linalg.norm(mean_field) / reference - 1.0) if reference else np.inf
            if off <= settings.static.field_tolerance:
                _, heading = field_heading(mean_field, roll, pitch, calibration, declination)
                heading_note = "the magnetometer over the first second"
    if not math.isfinite(heading):
        if course is not None:
            heading, heading_note = found
        else:
            heading, heading_note = 0.0, "zero (no usable magnetometer and no reference course)"
    notes.append(f"initial attitude: {tilt_note}; heading from {heading_note}")
    gravity = settings.static.gravity or float(np.linalg.norm(force))
    return (roll, pitch, heading), gravity, notes


def moving_start_tilt(
    log: SensorLog, settings: EstimatorSettings
) -> tuple[float, float, NDArray[np.float64], str]:
    """Roll and pitch (rad) at the first sample of a log that starts moving: eq. 4-5 on the
    accelerometers averaged over the first second, less the reference's forward and centripetal
    acceleration where there is a reference; with the force used (m/s²) and how it was found."""
    second = log.t <= log.t[0] + 1.0
    force = log.acc[second].mean(axis=0)
    note = "the log starts moving: tilt from the accelerometers averaged over the first second"
    motion = _reference_motion(log, second)
    if motion is not None:  # the vehicle's own acceleration is not gravity
        accel, speed = motion
        force = force - [accel, float(log.gyr[second, 2].mean()) * speed, 0.0]
        note += " less the reference's forward and centripetal acceleration"
    r, p = tilt_from_specific_force(force, settings.static.gravity)
    return float(r[0]), float(p[0]), force, note


def _reference_motion(log: SensorLog, window: NDArray[np.bool_]) -> tuple[float, float] | None:
    """Forward acceleration (m/s²) and speed (m/s) from the reference over the first seconds."""
    ref = log.reference
    if ref is None or "speed" not in ref:
        return None
    t0 = log.t[0]
    near = ref[(ref["t"] >= t0 - 1.5) & (ref["t"] <= t0 + 2.5)]
    if len(near) < 2:
        return None
    accel, _ = np.polyfit(near["t"] - t0, near["speed"], 1)
    speed = float(np.interp(log.t[window].mean(), ref["t"], ref["speed"]))
    return float(accel), speed


def initial_speed(log: SensorLog, starts_moving: bool) -> tuple[float, str | None]:
    """Speed (m/s) at the first sample: 0 from a stop, else the reference's first fix."""
    if not starts_moving:
        return 0.0, None
    ref = log.reference
    if ref is not None and "speed" in ref and ref["t"].iloc[0] <= log.t[0] + 2.0:
        speed = float(np.interp(log.t[0], ref["t"], ref["speed"]))
        return speed, f"the log starts moving: initial speed {speed:.1f} m/s from the reference"
    return 0.0, "the log starts moving and has no reference speed: initial speed taken as 0 m/s"
