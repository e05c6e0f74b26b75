"""``--mounting auto`` (issue 8, part 4): an answer whose stated uncertainty holds, or one clear
refusal. The full coverage matrix is ``benchmarks/mounting.py``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzynav.errors import FuzzynavError
from fuzzynav.mounting import auto_mounting, estimate_mounting
from fuzzynav.rotations import dcm_from_euler
from fuzzynav.sim import SimulationSettings, simulate


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(u @ v, -1.0, 1.0))))


@pytest.mark.parametrize("angles", [(3.0, -5.0, 12.0), (-8.0, 4.0, -150.0), (0.0, 0.0, 90.0)])
def test_the_true_mounting_lies_within_three_sigma(angles) -> None:
    drive = simulate("paper", SimulationSettings(mounting_deg=angles))
    m = auto_mounting(drive.log)
    truth = dcm_from_euler(*np.radians(angles))
    assert _angle(m.c_bs[2], truth[2]) <= 3 * m.down_uncertainty_deg
    assert _angle(m.c_bs[0], truth[0]) <= 3 * m.forward_uncertainty_deg
    # six level stops and dozens of accelerations: the floor for what no scatter shows dominates
    assert 0.5 <= m.down_uncertainty_deg < 1.5 and 0.5 <= m.forward_uncertainty_deg < 1.5
    assert "departures from rest" in m.sign and "lateral force" in m.sign


def test_a_drive_that_never_stops_is_refused() -> None:
    drive = simulate("cruise", SimulationSettings(rate_hz=100.0, vehicle="sedan"))
    with pytest.raises(FuzzynavError, match=r"0 confirmed stop.*give --mounting"):
        auto_mounting(drive.log)


def test_a_robot_with_one_push_off_and_brief_turns_is_refused() -> None:
    """It leaves one stop forwards and spins off the others; its turns are too brief for the
    lateral force to tell forward from backward at 3σ."""
    drive = simulate("robot", SimulationSettings(rate_hz=100.0, vehicle="robot"))
    with pytest.raises(FuzzynavError, match="nothing tells forward from backward"):
        auto_mounting(drive.log)


def test_cues_that_disagree_are_refused() -> None:
    """A y accelerometer with the wrong sign: the pushes off the stops say one way, the lateral
    force in the turns the other."""
    drive = simulate("paper", SimulationSettings())
    stopped = drive.truth["moving"].to_numpy() == 0
    imu = drive.log.imu.copy()
    imu["acc_y"] = -imu["acc_y"]
    flipped = dataclasses.replace(drive.log, imu=imu)
    with pytest.raises(FuzzynavError, match="disagree on which way is forward"):
        estimate_mounting(flipped, stopped)
    assert estimate_mounting(drive.log, stopped).angles_deg == pytest.approx((0, 0, 0), abs=1.0)
