"""Allan variance: characterise an inertial sensor's noise from a static recording.

Used to check the simulator's error models and, by users, to read their own IMU's white noise
(the Allan deviation at τ = 1 s) and bias instability from a long static log.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def cluster_times(count: int, rate_hz: float, per_decade: int = 10) -> NDArray[np.float64]:
    """Log-spaced cluster times τ (s) from one sample period up to a third of the record."""
    largest = max(1, count // 3)
    sizes = np.unique(np.round(np.logspace(0, np.log10(largest), per_decade * 8)).astype(np.int64))
    return sizes / rate_hz


def allan_variance(samples: ArrayLike, rate_hz: float, taus: ArrayLike) -> NDArray[np.float64]:
    """Overlapping Allan variance of a rate signal at cluster times ``taus``.

    Parameters
    ----------
    samples : array_like, shape (n,) or (n, k)
        Rate samples (e.g. rad/s or m/s²) at a uniform ``rate_hz``; columns are analysed apart.
    rate_hz : float
        Sample rate (Hz).
    taus : array_like
        Cluster times (s); each is rounded to a whole number m of samples, 1 ≤ m ≤ n/2.

    Returns
    -------
    ndarray, shape (len(taus),) or (len(taus), k)
        σ²(τ) = Σ (θ[j+2m] - 2θ[j+m] + θ[j])² / (2 τ² (n - 2m)), θ the cumulative integral (units²).
    """
    y = np.asarray(samples, float)
    squeeze = y.ndim == 1
    y = y.reshape(y.shape[0], -1)
    dt = 1.0 / rate_hz
    theta = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(y, axis=0) * dt])
    n = y.shape[0]
    out = np.empty((len(np.atleast_1d(taus)), y.shape[1]))
    for i, tau in enumerate(np.atleast_1d(taus)):
        m = round(tau * rate_hz)
        if not 1 <= m <= n // 2:
            raise ValueError(f"cluster time {tau:g} s is outside 1 sample to half the record")
        d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
        out[i] = np.mean(d * d, axis=0) / (2.0 * (m * dt) ** 2)
    return out[:, 0] if squeeze else out


def gauss_markov_allan_variance(
    taus: ArrayLike, sigma: float, correlation_time: float
) -> NDArray[np.float64]:
    """Allan variance of a first-order Gauss-Markov process (σ stationary std, T correlation time).

    σ²_A(τ) = (2σ²T/τ) [1 - (T / 2τ)(3 - 4 e^{-τ/T} + e^{-2τ/T})].
    """
    tau = np.asarray(taus, float)
    r = correlation_time / tau
    return 2.0 * sigma**2 * r * (1.0 - 0.5 * r * (3.0 - 4.0 * np.exp(-1.0 / r) + np.exp(-2.0 / r)))
