"""Stops that physics confirms, the integrity checks and the start-up from the reference
(issue 8), on hand-built signals and on the real drives in ../shared/data."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from fuzzynav.estimator import EstimatorSettings, estimate
from fuzzynav.estimator.adaptation import (
    Adaptation,
    VibrationAdaptationSettings,
    adapt_to_vibration,
    high_onset,
    motion_shake,
    rate_scatter,
    rest_scale,
    scaled,
)
from fuzzynav.estimator.confirmation import (
    StopCheckSettings,
    _relative_shake,
    _shake_levels,
    angle_random_walk,
    confirm_stops,
)
from fuzzynav.estimator.fuzzy import FuzzySettings
from fuzzynav.estimator.integrity import (
    IntegritySettings,
    combine_drift_rates,
    level_in_circles,
    screen_drift_rates,
)
from fuzzynav.estimator.startup import start_course
from fuzzynav.estimator.static import StopSolution, rate_noise
from fuzzynav.evaluation import evaluate
from fuzzynav.sensorlog import LogMetadata, SensorLog

RATE = 50.0
G = 9.80665


def _still(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Specific force and rates of a vehicle at rest, level (mt9-like noise at 50 Hz)."""
    acc = np.tile([0.0, 0.0, -G], (n, 1)) + 0.01 * rng.standard_normal((n, 3))
    gyr = np.radians(0.3) + np.radians(0.05) * math.sqrt(RATE) * rng.standard_normal((n, 3))
    return acc, gyr


def _confirm(t, acc, gyr, candidates, **kwargs):
    return confirm_stops(
        t,
        acc,
        gyr,
        candidates,
        StopCheckSettings(),
        rate_hz=RATE,
        initial_speed=kwargs.get("initial_speed"),
        initial_tilt=(0.0, 0.0),
    )


