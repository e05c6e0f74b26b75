"""The online estimator: the same rows whatever the chunking, final after the declared latency,
close to the truth of a simulated drive, and one-line errors for bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator import EstimatorSettings, estimate
from fuzzynav.estimator.compiled import OnlineSettings, required_latency_s
from fuzzynav.estimator.online import ONLINE_COLUMNS, OnlineEstimator, _initial_rest_bias
from fuzzynav.sim import SimulationSettings, simulate
from onlinerows import assert_chunking_changes_nothing, assert_same_rows, fed, rows_of


@pytest.fixture(scope="module")
def drive():
    """The paper's drive, 355 s at 20 Hz: six stops, turns of 90° and 180°."""
    return simulate("paper", SimulationSettings(seed=3, sensor_seed=0))


@pytest.fixture(scope="module")
def whole(drive) -> pd.DataFrame:
    return rows_of(drive.log, [])


@pytest.mark.parametrize("size", [1, 7, 100, 10_000])
def test_chunked_equals_whole(drive, whole, size):
    # every sample on its own over the first 120 s: the first two stops and the drive between
    assert_chunking_changes_nothing(drive.log, whole, size, single_s=120.0)


@settings(max_examples=8, deadline=None)
@given(st.lists(st.integers(min_value=1, max_value=7095), max_size=12, unique=True))
def test_random_splits_equal_whole(drive, whole, cuts):
    assert_same_rows(rows_of(drive.log, sorted(cuts)), whole)


@pytest.mark.parametrize("size", [7, 1_000])
def test_a_crawl_s_stops_are_the_same_whatever_the_chunking(size):
    """Creep, seed 4, the sedan, where candidates are judged again from their quiet part (reason
    9): chunked as one call, to 1e-9, and with the same stops table."""
    log = simulate(
        "creep", SimulationSettings(seed=4, vehicle="sedan", grade="mt9", rate_hz=100.0)
    ).log.between(0.0, 120.0)
    whole, stops = fed(log, [], starts_at_rest=True)
    assert stops["rejected_because"].str.contains("judged again from where").any()
    chunked, chunked_stops = fed(log, list(range(size, len(log), size)), starts_at_rest=True)
    assert_same_rows(chunked, whole)
    pd.testing.assert_frame_equal(chunked_stops, stops)


def test_rows_are_final_after_the_latency(drive, whole):
    """After feeding m samples, the rows returned are those of samples 0..m-1-L, and they are
    the whole run's: no row depends on samples more than L after it."""
    log = drive.log
    est = OnlineEstimator(metadata=log.metadata, baseline=True)
    latency = round(est.latency_s * log.metadata.rate_hz)
    assert est.latency_s == pytest.approx(8.0, abs=0.06)
    got = 0
    for m in (1, latency, latency + 1, 1000, 3333, 5000, len(log)):
        rows = est.update(log.t[got:m], log.acc[got:m], log.gyr[got:m], log.mag[got:m])
        done = max(m - latency, 0)
        assert est.samples_seen == m
        assert len(rows) == done - max(got - latency, 0)
        assert_same_rows(
            rows.reset_index(drop=True),
            whole.iloc[max(got - latency, 0) : done].reset_index(drop=True),
        )
        got = m


def test_online_close_to_truth(drive, whole):
    """Against the simulated truth: every stop found, none false, the fused heading and speed
    far better than the gyro-only baseline (mt9 grade, no calibration: heading from the gyros)."""
    truth = drive.truth
    stopped = truth["moving"].to_numpy() == 0
    agree = np.mean((whole["moving"].to_numpy() == 0) == stopped)
    assert agree > 0.98
    heading = np.degrees(np.angle(np.exp(1j * (whole["yaw"] - truth["yaw"]))))
    baseline = np.degrees(np.angle(np.exp(1j * (whole["baseline_yaw"] - truth["yaw"]))))
    # the initial heading is 0 here, the truth's is not: compare the change since the start
    drift = heading - heading[0]
    assert np.sqrt(np.mean(drift**2)) < 3.0
    assert np.sqrt(np.mean((baseline - baseline[0]) ** 2)) > 10.0
    speed = whole["speed"] - truth["speed"]
    assert np.sqrt(np.mean(speed**2)) < 1.5
    assert np.abs(np.degrees(whole["pitch"] - truth["pitch"])).max() < 3.0


