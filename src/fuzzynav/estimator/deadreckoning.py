"""Dead reckoning with the constrained motion model (the paper's eq. 7-9), part 6.

V̇_f = A_x − g sin θ (eq. 7), ẋ_t = V_f cos θ cos ψ (eq. 8), ẏ_t = V_f cos θ sin ψ (eq. 9), in the
local tangent plane (north, east), integrated by the trapezoidal rule; the forward speed is forced
to zero while stopped.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fuzzynav.runs import Segments


def dead_reckon(
    t: NDArray[np.float64],
    force_x: NDArray[np.float64],
    pitch: NDArray[np.float64],
    yaw: NDArray[np.float64],
    gravity: NDArray[np.float64],
    segments: Segments,
    non_negative: bool,
    initial_speed: float = 0.0,
    *,
    max_speed: float = np.inf,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eq. 7-9: forward speed from V̇ = A_x − g sin θ, zero while ``segments`` (the stop/move
    segmentation) says stopped, ``initial_speed`` (m/s) at the first sample of a log that starts
    moving, at most ``max_speed`` (m/s); north, east from it."""
    accel = force_x - gravity * np.sin(pitch)
    speed = np.zeros_like(t)
    dt = np.diff(t)
    for a, b in segments.moves:
        start = max(a - 1, 0)
        v0 = initial_speed if a == 0 else 0.0
        inc = 0.5 * (accel[start + 1 : b + 1] + accel[start:b]) * dt[start:b]
        # clamped as it integrates for a vehicle that does not reverse
        v = _clamped_cumsum(inc, v0) if non_negative else v0 + np.cumsum(inc)
        speed[start] = v0 if a == 0 else speed[start]
        speed[start + 1 : b + 1] = v
    speed[segments.stopped] = 0.0
    np.minimum(speed, max_speed, out=speed)
    return (speed, *track(t, speed, pitch, yaw))


def track(
    t: NDArray[np.float64],
    speed: NDArray[np.float64],
    pitch: NDArray[np.float64],
    yaw: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eq. 8-9: north and east (m) from the forward speed (m/s), pitch and yaw (rad)."""
    dt = np.diff(t)
    ground = speed * np.cos(pitch)
    north_rate, east_rate = ground * np.cos(yaw), ground * np.sin(yaw)  # m/s
    north = np.concatenate([[0.0], np.cumsum(0.5 * (north_rate[1:] + north_rate[:-1]) * dt)])
    east = np.concatenate([[0.0], np.cumsum(0.5 * (east_rate[1:] + east_rate[:-1]) * dt)])
    return north, east


def _clamped_cumsum(increments: NDArray[np.float64], start: float = 0.0) -> NDArray[np.float64]:
    """Running sum from ``start`` ≥ 0 that never goes below 0: v_k = max(0, v_{k-1} + Δ_k).

    Vectorised: with the plain sums S_k, v_k = S_k − min(0, min_{j≤k} S_j).
    """
    total = start + np.cumsum(increments)
    return total - np.minimum(0.0, np.minimum.accumulate(np.minimum(total, 0.0)))
