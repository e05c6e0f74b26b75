"""The comma2k19 and NUANCE readers (issue 9) on small hand-made fixtures with exact values."""

from __future__ import annotations

import datetime as dt
import math
import re

import numpy as np
import pandas as pd
import pytest

from fuzzynav.errors import LogFormatError
from fuzzynav.readers import detect_format, read


def _save(path, array) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:  # comma2k19 arrays have no .npy suffix
        np.save(handle, np.asarray(array))


def _segment(root, *, mag_tilted: bool):
    log = root / "processed_log"
    t = 1000.0 + np.arange(100) / 100.0
    acc = np.tile([0.5, -0.1, -9.7], (100, 1))
    gyr = np.tile([0.001, 0.002, 0.03], (100, 1))
    for name, value in (("accelerometer", acc), ("gyro", gyr)):
        _save(log / "IMU" / name / "t", t)
        _save(log / "IMU" / name / "value", value)
    # the field 29° from down in the IMU's axes (San Jose's dip), or 125° off as on the example
    dip = math.radians(125.0 if mag_tilted else 29.0)
    field = 45.0 * np.array([math.sin(dip), 0.0, math.cos(dip)])
    _save(log / "IMU" / "magnetometer" / "t", t[::10])
    _save(log / "IMU" / "magnetometer" / "value", np.tile(field, (10, 1)))
    utc = 1533198887000.0  # 2018-08-02 08:34:47 UTC, in ms
    gnss = np.column_stack(
        [
            37.4 + np.arange(10) * 1e-5,
            np.full(10, -122.1),
            np.full(10, 15.0),
            utc + 100.0 * np.arange(10),
            np.full(10, 30.0),
            np.full(10, 90.0),
        ]
    )
    _save(log / "GNSS" / "live_gnss_ublox" / "t", t[::10])
    _save(log / "GNSS" / "live_gnss_ublox" / "value", gnss)
    _save(log / "CAN" / "speed" / "t", t[::4])
    _save(log / "CAN" / "speed" / "value", np.full((25, 1), 15.2))
    return root


def test_a_comma2k19_segment_is_read_as_it_is_documented(tmp_path) -> None:
    root = _segment(tmp_path / "segment", mag_tilted=False)
    assert detect_format(tmp_path) == "comma2k19"  # the folder holding segment/ will do
    log = read(tmp_path, fmt="comma2k19")
    np.testing.assert_allclose(log.t, np.arange(100) / 100.0, atol=1e-9)
    np.testing.assert_allclose(log.acc[0], [0.5, -0.1, -9.7])
    np.testing.assert_allclose(log.gyr[-1], [0.001, 0.002, 0.03])
    assert log.has_magnetometer
    np.testing.assert_allclose(np.linalg.norm(log.mag, axis=1), 45.0)
    np.testing.assert_allclose(log.reference["course"], math.pi / 2)
    np.testing.assert_allclose(log.reference["speed"], 15.0)
    assert log.reference["t"].iloc[1] == pytest.approx(0.1)
    np.testing.assert_allclose(log.speed_reference["speed"], 15.2)
    assert log.metadata.date == dt.date(2018, 8, 2)
    assert log.metadata.place.lat_deg == pytest.approx(37.4)
    assert read(root / "processed_log", fmt="comma2k19").t.size == 100


def test_a_comma2k19_magnetometer_in_other_axes_is_left_out(tmp_path) -> None:
    _segment(tmp_path / "segment", mag_tilted=True)
    log = read(tmp_path / "segment")
    assert not log.has_magnetometer
    text = log.metadata.description
    assert re.search(
        r"magnetometer left out: its field is 12\d° from gravity where the World "
        r"Magnetic Model gives 29°",
        text,
    )


def test_a_folder_that_is_not_a_segment_is_one_line(tmp_path) -> None:
    with pytest.raises(LogFormatError, match="not a comma2k19 segment"):
        read(tmp_path, fmt="comma2k19")
    root = _segment(tmp_path / "segment", mag_tilted=False)
    (root / "processed_log" / "CAN" / "speed" / "value").unlink()
    with pytest.raises(LogFormatError, match=r"CAN/speed/value: missing from the comma2k19"):
        read(root, fmt="comma2k19")


LAG = 3.0  # s the fixture's GPS stamps lag its IMU stamps


