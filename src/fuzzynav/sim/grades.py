"""Sensor grades of the simulator (DESIGN.md's contract; do not tune them to flatter results).

All values are 1σ per axis unless said. Values DESIGN.md leaves open are marked "(ours)" and
documented in docs/simulator.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fuzzynav.errors import ScenarioError

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class InertialSpec:
    """Error model of one triad (gyro or accelerometer), SI units.

    Parameters
    ----------
    white_noise : float
        Noise density (rad/s/√Hz or m/s²/√Hz); the per-sample σ at rate f is ``white_noise * √f``.
    turn_on_bias : float
        Constant bias per run, 1σ (rad/s or m/s²).
    in_run_bias : float
        Stationary σ of the first-order Gauss-Markov bias (rad/s or m/s²).
    correlation_time : float
        Correlation time of the Gauss-Markov bias (s).
    scale_factor : float
        Scale-factor error, 1σ (fraction).
    misalignment : float
        Axis misalignment, 1σ per off-diagonal element (rad).
    """

    white_noise: float
    turn_on_bias: float
    in_run_bias: float
    correlation_time: float
    scale_factor: float
    misalignment: float


@dataclass(frozen=True)
class MagnetometerSpec:
    """Error model of the magnetometer.

    Parameters
    ----------
    white_noise : float
        Per-sample noise, 1σ (µT).
    hard_iron : float
        Each hard-iron component is drawn uniformly in ±``hard_iron`` (µT).
    soft_iron_scale : float
        Diagonal soft-iron terms drawn uniformly in 1 ± ``soft_iron_scale``.
    soft_iron_cross : float
        Off-diagonal (symmetric) soft-iron terms drawn uniformly in ±``soft_iron_cross``.
    """

    white_noise: float
    hard_iron: float
    soft_iron_scale: float
    soft_iron_cross: float


@dataclass(frozen=True)
class SensorGrade:
    """A named set of sensor error models."""

    name: str
    description: str
    gyro: InertialSpec
    accel: InertialSpec
    mag: MagnetometerSpec


_MT9_GYRO = InertialSpec(0.05 * _DEG, 0.5 * _DEG, 0.02 * _DEG, 300.0, 0.005, 0.2 * _DEG)
_MT9_ACCEL = InertialSpec(0.002, 0.02, 0.002, 300.0, 0.003, 0.2 * _DEG)
_MT9_MAG = MagnetometerSpec(0.3, 5.0, 0.05, 0.02)

GRADES: dict[str, SensorGrade] = {
    "mt9": SensorGrade(
        "mt9",
        "the paper's class of sensor (Xsens MT9/MTx datasheet class), the default",
        _MT9_GYRO,
        _MT9_ACCEL,
        _MT9_MAG,
    ),
    "phone": SensorGrade(
        "phone",
        "a modern phone; scale factor, misalignment, accelerometer in-run bias and soft iron "
        "(ours) as mt9",
        InertialSpec(0.007 * _DEG, 0.7 * _DEG, 0.01 * _DEG, 300.0, 0.005, 0.2 * _DEG),
        InertialSpec(0.002, 0.05, 0.002, 300.0, 0.003, 0.2 * _DEG),
        MagnetometerSpec(0.5, 50.0, 0.05, 0.02),
    ),
    "tactical": SensorGrade(
        "tactical",
        "a tactical-grade IMU; in-run biases, scale factors, misalignments (ours) and "
        "magnetometer (mt9)",
        InertialSpec(0.002 * _DEG, 0.003 * _DEG, 0.001 * _DEG, 300.0, 1e-4, 0.01 * _DEG),
        InertialSpec(0.0005, 0.001, 0.0002, 300.0, 1e-4, 0.01 * _DEG),
        _MT9_MAG,
    ),
}


def grade(name: str) -> SensorGrade:
    """The sensor grade ``name`` (one of :data:`GRADES`)."""
    try:
        return GRADES[name]
    except KeyError:
        raise ScenarioError(
            f"unknown sensor grade {name!r}; choose one of {', '.join(GRADES)}"
        ) from None
