"""The closures on the stops (estimator/smoothing.py) against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.estimator import estimate
from fuzzynav.estimator.smoothing import close_pitch_and_speed_on_stops, pitch_correction

G = 9.80665


def _bump():
    """60 s between stops at a true pitch of 0.02 rad and speed 0, the pitch carrying a bump of
    error (random-walk-like, up and back, 1.5° at its peak); eq. 7 without the clamp."""
    t = np.arange(0.0, 80.0, 0.1)
    moving = (t > 10.0) & (t < 70.0)
    first, last = np.flatnonzero(moving)[[0, -1]]
    true_pitch = np.full(t.size, 0.02)
    error = np.where(moving, np.radians(1.5) * np.sin(np.pi * (t - 10.0) / 60.0) ** 2, 0.0)
    force_x = G * np.sin(true_pitch)  # true speed stays 0 ... and eq. 7 should say so

    def unclamped(p):
        accel = force_x - G * np.sin(p)
        v = np.concatenate([[0.0], np.cumsum(0.5 * (accel[1:] + accel[:-1]) * 0.1)])
        return np.where(moving, v - v[first - 1], 0.0)

    return t, moving, first, last, true_pitch, true_pitch + error, unclamped


def test_a_linear_pitch_drift_is_recovered_exactly() -> None:
    """δθ = r·t gives δθ(T) = rT and V̂(T) = −g r T²/2: the correction is r·t itself."""
    tau = np.linspace(0.0, 40.0, 401)
    r = 0.002  # rad/s
    correction = pitch_correction(tau, r * 40.0, -G * r * 40.0**2 / 2.0, G)
    np.testing.assert_allclose(correction, r * tau, atol=1e-12)


def test_the_correction_meets_the_pitch_and_the_speed_at_the_stop() -> None:
    tau = np.linspace(0.0, 60.0, 60_001)
    correction = pitch_correction(tau, np.radians(-1.0), 4.0, G)
    assert correction[0] == 0.0
    assert correction[-1] == pytest.approx(np.radians(-1.0), abs=1e-12)
    speed_error = -G * np.trapezoid(correction, tau)
    assert speed_error == pytest.approx(4.0, rel=1e-6)


def test_a_segment_between_stops_is_closed_on_both() -> None:
    """A bump of pitch error (random-walk-like, up and back) makes eq. 7's speed end at −7 m/s;
    the closed pitch brings the unclamped speed to 0 and the pitch to the stop's at the end."""
    t, moving, first, last, true_pitch, pitch, unclamped = _bump()
    gravity = np.full(t.size, G)

    assert unclamped(pitch)[last] < -7.0
    close_pitch_and_speed_on_stops(t, pitch, [(first, last)], {last + 1: 0.02}, unclamped, gravity)
    assert abs(unclamped(pitch)[last]) < 1e-3
    assert pitch[last] == pytest.approx(0.02, abs=1e-6)
    # δθ(T) = 0 makes the correction a parabola t(T − t) of the bump's area A·T/2, so its peak
    # is 3A/4: a quarter of the bump's peak A is left at mid-segment
    left = np.abs(pitch - true_pitch)[moving].max()
    assert left == pytest.approx(0.25 * np.radians(1.5), rel=0.02)


def test_a_rest_inside_the_segment_closes_its_first_part_too() -> None:
    """The same bump, and a turn in place at mid-segment (speed 0, pitch known): the closure
    meets that rest's pitch and zero speed as well as the stop's, and removes what it corrected
    there from the rest of the segment."""
    t, moving, first, last, true_pitch, pitch, unclamped = _bump()
    gravity = np.full(t.size, G)

    spin = int(np.searchsorted(t, 40.0))
    close_pitch_and_speed_on_stops(
        t, pitch, [(first, last)], {last + 1: 0.02}, unclamped, gravity, anchors={spin: 0.02}
    )
    speed = unclamped(pitch)
    assert abs(speed[spin - 1]) < 1e-3 and abs(speed[last]) < 1e-3
    assert pitch[spin - 1] == pytest.approx(0.02, abs=1e-5)
    assert pitch[last] == pytest.approx(0.02, abs=1e-5)
    # each half's bump is closed on its own ends: less is left than with the stops alone
    assert np.abs(pitch - true_pitch)[moving].max() < 0.2 * np.radians(1.5)


