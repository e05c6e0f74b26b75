"""The logs people have (issue 9): awkward CSVs through the generic mapping, and every bad input
of the issue's list answered in one line that names an option the command in use has, with the
output directory left as it was."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from fuzzynav.cli import EXIT_INPUT_ERROR, main
from fuzzynav.readers import read
from fuzzynav.sim import SimulationSettings, simulate
from fuzzynav.tables import write_log


@pytest.fixture(scope="module")
def drive():
    return simulate("paper", SimulationSettings(seed=1))


def _fails(capsys, out, *args) -> str:
    """Run the CLI, expect an input error in one line, and no output directory."""
    assert main(["-q", *args]) == EXIT_INPUT_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fuzzynav: error: "), err
    assert out is None or not out.exists()
    return err[0]


def _mapping(path, text: str):
    path.write_text(text, encoding="utf-8")
    return path


COLUMNS = """
[columns]
t = "Time"
acc_x = "accelX"
acc_y = "accelY"
acc_z = "accelZ"
gyr_x = "gyroX"
gyr_y = "gyroY"
gyr_z = "gyroZ"
"""


def test_a_whitespace_file_with_a_percent_header_reads_exactly(tmp_path, drive) -> None:
    """As KITTI and the Málaga dataset write them: '% Time dt accelX ...', spaces between."""
    imu = drive.log.imu.iloc[:400]
    lines = ["% recorded by a logger", "% Time dt accelX accelY accelZ gyroX gyroY gyroZ"]
    for row in imu.itertuples(index=False):
        lines.append(
            f"{row.t:.4f}  0.05 {row.acc_x:.6f} {row.acc_y:.6f} {row.acc_z:.6f}   "
            f"{row.gyr_x:.7f} {row.gyr_y:.7f} {row.gyr_z:.7f}"
        )
    path = tmp_path / "imu.txt"
    path.write_text("\n".join(lines) + "\n")
    log = read(path, mapping=_mapping(tmp_path / "map.toml", COLUMNS))
    np.testing.assert_allclose(log.t, imu["t"], atol=5e-5)
    np.testing.assert_allclose(log.acc, imu[["acc_x", "acc_y", "acc_z"]], atol=5e-7)
    np.testing.assert_allclose(log.gyr, imu[["gyr_x", "gyr_y", "gyr_z"]], atol=5e-8)


def test_date_time_text_and_a_tesla_magnetometer(tmp_path, drive, capsys) -> None:
    imu = drive.log.imu.iloc[:2000]
    start = pd.Timestamp("2024-10-21 14:46:28.25")
    frame = pd.DataFrame(
        {
            "when": (start + pd.to_timedelta(imu["t"], unit="s")).dt.strftime(
                "%Y-%m-%d %H:%M:%S.%f"
            ),
            **{c: imu[c] for c in imu.columns if c != "t" and not c.startswith("mag")},
            **{c: imu[c] * 1e-6 for c in ("mag_x", "mag_y", "mag_z")},  # tesla
        }
    )
    path = tmp_path / "android.csv"
    frame.to_csv(path, index=False)
    names = "\n".join(f'{c} = "{c}"' for c in imu.columns if c != "t")
    mapping = _mapping(tmp_path / "map.toml", f'[columns]\nt = "when"\n{names}\n')
    message = _fails(capsys, None, "check", str(path), "--mapping", str(mapping))
    assert "looks like T; convert with mag_unit='T' (CLI: --mag-unit T)" in message
    message = _fails(
        capsys, None, "check", str(path), "--mapping", str(mapping), "--mag-unit", "gauss"
    )
    assert "looks like T" in message  # not gauss again
    log = read(path, mapping=mapping, units={"mag": "T"})
    np.testing.assert_allclose(log.mag, imu[["mag_x", "mag_y", "mag_z"]], rtol=1e-9)
    assert log.t[0] == pytest.approx(start.tz_localize("UTC").timestamp(), abs=1e-6)
    np.testing.assert_allclose(np.diff(log.t), np.diff(imu["t"]), atol=2e-6)


def test_a_sign_per_sensor_and_the_place_in_the_mapping(tmp_path, drive) -> None:
    """An accelerometer that reports acceleration (−f) on all three axes, described in [axes]."""
    imu = drive.log.imu.copy()
    imu[["acc_x", "acc_y", "acc_z"]] *= -1.0
    path = tmp_path / "imu.csv"
    imu.drop(columns=["mag_x", "mag_y", "mag_z"]).to_csv(path, index=False)
    names = "\n".join(
        f'{c} = "{c}"' for c in ("t", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z")
    )
    text = f'[columns]\n{names}\n[axes]\nacc = "x=-x,y=-y,z=-z"\n[log]\nlat = 42.34\nlon = -71.09\n'
    text += "date = 2024-10-21\n"
    log = read(path, mapping=_mapping(tmp_path / "map.toml", text))
    np.testing.assert_allclose(log.acc, drive.log.acc)
    assert log.metadata.place.lat_deg == pytest.approx(42.34)
    assert log.metadata.date.isoformat() == "2024-10-21"


def test_a_gyro_mirrored_against_the_accelerometer_is_refused(tmp_path, drive, capsys) -> None:
    imu = drive.log.imu.drop(columns=["mag_x", "mag_y", "mag_z"])
    path = tmp_path / "imu.csv"
    imu.to_csv(path, index=False)
    names = "\n".join(f'{c} = "{c}"' for c in imu.columns)
    flipped = _mapping(tmp_path / "z.toml", f'[columns]\n{names}\n[axes]\ngyr = "x=x,y=y,z=-z"\n')
    message = _fails(capsys, None, "check", str(path), "--mapping", str(flipped))
    assert "opposite signs" in message and "[axes]" in message
    swapped = _mapping(tmp_path / "xz.toml", f'[columns]\n{names}\n[axes]\ngyr = "x=z,y=y,z=x"\n')
    message = _fails(capsys, None, "check", str(path), "--mapping", str(swapped))
    assert "the gyro turns about its x axis but gravity is on the accelerometer's z" in message


@pytest.fixture
def canonical(tmp_path, drive):
    directory = tmp_path / "log"
    write_log(drive.log, directory)
    return directory


@pytest.mark.parametrize("command", ["run", "calibrate", "check"])
def test_unit_advice_names_an_option_of_the_command_in_use(tmp_path, canonical, capsys, command):
    imu = pd.read_csv(canonical / "imu.csv")
    imu[["gyr_x", "gyr_y", "gyr_z"]] = np.degrees(imu[["gyr_x", "gyr_y", "gyr_z"]])
    imu.to_csv(canonical / "imu.csv", index=False)
    out = tmp_path / ("cal.toml" if command == "calibrate" else "out")
    extra = [] if command == "check" else ["--out", str(out)]
    message = _fails(capsys, out, command, str(canonical), *extra)
    assert "(CLI: --gyr-unit deg/s)" in message
    assert main(["-q", command, str(canonical), *extra, "--gyr-unit", "deg/s"]) == 0


def test_log_toml_units_are_honoured(canonical) -> None:
    imu = pd.read_csv(canonical / "imu.csv")
    imu[["acc_x", "acc_y", "acc_z"]] /= 9.80665
    imu.to_csv(canonical / "imu.csv", index=False)
    toml = (canonical / "log.toml").read_text()
    toml = toml.replace('acc = "m/s^2"', 'acc = "g"', 1)
    (canonical / "log.toml").write_text(toml)
    log = read(canonical)
    assert np.median(np.linalg.norm(log.acc, axis=1)) == pytest.approx(9.8, abs=0.1)


def test_fuzzynav_reads_back_the_log_it_wrote_from_other_units(tmp_path, drive) -> None:
    """log.toml's [log.units] are the tables' (SI as written); the source's are kept apart."""
    source = tmp_path / "g.csv"
    imu = drive.log.imu.copy()
    imu[["acc_x", "acc_y", "acc_z"]] /= 9.80665
    imu.to_csv(source, index=False)
    names = "\n".join(f'{c} = "{c}"' for c in imu.columns)
    log = read(
        source, mapping=_mapping(tmp_path / "m.toml", f'[columns]\n{names}\n[units]\nacc = "g"\n')
    )
    write_log(log, tmp_path / "again")
    again = read(tmp_path / "again")
    np.testing.assert_allclose(again.acc, drive.log.acc, rtol=1e-8)
    assert again.metadata.units["acc"] == "g"


