"""Cumulative integrals of sampled series, with numpy alone (importing ``scipy.integrate`` for
one function would cost every run about 50 MB)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def cumulative_trapezoid(y: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """The integral of ``y`` over the times ``t`` (s) from the first sample to each, by the
    trapezoid rule: 0 at ``t[0]``, in ``y``'s unit times seconds. The same numbers as
    ``scipy.integrate.cumulative_trapezoid(y, t, initial=0)``."""
    y = np.asarray(y, dtype=float)
    if y.size == 0:
        return y.copy()
    steps = np.diff(np.asarray(t, dtype=float))
    return np.concatenate([[0.0], np.cumsum(steps * (y[1:] + y[:-1]) / 2.0)])