def _nuance_csv(path, *, turning: bool = True):
    """40 Hz IMU rows and 1 Hz GPS rows, interleaved, of a car at 5 m/s driving straight, circling
    at 0.2 rad/s from 10 to 40 s and straight again (or straight throughout); the GPS stamps lag
    by ``LAG``."""
    epoch = 1729521988.0
    t = np.arange(0.0, 60.0, 0.025)
    rate = np.where((t >= 10.0) & (t < 40.0), -0.2, 0.0) if turning else np.zeros_like(t)
    imu = pd.DataFrame(
        {
            "timestamp_sec_imu": np.floor(epoch + t),
            "timestamp_nanosec_imu": np.round((epoch + t - np.floor(epoch + t)) * 1e9),
            "linear_acceleration_x": 0.0,
            "linear_acceleration_y": 5.0 * rate,
            "linear_acceleration_z": -9.81,
            "angular_velocity_x": 0.0,
            "angular_velocity_y": 0.0,
            "angular_velocity_z": rate,  # z down: counter-clockwise is negative
            "magnetic_field_x": 2.0e-5,
            "magnetic_field_y": -1.0e-5,
            "magnetic_field_z": 4.0e-5,
        }
    )
    fine = np.arange(0.0, 60.0, 0.001)  # the path, integrated finely
    fine_rate = np.where((fine >= 10.0) & (fine < 40.0), -0.2, 0.0) if turning else 0 * fine
    course = np.cumsum(fine_rate) * 0.001
    north_fine = np.cumsum(5.0 * np.cos(course)) * 0.001
    east_fine = np.cumsum(5.0 * np.sin(course)) * 0.001
    fix_t = np.arange(0.0, 60.0, 1.0)
    north = np.interp(fix_t, fine, north_fine)
    east = np.interp(fix_t, fine, east_fine)
    stamp = epoch + fix_t - LAG
    gps = pd.DataFrame(
        {
            "timestamp_sec_gps": np.floor(stamp),
            "timestamp_nanosec_gps": np.round((stamp - np.floor(stamp)) * 1e9),
            "latitude": 42.336 + north / 111_120.0,
            "longitude": -71.088 + east / (111_120.0 * math.cos(math.radians(42.336))),
            "altitude": 10.0,
            "utm_easting": 327000.0 + east,
            "utm_northing": 4689000.0 + north,
            "zone": 19,
            "letter": "T",
        }
    )
    frame = pd.concat([imu, gps]).sort_values(
        by=["timestamp_sec_imu", "timestamp_sec_gps"], na_position="last"
    )
    frame.to_csv(path, index=False)
    return path


def test_the_nuance_export_is_read_and_its_gps_lag_found(tmp_path) -> None:
    path = _nuance_csv(tmp_path / "circles.csv")
    assert detect_format(path) == "nuance"
    log = read(path)
    assert len(log) == 2400 and log.t[1] == pytest.approx(0.025, abs=1e-6)
    np.testing.assert_allclose(log.mag[0], [20.0, -10.0, 40.0], atol=1e-9)  # T -> µT
    assert "+3.00 s" in log.metadata.description
    np.testing.assert_allclose(log.reference["t"].iloc[:3], [0.0, 1.0, 2.0], atol=0.03)
    # centred chords: the course at each inner fix is the vehicle's there (but where the
    # chord straddles the turn's start or end: half its 0.2 rad/s for half a second)
    inner = log.reference["course"].to_numpy()[1:-1]
    fix = log.reference["t"].to_numpy()[1:-1]
    truth = -0.2 * (np.clip(fix, 10.0, 40.0) - 10.0)
    error = np.angle(np.exp(1j * (inner - truth)))
    assert np.abs(error).max() < 0.2 * 0.5 + 0.01
    np.testing.assert_allclose(log.reference["speed"].iloc[1:-1], 5.0, rtol=0.01)


def test_a_nuance_drive_too_straight_for_the_lag_is_refused(tmp_path) -> None:
    path = _nuance_csv(tmp_path / "straight.csv", turning=False)
    with pytest.raises(LogFormatError, match="turns too little, or too steadily, to find the GPS"):
        read(path)


@pytest.mark.realdata
@pytest.mark.parametrize("fmt", ["comma2k19", "nuance"])
def test_the_shared_drives_round_trip_through_run_and_evaluate(tmp_path, fmt) -> None:
    import json

    realdrives = pytest.importorskip("realdrives")
    path = realdrives.COMMA if fmt == "comma2k19" else realdrives.NUANCE
    if not path.exists():
        pytest.skip(f"real data not present at {path} (it sits beside the checkout in CI)")
    from fuzzynav.cli import main

    out = tmp_path / "run"
    assert main(["-q", "run", str(path), "--format", fmt, "--out", str(out)]) == 0
    scored = tmp_path / "scored"
    args = ["-q", "evaluate", str(out / "estimates.csv"), str(path), "--format", fmt]
    assert main([*args, "--out", str(scored)]) == 0
    first = json.loads((out / "metrics.json").read_text())
    again = json.loads((scored / "metrics.json").read_text())
    assert again["fused"]["speed_rms"] == pytest.approx(first["fused"]["speed_rms"])
