"""Mounting: the rotation from sensor axes to the body frame (x forward, y right, z down).

Given by the user as an axis mapping (``"x=-z,y=y,z=x"``: body x is the sensor's −z, ...) or as
three angles (the sensor's roll, pitch, yaw in the body frame, degrees), and applied once, at the
edge, to the accelerometer, gyro and magnetometer.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS
from fuzzynav.errors import FuzzynavError
from fuzzynav.rotations import dcm_from_euler
from fuzzynav.sensorlog import SensorLog

_TERM = re.compile(r"^\s*([xyz])\s*=\s*([+-]?)\s*([xyz])\s*$")


def parse_mounting(text: str) -> NDArray[np.float64]:
    """``C_bs`` (sensor → body) from ``"x=-z,y=y,z=x"`` or ``"roll,pitch,yaw"`` (deg).

    Raises
    ------
    FuzzynavError
        Not a permutation with signs, not right-handed, or not three numbers.
    """
    if "=" not in text:
        try:
            angles = [float(v) for v in text.split(",")]
        except ValueError:
            angles = []
        if len(angles) != 3:
            raise FuzzynavError(
                f"mounting {text!r}: give an axis mapping like 'x=-z,y=y,z=x' or three angles "
                f"'roll,pitch,yaw' in degrees"
            )
        return dcm_from_euler(*np.radians(angles))
    matrix = np.zeros((3, 3))
    seen_body, seen_sensor = set(), set()
    for part in text.split(","):
        match = _TERM.match(part)
        if not match:
            raise FuzzynavError(f"mounting {text!r}: {part.strip()!r} is not like 'x=-z'")
        body, sign, sensor = match.groups()
        if body in seen_body or sensor in seen_sensor:
            raise FuzzynavError(f"mounting {text!r}: each axis must appear once on each side")
        seen_body.add(body)
        seen_sensor.add(sensor)
        matrix["xyz".index(body), "xyz".index(sensor)] = -1.0 if sign == "-" else 1.0
    if len(seen_body) != 3:
        raise FuzzynavError(f"mounting {text!r}: map all three body axes x, y, z")
    if np.linalg.det(matrix) < 0:
        raise FuzzynavError(
            f"mounting {text!r}: the mapping is a mirror image (left-handed); flip the sign of one "
            f"axis"
        )
    return matrix


def apply_mounting(log: SensorLog, c_bs: NDArray[np.float64]) -> SensorLog:
    """A copy of ``log`` with its sensor triads rotated into the body frame by ``C_bs``."""
    imu = log.imu.copy()
    for names in (ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS):
        if all(n in imu.columns for n in names):
            rotated = imu[list(names)].to_numpy() @ np.asarray(c_bs).T
            imu[list(names)] = pd.DataFrame(rotated, columns=list(names))
    applied = np.asarray(c_bs) @ np.asarray(log.metadata.mounting)
    metadata = replace(
        log.metadata, mounting=tuple(tuple(float(v) for v in row) for row in applied)
    )
    return replace(log, imu=imu, metadata=metadata)


@dataclass(frozen=True)
class MountingEstimate:
    """The sensor's orientation in the vehicle, estimated from a drive.

    Attributes
    ----------
    c_bs : ndarray, shape (3, 3)
        Rotation from the log's axes to body FRD.
    angles_deg : tuple of float
        The same as the sensor's roll, pitch, yaw in the body frame (deg).
    down_uncertainty_deg, forward_uncertainty_deg : float
        Half the angle between the estimates from the first and the second half of the drive
        (deg): how well the data determine each axis.
    stopped_samples, accelerating_samples : int
        Samples the down and forward axes came from.
    """

    c_bs: NDArray[np.float64]
    angles_deg: tuple[float, float, float]
    down_uncertainty_deg: float
    forward_uncertainty_deg: float
    stopped_samples: int
    accelerating_samples: int


def _angle_deg(u: NDArray[np.float64], v: NDArray[np.float64]) -> float:
    cosine = float(np.clip(abs(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v)), -1.0, 1.0))
    return float(np.degrees(np.arccos(cosine)))


def estimate_mounting(
    log: SensorLog,
    stopped: NDArray[np.bool_],
    *,
    min_acceleration: float = 0.5,
    max_yaw_rate: float = np.radians(3.0),
    window_s: float = 1.0,
) -> MountingEstimate:
    """Down from gravity while stopped; forward from the horizontal accelerations while speeding
    up and braking (not turning), its sign from the accelerations just after each stop (a
    vehicle leaves a stop forwards).

    Parameters
    ----------
    log : SensorLog
        In any axes (the estimate is relative to them).
    stopped : ndarray of bool
        Samples at rest (e.g. :func:`fuzzynav.estimate`'s ``moving == 0``).
    min_acceleration : float
        Horizontal accelerations below this (m/s², 1-s means) carry no direction.
    max_yaw_rate : float
        Samples turning faster than this (rad/s) are left out: their acceleration is lateral.
    window_s : float
        Averaging window of the specific force and rates (s).

    Raises
    ------
    FuzzynavError
        No stop, or too few accelerating samples to tell forward.
    """
    from fuzzynav.estimator.attitude import moving_average
    from fuzzynav.runs import intervals

    if not stopped.any():
        raise FuzzynavError(f"{log.metadata.source}: no stop to find 'down' from; give --mounting")
    rate = log.metadata.rate_hz
    length = max(1, round(window_s * rate))
    force = moving_average(log.acc, length)
    gyr = moving_average(log.gyr, length)

    def down_from(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        mean = log.acc[mask].mean(axis=0)
        return -mean / np.linalg.norm(mean)

    down = down_from(stopped)
    index = np.flatnonzero(stopped)
    half = index[: index.size // 2], index[index.size // 2 :]
    halves = [np.isin(np.arange(len(log)), h) for h in half]
    down_spread = (
        0.5 * _angle_deg(down_from(halves[0]), down_from(halves[1])) if index.size > 1 else 90.0
    )
    horizontal = force - np.outer(force @ down, down)
    yaw_rate = np.abs(gyr @ down)
    accelerating = (
        (~stopped)
        & (np.linalg.norm(horizontal, axis=1) > min_acceleration)
        & (yaw_rate < max_yaw_rate)
    )
    if accelerating.sum() < 3 * length:
        raise FuzzynavError(
            f"{log.metadata.source}: too few straight accelerations or decelerations "
            f"({accelerating.sum()} samples) to tell forward; give --mounting"
        )

    def forward_from(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        h = horizontal[mask]
        _, vectors = np.linalg.eigh(h.T @ h)
        return vectors[:, -1]

    forward = forward_from(accelerating)
    starts = [b + 1 for _, b in intervals(stopped) if b + 1 < len(log)]
    after = np.zeros(len(log), bool)
    for k in starts:
        after[k : k + round(3.0 * rate)] = True
    leaving = after & ~stopped
    sign = float(np.sign(np.sum(horizontal[leaving] @ forward))) if leaving.any() else 1.0
    forward = forward * (sign or 1.0)
    acc_index = np.flatnonzero(accelerating)
    parts = acc_index[: acc_index.size // 2], acc_index[acc_index.size // 2 :]
    forward_spread = 0.5 * _angle_deg(
        forward_from(np.isin(np.arange(len(log)), parts[0])),
        forward_from(np.isin(np.arange(len(log)), parts[1])),
    )
    right = np.cross(down, forward)
    right /= np.linalg.norm(right)
    forward = np.cross(right, down)
    c_bs = np.stack([forward, right, down])  # rows: body axes in the log's axes
    from fuzzynav.rotations import euler_from_dcm

    roll, pitch, yaw = (float(np.degrees(a)) for a in euler_from_dcm(c_bs))
    return MountingEstimate(
        c_bs=c_bs,
        angles_deg=(roll, pitch, yaw),
        down_uncertainty_deg=down_spread,
        forward_uncertainty_deg=forward_spread,
        stopped_samples=int(stopped.sum()),
        accelerating_samples=int(accelerating.sum()),
    )
