"""Speed from turns (beyond the paper): a turning land vehicle's lateral force is f_y ≈ V ω_z.

Eq. 7 integrates the forward force, so its speed error grows with the time since the last stop
(an accelerometer bias b gives b·T, a pitch-rate error r gives g·r·T²/2); a log that never stops
has nothing to bound it. A vehicle that turns tells its speed: it does not slip sideways, so the
lateral specific force is the centripetal acceleration V ω_z, less gravity along its roll. Over a
short window in which the yaw rate varies (a turn's entry or exit, a weave), the least-squares V
of

    f_y + g Δφ = V ω_z + L ω̇_z + c

is the speed, where Δφ is the roll the x gyro turned since the window began, less its drift
compensation (the body rolls on its springs as the turn loads it, in proportion to V ω_z, and that
would read as extra speed; an uncompensated mt9 roll bias of 0.5 °/s biased the fixes by ±2 m/s),
L ω̇_z takes the IMU's lever arm ahead of the axle and c the roll and bank at the window's start. A
fix is kept when its 1σ (from the fit's residuals) is at most ``max_sigma``.

A skid-steer vehicle turning in place is a rest for the speed: its turn fits read V ≈ 0 while
it yaws fast, and since it does not accelerate, its specific force gives its tilt
(:func:`spin_rests`). The pitch-speed closure (:mod:`.smoothing`) closes on these rests as on the
stops, so a robot's speed is bounded between its spins too.

The fixes then correct eq. 7's speed in the one segment that nothing else bounds, the moving one
the log ends in (a drive that never stops is one such segment); a segment that arrives at a stop
is closed on it instead (``attitude.pitch_speed_closure``). At each fix the difference is weighed
by σ_dr² / (σ_dr² + σ_fix²), σ_dr being eq. 7's own uncertainty at the time since the stop the
segment left (the stop checks' model; unbounded for a log that starts moving), and
interpolated between fixes, from zero at that stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.conventions import STANDARD_GRAVITY
from fuzzynav.estimator.euler import tilt_from_specific_force
from fuzzynav.runs import Segments, intervals, moving_average, samples


@dataclass(frozen=True)
class SpeedAidSettings:
    """Speed fixes from turns (docs/estimator.md).

    Parameters
    ----------
    enabled : bool
        Use them (False is the paper).
    window_s : float
        Length of each fit (s); windows overlap by half.
    smoothing_s : float
        Centred moving average of ω_z and f_y before the fit (s), against vibration; the fit's
        residuals count one independent sample per ``smoothing_s``.
    min_yaw_spread : float
        Least std (rad/s) of the smoothed yaw rate over a window for a fit (default 2 °/s: a
        1° roll error is 0.17 m/s² of f_y, 5 m/s of speed error at 2 °/s of spread).
    max_sigma : float
        Largest 1σ (m/s) of a fix that is used (default 1.5 m/s: the simulated fixes' errors
        lie within their σ, 0.3-1.6 m/s at 20-100 Hz, so each is weighed by it against eq. 7).
    accel_uncertainty : float
        1σ error (m/s²) of eq. 7's forward force less gravity (bias, tilt) for σ_dr.
    rate_uncertainty : float
        1σ error (rad/s) of the pitch rate carried from the last stop for σ_dr.
    spin_rests : bool
        Close the speed on the turns in place (:func:`spin_rests`).
    spin_rate : float
        Least |yaw rate| (rad/s, 0.5-s mean) of a turn in place (default 15 °/s: the simulated
        robot spins at 27-62 °/s; a car's sharpest turns at walking pace stay below it).
    spin_max_speed : float
        Largest V + 2σ (m/s) of a turn fit that counts as turning in place (default 0.5 m/s).
    """

    enabled: bool = True
    window_s: float = 4.0
    smoothing_s: float = 0.5
    min_yaw_spread: float = math.radians(2.0)
    max_sigma: float = 1.5
    accel_uncertainty: float = 0.05
    rate_uncertainty: float = math.radians(0.05)
    spin_rests: bool = True
    spin_rate: float = math.radians(15.0)
    spin_max_speed: float = 0.5


@dataclass(frozen=True)
class SpeedFixes:
    """Speed fixes from turns: time (s), speed (m/s) and 1σ (m/s) of each, in time order."""

    t: NDArray[np.float64]
    speed: NDArray[np.float64]
    sigma: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.t.size)


def turn_speed_fixes(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    moving: NDArray[np.bool_],
    settings: SpeedAidSettings,
    rate_hz: float,
) -> SpeedFixes:
    """The speed fixes of every moving window whose yaw rate varies enough (module docstring).

    ``t``, ``acc`` (m/s²), ``gyr`` (rad/s) in body axes; ``moving`` marks the samples not at rest.
    """
    length = samples(settings.window_s, rate_hz, least=3)
    smoothing = samples(settings.smoothing_s, rate_hz)
    yaw_rate = moving_average(gyr[:, 2], smoothing)
    lateral = moving_average(acc[:, 1], smoothing)
    turn_accel = np.gradient(yaw_rate, t)
    rolled = cumulative_trapezoid(gyr[:, 0], t)
    independent = max(settings.window_s / settings.smoothing_s - 2.0, 1.0)
    times, speeds, sigmas = [], [], []
    for a, b in intervals(moving):
        for first in range(a, b - length + 2, max(1, length // 2)):
            span = slice(first, first + length)
            w = yaw_rate[span]
            spread = float(np.std(w))
            if spread < settings.min_yaw_spread:
                continue
            y = lateral[span] + STANDARD_GRAVITY * (rolled[span] - rolled[first])
            design = np.column_stack([w, turn_accel[span], np.ones(length)])
            solution, *_ = np.linalg.lstsq(design, y, rcond=None)
            speed = float(solution[0])
            residual = y - design @ solution
            inverse = np.linalg.pinv(design.T @ design)  # never singular-raising
            sigma = float(np.std(residual)) * math.sqrt(inverse[0, 0] * length / independent)
            if 0.0 < sigma <= settings.max_sigma:
                times.append(float(t[span].mean()))
                speeds.append(max(speed, 0.0))
                sigmas.append(sigma)
    return SpeedFixes(np.array(times), np.array(speeds), np.array(sigmas))


def spin_rests(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    moving: NDArray[np.bool_],
    settings: SpeedAidSettings,
    rate_hz: float,
) -> dict[int, float]:
    """The turns in place of the ``moving`` samples as rests for the speed: the sample at the
    middle of each turn fit (:func:`turn_speed_fixes`) that reads V + 2σ ≤ ``spin_max_speed``
    while the 0.5-s yaw rate exceeds ``spin_rate`` there, and the pitch (rad, eq. 5) of the mean
    specific force over the spinning samples within 1 s of it. Empty when ``spin_rests`` is off.
    ``gyr`` (rad/s) should have its roll drift compensated, as for the fixes."""
    if not (settings.enabled and settings.spin_rests):
        return {}
    yaw_rate = moving_average(gyr[:, 2], samples(0.5, rate_hz))
    spinning = np.abs(yaw_rate) > settings.spin_rate
    if not (spinning & moving).any():
        return {}
    near = moving & (
        moving_average(spinning.astype(float), samples(2 * settings.window_s, rate_hz)) > 0
    )
    fixes = turn_speed_fixes(t, acc, gyr, near, settings, rate_hz)
    second = samples(1.0, rate_hz)
    rests: dict[int, float] = {}
    for when, speed, sigma in zip(fixes.t, fixes.speed, fixes.sigma, strict=True):
        k = min(int(np.searchsorted(t, when)), t.size - 1)
        if speed + 2.0 * sigma > settings.spin_max_speed or not spinning[k]:
            continue
        window = np.zeros(t.size, bool)
        window[max(k - second, 0) : k + second] = True
        _, pitch = tilt_from_specific_force(acc[window & spinning].mean(axis=0))
        rests[k] = float(pitch[0])
    return rests


def aid_speed(
    t: NDArray[np.float64],
    speed: NDArray[np.float64],
    segments: Segments,
    fixes: SpeedFixes,
    settings: SpeedAidSettings,
    gravity: float = STANDARD_GRAVITY,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Eq. 7's ``speed`` (m/s) corrected by the ``fixes`` (module docstring) in the last of the
    moving ``segments`` if no stop ends it, never below 0, and the samples it changed."""
    out = speed.copy()
    changed = np.zeros(t.size, bool)
    if not len(fixes):
        return out, changed
    for a, b in segments.moves:
        inside = (fixes.t >= t[a]) & (fixes.t <= t[b])
        if b < t.size - 1 or not inside.any():
            continue  # a segment that arrives at a stop is closed on it (pitch_speed_closure)
        tf, vf, sf = fixes.t[inside], fixes.speed[inside], fixes.sigma[inside]
        since = tf - t[a - 1] if a > 0 else np.full(tf.size, np.inf)
        drift = settings.accel_uncertainty * since + 0.5 * gravity * settings.rate_uncertainty * (
            since**2
        )
        gain = np.ones(tf.size)
        known = np.isfinite(drift)
        gain[known] = drift[known] ** 2 / (drift[known] ** 2 + sf[known] ** 2)
        k = np.clip(np.searchsorted(t, tf), a, b)
        delta = gain * (vf - speed[k])
        knots_t, knots_d = list(tf), list(delta)
        if a > 0:  # eq. 7 starts at rest
            knots_t, knots_d = [t[a - 1], *knots_t], [0.0, *knots_d]
        span = slice(a, b + 1)
        out[span] = np.maximum(speed[span] + np.interp(t[span], knots_t, knots_d), 0.0)
        changed[span] = True
    return out, changed