def test_check_refuses_what_run_refuses(tmp_path, drive, capsys) -> None:
    slow = drive.log.imu.iloc[::20].reset_index(drop=True)  # 1 Hz
    directory = tmp_path / "slow"
    directory.mkdir()
    slow.to_csv(directory / "imu.csv", index=False)
    check = _fails(capsys, None, "check", str(directory))
    run = _fails(capsys, tmp_path / "out", "run", str(directory), "--out", str(tmp_path / "out"))
    assert "is below" in check and check == run
    tiny = tmp_path / "tiny"
    tiny.mkdir()
    drive.log.imu.iloc[:2].to_csv(tiny / "imu.csv", index=False)
    assert "accumulation window" in _fails(capsys, None, "check", str(tiny))


def test_a_dead_magnetometer_is_named_and_can_be_left_out(canonical, tmp_path, capsys) -> None:
    imu = pd.read_csv(canonical / "imu.csv")
    imu[["mag_x", "mag_y", "mag_z"]] = 0.0
    imu.to_csv(canonical / "imu.csv", index=False)
    out = tmp_path / "out"
    message = _fails(capsys, out, "run", str(canonical), "--out", str(out))
    assert "a dead or absent magnetometer" in message and "--no-mag" in message
    assert main(["-q", "run", str(canonical), "--out", str(out), "--no-mag"]) == 0


