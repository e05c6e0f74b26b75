"""Truth trajectories: closed-form kinematics vs finite differences and strapdown integration."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fuzzynav.rotations import dcm_from_euler, euler_from_dcm
from fuzzynav.sim import SCENARIOS, SimulationSettings, named_scenario, simulate
from fuzzynav.sim.steering import draw_steering
from fuzzynav.sim.trajectory import compile_scenario, evaluate, integrate_position, sample_times
from fuzzynav.sim.vehicles import VEHICLES
from strapdown import integrate


@pytest.mark.parametrize(
    ("name", "vehicle"),
    [("paper", "compact"), ("hilly", "van"), ("garage", "sedan"), ("robot", "robot")],
)
def test_strapdown_of_error_free_inputs_reproduces_truth(name: str, vehicle: str) -> None:
    """Acceptance: attitude within 1e-4 rad and position within 0.05 m over the whole drive,
    with each vehicle's suspension pitching and rolling the body."""
    drive = simulate(name, SimulationSettings(vehicle=vehicle))
    plan, truth = drive.plan, drive.truth
    suspension = VEHICLES[vehicle].suspension

    def inputs(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kin = evaluate(plan, t, suspension=suspension)
        return kin.rate_b, kin.specific_force_b

    rate = drive.settings.rate_hz
    every = 10  # internal rate 200 Hz, compared at the 20 Hz samples
    t_end = float(truth["t"].iloc[-1])
    times, dcms, positions = integrate(
        inputs,
        0.0,
        t_end,
        1.0 / (rate * every),
        *truth[["roll", "pitch", "yaw"]].iloc[0],
        drive.kinematics.vel_n[0],
        every,
    )
    assert np.allclose(times, truth["t"].to_numpy())
    # attitude error as the angle of C_true^T C_integrated
    c_true = dcm_from_euler(truth["roll"], truth["pitch"], truth["yaw"])
    rel = np.einsum("nji,njk->nik", c_true, dcms)
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))
    assert angle.max() < 1e-4
    horizontal = positions[:, :2] - truth[["north", "east"]].to_numpy()
    vertical = positions[:, 2] - drive.position_n[:, 2]
    assert np.abs(horizontal).max() < 0.05
    assert np.abs(vertical).max() < 0.05
    # Euler angles of the integrated attitude agree as well
    roll, pitch, _ = euler_from_dcm(dcms)
    assert np.abs(roll - truth["roll"]).max() < 1e-4
    assert np.abs(pitch - truth["pitch"]).max() < 1e-4


@pytest.mark.parametrize("name", [name for name in SCENARIOS if name != "static"])
def test_rates_match_finite_differences_of_the_closed_form(name: str) -> None:
    _check_rates(compile_scenario(named_scenario(name)))


@pytest.mark.parametrize("name", ["highway", "urban"])
def test_a_driver_s_steering_keeps_the_closed_form_and_wanders_as_a_real_highway_does(
    name: str,
) -> None:
    """The lane-keeping wander (sim.steering) is differentiated in closed form like the rest;
    at 30 m/s its yaw rate has the standard deviation asked for, at rest it is zero, and the
    vehicle stays within a metre of its lane's centre."""
    plan = replace(
        compile_scenario(named_scenario(name)),
        steering=draw_steering(np.random.default_rng(3), 0.1),
    )
    _check_rates(plan)
    t = sample_times(plan, 20.0)
    still, steered = evaluate(replace(plan, steering=None), t), evaluate(plan, t)
    wander = np.degrees(steered.yaw_rate - still.yaw_rate)
    cruising = np.abs(still.speed - 30.0) < 1e-9
    if cruising.sum() > 600:  # `highway`'s 30 m/s stretches: 0.1 °/s within its sampling
        assert 0.07 < wander[cruising].std() < 0.13
    assert np.all(wander[still.speed == 0.0] == 0.0)
    offset = integrate_position(plan, t) - integrate_position(replace(plan, steering=None), t)
    heading = np.column_stack([np.cos(still.yaw), np.sin(still.yaw)])
    lateral = heading[:, 0] * offset[:, 1] - heading[:, 1] * offset[:, 0]
    assert np.abs(lateral).max() < 1.0  # 0.33-0.79 m on `highway` over three draws


