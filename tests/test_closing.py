"""Mode "closed" (fuzzynav.estimator.closing): the online estimate with each moving segment
closed on the stop it arrives at. A hand-made segment whose drifts the closure must remove
exactly; the same rows whatever the chunking; closer to the truth than online; a segment
longer than the hold, or one no stop ends, given out as online; a run read in parts equal to
the run read whole."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzynav.estimator import EstimatorSettings, estimate
from fuzzynav.estimator.closing import CLOSED, StopCloser
from fuzzynav.estimator.compiled import OnlineSettings
from fuzzynav.pipeline import run
from fuzzynav.readers import canonical
from fuzzynav.scoring import robustness
from fuzzynav.sim import SimulationSettings, simulate
from onlinerows import assert_chunking_changes_nothing, assert_same_rows, rows_of

G = 9.80665
RATE = 100.0


def _online_rows(t, fx, moving, pitch, yaw):
    """The rows the online pass would give out for a car on level road heading north with
    specific force ``fx`` (m/s²), stopped where ``moving`` is False, reading ``pitch`` and
    ``yaw`` (rad): eq. 7 clamped at 0, held at 0 at rest, eq. 8-9 on it. Returns the rows, the
    force and the rates."""
    dt = np.diff(t)
    accel = fx - G * np.sin(pitch)
    speed = np.zeros_like(t)
    for k in range(1, t.size):
        speed[k] = max(0.0, speed[k - 1] + 0.5 * (accel[k] + accel[k - 1]) * dt[k - 1])
        speed[k] = speed[k] if moving[k] else 0.0
    ground = speed * np.cos(pitch)
    n_rate, e_rate = ground * np.cos(yaw), ground * np.sin(yaw)
    north = np.concatenate([[0.0], np.cumsum(0.5 * (n_rate[1:] + n_rate[:-1]) * dt)])
    east = np.concatenate([[0.0], np.cumsum(0.5 * (e_rate[1:] + e_rate[:-1]) * dt)])
    start = t[np.argmax(moving)] - dt[0]
    sigma = np.where(moving, 1e-3 * np.sqrt(np.maximum(t - start, 0.0)), 0.0)
    rows = pd.DataFrame(
        {
            "t": t, "roll": 0.0, "pitch": pitch, "yaw": yaw, "speed": speed, "north": north,
            "east": east, "rating": 0.5, "moving": moving.astype(np.int8),
            "quality": np.zeros(t.size, np.int16), "heading_sigma": sigma,
        }
    )  # fmt: skip
    acc = np.column_stack([fx, np.zeros_like(t), np.full_like(t, -G)])
    return rows, acc, np.zeros((t.size, 3))


def _closed_by(closer: StopCloser, rows: pd.DataFrame, acc, gyr, chunk: int | None = None):
    """``rows`` pushed through ``closer`` in chunks of ``chunk`` rows (all at once if None),
    then finished: the rows given out, the closer, and how many finish() gave."""
    columns = {name: rows[name].to_numpy() for name in rows.columns}
    size = len(rows) if chunk is None else chunk
    parts = [
        closer.push(
            {name: column[a : a + size] for name, column in columns.items()},
            acc[a : a + size],
            gyr[a : a + size],
        )
        for a in range(0, len(rows), size)
    ]
    pushed = parts.pop()
    last = closer.finish(pushed)
    given = pd.concat([*(pd.DataFrame(part) for part in parts), pd.DataFrame(last)])
    return given.reset_index(drop=True), closer, len(last["t"]) - len(pushed["t"])


def _distance(t, speed):
    return np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])


def _segment_rows(drift_pitch: float, drift_yaw: float, duration: float = 60.0):
    """A car at rest 2 s, then accelerating and braking (f_x = A sin 2πτ/T, the speed
    (A T/2π)(1 − cos 2πτ/T) back to zero at T), then at rest 8 s; online, its pitch and yaw
    drift (rad/s) from the stop. Returns the rows, force, rates and the truth."""
    dt = 1.0 / RATE
    t = np.arange(0.0, 2.0 + duration + 8.0 + dt / 2, dt)
    tau = np.clip(t - 2.0, 0.0, duration)
    moving = (t > 2.0 + dt / 2) & (t < 2.0 + duration - dt / 2)
    amplitude = 1.5
    fx = np.where(moving, amplitude * np.sin(2 * np.pi * tau / duration), 0.0)
    speed = np.where(moving, amplitude * duration / (2 * np.pi), 0.0) * (
        1 - np.cos(2 * np.pi * tau / duration)
    )
    pitch = np.where(moving, drift_pitch * tau, 0.0)  # the stops' accelerometer pitch: level
    yaw = np.where(moving, drift_yaw * tau, 0.0)  # the arrival stop's magnetometer: north
    rows, acc, gyr = _online_rows(t, fx, moving, pitch, yaw)
    return rows, acc, gyr, {"speed": speed, "north": _distance(t, speed)}


@pytest.mark.parametrize("chunk", [None, 3, 37])
def test_a_segment_s_pitch_and_yaw_drifts_are_removed_on_the_stop_it_arrives_at(chunk):
    """Pitch drifting 0.01 °/s and yaw 0.05 °/s over a 60-s segment: the online speed falls to
    the clamp at 0 before the arrival and the heading is 3° off there. Closed, pitch and heading
    come back to the truth's within 1e-4 rad, the speed within 2 mm/s, the track within 0.05 m,
    and the rows after the stop are moved with the track."""
    rows, acc, gyr, truth = _segment_rows(math.radians(0.01), math.radians(0.05))
    moving = rows["moving"].to_numpy() == 1
    closer = StopCloser(EstimatorSettings(), RATE)
    closed, closer, last = _closed_by(closer, rows, acc, gyr, chunk)
    assert last == 0  # all given out once the stop's first 5 s had come
    assert len(closed) == len(rows)
    assert closer.closed == 1 and not closer.released
    np.testing.assert_allclose(closed["pitch"], 0.0, atol=1e-4)
    np.testing.assert_allclose(closed["yaw"], 0.0, atol=1e-4)
    np.testing.assert_allclose(closed["speed"], truth["speed"], atol=2e-3)
    np.testing.assert_allclose(closed["north"], truth["north"], atol=0.05)
    np.testing.assert_allclose(closed["east"], 0.0, atol=0.05)
    assert (closed["quality"][moving] & CLOSED).all()
    assert not (closed["quality"][~moving] & CLOSED).any()
    # the heading σ of a bridge: zero at both ends, below the online σ between
    sigma = closed["heading_sigma"].to_numpy()[moving]
    assert (sigma <= rows["heading_sigma"].to_numpy()[moving] + 1e-15).all()
    assert sigma[-1] < 0.1 * rows["heading_sigma"].to_numpy()[moving][-1]
    # online, the pitch drift's −g β τ²/2 (3.1 m/s at the arrival) held the speed at 0 by the end
    assert np.abs(rows["speed"] - truth["speed"]).max() > 1.0
    assert rows["speed"].to_numpy()[moving][-1] == 0.0


def test_a_stop_declared_while_the_car_still_brakes_keeps_its_speed_to_rest():
    """Rest 2 s, +1 m/s² for 10 s, −1 m/s² for 10 s to rest at 22 s, rest 8 s, and a stop
    declared at 20 s while the car still does 2 m/s. Closed, the segment keeps the truth's
    speed (within 1 cm/s: nothing to correct), the stop's first 2 s brake from 2 m/s to rest and
    are marked closed, and the track reaches the truth's 100 m, not online's 98 m."""
    dt = 1.0 / RATE
    t = np.arange(0.0, 30.0 + dt / 2, dt)
    accel = np.where((t > 2.0) & (t <= 12.0), 1.0, 0.0) - np.where(
        (t > 12.0) & (t <= 22.0), 1.0, 0.0
    )
    truth = np.clip(_distance(t, accel), 0.0, None)  # the speed: ∫ accel
    moving = (t > 2.0 + dt / 2) & (t < 20.0 - dt / 2)
    rows, acc, gyr = _online_rows(t, accel, moving, np.zeros_like(t), np.zeros_like(t))
    closed, *_ = _closed_by(StopCloser(EstimatorSettings(), RATE), rows, acc, gyr)
    assert len(closed) == len(rows)
    np.testing.assert_allclose(closed["speed"], truth, atol=0.01)
    braking = (t >= 20.0 - dt / 2) & (t < 22.0 - dt / 2)
    assert (closed["quality"][braking] & CLOSED).all()
    assert closed["moving"][braking].eq(0).all()  # still the detector's stop
    assert rows["north"].iloc[-1] == pytest.approx(98.0, abs=0.05)
    assert closed["north"].iloc[-1] == pytest.approx(100.0, abs=0.05)


def test_a_closure_the_clamp_breaks_keeps_the_online_pitch_and_speed():
    """A segment whose eq. 7 falls to −20 m/s in 20 s and comes back to 0 at the stop: unclamped
    nothing is left to close, but clamped at 0 (held at 0, then rising to 20 m/s) it arrives at
    20 m/s. The closure misses the arrival's speed and is refused: pitch and speed stay online's,
    the heading is still closed, and the note says so."""
    dt = 1.0 / RATE
    t = np.arange(0.0, 70.0 + dt / 2, dt)
    moving = (t > 2.0 + dt / 2) & (t < 62.0 - dt / 2)
    accel = np.where(moving & (t <= 22.0), -1.0, 0.0) + np.where((t > 22.0) & (t <= 42.0), 1.0, 0.0)
    yaw = np.where(moving, math.radians(0.05) * np.clip(t - 2.0, 0.0, None), 0.0)
    rows, acc, gyr = _online_rows(t, accel, moving, np.zeros_like(t), yaw)
    closed, closer, _ = _closed_by(StopCloser(EstimatorSettings(), RATE), rows, acc, gyr)
    assert closer.closed == 1 and closer.refused == 1
    np.testing.assert_array_equal(closed["pitch"], rows["pitch"])
    np.testing.assert_array_equal(closed["speed"], rows["speed"])
    np.testing.assert_allclose(closed["yaw"], 0.0, atol=1e-4)  # the heading bridge still holds
    assert "the pitch and speed of 1 of them kept as online" in closer.describe()


def test_a_segment_longer_than_the_hold_is_given_out_unclosed():
    rows, acc, gyr, _ = _segment_rows(math.radians(0.01), math.radians(0.05))
    settings = EstimatorSettings(online=OnlineSettings(closing_hold_s=30.0))
    closed, closer, _ = _closed_by(StopCloser(settings, RATE), rows, acc, gyr)
    pd.testing.assert_frame_equal(closed, rows)
    assert closer.released == 1 and closer.closed == 0
    assert "1 longer than 30 s given out unclosed" in closer.describe()


def test_the_last_segment_no_stop_ends_is_given_out_as_online():
    rows, acc, gyr, _ = _segment_rows(math.radians(0.01), math.radians(0.05))
    cut = int(61.0 * RATE)  # inside the segment, 1 s before its stop
    closer = StopCloser(EstimatorSettings(), RATE)
    closed, closer, last = _closed_by(closer, rows.iloc[:cut], acc[:cut], gyr[:cut])
    assert last == (rows["moving"].iloc[:cut] == 1).sum()  # the segment waited for finish()
    pd.testing.assert_frame_equal(closed, rows.iloc[:cut])
    assert closer.open_end and "which no stop ends" in closer.describe()


@pytest.fixture(scope="module")
def drive():
    """The paper's drive, 355 s at 20 Hz: six stops, turns of 90° and 180°."""
    return simulate("paper", SimulationSettings(seed=3, sensor_seed=0))


