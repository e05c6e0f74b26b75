"""Jerk and accumulated jerk (eq. 10-12) against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.features import (
    FeatureSettings,
    accumulated_jerk,
    compute_features,
    jerk,
)


def test_sample_jerk_is_the_papers_difference_quotient() -> None:
    t = np.array([0.0, 0.1, 0.2, 0.3])
    acc = np.array([[0.0, 1.0, 2.0], [0.1, 1.0, 2.0], [0.3, 0.8, 2.0], [0.3, 0.8, 2.5]])
    j = jerk(t, acc, 1)
    assert np.isnan(j[0]).all()
    np.testing.assert_allclose(j[1:], [[1.0, 0.0, 0.0], [2.0, -2.0, 0.0], [0.0, 0.0, 5.0]])


def test_timescale_jerk_is_the_derivative_at_the_midpoint_for_a_quadratic() -> None:
    """f = c t²: the difference of consecutive L-sample means over their time difference is
    exactly 2c at the midpoint of the two mean times."""
    t = np.arange(50) * 0.05
    c = 0.7
    acc = np.repeat((c * t**2)[:, None], 3, axis=1)
    lag = 4
    j = jerk(t, acc, lag)
    mean_t = np.convolve(t, np.ones(lag) / lag, mode="valid")  # mean of t[k-lag+1..k] at k
    k = np.arange(2 * lag - 1, t.size)
    mid = 0.5 * (mean_t[k - lag + 1] + mean_t[k - 2 * lag + 1])
    np.testing.assert_allclose(j[k, 0], 2 * c * mid, rtol=1e-12)
    assert np.isnan(j[: 2 * lag - 1]).all()


def test_accumulated_jerk_sums_abs_jerk_times_dt_over_the_window() -> None:
    t = np.arange(6) * 0.5
    j = np.array(
        [
            [np.nan] * 3,
            [1.0, -2.0, 0.0],
            [3.0, 0.0, 0.0],
            [-1.0, 1.0, 0.0],
            [0.0, 0.0, 4.0],
            [2.0, 2.0, 2.0],
        ]
    )
    aj = accumulated_jerk(t, j, window=3)
    assert np.isnan(aj[0]).all()
    # warm-up: row 1 has one valid sample, scaled to the 3-sample window
    np.testing.assert_allclose(aj[1], [1.0 * 0.5 * 3, 2.0 * 0.5 * 3, 0.0])
    np.testing.assert_allclose(aj[2], [(1 + 3) * 0.5 * 1.5, 2 * 0.5 * 1.5, 0.0])
    # full windows: rows k-2..k
    np.testing.assert_allclose(aj[3], [(1 + 3 + 1) * 0.5, (2 + 0 + 1) * 0.5, 0.0])
    np.testing.assert_allclose(aj[5], [(1 + 0 + 2) * 0.5, (1 + 0 + 2) * 0.5, (0 + 4 + 2) * 0.5])


def test_the_papers_sample_count_form() -> None:
    settings = FeatureSettings(window_samples=7, jerk_timescale_s=None)
    assert settings.window_length(20.0) == 7 and settings.window_length(100.0) == 7
    assert settings.jerk_lag(20.0) == 1
    assert FeatureSettings().window_length(20.0) == 20
    assert FeatureSettings().window_length(100.0) == 100


@pytest.mark.parametrize("rate", [10.0, 20.0, 100.0])
def test_rates_behave_alike_for_the_same_physical_signal(rate: float) -> None:
    """A 0.5 Hz, 1 m/s² oscillation: ∫|df/dt| dt over 1 s is 4 A f · 1 s = 2 m/s² on average."""
    t = np.arange(0.0, 60.0, 1.0 / rate)
    acc = np.stack([np.sin(2 * np.pi * 0.5 * t), np.zeros_like(t), np.zeros_like(t)], axis=1)
    aj = compute_features(t, acc, FeatureSettings()).accumulated[:, 0]
    assert np.nanmean(aj[int(2 * rate) :]) == pytest.approx(2.0, rel=0.05)


def test_too_short_a_log_is_refused() -> None:
    with pytest.raises(FuzzynavError, match="fewer than"):
        compute_features(np.arange(3) * 0.05, np.zeros((3, 3)), FeatureSettings())
