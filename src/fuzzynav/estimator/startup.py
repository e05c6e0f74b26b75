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

from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.euler import tilt_from_specific_force
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.estimator.static import StopSolution, field_heading
from fuzzynav.sensorlog import SensorLog


def first_course(log: SensorLog, min_speed: float = 2.0) -> float | None:
    ref = log.reference
    if ref is None or "course" not in ref:
        return None
    fast = ref[ref["speed"] >= min_speed] if "speed" in ref else ref
    return float(fast["course"].iloc[0]) if len(fast) else None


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
    course = first_course(log)
    if first_stop is not None and first_stop.used and first_stop.start == 0:
        roll, pitch = first_stop.roll, first_stop.pitch
        tilt_note = "tilt from the initial stop"
        heading = first_stop.heading
        heading_note = first_stop.heading_note
        force = log.acc[first_stop.start : first_stop.end + 1].mean(axis=0)
    else:
        second = log.t <= log.t[0] + 1.0
        force = log.acc[second].mean(axis=0)
        tilt_note = (
            "the log starts moving: tilt from the accelerometers averaged over the first second"
        )
        motion = _reference_motion(log, second)
        if motion is not None:  # the vehicle's own acceleration is not gravity
            accel, speed = motion
            force = force - [accel, float(log.gyr[second, 2].mean()) * speed, 0.0]
            tilt_note += " less the reference's forward and centripetal acceleration"
        r, p = tilt_from_specific_force(force, settings.static.gravity)
        roll, pitch = float(r[0]), float(p[0])
        heading, heading_note = float("nan"), ""
        if course is None and log.has_magnetometer:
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
            heading, heading_note = course, "the reference course (first fix above 2 m/s)"
        else:
            heading, heading_note = 0.0, "zero (no usable magnetometer and no reference course)"
    notes.append(f"initial attitude: {tilt_note}; heading from {heading_note}")
    gravity = settings.static.gravity or float(np.linalg.norm(force))
    return (roll, pitch, heading), gravity, notes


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
