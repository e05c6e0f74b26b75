"""The command line: what a user types, what they get back."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pandas as pd
import pytest

from fuzzynav.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fuzzynav", *args], capture_output=True, text=True, check=False
    )


def test_help_imports_no_heavy_module() -> None:
    """``fuzzynav --help`` must answer at once: numpy, pandas and scipy are imported lazily."""
    code = (
        "import sys, contextlib, io\n"
        "from fuzzynav.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try: main(['--help'])\n"
        "    except SystemExit: pass\n"
        "heavy = ('numpy', 'pandas', 'scipy', 'pygeomag', 'pymap3d')\n"
        "heavy = [m for m in heavy if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_simulate_writes_the_five_files(tmp_path, capsys) -> None:
    out = tmp_path / "drive"
    status = main(["-q", "simulate", "--scenario", "paper", "--seed", "1", "--out", str(out)])
    assert status == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        ".fuzzynav-run",  # marks the directory as one run's, for --overwrite
        "imu.csv",
        "log.toml",
        "reference.csv",
        "scenario.toml",
        "truth.csv",
    ]
    imu = pd.read_csv(out / "imu.csv")
    assert list(imu.columns) == [
        "t",
        "acc_x",
        "acc_y",
        "acc_z",
        "gyr_x",
        "gyr_y",
        "gyr_z",
        "mag_x",
        "mag_y",
        "mag_z",
    ]
    reference = pd.read_csv(out / "reference.csv")
    assert list(reference.columns) == ["t", "lat", "lon", "north", "east", "alt", "speed", "course"]
    assert reference["t"].diff().dropna().eq(1.0).all()
    description = tomllib.loads((out / "scenario.toml").read_text())
    assert description["simulation"]["seed"] == 1 and description["simulation"]["sensor_seed"] == 0
    assert len(description["installation"]["mag_hard_iron_uT"]) == 3
    assert description["earth_field"]["model"] == "WMM-2025"
    assert "4 stops during the drive" in capsys.readouterr().out


def test_simulate_options_reach_the_simulator(tmp_path) -> None:
    out = tmp_path / "d"
    main(
        [
            "-q",
            "simulate",
            "--scenario",
            "highway",
            "--rate",
            "50",
            "--grade",
            "tactical",
            "--seed",
            "4",
            "--sensor-seed",
            "9",
            "--mounting",
            "1,2,3",
            "--no-vibration",
            "--no-disturbances",
            "--out",
            str(out),
        ]
    )
    description = tomllib.loads((out / "scenario.toml").read_text())
    sim = description["simulation"]
    assert (sim["rate_hz"], sim["grade"], sim["seed"], sim["sensor_seed"]) == (
        50.0,
        "tactical",
        4,
        9,
    )
    assert sim["vibration"] is False and description["disturbance"] == []
    assert description["installation"]["mounting_deg"] == [1.0, 2.0, 3.0]
    assert pd.read_csv(out / "imu.csv")["t"].diff().iloc[1] == pytest.approx(0.02)


def test_dump_scenario_then_simulate_it(tmp_path) -> None:
    table = tmp_path / "mine.toml"
    assert main(["-q", "simulate", "--scenario", "urban", "--dump-scenario", str(table)]) == 0
    assert main(["-q", "simulate", "--segments", str(table), "--out", str(tmp_path / "a")]) == 0
    assert main(["-q", "simulate", "--scenario", "urban", "-o", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "imu.csv").read_bytes() == (tmp_path / "b" / "imu.csv").read_bytes()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["simulate", "--scenario", "papr", "--out", "x"], "unknown scenario 'papr'"),
        (["simulate", "--grade", "consumer", "--out", "x"], "unknown sensor grade"),
        (["simulate", "--rate", "0.1", "--out", "x"], "outside 1-2000 Hz"),
        (["check", "does-not-exist"], "no such file"),
    ],
)
def test_errors_are_one_line_without_traceback(args, fragment) -> None:
    result = run_cli(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fuzzynav: error: ") and fragment in lines[0]
    assert "Traceback" not in result.stderr


def test_simulate_without_out_is_a_usage_error() -> None:
    result = run_cli("simulate")
    assert result.returncode == 2 and "needs --out" in result.stderr


def test_check_reports_a_good_log_and_units_fix(tmp_path) -> None:
    main(["-q", "simulate", "--out", str(tmp_path)])
    result = run_cli("check", str(tmp_path))
    assert result.returncode == 0 and "OK" in result.stdout and "20 Hz" in result.stdout
    imu = pd.read_csv(tmp_path / "imu.csv")
    imu[["acc_x", "acc_y", "acc_z"]] /= 9.80665
    imu.to_csv(tmp_path / "imu.csv", index=False)
    result = run_cli("check", str(tmp_path))
    assert result.returncode == 2 and "--acc-unit g" in result.stderr
    assert run_cli("check", str(tmp_path), "--acc-unit", "g").returncode == 0


def test_scenarios_lists_every_named_scenario(capsys) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("paper", "urban", "highway", "hilly", "calibration", "static"):
        assert name in out


def test_demo_calibrates_on_one_drive_and_scores_another(tmp_path, capsys) -> None:
    assert main(["-q", "demo", "--out", str(tmp_path)]) == 0
    cal = tomllib.loads((tmp_path / "calibration" / "scenario.toml").read_text())
    paper = tomllib.loads((tmp_path / "paper" / "scenario.toml").read_text())
    assert cal["installation"] == paper["installation"]
    assert cal["simulation"]["seed"] != paper["simulation"]["seed"]
    assert (tmp_path / "calibration.toml").is_file()
    estimates = pd.read_csv(tmp_path / "paper" / "estimates" / "estimates.csv")
    assert len(estimates) == paper["simulation"]["samples"]
    out = capsys.readouterr().out
    for label in (
        "heading error std (deg)",
        "speed error std (m/s)",
        "final 2D position error (m)",
    ):
        assert label in out
    assert "6/6 found, 0 false" in out
    assert (tmp_path / "report.html").is_file() and (tmp_path / "fig11_speed.png").is_file()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["truth"]["compared"] == "at 1 Hz" and metrics["speed_source"] == "GNSS speed"
    assert (tmp_path / "errors.csv").is_file()


def test_run_calibrate_evaluate_and_settings(tmp_path, capsys) -> None:
    cal_dir, drive_dir = tmp_path / "cal", tmp_path / "drive"
    assert (
        main(["-q", "simulate", "--scenario", "calibration", "--seed", "5", "--out", str(cal_dir)])
        == 0
    )
    assert (
        main(["-q", "simulate", "--scenario", "paper", "--seed", "6", "--out", str(drive_dir)]) == 0
    )
    capsys.readouterr()
    assert main(["settings", "--dump"]) == 0
    dumped = capsys.readouterr().out
    settings = tmp_path / "settings.toml"
    settings.write_text(dumped)
    assert "window_s = 1.0  # Length of the accumulation window (s)" in dumped
    calibration = tmp_path / "calibration.toml"
    assert (
        main(
            ["-q", "calibrate", str(cal_dir), "--config", str(settings), "--out", str(calibration)]
        )
        == 0
    )
    assert "heading coverage 360°" in capsys.readouterr().out
    out = tmp_path / "estimates"
    assert (
        main(
            [
                "-q",
                "run",
                str(drive_dir),
                "--calibration",
                str(calibration),
                "--config",
                str(settings),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "heading error std (deg)" in printed and "6/6 found, 0 false" in printed
    names = {p.name for p in out.iterdir()}
    assert {
        "baseline.csv",
        "diagnostics.csv",
        "errors.csv",
        "estimates.csv",
        "metrics.json",
        "stops.csv",
        "report.html",
        "fig8_dynamics.png",
        "fig9_heading.png",
        "fig12_errors.png",
        "track.png",
    } <= names
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 9 and "Settings used" in page
    assert "Against the simulated truth (at 1 Hz)" in page and "pitch error std (deg)" in page
    assert "against truth.csv (simulated, at 1 Hz)" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["truth"]["compared"] == "at 1 Hz"
    assert (
        metrics["truth"]["fused"]["pitch_std_deg"] < metrics["truth"]["baseline"]["pitch_std_deg"]
    )
    assert metrics["stops"]["per_stop"][0]["found"] and metrics["units"]["final_position"] == "m"
    errors = pd.read_csv(out / "errors.csv")
    assert len(errors) == metrics["fused"]["epochs"]
    assert errors["position_error_m"].iloc[-1] == pytest.approx(metrics["fused"]["final_position"])
    assert {"heading_error_deg", "baseline_speed_error_mps"} <= set(errors.columns)
    full = tmp_path / "full"
    assert main(["-q", "run", str(drive_dir), "--full-rate", "--out", str(full)]) == 0
    assert "against truth.csv (simulated, at every sample (20 Hz))" in capsys.readouterr().out
    assert (
        main(
            [
                "evaluate",
                str(out / "estimates.csv"),
                str(drive_dir / "reference.csv"),
                "--baseline",
                str(out / "baseline.csv"),
                "--out",
                str(tmp_path / "scored"),
            ]
        )
        == 0
    )
    assert "final 2D position error (m)" in capsys.readouterr().out
    scored = json.loads((tmp_path / "scored" / "metrics.json").read_text())
    assert scored["fused"] == pytest.approx(metrics["fused"])
    assert (tmp_path / "scored" / "errors.csv").is_file()


def test_calibrate_refuses_a_drive_without_heading_diversity(tmp_path) -> None:
    main(["-q", "simulate", "--scenario", "highway", "--out", str(tmp_path / "hw")])
    result = run_cli("-q", "calibrate", str(tmp_path / "hw"), "--out", str(tmp_path / "c.toml"))
    assert result.returncode == 2 and "too little heading diversity" in result.stderr
    assert not (tmp_path / "c.toml").exists()


def test_run_with_an_estimated_mounting(tmp_path, capsys) -> None:
    drive = tmp_path / "tilted"
    main(["-q", "simulate", "--scenario", "paper", "--mounting", "3,-5,12", "--out", str(drive)])
    capsys.readouterr()
    assert main(["-q", "run", str(drive), "--mounting", "auto", "--out", str(tmp_path / "e")]) == 0
    out = capsys.readouterr().out
    assert "mounting estimate" in out and "yaw +1" in out and "1σ down" in out


def test_run_refuses_a_mounting_it_cannot_estimate(tmp_path) -> None:
    drive = tmp_path / "cruise"
    main(["-q", "simulate", "--scenario", "cruise", "--out", str(drive)])
    result = run_cli("-q", "run", str(drive), "--mounting", "auto", "--out", str(tmp_path / "e"))
    assert result.returncode == 2
    assert "give --mounting" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "e").exists()


def test_calibration_carries_the_estimated_mounting_to_run(tmp_path, capsys) -> None:
    from fuzzynav.estimator import Calibration

    for name, seed in (("calibration", 4), ("paper", 5)):
        main(
            [
                "-q",
                "simulate",
                "--scenario",
                name,
                "--seed",
                str(seed),
                "--mounting",
                "2,-3,8",
                "--out",
                str(tmp_path / name),
            ]
        )
    cal = tmp_path / "cal.toml"
    assert (
        main(
            [
                "-q",
                "calibrate",
                str(tmp_path / "calibration"),
                "--mounting",
                "auto",
                "--out",
                str(cal),
            ]
        )
        == 0
    )
    mounting = np.array(Calibration.load(cal).mounting)
    from fuzzynav.rotations import dcm_from_euler

    relative = mounting @ dcm_from_euler(*np.radians((2.0, -3.0, 8.0))).T
    assert np.degrees(np.arccos((np.trace(relative) - 1) / 2)) < 1.0
    capsys.readouterr()
    assert (
        main(
            [
                "-q",
                "run",
                str(tmp_path / "paper"),
                "--calibration",
                str(cal),
                "--out",
                str(tmp_path / "e"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "mounting from the calibration applied" in out and "6/6 found, 0 false" in out
