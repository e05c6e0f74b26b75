"""Euler-angle rates from gyro rates: the paper's eq. 1-3, full or with its simplifications."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def euler_rates(
    roll: NDArray[np.float64],
    pitch: NDArray[np.float64],
    gyr: NDArray[np.float64],
    *,
    full: bool,
    turning: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """(φ̇, θ̇, ψ̇) in rad/s, shape (n, 3), from body rates ``gyr`` (n, 3) at attitude (φ, θ).

    ``full=True`` is eq. 1-3 as written. ``full=False`` applies the paper's simplifications for a
    land vehicle: yaw ignores ω_y (ψ̇ = cos φ / cos θ · ω_z); pitch takes the ω_z term only while
    ``turning`` (θ̇ = cos φ ω_y − [turning] sin φ ω_z); roll keeps eq. 1 (used only where roll is
    integrated rather than taken from the accelerometer).
    """
    wx, wy, wz = gyr[:, 0], gyr[:, 1], gyr[:, 2]
    sf, cf = np.sin(roll), np.cos(roll)
    tt, ct = np.tan(pitch), np.cos(pitch)
    droll = wx + sf * tt * wy + cf * tt * wz
    if full:
        dpitch = cf * wy - sf * wz
        dyaw = (sf * wy + cf * wz) / ct
    else:
        coupling = sf * wz if turning is None else np.where(turning, sf * wz, 0.0)
        dpitch = cf * wy - coupling
        dyaw = cf * wz / ct
    return np.stack([droll, dpitch, dyaw], axis=1)


def tilt_from_specific_force(
    force: NDArray[np.float64], gravity: float | NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Roll and pitch (rad) from specific force at rest: eq. 5 θ = asin(f_x / g) and eq. 4 with
    the cos θ the paper drops, φ = −asin(f_y / (g cos θ)).

    ``gravity`` (m/s²) defaults to |f|, which keeps the arcsines in range and absorbs an
    accelerometer scale error.
    """
    f = np.atleast_2d(np.asarray(force, float))
    g = np.linalg.norm(f, axis=1) if gravity is None else np.broadcast_to(gravity, f.shape[:1])
    pitch = np.arcsin(np.clip(f[:, 0] / g, -1.0, 1.0))
    roll = -np.arcsin(np.clip(f[:, 1] / (g * np.cos(pitch)), -1.0, 1.0))
    return roll, pitch


def magnetic_heading(
    mag: NDArray[np.float64], roll: NDArray[np.float64], pitch: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Tilt-compensated magnetic heading (rad from magnetic north, clockwise) of calibrated
    magnetometer samples ``mag`` (n, 3) in body axes (DESIGN.md's conventions)."""
    m = np.atleast_2d(mag)
    sf, cf, st, ct = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    xh = m[:, 0] * ct + m[:, 1] * sf * st + m[:, 2] * cf * st
    yh = m[:, 1] * cf - m[:, 2] * sf
    return np.arctan2(-yh, xh)


def integrate_gyros(
    t: NDArray[np.float64],
    gyr: NDArray[np.float64],
    initial: NDArray[np.float64] | tuple[float, float, float],
    error_rate: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> NDArray[np.float64]:
    """Roll, pitch, yaw (n, 3) in rad from the full eq. 1-3 on body rates ``gyr`` (n, 3) rad/s,
    from ``initial`` at ``t[0]``, less a constant Euler-rate ``error_rate`` (rad/s), no reset."""
    from fuzzynav.estimator._kernels import integrate_full

    n = len(t)
    return integrate_full(
        np.ascontiguousarray(t, dtype=float),
        np.ascontiguousarray(gyr, dtype=float),
        np.tile(np.asarray(error_rate, float), (n, 1)),
        np.zeros(n, np.bool_),
        np.zeros((n, 3)),
        np.array(initial, float),
    )
