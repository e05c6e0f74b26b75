"""Mounting: the rotation from sensor axes to the body frame (x forward, y right, z down).

Given by the user as an axis mapping (``"x=-z,y=y,z=x"``: body x is the sensor's −z, ...) or as
three angles (the sensor's roll, pitch, yaw in the body frame, degrees), and applied once, at the
edge, to the accelerometer, gyro and magnetometer.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS
from fuzzynav.errors import FuzzynavError
from fuzzynav.rotations import dcm_from_euler
from fuzzynav.runs import samples
from fuzzynav.sensorlog import SensorLog

_TERM = re.compile(r"^\s*([xyz])\s*=\s*([+-]?)\s*([xyz])\s*$")


def parse_mounting(text: str) -> NDArray[np.float64]:
    """``C_bs`` (sensor → body) from ``"x=-z,y=y,z=x"`` or ``"roll,pitch,yaw"`` (deg).

    Raises
    ------
    FuzzynavError
        Not a permutation with signs, not right-handed, or not three numbers.
    """
    if "=" not in text:
        try:
            angles = [float(v) for v in text.split(",")]
        except ValueError:
            angles = []
        if len(angles) != 3:
            raise FuzzynavError(
                f"mounting {text!r}: give an axis mapping like 'x=-z,y=y,z=x' or three angles "
                f"'roll,pitch,yaw' in degrees"
            )
        return dcm_from_euler(*np.radians(angles))
    matrix = np.zeros((3, 3))
    seen_body, seen_sensor = set(), set()
    for part in text.split(","):
        match = _TERM.match(part)
        if not match:
            raise FuzzynavError(f"mounting {text!r}: {part.strip()!r} is not like 'x=-z'")
        body, sign, sensor = match.groups()
        if body in seen_body or sensor in seen_sensor:
            raise FuzzynavError(f"mounting {text!r}: each axis must appear once on each side")
        seen_body.add(body)
        seen_sensor.add(sensor)
        matrix["xyz".index(body), "xyz".index(sensor)] = -1.0 if sign == "-" else 1.0
    if len(seen_body) != 3:
        raise FuzzynavError(f"mounting {text!r}: map all three body axes x, y, z")
    if np.linalg.det(matrix) < 0:
        raise FuzzynavError(
            f"mounting {text!r}: the mapping is a mirror image (left-handed); flip the sign of one "
            f"axis"
        )
    return matrix


#: Gravity farther than this from the body's z axis (rad): the samples are not in the vehicle's
#: axes (the ROS bag and phone readers then look for a mounting).
MAX_LEVEL_ANGLE = np.radians(30.0)


def off_level(log: SensorLog) -> float:
    """Angle (rad) between the log's mean gravity direction (−f) and its body z (down) axis."""
    mean = log.acc.mean(axis=0)
    return float(np.arccos(np.clip(-mean[2] / np.linalg.norm(mean), -1.0, 1.0)))


def mount_from_speed(
    log: SensorLog, speed_t: NDArray[np.float64], speed: NDArray[np.float64], *, what: str
) -> SensorLog:
    """``log`` turned into the vehicle's axes by :func:`mounting_from_speed`, the estimate
    noted in its description (the run prints it)."""
    estimate = mounting_from_speed(log, speed_t, speed, what=what)
    return apply_mounting(log, estimate.c_bs).noted(estimate.describe())


def apply_mounting(log: SensorLog, c_bs: NDArray[np.float64]) -> SensorLog:
    """A copy of ``log`` with its sensor triads rotated into the body frame by ``C_bs``."""
    imu = log.imu.copy()
    for names in (ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS):
        if all(n in imu.columns for n in names):
            rotated = imu[list(names)].to_numpy() @ np.asarray(c_bs).T
            imu[list(names)] = pd.DataFrame(rotated, columns=list(names))
    applied = np.asarray(c_bs) @ np.asarray(log.metadata.mounting)
    metadata = replace(
        log.metadata, mounting=tuple(tuple(float(v) for v in row) for row in applied)
    )
    return replace(log, imu=imu, metadata=metadata)


