"""Vehicle vibration against the real drive's statistics (DESIGN.md, shared/data/cloudpose)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fuzzynav.sim import SimulationSettings, simulate
from fuzzynav.sim.vibration import VibrationModel, unit_oscillator_rate, vibration

# DESIGN.md's real-drive figures: 1-s standard deviation per axis at 10 Hz, (low, high).
ACC_STOPPED, ACC_MOVING = (0.03, 0.06), (0.32, 0.38)  # m/s²
GYR_STOPPED, GYR_MOVING = (0.002, 0.005), (0.011, 0.038)  # rad/s
FACTOR = 1.5


def one_second_stats(acc, gyr, speed, engine_on=None):
    """Per-axis medians of the 1-s (10-sample) std, stopped (engine on) and moving (> 1 m/s)."""
    n = len(speed) // 10
    windows = lambda x: x[: n * 10].reshape(n, 10, -1)  # noqa: E731
    acc_std, gyr_std = windows(acc).std(axis=1), windows(gyr).std(axis=1)
    v = windows(speed[:, None])[..., 0]
    stopped = v.max(axis=1) < 0.1
    if engine_on is not None:
        stopped &= windows(engine_on[:, None])[..., 0].all(axis=1)
    moving = v.min(axis=1) > 1.0
    return {
        "acc_stopped": np.median(acc_std[stopped], axis=0),
        "acc_moving": np.median(acc_std[moving], axis=0),
        "gyr_stopped": np.median(gyr_std[stopped], axis=0),
        "gyr_moving": np.median(gyr_std[moving], axis=0),
    }


@pytest.fixture(scope="module")
def simulated_stats():
    """The phone grade at 10 Hz on the urban drive (median moving speed 12 m/s, as the real one)."""
    drive = simulate("urban", SimulationSettings(rate_hz=10.0, grade="phone", seed=21))
    kin = drive.kinematics
    return one_second_stats(drive.log.acc, drive.log.gyr, kin.speed, kin.engine_on)


@pytest.mark.parametrize(
    ("key", "band"),
    [
        ("acc_stopped", ACC_STOPPED),
        ("acc_moving", ACC_MOVING),
        ("gyr_stopped", GYR_STOPPED),
        ("gyr_moving", GYR_MOVING),
    ],
)
def test_vibration_matches_design_figures_within_factor(simulated_stats, key, band) -> None:
    """Acceptance: each axis's median 1-s std lies within a factor 1.5 of DESIGN.md's band."""
    low, high = band
    values = simulated_stats[key]
    assert np.all(values >= low / FACTOR), (key, values)
    assert np.all(values <= high * FACTOR), (key, values)


def test_vibration_grows_with_speed_and_roughness() -> None:
    model = VibrationModel()
    scale = model.drive_scale(np.array([0.0, 3.0, 12.0, 25.0, 12.0]), np.array([1, 1, 1, 1, 2.0]))
    assert scale[0] == 0.0 and np.all(np.diff(scale[:4]) > 0)
    assert scale[2] == pytest.approx(1.0) and scale[4] == pytest.approx(2.0)


def test_engine_off_at_rest_is_still() -> None:
    shaking = vibration(
        VibrationModel(),
        np.random.default_rng(0),
        20.0,
        np.zeros(100),
        np.zeros(100, bool),
        np.ones(100),
    )
    assert np.all(shaking.acc == 0.0) and np.all(shaking.gyr == 0.0)
    assert np.all(shaking.shake == 0.0)


def test_shake_returns_to_zero_when_the_vehicle_stops() -> None:
    """The shake angle is the level times a bounded displacement: after driving and stopping
    with the engine off, the integrated rates leave no tilt (a running sum of speed-scaled rates
    would), and the sensed rates sum exactly to the shake angle."""
    rate = 50.0
    speed = np.concatenate([np.linspace(0, 20, 1000), np.full(2000, 20.0), np.linspace(20, 0, 500)])
    speed = np.concatenate([speed, np.zeros(500)])
    engine = np.concatenate([np.ones(4000, bool)[:-500], np.zeros(500, bool)])
    shaking = vibration(
        VibrationModel(), np.random.default_rng(3), rate, speed, engine, np.ones(speed.size)
    )
    integral = np.cumsum(shaking.gyr, axis=0) / rate
    np.testing.assert_allclose(integral - integral[0], shaking.shake - shaking.shake[0], atol=1e-12)
    assert np.all(shaking.shake[-500:] == 0.0)
    assert np.abs(shaking.shake).max() < 0.05  # rad: a few tenths of a degree of shaking


@pytest.mark.parametrize("rate", [10.0, 20.0, 100.0])
def test_integrated_vibration_is_bounded_at_every_rate(rate: float) -> None:
    """Vibration shakes the vehicle about its mean: the integral (angle, velocity) does not drift.

    The integral of the unit-variance ẋ is the displacement x, whose σ is σ_ẋ / ω₀ = 1/(2π·3 Hz)
    = 0.0531 (var x = 1/(4ζω₀³), var ẋ = 1/(4ζω₀)), the same at every rate, not growing in time.
    """
    x = unit_oscillator_rate(np.random.default_rng(1), int(2000 * rate), rate, 3.0, 0.5, axes=4)
    integral = np.cumsum(x, axis=0) / rate
    first, second = integral[: integral.shape[0] // 2], integral[integral.shape[0] // 2 :]
    spread = integral.std(axis=0)  # about each axis's own offset x(t_0)
    np.testing.assert_allclose(spread, 1.0 / (2 * np.pi * 3.0), rtol=0.1)
    np.testing.assert_allclose(second.std(axis=0), first.std(axis=0), rtol=0.15)


def test_sampled_variance_approaches_the_continuous_one_at_high_rate() -> None:
    fast = unit_oscillator_rate(np.random.default_rng(2), 400_000, 1000.0, 3.0, 0.5, axes=2)
    slow = unit_oscillator_rate(np.random.default_rng(2), 40_000, 10.0, 3.0, 0.5, axes=2)
    assert fast.std() == pytest.approx(1.0, rel=0.03)
    assert 0.5 < slow.std() < 0.8  # the sample-period average filters a 3 Hz resonance at 10 Hz


def _real_drive(folder: Path):
    phone = pd.read_csv(folder / "dataset1_phone.csv")
    car = pd.read_csv(folder / "dataset1_car.csv")
    t_phone = pd.to_datetime(phone["loggingTime(txt)"]).astype("int64").to_numpy() / 1e9
    t_car = pd.to_datetime(car["Time"]).astype("int64").to_numpy() / 1e9
    speed = np.interp(t_phone, t_car, car["Speed (MPH)"].to_numpy() * 0.44704)
    acc = phone[[f"accelerometerAcceleration{a}(G)" for a in "XYZ"]].to_numpy() * 9.80665
    gyr = phone[[f"gyroRotation{a}(rad/s)" for a in "XYZ"]].to_numpy()
    # landscape on the dashboard: phone Z (out of the screen) is the body's x, Y its y, X its z
    order = [2, 1, 0]
    return acc[:, order], gyr[:, order], speed


@pytest.mark.realdata
def test_vibration_matches_the_real_drive_per_axis(cloudpose_dir: Path, simulated_stats) -> None:
    """Each axis's simulated median 1-s std within a factor 1.5 of the real drive's."""
    real = one_second_stats(*_real_drive(cloudpose_dir))
    for key, values in simulated_stats.items():
        ratio = values / real[key]
        assert np.all((ratio > 1 / FACTOR) & (ratio < FACTOR)), (key, values, real[key])
