"""The magnetometer calibrated from the drive itself (beyond the paper), and kept only if it helps.

An uncalibrated magnetometer makes the heading worse (its hard iron can exceed the horizontal
field), so without a calibration file it is not used. A drive whose heading covers enough of the
compass (``calibration.MIN_HEADING_COVERAGE_DEG``) outlines the hard/soft-iron ellipse itself:
:func:`fuzzynav.estimator.calibration.calibrate` fits it on the drive's own samples, with its rest
tilt from the drive's stops. The fit is then used only where it tells the gyros something: the
differences between the stops' magnetometer headings and the drift-compensated gyros' are fitted
as a constant, a drift in time (bias left over) and a share of the yaw turned (scale factor). The
magnetometer is kept when that fitted gyro error spans more than ``min_gain`` times the
magnetometer's own scatter about it, and that scatter is at most ``max_heading_scatter``;
otherwise the gyros alone carry the heading (a tactical gyro, or a phone whose bias the stops
already measure, is better than a fit from one drive), and the note says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.calibration import Calibration, calibrate
from fuzzynav.estimator.static import StopSolution, field_heading
from fuzzynav.sensorlog import SensorLog


@dataclass(frozen=True)
class SelfCalibrationSettings:
    """Calibrating the magnetometer from the drive being estimated.

    Parameters
    ----------
    enabled : bool
        Try it when no calibration is given (False: the gyros alone carry the heading).
    min_stops : int
        Stops needed to check the fit against the gyros (default 4: the check fits three
        parameters, a constant, a drift and a scale factor, so it needs a degree of freedom).
    max_heading_scatter : float
        Largest RMS (rad) of the stops' magnetometer-minus-gyro headings about the fitted gyro
        error (default 3°: a good fit leaves about 1°, the mt9 magnetometer's noise and the
        level tilt's error).
    min_gain : float
        The fitted gyro error must span this many times that scatter (default 3).
    """

    enabled: bool = True
    min_stops: int = 4
    max_heading_scatter: float = math.radians(3.0)
    min_gain: float = 3.0


def self_calibrate(
    log: SensorLog,
    stopped: NDArray[np.bool_],
    solutions: list[StopSolution],
    declination: float,
    settings: SelfCalibrationSettings,
) -> tuple[Calibration | None, str]:
    """A calibration from ``log`` itself and a note, or None and why not (empty: not tried).

    ``solutions`` are the stops solved without a calibration (their tilt, drift rates and
    spans); ``declination`` (rad) is added to the magnetic headings as :func:`.solve_stop` does.
    """
    if not settings.enabled or not log.has_magnetometer:
        return None, ""
    used = [s for s in solutions if s.used]
    if len(used) < settings.min_stops:
        return None, (
            f"magnetometer not calibrated from this drive: {len(used)} stops, "
            f"{settings.min_stops} needed to check a fit against the gyros"
        )
    try:
        calibration = calibrate(log, stopped=stopped)
    except FuzzynavError as error:
        return None, f"magnetometer not calibrated from this drive: {str(error).split(': ', 1)[-1]}"
    # the drive's own rest tilt is its roads', not a level sensor's: nothing to subtract
    calibration = replace(calibration, level_roll=0.0, level_pitch=0.0)
    scatter, span = _gyro_error(log, stopped, used, calibration, declination)
    coverage = calibration.quality.get("heading_coverage_deg", float("nan"))
    fit = f"the drive's own fit (coverage {coverage:.0f}°)"
    if scatter > settings.max_heading_scatter:
        return None, (
            f"magnetometer not calibrated from this drive: with {fit} the stops' headings "
            f"scatter by {math.degrees(scatter):.1f}° about the gyros' "
            f"({math.degrees(settings.max_heading_scatter):g}° allowed)"
        )
    if span < settings.min_gain * scatter:
        return None, (
            f"magnetometer not used: with {fit} it sees the gyros err by {math.degrees(span):.1f}° "
            f"over the drive, within {settings.min_gain:g} times its own "
            f"{math.degrees(scatter):.1f}° scatter: the gyros alone are better"
        )
    return calibration, (
        f"magnetometer calibrated from this drive (heading coverage {coverage:.0f}°): it sees the "
        f"gyros err by {math.degrees(span):.1f}° over the drive, its own scatter "
        f"{math.degrees(scatter):.1f}° RMS"
    )


def _gyro_error(
    log: SensorLog,
    stopped: NDArray[np.bool_],
    used: list[StopSolution],
    calibration: Calibration,
    declination: float,
) -> tuple[float, float]:
    """The magnetometer's scatter (rad, RMS) about the gyro error fitted to the stops'
    magnetometer-minus-gyro headings (constant + drift in time + share of the yaw turned), and
    the range (rad) of that fitted error less its constant over the stops."""
    bias = float(np.median([s.compensation[2] for s in used]))
    rate = np.where(stopped, 0.0, log.gyr[:, 2] - bias)
    yaw = cumulative_trapezoid(rate, log.t)
    times, turned, differences = [], [], []
    for stop in used:
        field = calibration.apply(log.mag[stop.start : stop.end + 1]).mean(axis=0)
        _, heading = field_heading(field, stop.roll, stop.pitch, calibration, declination)
        times.append(stop.t_start)
        turned.append(yaw[stop.start])
        differences.append(heading - yaw[stop.start])
    unwrapped = np.unwrap(np.array(differences))
    design = np.column_stack(
        [np.ones(len(times)), np.array(times) - times[0], np.array(turned) - turned[0]]
    )
    solution, *_ = np.linalg.lstsq(design, unwrapped, rcond=None)
    residual = unwrapped - design @ solution
    scatter = float(np.sqrt(np.sum(residual**2) / max(len(times) - 3, 1)))
    error = design[:, 1:] @ solution[1:]
    return scatter, float(error.max() - error.min())