@dataclass(frozen=True)
class MountingSettings:
    """What ``--mounting auto`` needs before it answers (docs/real-logs.md).

    Parameters
    ----------
    min_stops : int
        Confirmed stops of at least ``min_stop_s`` needed for down (default 3): their scatter is
        the uncertainty, and one stop on a slope would pass for a tilted sensor.
    min_stop_s : float
        Shortest stop used (s).
    min_events : int
        Straight accelerations or brakings (runs of at least ``window_s`` above
        ``min_acceleration``) needed for forward (default 4).
    min_acceleration : float
        Horizontal force (m/s², ``window_s`` means) that carries a direction.
    max_yaw_rate : float
        Samples turning faster (rad/s) are left out of the forward axis: their force is lateral.
    turn_rate : float
        Samples turning at least this fast (rad/s) vote on the sign through f_right = V ω_down.
    window_s : float
        Averaging window of the specific force and rates (s).
    min_agreement : float
        Share of the departures from rest that must push the same way (default 0.8).
    sign_sigmas : float
        The centripetal vote counts when its sum is this many σ from zero (default 3).
    stop_slope : float
        Prior 1σ (rad) of a stop's slope and camber: the gravity directions of stops scatter
        by the roads they stand on (default 1°, a 1.7 % grade); it counts as
        ``prior_weight`` stops in the scatter, so three stops on level ground are not taken
        for a sensor known to 0.01°.
    prior_weight : float
        How many members the prior counts as.
    systematic : float
        1σ (rad) added in quadrature to each axis for what no scatter shows (default 0.5°): a
        MEMS triad's own axis misalignment (0.2° 1σ per element for the mt9 class, so up to
        0.6° at 3σ) and a road's crown (2 % reads as 1.1° of roll on every stop on one side).
    max_uncertainty : float
        Largest 1σ (rad) of either axis that is still an answer (default 5°).
    """

    min_stops: int = 3
    min_stop_s: float = 2.0
    min_events: int = 4
    min_acceleration: float = 0.5
    max_yaw_rate: float = np.radians(3.0)
    turn_rate: float = np.radians(5.0)
    window_s: float = 1.0
    min_agreement: float = 0.8
    sign_sigmas: float = 3.0
    stop_slope: float = np.radians(1.0)
    prior_weight: float = 3.0
    systematic: float = np.radians(0.5)
    max_uncertainty: float = np.radians(5.0)


@dataclass(frozen=True)
class MountingEstimate:
    """The sensor's orientation in the vehicle, estimated from a drive.

    Attributes
    ----------
    c_bs : ndarray, shape (3, 3)
        Rotation from the log's axes to body FRD.
    angles_deg : tuple of float
        The same as the sensor's roll, pitch, yaw in the body frame (deg).
    down_uncertainty_deg, forward_uncertainty_deg : float
        1σ of the down axis (from the scatter of the stops' gravity directions) and of the
        forward axis in the horizontal plane (from the scatter of the straight accelerations'
        directions), each a standard error widened for its few degrees of freedom, with
        ``MountingSettings.systematic`` added in quadrature (deg).
    stops, events : int
        Stops and straight accelerations or brakings the axes came from.
    sign : str
        Which cues fixed forward's sign (departures from rest, centripetal force in turns).
    """

    c_bs: NDArray[np.float64]
    angles_deg: tuple[float, float, float]
    down_uncertainty_deg: float
    forward_uncertainty_deg: float
    stops: int
    events: int
    sign: str

    def describe(self) -> str:
        roll, pitch, yaw = self.angles_deg
        basis = (
            f"from {self.stops} stops and {self.events} straight accelerations; forward's sign "
            f"from {self.sign}"
            if self.stops or self.events
            else f"from {self.sign}"
        )
        return (
            f"mounting estimate (the sensor in the vehicle, deg): roll {roll:+.2f}, pitch "
            f"{pitch:+.2f}, yaw {yaw:+.2f}; 1σ down {self.down_uncertainty_deg:.2f}°, forward "
            f"{self.forward_uncertainty_deg:.2f}° ({basis})"
        )