def test_the_speeds_quadratic_trend_is_the_pitch_drift() -> None:
    """A pitch error growing as β·τ makes eq. 7's speed err by −g β τ²/2: on 10 minutes of a
    speed that wanders by ±3 m/s (1-s steps of a random walk, smoothed) after an on-ramp from 0
    to 30 m/s, β = 0.05 °/s comes back within 0.003 °/s; with no drift, nothing is applied."""
    from fuzzynav.estimator.smoothing import speed_trend_pitch

    rng = np.random.default_rng(8)
    t = np.arange(0.0, 600.0, 0.1)
    wander = np.convolve(np.cumsum(rng.normal(0.0, 0.1, t.size)), np.ones(50) / 50, "same")
    true = np.minimum(t / 45.0 * 30.0, 30.0) + 3.0 * np.tanh(wander / 3.0)
    beta = np.radians(0.05)
    drift, sigma = speed_trend_pitch(t, true - 9.8 * beta * t**2 / 2.0, 9.8, 3.0)
    assert abs(np.degrees(drift - beta)) < 0.003 and drift > 3.0 * sigma
    assert speed_trend_pitch(t, true, 9.8, 3.0)[0] == 0.0


def test_a_last_segment_no_stop_ends_is_levelled_on_its_speeds_trend() -> None:
    """`highway` (a stop, then 10 minutes at 28-33 m/s that no stop ends), compact at 20 Hz,
    seed 1: the start stop's rates leave 10 minutes of the mt9's in-run bias change, and eq. 7
    runs to -595 m/s. With the pitch drift from the speed's trend its pitch error stays below 5°
    (16° before); the heading is untouched."""
    from fuzzynav.scoring import robustness
    from fuzzynav.sim import SimulationSettings, simulate

    settings = SimulationSettings(rate_hz=20.0, grade="mt9", vehicle="compact", seed=1)
    drive = simulate("highway", settings)
    result = estimate(drive.log)
    (note,) = [n for n in result.notes if "from the speed's trend" in n]
    assert "which no stop ends (quality bit 1024)" in note
    assert ((result.estimates["quality"] & 1024) > 0).mean() > 0.9
    assert robustness(result.estimates, result.baseline, drive.truth).pitch_max_deg < 5.0


def test_a_speed_that_stays_physical_is_not_levelled() -> None:
    """Where eq. 7 stays within ± integrity.max_speed nothing shows a pitch drift, and the true
    speed's own curve could outweigh one: the tactical `highway` (its speed stays below 30 m/s)
    and a `calibration` drive cut 65 s into its longest motion (levelled, its speed RMS went from
    0.08 to 1.6 m/s) are left alone."""
    from fuzzynav.runs import intervals
    from fuzzynav.sim import SimulationSettings, simulate

    highway = simulate(
        "highway", SimulationSettings(rate_hz=20.0, grade="tactical", vehicle="compact", seed=1)
    )
    drive = simulate("calibration", SimulationSettings(rate_hz=50.0, grade="tactical", seed=1))
    t = drive.truth["t"].to_numpy()
    a, _ = max(intervals(drive.truth["moving"].to_numpy() == 1), key=lambda r: t[r[1]] - t[r[0]])
    cut = drive.log.between(t[0], t[a] + 65.0)
    for log in (highway.log, cut):
        result = estimate(log)
        assert not ((result.estimates["quality"] & 1024) > 0).any()
        assert not any("from the speed's trend" in n for n in result.notes)


def test_a_closure_the_clamp_broke_is_told_from_one_that_landed() -> None:
    """A closed speed that ends 2 m/s above the arrival with 20 % of its samples at 0 broke the
    closure's linear model; one that ends there with 5 % at 0, or within 0.5 m/s of it, did
    not."""
    from fuzzynav.estimator.smoothing import clamp_breaks

    speed = np.concatenate([np.zeros(20), np.linspace(0.1, 2.0, 80)])
    assert clamp_breaks(speed, 0.0)
    assert not clamp_breaks(speed, 1.6)  # within 0.5 m/s of its end
    assert not clamp_breaks(np.concatenate([np.zeros(5), np.linspace(0.1, 2.0, 95)]), 0.0)