def test_stops_table(drive):
    est = OnlineEstimator(metadata=drive.log.metadata)
    est.update(drive.log.t, drive.log.acc, drive.log.gyr)
    est.finish()
    stops = est.stops
    assert list(stops.columns[:5]) == ["t_start", "t_end", "duration", "rejected_because", "used"]
    used = stops[stops["used"]]
    assert len(used) == 6  # the paper drive's six stops
    assert (used["duration"] > 5.0).all()
    assert used["rate_used"].all()


@pytest.mark.parametrize(("into_stop_s", "accepted"), [(0.3, False), (2.5, True)])
def test_a_stop_the_log_s_end_cuts_short_is_judged_on_its_length(drive, into_stop_s, accepted):
    """A candidate that the log's end cuts shorter than ``static.min_stop_s`` is too short to
    judge, as is one that ends that soon: refused (the husky bag's last 0.27 s, while the robot
    drove, had read as an accepted stop). One cut 2.5 s into the stop, at 80.4 s, is a stop."""
    log = drive.log.between(0.0, 80.4 + into_stop_s)
    est = OnlineEstimator(metadata=log.metadata)
    rows = pd.concat([est.update(log.t, log.acc, log.gyr, log.mag), est.finish()])
    last = est.stops.iloc[-1]
    assert last["t_end"] == pytest.approx(log.t[-1]) and last["t_start"] > 79.0
    assert bool(last["used"]) is accepted
    assert bool(rows["moving"].iloc[-1] == 0) is accepted
    if not accepted:
        assert last["rejected_because"] == "shorter than static.min_stop_s"


def test_estimate_online_mode(drive):
    result = estimate(drive.log, mode="online")
    assert list(result.estimates.columns) == list(ONLINE_COLUMNS)
    assert len(result.estimates) == len(drive.log) == len(result.baseline)
    assert any("online" in note for note in result.notes)
    with pytest.raises(FuzzynavError, match="mode = 'later'"):
        estimate(drive.log, mode="later")


def test_frame_input_matches_arrays(drive, whole):
    log = drive.log
    est = OnlineEstimator(metadata=log.metadata, baseline=True)
    rows = pd.concat([est.update(log.imu), est.finish()], ignore_index=True)
    assert_same_rows(rows, whole)


@pytest.mark.parametrize(
    ("feed", "message"),
    [
        (lambda e, t, a, g: e.update(t[::-1], a, g), "does not increase"),
        (lambda e, t, a, g: e.update(np.r_[t[:5], t[4:9]], a[:10], g[:10]), "does not increase"),
        (lambda e, t, a, g: e.update(t[:10], a[:9], g[:10]), r"acc has shape \(9, 3\)"),
        (lambda e, t, a, g: e.update(t[:10], a[:10], None), "needs acc and gyr"),
        (
            lambda e, t, a, g: e.update(
                t[:10], np.where(np.arange(10)[:, None] == 4, np.nan, a[:10]), g[:10]
            ),
            "acc at sample 4 is not finite",
        ),
        (lambda e, t, a, g: e.update(np.r_[t[:5], t[5:10] + 3.0], a[:10], g[:10]), "a gap of"),
        (lambda e, t, a, g: e.update(pd.DataFrame({"t": t[:3]})), "lacks acc_x"),
    ],
)
def test_bad_input_is_one_line(drive, feed, message):
    log = drive.log
    est = OnlineEstimator(metadata=log.metadata)
    with pytest.raises(FuzzynavError, match=message) as error:
        feed(est, log.t, log.acc, log.gyr)
    assert "\n" not in str(error.value)


def test_samples_must_follow_the_last_call(drive):
    log = drive.log
    est = OnlineEstimator(metadata=log.metadata)
    est.update(log.t[:10], log.acc[:10], log.gyr[:10])
    with pytest.raises(FuzzynavError, match="sample 10 does not increase"):
        est.update(log.t[5:10], log.acc[5:10], log.gyr[5:10])


