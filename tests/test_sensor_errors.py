"""Sensor error models against their specification (DESIGN.md's grades)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from fuzzynav.allan import allan_variance, cluster_times, gauss_markov_allan_variance
from fuzzynav.sim import GRADES, SimulationSettings, simulate
from fuzzynav.sim.noise import gauss_markov, linear_filter
from fuzzynav.sim.sensors import draw_installation


@pytest.fixture(scope="module", params=list(GRADES))
def static_run(request: pytest.FixtureRequest):
    """Two hours parked, engine off (no vibration), no disturbances, at 20 Hz."""
    return simulate(
        "static", SimulationSettings(rate_hz=20.0, grade=request.param, seed=11, disturbances=False)
    )


def test_static_run_has_no_vibration_and_no_motion(static_run) -> None:
    assert static_run.kinematics.t[-1] == pytest.approx(7200.0)
    assert not static_run.kinematics.engine_on.any()
    assert (static_run.truth["moving"] == 0).all()


@pytest.mark.parametrize("sensor", ["gyro", "accel"])
def test_allan_deviation_at_one_second_is_the_white_noise_density(static_run, sensor: str) -> None:
    """Acceptance: ADEV(τ = 1 s) per axis within 15 % of the grade's white noise density."""
    samples = static_run.log.gyr if sensor == "gyro" else static_run.log.acc
    spec = getattr(static_run.sensor_grade, sensor)
    adev = np.sqrt(allan_variance(samples, 20.0, [1.0]))[0]
    assert adev.shape == (3,)
    np.testing.assert_allclose(adev, spec.white_noise, rtol=0.15)


def _fit_white_and_gauss_markov(avar: np.ndarray, taus: np.ndarray, guess: tuple[float, ...]):
    def residual(log_params: np.ndarray) -> np.ndarray:
        white, sigma, tau_c = np.exp(log_params)
        model = white**2 / taus + gauss_markov_allan_variance(taus, sigma, tau_c)
        return np.log(model) - np.log(avar)

    return np.exp(least_squares(residual, np.log(guess)).x)


@pytest.mark.slow
@pytest.mark.parametrize("grade_name", ["mt9", "phone"])
def test_in_run_bias_std_and_correlation_time_come_back(grade_name: str) -> None:
    """Acceptance: over many 2-hour static runs, the Gauss-Markov σ and τ within 30 %.

    The Allan variance averaged over 12 runs x 3 axes is fitted with white noise + first-order
    Gauss-Markov (its closed form); constant turn-on biases do not enter the Allan variance.
    """
    rate = 10.0
    runs = [
        simulate(
            "static",
            SimulationSettings(rate_hz=rate, grade=grade_name, seed=100 + s, disturbances=False),
        )
        for s in range(12)
    ]
    for sensor, attr in (("gyro", "gyr"), ("accel", "acc")):
        spec = getattr(runs[0].sensor_grade, sensor)
        samples = [getattr(run.log, attr) for run in runs]
        taus = cluster_times(len(samples[0]), rate, per_decade=6)
        taus = taus[taus >= 1.0]
        avar = np.mean([allan_variance(x, rate, taus) for x in samples], axis=0).mean(axis=1)
        white, sigma, tau_c = _fit_white_and_gauss_markov(
            avar, taus, (2 * spec.white_noise, spec.in_run_bias / 3, 60.0)
        )
        assert white == pytest.approx(spec.white_noise, rel=0.15), sensor
        assert sigma == pytest.approx(spec.in_run_bias, rel=0.30), sensor
        assert tau_c == pytest.approx(spec.correlation_time, rel=0.30), sensor


def test_gauss_markov_process_is_stationary_with_the_set_statistics() -> None:
    rng = np.random.default_rng(5)
    x = gauss_markov(rng, 200_000, 0.5, sigma=2.0, tau=10.0, axes=4)
    assert x.std(axis=0) == pytest.approx([2.0] * 4, rel=0.05)
    assert np.abs(x[0]).max() < 10.0  # drawn from the stationary distribution, not zero
    lag = 20  # 10 s = one correlation time
    corr = np.mean(x[:-lag] * x[lag:], axis=0) / x.var(axis=0)
    assert corr == pytest.approx([np.exp(-1.0)] * 4, abs=0.05)