def _closed(log, cuts) -> pd.DataFrame:
    return rows_of(log, cuts, closing=True)


@pytest.fixture(scope="module")
def whole(drive) -> pd.DataFrame:
    return _closed(drive.log, [])


@pytest.mark.parametrize("size", [1, 7, 100, 10_000])
def test_closed_rows_do_not_depend_on_the_chunking(drive, whole, size):
    # every sample on its own over the first 90 s: the first stop, the drive, 10 s of the second
    assert_chunking_changes_nothing(drive.log, whole, size, single_s=90.0, closing=True)


@settings(max_examples=6, deadline=None)
@given(st.lists(st.integers(min_value=1, max_value=7095), max_size=12, unique=True))
def test_closed_random_splits_equal_whole(drive, whole, cuts):
    assert_same_rows(_closed(drive.log, sorted(cuts)), whole)


def test_closed_is_online_with_its_segments_closed(drive, whole):
    """The stop rows and the baseline are online's (the stops' positions moved with the track,
    the speed of a stop's first rows where the vehicle was still braking); every segment
    between two stops is closed."""
    online = rows_of(drive.log, [])
    stopped = online["moving"].to_numpy() == 0
    same = [c for c in online.columns if c.startswith("baseline")]
    assert_same_rows(whole[same], online[same])
    for name in ("roll", "pitch", "yaw"):
        np.testing.assert_array_equal(whole[name][stopped], online[name][stopped])
    braking = stopped & (whole["quality"].to_numpy() & CLOSED > 0)
    assert (whole["speed"][stopped & ~braking] == 0.0).all()
    assert braking.sum() < 0.05 * stopped.sum()  # a few of a stop's first rows at most
    first_move = int(np.argmax(~stopped))
    last_stop = len(stopped) - 1 - int(np.argmax(stopped[::-1]))
    between = ~stopped & (np.arange(len(stopped)) > first_move - 1)
    between &= np.arange(len(stopped)) < last_stop
    assert (whole["quality"][between] & CLOSED).all()


