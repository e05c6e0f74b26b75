"""Yaw drift from the magnetometer's trend on a drive that never stops (issue 8, part 2)."""

from __future__ import annotations

import pytest

from fuzzynav.estimator import estimate
from fuzzynav.scoring import aligned_heading_rms
from fuzzynav.sim import SimulationSettings, simulate


def _cruise(grade: str):
    drive = simulate("cruise", SimulationSettings(grade=grade, seed=1))
    result = estimate(drive.log)
    fused = aligned_heading_rms(result.estimates, drive.truth)
    return result, fused, aligned_heading_rms(result.baseline, drive.truth)


def test_an_mt9_gyro_that_never_stops_takes_its_drift_from_the_magnetometer() -> None:
    """Nine minutes with no stop: 0.2-0.5 °/s of yaw bias is 100-300° of heading; the
    uncalibrated magnetometer (5 µT of hard iron) does not drift, and its trend shows it."""
    result, fused, gyros = _cruise("mt9")
    (note,) = [n for n in result.notes if "from the magnetometer's trend" in n and "±" in n]
    assert "over 5" in note and "with no stop" in note
    assert ((result.estimates["quality"] & 64) > 0).mean() > 0.95
    assert fused < 10.0 < 50.0 < gyros


@pytest.mark.parametrize(
    ("grade", "why"),
    [
        ("phone", "times as much as the gyros'"),  # 50 µT of hard iron pins its heading
        ("tactical", "of zero"),  # 0.003 °/s: below what the magnetometer can tell
    ],
)
def test_the_magnetometer_is_left_out_where_it_cannot_tell(grade: str, why: str) -> None:
    result, _, _ = _cruise(grade)
    (note,) = [n for n in result.notes if n.startswith("no yaw drift from the magnetometer")]
    assert why in note
    assert not ((result.estimates["quality"] & 64) > 0).any()