def test_update_after_finish(drive):
    est = OnlineEstimator(metadata=drive.log.metadata)
    est.finish()
    assert len(est.finish()) == 0
    with pytest.raises(FuzzynavError, match="after finish"):
        est.update(drive.log.t[:3], drive.log.acc[:3], drive.log.gyr[:3])


def test_latency_must_hold_the_rules():
    needed = required_latency_s(EstimatorSettings())
    assert needed == pytest.approx(7.5)
    short = EstimatorSettings(online=OnlineSettings(latency_s=5.0))
    with pytest.raises(FuzzynavError, match=r"latency_s = 5: must be at least 7.5 s"):
        OnlineEstimator(short, rate_hz=20.0)
    with pytest.raises(FuzzynavError, match="rate_hz"):
        OnlineEstimator(rate_hz=math.nan)
    with pytest.raises(FuzzynavError, match="needs rate_hz"):
        OnlineEstimator()


def test_at_rate_windows():
    at = EstimatorSettings().at_rate(100.0)
    assert (at.latency, at.jerk_lag, at.window, at.forward_lag) == (800, 10, 100, 50)
    assert at.latency_s == pytest.approx(8.0)
    assert at.ring & (at.ring - 1) == 0  # a power of two: its indices are masks
    assert at.ring >= at.latency + at.fix_window + 2 * at.fix_smoothing + at.trim_end
    assert at.ring >= at.latency + at.turn_margin + 2 + at.trim_end


def _online_stops(scenario: str, vehicle: str, grade: str, seed: int, rate: float, **kwargs):
    drive = simulate(
        scenario, SimulationSettings(seed=seed, vehicle=vehicle, grade=grade, rate_hz=rate)
    )
    result = estimate(drive.log, mode="online", **kwargs)
    stopped = result.estimates["moving"].to_numpy() == 0
    return drive, result, stopped


def test_a_quiet_vehicle_moving_off_ends_its_stop():
    """The sedan at 100 Hz is quiet: until its breakpoints adapt, Table 2 reads its first 24 s of
    driving as the stop it began in. The stop ends where its forward force leaves the rest."""
    drive, result, stopped = _online_stops("paper", "sedan", "mt9", 1, 100.0)
    t, truth = drive.truth["t"].to_numpy(), drive.truth["moving"].to_numpy() == 0
    first_move = t[np.argmax(~truth)]  # 30 s
    assert stopped[t < first_move - 0.5].all()
    assert not stopped[(t > first_move + 1.0) & (t < first_move + 40.0)].any()
    assert "the vehicle moved" in result.stops["rejected_because"].iloc[1]


def test_a_log_known_to_start_at_rest_finds_a_rough_idle():
    """The van's idle reads Medium before any motion has scaled Table 1; its reference shows it
    at rest at the first sample, so the log's first samples are a candidate anyway."""
    drive, _, stopped = _online_stops("paper", "van", "tactical", 2, 50.0)
    t, log = drive.truth["t"].to_numpy(), drive.log
    assert stopped[(t > 0.5) & (t < 29.0)].mean() > 0.95
    est = OnlineEstimator(metadata=log.metadata)  # not told it starts at rest
    rows = pd.concat([est.update(log.t, log.acc, log.gyr), est.finish()])
    assert (rows["moving"].to_numpy()[(t > 0.5) & (t < 29.0)] == 0).mean() < 0.5


def test_a_stop_before_a_spin_in_place_is_judged_on_its_stillness():
    """The robot stops for 3 s and then turns in place: the candidate is judged on the stop, not
    on the spin after it (which read as 'rotating' for the whole candidate)."""
    drive, _, stopped = _online_stops("robot", "robot", "tactical", 1, 100.0)
    t = drive.truth["t"].to_numpy()
    assert stopped[(t > 45.7) & (t < 47.7)].all()  # the true stop: 45.2-48.2 s