def _standard_error(
    deviations: NDArray[np.float64],
    weights: NDArray[np.float64],
    prior: float,
    settings: MountingSettings,
) -> float:
    """1σ (deg) of a weighted mean direction from its members' angular ``deviations`` (rad).

    The members' scatter is pooled with ``prior`` (rad, per member) counted as
    ``settings.prior_weight`` members, the standard error widened so that 3 of it covers what a
    normal 3σ does at those degrees of freedom (Student's t at 99.73 %), and
    ``settings.systematic`` added in quadrature.
    """
    from scipy.stats import t as student

    w = weights / weights.sum()
    count = 1.0 / float(np.sum(w**2))  # effective number of members
    prior_count = settings.prior_weight if prior > 0 else 0.0
    scatter = float(np.sum(w * deviations**2)) * count
    dof = max(count - 1.0 + prior_count, 1.0)
    variance = (scatter + prior_count * prior**2) / dof
    widen = float(student.ppf(0.99865, dof)) / 3.0
    sigma = widen * np.sqrt(variance / count)
    return float(np.degrees(np.hypot(sigma, settings.systematic)))


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def estimate_mounting(
    log: SensorLog,
    stopped: NDArray[np.bool_],
    settings: MountingSettings | None = None,
) -> MountingEstimate:
    """Down from gravity at the stops; forward from the horizontal force of straight
    accelerations and brakings; its sign from the pushes off each stop (a vehicle leaves a stop
    forwards) and from the lateral force in turns (f_right = V ω_down with V > 0). Refuses when
    the evidence is weak or the cues disagree.

    Parameters
    ----------
    log : SensorLog
        In any axes (the estimate is relative to them).
    stopped : ndarray of bool
        Samples at rest (e.g. :func:`fuzzynav.estimate`'s ``moving == 0``).
    settings : MountingSettings, optional

    Raises
    ------
    FuzzynavError
        Too few stops or straight accelerations, no decisive sign, cues that disagree, or an
        uncertainty beyond ``max_uncertainty``; the message says which and to give --mounting.
    """
    from fuzzynav.runs import intervals, moving_average

    settings = settings or MountingSettings()
    source = log.metadata.source or "log"
    fix = "give --mounting (an axis mapping or three angles)"
    rate = log.metadata.rate_hz
    length = samples(settings.window_s, rate)
    stops = [(a, b) for a, b in intervals(stopped) if log.t[b] - log.t[a] >= settings.min_stop_s]
    if len(stops) < settings.min_stops:
        raise FuzzynavError(
            f"{source}: {len(stops)} confirmed stop(s) of {settings.min_stop_s:g} s or more, "
            f"{settings.min_stops} needed to find down with a known uncertainty; {fix}"
        )
    downs = np.array([-_unit(log.acc[a : b + 1].mean(axis=0)) for a, b in stops])
    down = _unit(downs.mean(axis=0))
    spread = np.arccos(np.clip(downs @ down, -1.0, 1.0))
    down_sigma = _standard_error(spread, np.ones(len(stops)), settings.stop_slope, settings)

    force = moving_average(log.acc, length)
    gyr = moving_average(log.gyr, length)
    horizontal = force - np.outer(force @ down, down)
    yaw_rate = gyr @ down
    straight = (
        (~stopped)
        & (np.linalg.norm(horizontal, axis=1) > settings.min_acceleration)
        & (np.abs(yaw_rate) < settings.max_yaw_rate)
    )
    events = [(a, b) for a, b in intervals(straight) if b - a + 1 >= length]
    if len(events) < settings.min_events:
        raise FuzzynavError(
            f"{source}: {len(events)} straight acceleration(s) or braking(s) above "
            f"{settings.min_acceleration:g} m/s², {settings.min_events} needed to find forward; "
            f"{fix}"
        )
    pushes_h = np.array([horizontal[a : b + 1].mean(axis=0) for a, b in events])
    # an event weighs as its force squared times its length: the principal axis of the forces
    weight = np.sum(pushes_h**2, axis=1) * np.array([b - a + 1 for a, b in events])
    axes = pushes_h / np.linalg.norm(pushes_h, axis=1)[:, None]
    _, vectors = np.linalg.eigh((axes * weight[:, None]).T @ axes)
    forward = vectors[:, -1]
    # each event's direction as an angle about down from the common axis (sign-free)
    right = _unit(np.cross(down, forward))
    angles = np.arctan2(axes @ right, axes @ forward)
    angles = (angles + 0.5 * np.pi) % np.pi - 0.5 * np.pi
    forward_sigma = _standard_error(angles, weight, 0.0, settings)

    votes, cues = [], []
    pushes = []
    for _, b in stops:
        if b + 1 >= len(log):
            continue
        span = slice(b + 1, min(len(log), b + 1 + samples(3.0, rate, least=0)))
        push = float(np.mean(horizontal[span] @ forward))
        if abs(push) > 0.5 * settings.min_acceleration:
            pushes.append(np.sign(push))
    if len(pushes) >= 2:
        share = max(np.mean(np.array(pushes) > 0), np.mean(np.array(pushes) < 0))
        if share < settings.min_agreement:
            raise FuzzynavError(
                f"{source}: the departures from rest disagree on forward ({100 * share:.0f} % "
                f"push one way, {100 * settings.min_agreement:.0f} % needed); {fix}"
            )
        votes.append(1.0 if np.mean(pushes) > 0 else -1.0)
        cues.append(f"{len(pushes)} departures from rest")
    turning = (~stopped) & (np.abs(yaw_rate) >= settings.turn_rate)
    if turning.sum() >= 3 * length:
        product = (horizontal[turning] @ right) * yaw_rate[turning]
        independent = turning.sum() / length
        z = float(product.mean() / (product.std() / np.sqrt(independent) + 1e-12))
        if abs(z) >= settings.sign_sigmas:
            votes.append(float(np.sign(z)))
            cues.append(f"the lateral force of {turning.sum() / rate:.0f} s of turns")
    if not votes:
        raise FuzzynavError(
            f"{source}: nothing tells forward from backward (fewer than 2 departures from rest "
            f"and no decisive turn); {fix}"
        )
    if len(set(votes)) > 1:
        raise FuzzynavError(
            f"{source}: the departures from rest and the lateral force in turns disagree on "
            f"which way is forward; {fix}"
        )
    if votes[0] < 0:
        forward = -forward
    worst = max(down_sigma, forward_sigma)
    if np.radians(worst) > settings.max_uncertainty:
        raise FuzzynavError(
            f"{source}: the mounting is uncertain by {worst:.1f}° (1σ; "
            f"{np.degrees(settings.max_uncertainty):g}° allowed): the stops or the accelerations "
            f"disagree; {fix}"
        )
    right = _unit(np.cross(down, forward))
    forward = np.cross(right, down)
    c_bs = np.stack([forward, right, down])  # rows: body axes in the log's axes
    from fuzzynav.rotations import euler_from_dcm

    roll, pitch, yaw = (float(np.degrees(a)) for a in euler_from_dcm(c_bs))
    return MountingEstimate(
        c_bs=c_bs,
        angles_deg=(roll, pitch, yaw),
        down_uncertainty_deg=float(down_sigma),
        forward_uncertainty_deg=float(forward_sigma),
        stops=len(stops),
        events=len(events),
        sign=" and ".join(cues),
    )


