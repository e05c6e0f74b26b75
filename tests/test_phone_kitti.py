"""The KITTI, Sensor Logger and phyphox readers (issue 9) on small hand-made logs, the formats
fuzzynav knows but does not read, and run followed by evaluate for every format."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from formatfixtures import EPOCH, write_kitti, write_phyphox, write_sensorlogger
from fuzzynav.cli import EXIT_INPUT_ERROR, main
from fuzzynav.errors import FuzzynavError, LogFormatError
from fuzzynav.readers import detect_format, read
from fuzzynav.sim import SimulationSettings, simulate


@pytest.fixture(scope="module")
def log():
    """The first 90 s of the paper drive (a stop, then moving), level sensor."""
    return simulate("paper", SimulationSettings(seed=1)).log.between(0.0, 90.0)


def test_a_kitti_oxts_folder_reads_exactly(tmp_path, log) -> None:
    folder = write_kitti(tmp_path / "2011_09_26_drive_0001_extract", log)
    assert detect_format(folder) == "kitti"
    kitti = read(folder)
    np.testing.assert_allclose(kitti.t, log.t - log.t[0], atol=1e-6)
    np.testing.assert_allclose(kitti.acc, log.acc, atol=1e-9)
    np.testing.assert_allclose(kitti.gyr, log.gyr, atol=1e-12)
    assert kitti.metadata.date.isoformat() == "2024-10-21"
    speed = np.interp(kitti.reference["t"], log.reference["t"], log.reference["speed"])
    np.testing.assert_allclose(kitti.reference["speed"], speed, atol=1e-5)  # µs stamps
    assert len(read(folder / "oxts").t) == len(log)


def test_a_kitti_folder_with_a_missing_sample_is_one_line(tmp_path, log) -> None:
    folder = write_kitti(tmp_path / "drive", log.between(0.0, 5.0))
    next((folder / "oxts" / "data").glob("*.txt")).unlink()
    with pytest.raises(LogFormatError, match=r"101 timestamps but 100 data files"):
        read(folder)


def test_a_sensor_logger_zip_is_joined_onto_the_accelerometer_clock(tmp_path, log) -> None:
    archive = write_sensorlogger(tmp_path / "drive.zip", log)
    assert detect_format(archive) == "sensorlogger"
    phone = read(archive)
    # the gyro is 0.01 s late: the first sample has none before it and is dropped
    assert phone.t[0] == 0.0 and len(phone) == len(log) - 1
    np.testing.assert_allclose(phone.acc, log.acc[1:], atol=1e-9)
    # the gyro joined by linear interpolation between its own samples, 0.01 s late
    gyro_t = log.t + 0.01
    sampled = np.column_stack([np.interp(gyro_t, log.t, log.gyr[:, k]) for k in range(3)])
    joined = np.column_stack([np.interp(log.t[1:], gyro_t, sampled[:, k]) for k in range(3)])
    np.testing.assert_allclose(phone.gyr, joined, atol=2e-6)  # epoch ns as float64: 0.2 µs
    np.testing.assert_allclose(phone.mag, log.mag[1:], atol=1e-9)
    assert phone.reference["t"].iloc[0] == pytest.approx(-0.05, abs=1e-6)
    assert phone.metadata.date.isoformat() == "2024-10-21"
    assert "Sensor Logger export (android): TotalAcceleration" in phone.metadata.description


def test_an_ios_sensor_logger_export_has_its_sign_turned(tmp_path, log) -> None:
    archive = write_sensorlogger(tmp_path / "ios.zip", log)
    with zipfile.ZipFile(archive) as source:
        files = {n: source.read(n).decode() for n in source.namelist()}
    flipped = tmp_path / "ios-flipped.zip"
    from io import StringIO

    import pandas as pd

    total = pd.read_csv(StringIO(files["TotalAcceleration.csv"]))
    total[["x", "y", "z"]] *= -1.0  # iOS's inertial-force convention
    files["TotalAcceleration.csv"] = total.to_csv(index=False)
    files["Metadata.csv"] = "version,device name,platform,standardisation\n1.40,iPhone,ios,false\n"
    with zipfile.ZipFile(flipped, "w") as target:
        for name, text in files.items():
            target.writestr(name, text)
    np.testing.assert_allclose(read(flipped).acc, log.acc[1:], atol=1e-9)


def test_a_phone_not_lying_flat_gets_its_mounting_from_the_gnss_speed(tmp_path) -> None:
    """The phone upright in a holder (top up, screen backwards): no flat phone's gravity."""
    drive = simulate("paper", SimulationSettings(seed=1, mounting_deg=(0.0, -90.0, 0.0)))
    archive = write_sensorlogger(tmp_path / "upright.zip", drive.log)
    phone = read(archive)
    assert "mounting estimate" in phone.metadata.description
    assert np.median(phone.acc[:, 2]) == pytest.approx(-9.8, abs=0.3)