def test_the_simulators_linear_filter_is_scipys_lfilter_bit_for_bit() -> None:
    """``linear_filter`` (a kernel, so that a simulation does not import scipy.signal) gives
    lfilter's output exactly: 120 random recursive filters of orders 1-4 (a[0] not 1 in half of
    them), with and without an initial state, on a vector and on 3 columns; an FIR filter is
    refused (lfilter convolves it)."""
    from scipy.signal import lfilter

    rng = np.random.default_rng(3)
    for trial in range(120):
        b, a = rng.normal(size=rng.integers(1, 6)), rng.normal(size=rng.integers(2, 6))
        a[0] = 1.0 if trial % 2 else rng.uniform(0.5, 2.0)
        x = rng.normal(size=(300, 3)) if trial % 4 else rng.normal(size=300)
        if trial % 3:
            np.testing.assert_array_equal(linear_filter(b, a, x), lfilter(b, a, x, axis=0))
        else:
            zi = rng.normal(size=(max(a.size, b.size) - 1, *x.shape[1:]))
            ours = linear_filter(b, a, x, zi.reshape(zi.shape[0], -1))
            np.testing.assert_array_equal(ours, lfilter(b, a, x, axis=0, zi=zi)[0])
    with pytest.raises(ValueError, match="two or more"):
        linear_filter([1.0, 0.5], [2.0], np.zeros(5))


def test_allan_variance_of_white_noise_falls_as_one_over_tau() -> None:
    rng = np.random.default_rng(2)
    density, rate = 0.01, 50.0
    samples = rng.standard_normal(500_000) * density * np.sqrt(rate)
    taus = np.array([0.1, 1.0, 10.0])
    adev = np.sqrt(allan_variance(samples, rate, taus))
    np.testing.assert_allclose(adev, density / np.sqrt(taus), rtol=0.05)


def test_magnetometer_lies_on_the_configured_ellipsoid() -> None:
    """|W⁻¹(m - h)| equals the Earth field's magnitude up to the white noise; |m| does not."""
    drive = simulate("calibration", SimulationSettings(seed=4, vibration=False, disturbances=False))
    inst = drive.installation
    mag = drive.log.mag
    corrected = np.linalg.solve(inst.soft_iron, (mag - inst.hard_iron).T).T
    radius = np.linalg.norm(corrected, axis=1) - drive.earth.total
    noise = drive.sensor_grade.mag.white_noise
    assert abs(radius.mean()) < 0.05
    assert radius.std() == pytest.approx(noise, rel=0.2)
    raw = np.linalg.norm(mag, axis=1)
    assert raw.std() > 2 * radius.std()  # the raw field is an ellipsoid off the origin


def test_installation_depends_only_on_the_sensor_seed() -> None:
    a = simulate("paper", SimulationSettings(seed=1, sensor_seed=7))
    b = simulate("calibration", SimulationSettings(seed=9, sensor_seed=7))
    c = simulate("paper", SimulationSettings(seed=1, sensor_seed=8))
    for name in ("gyro_matrix", "accel_matrix", "soft_iron", "hard_iron"):
        np.testing.assert_array_equal(getattr(a.installation, name), getattr(b.installation, name))
        assert not np.array_equal(getattr(a.installation, name), getattr(c.installation, name))
    # the run seed draws the turn-on biases
    assert not np.array_equal(a.gyro_errors.turn_on_bias, b.gyro_errors.turn_on_bias)


def test_installation_draws_follow_the_grade() -> None:
    grade = GRADES["mt9"]
    draws = [draw_installation(grade, seed) for seed in range(400)]
    hard = np.array([d.hard_iron for d in draws])
    assert np.abs(hard).max() <= grade.mag.hard_iron
    assert hard.std() == pytest.approx(grade.mag.hard_iron / np.sqrt(3), rel=0.1)
    scale = np.array([np.diag(d.gyro_matrix) - 1 for d in draws])
    assert scale.std() == pytest.approx(grade.gyro.scale_factor, rel=0.1)
    off = np.array([d.accel_matrix[~np.eye(3, dtype=bool)] for d in draws])
    assert off.std() == pytest.approx(grade.accel.misalignment, rel=0.1)
    soft = np.array([d.soft_iron for d in draws])
    assert np.allclose(soft, np.swapaxes(soft, 1, 2))
    assert np.abs(np.diagonal(soft, axis1=1, axis2=2) - 1).max() <= grade.mag.soft_iron_scale


def test_turn_on_bias_spread_over_runs_matches_the_grade() -> None:
    grade = GRADES["mt9"]
    biases = np.array(
        [simulate("paper", SimulationSettings(seed=s)).gyro_errors.turn_on_bias for s in range(60)]
    )
    assert biases.std() == pytest.approx(grade.gyro.turn_on_bias, rel=0.15)


def test_mounting_rotates_the_sensed_gravity() -> None:
    """A sensor pitched 10° in the vehicle senses gravity partly along its x axis at rest."""
    drive = simulate("paper", SimulationSettings(mounting_deg=(0.0, 10.0, 0.0), vibration=False))
    at_rest = drive.truth["t"] < 25.0
    f = drive.log.acc[at_rest].mean(axis=0)
    assert np.degrees(np.arcsin(f[0] / np.linalg.norm(f))) == pytest.approx(10.0, abs=0.3)
    random = simulate("paper", SimulationSettings(random_mounting_deg=5.0, sensor_seed=3))
    assert np.all(np.abs(random.installation.mounting_deg) <= 5.0)
    assert np.any(random.installation.mounting_deg != 0.0)
