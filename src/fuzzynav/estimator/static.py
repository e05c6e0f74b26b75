"""The static solution of each detected stop (the paper's eq. 4-6 and 13).

While the vehicle stands still the accelerometers sense gravity alone and the magnetometer the
(calibrated) Earth field, so each stop gives:

* tilt from the averaged specific force (eq. 4-5, with the cos θ of eq. 4 the paper drops);
* heading from the tilt-compensated, calibrated magnetometer plus declination, corrected by eq. 6,
  unless the field magnitude says the magnetometer is uncalibrated or disturbed;
* the attitude-error rate of the gyro solution (eq. 13): the gyro-derived attitude drifts during
  the stop; L = attitude − its mean, A = time since the stop began, X = the least-squares rate.
  (With L centred, the paper's L = A X is the slope of a line fit; A is centred too, so the
  intercept does not bias it.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.euler import euler_rates, magnetic_heading, tilt_from_specific_force
from fuzzynav.rotations import wrap_angle
from fuzzynav.runs import samples

#: Typical Earth field magnitudes (µT), used when neither a calibration nor the WMM gives one.
EARTH_FIELD_RANGE = (22.0, 67.0)


@dataclass(frozen=True)
class StaticSettings:
    """How stops are used.

    Parameters
    ----------
    min_stop_s : float
        Stops shorter than this (s) keep speed at zero but give no static solution.
    trim_end_s : float
        Seconds dropped at the end of each stop before averaging (the start of motion can precede
        its detection).
    gravity : float or None
        g of eq. 4-5 (m/s²); None uses the magnitude of the averaged specific force.
    field_tolerance : float
        A stop's magnetometer is used only if its field magnitude is within this fraction of the
        expected one (calibration or World Magnetic Model)...
    field_variation_max : float
        ... and its vector scatters by less than this (µT, RMS about its mean) during the stop:
        no transient disturbance such as a passing truck (white noise of 0.3 µT per axis scatters
        by 0.52 µT).
    min_rate_stop_s : float
        Eq. 13's error rate is used only from stops at least this long (s): the least-squares
        slope's noise falls as T^-3/2, and a 1-2 s stop's rate is mostly vibration (on the real
        drive a 1.7-s stop gave a pitch rate 0.006 rad/s off the others). Shorter stops still
        give tilt and heading.
    use_uncalibrated_magnetometer : bool
        Use the magnetometer for heading without a calibration (the paper always calibrates).
        Default False: on simulated drives an uncalibrated sensor gave 5.5-7.8° of heading
        error where the gyros alone gave 0.52°, and on the real roundabout drive its hard iron
        (16 µT) exceeds the horizontal field (9.4 µT).
    """

    min_stop_s: float = 1.0
    trim_end_s: float = 0.5
    gravity: float | None = None
    field_tolerance: float = 0.1
    field_variation_max: float = 1.5
    min_rate_stop_s: float = 5.0
    use_uncalibrated_magnetometer: bool = False


@dataclass(frozen=True)
class StopSolution:
    """What one stop told (angles in rad, rates in rad/s, field in µT).

    ``heading`` is NaN when the magnetometer was not usable; ``heading_note`` says why, and
    ``rate_note`` why an eq. 13 rate was not used (:mod:`.integrity`).
    """

    start: int
    end: int
    t_start: float
    t_end: float
    roll: float
    pitch: float
    heading: float
    magnetic_heading: float
    field: float
    field_variation: float
    heading_note: str
    error_rate: tuple[float, float, float]
    used: bool
    rate_used: bool
    rate_note: str = ""
    rate_sigma: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    applied_rate: tuple[float, float, float] | None = None
    rate_model: str = "stop"

    @property
    def compensation(self) -> tuple[float, float, float]:
        """The error rate (rad/s) the moving attitude subtracts: the combination across stops
        (:func:`.integrity.combine_drift_rates`) where one was made, else this stop's eq. 13."""
        return self.error_rate if self.applied_rate is None else self.applied_rate


def field_heading(
    mean_field: NDArray[np.float64],
    roll: float,
    pitch: float,
    calibration: Calibration | None,
    declination: float,
) -> tuple[float, float]:
    """Magnetic heading and true heading (rad) of a calibrated mean field at a tilt: the
    tilt-compensated heading, plus declination, then eq. 6 when a calibration is given."""
    magnetic = float(magnetic_heading(mean_field, np.array([roll]), np.array([pitch]))[0])
    psi = magnetic + declination
    if calibration is not None:
        return magnetic, float(calibration.correct_heading(psi))
    return magnetic, float(wrap_angle(psi))


