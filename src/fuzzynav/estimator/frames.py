"""An estimate as a table: DESIGN.md's ``estimates.csv`` columns, built one way for the fused
estimate, the gyro-only baseline and the online rows."""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from fuzzynav.conventions import ESTIMATE_COLUMNS
from fuzzynav.rotations import wrap_angle


def estimates_frame(
    t: ArrayLike,
    roll: ArrayLike,
    pitch: ArrayLike,
    yaw: ArrayLike,
    speed: ArrayLike,
    north: ArrayLike,
    east: ArrayLike,
    rating: ArrayLike | float,
    moving: ArrayLike,
) -> pd.DataFrame:
    """``t roll pitch yaw speed north east rating moving`` (s, rad, rad, rad wrapped to
    (-π, π], m/s, m, m, 1, 0/1); a scalar ``rating`` (the baseline's NaN) fills its column."""
    return pd.DataFrame(
        {
            "t": t,
            "roll": roll,
            "pitch": pitch,
            "yaw": wrap_angle(yaw),
            "speed": speed,
            "north": north,
            "east": east,
            "rating": np.broadcast_to(np.asarray(rating, dtype=float), np.shape(t)),
            "moving": np.asarray(moving).astype(np.int8),
        },
        columns=list(ESTIMATE_COLUMNS),
    )
