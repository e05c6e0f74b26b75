"""Magnetometer and level calibration on a simulated calibration drive."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.calibration import Calibration, calibrate, expected_field_for
from fuzzynav.sim import SimulationSettings, simulate


@pytest.fixture(scope="module")
def drive():
    return simulate("calibration", SimulationSettings(seed=7, sensor_seed=3, disturbances=False))


@pytest.fixture(scope="module")
def calibration(drive):
    field, declination = expected_field_for(drive.log)
    stopped = drive.truth["moving"].to_numpy() == 0
    return calibrate(drive.log, expected_field=field, declination=declination, stopped=stopped)


def test_calibrated_field_has_the_earth_field_magnitude(drive, calibration) -> None:
    corrected = calibration.apply(drive.log.mag)
    magnitude = np.linalg.norm(corrected, axis=1)
    assert np.abs(magnitude.mean() / drive.earth.total - 1) < 0.005
    assert magnitude.std() < 0.6  # µT: the white noise, not the ellipse
    assert calibration.quality["heading_coverage_deg"] == 360.0


def test_calibrated_heading_matches_truth(drive, calibration) -> None:
    from fuzzynav.estimator.euler import magnetic_heading
    from fuzzynav.rotations import wrap_angle

    mag = calibration.apply(drive.log.mag)
    truth = drive.truth
    psi = magnetic_heading(mag, truth["roll"].to_numpy(), truth["pitch"].to_numpy())
    heading = calibration.correct_heading(psi + drive.earth.declination)
    error = np.degrees(wrap_angle(heading - truth["yaw"].to_numpy()))
    assert np.sqrt(np.mean(error**2)) < 1.5  # noise 0.3 µT on 16 µT horizontal: ~1° per sample


def test_level_tilt_is_the_installations(drive, calibration) -> None:
    inst = drive.installation
    # the accelerometer's x-z misalignment tilts the sensed gravity by about -K[0, 2]
    expected_pitch = -inst.accel_matrix[0, 2]
    bias = drive.accel_errors.turn_on_bias[0] / 9.80665
    assert calibration.level_pitch == pytest.approx(expected_pitch + bias, abs=0.002)


def test_save_and_load(tmp_path, calibration) -> None:
    path = calibration.save(tmp_path / "calibration.toml")
    again = Calibration.load(path)
    assert again == calibration
    with pytest.raises(FuzzynavError, match="no such calibration"):
        Calibration.load(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("[other]\nx = 1\n")
    with pytest.raises(FuzzynavError, match="not a fuzzynav calibration"):
        Calibration.load(tmp_path / "bad.toml")


def test_too_little_heading_diversity_is_refused() -> None:
    """The highway drive turns by about 40°: no hard/soft-iron fit, and the message says why."""
    drive = simulate("highway", SimulationSettings(seed=1, disturbances=False))
    with pytest.raises(FuzzynavError, match=r"too little heading diversity.*covers \d+° of 360°"):
        calibrate(drive.log)


def test_no_magnetometer(drive) -> None:
    from fuzzynav import SensorLog

    log = SensorLog.from_arrays(drive.log.t, drive.log.acc, drive.log.gyr)
    with pytest.raises(FuzzynavError, match="no magnetometer"):
        calibrate(log)
