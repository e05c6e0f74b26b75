"""The whole estimator on simulated drives with truth, and its behaviour on awkward logs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fuzzynav import SensorLog
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator import Calibration, EstimatorSettings, calibrate, estimate
from fuzzynav.pipeline import write_tables
from fuzzynav.scoring import score, stop_scores
from fuzzynav.sim import SimulationSettings, simulate


def _calibration(grade: str = "mt9") -> Calibration:
    drive = simulate("calibration", SimulationSettings(seed=1001, sensor_seed=0, grade=grade))
    return calibrate(drive.log, stopped=drive.truth["moving"].to_numpy() == 0)


@pytest.fixture(scope="module")
def paper_run():
    drive = simulate("paper", SimulationSettings(seed=1, sensor_seed=0))
    return drive, estimate(drive.log, calibration=_calibration())


def test_fused_beats_the_gyro_only_baseline_by_a_wide_margin(paper_run) -> None:
    drive, result = paper_run
    fused, base = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
    assert abs(fused.heading_mean_deg) < 1.0 and fused.heading_std_deg < 1.5
    assert fused.heading_std_deg * 5 < base.heading_std_deg
    # seeds 1-10 (benchmarks/accuracy.py): speed std 0.15-0.69 m/s, final position 6-30 m
    assert fused.speed_std < 0.7 and fused.speed_std * 5 < base.speed_std
    assert abs(fused.speed_mean) * 5 < abs(base.speed_mean)
    assert fused.final_position < 40.0 and fused.final_position * 5 < base.final_position


def test_every_true_stop_is_detected_and_no_false_stop(paper_run) -> None:
    drive, result = paper_run
    scores = stop_scores(
        drive.truth["t"].to_numpy(),
        drive.truth["moving"].to_numpy() == 0,
        result.estimates["moving"].to_numpy() == 0,
    )
    assert scores.missed == 0 and scores.false_stops == 0
    assert scores.f1 >= 0.95
    assert abs(scores.onset_latency_s) < 1.0


def test_result_tables_have_canonical_columns_and_write(paper_run, tmp_path) -> None:
    _, result = paper_run
    columns = ["t", "roll", "pitch", "yaw", "speed", "north", "east", "rating", "moving"]
    placement = ["qw", "qx", "qy", "qz", "lat", "lon"]  # the simulated reference is geodetic
    assert list(result.estimates.columns) == [*columns, "quality", "heading_sigma"]
    placed = [*columns, "quality", "heading_sigma", *placement]
    assert list(result.placed.columns) == placed  # estimates.csv
    assert list(result.baseline.columns) == columns
    # the quaternion is the Euler angles' rotation
    from fuzzynav.rotations import dcm_from_euler

    est = result.placed.iloc[::500]
    w, x, y, z = est[["qw", "qx", "qy", "qz"]].to_numpy().T
    c = dcm_from_euler(est["roll"], est["pitch"], est["yaw"])
    np.testing.assert_allclose(c[:, 1, 0], 2 * (x * y + w * z), atol=1e-12)
    np.testing.assert_allclose(c[:, 2, 1], 2 * (y * z + w * x), atol=1e-12)
    np.testing.assert_allclose(c[:, 0, 2], 2 * (x * z + w * y), atol=1e-12)
    # lat/lon put the track's start where the reference is at the first sample
    first = result.placed.iloc[0]
    ref = paper_run[0].log.reference
    assert first["lat"] == pytest.approx(np.interp(first["t"], ref["t"], ref["lat"]), abs=1e-7)
    rating = result.estimates["rating"].dropna()
    assert rating.between(0.05 - 1e-12, 0.95 + 1e-12).all()
    assert (result.estimates.loc[result.estimates["moving"] == 0, "speed"] == 0).all()
    diagnostics = result.diagnostics
    assert {
        "AJx",
        "AJy",
        "AJz",
        "forward_jerk",
        "rule_1",
        "rule_11",
        "stop",
        "uncertainty",
        "move",
        "table2_rule",
        "turning",
    } <= set(diagnostics.columns)
    assert len(result.stops) == 6 and result.stops["used"].all()
    files = write_tables(result, tmp_path)
    assert [f.name for f in files] == [
        "estimates.csv",
        "baseline.csv",
        "stops.csv",
        "diagnostics.csv",
    ]
    back = pd.read_csv(tmp_path / "estimates.csv")
    np.testing.assert_allclose(back["yaw"], result.estimates["yaw"], atol=1e-8)


def test_highway_has_no_false_stop() -> None:
    drive = simulate("highway", SimulationSettings(seed=2))
    result = estimate(drive.log, calibration=_calibration())
    scores = stop_scores(
        drive.truth["t"].to_numpy(),
        drive.truth["moving"].to_numpy() == 0,
        result.estimates["moving"].to_numpy() == 0,
    )
    assert scores.false_stops == 0 and scores.detected_stops == 1


def test_hilly_pitch_while_stopped_on_a_slope() -> None:
    """Static pitch on 7-10 % slopes within 0.3° (tactical: the code's own limit) and, with the
    mt9's 0.02 m/s² turn-on accelerometer bias (0.12° 1σ) and 0.2° misalignment, within 0.5°."""
    for grade, limit in (("tactical", 0.05), ("mt9", 0.5)):
        drive = simulate("hilly", SimulationSettings(seed=2, grade=grade))
        result = estimate(drive.log, calibration=_calibration(grade))
        truth = drive.truth
        slope = (truth["moving"] == 0) & (np.abs(np.tan(truth["pitch"])) > 0.05)
        detected = result.estimates["moving"] == 0
        error = np.degrees(np.abs(result.estimates["pitch"] - truth["pitch"]))[slope & detected]
        assert error.size > 0 and error.max() < min(limit, 0.3 if grade == "tactical" else limit)


def test_tactical_grade_shows_the_code_is_not_the_limit() -> None:
    drive = simulate("paper", SimulationSettings(seed=3, grade="tactical"))
    fused = score(estimate(drive.log, calibration=_calibration("tactical")).estimates, drive.truth)
    assert fused.heading_std_deg < 0.3
    assert fused.speed_std < 0.5


def test_paper_exact_preset_and_full_euler_run() -> None:
    drive = simulate("paper", SimulationSettings(seed=4))
    cal = _calibration()
    for settings in (
        EstimatorSettings.paper(),
        EstimatorSettings(attitude=EstimatorSettings().attitude.__class__(full_euler=True)),
    ):
        result = estimate(drive.log, settings, calibration=cal)
        fused, base = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
        assert fused.heading_std_deg < base.heading_std_deg
        assert fused.final_position < base.final_position


def test_log_without_magnetometer_works_and_says_so() -> None:
    drive = simulate("paper", SimulationSettings(seed=5))
    log = SensorLog.from_arrays(
        drive.log.t, drive.log.acc, drive.log.gyr, reference=drive.log.reference
    )
    result = estimate(log)
    assert any("no magnetometer" in note for note in result.notes)
    assert any("reference course" in note for note in result.notes)
    fused, base = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
    assert fused.heading_std_deg < base.heading_std_deg


def test_uncalibrated_magnetometer_is_reported_and_gyro_heading_carries_on() -> None:
    drive = simulate("paper", SimulationSettings(seed=6, grade="phone"))  # 50 µT hard iron
    offset = drive.log.imu.copy()
    offset[["mag_x", "mag_y", "mag_z"]] += 2660.0  # like the cloudpose phone
    log = SensorLog.from_frames(offset, reference=drive.log.reference, metadata=drive.log.metadata)
    result = estimate(log)
    (note,) = [note for note in result.notes if "magnetometer not used at" in note]
    assert "Calibrating it may help: fuzzynav calibrate (this drive covers 290°)" in note
    # the drive's own fit was tried and judged: the note says what it found
    assert any("from this drive" in n or "the drive's own fit" in n for n in result.notes)
    assert result.stops["heading"].isna().all()
    assert score(result.estimates, drive.truth).heading_std_deg < 5.0


def test_log_that_starts_moving_gets_an_initial_attitude() -> None:
    drive = simulate("highway", SimulationSettings(seed=7))
    moving = drive.truth["t"] > 60.0
    imu = drive.log.imu[moving].reset_index(drop=True)
    reference = drive.log.reference[drive.log.reference["t"] > 60.0].reset_index(drop=True)
    result = estimate(SensorLog.from_frames(imu, reference=reference, metadata=drive.log.metadata))
    assert any("starts moving" in note for note in result.notes)
    assert any("no stop detected" in note for note in result.notes)
    assert (result.estimates["moving"] == 1).all()  # the warm-up does not read as a stop
    truth = drive.truth[moving].reset_index(drop=True)
    heading = np.degrees(np.angle(np.exp(1j * (result.estimates["yaw"] - truth["yaw"]))))
    assert abs(heading[0]) < 3.0


def test_all_stopped_log() -> None:
    drive = simulate("paper", SimulationSettings(seed=8))
    still = drive.truth["t"] < 25.0
    log = SensorLog.from_frames(
        drive.log.imu[still].reset_index(drop=True), metadata=drive.log.metadata
    )
    result = estimate(log)
    assert (result.estimates["moving"] == 0).all() and (result.estimates["speed"] == 0).all()
    assert any("never moved" in note for note in result.notes)


def test_too_slow_and_too_short_logs_are_refused() -> None:
    drive = simulate("paper", SimulationSettings(seed=9, rate_hz=4.0))
    with pytest.raises(FuzzynavError, match=r"4 Hz is below 5 Hz"):
        estimate(drive.log)
    short = simulate("paper", SimulationSettings(seed=9)).log
    imu = short.imu.iloc[:15].reset_index(drop=True)  # 0.7 s at 20 Hz
    with pytest.raises(FuzzynavError, match="shorter than the 1 s accumulation window"):
        estimate(SensorLog.from_frames(imu, metadata=short.metadata))


def test_rates_ten_twenty_and_a_hundred_hertz_agree() -> None:
    cal = _calibration()
    stops = []
    for rate in (10.0, 20.0, 100.0):
        drive = simulate("paper", SimulationSettings(seed=10, rate_hz=rate))
        result = estimate(drive.log, calibration=cal)
        scores = stop_scores(
            drive.truth["t"].to_numpy(),
            drive.truth["moving"].to_numpy() == 0,
            result.estimates["moving"].to_numpy() == 0,
        )
        assert scores.missed == 0 and scores.false_stops == 0 and scores.f1 > 0.95
        stops.append(len(result.stops))
    assert stops[0] == stops[1] == stops[2]


def test_settings_round_trip_through_toml(tmp_path) -> None:
    settings = EstimatorSettings.paper()
    path = settings.save(tmp_path / "settings.toml")
    assert EstimatorSettings.load(path) == settings
    (tmp_path / "bad.toml").write_text("[motion]\nrating_tolerence = 0.01\n")
    with pytest.raises(FuzzynavError, match="has no setting 'rating_tolerence'"):
        EstimatorSettings.load(tmp_path / "bad.toml")
    (tmp_path / "bad2.toml").write_text("[moton]\n")
    with pytest.raises(FuzzynavError, match="unknown section 'moton'"):
        EstimatorSettings.load(tmp_path / "bad2.toml")


def test_a_log_that_starts_moving_takes_its_initial_speed_from_the_reference() -> None:
    drive = simulate("highway", SimulationSettings(seed=11))
    later = drive.truth["t"] >= 100.0
    imu = drive.log.imu[later].reset_index(drop=True)
    reference = drive.log.reference[drive.log.reference["t"] >= 100.0].reset_index(drop=True)
    log = SensorLog.from_frames(imu, reference=reference, metadata=drive.log.metadata)
    result = estimate(log)
    assert any("initial speed" in note and "from the reference" in note for note in result.notes)
    truth = drive.truth[later].reset_index(drop=True)
    assert result.estimates["speed"].iloc[0] == pytest.approx(truth["speed"].iloc[0], abs=0.1)
    # without a stop the gyro bias is not compensated (0.5 °/s in pitch for mt9): only the
    # start is checked here
    assert abs((result.estimates["speed"] - truth["speed"]).iloc[:20].mean()) < 0.2
    bare = estimate(SensorLog.from_frames(imu, metadata=drive.log.metadata))
    assert any("initial speed taken as 0" in note for note in bare.notes)


def test_clamped_running_sum() -> None:
    from fuzzynav.estimator.deadreckoning import _clamped_cumsum

    increments = np.array([1.0, -3.0, 1.0, 2.0, -0.5])
    expected, v = [], 0.5
    for d in increments:
        v = max(0.0, v + d)
        expected.append(v)
    np.testing.assert_allclose(_clamped_cumsum(increments, 0.5), expected)


def test_the_heading_sigma_holds_against_truth() -> None:
    """heading_sigma is the drift since the heading was last set: on the paper drive (mt9,
    seeds 1-2) the fused heading's error since then lies within 3σ at 95 % of moving samples or
    more (measured 98.8 % over seeds 1-3, docs/estimator.md)."""
    from fuzzynav.rotations import wrap_angle

    shares = []
    for seed in (1, 2):
        drive = simulate("paper", SimulationSettings(seed=seed))
        result = estimate(drive.log)
        est, t = result.estimates, result.estimates["t"].to_numpy()
        error = np.unwrap(wrap_angle(est["yaw"].to_numpy() - drive.truth["yaw"].to_numpy()))
        stops = result.stops[result.stops["rejected_because"] == ""]
        anchors = np.r_[t[0], stops["t_end"][np.isfinite(stops["heading"])].to_numpy()]
        last = np.clip(np.searchsorted(anchors, t, side="right") - 1, 0, None)
        since = error - error[np.searchsorted(t, anchors)[last]]
        sigma = est["heading_sigma"].to_numpy()
        moving = np.isfinite(sigma) & (sigma > 0) & (est["moving"].to_numpy() == 1)
        assert moving.mean() > 0.5
        shares.append(np.mean(np.abs(since[moving]) <= 3 * sigma[moving]))
    assert min(shares) >= 0.95


def test_the_smoothed_estimate_reports_progress_after_each_stage(paper_run) -> None:
    drive, _ = paper_run
    calls: list[tuple[int, int, float]] = []
    estimate(drive.log, progress=lambda *call: calls.append(call))
    n = len(drive.log)
    assert [done for done, _, _ in calls] == [n * k // 5 for k in range(1, 6)]
    assert all(total == n and rate > 0 for _, total, rate in calls)


def test_a_steady_banked_turn_keeps_its_roll_and_pitch_from_the_pitch_reached_there() -> None:
    """Level road, 4° of bank, 10 °/s for 9 s (90°): the body rates are (0, sin φ ψ̇, cos φ ψ̇),
    and eq. 1-2 keep φ = 4° and θ = 0. Integrated together from the pitch at the turn, roll and
    pitch stay there; eq. 1 alone with the pitch of a segment that began on a 5.7° slope (the
    batch before 2026-12-21) rolls the vehicle by tan θ cos φ Δψ ≈ 9°."""
    from fuzzynav.estimator._kernels import integrate_roll, integrate_tilt

    rate, bank, n = np.radians(10.0), np.radians(4.0), 901
    t = np.linspace(0.0, 9.0, n)
    gyr = np.tile([0.0, np.sin(bank) * rate, np.cos(bank) * rate], (n, 1))
    given = np.full(n, bank)
    carried = np.ones(n, bool)
    carried[0] = False
    roll, pitch = integrate_tilt(t, gyr, given, carried, carried.copy(), 0.0, 0.0, 0.0)
    assert np.abs(np.degrees(roll - bank)).max() < 0.01
    assert np.abs(np.degrees(pitch)).max() < 0.01
    apart = integrate_roll(t, gyr, np.full(n, np.radians(5.7)), bank, 0.0)
    assert np.degrees(apart[-1] - bank) > 8.0


def test_stop_scores_by_hand_and_where_nothing_can_be_scored() -> None:
    """Sample F1 on hand-made masks (10 samples at 1 Hz); with no stop and none detected there
    is nothing to score: F1, precision and recall are NaN and the summary says n/a."""
    t = np.arange(10.0)
    truth = np.zeros(10, bool)
    truth[2:6] = True  # a stop of 4 samples, moving off at t = 6
    found = np.zeros(10, bool)
    found[3:7] = True  # found 1 s late, 3 of its 4 samples, and 1 moving sample
    s = stop_scores(t, truth, found)
    assert (s.precision, s.recall) == (0.75, 0.75) and s.f1 == pytest.approx(0.75)
    assert (s.onset_latency_s, s.stop_latency_s) == (1.0, 1.0)
    assert s.summary() == (
        "1/1 found, 0 false, sample F1 0.750, move-onset latency +1.00 s, stop latency +1.00 s"
    )
    none = stop_scores(t, np.zeros(10, bool), np.zeros(10, bool))
    assert np.isnan([none.precision, none.recall, none.f1]).all()
    assert (
        none.summary()
        == "0/0 found, 0 false, sample F1 n/a, move-onset latency n/a, stop latency n/a"
    )
    false = stop_scores(t, np.zeros(10, bool), found)
    assert false.false_stops == 1 and false.f1 == 0.0 and np.isnan(false.recall)
    missed = stop_scores(t, truth, np.zeros(10, bool))
    assert missed.missed == 1 and missed.f1 == 0.0 and np.isnan(missed.precision)