def level_axes(log: SensorLog) -> NDArray[np.float64]:
    """A rotation (log axes → axes with z along the log's mean specific force reversed, i.e.
    roughly down) for a first pass of stop detection on a log of unknown mounting."""
    down = -_unit(log.acc.mean(axis=0))
    helper = np.eye(3)[int(np.argmin(np.abs(down)))]
    forward = _unit(np.cross(np.cross(down, helper), down))
    right = np.cross(down, forward)
    return np.stack([forward, right, down])


def auto_mounting(
    log: SensorLog, settings=None, mounting: MountingSettings | None = None
) -> MountingEstimate:
    """``--mounting auto``: stops from the estimator on roughly levelled axes, then
    :func:`estimate_mounting` relative to the log's own axes.

    ``settings`` are the estimator's (:class:`fuzzynav.estimator.EstimatorSettings`).
    """
    from fuzzynav.estimator import estimate

    levelled = apply_mounting(log, level_axes(log))
    moving = estimate(levelled, settings).estimates["moving"].to_numpy()
    return estimate_mounting(log, moving == 0, mounting)


def mounting_from_speed(
    log: SensorLog,
    speed_t: NDArray[np.float64],
    speed: NDArray[np.float64],
    settings: MountingSettings | None = None,
    *,
    what: str = "the reference speed",
) -> MountingEstimate:
    """The mounting from a speed the vehicle measured itself (wheel odometry, CAN): the sensed
    force is fitted, per log axis, as

        f = G + v̇ F + V ω L,

    ``settings.window_s`` means of the force, the speed and its derivative, with ω the rate about
    the mean gravity direction. Down is −G, forward the part of F across it, and L, the lateral
    axis, must agree with down × forward (an independent check of forward's sign: a turn pushes
    the sensor outwards whatever its accelerations did).

    Parameters
    ----------
    log : SensorLog
        In any axes.
    speed_t, speed : ndarray
        The speed's times (s, the log's clock) and values (m/s, forwards positive).
    settings : MountingSettings, optional
        ``window_s``, ``systematic`` and ``max_uncertainty`` apply.
    what : str
        The speed's name, for the messages.

    Raises
    ------
    FuzzynavError
        The speed barely changes or turns, the fitted forward or lateral response is too weak
        (below half its expected size), the lateral axis contradicts forward, or the result is
        uncertain beyond ``max_uncertainty``; the message says which and to give --mounting.
    """
    from fuzzynav.runs import moving_average

    settings = settings or MountingSettings()
    source = log.metadata.source or "log"
    fix = "give --mounting (an axis mapping or three angles)"
    t = log.t
    length = samples(settings.window_s, log.metadata.rate_hz)
    force = moving_average(log.acc, length)
    inside = (t >= speed_t[0]) & (t <= speed_t[-1])
    v = moving_average(np.interp(t, speed_t, speed), length)
    accel = np.gradient(v, t)
    rates = moving_average(log.gyr, length)
    down = -_unit(force[inside].mean(axis=0))
    for _ in range(2):  # ω about the current down, then down from the fit
        turn = v * (rates @ down)
        signal = max(np.std(accel[inside]), np.std(turn[inside]))
        if signal * np.sqrt(inside.sum() / length) < 1.0:
            raise FuzzynavError(
                f"{source}: {what} barely changes and the vehicle barely turns "
                f"({signal:.3f} m/s² 1σ): the sensed force follows it too weakly to find "
                f"forward; {fix}"
            )
        design = np.column_stack([np.ones(len(t)), accel, turn])[inside]
        coef, *_ = np.linalg.lstsq(design, force[inside], rcond=None)
        down = -_unit(coef[0])
    residual = force[inside] - design @ coef
    effective = inside.sum() / length  # window means are correlated over a window
    covariance = np.linalg.pinv(design.T @ design)
    noise = residual.var(axis=0).mean() * inside.sum() / effective
    # forward as an angle about down, from F directly and from L (90° to its right)
    e1 = _unit(np.cross(np.cross(down, np.eye(3)[int(np.argmin(np.abs(down)))]), down))
    e2 = np.cross(down, e1)
    cues = []
    for k, offset, name in ((1, 0.0, "accelerations"), (2, 0.5 * np.pi, "turns")):
        size = float(np.hypot(coef[k] @ e1, coef[k] @ e2))
        sigma = float(np.sqrt(noise * covariance[k, k])) / max(size, 1e-9)
        if size >= 0.5 and sigma < np.radians(30.0):
            angle = float(np.arctan2(coef[k] @ e2, coef[k] @ e1)) - offset
            cues.append((angle, sigma, name, size))
    if not cues:
        raise FuzzynavError(
            f"{source}: the sensed force follows {what} too weakly in its changes and its turns "
            f"to find forward; {fix}"
        )
    if len(cues) == 2:
        (a1, s1, *_), (a2, s2, *_) = cues
        gap = float(np.remainder(a2 - a1 + np.pi, 2 * np.pi) - np.pi)
        if abs(gap) > 3.0 * np.hypot(s1, s2) + 3.0 * settings.systematic:
            raise FuzzynavError(
                f"{source}: {what}'s accelerations and the force in its turns put forward "
                f"{np.degrees(abs(gap)):.0f}° apart; {fix}"
            )
        w1, w2 = 1.0 / s1**2, 1.0 / s2**2
        angle = a1 + gap * w2 / (w1 + w2)
        forward_sigma = 1.0 / np.sqrt(w1 + w2)
    else:
        angle, forward_sigma = cues[0][0], cues[0][1]
    forward = np.cos(angle) * e1 + np.sin(angle) * e2
    right = np.cross(down, forward)
    down_sigma = np.sqrt(noise * covariance[0, 0]) / np.linalg.norm(coef[0])
    forward_sigma = float(np.degrees(np.hypot(forward_sigma, settings.systematic)))
    down_sigma = float(np.degrees(np.hypot(down_sigma, settings.systematic)))
    worst = max(down_sigma, forward_sigma)
    if np.radians(worst) > settings.max_uncertainty:
        raise FuzzynavError(
            f"{source}: the mounting from {what} is uncertain by {worst:.1f}° (1σ; "
            f"{np.degrees(settings.max_uncertainty):g}° allowed); {fix}"
        )
    basis = " and ".join(
        f"its {name} ({np.degrees(sigma):.1f}° 1σ, gain {size:.2f})"
        for _, sigma, name, size in cues
    )
    forward = np.cross(right, down)
    c_bs = np.stack([forward, right, down])
    from fuzzynav.rotations import euler_from_dcm

    roll, pitch, yaw = (float(np.degrees(a)) for a in euler_from_dcm(c_bs))
    return MountingEstimate(
        c_bs=c_bs,
        angles_deg=(roll, pitch, yaw),
        down_uncertainty_deg=down_sigma,
        forward_uncertainty_deg=forward_sigma,
        stops=0,
        events=0,
        sign=f"{what}: {basis}",
    )
