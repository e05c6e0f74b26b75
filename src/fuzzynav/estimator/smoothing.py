"""Batch smoothing of the moving segments on the stops they arrive at (beyond the paper).

A moving segment that ends at a stop arrives there with errors the stop then reveals: the gyro
heading differs from the stop's magnetometer heading, the gyro pitch from the stop's
accelerometer pitch, and the dead-reckoned speed is not zero. Modelling the attitude error as a
random walk from the stop the segment began at (the gyro's angle random walk and bias drift,
the steps a roll error makes through a turn), its conditional mean given those end
measurements spreads them back over the segment:

* **heading**, given its mismatch δψ(T) alone: the Brownian bridge, δψ̂(t) = δψ(T)·t/T;
* **pitch and speed**, given the pitch mismatch δθ(T) and the speed V̂(T) the unclamped eq. 7
  reaches (the vehicle is at rest, so V̂(T) = −g ∫ δθ dt): with Cov(δθ(t), δθ(T)) ∝ t and
  Cov(δθ(t), −g∫δθ) ∝ −g(tT − t²/2), δθ̂(t) is a quadratic in t that meets both, and the
  random walk's intensity cancels, so nothing is tuned.

t is the time since the stop sample before the segment (or since the log's first sample).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from fuzzynav.runs import correlation_time

#: A segment's pitch and speed closure is refused (its pitch and speed kept as they were) when
#: the speed it gives, clamped at 0 as eq. 7 is, misses the arrival speed by more than
#: ``MISS_TOLERANCE`` (m/s) with more than ``CLAMP_SHARE`` of the segment at the clamp: the
#: closure is linear in eq. 7 unclamped, and long stretches at the clamp break it. Of mode
#: "closed"'s 3,142 closures in the robustness matrix (seeds 1-10), 99 % land within 0.05 m/s
#: of the arrival speed, 99.9 % within 0.9, and none has more than 6.8 % of its segment at the
#: clamp (p99.9 3.2 %). The real phone drive's 107-s segment misses by 1.8 m/s with 2 % at
#: the clamp, and closing it still brings its speed RMS from 10.4 to 4.0 m/s. The real Husky
#: robot's first segment (237 s, no stop before it) misses by 11.3 m/s with 17.9 % at the
#: clamp, and closing it made its speed RMS 3.68 m/s against online's 2.22. Only that one real
#: case lies beyond.
MISS_TOLERANCE = 0.5
CLAMP_SHARE = 0.10


def close_heading_on_stops(
    t: NDArray[np.float64],
    yaw: NDArray[np.float64],
    moving: list[tuple[int, int]],
    arrivals: dict[int, float],
) -> None:
    """Spread each moving segment's heading mismatch with the stop it arrives at over it.

    ``yaw`` (n,) rad is changed in place. ``moving`` holds the moving runs ``(first, last)``;
    ``arrivals`` maps the first sample of a used stop to its magnetometer heading (rad; NaN: not
    usable). For a run ending just before such a stop, the mismatch δ = yaw[last] − heading
    (wrapped to ±π) is removed as δ·t/T.
    """
    for first, last in moving:
        heading = arrivals.get(last + 1, math.nan)
        origin = max(first - 1, 0)
        if not math.isfinite(heading) or t[last] <= t[origin]:
            continue
        mismatch = math.remainder(yaw[last] - heading, 2.0 * math.pi)
        yaw[first : last + 1] -= (
            mismatch * (t[first : last + 1] - t[origin]) / (t[last] - t[origin])
        )


def clamp_breaks(speed: NDArray[np.float64], arrival: float) -> bool:
    """Whether a segment's closed speed ``speed`` (m/s, clamped at 0 as eq. 7 is) broke the
    closure's linear model: it misses the ``arrival`` speed (m/s) at its end by more than
    :data:`MISS_TOLERANCE` with more than :data:`CLAMP_SHARE` of its samples at the clamp."""
    at_clamp = float(np.mean(speed <= 0.0)) if speed.size else 0.0
    return abs(float(speed[-1]) - arrival) > MISS_TOLERANCE and at_clamp > CLAMP_SHARE


def pitch_correction(
    tau: NDArray[np.float64], pitch_mismatch: float, end_speed: float, gravity: float
) -> NDArray[np.float64]:
    """δθ̂ (rad) at times ``tau`` (s since the segment began, the last one its end T) given the
    pitch mismatch δθ(T) (rad) and the unclamped end speed V̂(T) (m/s) of a vehicle at rest.

    The conditional mean of a random walk δθ from 0 given δθ(T) and −g∫₀ᵀδθ dt = V̂(T).
    """
    duration = float(tau[-1])
    g = gravity
    gram = np.array(
        [
            [duration, -g * duration**2 / 2.0],
            [-g * duration**2 / 2.0, g**2 * duration**3 / 3.0],
        ]
    )
    weights = np.linalg.solve(gram, [pitch_mismatch, end_speed])
    return weights[0] * tau - weights[1] * g * (tau * duration - tau**2 / 2.0)


def close_pitch_and_speed_on_stops(
    t: NDArray[np.float64],
    pitch: NDArray[np.float64],
    moving: list[tuple[int, int]],
    arrivals: dict[int, float],
    unclamped_speed: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    gravity: NDArray[np.float64],
    iterations: int = 2,
    anchors: dict[int, float] | None = None,
) -> None:
    """Correct ``pitch`` (n,) rad in place so each segment meets its stop's pitch and speed 0.

    ``arrivals`` maps the first sample of a used stop to its static pitch (rad);
    ``unclamped_speed(pitch)`` is eq. 7 without the non-negative clamp (m/s, per sample);
    ``gravity`` (n,) m/s². Eq. 7 is nonlinear in θ (sin θ), so the linear correction is
    repeated ``iterations`` times. ``anchors`` maps samples inside a segment where the vehicle
    is at rest for the speed (a turn in place, :func:`.speedaid.spin_rests`) to their pitch: the
    segment is closed part by part on them, each part from the one before, and what a part
    removes at its end is removed from the rest of the segment too (it is not reset there).
    """
    closable = [(a, b) for a, b in moving if b + 1 in arrivals and t[b] > t[max(a - 1, 0)]]
    anchors = anchors or {}
    for _ in range(iterations):
        speed = unclamped_speed(pitch)
        for first, last in closable:
            inside = sorted(k for k in anchors if first < k <= last)
            if not inside:
                origin = max(first - 1, 0)
                tau = t[first : last + 1] - t[origin]
                pitch[first : last + 1] -= pitch_correction(
                    tau, pitch[last] - arrivals[last + 1], float(speed[last]), float(gravity[last])
                )
                continue
            ends = [*(k - 1 for k in inside), last]  # each part ends before its rest
            targets = [anchors[k] for k in inside] + [arrivals[last + 1]]
            start = first
            for end, target in zip(ends, targets, strict=True):
                if end > start:
                    origin = max(start - 1, 0)
                    tau = t[start : end + 1] - t[origin]
                    ahead = (
                        float(speed[end] - speed[origin]) if start > first else float(speed[end])
                    )
                    correction = pitch_correction(
                        tau, pitch[end] - target, ahead, float(gravity[end])
                    )
                    pitch[start : end + 1] -= correction
                    pitch[end + 1 : last + 1] -= correction[-1]
                    speed = unclamped_speed(pitch)
                start = end + 1


def speed_trend_pitch(
    t: NDArray[np.float64],
    speed: NDArray[np.float64],
    gravity: float,
    significance: float,
) -> tuple[float, float]:
    """The pitch drift rate β (rad/s) that a segment's unclamped eq. 7 speed ``speed`` (m/s) at
    times ``t`` (s) shows, and its σ: a pitch error growing as β·τ makes the speed err by
    −g β τ²/2, so β = −2 p₂ / g for the quadratic term p₂ of a least-squares fit
    p₀ + p₁τ + p₂τ². It takes the true speed to have no such trend of its own (an on-ramp from
    0 to 30 m/s in 45 s at the start of 10 minutes reads as 0.001 °/s, but a drive's own speed
    curve over a minute can read as more: the estimator uses it only where eq. 7 has left a land
    vehicle's speed); σ comes from the fit's residuals with their correlation time. Returns
    (0, σ) when |β| is within ``significance`` σ."""
    tau = t - t[0]
    scale = float(tau[-1])
    x = tau / scale
    design = np.column_stack([np.ones(x.size), x, x * x])
    solution, *_ = np.linalg.lstsq(design, speed, rcond=None)
    residual = speed - design @ solution
    lag = correlation_time(residual)
    covariance = np.linalg.pinv(design.T @ design)
    sigma_p2 = float(np.std(residual)) * math.sqrt(max(lag, 1.0) * covariance[2, 2])
    beta = -2.0 * float(solution[2]) / scale**2 / gravity
    sigma = 2.0 * sigma_p2 / scale**2 / gravity
    if abs(beta) <= significance * sigma:
        return 0.0, sigma
    return beta, sigma
