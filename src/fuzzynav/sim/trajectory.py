"""Truth trajectories of a land vehicle from a segment table.

The vehicle moves along its body x axis (no side slip, no vertical slip: the paper's constrained
motion, eq. 7-9, holds exactly). Four channels describe it: forward speed v, heading ψ, pitch θ
(the road grade, atan(grade/100)) and roll φ (the road bank). Each segment changes a channel by a
smooth shape (see :mod:`~fuzzynav.sim.profiles`) and holds the others, so every quantity and its
time derivative is known in closed form at any time:

* velocity ``v_n = v (cos θ cos ψ, cos θ sin ψ, -sin θ)``;
* acceleration ``a_n = d v_n / dt`` from v̇, θ̇, ψ̇;
* specific force ``f_b = C_bn (a_n - g_n)`` with ``g_n = (0, 0, g)``;
* body rates ``ω_b`` from the Euler angles and their rates (the inverse of eq. 1-3).

Position is the integral of ``v_n``, by 3-point Gauss-Legendre quadrature on each sample interval.

A vehicle's suspension (:class:`Suspension`) adds the body's pitch and roll on its springs: it
squats when accelerating, dives when braking and rolls out of a turn, in proportion to the forward
acceleration v̇ and the lateral acceleration v ψ̇. These angles change the body attitude (and so
the sensed specific force and rates) but not the path: the velocity stays along the road, so the
body's own x axis is off the velocity by the dive or squat angle, as in a real car.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.conventions import STANDARD_GRAVITY
from fuzzynav.errors import ScenarioError
from fuzzynav.rotations import body_rates_from_euler_rates, dcm_from_euler
from fuzzynav.runs import intervals
from fuzzynav.sim.profiles import (
    HOLD,
    PULSE,
    PULSE_AREA,
    RAMP,
    STEP,
    STEP_PEAK_SLOPE,
    shape_curvature,
    shape_slope,
    shape_value,
)
from fuzzynav.sim.segments import Scenario, Segment
from fuzzynav.sim.steering import V_REF, Steering

SPEED, YAW, PITCH, ROLL = range(4)

#: Defaults of segment fields left empty.
DEFAULT_ACCEL = 1.5  # m/s², accelerate
DEFAULT_DECEL = 2.0  # m/s², brake
DEFAULT_RAMP = 1.0  # s, time an acceleration takes to build up
DEFAULT_TURN_ANGLE = 90.0  # deg
DEFAULT_TURN_RADIUS = 15.0  # m
DEFAULT_LANE_WIDTH = 3.5  # m
DEFAULT_LANE_CHANGE_DURATION = 5.0  # s
DEFAULT_SPIN_RATE = 45.0  # deg/s, peak rate of a spin in place

#: Plausibility limits: a segment beyond them is rejected with a message.
MAX_LATERAL_ACCEL = 8.0  # m/s², about 0.8 g
MAX_GRADE = 30.0  # %
MAX_BANK = 15.0  # deg
MAX_ACCEL = 8.0  # m/s²
MAX_SPEED = 70.0  # m/s
MAX_SPIN_RATE = 180.0  # deg/s


@dataclass(frozen=True)
class Suspension:
    """How the body moves on its springs: quasi-static pitch and roll gradients.

    Parameters
    ----------
    pitch_gradient : float
        Body pitch per unit forward acceleration (rad per m/s²): nose up (squat) when accelerating,
        nose down (dive) when braking. Passenger cars: 1-2 deg/g, i.e. 0.002-0.004 rad/(m/s²).
    roll_gradient : float
        Body roll per unit lateral acceleration (rad per m/s²), out of the turn. Passenger cars:
        3-7 deg/g, i.e. 0.005-0.012 rad/(m/s²).
    """

    pitch_gradient: float = 0.0
    roll_gradient: float = 0.0


@dataclass(frozen=True)
class Plan:
    """A compiled segment table: per segment its start, length and channel transitions.

    Attributes
    ----------
    start, duration : ndarray, shape (m,)
        Segment start times and lengths (s).
    base, delta : ndarray, shape (m, 4)
        Channel values at the segment start and the shape's amplitude (speed m/s, yaw/pitch/roll
        rad), channels ordered speed, yaw, pitch, roll.
    shape : ndarray of int8, shape (m, 4)
        ``HOLD``, ``STEP``, ``PULSE`` or ``RAMP`` per channel.
    ramp : ndarray, shape (m,)
        Ramp fraction of the segment's ``RAMP`` shape (speed changes), 0 otherwise.
    engine_on : ndarray of bool, shape (m,)
    roughness : ndarray, shape (m,)
    kinds : tuple of str
    steering : Steering or None
        The driver's heading wander on top of the road's (:mod:`~fuzzynav.sim.steering`).
    """

    start: NDArray[np.float64]
    duration: NDArray[np.float64]
    base: NDArray[np.float64]
    delta: NDArray[np.float64]
    shape: NDArray[np.int8]
    ramp: NDArray[np.float64]
    engine_on: NDArray[np.bool_]
    roughness: NDArray[np.float64]
    kinds: tuple[str, ...]
    steering: Steering | None = None

    @property
    def total_duration(self) -> float:
        """Length of the whole drive (s)."""
        return float(self.start[-1] + self.duration[-1])


@dataclass(frozen=True)
class Kinematics:
    """Error-free motion at sample times ``t``.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times (s).
    roll, pitch, yaw : ndarray, shape (n,)
        Attitude (rad); ``yaw`` is continuous (not wrapped).
    speed, speed_rate : ndarray, shape (n,)
        Forward speed (m/s) and its rate (m/s²).
    yaw_rate : ndarray, shape (n,)
        Rate of the heading ψ̇ (rad/s); non-zero at rest only when a skid-steer vehicle spins.
    vel_n : ndarray, shape (n, 3)
        Velocity in NED (m/s).
    specific_force_b, rate_b : ndarray, shape (n, 3)
        True specific force (m/s²) and body rate (rad/s) in body FRD.
    engine_on : ndarray of bool, shape (n,)
    roughness : ndarray, shape (n,)
    """

    t: NDArray[np.float64]
    roll: NDArray[np.float64]
    pitch: NDArray[np.float64]
    yaw: NDArray[np.float64]
    speed: NDArray[np.float64]
    speed_rate: NDArray[np.float64]
    yaw_rate: NDArray[np.float64]
    vel_n: NDArray[np.float64]
    specific_force_b: NDArray[np.float64]
    rate_b: NDArray[np.float64]
    engine_on: NDArray[np.bool_]
    roughness: NDArray[np.float64]


def compile_scenario(scenario: Scenario) -> Plan:
    """Turn a segment table into a :class:`Plan`, checking that each segment is drivable.

    Raises
    ------
    ScenarioError
        A segment that cannot be driven from the state the previous ones left (a stop while
        moving, a turn while stopped, a turn too tight for the speed, ...), naming the segment.
    """
    if not scenario.segments:
        raise ScenarioError(f"scenario {scenario.name!r}: no segments")
    if not 0.0 <= scenario.initial_speed <= MAX_SPEED:
        raise ScenarioError(
            f"scenario {scenario.name!r}: initial_speed {scenario.initial_speed:g} m/s is outside "
            f"0-{MAX_SPEED:g} m/s"
        )
    state = np.array([scenario.initial_speed, math.radians(scenario.initial_heading_deg), 0.0, 0.0])
    roughness = scenario.roughness
    rows = []
    t = 0.0
    for number, segment in enumerate(scenario.segments, start=1):
        where = f"scenario {scenario.name!r}, segment {number} ({segment.kind})"
        if segment.roughness is not None:
            if segment.roughness < 0:
                raise ScenarioError(f"{where}: roughness must be >= 0")
            roughness = segment.roughness
        duration, delta, shape, engine_on, ramp = _segment_transition(segment, state, where)
        if not duration > 0:
            raise ScenarioError(f"{where}: duration must be > 0 s (got {duration:g})")
        rows.append(
            (t, duration, state.copy(), delta, shape, ramp, engine_on, roughness, segment.kind)
        )
        state = state + np.where((shape == STEP) | (shape == RAMP), delta, 0.0)
        if state[SPEED] < 1e-9:  # a brake to 0 ends exactly at rest
            state[SPEED] = 0.0
        t += duration
    start, dur, base, dlt, shp, rmp, eng, rough, kinds = zip(*rows, strict=True)
    return Plan(
        start=np.array(start),
        duration=np.array(dur),
        base=np.array(base),
        delta=np.array(dlt),
        shape=np.array(shp, dtype=np.int8),
        ramp=np.array(rmp),
        engine_on=np.array(eng, dtype=bool),
        roughness=np.array(rough),
        kinds=tuple(kinds),
    )


def _need(segment: Segment, name: str, where: str) -> float:
    value = getattr(segment, name)
    if value is None:
        raise ScenarioError(f"{where}: needs {name!r}")
    return float(value)


def _moving_length(segment: Segment, speed: float, where: str) -> float:
    if segment.duration is not None:
        return float(segment.duration)
    if segment.distance is not None:
        return float(segment.distance) / speed
    raise ScenarioError(f"{where}: needs 'duration' (s) or 'distance' (m)")


def _side(segment: Segment, where: str) -> float:
    if segment.direction not in ("left", "right"):
        raise ScenarioError(
            f"{where}: direction must be 'left' or 'right' (got {segment.direction!r})"
        )
    return 1.0 if segment.direction == "right" else -1.0


def _segment_transition(
    segment: Segment, state: NDArray[np.float64], where: str
) -> tuple[float, NDArray[np.float64], NDArray[np.int8], bool, float]:
    """Duration (s), channel amplitudes, shapes, engine state and ramp fraction of a segment."""
    speed = float(state[SPEED])
    delta = np.zeros(4)
    shape = np.full(4, HOLD, dtype=np.int8)
    kind = segment.kind
    if kind == "stop":
        if speed > 0:
            raise ScenarioError(
                f"{where}: the vehicle is moving at {speed:.1f} m/s; "
                "put a 'brake' segment before it"
            )
        engine = segment.engine or "idle"
        if engine not in ("idle", "off"):
            raise ScenarioError(f"{where}: engine must be 'idle' or 'off' (got {engine!r})")
        return _need(segment, "duration", where), delta, shape, engine == "idle", 0.0
    if kind in ("accelerate", "brake"):
        accelerating = kind == "accelerate"
        target = segment.speed if segment.speed is not None else (None if accelerating else 0.0)
        if target is None:
            raise ScenarioError(f"{where}: needs 'speed' (target, m/s)")
        if not 0.0 <= target <= MAX_SPEED:
            raise ScenarioError(f"{where}: speed {target:g} m/s is outside 0-{MAX_SPEED:g} m/s")
        if accelerating and target <= speed:
            raise ScenarioError(
                f"{where}: target speed {target:g} m/s is not above the current {speed:g} m/s"
            )
        if not accelerating and target >= speed:
            raise ScenarioError(
                f"{where}: target speed {target:g} m/s is not below the current {speed:g} m/s"
            )
        peak = (
            segment.accel
            if segment.accel is not None
            else (DEFAULT_ACCEL if accelerating else DEFAULT_DECEL)
        )
        if not 0.0 < peak <= MAX_ACCEL:
            raise ScenarioError(f"{where}: accel {peak:g} m/s² is outside (0, {MAX_ACCEL:g}]")
        change = target - speed
        build_up = segment.ramp if segment.ramp is not None else DEFAULT_RAMP
        if build_up < 0:
            raise ScenarioError(f"{where}: ramp must be >= 0 s")
        if segment.duration is not None:
            duration = float(segment.duration)
            fraction = min(0.5, build_up / duration)
            peak = abs(change) / (duration * (1.0 - fraction))
            if peak > MAX_ACCEL:
                raise ScenarioError(
                    f"{where}: {abs(change):g} m/s in {duration:g} s needs {peak:.1f} m/s², "
                    f"above {MAX_ACCEL:g} m/s²; give it more time"
                )
        else:
            duration = abs(change) / peak + build_up
            if duration < 2.0 * build_up:  # too short to reach the peak: two ramps, no plateau
                duration = 2.0 * abs(change) / peak
            fraction = min(0.5, build_up / duration)
        delta[SPEED], shape[SPEED] = change, RAMP
        return duration, delta, shape, True, fraction
    if kind == "spin":
        if speed > 0:
            raise ScenarioError(
                f"{where}: a spin turns in place; the vehicle is moving at {speed:.1f} m/s, "
                "put a 'brake' segment before it"
            )
        side = _side(segment, where)
        angle = math.radians(segment.angle if segment.angle is not None else DEFAULT_TURN_ANGLE)
        if angle <= 0:
            raise ScenarioError(f"{where}: angle must be > 0 deg; use direction for the side")
        duration = (
            float(segment.duration)
            if segment.duration is not None
            else STEP_PEAK_SLOPE * angle / math.radians(DEFAULT_SPIN_RATE)
        )
        peak = math.degrees(STEP_PEAK_SLOPE * angle / duration) if duration > 0 else math.inf
        if peak > MAX_SPIN_RATE:
            raise ScenarioError(
                f"{where}: {peak:.0f} deg/s peak spin rate exceeds {MAX_SPIN_RATE:g} deg/s; "
                "give it more time"
            )
        delta[YAW], shape[YAW] = side * angle, STEP
        return duration, delta, shape, True, 0.0
    if speed <= 0:
        raise ScenarioError(
            f"{where}: the vehicle is stopped; put an 'accelerate' segment before it"
        )
    if kind == "cruise":
        return _moving_length(segment, speed, where), delta, shape, True, 0.0
    if kind == "turn":
        side = _side(segment, where)
        angle = math.radians(segment.angle if segment.angle is not None else DEFAULT_TURN_ANGLE)
        if angle <= 0:
            raise ScenarioError(f"{where}: angle must be > 0 deg; use direction for the side")
        build_up = segment.ramp
        if build_up is not None and build_up <= 0:
            raise ScenarioError(f"{where}: ramp must be > 0 s")
        if segment.duration is not None:
            duration = float(segment.duration)
            if build_up is not None and not duration > 2.0 * build_up:
                raise ScenarioError(f"{where}: duration must exceed twice the ramp")
            # peak yaw rate: 15/8 Δψ/T for the step, Δψ/(T - ramp) for the constant-rate circle
            held = duration - build_up if build_up is not None else duration / STEP_PEAK_SLOPE
            radius = speed * held / angle
        else:
            radius = segment.radius if segment.radius is not None else DEFAULT_TURN_RADIUS
            if radius <= 0:
                raise ScenarioError(f"{where}: radius must be > 0 m")
            duration = (
                angle * radius / speed + build_up
                if build_up is not None
                else STEP_PEAK_SLOPE * angle * radius / speed
            )
            if build_up is not None and duration < 2.0 * build_up:
                raise ScenarioError(f"{where}: the turn is shorter than twice its ramp")
        lateral = speed**2 / radius
        if lateral > MAX_LATERAL_ACCEL:
            raise ScenarioError(
                f"{where}: {lateral:.1f} m/s² lateral acceleration at {speed:.1f} m/s on a "
                f"{radius:.1f} m radius exceeds {MAX_LATERAL_ACCEL:g} m/s²; "
                "widen the turn or slow down"
            )
        if build_up is None:
            delta[YAW], shape[YAW], fraction = side * angle, STEP, 0.0
        else:
            delta[YAW], shape[YAW], fraction = side * angle, RAMP, build_up / duration
        if segment.bank is not None:
            _check_bank(segment.bank, where)
            delta[ROLL], shape[ROLL] = side * math.radians(segment.bank), PULSE
        return duration, delta, shape, True, fraction
    if kind == "lane_change":
        side = _side(segment, where)
        width = segment.width if segment.width is not None else DEFAULT_LANE_WIDTH
        duration = segment.duration or DEFAULT_LANE_CHANGE_DURATION
        delta[YAW] = side * math.asin(min(1.0, width / (speed * duration * PULSE_AREA)))
        shape[YAW] = PULSE
        return duration, delta, shape, True, 0.0
    if kind == "grade":
        grade = _need(segment, "grade", where)
        if abs(grade) > MAX_GRADE:
            raise ScenarioError(f"{where}: grade {grade:g} % exceeds ±{MAX_GRADE:g} %")
        delta[PITCH], shape[PITCH] = math.atan(grade / 100.0) - state[PITCH], STEP
        return _moving_length(segment, speed, where), delta, shape, True, 0.0
    if kind == "bank":
        bank = _need(segment, "bank", where)
        _check_bank(bank, where)
        delta[ROLL], shape[ROLL] = math.radians(bank) - state[ROLL], STEP
        return _moving_length(segment, speed, where), delta, shape, True, 0.0
    raise ScenarioError(f"{where}: unknown kind {kind!r}")  # pragma: no cover - checked on load


def _check_bank(bank: float, where: str) -> None:
    if abs(bank) > MAX_BANK:
        raise ScenarioError(f"{where}: bank {bank:g} deg exceeds ±{MAX_BANK:g} deg")


def _channels(
    plan: Plan, t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """Channel values, rates and rates of rate at ``t``: arrays (n, 4), and the segment index."""
    index = np.clip(np.searchsorted(plan.start, t, side="right") - 1, 0, len(plan.start) - 1)
    duration = plan.duration[index]
    tau = np.clip((t - plan.start[index]) / duration, 0.0, 1.0)[:, None]
    shape = plan.shape[index]
    delta = plan.delta[index]
    ramp = plan.ramp[index][:, None]
    values = plan.base[index] + delta * shape_value(shape, tau, ramp)
    rates = delta * shape_slope(shape, tau, ramp) / duration[:, None]
    curvatures = delta * shape_curvature(shape, tau, ramp) / duration[:, None] ** 2
    ended = np.broadcast_to(tau, rates.shape) >= 1.0
    rates[ended] = 0.0
    curvatures[ended] = 0.0
    if plan.steering is not None:  # δψ = v / V_REF · S(t), differentiated by the product rule
        wave, slope, bend = plan.steering.wave(t)
        rolling = values[:, SPEED] > 0.0  # a stop's speed may round to -1e-17: no steering there
        v, dv, ddv = (np.where(rolling, x[:, SPEED], 0.0) for x in (values, rates, curvatures))
        values[:, YAW] += v * wave / V_REF
        rates[:, YAW] += (dv * wave + v * slope) / V_REF
        curvatures[:, YAW] += (ddv * wave + 2.0 * dv * slope + v * bend) / V_REF
    return values, rates, curvatures, index


def _velocity(values: NDArray[np.float64]) -> NDArray[np.float64]:
    v, psi, theta = values[:, SPEED], values[:, YAW], values[:, PITCH]
    ct = np.cos(theta)
    return v[:, None] * np.stack([ct * np.cos(psi), ct * np.sin(psi), -np.sin(theta)], axis=1)


def evaluate(
    plan: Plan,
    t: NDArray[np.float64],
    *,
    suspension: Suspension | None = None,
    gravity: float = STANDARD_GRAVITY,
) -> Kinematics:
    """Error-free kinematics of the plan at times ``t`` (s), in closed form.

    With a ``suspension``, the body pitches by ``pitch_gradient · v̇`` and rolls by
    ``-roll_gradient · v ψ̇`` on top of the road's grade and bank; the path does not change.
    """
    t = np.asarray(t, float)
    values, rates, curvatures, index = _channels(plan, t)
    v, psi, theta, phi = (values[:, k] for k in (SPEED, YAW, PITCH, ROLL))
    dv, dpsi, dtheta, dphi = (rates[:, k] for k in (SPEED, YAW, PITCH, ROLL))
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    vel_n = _velocity(values)
    acc_n = np.stack(
        [
            dv * ct * cp + v * (-st * dtheta * cp - ct * sp * dpsi),
            dv * ct * sp + v * (-st * dtheta * sp + ct * cp * dpsi),
            -dv * st - v * ct * dtheta,
        ],
        axis=1,
    )
    acc_n[:, 2] -= gravity
    if suspension is not None:
        ddv, ddpsi = curvatures[:, SPEED], curvatures[:, YAW]
        theta = theta + suspension.pitch_gradient * dv
        dtheta = dtheta + suspension.pitch_gradient * ddv
        phi = phi - suspension.roll_gradient * v * dpsi
        dphi = dphi - suspension.roll_gradient * (dv * dpsi + v * ddpsi)
    c_nb = dcm_from_euler(phi, theta, psi)
    specific_force_b = np.einsum("nji,nj->ni", c_nb, acc_n)
    rate_b = body_rates_from_euler_rates(phi, theta, dphi, dtheta, dpsi)
    return Kinematics(
        t=t,
        roll=phi,
        pitch=theta,
        yaw=psi,
        speed=np.maximum(v, 0.0),
        speed_rate=dv,
        yaw_rate=dpsi,
        vel_n=vel_n,
        specific_force_b=specific_force_b,
        rate_b=rate_b,
        engine_on=plan.engine_on[index],
        roughness=plan.roughness[index],
    )


_GL_NODES = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0


def integrate_position(plan: Plan, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Position in NED (m) at times ``t``, zero at ``t[0]``: ∫ v_n dt by Gauss-Legendre."""
    t = np.asarray(t, float)
    h = np.diff(t)
    increments = np.zeros((h.size, 3))
    for node, weight in zip(_GL_NODES, _GL_WEIGHTS, strict=True):
        values, _, _, _ = _channels(plan, t[:-1] + 0.5 * h * (1.0 + node))
        increments += weight * _velocity(values)
    increments *= h[:, None]
    position = np.zeros((t.size, 3))
    np.cumsum(increments, axis=0, out=position[1:])
    return position


def sample_times(plan: Plan, rate_hz: float) -> NDArray[np.float64]:
    """Sample times ``k / rate_hz`` covering the whole plan (s)."""
    if not rate_hz > 0:
        raise ScenarioError(f"rate must be > 0 Hz (got {rate_hz:g})")
    count = math.floor(plan.total_duration * rate_hz + 1e-9) + 1
    return np.arange(count) / rate_hz


def stop_intervals(t: NDArray[np.float64], moving: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """Maximal intervals ``(t_start, t_end)`` (s) where ``moving`` is false."""
    return [(float(t[a]), float(t[b])) for a, b in intervals(~np.asarray(moving, bool))]
