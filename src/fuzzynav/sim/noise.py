"""Random processes sampled at a uniform rate, vectorised with a linear filter."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter


def gauss_markov(
    rng: np.random.Generator, count: int, dt: float, sigma: float, tau: float, axes: int = 3
) -> NDArray[np.float64]:
    """Stationary first-order Gauss-Markov process, exactly discretised.

    ``x[k] = a x[k-1] + σ √(1 - a²) w[k]`` with ``a = exp(-dt/τ)``, ``w ~ N(0, 1)`` and the state
    before the first sample drawn from the stationary N(0, σ²), so the process is stationary from
    the first sample.

    Parameters
    ----------
    rng : numpy.random.Generator
    count : int
        Number of samples.
    dt : float
        Sample period (s).
    sigma : float
        Stationary standard deviation (units of the process).
    tau : float
        Correlation time (s).
    axes : int
        Independent components (columns).

    Returns
    -------
    ndarray, shape (count, axes)
    """
    a = math.exp(-dt / tau)
    start = rng.standard_normal(axes) * sigma
    drive = rng.standard_normal((count, axes)) * (sigma * math.sqrt(1.0 - a * a))
    out, _ = lfilter([1.0], [1.0, -a], drive, axis=0, zi=(a * start)[None, :])
    return out
