"""Random processes sampled at a uniform rate, vectorised with a linear filter.

:func:`linear_filter` is ``scipy.signal.lfilter`` along the first axis, bit for bit, as a kernel:
importing ``scipy.signal`` takes a second (it pulls in ``scipy.stats``), more than simulating
the paper's drive.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def _direct_form_2t(b, a, x, z):
    """The filter ``b``/``a`` (a[0] = 1, len(a) = len(b) ≥ 2) of each column of ``x`` (n, k)
    from the state ``z`` (len(b) - 1, k), which ends as the final state: the direct form II
    transposed, each sum in lfilter's order."""
    n, k = x.shape
    order = b.shape[0] - 1
    y = np.empty((n, k))
    for i in range(n):
        for c in range(k):
            xn = x[i, c]
            yn = z[0, c] + b[0] * xn
            for m in range(order - 1):
                z[m, c] = z[m + 1, c] + xn * b[m + 1] - yn * a[m + 1]
            z[order - 1, c] = xn * b[order] - yn * a[order]
            y[i, c] = yn
    return y


def linear_filter(
    b: NDArray[np.float64],
    a: NDArray[np.float64],
    x: NDArray[np.float64],
    zi: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """``scipy.signal.lfilter(b, a, x, axis=0, zi=zi)``'s output, bit for bit, of ``x`` (n,) or
    (n, k): the recursive filter ``b(z)/a(z)`` (two or more coefficients in ``a``; lfilter
    convolves an FIR filter instead) from the initial state ``zi``
    (max(len(a), len(b)) - 1, k), zero without."""
    b, a = np.asarray(b, dtype=float), np.asarray(a, dtype=float)
    if a.size < 2:
        raise ValueError("linear_filter: a needs two or more coefficients (a recursive filter)")
    size = max(a.size, b.size)
    b = np.concatenate([b, np.zeros(size - b.size)]) / a[0]
    a = np.concatenate([a, np.zeros(size - a.size)]) / a[0]
    x = np.asarray(x, dtype=float)
    columns = np.ascontiguousarray(x.reshape(x.shape[0], -1))
    z = np.zeros((size - 1, columns.shape[1]))
    if zi is not None:
        z[:] = np.asarray(zi, dtype=float).reshape(size - 1, -1)
    return _direct_form_2t(b, a, columns, z).reshape(x.shape)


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
    return linear_filter(np.array([1.0]), np.array([1.0, -a]), drive, zi=(a * start)[None, :])