def _check_rates(plan) -> None:
    t = np.linspace(0.5, plan.total_duration - 0.5, 4000)
    h = 1e-4
    suspension = VEHICLES["van"].suspension  # the largest dive, squat and roll
    kin, ahead, behind = (evaluate(plan, x, suspension=suspension) for x in (t, t + h, t - h))
    speed_rate = (ahead.speed - behind.speed) / (2 * h)
    assert np.allclose(kin.speed_rate, speed_rate, atol=1e-5)
    accel_n = (ahead.vel_n - behind.vel_n) / (2 * h)
    c_nb = dcm_from_euler(kin.roll, kin.pitch, kin.yaw)
    force_n = np.einsum("nij,nj->ni", c_nb, kin.specific_force_b)
    gravity_n = np.array([0.0, 0.0, 9.80665])
    assert np.allclose(force_n + gravity_n, accel_n, atol=1e-5)
    # ω× = C_nb^T dC_nb/dt
    dc = (
        dcm_from_euler(ahead.roll, ahead.pitch, ahead.yaw)
        - dcm_from_euler(behind.roll, behind.pitch, behind.yaw)
    ) / (2 * h)
    skew = np.einsum("nji,njk->nik", c_nb, dc)
    omega = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
    assert np.allclose(kin.rate_b, omega, atol=1e-6)


def test_position_quadrature_converges() -> None:
    plan = compile_scenario(named_scenario("hilly"))
    coarse = integrate_position(plan, sample_times(plan, 10.0))[-1]
    fine = integrate_position(plan, sample_times(plan, 200.0))[-1]
    assert np.linalg.norm(coarse - fine) < 1e-3


def test_specific_force_at_rest_on_level_ground_is_minus_g() -> None:
    kin = evaluate(compile_scenario(named_scenario("paper")), np.array([1.0, 10.0]))
    assert np.allclose(kin.specific_force_b, [[0, 0, -9.80665]] * 2, atol=1e-12)
    assert np.allclose(kin.rate_b, 0.0)


def test_stopped_on_a_slope_senses_gravity_along_x() -> None:
    """At rest pitched up by θ: f_b = (g sin θ, 0, -g cos θ) (eq. 5 gives θ back)."""
    drive = simulate("hilly")
    kin = drive.kinematics
    still = (kin.speed == 0) & (np.abs(kin.pitch) > 0.05)
    assert still.any()
    f = kin.specific_force_b[still]
    theta = kin.pitch[still]
    assert np.allclose(f[:, 0], 9.80665 * np.sin(theta), atol=1e-9)
    assert np.allclose(np.arcsin(f[:, 0] / 9.80665), theta, atol=1e-9)


def test_suspension_dives_when_braking_squats_when_accelerating_and_rolls_out_of_a_turn() -> None:
    """Body pitch = pitch_gradient · v̇ and roll = −roll_gradient · v ψ̇ on a level road; the
    path (the velocity) is the road's."""
    plan = compile_scenario(named_scenario("paper"))
    suspension = VEHICLES["van"].suspension
    t = sample_times(plan, 20.0)
    body, road = evaluate(plan, t, suspension=suspension), evaluate(plan, t)
    np.testing.assert_allclose(body.pitch - road.pitch, suspension.pitch_gradient * road.speed_rate)
    lateral = road.speed * road.yaw_rate
    np.testing.assert_allclose(body.roll - road.roll, -suspension.roll_gradient * lateral)
    assert (body.pitch[road.speed_rate < -1.0] < 0).all()  # nose down under braking
    assert (body.roll[lateral > 1.0] < 0).all()  # right turn: the left side goes down
    np.testing.assert_array_equal(body.vel_n, road.vel_n)


@pytest.mark.parametrize("steering", [-0.1, 2.5, float("nan")])
def test_a_steering_outside_what_a_driver_does_is_refused(steering: float) -> None:
    from fuzzynav.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"steering .* deg/s is outside 0-2 deg/s"):
        simulate("paper", SimulationSettings(steering_deg_s=steering))
