"""User segment tables (TOML and CSV) and their errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzynav.errors import ScenarioError
from fuzzynav.sim import Scenario, Segment, SimulationSettings, load_scenario, simulate
from fuzzynav.sim.trajectory import compile_scenario

TOML = """
[scenario]
name = "loop"
date = 2027-03-01
initial_heading_deg = 90.0
place = { lat_deg = 48.1, lon_deg = 11.6, alt_m = 520.0 }

[[segment]]
kind = "stop"
duration = 10

[[segment]]
kind = "accelerate"
speed = 10
accel = 2

[[segment]]
kind = "turn"
direction = "left"
angle = 90
radius = 25

[[segment]]
kind = "grade"
grade = 5
distance = 50

[[segment]]
kind = "brake"

[[segment]]
kind = "stop"
duration = 5
engine = "off"
"""


def test_toml_table_drives_as_written(tmp_path) -> None:
    path = tmp_path / "loop.toml"
    path.write_text(TOML)
    scenario = load_scenario(path)
    assert scenario.name == "loop" and scenario.place.lat_deg == 48.1
    plan = compile_scenario(scenario)
    # accelerate 0 -> 10 m/s at peak 2 m/s², built up over the default 1 s: 10 / 2 + 1
    assert plan.duration[1] == pytest.approx(10 / 2 + 1)
    # a 90° turn with minimum radius 25 m at 10 m/s
    assert plan.duration[2] == pytest.approx(15 / 8 * math.pi / 2 * 25 / 10)
    drive = simulate(scenario)
    kin = drive.kinematics
    assert np.degrees(kin.yaw[-1]) == pytest.approx(0.0, abs=1e-9)  # 90 - 90
    assert np.tan(kin.pitch[-1]) == pytest.approx(0.05)
    turning = np.abs(kin.rate_b[:, 2]) > 0.01
    radius = kin.speed[turning] / np.abs(kin.rate_b[turning, 2])
    assert radius.min() == pytest.approx(25.0, rel=0.01)
    assert not kin.engine_on[-1]


def test_csv_table_and_round_trip_through_scenario_toml(tmp_path) -> None:
    path = tmp_path / "drive.csv"
    path.write_text(
        "kind,duration,speed,accel,direction,angle,radius,distance\n"
        "stop,5,,,,,,\naccelerate,,8,1.5,,,,\ncruise,,,,,,,40\n"
        "turn,,,,right,45,30,\nbrake,,0,,,,,\nstop,3,,,,,,\n"
    )
    scenario = load_scenario(path)
    assert [s.kind for s in scenario.segments] == [
        "stop",
        "accelerate",
        "cruise",
        "turn",
        "brake",
        "stop",
    ]
    drive = simulate(scenario)
    files = drive.write(tmp_path / "out")
    again = simulate(load_scenario(tmp_path / "out" / "scenario.toml"))
    assert again.truth.equals(drive.truth)
    assert files[0].read_bytes() == again.write(tmp_path / "again")[0].read_bytes()


@pytest.mark.parametrize(
    ("segments", "message"),
    [
        (
            (Segment("accelerate", speed=5), Segment("stop", duration=3)),
            "put a 'brake' segment before",
        ),
        ((Segment("turn", direction="left"),), "the vehicle is stopped"),
        (
            (Segment("accelerate", speed=30), Segment("turn", direction="left", radius=5)),
            "lateral acceleration",
        ),
        ((Segment("accelerate", speed=5), Segment("turn", direction="up")), "direction must be"),
        ((Segment("accelerate", speed=5), Segment("grade", grade=50, duration=5)), "grade 50 %"),
        ((Segment("accelerate", speed=5), Segment("accelerate", speed=3)), "not above the current"),
        ((Segment("accelerate", speed=5), Segment("cruise")), "needs 'duration'"),
        ((Segment("stop"),), "needs 'duration'"),
        ((Segment("stop", duration=2, engine="running"),), "engine must be"),
    ],
)
def test_undrivable_segments_are_named(segments, message) -> None:
    with pytest.raises(ScenarioError, match=message) as info:
        compile_scenario(Scenario(name="bad", segments=segments))
    assert "segment" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[[segment]]\nkind = 'stp'\nduration = 3\n", "did you mean 'stop'"),
        ("[[segment]]\nkind = 'stop'\nduraton = 3\n", "did you mean 'duration'"),
        ("[[segment]]\nkind = 'stop'\nduration = 'long'\n", "is not a number"),
        ("[[segment]]\nduration = 3\n", "missing 'kind'"),
        ("[scenario]\nname = 'x'\n", "no segments"),
        ("[scenario]\ndate = 'tomorrow'\n[[segment]]\nkind='stop'\nduration=1\n", "not YYYY-MM-DD"),
        ("[[segment]\n", "not valid TOML"),
        ("[scenery]\n", "unknown key 'scenery'"),
    ],
)
def test_bad_tables_give_one_line_errors(tmp_path, text, message) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_file_and_wrong_suffix(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.toml")
    other = tmp_path / "drive.json"
    other.write_text("{}")
    with pytest.raises(ScenarioError, match=r"\.toml or \.csv"):
        load_scenario(other)


def test_a_runs_scenario_toml_drives_the_same_vehicle_again(tmp_path) -> None:
    drive = simulate("paper", SimulationSettings(vehicle="van"))
    drive.write(tmp_path)
    again = load_scenario(tmp_path / "scenario.toml")
    assert again.vehicle == "van"
    assert simulate(again).vehicle.name == "van"


@pytest.mark.parametrize(
    ("segments", "initial_speed", "message"),
    [
        ((Segment("spin", direction="left"),), 5.0, "put a 'brake' segment before it"),
        ((Segment("spin", direction="left", angle=360, duration=2.0),), 0.0, "give it more time"),
        ((Segment("turn", direction="left", duration=3.0, ramp=2.0),), 5.0, "twice the ramp"),
        ((Segment("cruise", duration=5.0),), 80.0, "initial_speed 80"),
    ],
)
def test_undrivable_new_segments_are_refused_with_the_reason(
    segments, initial_speed: float, message: str
) -> None:
    scenario = Scenario(name="bad", segments=segments, initial_speed=initial_speed)
    with pytest.raises(ScenarioError, match=message):
        compile_scenario(scenario)


def test_a_car_cannot_spin_and_a_robot_cannot_drive_the_paper_drive() -> None:
    with pytest.raises(ScenarioError, match=r"segment 6 \(spin\).*--vehicle robot"):
        simulate("robot", SimulationSettings(vehicle="compact"))
    with pytest.raises(ScenarioError, match=r"tops out at 1\.5 m/s"):
        simulate("paper", SimulationSettings(vehicle="robot"))