def test_a_stop_that_ends_in_a_crawl_keeps_its_onset():
    """Creep, seed 1: the sedan stops for 4 s at 243.9 s and crawls away. Its onset is settled on
    the median force to the stop's end, not on a 1-s mean that the crawl-away had entered (which
    moved the onset 2.6 s forward and left the stop shorter than ``static.min_stop_s``)."""
    drive, _, stopped = _online_stops("creep", "sedan", "tactical", 1, 100.0)
    t = drive.truth["t"].to_numpy()
    assert stopped[(t > 244.8) & (t < 247.0)].all()


def test_a_stop_in_crawling_traffic_is_judged_on_its_quiet_part():
    """Creep, seed 4, the sedan: it crawls, stops for 3 s at 51 s and crawls on. The candidate
    Table 2 makes of all three shakes more than the log's stops over its first 8 s; it is judged
    again from where it shakes like them, on that part alone. (It was refused, and the speed
    then erred by up to 10 m/s over the 45 s to the next stop.)"""
    drive, result, stopped = _online_stops("creep", "sedan", "mt9", 4, 100.0)
    t = drive.truth["t"].to_numpy()
    assert stopped[(t > 51.5) & (t < 53.5)].all()  # the true stop: 51.0-54.0 s
    assert not stopped[(t > 40.0) & (t < 50.5)].any()
    again = result.stops["rejected_because"].str.contains("judged again from where")
    assert again.any()
    speed = result.estimates["speed"].to_numpy() - drive.truth["speed"].to_numpy()
    assert np.abs(speed[(t > 54.0) & (t < 98.0)]).max() < 3.0


@pytest.mark.parametrize(
    ("scenario", "vehicle", "seed", "rate", "window"),
    [
        # a crawl's candidate refused, then judged anew where the force was steady: steady
        # braking at 1 m/s² from 2.75 m/s, 3.0 s before the sedan was still (at 97.64 s)
        ("creep", "sedan", 6, 100.0, (93.0, 99.0)),
        # a jolt 1.3 s into the braking (2.2 m/s²) had ended the stop's settling, and the onset
        # stayed 2 s before the van was still (at 265.14 s), at 3.8 m/s
        ("urban", "van", 3, 50.0, (262.0, 266.0)),
    ],
)
def test_a_stop_begins_where_the_braking_ends(scenario, vehicle, seed, rate, window):
    """No stop begins while the vehicle still rolls at 0.3 m/s or more, and through the braking
    the online speed follows it (it went to 0 at the early onset: an error of up to 3.8 m/s)."""
    drive, result, stopped = _online_stops(scenario, vehicle, "tactical", seed, rate)
    t, v = drive.truth["t"].to_numpy(), drive.truth["speed"].to_numpy()
    onsets = np.flatnonzero(np.diff(stopped.astype(int)) == 1) + 1
    assert onsets.size >= 5 and (v[onsets] < 0.3).all()
    braking = (t > window[0]) & (t < window[1]) & (v > 0.01)
    assert not stopped[braking & (v > 0.3)].any()
    assert np.abs(result.estimates["speed"].to_numpy() - v)[braking].max() < 0.6


def test_a_van_s_idle_shake_does_not_tilt_its_stops():
    """Roundabout, seed 4: the van's 3-Hz idle shake moves the median of single force samples by
    0.1° of pitch over an 8-s look; the median of the stop's 1-s mean forces is its mean's
    (the batch's), within 0.03°."""
    drive, result, _ = _online_stops("roundabout", "van", "mt9", 4, 50.0)
    first = result.stops.iloc[0]
    span = (drive.log.t >= first["t_start"]) & (drive.log.t <= first["t_end"] - 0.5)
    fx, fy, fz = drive.log.acc[span].mean(axis=0)
    pitch = np.arctan2(fx, np.hypot(fy, fz))
    assert abs(np.degrees(first["pitch"] - pitch)) < 0.03


def test_a_rough_idle_the_reference_shows_at_rest_is_a_stop():
    """Garage, seed 2, the van at 100 Hz: its diesel idle scatters its gyros by 0.0068 rad/s
    (median), above ``stop_checks.max_rate_scatter`` while no motion has yet scaled the limit.
    Its reference is at rest at the first sample, the evidence that check stands in for."""
    drive, result, stopped = _online_stops("garage", "van", "tactical", 2, 100.0)
    t = drive.truth["t"].to_numpy()
    assert result.stops["used"].iloc[0]
    assert stopped[(t > 1.0) & (t < 14.0)].all()  # the true stop: 0-15 s