def test_a_still_candidate_is_confirmed_and_a_turning_one_is_not() -> None:
    rng = np.random.default_rng(1)
    n = int(60 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    turn = slice(int(30 * RATE), int(40 * RATE))
    gyr[turn, 2] += np.radians(2.0)  # a steady 2 °/s yaw that Table 2 took for a stop
    candidates = [(0, int(10 * RATE)), (turn.start, turn.stop - 1), (int(50 * RATE), n - 1)]
    verdicts = _confirm(t, acc, gyr, candidates)
    assert [v.confirmed for v in verdicts] == [True, False, True]
    assert "rotating: 2.0" in verdicts[1].reason
    assert math.degrees(verdicts[0].residual_rate) < 0.1


def test_a_single_candidate_is_held_to_the_turn_on_bias_band() -> None:
    rng = np.random.default_rng(2)
    n = int(20 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    assert _confirm(t, acc, gyr, [(0, n - 1)])[0].confirmed  # 0.3 °/s of bias
    pitch_bias = gyr.copy()
    pitch_bias[:, 1] += np.radians(1.6)  # a phone's 2.3σ bias about y: still a stop
    assert _confirm(t, acc, pitch_bias, [(0, n - 1)])[0].confirmed
    pitch_bias[:, 1] += np.radians(2.0)
    assert "about y beyond the gyro bias (stop_checks.max_tilt_gyro_bias = 3.00" in (
        _confirm(t, acc, pitch_bias, [(0, n - 1)])[0].reason
    )
    gyr[:, 2] += np.radians(2.0)
    assert "about z beyond the gyro bias (stop_checks.max_gyro_bias" in (
        _confirm(t, acc, gyr, [(0, n - 1)])[0].reason
    )


def test_a_candidate_reached_at_speed_without_braking_is_rejected() -> None:
    """A log that starts at 15 m/s and cruises: no braking, so no rest 10 s later."""
    rng = np.random.default_rng(3)
    n = int(30 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    a = int(10 * RATE)
    verdict = _confirm(t, acc, gyr, [(a, a + int(5 * RATE))], initial_speed=15.0)[0]
    # 1σ of the gyros' angle random walk carried into eq. 7 over 10 s: g N T^1.5 / √3 = 0.16 m/s
    assert verdict.arrival_speed == pytest.approx(15.0, abs=0.5)
    assert "without braking to rest" in verdict.reason
    # braking at 1.5 m/s² for the 10 s before it brings the vehicle to rest: confirmed
    acc[: a + 1, 0] -= 1.5
    assert _confirm(t, acc, gyr, [(a, a + int(5 * RATE))], initial_speed=15.0)[0].confirmed


def test_the_lateral_force_of_a_turn_rejects_a_candidate() -> None:
    """f_y = V ω_z at 6 m/s while the yaw rate swings (weaving slowly), inside the trim band."""
    rng = np.random.default_rng(4)
    n = int(20 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    yaw = np.radians(0.9) * np.sin(2 * np.pi * t / 4.0)
    gyr[:, 2] += yaw
    acc[:, 1] += 6.0 * yaw
    verdict = _confirm(t, acc, gyr, [(0, n - 1)])[0]
    assert verdict.centripetal_speed == pytest.approx(6.0, rel=0.05)
    assert verdict.end - verdict.start == n - 1  # within the trim band throughout
    assert "centripetal force of" in verdict.reason


def test_a_steady_acceleration_after_a_rest_is_not_a_stop() -> None:
    """A robot moving off at 0.5 m/s² reads still (no shake, no rotation, a constant force), but
    its 'tilt' of a/g = 2.9° is one its gyros never turned to since the rest 3 s before."""
    rng = np.random.default_rng(5)
    n = int(30 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    rest, pushing = (0, int(20 * RATE)), (int(23 * RATE), int(25 * RATE))
    acc[pushing[0] :, 0] += 0.5
    verdicts = _confirm(t, acc, gyr, [rest, pushing])
    assert verdicts[0].confirmed and not verdicts[1].confirmed
    assert math.degrees(verdicts[1].tilt_jump) == pytest.approx(2.9, abs=0.1)
    assert "° from the one the gyros carried from the last rest" in verdicts[1].reason
    # the same candidate where the vehicle did pitch up 2.9° (a ramp) is a stop
    gyr[int(21 * RATE) : int(22 * RATE), 1] += math.asin(0.5 / G)
    assert _confirm(t, acc, gyr, [rest, pushing])[1].confirmed


def test_a_candidate_loses_the_samples_where_the_vehicle_turns_off() -> None:
    rng = np.random.default_rng(5)
    n = int(20 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    gyr[int(16 * RATE) :, 2] += np.radians(5.0)  # creeping off into a turn
    verdict = _confirm(t, acc, gyr, [(0, int(8 * RATE)), (int(9 * RATE), n - 1)])[1]
    assert verdict.confirmed
    assert t[verdict.end] == pytest.approx(16.0, abs=0.3)


def test_the_rate_scatter_and_the_angle_random_walk_have_their_units() -> None:
    rng = np.random.default_rng(6)
    n = int(200 * RATE)
    t = np.arange(n) / RATE
    density = np.radians(0.05)  # rad/s/√Hz
    rate = density * math.sqrt(RATE) * rng.standard_normal(n)
    assert angle_random_walk(t, rate) == pytest.approx(density, rel=0.03)
    wobble = np.zeros((n, 3))
    wobble[:, 1] = 0.02 * np.sin(2 * np.pi * 1.0 * t)  # a 1-Hz pitching, 0.02 rad/s amplitude
    assert np.median(rate_scatter(wobble, RATE, 0.2)) == pytest.approx(
        0.02 / math.sqrt(2) * 0.935,
        rel=0.05,  # the 0.2-s mean keeps sinc(0.2) of a 1-Hz sine
    )


def test_breakpoints_follow_the_vehicle_down_and_up_within_bounds() -> None:
    fuzzy = FuzzySettings()
    half = scaled(fuzzy, 0.5)
    assert half.inputs[0].term("Medium").as_list() == [0.9, 1.1, 1.5, 1.8]
    rng = np.random.default_rng(7)
    n = int(60 * RATE)
    gyr = 0.03 * rng.standard_normal((n, 3))  # certainly moving throughout
    settings = VibrationAdaptationSettings()
    quiet = np.full((n, 3), high_onset(fuzzy) / 3 * 0.4)
    assert adapt_to_vibration(gyr, quiet, RATE, fuzzy, settings).scale == pytest.approx(0.4)
    rough = quiet / 0.4 * 2.0  # a van: moving median twice the start of High
    assert adapt_to_vibration(gyr, rough, RATE, fuzzy, settings).scale == pytest.approx(2.0)
    assert adapt_to_vibration(gyr, rough * 5, RATE, fuzzy, settings).scale == settings.max_scale
    assert adapt_to_vibration(gyr, quiet / 10, RATE, fuzzy, settings).scale == settings.min_scale
    still = np.zeros((n, 3))  # no certain motion: Table 1's own breakpoints
    assert adapt_to_vibration(still, quiet, RATE, fuzzy, settings).scale == 1.0


def test_the_rest_raises_the_scale_until_the_stops_read_low() -> None:
    """Idle AJ of (3.0, 1.0, 2.0) m/s²: x needs 3.0 / 1.8 (Medium's start) = 1.667; the motion's
    1.45 may be raised by at most 1.3, to 1.885; a quiet rest or the paper leaves it alone."""
    fuzzy, settings = FuzzySettings(), VibrationAdaptationSettings()
    n = 1000
    accumulated = np.tile([3.0, 1.0, 2.0], (n, 1)) * np.linspace(0.9, 1.0, n)[:, None]
    stopped = np.zeros(n, bool)
    stopped[: n // 2] = True
    motion = Adaptation(1.45, 100.0, 13.6)
    raised = rest_scale(accumulated, stopped, motion, fuzzy, settings)
    q90 = np.quantile(accumulated[stopped, 0], 0.9)
    assert raised.scale == pytest.approx(q90 / 1.8)
    assert raised.active_level == motion.active_level
    louder = rest_scale(accumulated * 1.5, stopped, motion, fuzzy, settings)
    assert louder.scale == pytest.approx(1.45 * 1.3)
    assert rest_scale(accumulated / 3, stopped, motion, fuzzy, settings) == motion
    assert rest_scale(accumulated, ~np.ones(n, bool), motion, fuzzy, settings) == motion
    off = VibrationAdaptationSettings(enabled=False)
    assert rest_scale(accumulated, stopped, motion, fuzzy, off) == motion


def test_a_crawl_shakes_more_than_the_logs_stops() -> None:
    """Hand-computed: stops of 10, 20 and 5 s at gyro 0.002 rad/s and force 0.02 m/s², a 4-s
    crawl at 0.006 and 0.05: its ratios to the weighted medians are 3 and 2.5, √7.5 = 2.74."""
    n = 400
    force = np.full(n, 0.02)
    force[300:] = 0.05
    candidates = [(0, 99), (100, 199), (200, 249), (300, 339)]
    durations = np.array([10.0, 20.0, 5.0, 4.0])
    rates = np.array([0.002, 0.002, 0.002, 0.006])
    settings = StopCheckSettings()
    shake = _relative_shake(_shake_levels(rates, force, candidates), durations, settings)
    np.testing.assert_allclose(shake, [1.0, 1.0, 1.0, math.sqrt(3.0 * 2.5)])
    few = _relative_shake(_shake_levels(rates[:2], force, candidates[:2]), durations[:2], settings)
    assert np.isnan(few).all()  # two candidates make no reference
    still = _relative_shake(
        _shake_levels(np.zeros(4), np.zeros(n), candidates), durations, settings
    )
    np.testing.assert_allclose(still, 1.0)  # below the sensors' floor: finite, equal


def test_a_crawl_is_rejected_with_its_reason() -> None:
    """Three still stops and a steady crawl whose rates and force scatter three times as much:
    every other check passes it (still, no rotation beyond the bias, no arrival speed known)."""
    rng = np.random.default_rng(4)
    n = int(80 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    crawl = slice(int(60 * RATE), int(68 * RATE))
    acc[crawl] += 0.02 * rng.standard_normal((crawl.stop - crawl.start, 3))
    gyr[crawl] += 2.0 * (gyr[crawl] - np.radians(0.3))
    candidates = [(0, int(15 * RATE)), (int(20 * RATE), int(35 * RATE))]
    candidates += [(int(40 * RATE), int(55 * RATE)), (crawl.start, crawl.stop - 1)]
    verdicts = _confirm(t, acc, gyr, candidates)
    assert [v.confirmed for v in verdicts] == [True, True, True, False]
    assert "shakes" in verdicts[3].reason and "max_relative_shake" in verdicts[3].reason
    assert verdicts[3].relative_shake > 2.0
    assert all(v.relative_shake < 1.2 for v in verdicts[:3])


def test_a_short_candidate_is_held_to_the_stricter_shake_limit() -> None:
    """An idle shake (3 Hz), 1.27 times stronger around two candidates: beyond
    max_relative_shake_short (1.2) for the 2-s one, which has two 1-s windows to judge by, within
    max_relative_shake (1.35) for the 6-s one."""
    n = int(90 * RATE)
    t = np.arange(n) / RATE
    rng = np.random.default_rng(5)
    acc = np.tile([0.0, 0.0, -G], (n, 1)) + 0.001 * rng.standard_normal((n, 3))
    gyr = np.radians(0.3) + 0.0002 * rng.standard_normal((n, 3))
    level = np.ones(n)
    short, long = (int(60 * RATE), int(62 * RATE)), (int(70 * RATE), int(76 * RATE))
    for a, b in (short, long):
        level[a - int(RATE) : b + int(RATE)] = 1.27  # louder a second beyond either end
    shake = level * np.sin(2 * np.pi * 3.0 * t)
    acc += 0.1 * shake[:, None]  # the shake, not the noise, is what scatters
    gyr += 0.008 * shake[:, None]
    candidates = [(0, int(15 * RATE)), (int(20 * RATE), int(35 * RATE))]
    candidates += [
        (int(40 * RATE), int(55 * RATE)),
        (short[0], short[1] - 1),
        (long[0], long[1] - 1),
    ]
    verdicts = _confirm(t, acc, gyr, candidates)
    for louder in verdicts[3:]:
        assert louder.relative_shake == pytest.approx(1.27, abs=0.01)
    assert not verdicts[3].confirmed and "max_relative_shake_short = 1.2" in verdicts[3].reason
    assert verdicts[4].confirmed and all(v.confirmed for v in verdicts[:3])


def test_a_lone_candidate_that_shakes_like_the_logs_motion_is_not_a_stop() -> None:
    """No other stop to compare with: a quiet stretch at half the log's certain motion's shake
    (gyro and force scatter both 0.5 of it) is a vehicle moving slowly, a still one (0.1) a stop;
    without the motion's level the check does not apply."""
    rng = np.random.default_rng(6)
    n = int(30 * RATE)
    t = np.arange(n) / RATE
    acc, gyr = _still(n, rng)
    scatter = rate_scatter(gyr, RATE, 0.2)
    force = rate_scatter(acc, RATE, 0.2)
    still = (float(np.median(scatter)), float(np.median(force)))
    as_moving = (still[0] * 2.0, still[1] * 2.0)  # the candidate shakes half as much
    as_quiet = (still[0] * 10.0, still[1] * 10.0)
    settings = StopCheckSettings()
    common = {
        "rate_hz": RATE,
        "initial_speed": None,
        "initial_tilt": (0.0, 0.0),
        "scatter": scatter,
    }
    moving = confirm_stops(t, acc, gyr, [(0, n - 1)], settings, motion=as_moving, **common)[0]
    assert moving.motion_shake == pytest.approx(0.5, rel=0.02)
    assert "max_motion_shake = 0.45" in moving.reason
    quiet = confirm_stops(t, acc, gyr, [(0, n - 1)], settings, motion=as_quiet, **common)[0]
    assert quiet.confirmed and quiet.motion_shake == pytest.approx(0.1, rel=0.02)
    unknown = confirm_stops(t, acc, gyr, [(0, n - 1)], settings, **common)[0]
    assert unknown.confirmed and math.isnan(unknown.motion_shake)


def test_the_logs_motion_level_needs_enough_certain_motion() -> None:
    settings = VibrationAdaptationSettings()
    quiet = np.full(1000, 0.005)
    loud = np.full(1000, 0.03)
    force = np.full(1000, 0.4)
    assert motion_shake(quiet, force, RATE, settings) is None  # nothing certainly moves
    assert motion_shake(loud[:400], force[:400], RATE, settings) is None  # 8 s < min_active_s
    level = motion_shake(
        np.concatenate([quiet, loud]), np.concatenate([force / 4, force]), RATE, settings
    )
    assert level == (pytest.approx(0.03), pytest.approx(0.4))


def _stop(start: float, rate_z: float, sigma: float = math.nan) -> StopSolution:
    return StopSolution(
        start=0,
        end=1,
        t_start=start,
        t_end=start + 10.0,
        roll=0.0,
        pitch=0.0,
        heading=math.nan,
        magnetic_heading=math.nan,
        field=math.nan,
        field_variation=math.nan,
        heading_note="",
        error_rate=(0.0, 0.0, rate_z),
        used=True,
        rate_used=True,
        rate_sigma=(sigma, sigma, sigma),
    )


def test_an_outlying_drift_rate_is_not_used() -> None:
    bias = math.radians(0.5)
    stops = [_stop(0, bias), _stop(100, bias), _stop(200, math.radians(-2.3)), _stop(300, bias)]
    screened, notes = screen_drift_rates(stops, IntegritySettings())
    assert [s.rate_used for s in screened] == [True, True, False, True]
    assert "2.80 °/s from the other stops' median" in screened[2].rate_note
    assert len(notes) == 1 and "200.0-210.0 s" in notes[0]
    implausible, _ = screen_drift_rates([_stop(0, math.radians(4.0))], IntegritySettings())
    assert not implausible[0].rate_used
    assert screen_drift_rates(stops, IntegritySettings(enabled=False))[0] == stops


def test_drift_rates_that_agree_are_pooled_and_below_their_noise_are_not_applied() -> None:
    """Tactical-like stops: rates 0.001 °/s apart with 0.001 °/s of noise each."""
    sigma = math.radians(0.001)
    rates = [0.0030, 0.0020, 0.0025, 0.0035, 0.0028]
    stops = [_stop(100.0 * k, math.radians(r), sigma) for k, r in enumerate(rates)]
    pooled, notes = combine_drift_rates(stops, IntegritySettings())
    mean = math.radians(np.mean(rates))  # equal weights
    assert all(s.compensation[2] == pytest.approx(mean) for s in pooled)
    assert pooled[0].rate_model == "pooled"
    assert pooled[0].error_rate == stops[0].error_rate  # stops.csv keeps each stop's own
    assert any("yaw drift rate +0.0028 ± 0.0004 °/s from 5 stops" in n for n in notes)
    # the same rates, ten times noisier: the mean is within 2σ of zero, so nothing is applied
    noisy, notes = combine_drift_rates(
        [_stop(100.0 * k, math.radians(r), 10 * sigma) for k, r in enumerate(rates)],
        IntegritySettings(),
    )
    assert all(s.compensation == (0.0, 0.0, 0.0) and s.rate_model == "none" for s in noisy)
    assert any("below its noise: not applied" in n for n in notes)
    # a bias that wanders 0.1 °/s between stops, far beyond 0.001 °/s of noise: kept per stop
    wander = [_stop(100.0 * k, math.radians(0.5 + 0.1 * k), sigma) for k in range(5)]
    kept, _ = combine_drift_rates(wander, IntegritySettings())
    assert [s.compensation[2] for s in kept] == [s.error_rate[2] for s in wander]
    assert kept[0].rate_model == "stop"
    assert combine_drift_rates(stops, IntegritySettings(enabled=False))[0] == stops


def test_a_lone_stops_rate_must_outlast_the_bias_wander_it_is_applied_over() -> None:
    """One stop at 0-10 s, +0.002 ± 0.0005 °/s: over the 600 s after it the walk
    (0.0016 °/s/√s) widens σ to √(0.0005² + 0.0016² · 600 / 3) = 0.0226 °/s, so it is not
    applied; a MEMS 0.5 °/s is. Over 30 s, σ = 0.0051 °/s and a 0.02 °/s rate is applied."""
    lone = [_stop(0.0, math.radians(0.002), math.radians(0.0005))]
    long_drive, notes = combine_drift_rates(lone, IntegritySettings(), (0.0, 610.0))
    assert long_drive[0].compensation == (0.0, 0.0, 0.0) and long_drive[0].rate_model == "none"
    assert "± 0.0226 °/s from its one stop, below its noise" in notes[0]
    mems = [_stop(0.0, math.radians(0.5), math.radians(0.0005))]
    applied, _ = combine_drift_rates(mems, IntegritySettings(), (0.0, 610.0))
    assert applied[0].compensation[2] == pytest.approx(math.radians(0.5))
    strong = [_stop(0.0, math.radians(0.02), math.radians(0.0005))]
    short, _ = combine_drift_rates(strong, IntegritySettings(), (0.0, 40.0))
    assert short[0].compensation[2] == pytest.approx(math.radians(0.02))  # 2σ = 0.0102 °/s
    unknown, _ = combine_drift_rates(lone, IntegritySettings())  # no span: σ alone, 4σ
    assert unknown[0].compensation[2] == pytest.approx(math.radians(0.002))


def test_a_tilt_error_that_turns_with_a_circling_vehicle_is_levelled_out() -> None:
    """Two laps at 20 °/s and 5 m/s: a 2° tilt error fixed in the navigation frame reads as
    sinusoids of the heading in roll and pitch; the accelerometers (V ω_z across, nothing along)
    take it back out, and a segment that turns less than a circle is left alone."""
    n = int(36 * RATE)
    t = np.arange(n) / RATE
    omega, speed, error = math.radians(20.0), 5.0, math.radians(2.0)
    yaw = omega * t
    acc = np.tile([0.0, speed * omega, -G], (n, 1))
    gyr = np.tile([0.0, 0.0, omega], (n, 1))
    carried = np.column_stack([error * np.cos(yaw + 0.4), -error * np.sin(yaw + 0.4), yaw])
    levelled, done = level_in_circles(t, acc, gyr, carried, G, 2 * math.pi, math.radians(3.0), RATE)
    assert done
    assert np.degrees(np.abs(levelled[:, :2]).max()) < 0.05  # from 2°
    np.testing.assert_array_equal(levelled[:, 2], carried[:, 2])
    short = slice(0, int(10 * RATE))  # 200°: not a circle
    kept, done = level_in_circles(
        t[short], acc[short], gyr[short], carried[short], G, 2 * math.pi, math.radians(3.0), RATE
    )
    assert not done
    np.testing.assert_array_equal(kept, carried[short])


def test_the_rate_noise_of_a_stop_is_that_of_its_one_second_means() -> None:
    rng = np.random.default_rng(9)
    n = int(40 * RATE)
    t = np.arange(n) / RATE
    density = 0.01  # rad/s/√Hz of white noise: the 1-s means scatter by 0.01 rad/s
    rates = density * math.sqrt(RATE) * rng.standard_normal((n, 3))
    expected = math.sqrt(1.2) * density / math.sqrt(40)
    assert rate_noise(t, rates) == pytest.approx((expected,) * 3, rel=0.35)
    assert all(math.isnan(x) for x in rate_noise(t[: int(2 * RATE)], rates[: int(2 * RATE)]))


def _log_with_reference(fixes: dict[str, list[float]], yaw_rate: float) -> SensorLog:
    n = int(20 * RATE)
    t = 100.0 + np.arange(n) / RATE
    acc = np.tile([0.0, 0.0, -G], (n, 1))
    gyr = np.tile([0.0, 0.0, yaw_rate], (n, 1))
    reference = pd.DataFrame({**fixes, "north": 0.0, "east": 0.0})
    return SensorLog.from_arrays(
        t, acc, gyr, reference=reference, metadata=LogMetadata(rate_hz=RATE)
    )


def test_the_start_heading_is_interpolated_or_carried_back_never_taken_from_before() -> None:
    bracketing = _log_with_reference(
        {"t": [99.5, 100.5, 101.5], "speed": [5.0] * 3, "course": [0.0, 0.2, 0.4]}, 0.0
    )
    course, how = start_course(bracketing)
    assert course == pytest.approx(0.1) and "interpolated" in how
    # the fix before the log is 2.5 s early, the next is 3 s in: carried back by the gyros
    late = _log_with_reference(
        {"t": [97.5, 103.0], "speed": [5.0, 5.0], "course": [1.0, 0.5]}, math.radians(10.0)
    )
    course, how = start_course(late)
    assert course == pytest.approx(0.5 - math.radians(30.0), abs=1e-3)
    assert "at 3.0 s" in how


def test_a_slow_vehicle_takes_a_course_its_next_fixes_confirm() -> None:
    """A robot at 0.8 m/s never reaches 2 m/s: the first slow fix whose course the next two
    confirm (less the 10 °/s the gyros turn) is carried back; a noisy one is skipped."""
    yaw_rate = math.radians(10.0)
    t = 100.0 + np.arange(1.0, 9.0)
    course = 0.3 + yaw_rate * (t - 100.0)
    course[0] += math.radians(20.0)  # the first fix's course is off: not confirmed
    fixes = {"t": list(t), "speed": [0.8] * len(t), "course": list(course)}
    found, how = start_course(_log_with_reference(fixes, yaw_rate))
    assert found == pytest.approx(0.3, abs=1e-6)
    assert "at 2.0 s (a slow fix, 0.8 m/s, its course confirmed by the next two)" in how
    crawling = {**fixes, "speed": [0.3] * len(t)}  # below slow_speed: no course at all
    assert start_course(_log_with_reference(crawling, yaw_rate)) is None


def _real_drive(path: str, loader: str) -> SensorLog:
    """A drive from ../shared/data through ``tests/realdrives.py``; skipped when absent."""
    realdrives = pytest.importorskip("realdrives")
    where = getattr(realdrives, path)
    if not where.exists():
        pytest.skip(f"real data not present at {where} (it sits beside the checkout)")
    return getattr(realdrives, loader)()


@pytest.fixture(scope="module")
def comma() -> SensorLog:
    return _real_drive("COMMA", "comma2k19")


@pytest.fixture(scope="module")
def nuance() -> SensorLog:
    return _real_drive("NUANCE", "nuance")


@pytest.mark.realdata
def test_smooth_highway_cruising_is_never_a_stop(comma) -> None:
    """comma2k19: 60 s at 8-20 m/s. The adapted breakpoints leave no candidate; with Table 1's
    fixed ones the physical checks reject every candidate."""
    result = estimate(comma)
    assert (result.estimates["moving"] == 1).all()
    assert result.stops.empty
    fixed = estimate(comma, EstimatorSettings(vibration=VibrationAdaptationSettings(False)))
    assert len(fixed.stops) >= 1
    assert (fixed.stops["rejected_because"] != "").all()
    assert (fixed.estimates["moving"] == 1).all()
    scores = evaluate(result.estimates, comma, baseline=result.baseline)
    assert scores.fused.heading_rms_deg <= scores.baseline.heading_rms_deg + 0.05


@pytest.mark.realdata
def test_circling_a_roundabout_keeps_tilt_and_speed_bounded(nuance) -> None:
    """NUANCE: 2.45 laps at up to 20 °/s. Tilt stays a land vehicle's, the speed stays near the
    true ≤ 5.6 m/s, and the fused heading is no worse than the gyros alone."""
    result = estimate(nuance)
    est = result.estimates
    assert np.degrees(np.abs(est[["roll", "pitch"]].to_numpy())).max() < 10.0
    assert est["speed"].max() < 10.0
    assert ((est["quality"] & 1) > 0).any()  # carried by the gyros through the long turn
    scores = evaluate(est, nuance, baseline=result.baseline)
    assert scores.fused.heading_rms_deg <= scores.baseline.heading_rms_deg
    assert scores.fused.speed_rms < 3.0
    # the start-up heading is the first moving fix's, carried back by the gyros
    assert any("less the" in note and "gyros turned" in note for note in result.notes)


@pytest.mark.realdata
def test_the_phone_drive_flags_its_speed_held_at_zero(cloudpose_dir) -> None:
    """The drive's last 59 s end moving. Eq. 7 alone holds the speed at 0 over 305-321 s, where
    CAN reads 6-16 m/s, and says so; the turns' speed fixes lift it to 5-8 m/s."""
    from fuzzynav.estimator.speedaid import SpeedAidSettings
    from fuzzynav.readers import read

    log = read(cloudpose_dir / "dataset1_phone.csv", can=cloudpose_dir / "dataset1_car.csv")
    t = log.t
    window = (t > 305) & (t < 321)
    plain = estimate(log, EstimatorSettings(speed_aid=SpeedAidSettings(enabled=False)))
    est = plain.estimates
    held = ((est["quality"] & 4) > 0).to_numpy()
    assert held[window].mean() > 0.5
    assert (est["moving"].to_numpy()[held] == 1).all()
    assert any("held at 0 m/s" in note for note in plain.notes)
    result = estimate(log)
    aided = result.estimates
    assert ((aided["quality"] & 512) > 0).to_numpy()[window].all()
    assert aided["speed"].to_numpy()[window].min() > 3.0
    assert any("speed fixes from turns" in note for note in result.notes)
    confirmed = result.stops[result.stops["rejected_because"] == ""]
    assert len(confirmed) == 3
    # Table 1 scaled up by 1.29 for this phone's vibration proposes two one-sample blips too
    rejected = result.stops[result.stops["rejected_because"] != ""]
    assert (rejected["duration"] < 0.5).all()


def test_paper_settings_turn_the_checks_off() -> None:
    paper = EstimatorSettings.paper()
    assert not paper.stop_checks.enabled
    assert not paper.vibration.enabled
    assert not paper.integrity.enabled
    again = EstimatorSettings.from_dict(paper.to_dict())
    assert again == paper


def test_levelling_recovers_roll_and_pitch_gyro_biases_of_a_long_segment() -> None:
    """A level drive with a constant bias: the mean x, y rates are the biases (rad/s)."""
    from fuzzynav.estimator.integrity import level_gyros

    t = np.arange(0.0, 300.0, 0.05)
    rng = np.random.default_rng(3)
    bias = np.array([math.radians(0.3), math.radians(-0.2), math.radians(0.25)])
    gyr = bias + 0.002 * rng.standard_normal((t.size, 3))
    settings = IntegritySettings()
    level = np.tile([0.0, 0.0, -9.80665], (t.size, 1))  # at a steady speed, f_x = 0
    found, drift = level_gyros(t, gyr, level, (0.0, 0.0, 0.0), 9.80665, settings)
    np.testing.assert_allclose(found[:2], bias[:2], atol=math.radians(0.002))
    assert found[2] == 0.0  # heading is not bounded: its bias is not observable this way
    assert max(abs(d) for d in drift) * 300.0 < settings.level_tilt
    short = t < 30.0  # shorter than level_min_s: left alone
    assert not level_gyros(t[short], gyr[short], level[short], (0.0,) * 3, 9.80665, settings)[
        0
    ].any()
    tiny = np.full_like(gyr, math.radians(0.01))  # 3° over 300 s: a road could do that
    assert not level_gyros(t, tiny, level, (0.0, 0.0, 0.0), 9.80665, settings)[0].any()


@pytest.mark.parametrize(("grade", "levelled"), [("tactical", False), ("mt9", True)])
def test_the_batch_levels_only_gyros_that_drift(grade: str, levelled: bool) -> None:
    """`mountain`: 9 minutes, no stop, 360° of hairpins on +8 % to -9 % grades. The mean x rate
    holds the yaw turned on a grade (ψ̇ sin θ) and read as drift in a tactical gyro, whose
    heading then came out 0.14-0.18° worse than its gyros'; the uncorrected tilt's trend (the
    pitch's against f_x) does not move, so it is left alone. A MEMS gyro's does."""
    from fuzzynav.scoring import robustness
    from fuzzynav.sim import SimulationSettings, simulate

    drive = simulate("mountain", SimulationSettings(rate_hz=20.0, vehicle="compact", grade=grade))
    result = estimate(drive.log)
    assert ((result.estimates["quality"].to_numpy() & 32) > 0).any() == levelled
    scores = robustness(result.estimates, result.baseline, drive.truth)
    if levelled:  # measured 9.6° against 99.6°
        assert scores.aligned_heading_rms_deg < 0.2 * scores.aligned_gyro_heading_rms_deg
    else:  # measured equal, 0.73°
        assert scores.aligned_heading_rms_deg <= scores.aligned_gyro_heading_rms_deg + 1e-6


def test_a_candidate_accelerating_throughout_is_never_still() -> None:
    """A vehicle creeping off with a rising push (0.5 m/s³) reads as still to its gyros: the
    force never stays within trim_force (0.15 m/s²) of its median for the 1 s a stop needs."""
    t = np.arange(0.0, 30.0, 0.01)
    acc = np.tile([0.0, 0.0, -9.80665], (t.size, 1))
    gyr = np.zeros((t.size, 3))
    going = t >= 20.0
    acc[going, 0] = 0.5 * (t[going] - 20.0)
    candidates = [(0, 999), (2000, 2299)]
    checked = confirm_stops(
        t,
        acc,
        gyr,
        candidates,
        StopCheckSettings(),
        rate_hz=100.0,
        initial_speed=None,
        initial_tilt=(0.0, 0.0),
    )
    assert checked[0].confirmed
    assert "never still" in checked[1].reason


def test_a_log_that_starts_inside_a_roundabout_is_levelled_in_its_circles() -> None:
    """The `roundabout` drive cut at 40 s, on the entry: the first segment starts the log and
    circles 3.5 laps; its tilt is levelled (bit 128) and stays within 1.5° of truth."""
    from fuzzynav.scoring import score
    from fuzzynav.sim import SimulationSettings, simulate

    drive = simulate("roundabout", SimulationSettings(seed=2))
    k = int(np.searchsorted(drive.log.t, 40.0))
    imu = drive.log.imu.iloc[k:].reset_index(drop=True)
    log = SensorLog.from_frames(imu, reference=drive.log.reference, metadata=drive.log.metadata)
    result = estimate(log)
    scores = score(result.estimates, drive.truth.iloc[k:].reset_index(drop=True))
    assert ((result.estimates["quality"] & 128) > 0).mean() > 0.5
    assert scores.pitch_max_deg < 1.5 and scores.roll_max_deg < 1.5


@pytest.mark.parametrize("grade", ["tactical", "mt9"])
def test_a_speed_nothing_bounds_does_not_roll_the_vehicle_in_curves(grade: str) -> None:
    """Minutes into a highway's last segment eq. 7's speed is metres per second off, and its
    ω_z V rolled the vehicle by 4.4-4.7° in the curves of 1 °/s, worse than tactical gyros alone
    (1.95°). There the roll is eq. 4's with no centripetal part on straight road and the gyros'
    through the curves, closed on the road after each; pitch, speed and heading are as before."""
    from fuzzynav.scoring import score
    from fuzzynav.sim import SimulationSettings, simulate

    drive = simulate("highway", SimulationSettings(rate_hz=100.0, grade=grade, vehicle="sedan"))
    result = estimate(drive.log)
    fused, gyro = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
    assert fused.roll_max_deg < 1.5  # 4.45° (tactical) and 4.75° (mt9) before
    assert grade != "tactical" or fused.roll_max_deg < gyro.roll_max_deg


def test_a_driver_s_lane_keeping_is_not_read_as_roll_where_no_speed_is_bounded() -> None:
    """`highway`/sedan/tactical, seed 3, driven with lane keeping (0.17 °/s of yaw wander at
    30 m/s, as the real comma2k19 drive): where nothing bounds the speed, eq. 4 takes the roll
    on straight road without the centripetal part, and a 2-s mean of f_y read the wander's ω_z V
    as roll, 1.43° off against the gyros' 1.14°. The mean over 20 s of straight road: 0.40°."""
    from fuzzynav.scoring import score
    from fuzzynav.sim import SimulationSettings, simulate

    settings = SimulationSettings(
        rate_hz=100.0, grade="tactical", vehicle="sedan", seed=3, steering_deg_s=0.17
    )
    drive = simulate("highway", settings)
    result = estimate(drive.log)
    fused, gyro = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
    assert fused.roll_max_deg < 0.8 and fused.roll_max_deg < gyro.roll_max_deg


def test_speed_with_no_stop_to_close_on_is_flagged_after_thirty_seconds() -> None:
    from fuzzynav.sim import SimulationSettings, simulate

    cruise = simulate("cruise", SimulationSettings(seed=1))
    result = estimate(cruise.log)
    flagged = ((result.estimates["quality"] & 256) > 0).to_numpy()
    t = cruise.log.t
    assert not flagged[t - t[0] <= 30.0].any() and flagged[t - t[0] > 30.0].all()
    assert any("no stop to close on" in note and "roll" in note for note in result.notes)
    paper = simulate("paper", SimulationSettings(seed=1))  # ends at a stop: every segment closes
    assert not ((estimate(paper.log).estimates["quality"] & 256) > 0).any()


def test_a_speed_run_to_the_limit_does_not_roll_the_vehicle() -> None:
    """`cruise`/sedan/phone, seed 15 (unseen by the matrix): with no stop, eq. 7's speed runs to
    the 70 m/s limit; fed to f_y's centripetal correction at that value, ω_z V rolled the
    vehicle, eq. 2 turned the roll into pitch, the tilt went 28° off and the levelled field was
    no circle, so the magnetometer was refused (heading 109° RMS off). A speed at the limit is
    now not fed to the roll: tilt within 17°, heading within 20° (the gyros' own: 116°). (The
    tilt was 5.6° with roll and pitch integrated apart through turns; together, 16.0°: a
    first-pass speed 58 m/s off but under the limit rolls the vehicle 15° before a 100° curve,
    and eq. 2 carries that roll into the pitch. docs/estimator.md, "Roll through turns".)"""
    from fuzzynav.scoring import aligned_heading_rms
    from fuzzynav.sim import SimulationSettings, simulate

    drive = simulate(
        "cruise", SimulationSettings(rate_hz=100.0, grade="phone", vehicle="sedan", seed=15)
    )
    result = estimate(drive.log)
    est, truth = result.estimates, drive.truth
    tilt = np.abs(est[["roll", "pitch"]].to_numpy() - truth[["roll", "pitch"]].to_numpy())
    assert np.degrees(tilt).max() < 17.0
    assert ((est["quality"] & 8) > 0).any()  # the speed did reach the limit
    assert aligned_heading_rms(est, truth) < 20.0 < aligned_heading_rms(result.baseline, truth)