def error_rate(t: NDArray[np.float64], rates: NDArray[np.float64]) -> tuple[float, float, float]:
    """Eq. 13: least-squares attitude-error rate (rad/s) of Euler rates integrated over a stop."""
    dt = np.diff(t)
    attitude = np.concatenate(
        [np.zeros((1, 3)), np.cumsum(0.5 * (rates[1:] + rates[:-1]) * dt[:, None], axis=0)]
    )
    observation = attitude - attitude.mean(axis=0)  # L
    design = t - t[0]  # A: time since the stop began
    design = design - design.mean()
    rate = design @ observation / (design @ design)
    return tuple(float(x) for x in rate)


def rate_noise(t: NDArray[np.float64], rates: NDArray[np.float64]) -> tuple[float, float, float]:
    """1σ noise (rad/s) of eq. 13's rate over a stop, per axis; NaN for a stop under 3 s.

    Vibration at rest is correlated over a fraction of a second, so the stop is cut into whole
    1-s blocks whose means are taken as independent: the least-squares slope of the integrated
    rates weighs them parabolically, which makes its variance 1.2 times that of their mean.
    """
    count = int((t[-1] - t[0]) // 1.0)
    if count < 3:
        return (math.nan, math.nan, math.nan)
    block = np.minimum(((t - t[0]) // 1.0).astype(int), count - 1)
    sums = np.zeros((count, rates.shape[1]))
    np.add.at(sums, block, rates)
    means = sums / np.bincount(block, minlength=count)[:, None]
    sigma = np.sqrt(1.2 * means.var(axis=0, ddof=1) / count)
    return tuple(float(x) for x in sigma)


def solve_stop(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    mag: NDArray[np.float64] | None,
    start: int,
    end: int,
    *,
    settings: StaticSettings,
    calibration: Calibration | None,
    expected_field: float | None,
    declination: float,
    rate: float,
    full_euler: bool = False,
) -> StopSolution:
    """Static solution of the stop spanning samples ``start..end`` (inclusive); ``rate`` in Hz.

    The error rates are in the Euler-rate form the moving attitude uses (``full_euler``).
    """
    last = max(start + 1, end - samples(settings.trim_end_s, rate, least=0))
    span = slice(start, last + 1)
    duration = float(t[end] - t[start])
    roll, pitch = (
        float(v[0]) for v in tilt_from_specific_force(acc[span].mean(axis=0), settings.gravity)
    )
    rates = euler_rates(
        np.full(last + 1 - start, roll),
        np.full(last + 1 - start, pitch),
        gyr[span],
        full=full_euler,
        turning=np.zeros(last + 1 - start, bool),
    )
    drift = error_rate(t[span], rates) if last > start + 1 else (0.0, 0.0, 0.0)
    noise = rate_noise(t[span], rates)
    heading = magnetic = field = variation = float("nan")
    if mag is None:
        note = "no magnetometer"
    elif calibration is None and not settings.use_uncalibrated_magnetometer:
        note = "magnetometer not calibrated: not used for heading"
    else:
        calibrated = calibration.apply(mag[span]) if calibration is not None else mag[span]
        mean_field = calibrated.mean(axis=0)
        field = float(np.linalg.norm(mean_field))
        # at rest the field vector is constant: its scatter is noise, or a disturbance
        variation = float(np.sqrt(np.mean(np.sum((calibrated - mean_field) ** 2, axis=1))))
        reference = (
            calibration.field_magnitude
            if calibration is not None
            and calibration.field_magnitude == calibration.field_magnitude
            else expected_field
        )
        if reference is not None:
            off = abs(field / reference - 1.0)
            plausible = off <= settings.field_tolerance
            why = f"field {field:.1f} µT is {100 * off:.0f} % from the expected {reference:.1f} µT"
        else:
            plausible = EARTH_FIELD_RANGE[0] <= field <= EARTH_FIELD_RANGE[1]
            low, high = EARTH_FIELD_RANGE
            why = f"field {field:.1f} µT is outside the Earth's {low:g}-{high:g} µT"
        if not plausible:
            note = f"magnetometer uncalibrated or disturbed: {why}"
        elif variation > settings.field_variation_max:
            note = (
                f"magnetometer disturbed: field varies by {variation:.1f} µT (RMS) during the stop"
            )
        else:
            magnetic, heading = field_heading(mean_field, roll, pitch, calibration, declination)
            note = "magnetometer" if calibration is not None else "magnetometer (no calibration)"
    return StopSolution(
        start=start,
        end=end,
        t_start=float(t[start]),
        t_end=float(t[end]),
        roll=roll,
        pitch=pitch,
        heading=heading,
        magnetic_heading=magnetic,
        field=field,
        field_variation=variation,
        heading_note=note,
        error_rate=drift,
        used=duration >= settings.min_stop_s,
        rate_used=duration >= max(settings.min_stop_s, settings.min_rate_stop_s),
        rate_sigma=noise,
    )
