"""Smooth transition shapes used by the trajectory on τ ∈ [0, 1]: step, pulse and ramp.

``ramp`` is a trapezoid of rate: the rate builds up over a fraction r of the transition along a
smoothstep, holds, and eases off the same way, as a driver accelerates or brakes; with a peak
acceleration a and a build-up time T_r a speed change Δv takes T = Δv / a + T_r, and its jerk
peaks at 15/8 · a / T_r.

``step`` is the quintic smoothstep s(τ) = 10τ³ - 15τ⁴ + 6τ⁵: value, first and second derivatives
are continuous at both ends, so a speed that follows it has bounded, continuous jerk. Its peak
slope is s'(½) = 15/8. ``pulse`` is s'(τ) normalised to a peak of 1: p(τ) = 16τ²(1-τ)², which rises
from 0 and returns to 0 with zero slope at both ends (a turn's yaw rate, a lane change's heading).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

HOLD, STEP, PULSE, RAMP = 0, 1, 2, 3

#: Peak slope of the quintic smoothstep, s'(1/2).
STEP_PEAK_SLOPE = 15.0 / 8.0
#: Integral of the pulse over τ ∈ [0, 1].
PULSE_AREA = 8.0 / 15.0


def _smoothstep(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def _smoothstep_integral(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return u**4 * (2.5 + u * (-3.0 + u))


def _smoothstep_slope(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return 30.0 * u**2 * (1.0 - u) ** 2


def _ramp(tau: NDArray[np.float64], r: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Value, slope and curvature of the ramp shape with ramp fraction ``r`` ∈ (0, 0.5]."""
    r = np.maximum(r, 1e-12)
    area = 1.0 - r
    up = np.clip(tau / r, 0.0, 1.0)
    down = np.clip((1.0 - tau) / r, 0.0, 1.0)
    value = np.where(
        tau < r,
        r * _smoothstep_integral(up),
        np.where(tau <= 1.0 - r, 0.5 * r + (tau - r), area - r * _smoothstep_integral(down)),
    )
    slope = np.where(tau < r, _smoothstep(up), np.where(tau <= 1.0 - r, 1.0, _smoothstep(down)))
    curvature = np.where(
        tau < r,
        _smoothstep_slope(up) / r,
        np.where(tau <= 1.0 - r, 0.0, -_smoothstep_slope(down) / r),
    )
    return value / area, slope / area, curvature / area


def shape_value(
    kind: NDArray[np.int8], tau: NDArray[np.float64], ramp: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """Value of each sample's shape (``HOLD`` is 0) at ``tau`` ∈ [0, 1].

    ``ramp`` is the ramp fraction of ``RAMP`` shapes (the time the rate takes to build up, as a
    fraction of the transition).
    """
    step = _smoothstep(tau)
    pulse = 16.0 * tau**2 * (1.0 - tau) ** 2
    out = np.where(kind == STEP, step, np.where(kind == PULSE, pulse, 0.0))
    if ramp is not None:
        out = np.where(kind == RAMP, _ramp(tau, ramp)[0], out)
    return out


def shape_slope(
    kind: NDArray[np.int8], tau: NDArray[np.float64], ramp: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """d(shape)/dτ of each sample's shape at ``tau``."""
    step = _smoothstep_slope(tau)
    pulse = 32.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    out = np.where(kind == STEP, step, np.where(kind == PULSE, pulse, 0.0))
    if ramp is not None:
        out = np.where(kind == RAMP, _ramp(tau, ramp)[1], out)
    return out


def shape_curvature(
    kind: NDArray[np.int8], tau: NDArray[np.float64], ramp: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """d²(shape)/dτ² of each sample's shape at ``tau`` (bounded; zero at the ends but for pulse)."""
    step = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    pulse = 32.0 * (1.0 - 6.0 * tau + 6.0 * tau**2)
    out = np.where(kind == STEP, step, np.where(kind == PULSE, pulse, 0.0))
    if ramp is not None:
        out = np.where(kind == RAMP, _ramp(tau, ramp)[2], out)
    return out
