"""Static solutions (eq. 4-6, 13) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.euler import euler_rates, magnetic_heading, tilt_from_specific_force
from fuzzynav.estimator.static import StaticSettings, error_rate, solve_stop
from fuzzynav.rotations import dcm_from_euler

G = 9.80665


def test_tilt_uses_the_cos_theta_the_paper_drops() -> None:
    roll, pitch = np.radians(4.0), np.radians(8.0)
    f = np.array(
        [G * np.sin(pitch), -G * np.sin(roll) * np.cos(pitch), -G * np.cos(roll) * np.cos(pitch)]
    )
    r, p = tilt_from_specific_force(f)
    assert r[0] == pytest.approx(roll, abs=1e-12) and p[0] == pytest.approx(pitch, abs=1e-12)
    paper_roll = -np.arcsin(f[1] / G)  # eq. 4 as printed
    assert abs(paper_roll - roll) > 1e-4


@pytest.mark.parametrize("yaw_deg", [0.0, 45.0, 135.0, -100.0])
def test_tilt_compensated_heading_recovers_the_heading(yaw_deg: float) -> None:
    field_n = np.array([16.0, 3.7, 52.7])
    roll, pitch, yaw = np.radians(3.0), np.radians(-6.0), np.radians(yaw_deg)
    m_b = dcm_from_euler(roll, pitch, yaw).T @ field_n
    psi = magnetic_heading(m_b[None, :], np.array([roll]), np.array([pitch]))[0]
    declination = np.arctan2(field_n[1], field_n[0])
    assert np.degrees(psi + declination) == pytest.approx(yaw_deg, abs=1e-9)


def test_eq_13_recovers_a_linear_drift_rate() -> None:
    t = np.arange(0.0, 20.0, 0.05)
    rates = np.tile([0.001, -0.002, 0.003], (t.size, 1))
    np.testing.assert_allclose(error_rate(t, rates), [0.001, -0.002, 0.003], rtol=1e-9)
    # mt9-like white rate noise (0.004 rad/s per sample at 20 Hz): the slope of its random walk
    # over 20 s has σ ≈ 0.004 √(0.05 · 1.2 / 20) = 2.2e-4 rad/s; 1e-3 is 4.5σ
    noisy = rates + np.random.default_rng(0).normal(0.0, 0.004, rates.shape)
    np.testing.assert_allclose(error_rate(t, noisy), [0.001, -0.002, 0.003], atol=1e-3)


def test_simplified_euler_rates() -> None:
    roll, pitch = np.array([0.1]), np.array([0.05])
    w = np.array([[0.01, 0.02, 0.3]])
    full = euler_rates(roll, pitch, w, full=True)[0]
    simple = euler_rates(roll, pitch, w, full=False, turning=np.array([False]))[0]
    assert simple[2] == pytest.approx(np.cos(0.1) / np.cos(0.05) * 0.3)  # yaw ignores ω_y
    assert simple[1] == pytest.approx(np.cos(0.1) * 0.02)  # no ω_z term while not turning
    turning = euler_rates(roll, pitch, w, full=False, turning=np.array([True]))[0]
    assert turning[1] == pytest.approx(full[1])
    assert full[2] == pytest.approx((np.sin(0.1) * 0.02 + np.cos(0.1) * 0.3) / np.cos(0.05))


def _stop(field_scale: float = 1.0, disturbance: float = 0.0):
    rng = np.random.default_rng(1)
    n = 200
    t = np.arange(n) / 20.0
    roll, pitch, yaw = np.radians(2.0), np.radians(5.0), np.radians(70.0)
    c_bn = dcm_from_euler(roll, pitch, yaw).T
    f = c_bn @ [0.0, 0.0, -G]
    field_n = np.array([15.8, 3.76, 52.7])
    mag = np.tile(c_bn @ field_n * field_scale, (n, 1)) + rng.normal(0, 0.3, (n, 3))
    mag[:, 0] += disturbance * np.sin(np.linspace(0, 3, n))
    acc = np.tile(f, (n, 1)) + rng.normal(0, 0.01, (n, 3))
    gyr = np.tile([0.001, 0.002, -0.003], (n, 1)) + rng.normal(0, 0.004, (n, 3))
    return t, acc, gyr, mag, (roll, pitch, yaw), float(np.linalg.norm(field_n))


def _solve(t, acc, gyr, mag, end, field, declination):
    return solve_stop(
        t,
        acc,
        gyr,
        mag,
        0,
        end,
        settings=StaticSettings(use_uncalibrated_magnetometer=True),
        calibration=None,
        expected_field=field,
        declination=declination,
        rate=20.0,
    )


def test_solve_stop_gives_tilt_heading_and_drift() -> None:
    t, acc, gyr, mag, (roll, pitch, yaw), field = _stop()
    declination = np.arctan2(3.76, 15.8)
    s = _solve(t, acc, gyr, mag, t.size - 1, field, declination)
    assert s.used and s.heading_note == "magnetometer (no calibration)"
    assert np.degrees(s.roll - roll) == pytest.approx(0.0, abs=0.02)
    assert np.degrees(s.pitch - pitch) == pytest.approx(0.0, abs=0.02)
    assert np.degrees(s.heading - yaw) == pytest.approx(0.0, abs=0.3)
    assert s.error_rate[2] == pytest.approx(np.cos(roll) / np.cos(pitch) * -0.003, abs=3e-4)


def test_uncalibrated_or_disturbed_magnetometer_is_not_used() -> None:
    t, acc, gyr, mag, _, field = _stop(field_scale=1.5)
    s = _solve(t, acc, gyr, mag, t.size - 1, field, 0.0)
    assert np.isnan(s.heading) and "uncalibrated or disturbed" in s.heading_note
    t, acc, gyr, mag, _, field = _stop(disturbance=8.0)
    s = _solve(t, acc, gyr, mag, t.size - 1, field, 0.0)
    assert np.isnan(s.heading) and "varies" in s.heading_note
    s = _solve(t, acc, gyr, None, t.size - 1, field, 0.0)
    assert np.isnan(s.heading) and s.heading_note == "no magnetometer"


def test_short_stop_is_not_used() -> None:
    t, acc, gyr, mag, _, field = _stop()
    s = _solve(t, acc, gyr, mag, 10, field, 0.0)
    assert not s.used


def test_eq_6_correction() -> None:
    cal = Calibration(heading_bias=0.02, heading_scale=-0.01)
    psi = np.array([0.5, 3.0, -1.0])
    hat = np.mod(psi, 2 * np.pi)
    expected = np.angle(np.exp(1j * (hat + 0.02 - 0.01 * hat)))
    np.testing.assert_allclose(cal.correct_heading(psi), expected)


def test_heading_closure_removes_a_linear_drift_and_wraps() -> None:
    from fuzzynav.estimator.smoothing import close_heading_on_stops

    t = np.arange(0.0, 30.0, 0.1)  # stopped 0-10 s, moving 10-20 s, stopped 20-30 s
    true = np.where(t < 10.0, 3.1, np.where(t < 20.0, 3.1 + 0.01 * (t - 10.0), 3.2))
    first, last = 100, 199
    yaw = true.copy()
    yaw[first : last + 1] += 0.02 * (t[first : last + 1] - t[first - 1])  # drift 0.02 rad/s
    arrival = math.remainder(true[last + 1], 2 * math.pi)  # the stop's heading, wrapped to ±π
    assert arrival < 0  # 3.2 rad wraps: the mismatch must be taken modulo 2π
    close_heading_on_stops(t, yaw, [(first, last)], {last + 1: arrival})
    # the mismatch is taken one sample (0.1 s at 0.01 rad/s) before the stop's heading
    np.testing.assert_allclose(yaw[first : last + 1], true[first : last + 1], atol=0.001 + 1e-12)
    before = yaw.copy()
    close_heading_on_stops(t, yaw, [(first, last)], {last + 1: math.nan})  # magnetometer unusable
    np.testing.assert_array_equal(yaw, before)


def test_an_uncalibrated_magnetometer_gives_no_heading_by_default() -> None:
    t, acc, gyr, mag, _, field = _stop()
    s = solve_stop(
        t,
        acc,
        gyr,
        mag,
        0,
        t.size - 1,
        settings=StaticSettings(),
        calibration=None,
        expected_field=field,
        declination=0.0,
        rate=20.0,
    )
    assert (
        np.isnan(s.heading)
        and s.heading_note == "magnetometer not calibrated: not used for heading"
    )
