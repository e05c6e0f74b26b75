"""Yaw drift from the magnetometer's trend where no stop measures it (beyond the paper).

A log that never stops gives no eq. 13 rate: its gyro heading drifts at the yaw bias, unobserved
(an mt9 gyro's 0.5 °/s is 300° over a 10-minute cruise). An uncalibrated magnetometer's heading
is wrong by a bounded, heading-dependent amount (its hard and soft iron), but it does not drift.
So over a long segment the difference magnetometer − gyro heading is that error, fitted as the
first and second harmonics of the heading (hard and soft iron), plus −β·t: the least-squares
slope is the gyro's yaw drift β (the harmonics taken at the drift-corrected heading, iterated).

Two tests keep it honest:

* **the magnetometer follows the heading**: over windows of ``window_s`` (at least
  ``min_windows`` of them turning by ``min_turn`` or more), the magnetometer's heading change
  regressed on the gyros' (with a constant: the gyros' drift over a window) must have a gain
  within a factor ``max_gain_ratio`` of 1 (a hard iron larger than the horizontal field that the
  drive's own arc cannot take out pins the magnetometer's heading and fails this);
* **the trend is significant**: the slope must exceed ``significance`` times its own σ, taken
  from the residuals with their correlation time (the hard-iron error changes only as the
  heading does) and never below what a slowly varying heading error of ``heading_error`` could
  make of it over the segment, so a tactical gyro's 0.003 °/s is left alone.

The compass is the raw field's, tilt-compensated, less the hard iron the drive's own arc shows
where its circle is well determined (:func:`_compass`). Disturbances (a passing truck, a bridge)
are clipped at 3σ, from the circle and from the trend's fit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.estimator.euler import magnetic_heading
from fuzzynav.runs import correlation_time, second_means


@dataclass(frozen=True)
class MagneticDriftSettings:
    """The yaw drift of a segment that no stop gives a rate, from the magnetometer's trend.

    Parameters
    ----------
    enabled : bool
        Use it (False: the heading of such a segment is the gyros' alone).
    min_span_s : float
        Shortest segment (s) whose trend is fitted (default 120 s).
    window_s : float
        Windows (s) of the tracking test.
    min_turn : float
        Least heading change (rad) of the gyros over a window for it to test the tracking
        (default 15°).
    min_windows : int
        Windows needed for the tracking test (default 4).
    max_gain_ratio : float
        The gain of the magnetometer's heading changes against the gyros' must lie within
        [1 / this, this] (default 2): a hard iron h bends the local gain between
        (1 − h/H) / (1 + h/H) and its inverse, so 2 admits h up to a third of the horizontal
        field H, whose heading error (up to 20°) the harmonics of the fit take; a larger one
        that the drive's own arc cannot take out pins the heading and fails it.
    heading_error : float
        1σ (rad) of the magnetometer heading's slowly varying error that no harmonic takes
        (default 5°: a 3° tilt error at a 60° dip, soft iron beyond the second harmonic): the
        slope's σ is at least this over the segment, √12 · heading_error / T, as if it were one
        sample, so a drift under 3σ of it over the segment is left to the gyros.
    significance : float
        The slope must exceed this many of its σ (default 3).
    min_arc : float
        Least arc (rad) the levelled horizontal field must sweep about its own circle's centre
        for the drive's hard iron to be taken from it (default 90°).
    max_circle_residual : float
        Largest RMS distance of the field from that circle, as a fraction of its radius
        (default 0.1).
    """

    enabled: bool = True
    min_span_s: float = 120.0
    window_s: float = 10.0
    min_turn: float = math.radians(15.0)
    min_windows: int = 4
    max_gain_ratio: float = 2.0
    heading_error: float = math.radians(5.0)
    significance: float = 3.0
    min_arc: float = math.radians(90.0)
    max_circle_residual: float = 0.1


def _circle(
    xh: NDArray[np.float64], yh: NDArray[np.float64]
) -> tuple[float, float, float, NDArray[np.bool_], float]:
    """The least-squares circle (Kåsa) through the levelled horizontal field (µT), refitted
    without the points beyond 3σ of its radial residual (disturbances: a passing truck, a
    bridge) until they settle: its centre, radius, the points kept and their RMS residual."""
    design = np.column_stack([2.0 * xh, 2.0 * yh, np.ones(xh.size)])
    squares = xh**2 + yh**2
    keep = np.ones(xh.size, bool)
    for _ in range(5):
        (cx, cy, c), *_ = np.linalg.lstsq(design[keep], squares[keep], rcond=None)
        radius = math.sqrt(max(c + cx**2 + cy**2, 0.0))
        residual = np.hypot(xh - cx, yh - cy) - radius
        spread = float(np.sqrt(np.mean(residual[keep] ** 2)))
        kept = np.abs(residual) <= 3.0 * spread
        if np.array_equal(kept, keep) or kept.sum() < 3:
            break
        keep = kept
    return float(cx), float(cy), radius, keep, spread


def _compass(
    field: NDArray[np.float64],
    roll: NDArray[np.float64],
    pitch: NDArray[np.float64],
    settings: MagneticDriftSettings,
) -> NDArray[np.float64]:
    """Tilt-compensated heading (rad) of the raw ``field`` (m, 3), with the hard iron the drive's
    own arc shows taken out where its circle is well determined.

    The levelled horizontal field traces a circle about the hard iron as the heading turns; a
    least-squares circle (:func:`_circle`, disturbances left out at 3σ) through the arc is used
    when the points it keeps, most of them, span ``min_arc`` or more about its centre and lie
    within ``max_circle_residual`` of it (fraction of the radius): a phone's 50 µT of hard iron,
    which pins the raw heading, then no longer does. Without leaving the disturbances out, a
    few passing trucks put that residual over 0.1 on a cruise (0.107-0.122 against 0.019-0.030
    without them) and the hard iron stayed in.
    """
    sf, cf, st, ct = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    xh = field[:, 0] * ct + field[:, 1] * sf * st + field[:, 2] * cf * st
    yh = field[:, 1] * cf - field[:, 2] * sf
    cx, cy, radius, keep, spread = _circle(xh, yh)
    arc = np.unwrap(np.arctan2(yh[keep] - cy, xh[keep] - cx))
    good = (
        radius > 0.0
        and 2 * int(keep.sum()) > keep.size
        and float(arc.max() - arc.min()) >= settings.min_arc
        and spread <= settings.max_circle_residual * radius
    )
    if good:
        return np.arctan2(-(yh - cy), xh - cx)
    return magnetic_heading(field, roll, pitch)


def magnetic_yaw_drift(
    t: NDArray[np.float64],
    mag: NDArray[np.float64],
    attitude: NDArray[np.float64],
    settings: MagneticDriftSettings,
) -> tuple[float, str]:
    """The gyro heading's drift rate (rad/s; subtract it) over one segment, and a note; 0 with
    the reason (or an empty note for a segment too short to try) where the magnetometer cannot
    tell (module docstring).

    ``t`` (s), raw magnetometer ``mag`` (n, 3) in body axes, the segment's ``attitude`` (n, 3)
    rad from the gyros.
    """
    if not settings.enabled or t[-1] - t[0] < settings.min_span_s:
        return 0.0, ""
    yaw = np.unwrap(attitude[:, 2])
    means = second_means(t, np.column_stack([t, mag, attitude[:, :2], yaw]))
    times, field, roll, pitch, gyro = (
        means[:, 0],
        means[:, 1:4],
        means[:, 4],
        means[:, 5],
        means[:, 6],
    )
    compass = np.unwrap(_compass(field, roll, pitch, settings))
    step = max(1, round(settings.window_s))
    turned = gyro[step::step] - gyro[:-step:step]
    seen = compass[step::step] - compass[:-step:step]
    turning = np.abs(turned) >= settings.min_turn
    if turning.sum() < settings.min_windows:
        return 0.0, (
            f"no yaw drift from the magnetometer: {int(turning.sum())} windows turning "
            f"{math.degrees(settings.min_turn):g}° in {settings.window_s:g} s, "
            f"{settings.min_windows} needed to check that it follows the heading"
        )
    # Δ magnetometer = gain · Δ gyros + the gyros' drift over a window (a constant)
    design = np.column_stack([turned, np.ones(turned.size)])
    (gain, _), *_ = np.linalg.lstsq(design, seen, rcond=None)
    gain = float(gain)
    if not 1.0 / settings.max_gain_ratio <= gain <= settings.max_gain_ratio:
        return 0.0, (
            f"no yaw drift from the magnetometer: its heading turns {gain:.2f} times as much as "
            "the gyros' (its hard or soft iron dominates the field)"
        )
    difference = compass - gyro
    centred = times - times.mean()
    keep = np.ones(times.size, bool)
    slope = 0.0
    for _ in range(4):  # the heading's own error harmonics at the drift-corrected heading
        heading = gyro + slope * centred
        design = np.column_stack(
            [
                np.ones(times.size),
                centred,
                np.cos(heading),
                np.sin(heading),
                np.cos(2.0 * heading),
                np.sin(2.0 * heading),
            ]
        )
        solution, *_ = np.linalg.lstsq(design[keep], difference[keep], rcond=None)
        slope = float(solution[1])
        residual = difference - design @ solution
        spread = float(np.std(residual[keep]))
        keep = np.abs(residual) <= 3.0 * spread  # disturbances out at 3σ
    lag = correlation_time(residual[keep])
    covariance = np.linalg.pinv(design[keep].T @ design[keep])
    sigma = spread * math.sqrt(max(lag, 1.0) * covariance[1, 1])
    sigma = max(sigma, math.sqrt(12.0) * settings.heading_error / float(times[-1] - times[0]))
    drift = -slope
    if abs(slope) <= settings.significance * sigma:
        return 0.0, (
            f"no yaw drift from the magnetometer: its trend against the gyros, "
            f"{math.degrees(drift):+.4f} ± {math.degrees(sigma):.4f} °/s, is within "
            f"{settings.significance:g}σ of zero"
        )
    return drift, (
        f"yaw drift {math.degrees(drift):+.4f} ± {math.degrees(sigma):.4f} °/s from the "
        f"magnetometer's trend against the gyros over {t[-1] - t[0]:.0f} s with no stop "
        f"(quality bit 64; its heading follows the gyros' with gain {gain:.2f})"
    )