def test_a_phyphox_export_reads_on_the_unix_clock(tmp_path, log) -> None:
    folder = write_phyphox(tmp_path / "phyphox", log)
    assert detect_format(folder) == "phyphox"
    phone = read(folder)
    np.testing.assert_allclose(phone.acc, log.acc, atol=1e-9)
    np.testing.assert_allclose(phone.gyr, log.gyr, atol=1e-12)
    assert phone.metadata.date.isoformat() == "2024-10-21"
    assert "Unix clock" in phone.metadata.description


@pytest.mark.parametrize(
    ("start", "what"),
    [
        (b"ULog\x01\x12\x35\x01", "PX4 ULog"),
        (b"\x89HDF\r\n\x1a\n", "HDF5"),
        (b"\x1f\x8b\x08\x00", "gzip"),
        (b"\x00\x01\x02\x03binary", "a binary file"),
        (b"PK\x03\x04" + b"\x00" * 30, "zip archive"),
    ],
)
def test_known_formats_fuzzynav_does_not_read_are_named(tmp_path, capsys, start, what) -> None:
    path = tmp_path / "log.dat"
    path.write_bytes(start + b"\x00" * 64)
    with pytest.raises(FuzzynavError, match=what):
        read(path)
    assert main(["-q", "check", str(path)]) == EXIT_INPUT_ERROR
    assert what in capsys.readouterr().err


def _run_then_evaluate(tmp_path, log_path, *extra) -> dict:
    out = tmp_path / "out"
    assert main(["-q", "run", str(log_path), "--out", str(out), *extra]) == 0
    scored = tmp_path / "scored"
    status = main(
        [
            "-q",
            "evaluate",
            str(out / "estimates.csv"),
            str(log_path),
            "--out",
            str(scored),
            "--baseline",
            str(out / "baseline.csv"),
            *extra,
        ]
    )
    assert status == 0
    return json.loads((scored / "metrics.json").read_text())


@pytest.mark.parametrize("fmt", ["kitti", "sensorlogger", "phyphox", "rosbag", "canonical"])
def test_run_then_evaluate_reads_back_every_format(tmp_path, log, fmt) -> None:
    if fmt == "kitti":
        path = write_kitti(tmp_path / "kitti", log.between(0.0, 40.0))  # a file per sample
    elif fmt == "sensorlogger":
        path = write_sensorlogger(tmp_path / "drive.zip", log)
    elif fmt == "phyphox":
        path = write_phyphox(tmp_path / "phyphox", log)
    elif fmt == "rosbag":
        pytest.importorskip("rosbags")
        from rosfixtures import write_bag

        path = write_bag(tmp_path / "drive.bag")
    else:
        from fuzzynav.tables import write_log

        shifted = log.imu.assign(t=log.imu["t"] + EPOCH)
        reference = log.reference.assign(t=log.reference["t"] + EPOCH)
        path = tmp_path / "canonical"
        write_log(type(log).from_frames(shifted, reference=reference, metadata=log.metadata), path)
    metrics = _run_then_evaluate(tmp_path, path)
    assert metrics["fused"]["epochs"] >= 2
    assert np.isfinite(metrics["fused"]["speed_rms"])


def test_an_export_whose_sensor_file_is_only_a_header_is_one_line(tmp_path) -> None:
    folder = tmp_path / "recording"
    folder.mkdir()
    (folder / "TotalAcceleration.csv").write_text("time,x,y,z\n")
    (folder / "Gyroscope.csv").write_text("time,x,y,z\n1,0,0,0\n")
    (folder / "Metadata.csv").write_text("platform\nandroid\n")
    with pytest.raises(LogFormatError, match=r"TotalAcceleration.csv: no data rows, only a header"):
        read(folder)
