"""A fast subset of benchmarks/robustness.py: issue 8's matrix on one seed per case.

Each case is a drive the estimator used to get wrong: a van whose idle reads as Medium, a minute
of circling, a helical ramp, a smooth sedan that never stops, a skid-steer robot, queueing
traffic.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from fuzzynav.scoring import Robustness

_spec = importlib.util.spec_from_file_location(
    "robustness_benchmark", Path(__file__).parents[1] / "benchmarks" / "robustness.py"
)
benchmark = sys.modules["robustness_benchmark"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(benchmark)


def _scores(
    scenario: str, vehicle: str, grade: str = "mt9", seed: int = 1, rate_hz: float | None = None
) -> Robustness:
    """The benchmark's own run of one case (its rates, unless given, settings and scoring)."""
    scores = benchmark.run_case(benchmark.Case(scenario, vehicle, grade, seed, rate_hz))
    assert isinstance(scores, Robustness), scores
    return scores


@pytest.mark.parametrize(
    ("scenario", "vehicle"),
    [("paper", "van"), ("urban", "sedan"), ("hilly", "van"), ("calibration", "compact")],
)
def test_every_stop_found_and_none_invented(scenario: str, vehicle: str) -> None:
    scores = _scores(scenario, vehicle)
    assert scores.false_stops == 0
    assert scores.missed_stops == 0 and scores.long_stops >= 4
    assert scores.aligned_heading_rms_deg <= scores.aligned_gyro_heading_rms_deg


@pytest.mark.parametrize(
    ("scenario", "vehicle"), [("roundabout", "van"), ("roundabout", "compact"), ("garage", "van")]
)
def test_sustained_turning_keeps_roll_and_pitch_within_two_degrees(
    scenario: str, vehicle: str
) -> None:
    scores = _scores(scenario, vehicle)
    assert scores.pitch_max_deg < 2.0 and scores.roll_max_deg < 2.0
    assert scores.false_stops == 0 and scores.missed_stops == 0
    assert scores.aligned_heading_rms_deg <= scores.aligned_gyro_heading_rms_deg


def test_a_smooth_sedan_that_never_stops_gets_no_stop() -> None:
    scores = _scores("cruise", "sedan")
    assert scores.false_stops == 0 and scores.long_stops == 0
    assert scores.speed_rms < 70.0  # bounded by integrity.max_speed, not by an aid


def test_a_smooth_sedan_cruising_slowly_at_40_hz_is_not_stopped() -> None:
    """Seed 3: 10 s at 4 m/s, straight and quiet, with no other stop to compare it with; it shakes
    more than half as much as the log's certain motion (stop_checks.max_motion_shake)."""
    assert _scores("cruise", "sedan", "tactical", seed=3, rate_hz=40.0).false_stops == 0


def test_a_phone_whose_roll_gyro_is_biased_keeps_its_only_stop() -> None:
    """Seed 14: a turn-on bias of 1.57 °/s about x is bias, not rotation
    (stop_checks.max_tilt_gyro_bias); the stop found, its yaw rate compensates the heading."""
    scores = _scores("highway", "compact", "phone", seed=14)
    assert scores.missed_stops == 0 and scores.long_stops == 1
    assert scores.aligned_heading_rms_deg < scores.aligned_gyro_heading_rms_deg


def test_queueing_crawls_are_not_stops() -> None:
    """A 0.5 m/s crawl shakes 1.6 times or more as much as the log's stops
    (stop_checks.max_relative_shake)."""
    assert _scores("creep", "compact").false_stops == 0
    assert _scores("creep", "sedan", "tactical").false_stops == 0


def test_a_rough_van_finds_its_stops_at_idle() -> None:
    """Its idle reads Medium at the scale of its slow motion; the confirmed stops raise the
    scale (vibration.rest_headroom) and its last stop, 3 s at the log's end, is found."""
    scores = _scores("creep", "van", "tactical")
    assert scores.missed_stops == 0 and scores.false_stops == 0 and scores.long_stops >= 7


def test_a_robot_moving_off_after_a_spin_is_not_stopped() -> None:
    """Its steady 0.5 m/s² reads as a 2.9° tilt no gyro turned to (stop_checks.max_tilt_jump)."""
    assert _scores("robot", "robot").false_stops == 0


def test_a_robot_s_speed_is_closed_on_its_turns_in_place() -> None:
    """Seed 2, tactical: speed RMS 0.32 m/s closed on its stops alone, 0.13 m/s closed on its
    spins too (speed_aid.spin_rests)."""
    assert _scores("robot", "robot", "tactical", seed=2).speed_rms < 0.2


def test_the_robot_keeps_its_stops() -> None:
    scores = _scores("robot", "robot")
    assert scores.missed_stops == 0 and scores.long_stops >= 3


def test_a_turn_on_a_hill_takes_its_roll_from_the_pitch_reached_there() -> None:
    """`hilly`/sedan/tactical, seed 1: a segment leaves a 5.7° slope and turns 90° on a banked
    level curve. Eq. 1 through the turn took the segment's first pitch, and tan θ Δψ rolled the
    vehicle 2.97° off, against 0.63° for the gyros alone. Roll and pitch are now integrated
    together, and both are within the gyros' own error."""
    scores = _scores("hilly", "sedan", "tactical")
    assert scores.roll_max_deg < 1.0  # 2.97° before
    assert scores.roll_max_deg < scores.gyro_roll_max_deg
    assert scores.pitch_max_deg < scores.gyro_pitch_max_deg


def test_online_the_roll_of_an_unbounded_speed_is_not_read_in_gentle_curves() -> None:
    """`highway`/sedan/tactical online, seed 1: with no stop after the start, eq. 4 takes the
    roll without the centripetal part. At |ω̄_z| up to 0.5 °/s it read 30 m/s of ω_z V / g as up
    to 1.5° of roll, and the gyros carried it through each curve into the pitch (roll 1.76°,
    pitch 3.5° off at 1 Hz). Below 0.15 °/s: 0.73° and 2.21° (the gyros alone: 1.78° and
    0.78°; the pitch is still the start-up stop's noisy rate and curves read within 0.15 °/s)."""
    scores = benchmark.run_case(benchmark.Case("highway", "sedan", "tactical", 1, mode="online"))
    assert isinstance(scores, Robustness), scores
    assert scores.roll_max_deg < 1.2 and scores.roll_max_deg < scores.gyro_roll_max_deg
    assert scores.pitch_max_deg < 3.0
