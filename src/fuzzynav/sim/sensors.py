"""Sensor error models: the installation (drawn once per sensor seed) and each run's errors.

A measured triad in sensor axes is ``y = K (C_sb x_b) + b_on + b_gm(t) + w(t)`` where ``x_b`` is
the true specific force or body rate plus vehicle vibration in body axes, ``C_sb`` the mounting,
``K = I + diag(scale factors) + misalignment`` (off-diagonal), ``b_on`` the turn-on bias,
``b_gm`` the Gauss-Markov in-run bias and ``w`` white noise. The magnetometer measures
``m = W (C_sb C_bn (m_n + d_n(t))) + h + w`` with soft iron W, hard iron h and transient
disturbances d_n.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.rotations import dcm_from_euler
from fuzzynav.sim.grades import InertialSpec, MagnetometerSpec, SensorGrade
from fuzzynav.sim.noise import gauss_markov


@dataclass(frozen=True)
class Installation:
    """What the sensor seed draws: the sensor unit's fixed errors and how it is mounted.

    Attributes
    ----------
    gyro_matrix, accel_matrix : ndarray, shape (3, 3)
        ``K = I + diag(scale factors) + misalignment`` (dimensionless).
    soft_iron : ndarray, shape (3, 3)
        Symmetric soft-iron matrix W (dimensionless).
    hard_iron : ndarray, shape (3,)
        Hard-iron offset h (µT).
    mounting_deg : ndarray, shape (3,)
        Sensor attitude in the body frame, roll/pitch/yaw (deg).
    c_bs : ndarray, shape (3, 3)
        Rotation from sensor axes to body FRD.
    """

    gyro_matrix: NDArray[np.float64]
    accel_matrix: NDArray[np.float64]
    soft_iron: NDArray[np.float64]
    hard_iron: NDArray[np.float64]
    mounting_deg: NDArray[np.float64]
    c_bs: NDArray[np.float64]


def _error_matrix(rng: np.random.Generator, spec: InertialSpec) -> NDArray[np.float64]:
    matrix = np.eye(3) + np.diag(rng.standard_normal(3) * spec.scale_factor)
    off = ~np.eye(3, dtype=bool)
    matrix[off] += rng.standard_normal(6) * spec.misalignment
    return matrix


def draw_installation(
    grade: SensorGrade,
    sensor_seed: int,
    *,
    mounting_deg: tuple[float, float, float] = (0.0, 0.0, 0.0),
    random_mounting_deg: float = 0.0,
) -> Installation:
    """Draw the installation of one sensor unit from ``sensor_seed``.

    Parameters
    ----------
    grade : SensorGrade
    sensor_seed : int
        Seed of the installation; the same seed gives the same unit, whatever the run seed.
    mounting_deg : tuple of float
        Fixed sensor attitude in the body frame, roll/pitch/yaw (deg).
    random_mounting_deg : float
        If > 0, add to each mounting angle a uniform draw in ± this (deg).
    """
    gyro_rng, accel_rng, mag_rng, mount_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(sensor_seed).spawn(4)
    )
    mag: MagnetometerSpec = grade.mag
    soft = np.diag(1.0 + mag_rng.uniform(-mag.soft_iron_scale, mag.soft_iron_scale, 3))
    cross = mag_rng.uniform(-mag.soft_iron_cross, mag.soft_iron_cross, 3)
    soft[0, 1] = soft[1, 0] = cross[0]
    soft[0, 2] = soft[2, 0] = cross[1]
    soft[1, 2] = soft[2, 1] = cross[2]
    hard = mag_rng.uniform(-mag.hard_iron, mag.hard_iron, 3)
    angles = np.asarray(mounting_deg, float) + (
        mount_rng.uniform(-random_mounting_deg, random_mounting_deg, 3)
        if random_mounting_deg > 0
        else 0.0
    )
    return Installation(
        gyro_matrix=_error_matrix(gyro_rng, grade.gyro),
        accel_matrix=_error_matrix(accel_rng, grade.accel),
        soft_iron=soft,
        hard_iron=hard,
        mounting_deg=angles,
        c_bs=dcm_from_euler(*np.radians(angles)),
    )


@dataclass(frozen=True)
class TriadRun:
    """One run's errors of a triad: the turn-on bias, in-run bias and white noise added."""

    turn_on_bias: NDArray[np.float64]
    in_run_bias: NDArray[np.float64]
    white_noise: NDArray[np.float64]


def measure_triad(
    true_b: NDArray[np.float64],
    matrix: NDArray[np.float64],
    c_bs: NDArray[np.float64],
    spec: InertialSpec,
    rate_hz: float,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float64], TriadRun]:
    """Measured output in sensor axes of a triad sensing ``true_b`` (n, 3) in body axes.

    Returns
    -------
    measured : ndarray, shape (n, 3)
    components : TriadRun
        The turn-on bias (3,), in-run bias (n, 3) and white noise (n, 3) that were added.
    """
    count = true_b.shape[0]
    turn_on = rng.standard_normal(3) * spec.turn_on_bias
    in_run = gauss_markov(rng, count, 1.0 / rate_hz, spec.in_run_bias, spec.correlation_time)
    white = rng.standard_normal((count, 3)) * (spec.white_noise * math.sqrt(rate_hz))
    measured = true_b @ (matrix @ c_bs.T).T + turn_on + in_run + white
    return measured, TriadRun(turn_on, in_run, white)


def measure_magnetometer(
    field_n: NDArray[np.float64],
    c_nb: NDArray[np.float64],
    installation: Installation,
    spec: MagnetometerSpec,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Magnetometer output (µT) in sensor axes for the external field ``field_n`` (n, 3) in NED."""
    field_b = np.einsum("nji,nj->ni", c_nb, field_n)
    transform = installation.soft_iron @ installation.c_bs.T
    white = rng.standard_normal(field_b.shape) * spec.white_noise
    return field_b @ transform.T + installation.hard_iron + white