def test_online_rows_are_the_table_pandas_would_build(monkeypatch) -> None:
    """``update``'s rows come from pandas' constructor from column arrays, unchecked (most of
    a small chunk's cost was the checked one): the same table as ``pd.DataFrame``, strided
    column views and ints included, and the public constructor where pandas lacks it."""
    from fuzzynav.estimator import frames

    block = np.arange(60.0).reshape(20, 3)
    columns = {"t": block[:, 0], "roll": block[:, 1], "moving": block[:, 2].astype(np.int8)}
    expected = pd.DataFrame(columns)
    pd.testing.assert_frame_equal(frames.column_table(columns), expected)
    monkeypatch.setattr(frames, "_FROM_ARRAYS", None)
    pd.testing.assert_frame_equal(frames.column_table(columns), expected)


def test_the_kernels_small_numerics_are_numpys() -> None:
    """The online kernel's own median, standard deviation and 3 × 3 inverse (numba compiles
    numpy's for seconds each) give numpy's: the median exactly for odd and even lengths, ties
    and a length past the Shell sort's largest gap (sorting its scratch input in place); the
    inverse to 1e-12 of a normal matrix's, and NaN for a singular one."""
    from fuzzynav.estimator._online import _inverse3, _sample_median, _std

    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 10, 11, 800, 801, 9000):
        x = rng.normal(size=n)
        scratch = x.copy()
        assert _sample_median(scratch) == np.median(x)
        np.testing.assert_array_equal(scratch, np.sort(x))
        tied = np.round(x, 1)
        assert _sample_median(tied.copy()) == np.median(tied)
        assert _std(x, 0, n) == pytest.approx(np.std(x), rel=1e-12)
    assert np.isnan(_sample_median(np.empty(0)))
    x = rng.normal(size=50)
    assert _std(x, 1, 49) == pytest.approx(np.std(x[1:49]), rel=1e-12)
    for _ in range(100):
        design = np.column_stack([rng.normal(size=400), rng.normal(size=400), np.ones(400)])
        normal = design.T @ design
        inverse = np.empty((3, 3))
        _inverse3(normal, inverse)
        np.testing.assert_allclose(inverse, np.linalg.inv(normal), rtol=1e-12)
    singular = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [3.0, 6.0, 9.0]])
    _inverse3(singular, inverse)
    assert np.isnan(inverse).all()


def test_the_kernels_wrap_is_wrap_angles_bit_for_bit() -> None:
    """The online output's yaw is wrapped in the kernel; it must equal ``wrap_angle`` exactly,
    within a turn of π, many turns away, and on the multiples of π."""
    from fuzzynav.estimator._online import _wrap
    from fuzzynav.rotations import wrap_angle

    rng = np.random.default_rng(12)
    angles = np.concatenate(
        [
            rng.uniform(-4.0 * np.pi, 4.0 * np.pi, 20_000),
            rng.uniform(-1e4, 1e4, 2000),
            np.arange(-9, 10) * np.pi,
            np.nextafter(np.arange(-9, 10) * np.pi, np.inf),
            [0.0, -0.0, 3 * np.pi, -3 * np.pi, 1e-300],
        ]
    )
    ours = np.array([_wrap(a) for a in angles])
    expected = wrap_angle(angles)
    assert np.array_equal(ours, expected) and np.array_equal(np.signbit(ours), np.signbit(expected))


def test_the_kernel_has_one_signature_for_writable_and_read_only_input() -> None:
    """Writable arrays (a user's) and read-only ones (a SensorLog's) reach the kernel as the
    same type, so a first run compiles it once (each signature is a compilation of seconds)."""
    from fuzzynav.estimator import _online as core

    drive = simulate("paper", SimulationSettings(rate_hz=20.0, seed=3)).log
    t, acc, gyr = drive.t[:400], drive.acc[:400], drive.gyr[:400]
    assert not t.flags.writeable
    for arrays in ((t, acc, gyr), (t.copy(), acc.copy(), gyr.copy())):
        est = OnlineEstimator(rate_hz=20.0)
        est.update(*arrays)
        est.finish()
    assert len(core.advance.signatures) == 1


