"""The ROS bag reader (issue 9): tiny bags written with rosbags with exact expected values, the
errors a user meets, and the real Husky bag run with no option."""

from __future__ import annotations

import builtins
import json
import math

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="the ROS reader needs the [ros] extra (in [test])")

from fuzzynav.cli import main
from fuzzynav.errors import FuzzynavError, LogFormatError
from fuzzynav.mounting import mounting_from_speed
from fuzzynav.readers import Topics, detect_format, read
from fuzzynav.rotations import dcm_from_euler
from fuzzynav.sim import SimulationSettings, simulate
from rosfixtures import COUNT, RATE, write_bag


def test_a_ros1_bag_in_base_link_is_read_in_frd_with_si_units(tmp_path) -> None:
    log = read(write_bag(tmp_path / "drive.bag"))
    assert len(log) == COUNT
    np.testing.assert_allclose(log.t, np.arange(COUNT) / RATE, atol=1e-6)  # from the stamps
    # REP-103 FLU -> FRD: y and z change sign; the field goes from T to µT
    np.testing.assert_allclose(log.acc, np.tile([0.1, -0.2, -9.8], (COUNT, 1)), atol=1e-12)
    np.testing.assert_allclose(log.gyr, np.tile([0.01, 0.02, -0.03], (COUNT, 1)), atol=1e-12)
    np.testing.assert_allclose(log.mag, np.tile([20.0, 5.0, 40.0], (COUNT, 1)), atol=1e-9)
    assert log.metadata.date.isoformat() == "2023-11-14"
    assert log.metadata.place.lat_deg == pytest.approx(42.0)
    ref = log.reference
    assert len(ref) == COUNT // 10
    # 10σ chords of 0.1-m fixes going north at 2 m/s: course 0, speed 2 m/s
    np.testing.assert_allclose(ref["course"], 0.0, atol=1e-6)
    np.testing.assert_allclose(ref["speed"].iloc[1:-1], 2.0, rtol=1e-3)
    np.testing.assert_allclose(log.speed_reference["speed"], 2.0)
    assert log.odometry["north"].iloc[-1] == pytest.approx(2.0 * (COUNT - 5) / RATE)
    assert "header stamps" in log.metadata.description


def test_a_ros2_bag_is_read_from_its_directory_or_its_file(tmp_path) -> None:
    bag = write_bag(tmp_path / "drive2", version=2)
    assert detect_format(bag) == "rosbag"
    by_dir = read(bag)
    by_file = read(next(bag.glob("*.db3")))
    np.testing.assert_allclose(by_dir.acc, by_file.acc)
    np.testing.assert_allclose(by_dir.acc[0], [0.1, -0.2, -9.8], atol=1e-12)


def test_a_ros2_mcap_bag_is_read(tmp_path) -> None:
    bag = write_bag(tmp_path / "drive3", version=2, mcap=True)
    mcap = next(bag.glob("*.mcap"))
    assert detect_format(mcap) == "rosbag"
    np.testing.assert_allclose(read(mcap).acc[0], [0.1, -0.2, -9.8], atol=1e-12)


def test_zero_header_stamps_fall_back_to_the_bag_times(tmp_path) -> None:
    log = read(write_bag(tmp_path / "zero.bag", zero_stamps=True))
    np.testing.assert_allclose(np.diff(log.t), 1.0 / RATE, atol=1e-6)
    assert "bag times" in log.metadata.description


def test_an_imu_in_its_own_frame_is_rotated_by_tf_static(tmp_path) -> None:
    """imu_link turned +90° about x from base_link: its y is up, so gravity reads on +y."""
    half = math.sqrt(0.5)
    bag = write_bag(
        tmp_path / "tf",
        version=2,
        frame_id="imu_link",
        acc=(0.1, 9.8, 0.2),
        tf_static=(half, half, 0.0, 0.0),
    )
    log = read(bag)
    np.testing.assert_allclose(log.acc[0], [0.1, 0.2, -9.8], atol=1e-9)
    assert "tf_static" in log.metadata.description


def test_an_imu_frame_with_no_transform_and_steady_odometry_is_refused(tmp_path) -> None:
    bag = write_bag(tmp_path / "own.bag", frame_id="imu_link", acc=(0.1, 9.8, 0.2))
    with pytest.raises(FuzzynavError, match=r"too weakly.*give --mounting"):
        read(bag)
    # the user's mapping of the IMU's axes after REP-103 -> FRD (where gravity reads on -y)
    log = read(bag, mounting="x=x,y=-z,z=y")
    np.testing.assert_allclose(log.acc[0], [0.1, 0.2, -9.8], atol=1e-9)


def test_an_imu_frame_with_nothing_to_find_it_from_is_refused(tmp_path) -> None:
    bag = write_bag(
        tmp_path / "lost.bag", frame_id="imu_link", acc=(0.1, 9.8, 0.2), with_odom=False
    )
    with pytest.raises(LogFormatError, match=r"'imu_link' is not the vehicle's.*--mounting"):
        read(bag)


