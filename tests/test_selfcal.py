"""The magnetometer calibrated from the drive itself, and used only where it tells the gyros
something (issue 8, part 2)."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator import EstimatorSettings, estimate
from fuzzynav.estimator.calibration import _fit_ellipse
from fuzzynav.estimator.selfcal import SelfCalibrationSettings
from fuzzynav.scoring import aligned_heading_rms
from fuzzynav.sim import SimulationSettings, simulate


def _run(
    grade: str,
    scenario: str = "calibration",
    settings: EstimatorSettings | None = None,
    seed: int = 1,
):
    drive = simulate(scenario, SimulationSettings(grade=grade, seed=seed))
    result = estimate(drive.log, settings)
    return drive, result, aligned_heading_rms(result.estimates, drive.truth)


def test_a_phone_whose_gyro_scale_errs_in_circles_takes_its_own_magnetometer_fit() -> None:
    """Five minutes of full circles: 0.5 % of scale factor is degrees of heading; the drive's
    own hard/soft-iron fit sees it and its stop headings bring the heading back."""
    _, result, fused = _run("phone")
    assert any("magnetometer calibrated from this drive" in n for n in result.notes)
    assert (result.stops["heading_source"] == "magnetometer").any()
    off = EstimatorSettings(self_calibration=SelfCalibrationSettings(enabled=False))
    _, _, gyros_only = _run("phone", settings=off)
    assert fused < 0.8 < gyros_only  # measured 0.54° against 1.59°


def test_a_tactical_gyro_keeps_its_heading_and_the_run_says_why() -> None:
    """Seed 8: the fit sees the gyros err by 0.2° over the drive, within three times its own
    0.1° scatter, so it has nothing to tell them (seeds 1 and 2: 0.5-0.6°, and it is used)."""
    drive, result, fused = _run("tactical", seed=8)
    assert any("the gyros alone are better" in n for n in result.notes)
    assert not (result.stops["heading_source"] == "magnetometer").any()
    assert fused <= aligned_heading_rms(result.baseline, drive.truth)


def test_a_drive_without_heading_diversity_is_not_self_calibrated() -> None:
    _, result, _ = _run("mt9", scenario="urban")
    notes = [n for n in result.notes if "not calibrated from this drive" in n]
    assert notes and ("heading diversity" in notes[0] or "stops" in notes[0])
    assert np.isnan(result.stops["magnetic_heading"]).all()


def test_a_degenerate_field_cloud_is_a_clear_refusal_not_a_crash() -> None:
    """A stuck sensor's samples all at one point: no conic through them, and no LinAlgError."""
    with pytest.raises(FuzzynavError, match="do not outline an ellipse"):
        _fit_ellipse(np.zeros((50, 2)))