def test_the_kernels_anchored_sines_are_libms_to_an_ulp_or_two() -> None:
    """The kernel's attitude sines and cosines (``_sin_cos``) come from an anchor moved by a
    Taylor series: along walks of attitude-sized steps (1e-4 to 5e-3 rad, the anchor renewed
    beyond 1/64 rad), after jumps, from no anchor at all and from any anchor within reach, they
    are within 4.5e-16 (two ulps near 1) of np.sin and np.cos, and the anchor is taken anew
    only beyond ``ANCHOR_REACH``."""
    from fuzzynav.estimator._online import ANCHOR_REACH, _sin_cos

    rng = np.random.default_rng(21)
    anchor = np.full(3, np.nan)
    worst = 0.0
    renewed = {}
    for scale in (1e-4, 1e-3, 5e-3):
        renewed[scale] = 0
        angles = np.cumsum(rng.normal(0.0, scale, 20_000)) + rng.uniform(-3.0, 3.0)
        for x in np.concatenate([angles, rng.uniform(-40.0, 40.0, 200)]):
            before = anchor[0]
            s, c = _sin_cos(anchor, 0, x)
            worst = max(worst, abs(s - np.sin(x)), abs(c - np.cos(x)))
            if anchor[0] != before:
                renewed[scale] += 1
                assert not abs(x - before) <= ANCHOR_REACH and anchor[0] == x
    assert worst <= 4.5e-16
    # a walk of 1e-3 rad per sample (6 °/s at 100 Hz) leaves a 1/64-rad band about every
    # (0.0156 / 0.001)² = 245 samples: some 80 renewals in 20,000, besides the 200 jumps
    assert renewed[1e-3] < 200 + 200 and renewed[1e-4] < 200 + 20
    for d in np.linspace(-ANCHOR_REACH, ANCHOR_REACH, 101):  # any anchor within reach
        a = 0.7 + d
        anchor = np.array([a, np.sin(a), np.cos(a)])
        s, c = _sin_cos(anchor, 0, 0.7)
        assert abs(s - np.sin(0.7)) <= 4.5e-16 and abs(c - np.cos(0.7)) <= 4.5e-16


@pytest.fixture(scope="module")
def no_stop():
    """`cruise` with the paper's MEMS class at 20 Hz: 9 minutes and no stop, so no eq. 13 rate
    ever measures the gyros' drift (the gyros alone tilt 60° and more)."""
    drive = simulate("cruise", SimulationSettings(rate_hz=20.0, vehicle="compact", seed=1))
    return drive, rows_of(drive.log, [])


def _tilt_error_deg(rows: pd.DataFrame, truth: pd.DataFrame, prefix: str = "") -> np.ndarray:
    at = np.searchsorted(truth["t"].to_numpy(), rows["t"].to_numpy()).clip(0, len(truth) - 1)
    return np.degrees(
        np.abs(
            rows[[prefix + "roll", prefix + "pitch"]].to_numpy()
            - truth[["roll", "pitch"]].to_numpy()[at]
        )
    ).max(axis=1)


