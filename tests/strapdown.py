"""A reference strapdown integrator for tests: quaternion attitude, NED velocity and position, RK4.

Independent of the simulator's closed-form truth: it only uses the body rates and specific force.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from fuzzynav.conventions import STANDARD_GRAVITY
from fuzzynav.rotations import dcm_from_euler


def _quat_from_dcm(c: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1.0 + c[0, 0] + c[1, 1] + c[2, 2])) / 2.0
    x = math.copysign(
        math.sqrt(max(0.0, 1.0 + c[0, 0] - c[1, 1] - c[2, 2])) / 2.0, c[2, 1] - c[1, 2]
    )
    y = math.copysign(
        math.sqrt(max(0.0, 1.0 - c[0, 0] + c[1, 1] - c[2, 2])) / 2.0, c[0, 2] - c[2, 0]
    )
    z = math.copysign(
        math.sqrt(max(0.0, 1.0 - c[0, 0] - c[1, 1] + c[2, 2])) / 2.0, c[1, 0] - c[0, 1]
    )
    return np.array([w, x, y, z])


def dcm_from_quat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _derivative(state: np.ndarray, omega: np.ndarray, force: np.ndarray) -> np.ndarray:
    q = state[:4]
    w, x, y, z = q
    p, r_, s = omega
    dq = 0.5 * np.array(
        [
            -x * p - y * r_ - z * s,
            w * p + y * s - z * r_,
            w * r_ - x * s + z * p,
            w * s + x * r_ - y * p,
        ]
    )
    dv = dcm_from_quat(q) @ force + np.array([0.0, 0.0, STANDARD_GRAVITY])
    return np.concatenate([dq, dv, state[4:7]])


def integrate(
    inputs: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    t0: float,
    t1: float,
    step: float,
    roll0: float,
    pitch0: float,
    yaw0: float,
    vel0: np.ndarray,
    every: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RK4 from ``t0`` to ``t1`` with ``step``; ``inputs(t)`` gives (ω_b, f_b) arrays at times t.

    Returns times, C_nb (m, 3, 3) and positions (m, 3) every ``every`` steps.
    """
    steps = round((t1 - t0) / step)
    grid = t0 + np.arange(2 * steps + 1) * (step / 2.0)
    omega, force = inputs(grid)
    state = np.concatenate([_quat_from_dcm(dcm_from_euler(roll0, pitch0, yaw0)), vel0, np.zeros(3)])
    times, dcms, positions = [t0], [dcm_from_quat(state[:4])], [np.zeros(3)]
    for k in range(steps):
        i = 2 * k
        k1 = _derivative(state, omega[i], force[i])
        k2 = _derivative(state + 0.5 * step * k1, omega[i + 1], force[i + 1])
        k3 = _derivative(state + 0.5 * step * k2, omega[i + 1], force[i + 1])
        k4 = _derivative(state + step * k3, omega[i + 2], force[i + 2])
        state = state + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        state[:4] /= np.linalg.norm(state[:4])
        if (k + 1) % every == 0:
            times.append(grid[i + 2])
            dcms.append(dcm_from_quat(state[:4]))
            positions.append(state[7:10].copy())
    return np.array(times), np.array(dcms), np.array(positions)
