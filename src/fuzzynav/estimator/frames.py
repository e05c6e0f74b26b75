"""An estimate as a table: DESIGN.md's ``estimates.csv`` columns, built one way for the fused
estimate, the gyro-only baseline and the online rows."""

from __future__ import annotations

import functools

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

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


@functools.lru_cache(maxsize=8)
def _column_index(names: tuple[str, ...]) -> pd.Index:
    return pd.Index(names)


#: pandas' constructor from column arrays (1.x to 3.x), None where a pandas lacks it.
_FROM_ARRAYS = getattr(pd.DataFrame, "_from_arrays", None)


def column_table(columns: dict[str, NDArray]) -> pd.DataFrame:
    """A table of the equal-length 1-D arrays ``columns`` (each kept, not copied), built by
    pandas' constructor from column arrays without checking them again: a quarter of the cost
    of ``pd.DataFrame(columns)``, which was most of an online ``update`` in chunks of 100
    samples. The public constructor where a pandas lacks that one."""
    if _FROM_ARRAYS is None:
        return pd.DataFrame(columns, copy=False)
    arrays = list(columns.values())
    rows = len(arrays[0]) if arrays else 0
    return _FROM_ARRAYS(
        arrays,
        columns=_column_index(tuple(columns)),
        index=pd.RangeIndex(rows),
        verify_integrity=False,
    )
