"""Jerk and accumulated jerk, the fuzzy system's inputs (the paper's eq. 10-12).

The paper sums |jerk| over the last d + 1 samples: AJ_k = Σ_{i=k-d}^{k} |Jerk_i|. Two settings make
that independent of the log's rate:

* the window is given in seconds (``window_s``) rather than samples, and the sum is weighted by
  the sample period, AJ_k = Σ |Jerk_i| Δt_i (m/s²), which is the paper's sum times Δt, a constant
  for a fixed-rate log (so the paper's rules and shapes carry over, with breakpoints scaled by Δt);
* jerk is the change of the specific force over a fixed time scale ``jerk_timescale_s`` (the
  difference of consecutive means over that time), not over one sample, so a 100 Hz log does not
  see ten times the vibration jerk of a 10 Hz one.

``window_samples`` and ``jerk_timescale_s=None`` give the paper's sample-count form exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.runs import nominal_rate, samples


@dataclass(frozen=True)
class FeatureSettings:
    """How jerk and accumulated jerk are computed.

    Parameters
    ----------
    window_s : float
        Length of the accumulation window (s), the paper's d as time. Default 1 s (see
        docs/estimator.md for how it was chosen).
    window_samples : int or None
        The paper's d + 1 as a sample count; overrides ``window_s`` when given.
    jerk_timescale_s : float or None
        Time scale of the jerk difference (s); ``None`` differences consecutive samples (eq. 10-12
        literally). Default 0.1 s: the 10 Hz sample period, so 10, 20 and 100 Hz logs agree.
    """

    window_s: float = 1.0
    window_samples: int | None = None
    jerk_timescale_s: float | None = 0.1

    def window_length(self, rate_hz: float) -> int:
        """Number of samples in the window at ``rate_hz``."""
        if self.window_samples is not None:
            return int(self.window_samples)
        return samples(self.window_s, rate_hz)

    def jerk_lag(self, rate_hz: float) -> int:
        """Number of samples the jerk difference spans at ``rate_hz``."""
        if self.jerk_timescale_s is None:
            return 1
        return samples(self.jerk_timescale_s, rate_hz)


@dataclass(frozen=True)
class Features:
    """Jerk and accumulated jerk per sample.

    Attributes
    ----------
    jerk : ndarray, shape (n, 3)
        Jerk per body axis (m/s³); NaN for the first samples, before one time scale has passed.
    accumulated : ndarray, shape (n, 3)
        AJx, AJy, AJz (m/s²): Σ |jerk| Δt over the trailing window. While the window is still
        filling at the start of a log, the mean over the samples available is scaled to the full
        window, so the warm-up does not read as quiet; NaN before any jerk exists.
    window : int
        Window length (samples).
    lag : int
        Jerk time scale (samples).
    """

    jerk: NDArray[np.float64]
    accumulated: NDArray[np.float64]
    window: int
    lag: int


def _trailing_mean(values: NDArray[np.float64], length: int) -> NDArray[np.float64]:
    """Mean of the last ``length`` rows at each row (fewer at the start)."""
    cumulative = np.cumsum(values, axis=0)
    out = cumulative.copy()
    out[length:] -= cumulative[:-length]
    counts = np.minimum(np.arange(1, values.shape[0] + 1), length)
    return out / counts.reshape(-1, *([1] * (values.ndim - 1)))


def jerk(t: NDArray[np.float64], acc: NDArray[np.float64], lag: int) -> NDArray[np.float64]:
    """Jerk (m/s³): change of the ``lag``-sample mean of the specific force over ``lag`` samples.

    With ``lag == 1`` this is the paper's Δf/Δt between consecutive samples.
    """
    if lag == 1:
        out = np.full_like(acc, np.nan)
        out[1:] = np.diff(acc, axis=0) / np.diff(t)[:, None]
        return out
    mean_f = _trailing_mean(acc, lag)
    mean_t = _trailing_mean(t[:, None], lag)[:, 0]
    out = np.full_like(acc, np.nan)
    # the first full mean ends at lag-1; the one before it ends at lag-1-lag < 0
    start = 2 * lag - 1
    out[start:] = (mean_f[start:] - mean_f[start - lag : -lag]) / (
        mean_t[start:] - mean_t[start - lag : -lag]
    )[:, None]
    return out


def accumulated_jerk(
    t: NDArray[np.float64], jerk_values: NDArray[np.float64], window: int
) -> NDArray[np.float64]:
    """AJ (m/s²) = Σ |jerk_i| Δt_i over the trailing ``window`` samples (eq. 10-12 × Δt).

    Samples whose jerk is NaN (the first ones) do not count; until the window holds ``window``
    valid samples the sum is scaled up by ``window / valid``.
    """
    dt = np.empty_like(t)
    dt[1:] = np.diff(t)
    dt[0] = dt[1] if t.size > 1 else 0.0
    valid = np.isfinite(jerk_values[:, 0])
    weighted = np.where(valid[:, None], np.abs(np.nan_to_num(jerk_values)) * dt[:, None], 0.0)
    total = np.cumsum(weighted, axis=0)
    count = np.cumsum(valid.astype(np.int64))
    total[window:] -= total[:-window].copy()
    count[window:] -= count[:-window].copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(count > 0, window / np.maximum(count, 1), np.nan)
    return total * scale[:, None]


def compute_features(
    t: NDArray[np.float64], acc: NDArray[np.float64], settings: FeatureSettings
) -> Features:
    """Jerk and accumulated jerk of a log's specific force ``acc`` (n, 3) at times ``t`` (s)."""
    rate = nominal_rate(t)
    window, lag = settings.window_length(rate), settings.jerk_lag(rate)
    if t.size < 2 * lag + 1:
        raise FuzzynavError(
            f"the log has {t.size} samples, fewer than the {2 * lag + 1} one jerk needs at "
            f"{rate:.3g} Hz (jerk_timescale_s={settings.jerk_timescale_s}); record a longer log"
        )
    j = jerk(t, acc, lag)
    return Features(jerk=j, accumulated=accumulated_jerk(t, j, window), window=window, lag=lag)
