"""Mounting: the rotation from sensor axes to the body frame (x forward, y right, z down).

Given by the user as an axis mapping (``"x=-z,y=y,z=x"``: body x is the sensor's −z, ...) or as
three angles (the sensor's roll, pitch, yaw in the body frame, degrees), and applied once, at the
edge, to the accelerometer, gyro and magnetometer.
"""

from __future__ import annotations

import re
from dataclasses import replace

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
