"""Bad input: each case stops with a one-line message naming the file, line/column and the fix."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fuzzynav import LogFormatError, SensorLog, read_log
from fuzzynav.sim import simulate


@pytest.fixture(scope="module")
def good_imu() -> pd.DataFrame:
    return simulate("paper").log.imu.iloc[:2400].reset_index(drop=True)  # 2 minutes


def write(tmp_path: Path, frame: pd.DataFrame, name: str = "imu.csv") -> Path:
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def expect_error(path: Path, *fragments: str, **kwargs) -> str:
    with pytest.raises(LogFormatError) as info:
        read_log(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_good_log_reads(tmp_path, good_imu) -> None:
    log = read_log(write(tmp_path, good_imu))
    assert len(log) == 2400 and log.has_magnetometer
    assert log.metadata.rate_hz == pytest.approx(20.0)


def test_missing_column_suggests_the_near_miss(tmp_path, good_imu) -> None:
    frame = good_imu.rename(columns={"gyr_y": "gyro_y"})
    expect_error(write(tmp_path, frame), "'gyr_y' is missing", "rename column 'gyro_y' to 'gyr_y'")


def test_missing_column_without_near_miss(tmp_path, good_imu) -> None:
    expect_error(write(tmp_path, good_imu.drop(columns=["t"])), "'t' is missing", "add 't'")


def test_incomplete_magnetometer_triple(tmp_path, good_imu) -> None:
    expect_error(write(tmp_path, good_imu.drop(columns=["mag_z"])), "magnetometer column 'mag_z'")


def test_log_without_magnetometer_is_fine(tmp_path, good_imu) -> None:
    log = read_log(write(tmp_path, good_imu.drop(columns=["mag_x", "mag_y", "mag_z"])))
    assert not log.has_magnetometer and log.mag is None


@pytest.mark.parametrize(
    ("value", "kind"), [(np.nan, "empty or NaN"), (np.inf, "not a finite number")]
)
def test_nan_and_inf_name_the_line_and_column(tmp_path, good_imu, value, kind) -> None:
    frame = good_imu.copy()
    frame.loc[100, "acc_y"] = value
    expect_error(write(tmp_path, frame), "line 102", "'acc_y'", kind, "remove or fill")


def test_non_numeric_cell(tmp_path, good_imu) -> None:
    frame = good_imu.astype({"gyr_z": object})
    frame.loc[7, "gyr_z"] = "0.01x"
    frame.loc[9, "gyr_z"] = "--"
    path = write(tmp_path, frame)
    expect_error(path, "line 9", "'gyr_z'", "'0.01x'", "1 more rows like it")
    expect_error(path, "line 9", "'gyr_z'", "'0.01x'", gyr_unit="deg/s")


def test_duplicate_timestamp(tmp_path, good_imu) -> None:
    frame = good_imu.copy()
    frame.loc[50, "t"] = frame.loc[49, "t"]
    expect_error(write(tmp_path, frame), "line 52", "repeats", "drop duplicate timestamps")


def test_time_going_backwards(tmp_path, good_imu) -> None:
    frame = good_imu.copy()
    frame.loc[[60, 61], "t"] = frame.loc[[61, 60], "t"].to_numpy()
    expect_error(write(tmp_path, frame), "line 63", "goes back", "sort the rows")


def test_gaps_are_reported_with_where_they_are(tmp_path, good_imu) -> None:
    frame = good_imu.drop(index=range(300, 340)).drop(index=range(1000, 1010))
    message = expect_error(
        write(tmp_path, frame), "2 gap(s)", "after t=14.950 s", "after t=49.950 s"
    )
    assert "split the log" in message
    assert len(read_log(tmp_path / "imu.csv", max_gap_periods=None)) == len(frame)


def test_accelerometer_in_g(tmp_path, good_imu) -> None:
    frame = good_imu.copy()
    frame[["acc_x", "acc_y", "acc_z"]] /= 9.80665
    path = write(tmp_path, frame)
    expect_error(path, "looks like g", "acc_unit='g'")
    log = read_log(path, acc_unit="g")
    np.testing.assert_allclose(log.acc, good_imu[["acc_x", "acc_y", "acc_z"]].to_numpy())
    assert log.metadata.units["acc"] == "g"


def test_gravity_removed_accelerometer(tmp_path, good_imu) -> None:
    frame = good_imu.copy()
    frame["acc_z"] += 9.80665
    expect_error(write(tmp_path, frame), "gravity seems removed")


def test_gyro_in_degrees_per_second_at_rest(tmp_path, good_imu) -> None:
    frame = good_imu.copy()
    frame[["gyr_x", "gyr_y", "gyr_z"]] = np.degrees(frame[["gyr_x", "gyr_y", "gyr_z"]])
    path = write(tmp_path, frame)
    expect_error(path, "looks like deg/s", "gyr_unit='deg/s'")
    log = read_log(path, gyr_unit="deg/s")
    np.testing.assert_allclose(log.gyr, good_imu[["gyr_x", "gyr_y", "gyr_z"]].to_numpy())


def test_gyro_in_degrees_per_second_while_turning(tmp_path) -> None:
    """Without a rest period, the turn rates give a deg/s gyro away."""
    imu = simulate("calibration").log.imu
    moving = imu[(imu["t"] > 40) & (imu["t"] < 100)].copy()
    moving[["gyr_x", "gyr_y", "gyr_z"]] = np.degrees(moving[["gyr_x", "gyr_y", "gyr_z"]])
    expect_error(write(tmp_path, moving), "99th-percentile", "deg/s")


@pytest.mark.parametrize(("factor", "unit"), [(0.01, "gauss"), (1000.0, "nT")])
def test_magnetometer_units(tmp_path, good_imu, factor, unit) -> None:
    frame = good_imu.copy()
    frame[["mag_x", "mag_y", "mag_z"]] *= factor
    path = write(tmp_path, frame)
    expect_error(path, f"looks like {unit}", f"mag_unit='{unit}'")
    log = read_log(path, mag_unit=unit)
    np.testing.assert_allclose(log.mag, good_imu[["mag_x", "mag_y", "mag_z"]].to_numpy())


def test_unknown_unit_name(tmp_path, good_imu) -> None:
    expect_error(write(tmp_path, good_imu), "unknown acc_unit 'mg'", acc_unit="mg")


def test_empty_file(tmp_path) -> None:
    path = tmp_path / "imu.csv"
    path.write_text("")
    expect_error(path, "the file is empty")


def test_blank_lines_only(tmp_path) -> None:
    path = tmp_path / "imu.csv"
    path.write_text("\n\n\n")
    expect_error(path, "no CSV content")


def test_header_only(tmp_path) -> None:
    path = tmp_path / "imu.csv"
    path.write_text("t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n")
    expect_error(path, "no data rows", "header line")


def test_single_row(tmp_path, good_imu) -> None:
    expect_error(write(tmp_path, good_imu.iloc[:1]), "at least 2 samples")


def test_missing_file_and_directory_without_imu(tmp_path) -> None:
    expect_error(tmp_path / "nothing.csv", "no such file")
    expect_error(tmp_path, "no imu.csv")


def test_ragged_csv(tmp_path) -> None:
    path = tmp_path / "imu.csv"
    path.write_text(
        "t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,-9.8,0,0,0\n0.1,0,0,-9.8,0,0,0,5,6\n"
    )
    expect_error(path, "not a readable CSV")


def test_reference_errors(tmp_path, good_imu) -> None:
    write(tmp_path, good_imu)
    ref = simulate("paper").log.reference.iloc[:120].copy()
    ref["course"] = np.degrees(ref["course"]) + 200.0
    path = write(tmp_path, ref, "reference.csv")
    with pytest.raises(LogFormatError, match=r"reference.csv: line \d+, column 'course'.*radians"):
        read_log(tmp_path)
    ref = ref.drop(columns=["course", "lat", "lon", "north"])
    write(tmp_path, ref, "reference.csv")
    with pytest.raises(LogFormatError, match="reference position column 'lat' is missing"):
        read_log(tmp_path)
    assert path.exists()


def test_reference_with_gaps_is_accepted(tmp_path, good_imu) -> None:
    write(tmp_path, good_imu)
    ref = simulate("paper").log.reference.iloc[:120].drop(index=range(30, 50))
    write(tmp_path, ref, "reference.csv")
    assert len(read_log(tmp_path).reference) == 100


def test_in_memory_errors_name_rows() -> None:
    t = np.arange(100) / 10.0
    acc = np.tile([0.0, 0.0, -9.81], (100, 1))
    gyr = np.zeros((100, 3))
    acc[5, 0] = np.nan
    with pytest.raises(LogFormatError, match=r"SensorLog.imu: row 5, column 'acc_x'"):
        SensorLog.from_arrays(t, acc, gyr)
