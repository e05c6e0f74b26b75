"""Rotations between the body frame (FRD) and the navigation frame (NED).

All functions work on whole arrays: angles of shape ``(n,)`` give matrices of shape ``(n, 3, 3)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def dcm_from_euler(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``C_nb`` (body to navigation) from ZYX Euler angles.

    Parameters
    ----------
    roll, pitch, yaw : array_like
        φ, θ, ψ (rad), rotation order yaw-pitch-roll.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``C_nb`` such that ``v_n = C_nb @ v_b``.
    """
    phi, theta, psi = np.broadcast_arrays(
        np.asarray(roll, float), np.asarray(pitch, float), np.asarray(yaw, float)
    )
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    c = np.empty((*phi.shape, 3, 3))
    c[..., 0, 0] = ct * cp
    c[..., 0, 1] = sf * st * cp - cf * sp
    c[..., 0, 2] = cf * st * cp + sf * sp
    c[..., 1, 0] = ct * sp
    c[..., 1, 1] = sf * st * sp + cf * cp
    c[..., 1, 2] = cf * st * sp - sf * cp
    c[..., 2, 0] = -st
    c[..., 2, 1] = sf * ct
    c[..., 2, 2] = cf * ct
    return c


def quaternion_from_euler(roll: ArrayLike, pitch: ArrayLike, yaw: ArrayLike) -> NDArray[np.float64]:
    """The unit quaternion ``(w, x, y, z)`` of :func:`dcm_from_euler`'s ``C_nb`` (Hamilton
    convention, body to NED, ``w ≥ 0``), shape ``(..., 4)``."""
    half = 0.5 * np.stack(np.broadcast_arrays(*(np.asarray(a, float) for a in (roll, pitch, yaw))))
    (cf, ct, cp), (sf, st, sp) = np.cos(half), np.sin(half)
    cc, ss, cs, sc = ct * cp, st * sp, ct * sp, st * cp
    q = np.stack([cf * cc + sf * ss, sf * cc - cf * ss, cf * sc + sf * cs, cf * cs - sf * sc], -1)
    q *= np.where(q[..., :1] < 0, -1.0, 1.0)
    return q


def euler_from_dcm(c_nb: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """ZYX Euler angles (roll, pitch, yaw) in rad from ``C_nb``; yaw wrapped to (-π, π]."""
    c = np.asarray(c_nb, float)
    roll = np.arctan2(c[..., 2, 1], c[..., 2, 2])
    pitch = -np.arcsin(np.clip(c[..., 2, 0], -1.0, 1.0))
    yaw = wrap_angle(np.arctan2(c[..., 1, 0], c[..., 0, 0]))
    return roll, pitch, yaw


def body_rates_from_euler_rates(
    roll: ArrayLike,
    pitch: ArrayLike,
    roll_rate: ArrayLike,
    pitch_rate: ArrayLike,
    yaw_rate: ArrayLike,
) -> NDArray[np.float64]:
    """Body rates ω_b (rad/s) from Euler angles and their rates: the inverse of the paper's eq. 1-3.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(ω_x, ω_y, ω_z)`` with ω_x = φ̇ - ψ̇ sin θ, ω_y = θ̇ cos φ + ψ̇ sin φ cos θ,
        ω_z = -θ̇ sin φ + ψ̇ cos φ cos θ.
    """
    phi, theta = np.asarray(roll, float), np.asarray(pitch, float)
    dphi, dtheta, dpsi = (np.asarray(x, float) for x in (roll_rate, pitch_rate, yaw_rate))
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.stack(
        [dphi - dpsi * st, dtheta * cf + dpsi * sf * ct, -dtheta * sf + dpsi * cf * ct], axis=-1
    )


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles (rad) to (-π, π]."""
    a = np.asarray(angle, float)
    wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return wrapped
