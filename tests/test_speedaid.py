"""Speed fixes from turns, f_y = V ω_z, for the segment no stop ends (issue 8, part 2)."""

from __future__ import annotations

import math

import numpy as np

from fuzzynav.estimator import EstimatorSettings, estimate
from fuzzynav.estimator.speedaid import SpeedAidSettings, spin_rests, turn_speed_fixes
from fuzzynav.scoring import score
from fuzzynav.sim import SimulationSettings, simulate

G = 9.80665


def test_a_weaving_vehicle_tells_its_speed_within_its_stated_sigma() -> None:
    """12 m/s, weaving at ±6 °/s with a period of 8 s, 0.05 m/s² of lateral noise, the body
    rolling 0.4° per m/s² of lateral force (seen by the x gyro), the IMU 1 m ahead of the axle."""
    rate, speed = 50.0, 12.0
    t = np.arange(0.0, 60.0, 1.0 / rate)
    rng = np.random.default_rng(4)
    yaw_rate = math.radians(6.0) * np.sin(2 * math.pi * t / 8.0)
    lateral = speed * yaw_rate
    roll = -math.radians(0.4) * lateral
    acc = np.zeros((t.size, 3))
    acc[:, 1] = lateral + 1.0 * np.gradient(yaw_rate, t) - G * np.sin(roll)
    acc[:, 1] += 0.05 * rng.standard_normal(t.size)
    acc[:, 2] = -G
    gyr = np.zeros((t.size, 3))
    gyr[:, 0] = np.gradient(roll, t)
    gyr[:, 2] = yaw_rate
    fixes = turn_speed_fixes(t, acc, gyr, np.ones(t.size, bool), SpeedAidSettings(), rate)
    assert len(fixes) >= 10
    assert np.all(np.abs(fixes.speed - speed) <= 3 * fixes.sigma)
    assert abs(np.median(fixes.speed) - speed) < 0.2


def test_a_drive_that_never_stops_has_its_speed_corrected_by_its_turns() -> None:
    drive = simulate("cruise", SimulationSettings(rate_hz=100.0, vehicle="sedan", grade="tactical"))
    aided = estimate(drive.log)
    plain = estimate(drive.log, EstimatorSettings(speed_aid=SpeedAidSettings(enabled=False)))
    assert any("speed fixes from turns" in note for note in aided.notes)
    assert ((aided.estimates["quality"] & 512) > 0).mean() > 0.5
    with_fixes = score(aided.estimates, drive.truth).speed_rms
    without = score(plain.estimates, drive.truth).speed_rms
    assert with_fixes < 0.5 * without  # measured 3.2 against 19.5 m/s (seed 1)


def test_a_drive_closed_by_its_stops_is_left_to_the_closure() -> None:
    result = estimate(simulate("paper", SimulationSettings()).log)
    assert not ((result.estimates["quality"] & 512) > 0).any()


def test_a_turn_in_place_is_a_rest_with_its_tilt_and_a_turn_at_speed_is_not() -> None:
    """A robot still, spinning at 40 °/s for 6 s on a 1° slope, then still: rests in the spin
    with pitch 1°. A car turning at 40 °/s and 5 m/s (f_y = V ω_z): none; the setting off: none."""
    rate = 100.0
    t = np.arange(0.0, 20.0, 1.0 / rate)
    spin = (t > 7.0) & (t < 13.0)
    gyr = np.zeros((t.size, 3))
    gyr[:, 2] = np.where(spin, math.radians(40.0), 0.0)
    gyr[:, 2] = np.convolve(gyr[:, 2], np.ones(50) / 50, mode="same")  # 0.5-s spin-up and down
    pitch = math.radians(1.0)
    acc = np.tile([G * math.sin(pitch), 0.0, -G * math.cos(pitch)], (t.size, 1))
    acc += 0.02 * np.random.default_rng(3).standard_normal(acc.shape)
    moving = np.abs(gyr[:, 2]) > 0.0
    rests = spin_rests(t, acc, gyr, moving, SpeedAidSettings(), rate)
    assert rests and all(7.0 < t[k] < 13.0 for k in rests)
    assert all(abs(p - pitch) < math.radians(0.05) for p in rests.values())
    car = acc.copy()
    car[:, 1] += 5.0 * gyr[:, 2]
    assert spin_rests(t, car, gyr, moving, SpeedAidSettings(), rate) == {}
    off = SpeedAidSettings(spin_rests=False)
    assert spin_rests(t, acc, gyr, moving, off, rate) == {}
