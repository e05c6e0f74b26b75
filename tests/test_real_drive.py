"""The real cloudpose drive (iPhone on a dashboard + CAN bus), read from ../shared/data.

Skipped when that folder is absent (a user's fresh clone); CI has it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzynav.estimator import estimate
from fuzzynav.evaluation import evaluate
from fuzzynav.readers import read
from fuzzynav.runs import intervals

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def drive(cloudpose_dir: Path):
    log = read(cloudpose_dir / "dataset1_phone.csv", can=cloudpose_dir / "dataset1_car.csv")
    return log, estimate(log)


def test_can_lag_is_estimated_and_removed(drive) -> None:
    log, _ = drive
    assert "lag +0.30 s removed" in log.metadata.description


def test_reader_maps_the_phone_to_body_axes(drive) -> None:
    log, _ = drive
    assert log.metadata.rate_hz == pytest.approx(10.0, rel=1e-3)
    assert log.duration == pytest.approx(341.8, abs=0.5)
    f = log.acc.mean(axis=0)
    assert f[2] == pytest.approx(-9.77, abs=0.05)  # z down: specific force up
    assert np.abs(f[:2]).max() < 0.5
    assert len(log.reference) > 300 and log.speed_reference is not None
    assert log.speed_reference["speed"].iloc[0] == pytest.approx(27.5, abs=0.5)  # starts at speed


def test_the_three_can_stops_are_detected(drive) -> None:
    """Each CAN stop (speed < 0.1 m/s for > 2 s) overlaps a detected stop for half its length,
    and no detected stop reaches outside the times where the CAN speed is below 0.5 m/s."""
    log, result = drive
    t = log.t
    can = np.interp(t, log.speed_reference["t"], log.speed_reference["speed"])
    detected = result.estimates["moving"].to_numpy() == 0
    stops = [(a, b) for a, b in intervals(can < 0.1) if t[b] - t[a] > 2.0]
    assert len(stops) == 3
    for a, b in stops:
        assert detected[a : b + 1].mean() >= 0.5
    # the log starts at 27 m/s: the warm-up of the first window does not read as a stop
    assert not detected[t < 30.0].any()
    # exactly one detected stop per CAN stop, none elsewhere
    assert len(intervals(detected)) == 3
    assert (can[detected] < 0.5).all(), t[detected & (can >= 0.5)]


def test_the_can_exports_ramps_across_standstills_are_held(drive) -> None:
    """The CAN logger's export ramps linearly from 0 across each stop (to 0.28-0.56 m/s over
    18-45 s, 7 m of creep at the third) while the phone's GNSS reads 0.00 m/s."""
    log, _ = drive
    assert "ramps across 3 standstills (18-45 s) held at 0" in log.metadata.description
    can = log.speed_reference
    gnss = log.reference
    still = gnss["t"][(gnss["speed"] == 0.0) & (gnss["t"] > 265) & (gnss["t"] < 282)]
    assert len(still) > 10
    assert np.interp(still, can["t"], can["speed"]).max() == 0.0


def test_uncalibrated_magnetometer_is_reported_and_fusion_beats_the_baseline(drive) -> None:
    log, result = drive
    (note,) = [note for note in result.notes if "magnetometer not used" in note]
    assert "covers 180° of 360°, too little to calibrate the magnetometer from it" in note
    assert any("initial speed" in note for note in result.notes)
    evaluation = evaluate(result.estimates, log, baseline=result.baseline)
    assert evaluation.speed_source == "speed reference"
    fused, base = evaluation.fused, evaluation.baseline
    assert fused.heading_rms_deg < base.heading_rms_deg / 5
    assert fused.speed_rms < base.speed_rms / 5
    assert fused.final_position < base.final_position / 5
    # the closure on the stops: speed error RMS 4.9 m/s against CAN (9.4 without it)
    assert fused.speed_rms < 6.0


def test_the_drive_cannot_calibrate_its_magnetometer(cloudpose_dir: Path, tmp_path: Path) -> None:
    """~160° of heading: the calibration refuses and says how much diversity there was."""
    import subprocess
    import sys

    out = tmp_path / "calibration.toml"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzynav",
            "-q",
            "calibrate",
            str(cloudpose_dir / "dataset1_phone.csv"),
            "--can",
            str(cloudpose_dir / "dataset1_car.csv"),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert "too little heading diversity" in result.stderr and "of 360°" in result.stderr
    assert not out.exists()