def test_options_after_the_command_and_a_trimmed_log(canonical, tmp_path, capsys) -> None:
    assert main(["check", str(canonical), "--trim", "10:60", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "50.0 s at 20 Hz" in printed
    with pytest.raises(SystemExit):
        main(["check", str(canonical), "--trim", "60:10"])
    assert "START must be" in capsys.readouterr().err


def test_a_unit_option_on_a_format_with_fixed_units_is_refused(tmp_path, capsys) -> None:
    pytest.importorskip("rosbags")
    from rosfixtures import write_bag

    bag = write_bag(tmp_path / "d.bag")
    message = _fails(capsys, None, "check", str(bag), "--acc-unit", "g")
    assert "--acc-unit applies to canonical and generic logs" in message
    assert math.isfinite(read(bag).t[-1])


@pytest.mark.parametrize(
    ("toml", "fragment"),
    [
        ("[features]\nwindow_s = -1\n", "[features] window_s = -1: must be above 0"),
        (
            "[motion]\nmove_rating = 0.05\nstop_rating = 0.95\n",
            "stop_rating must be below move_rating",
        ),
        ('[motion]\nstop_rating = "low"\n', "[motion] stop_rating = 'low': must be a number"),
        ("[integrity]\nenabled = 1\n", "[integrity] enabled = 1: must be true or false"),
        ("[self_calibration]\nmin_stops = 2.5\n", "min_stops = 2.5: must be a whole number"),
        ("[stop_checks]\nmax_relative_shake = 0.9\n", "max_relative_shake = 0.9: must be above 1"),
        ("[vibration]\nrest_headroom = 0.5\n", "rest_headroom = 0.5: must be 1 or more"),
        ("[vibration]\nrest_quantile = 1.5\n", "rest_quantile = 1.5: must be between 0 and 1"),
        ("[stop_checks]\nmin_relative_candidates = 0\n", "min_relative_candidates = 0: must be 1"),
        (
            "[fuzzy.output]\nStop = [0.0, 0.1, 0.1, 0.2]\nUncertainty = [0.1, 0.5, 0.5, 0.9]\n"
            "Move = [0.8, 0.9, 0.9, 1.0]\n",
            "Stop defuzzifies to 0.1 but [motion] stop_rating = 0.05",
        ),
    ],
)
def test_settings_are_range_checked_in_one_line(canonical, tmp_path, capsys, toml, fragment):
    config = tmp_path / "settings.toml"
    config.write_text(toml)
    out = tmp_path / "out"
    message = _fails(capsys, out, "run", str(canonical), "--out", str(out), "--config", str(config))
    assert str(config) in message and fragment in message, message


@pytest.mark.parametrize(
    ("line", "fragment"),
    [
        ("heading_bias = nan", "heading_bias = nan: must be finite numbers"),
        ("hard_iron = [5000.0, 0.0, 0.0]", "beyond 1000 µT"),
        (
            "soft_iron = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]",
            "positive determinant",
        ),
        ("level_roll = 1.2", "level_roll = 1.2 rad: beyond ±30°"),
    ],
)
def test_calibration_files_are_checked(canonical, tmp_path, capsys, line, fragment) -> None:
    key = line.split(" = ")[0]
    base = {
        "hard_iron": "hard_iron = [1.0, 2.0, 3.0]",
        "soft_iron": "soft_iron = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
    }
    base[key] = line
    calibration = tmp_path / "cal.toml"
    calibration.write_text("[magnetometer]\n" + "\n".join(base.values()) + "\n")
    out = tmp_path / "out"
    message = _fails(
        capsys, out, "run", str(canonical), "--out", str(out), "--calibration", str(calibration)
    )
    assert str(calibration) in message and fragment in message, message


def test_one_absurd_sample_is_refused_or_bridged(canonical, tmp_path, capsys) -> None:
    """A single accelerometer sample of 1e30 passed check and run before, reporting a speed
    error of 2e26 m/s."""
    imu = pd.read_csv(canonical / "imu.csv")
    clean = imu.copy()
    imu.loc[1000, "acc_x"] = 1e30
    imu.to_csv(canonical / "imu.csv", index=False)
    out = tmp_path / "out"
    message = _fails(capsys, out, "run", str(canonical), "--out", str(out))
    assert "line 1002, column 'acc_x': 1e+30 m/s² is beyond the accelerometer's ±156.9" in message
    assert "--bridge-spikes" in message and "--acc-range" in message
    assert "--bridge-spikes" in _fails(capsys, None, "check", str(canonical))
    log = read(canonical, bridge_spikes=True)
    expected = 0.5 * (clean.loc[999, "acc_x"] + clean.loc[1001, "acc_x"])
    assert log.acc[1000, 0] == pytest.approx(expected)
    assert "1 spike sample(s) beyond the sensors' range bridged" in log.metadata.description
    assert main(["-q", "run", str(canonical), "--out", str(out), "--bridge-spikes"]) == 0
    imu.loc[1000:1010, "acc_x"] = 500.0  # eleven in a row: not a spike
    imu.to_csv(canonical / "imu.csv", index=False)
    message = _fails(capsys, None, "check", str(canonical), "--bridge-spikes")
    assert "11 samples in a row" in message
    assert main(["-q", "check", str(canonical), "--acc-range", "600"]) == 0


def test_gap_advice_names_max_gap_and_it_works(canonical, tmp_path, capsys) -> None:
    imu = pd.read_csv(canonical / "imu.csv")
    imu = imu.drop(index=range(2000, 2100))  # a 5-s hole
    imu.to_csv(canonical / "imu.csv", index=False)
    out = tmp_path / "out"
    message = _fails(capsys, out, "run", str(canonical), "--out", str(out))
    assert "gap(s) longer than 5 sample periods" in message and "(CLI: --max-gap)" in message
    assert main(["-q", "run", str(canonical), "--out", str(out), "--max-gap", "0"]) == 0


def test_debug_after_the_command_shows_the_traceback(tmp_path) -> None:
    with pytest.raises(Exception, match="no such file"):
        main(["check", str(tmp_path / "missing"), "--debug"])


def test_a_generic_log_round_trips_through_run_and_evaluate(tmp_path, drive) -> None:
    log = drive.log.between(0.0, 120.0)
    imu = log.imu.rename(columns={"t": "time_ms"}).assign(time_ms=lambda f: f["time_ms"] * 1000.0)
    imu.to_csv(tmp_path / "imu.csv", index=False, sep=";")
    log.reference.to_csv(tmp_path / "reference.csv", index=False)
    names = "\n".join(f'{c} = "{c}"' for c in imu.columns if c != "time_ms")
    mapping = _mapping(
        tmp_path / "m.toml", f'[columns]\nt = "time_ms"\n{names}\n[units]\nt = "ms"\n'
    )
    out = tmp_path / "out"
    common = ["--mapping", str(mapping)]
    assert (
        main(
            [
                "-q",
                "run",
                str(tmp_path / "imu.csv"),
                *common,
                "--reference",
                str(tmp_path / "reference.csv"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "-q",
                "evaluate",
                str(out / "estimates.csv"),
                str(tmp_path / "reference.csv"),
                "--out",
                str(tmp_path / "scored"),
            ]
        )
        == 0
    )


def test_an_option_the_format_does_not_use_is_refused(canonical, tmp_path, capsys) -> None:
    car = tmp_path / "car.csv"
    car.write_text("Time,Speed (MPH)\n")
    message = _fails(capsys, None, "check", str(canonical), "--can", str(car))
    assert "--can applies to sensorlog logs, not to this canonical log" in message
    message = _fails(capsys, None, "check", str(canonical), "--imu-topic", "/imu")
    assert "topics applies to rosbag logs" in message


def test_a_sensor_facing_backwards_is_refused_until_mounted(tmp_path, capsys) -> None:
    """Any format: the gyro and the accelerometer must agree, which a sensor facing backwards
    (yaw 180°) does not until --mounting turns it round."""
    drive = simulate("paper", SimulationSettings(seed=1, mounting_deg=(0.0, 0.0, 180.0)))
    write_log(drive.log, tmp_path / "log")
    message = _fails(capsys, None, "check", str(tmp_path / "log"))
    assert "faces backwards" in message and "--mounting" in message
    assert main(["-q", "check", str(tmp_path / "log"), "--mounting", "0,0,180"]) == 0
