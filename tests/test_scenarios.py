"""Named scenarios: content as documented, physically plausible truth."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.sim import SCENARIOS, SimulationSettings, simulate
from fuzzynav.sim.trajectory import evaluate


def _inner_stops(drive) -> list[tuple[float, float]]:
    t_end = float(drive.kinematics.t[-1])
    return [(a, b) for a, b in drive.stops if a > 0.0 and b < t_end]


@pytest.fixture(scope="module", params=[n for n in SCENARIOS if n != "static"])
def drive(request: pytest.FixtureRequest):
    return simulate(request.param)


def test_speed_never_negative_and_moving_exactly_when_speed_positive(drive) -> None:
    speed = drive.truth["speed"].to_numpy()
    moving = drive.truth["moving"].to_numpy()
    assert speed.min() >= 0.0
    spinning = drive.kinematics.yaw_rate != 0.0  # in place: only the skid-steer robot
    assert np.array_equal(moving == 0, (speed == 0.0) & ~spinning)
    assert drive.vehicle.skid_steer or not np.any(spinning & (speed == 0.0))
    assert set(np.unique(moving)) <= {0, 1}


def test_truth_has_canonical_columns_and_wrapped_yaw(drive) -> None:
    assert list(drive.truth.columns) == [
        "t",
        "roll",
        "pitch",
        "yaw",
        "speed",
        "north",
        "east",
        "moving",
    ]
    yaw = drive.truth["yaw"].to_numpy()
    assert yaw.min() > -np.pi and yaw.max() <= np.pi
    assert np.all(np.diff(drive.truth["t"]) > 0)


def test_accelerations_and_jerk_are_physically_plausible(drive) -> None:
    kin = drive.kinematics
    assert np.abs(kin.speed_rate).max() < 3.5  # m/s²: a car's longitudinal acceleration
    jerk = np.diff(kin.speed_rate) / np.diff(kin.t)
    assert np.abs(jerk).max() < 5.0  # m/s³: 15/8 · accel / ramp, at most 4.1 in these scenarios
    lateral = kin.speed * kin.rate_b[:, 2]
    assert np.abs(lateral).max() < 8.0


def test_paper_is_five_to_seven_minutes_with_exactly_four_stops() -> None:
    drive = simulate("paper")
    assert 300.0 <= drive.kinematics.t[-1] <= 420.0
    stops = _inner_stops(drive)
    assert len(stops) == 4
    assert drive.stops[0][0] == 0.0  # alignment at the start
    assert drive.settings.rate_hz == 20.0 and drive.settings.grade == "mt9"
    assert drive.scenario.place.lat_deg == pytest.approx(51.08, abs=0.01)  # Calgary


def test_urban_is_stop_and_go_with_traffic_light_stops_and_right_angle_turns() -> None:
    drive = simulate("urban")
    assert drive.kinematics.t[-1] == pytest.approx(900.0, abs=30.0)
    lengths = [b - a for a, b in _inner_stops(drive)]
    assert len(lengths) >= 8
    assert min(lengths) >= 4.5 and max(lengths) <= 60.5
    turns = [s for s in drive.scenario.segments if s.kind == "turn"]
    assert turns and all(s.angle == 90 for s in turns)


def test_highway_has_no_stop_after_the_start_and_lane_changes() -> None:
    drive = simulate("highway")
    assert drive.kinematics.t[-1] == pytest.approx(600.0, abs=30.0)
    stops = drive.stops
    assert len(stops) == 1 and stops[0][0] == 0.0
    assert any(s.kind == "lane_change" for s in drive.scenario.segments)
    moving = drive.kinematics.t > stops[0][1] + 40.0
    assert drive.kinematics.speed[moving].min() > 25.0


def test_hilly_has_grades_up_to_ten_percent_stops_on_slopes_and_banked_curves() -> None:
    drive = simulate("hilly")
    kin = drive.kinematics
    road = evaluate(drive.plan, kin.t)  # no suspension: the road's own grade
    grade = np.tan(road.pitch) * 100.0
    assert grade.max() == pytest.approx(10.0, abs=1e-6) and grade.min() == pytest.approx(
        -10.0, abs=1e-6
    )
    stopped_on_slope = [
        np.abs(grade[(kin.t >= a) & (kin.t <= b)]).min() for a, b in _inner_stops(drive)
    ]
    assert sum(g > 5.0 for g in stopped_on_slope) >= 3
    turning = np.abs(kin.rate_b[:, 2]) > 0.05
    assert np.abs(np.degrees(kin.roll[turning])).max() > 3.0


def test_calibration_turns_full_circles_both_ways_with_stops() -> None:
    drive = simulate("calibration")
    yaw = drive.kinematics.yaw
    assert yaw.max() - yaw.min() >= 4 * np.pi - 1e-6  # two full circles one way
    rate = drive.kinematics.rate_b[:, 2]
    assert (rate > 0.1).any() and (rate < -0.1).any()
    assert len(_inner_stops(drive)) >= 3


def test_same_seeds_give_identical_files(tmp_path) -> None:
    settings = SimulationSettings(seed=3, sensor_seed=2)
    a = simulate("paper", settings).write(tmp_path / "a")
    b = simulate("paper", settings).write(tmp_path / "b")
    for fa, fb in zip(a, b, strict=True):
        assert fa.read_bytes() == fb.read_bytes(), fa.name
    c = simulate("paper", SimulationSettings(seed=4, sensor_seed=2)).write(tmp_path / "c")
    assert c[0].read_bytes() != a[0].read_bytes()
    # the truth does not depend on the seeds
    assert (tmp_path / "c" / "truth.csv").read_bytes() == (
        tmp_path / "a" / "truth.csv"
    ).read_bytes()


def test_rate_changes_sampling_not_physics() -> None:
    slow = simulate("paper", SimulationSettings(rate_hz=10.0))
    fast = simulate("paper", SimulationSettings(rate_hz=100.0))
    np.testing.assert_allclose(
        slow.truth[["north", "east"]].to_numpy()[-1],
        fast.truth[["north", "east"]].to_numpy()[-1],
        atol=1e-3,
    )
    common = fast.truth.iloc[::10].reset_index(drop=True).iloc[: len(slow.truth)]
    np.testing.assert_allclose(
        common[["t", "roll", "pitch", "speed"]],
        slow.truth[["t", "roll", "pitch", "speed"]],
        atol=1e-9,
    )
