"""Runs of a boolean series: the stops, turns and gaps of a drive as index intervals, and a
drive's stop/move segmentation made once (:class:`Segments`); the whole-second blocks of a time
series; durations as sample counts, with one rounding rule; a series' nominal rate, measured one
way; centred moving averages; and a series' correlation time."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def samples(seconds: float, rate_hz: float, least: int = 1) -> int:
    """The number of samples ``seconds`` (s) spans at ``rate_hz`` (Hz), rounded to the nearest,
    and at least ``least`` (a window of one sample is no average, of zero no window)."""
    return max(least, round(seconds * rate_hz))


def correlation_time(residual: NDArray[np.float64]) -> float:
    """Samples until the autocorrelation of ``residual`` falls below 1/e (FFT, O(n log n)); 1
    for a constant series, the series' length if it never does."""
    r = residual - residual.mean()
    power = float(r @ r)
    if r.size < 2 or power <= 0.0:
        return 1.0
    spectrum = np.fft.rfft(r, 2 * r.size)
    correlation = np.fft.irfft(spectrum * np.conj(spectrum))[: r.size] / power
    below = np.flatnonzero(correlation < math.exp(-1.0))
    return float(below[0]) if below.size else float(r.size)


def nominal_rate(t: ArrayLike) -> float:
    """The nominal rate (Hz) of samples at times ``t`` (s): the inverse of the median step, to
    10 significant digits, so that a log and any long part of it (read in parts) agree."""
    return float(f"{1.0 / float(np.median(np.diff(np.asarray(t, float)))):.10g}")


def intervals(mask: ArrayLike) -> list[tuple[int, int]]:
    """Maximal runs of True in ``mask`` as ``(first, last)`` sample indices (inclusive)."""
    padded = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


@dataclass(frozen=True, eq=False)
class Segments:
    """A drive's stop/move segmentation, made once from its stopped mask and carried along.

    Attributes
    ----------
    stopped : ndarray of bool, shape (n,)
        The samples at rest.
    """

    stopped: NDArray[np.bool_]

    @property
    def moving(self) -> NDArray[np.bool_]:
        """The samples that move."""
        return ~self.stopped

    @functools.cached_property
    def stops(self) -> list[tuple[int, int]]:
        """Each stop's ``(first, last)`` sample (inclusive), in order."""
        return intervals(self.stopped)

    @functools.cached_property
    def moves(self) -> list[tuple[int, int]]:
        """Each moving segment's ``(first, last)`` sample (inclusive), in order."""
        return intervals(~self.stopped)


def second_means(t: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Means of ``values`` (n, k) over the whole seconds since ``t[0]`` that hold samples, in
    time order (m, k)."""
    block = ((np.asarray(t) - t[0]) // 1.0).astype(int)
    count = np.bincount(block)
    sums = np.zeros((count.size, values.shape[1]))
    np.add.at(sums, block, values)
    keep = count > 0
    return sums[keep] / count[keep, None]


def moving_average(values: NDArray[np.float64], length: int) -> NDArray[np.float64]:
    """Centred moving average over ``length`` samples (shorter at the ends), along axis 0.

    Sample i averages samples [i - length // 2, i - length // 2 + length) that exist. From
    running sums: the samples whose window lies inside the log by slices, the ends by their
    indices (a gather over the whole log took twice as long)."""
    if length <= 1:
        return np.asarray(values, float).copy()
    x = np.asarray(values, float)
    cumulative = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    n = x.shape[0]
    half = length // 2
    out = np.empty(x.shape)
    first, last = half, n - length + half  # the samples whose whole window is in the log
    if last >= first:
        out[first : last + 1] = (cumulative[length:] - cumulative[: n - length + 1]) / length
        ends = np.concatenate([np.arange(first), np.arange(last + 1, n)])
    else:
        ends = np.arange(n)
    lo = np.clip(ends - half, 0, n)
    hi = np.clip(ends - half + length, 0, n)
    count = (hi - lo).reshape(-1, *([1] * (x.ndim - 1)))
    out[ends] = (cumulative[hi] - cumulative[lo]) / count
    return out
