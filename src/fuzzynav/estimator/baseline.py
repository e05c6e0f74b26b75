"""The paper's "no aid" baseline (part 8): the same log from the gyros alone.

Eq. 1-3 integrated as written from the same initial attitude, with no stops, no resets and no
error-rate compensation; forward speed and track by the same eq. 7-9, never zeroed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.estimator.deadreckoning import dead_reckon
from fuzzynav.estimator.euler import integrate_gyros
from fuzzynav.estimator.frames import estimates_frame
from fuzzynav.runs import Segments


def gyro_only(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    initial: tuple[float, float, float],
    gravity: float,
    initial_speed: float = 0.0,
    *,
    non_negative: bool = True,
) -> pd.DataFrame:
    """The baseline as an estimates table (``rating`` NaN, ``moving`` 1 throughout).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times (s).
    acc, gyr : ndarray, shape (n, 3)
        Specific force (m/s²) and body rates (rad/s) in body axes.
    initial : tuple of float
        Roll, pitch, yaw at ``t[0]`` (rad), the fused estimate's start-up.
    gravity : float
        g of eq. 7 (m/s²).
    initial_speed : float
        Speed at ``t[0]`` (m/s).
    non_negative : bool
        Clamp the speed at 0.
    """
    n = len(t)
    never = Segments(np.zeros(n, bool))
    attitude = integrate_gyros(t, gyr, initial)
    speed, north, east = dead_reckon(
        t,
        acc[:, 0],
        attitude[:, 1],
        attitude[:, 2],
        np.full(n, gravity),
        never,
        non_negative,
        initial_speed,
    )
    return estimates_frame(t, *attitude.T, speed, north, east, np.nan, np.ones(n))
