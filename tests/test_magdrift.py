"""Yaw drift from the magnetometer's trend on a drive that never stops (issue 8, part 2)."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.estimator import estimate
from fuzzynav.runs import correlation_time
from fuzzynav.scoring import aligned_heading_rms
from fuzzynav.sensorlog import SensorLog
from fuzzynav.sim import SimulationSettings, simulate


def _cruise(grade: str):
    drive = simulate("cruise", SimulationSettings(grade=grade, seed=1))
    result = estimate(drive.log)
    fused = aligned_heading_rms(result.estimates, drive.truth)
    return result, fused, aligned_heading_rms(result.baseline, drive.truth)


@pytest.mark.parametrize("grade", ["mt9", "phone"])
def test_a_gyro_that_never_stops_takes_its_drift_from_the_magnetometer(grade: str) -> None:
    """Nine minutes with no stop: 0.2-0.7 °/s of yaw bias is 100-380° of heading; the
    uncalibrated magnetometer does not drift, and its trend shows it. The phone's 50 µT of hard
    iron would pin its heading, but the drive's own arc shows where the circle's centre is."""
    result, fused, gyros = _cruise(grade)
    (note,) = [n for n in result.notes if "from the magnetometer's trend" in n and "±" in n]
    assert "over 5" in note and "with no stop" in note
    assert ((result.estimates["quality"] & 64) > 0).mean() > 0.95
    assert fused < 5.0 < 50.0 < gyros


@pytest.mark.parametrize("seed", [7, 13])
def test_passing_disturbances_do_not_hide_the_drives_own_circle(seed: int) -> None:
    """Seeds on which a few magnetic disturbances put the hard-iron circle's RMS residual over
    its limit (0.107-0.122 of the radius): the circle, refitted without them at 3σ, takes the
    phone's hard iron out and the trend gives the drift. Before, the magnetometer was refused
    as pinned (gain -0.18) and the fused heading was 98-117° off, up to 6° worse than the
    gyros'. Unseen seeds of the robustness matrix found it (a compact's 20-Hz phone)."""
    settings = SimulationSettings(grade="phone", vehicle="compact", rate_hz=20.0, seed=seed)
    drive = simulate("cruise", settings)
    result = estimate(drive.log)
    assert any("from the magnetometer's trend" in n and "±" in n for n in result.notes)
    fused = aligned_heading_rms(result.estimates, drive.truth)
    assert fused < 5.0 < 50.0 < aligned_heading_rms(result.baseline, drive.truth)


def test_the_magnetometer_is_left_out_where_it_cannot_tell() -> None:
    """A tactical gyro's 0.003 °/s is below what the magnetometer's trend can tell."""
    result, _, _ = _cruise("tactical")
    (note,) = [n for n in result.notes if n.startswith("no yaw drift from the magnetometer")]
    assert "of zero" in note
    assert not ((result.estimates["quality"] & 64) > 0).any()


def test_a_magnetometer_pinned_by_its_hard_iron_is_not_used() -> None:
    """The phone's drive with the field's horizontal part pinned: 400 µT of hard iron on x, far
    beyond the Earth's 20 µT, and too little arc to find its circle."""
    drive = simulate("cruise", SimulationSettings(grade="phone", seed=1))
    imu = drive.log.imu.copy()
    imu["mag_x"] = imu["mag_x"] + 400.0
    imu[["mag_x", "mag_y", "mag_z"]] += np.random.default_rng(3).normal(0.0, 8.0, (len(imu), 3))
    log = SensorLog.from_frames(imu, reference=drive.log.reference, metadata=drive.log.metadata)
    result = estimate(log)
    (note,) = [n for n in result.notes if n.startswith("no yaw drift from the magnetometer")]
    assert "times as much as the gyros'" in note


def test_the_correlation_time_is_that_of_the_residuals() -> None:
    """An AR(1) series with coefficient 0.9 decorrelates to 1/e in about 10 samples."""
    rng = np.random.default_rng(1)
    series = np.zeros(5000)
    noise = rng.standard_normal(5000)
    for k in range(1, series.size):
        series[k] = 0.9 * series[k - 1] + noise[k]
    assert 8 <= correlation_time(series) <= 12
    assert correlation_time(np.ones(10)) == 1.0