def test_run_command_prints_the_metrics_table_and_writes_the_report(
    cloudpose_dir: Path, tmp_path: Path
) -> None:
    from fuzzynav.cli import main

    out = tmp_path / "cloudpose"
    assert (
        main(
            [
                "-q",
                "run",
                str(cloudpose_dir / "dataset1_phone.csv"),
                "--can",
                str(cloudpose_dir / "dataset1_car.csv"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert (out / "report.html").is_file() and (out / "metrics.json").is_file()
    page = (out / "report.html").read_text()
    assert "Read as: iOS SensorLog export" in page and "standstills (18-45 s) held at 0" in page


def test_bad_sensorlog_and_can_files_give_one_line_errors(
    cloudpose_dir: Path, tmp_path: Path
) -> None:
    import pandas as pd

    from fuzzynav.errors import LogFormatError

    phone = pd.read_csv(cloudpose_dir / "dataset1_phone.csv", nrows=200)
    broken = tmp_path / "phone.csv"
    phone.drop(columns=["gyroRotationY(rad/s)"]).to_csv(broken, index=False)
    with pytest.raises(LogFormatError, match=r"'gyroRotationY\(rad/s\)' is missing") as info:
        read(broken, fmt="sensorlog")
    assert "\n" not in str(info.value)
    phone.to_csv(tmp_path / "ok.csv", index=False)
    can = tmp_path / "can.csv"
    pd.DataFrame({"Time": ["yesterday", "today"], "Speed (MPH)": [1.0, 2.0]}).to_csv(
        can, index=False
    )
    with pytest.raises(LogFormatError, match="'Time' is not a date and time"):
        read(tmp_path / "ok.csv", can=can)
    pd.DataFrame({"Time": ["2018-04-08 10:31:37"], "Speed": [1.0]}).to_csv(can, index=False)
    with pytest.raises(LogFormatError, match=r"CAN column 'Speed \(MPH\)' is missing"):
        read(tmp_path / "ok.csv", can=can)
    pd.DataFrame({"Time": [], "Speed (MPH)": []}).to_csv(can, index=False)
    with pytest.raises(LogFormatError, match="the CAN file has 0 data rows"):
        read(tmp_path / "ok.csv", can=can)
    other_day = pd.read_csv(cloudpose_dir / "dataset1_car.csv", nrows=300)
    other_day["Time"] = other_day["Time"].str.replace("2018-04-08", "2018-04-09")
    other_day.to_csv(can, index=False)
    with pytest.raises(LogFormatError, match=r"do not overlap the log .* is it the same drive"):
        read(tmp_path / "ok.csv", can=can)


def test_check_reads_the_sensorlog_format_as_run_does(cloudpose_dir: Path, capsys) -> None:
    from fuzzynav.cli import main

    phone = str(cloudpose_dir / "dataset1_phone.csv")
    assert main(["-q", "check", phone, "--can", str(cloudpose_dir / "dataset1_car.csv")]) == 0
    printed = capsys.readouterr().out
    assert "OK" in printed and "iOS SensorLog export" in printed


def test_run_then_evaluate_against_the_log_itself(cloudpose_dir: Path, tmp_path: Path) -> None:
    import json

    from fuzzynav.cli import main

    phone, car = str(cloudpose_dir / "dataset1_phone.csv"), str(cloudpose_dir / "dataset1_car.csv")
    out = tmp_path / "run"
    assert main(["-q", "run", phone, "--can", car, "--out", str(out)]) == 0
    scored = tmp_path / "scored"
    assert (
        main(
            [
                "-q",
                "evaluate",
                str(out / "estimates.csv"),
                phone,
                "--can",
                car,
                "--out",
                str(scored),
            ]
        )
        == 0
    )
    again = json.loads((scored / "metrics.json").read_text())
    first = json.loads((out / "metrics.json").read_text())
    assert again["fused"]["heading_rms_deg"] == pytest.approx(first["fused"]["heading_rms_deg"])
