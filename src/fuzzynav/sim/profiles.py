"""Smooth transition shapes used by the trajectory: a step and a pulse on τ ∈ [0, 1].

``step`` is the quintic smoothstep s(τ) = 10τ³ - 15τ⁴ + 6τ⁵: value, first and second derivatives
are continuous at both ends, so a speed that follows it has bounded, continuous jerk. Its peak
slope is s'(½) = 15/8. ``pulse`` is s'(τ) normalised to a peak of 1: p(τ) = 16τ²(1-τ)², which rises
from 0 and returns to 0 with zero slope at both ends (a turn's yaw rate, a lane change's heading).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

HOLD, STEP, PULSE = 0, 1, 2

#: Peak slope of the quintic smoothstep, s'(1/2).
STEP_PEAK_SLOPE = 15.0 / 8.0
#: Integral of the pulse over τ ∈ [0, 1].
PULSE_AREA = 8.0 / 15.0


def shape_value(kind: NDArray[np.int8], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """Value of each sample's shape (``HOLD`` is 0) at ``tau`` ∈ [0, 1]."""
    step = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    pulse = 16.0 * tau**2 * (1.0 - tau) ** 2
    return np.where(kind == STEP, step, np.where(kind == PULSE, pulse, 0.0))


def shape_slope(kind: NDArray[np.int8], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """d(shape)/dτ of each sample's shape at ``tau``."""
    step = 30.0 * tau**2 * (1.0 - tau) ** 2
    pulse = 32.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return np.where(kind == STEP, step, np.where(kind == PULSE, pulse, 0.0))