@pytest.mark.parametrize(
    ("scenario", "vehicle", "grade", "rate"),
    [("urban", "sedan", "mt9", 100.0), ("garage", "van", "mt9", 50.0)],
)
def test_closed_speed_beats_online_and_keeps_its_tilt(scenario, vehicle, grade, rate):
    """Against the simulated truth (seed 3, no calibration), the closed speed RMS is less than
    half the online one, and the tilt no worse than online's by more than 0.1°. The garage's
    spiral ramps are where the closure alone bent the pitch (robustness matrix, garage/van/mt9
    seeds 1-5: 2.27° against online's 1.70°) before the circle levelling. Measured with it:
    urban 0.38 m/s and 1.47° against online's 2.60 m/s and 3.50°; garage 0.44 m/s and 1.44°
    against 5.68 m/s and 1.70° (smoothed: 0.30 m/s, 1.20°; 0.41 m/s, 1.31°)."""
    drive = simulate(
        scenario, SimulationSettings(seed=3, vehicle=vehicle, grade=grade, rate_hz=rate)
    )
    scores = {}
    for mode in ("online", "closed"):
        result = estimate(drive.log, mode=mode)
        scores[mode] = robustness(result.estimates, result.baseline, drive.truth)
    online, closed = scores["online"], scores["closed"]
    assert closed.speed_rms < 0.5 * online.speed_rms
    tilt = max(closed.pitch_max_deg, closed.roll_max_deg)
    assert tilt <= max(online.pitch_max_deg, online.roll_max_deg) + 0.1