def test_topics_can_be_named_and_wrong_names_are_explained(tmp_path) -> None:
    bag = write_bag(tmp_path / "named.bag", imu_topic="/sensors/imu")
    assert len(read(bag, topics=Topics(imu="/sensors/imu"))) == COUNT
    with pytest.raises(LogFormatError, match=r"no topic '/imu'.*/sensors/imu"):
        read(bag, topics=Topics(imu="/imu"))
    with pytest.raises(LogFormatError, match=r"'/fix' is sensor_msgs/msg/NavSatFix, not"):
        read(bag, topics=Topics(imu="/fix"))


def test_a_bag_without_an_imu_or_damaged_is_one_line(tmp_path) -> None:
    from rosbags.rosbag1 import Writer

    empty = tmp_path / "empty.bag"
    with Writer(empty):
        pass
    with pytest.raises(LogFormatError, match="no sensor_msgs/msg/Imu topic"):
        read(empty)
    broken = tmp_path / "broken.bag"
    broken.write_bytes(b"#ROSBAG V2.0\n" + b"\x00garbage" * 20)
    with pytest.raises(LogFormatError, match="not a readable ROS bag"):
        read(broken)
    renamed = tmp_path / "drive.dat"
    renamed.write_bytes((tmp_path / "empty.bag").read_bytes())
    assert detect_format(renamed) == "rosbag"  # by its first bytes


def test_without_rosbags_the_error_says_what_to_install(tmp_path, monkeypatch) -> None:
    bag = write_bag(tmp_path / "drive.bag")
    real_import = builtins.__import__

    def no_rosbags(name, *args, **kwargs):
        if name.startswith("rosbags"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rosbags)
    with pytest.raises(FuzzynavError, match=r"pip install 'fuzzynav\[ros\]'"):
        read(bag)


@pytest.mark.parametrize("angles", [(0.0, 0.0, 90.0), (90.0, 0.0, -90.0), (5.0, -3.0, 170.0)])
def test_the_mounting_from_the_vehicle_speed_holds_its_uncertainty(angles) -> None:
    """A skid-steer robot (one push-off, spins: ``--mounting auto`` refuses it) whose own speed is
    known: forward from its accelerations and its turns, within 3σ of the truth."""
    drive = simulate(
        "robot", SimulationSettings(rate_hz=100.0, vehicle="robot", mounting_deg=angles)
    )
    truth = dcm_from_euler(*np.radians(angles))
    speed = drive.truth["speed"].to_numpy()
    m = mounting_from_speed(drive.log, drive.truth["t"].to_numpy(), speed)
    down = np.degrees(np.arccos(np.clip(m.c_bs[2] @ truth[2], -1, 1)))
    forward = np.degrees(np.arccos(np.clip(m.c_bs[0] @ truth[0], -1, 1)))
    assert down <= 3 * m.down_uncertainty_deg
    assert forward <= 3 * m.forward_uncertainty_deg
    assert m.forward_uncertainty_deg < 3.0


@pytest.mark.realdata
@pytest.mark.parametrize("mode", [[], ["--online"], ["--mode", "closed"]])
def test_the_husky_bag_runs_with_no_option(husky_bag, tmp_path, capsys, mode) -> None:
    """Online and closed, too: the bag's last 0.27 s, which the log's end cut short, is no stop."""
    out = tmp_path / "husky"
    assert main(["-q", "run", str(husky_bag), "--out", str(out), *mode]) == 0
    printed = capsys.readouterr().out
    assert "mounting estimate" in printed and "/husky_velocity_controller/odom" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    stops = metrics["stops"]
    assert stops["true_stops"] == 1 and stops["missed"] == 0 and stops["false_stops"] == 0
    assert metrics["speed_source"] == "speed reference"
    assert set(metrics["final_position_vs_odometry_m"]) == {"fused", "baseline"}
    assert (out / "track.png").is_file()
    assert "odometry" in printed


def test_a_bag_without_gnss_takes_its_odometry_as_a_local_reference(tmp_path) -> None:
    """A robot with no GNSS (like the kept-aside skid-steer run): the odometry's track in its own
    frame is the reference, and the run says headings are not from north."""
    log = read(write_bag(tmp_path / "robot.bag", with_fix=False))
    ref = log.reference
    assert {"north", "east", "speed", "course"} <= set(ref.columns) and "lat" not in ref
    np.testing.assert_allclose(ref["north"], 2.0 * ref["t"], atol=1e-6)  # x forwards at 2 m/s
    np.testing.assert_allclose(ref["course"], 0.0, atol=1e-12)
    assert "not from north" in log.metadata.description
    assert not log.has_magnetometer


def test_a_twist_gives_the_speed_when_there_is_no_odometry(tmp_path) -> None:
    log = read(write_bag(tmp_path / "twist.bag", with_odom=False, with_twist=True))
    np.testing.assert_allclose(log.speed_reference["speed"], 1.5)  # reversing counts as speed
    assert log.odometry is None and "speed /cmd_vel_stamped" in log.metadata.description