def test_a_drive_that_never_stops_has_its_tilt_levelled(no_stop):
    drive, rows = no_stop
    error = _tilt_error_deg(rows, drive.truth)
    t = rows["t"].to_numpy() - rows["t"].iloc[0]
    assert _tilt_error_deg(rows, drive.truth, "baseline_")[t >= 120.0].max() > 40.0
    # measured 1.9° (the pitch levelled at 95 s, once the drift outgrew what a speed change
    # could fake); 40°, held at the bound, before the levelling
    assert error[t >= 120.0].max() < 2.5
    levelled = (rows["quality"].to_numpy() & 32) > 0
    assert not levelled[t < 20.0].any() and levelled[t >= 20.0].all()  # the roll's from 20 s
    # the levelled tilt leaves the heading to the gyros: eq. 1-3 from the segment's start
    np.testing.assert_allclose(rows["yaw"], rows["baseline_yaw"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("size", [7, 1000])
def test_the_levelling_is_the_same_whatever_the_chunking(no_stop, size):
    drive, rows = no_stop
    assert_chunking_changes_nothing(drive.log, rows, size, single_s=0.0)


@pytest.mark.parametrize(
    ("scenario", "limit"),
    # measured 0.75° (mountain), 0.94° (cruise) and 1.33° (highway, after its first stop's
    # rates), the gyros' alone 0.9°, 0.95° and 1.25°
    [("mountain", 1.0), ("cruise", 1.0), ("highway", 1.5)],
)
def test_a_good_gyro_is_not_levelled_where_the_road_climbs_or_never_stops(scenario, limit):
    # `mountain`: minutes on +8 % and -9 % grades, whose pitch is in the accelerometers' too, so
    # it does not read as drift; on any of them, a tactical gyro's own drift (or what is left of
    # it once the highway's first stop rated it) never reaches a road's 5°
    drive = simulate(
        scenario, SimulationSettings(rate_hz=20.0, vehicle="compact", grade="tactical")
    )
    rows = rows_of(drive.log, [])
    assert not (rows["quality"].to_numpy() & 32).any()
    assert _tilt_error_deg(rows, drive.truth).max() < limit


def test_a_segment_that_outlives_its_stop_s_rate_has_its_pitch_levelled():
    """`highway`: the stop at its start rates the MEMS gyros' drift, then 10 minutes that no stop
    ends, over which their bias wanders from that rate. The pitch is levelled against f_x once
    its drift has left the stop's rate by more than a road and a speed change could show; before,
    the stop's rate held to the end and the pitch ran 25° off."""
    drive = simulate("highway", SimulationSettings(rate_hz=20.0, vehicle="compact", seed=5))
    rows = rows_of(drive.log, [])
    t = rows["t"].to_numpy()
    levelled = (rows["quality"].to_numpy() & 32) > 0
    assert levelled.any() and not levelled[t < 20.0 + 20.0].any()  # the stop ends at 20 s
    # measured 0.99° in the last 2 minutes (levelled from 243 s), the gyros' alone 23.2° at most
    error = _tilt_error_deg(rows, drive.truth)
    assert error[t > t[-1] - 120.0].max() < 1.5 and error.max() < 12.0


def test_the_levelling_waits_while_a_stop_is_coming():
    """urban/compact/mt9 seed 8 brakes from 13.9 m/s to a stop at the end of a 58-s segment: the
    braking, in f_x at the fit's edge, tilts the pitch's line by more than the speed bound allows
    for. With a memory of 30 s (so that a 58-s segment after a rated stop may be levelled) it
    is not levelled: a candidate stop has arrived within the latency."""
    drive = simulate("urban", SimulationSettings(rate_hz=20.0, vehicle="compact", seed=8))
    short = EstimatorSettings(online=OnlineSettings(level_memory_s=30.0))
    rows = rows_of(drive.log, [], settings=short)
    assert not (rows["quality"].to_numpy() & 32).any()
    # measured 2.04°; 8.6° with the pitch levelled into the braking (54 samples)
    assert _tilt_error_deg(rows, drive.truth).max() < 3.0


def test_a_creep_the_receiver_calls_rest_does_not_bias_the_start_heading():
    """The first course is carried back to the log's start with the yaw gyro's rate while the
    reference says the vehicle has not moved. A receiver's speed lags a creep (the real NUANCE
    car turned at 3.5 °/s through the last 3 s of its 18-s "rest"): a 5 °/s turn in the last 4 s
    of `paper`'s 30-s rest must not move that rate, as it moved the mean by 0.7 °/s."""
    log = simulate("paper", SimulationSettings(seed=1)).log
    ref = log.reference
    still_end = float(ref["t"][ref["speed"] >= 0.5].iloc[0]) - 1.0  # as the start-up takes it
    imu = log.imu.copy()
    creep = (imu["t"] > still_end - 4.0) & (imu["t"] < still_end)
    imu.loc[creep, "gyr_z"] += math.radians(5.0)
    crept = _initial_rest_bias(replace(log, imu=imu))
    assert abs(math.degrees(crept - _initial_rest_bias(log))) < 0.02  # °/s