@pytest.fixture(scope="module")
def drive_dir(urban_log_dir):
    """A simulated urban drive at 50 Hz with its truth, as a canonical log on disk."""
    return urban_log_dir


def test_run_mode_closed_reads_a_canonical_log_in_parts_as_it_would_whole(
    drive_dir, tmp_path, monkeypatch
):
    """`fuzzynav run --mode closed` on a canonical log, read in parts of 997 rows: the same
    tables byte for byte as the run with the log read whole; its estimates closed (quality bit
    2048 on most moving rows), what was closed in metrics.json and in the report."""
    from fuzzynav.cli import main

    whole_dir, out = tmp_path / "whole", tmp_path / "out"
    whole_dir.mkdir()
    expected = run(drive_dir, mode="closed")
    assert not expected.streamed
    expected.write(whole_dir, report=False)
    monkeypatch.setattr(canonical, "PART_ROWS", 997)
    assert main(["-q", "run", "--mode", "closed", str(drive_dir), "--out", str(out)]) == 0
    for name in ("estimates.csv", "baseline.csv", "stops.csv", "diagnostics.csv"):
        assert (out / name).read_bytes() == (whole_dir / name).read_bytes(), name
    estimates = pd.read_csv(out / "estimates.csv")
    moving = estimates["moving"] == 1
    assert ((estimates["quality"][moving] & CLOSED) > 0).mean() > 0.9
    closing = json.loads((out / "metrics.json").read_text())["integrity"]["closing"]
    assert closing["segments_closed"] >= 9 and closing["closed_s"] > 0.9 * moving.sum() / 50.0
    assert "closed on the stop they arrived at" in (out / "report.html").read_text()
