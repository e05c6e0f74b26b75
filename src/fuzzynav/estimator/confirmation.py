"""Stops that physics confirms (beyond the paper): the rules propose a stop, the sensors dispose.

Table 2 turns the fuzzy rating into candidate stops. A quiet vehicle on a smooth road can read
"Stop" while it cruises, so each candidate is tested against what a vehicle at rest must show,
in the spirit of the zero-velocity detectors of inertial navigation (Skog et al. 2010):

* **rotation**: a vehicle at rest does not turn. Its gyros read their bias alone, so the
  candidate's mean rate on every axis must agree with the bias the other candidates show (a
  duration-weighted median, robust to a minority of false ones) within ``max_residual_rate``;
  a log with one candidate compares its yaw rate with ``max_gyro_bias``, the band a MEMS turn-on
  bias lies in, and its roll and pitch rates with the wider ``max_tilt_gyro_bias`` (a land
  vehicle does not turn steadily about those);
* **stillness**: a moving vehicle pitches and rolls on its suspension; the scatter of its gyro
  rates, averaged over 0.2 s against engine vibration, over 1 s (:func:`.adaptation.rate_scatter`)
  has a median over the candidate of at most ``max_rate_scatter``;
* **shaking like the log's stops**: a vehicle creeping at walking pace is quiet, but the road
  still shakes it more than its engine does at rest. The candidate's median scatter of gyro rates
  and of specific force (both averaged over 0.2 s, over 1 s) is compared with the same scatter
  of the log's candidates as a whole (their duration-weighted median, a stop in any log that
  spends more time stopped than creeping); the geometric mean of the two ratios must stay below
  ``max_relative_shake``. Where the log's vibration adaptation finds a rough vehicle, the
  absolute ``max_rate_scatter`` grows with it;
* **quieter than the log's motion**: the same two scatters over those of the samples that
  certainly move (gyro scatter above ``vibration.active_rate_std``), their geometric mean at most
  ``max_motion_shake``; this needs no other stop, and catches a smooth car cruising slowly in a
  log that never stops;
* **centripetal force**: where the candidate's yaw rate varies, the lateral force of a moving
  vehicle follows it, f_y ≈ V ω_z; the least-squares V over the candidate must stay below
  ``max_centripetal_speed``;
* **the motion model**: speed reaches zero only by braking. The forward force since the last
  confirmed rest (or the log's start, at a known initial speed), less gravity along a pitch the
  gyros carry from there (their bias taken as the candidate's mean rate, as it is if the
  vehicle is at rest), integrates to the speed the vehicle arrives with (eq. 7); it must be
  below ``max_arrival_speed`` plus ``arrival_sigmas`` times the integration's own uncertainty,
  which grows with the time since that rest;
* **the tilt**: a vehicle comes to rest at the tilt its gyros carried it to. The candidate's
  roll and pitch from its averaged specific force (eq. 4-5) must agree with those the gyros
  integrate from the last confirmed rest within ``max_tilt_jump`` plus ``arrival_sigmas`` times
  the carried tilt's uncertainty: a steady acceleration (a robot moving off after a spin) reads as
  a tilt of a/g that no rotation produced.

Before the checks, each candidate loses the samples at its ends that rotate (``trim_rate``) or
accelerate (``trim_force``): a vehicle creeping off turns and pushes before its accumulated jerk
rises. A rejected candidate is reported
with its reason and its samples count as moving: it never
gives a tilt, a heading or a drift rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.conventions import STANDARD_GRAVITY
from fuzzynav.estimator.adaptation import rate_scatter
from fuzzynav.estimator.euler import integrate_gyros, tilt_from_specific_force
from fuzzynav.runs import intervals, moving_average, samples


@dataclass(frozen=True)
class StopCheckSettings:
    """The physical checks a candidate stop must pass (docs/estimator.md gives the
    distributions behind each default).

    Parameters
    ----------
    enabled : bool
        Apply the checks (False is the paper: every Table 2 stop is a stop).
    max_residual_rate : float
        Largest |mean rate − bias| (rad/s) on any gyro axis during a stop; default 0.3 °/s. At
        rest the residual is the in-run bias change and noise: at most 0.06 °/s over simulated
        mt9 and phone stops and 0.03 °/s between the real drives' stops; a turn is above 1 °/s.
    max_gyro_bias : float
        With a single candidate there is no other stop to compare with: its mean yaw rate (rad/s)
        must lie within this band of plausible MEMS turn-on biases (default 1.5 °/s, three times
        the mt9 grade's 0.5 °/s 1σ; "a candidate at 2 °/s of yaw is not a stop").
    max_tilt_gyro_bias : float
        The same for the roll and pitch gyros (rad/s; default 3 °/s, as
        ``integrity.max_drift_rate``). A land vehicle cannot turn about them at a steady rate for
        seconds, its accelerometers would see the tilt change, so a steady rate there is bias, and
        the band is the largest bias a MEMS grade has: a phone's 0.7 °/s 1σ reaches 1.57 °/s on
        `highway`/compact/phone seed 14, which ``max_gyro_bias`` rejected, leaving the drive with
        no stop and its heading 117° RMS off.
    trim_rate : float
        A candidate's first and last samples whose gyro rates, averaged over
        ``yaw_smoothing_s``, differ from the candidate's median by more than this (rad/s, any
        axis) are moving: the vehicle turns as it creeps off or rolls in (default 1 °/s, ten
        times the 0.5-s averaged rate noise of a still mt9 gyro, 0.07 °/s, and three times the
        real drives' idling scatter).
    trim_force : float
        Likewise for the specific force (m/s², any axis): a vehicle moving off or rolling in
        accelerates before its vibration shows it (default 0.15 m/s²: three times the largest
        0.5-s averaged idling scatter of the simulated vehicles, 0.05 m/s² for the van, and of
        the real drives' stops, 0.03-0.06 m/s² over 1 s unaveraged; a gentle 0.4 m/s² start
        passes it within 0.6 s).
    trim_still_s : float
        The trimmed stop begins and ends with a still run at least this long (s); a brief jolt
        inside a stop (a door, a hand on the phone) stays inside it.
    max_rate_scatter : float
        Largest median 1-s scatter (rad/s, norm over the axes) of the 0.2-s averaged gyro rates
        during a stop; default 0.008 rad/s: the 99th percentile of simulated stopped samples and
        twice the largest median of a real or simulated stop (0.0016-0.0044); the real drives'
        moving medians are 0.017-0.053, and the smooth comma2k19 highway minute's false
        candidates (fixed breakpoints) 0.012-0.013.
    max_relative_shake : float
        Largest geometric mean of the candidate's gyro and specific-force scatter over the log's
        candidates' median (dimensionless; default 1.35). Over the matrix (every scenario,
        vehicle and grade, seeds 1-2, 783 true and 146 false candidates) true stops reach 1.16
        and creeping or moving ones start at 1.56; docs/estimator.md gives the distributions.
        Applied with ``min_relative_candidates`` candidates or more.
    short_candidate_s : float
        A candidate shorter than this (s, after trimming) has two or three 1-s windows, and its
        median scatter is as uncertain as the gap between a stop and a crawl: over seeds 1-10 of
        the matrix, true stops of 1.5-2.5 s reach 1.28 and crawls' tails come down to 1.31.
    max_relative_shake_short : float
        ``max_relative_shake`` for a short candidate (default 1.2). A missed short stop costs its
        zero-velocity update, a false one sets the speed to zero at walking pace: at 1.2, 2 of 165
        short true stops (both of 2 s, at 1.28) are rejected and none of 207 short moving ones is
        accepted.
    max_motion_shake : float
        Largest geometric mean of the candidate's gyro and specific-force scatter over the medians
        of the log's certain motion (default 0.45). Simulated true stops reach 0.35 (the van's
        rough idle; every vehicle, grade and scenario, seeds 1-2, and seeds 1-5 at 10, 40 and 100
        Hz), the real drives' stops 0.04-0.13; the moving candidates every other check accepted
        (a smooth sedan at 4 m/s sampled at 40 Hz, `cruise`) 0.55 and above.
    min_relative_candidates : int
        Fewest candidates whose median makes a reference for ``max_relative_shake``.
    min_relative_rest_s : float
        Online, the reference is the stops accepted so far (the geometric mean of their samples'
        scatter): accepted stops that last this long together (s) are a reference too, before
        ``min_relative_candidates`` of them (default 10 s: ten 1-s scatter windows; on `creep`
        the compact's first crawl, 15 s after the log's first stop, was accepted as a stop on
        every seed while the reference waited for three stops).
    min_yaw_spread : float
        The centripetal test applies where the yaw rate, averaged over ``yaw_smoothing_s``,
        scatters by at least this much (rad/s, std) during the candidate; default 0.5 °/s, five
        times what a still gyro's 0.5-s means scatter by.
    yaw_smoothing_s : float
        Averaging of the yaw rate and lateral force for the centripetal test (s).
    max_centripetal_speed : float
        Largest speed (m/s) that the lateral force's response to the yaw rate may show
        (f_y ≈ V ω_z); default 1 m/s.
    max_arrival_speed : float
        Largest speed (m/s) the motion model may arrive at a stop with, before its uncertainty
        is added (default 1.5 m/s).
    arrival_accel_uncertainty : float
        1σ error (m/s²) of the forward force less gravity: accelerometer bias and the tilt of the
        last rest (default 0.05 m/s²: phone bias, 0.3° of tilt).
    arrival_rate_uncertainty : float
        1σ error (rad/s) of the pitch rate carried from the last rest (default 0.05 °/s: the
        grades' in-run bias change plus what eq. 13 cannot see).
    arrival_sigmas : float
        How many σ of that uncertainty the arrival speed may exceed ``max_arrival_speed`` by (and
        the tilt ``max_tilt_jump``).
    max_tilt_jump : float
        Largest difference (rad, roll or pitch) between a candidate's static tilt and the tilt the
        gyros carried from the last confirmed rest, before the carried tilt's uncertainty
        (``arrival_rate_uncertainty`` over the time since the rest, and the pitch gyro's random
        walk) is added; default 1°, docs/estimator.md gives the measured distributions.
    """

    enabled: bool = True
    max_residual_rate: float = math.radians(0.3)
    max_gyro_bias: float = math.radians(1.5)
    max_tilt_gyro_bias: float = math.radians(3.0)
    trim_rate: float = math.radians(1.0)
    trim_force: float = 0.15
    trim_still_s: float = 1.0
    max_rate_scatter: float = 0.008
    max_relative_shake: float = 1.35
    short_candidate_s: float = 2.5
    max_relative_shake_short: float = 1.2
    min_relative_candidates: int = 3
    min_relative_rest_s: float = 10.0
    max_motion_shake: float = 0.45
    min_yaw_spread: float = math.radians(0.5)
    yaw_smoothing_s: float = 0.5
    max_centripetal_speed: float = 1.0
    max_arrival_speed: float = 1.5
    arrival_accel_uncertainty: float = 0.05
    arrival_rate_uncertainty: float = math.radians(0.05)
    arrival_sigmas: float = 3.0
    max_tilt_jump: float = math.radians(1.0)


@dataclass(frozen=True)
class Candidate:
    """One candidate stop ``start..end`` (sample indices, inclusive) and the checks' verdict.

    ``reason`` is empty for a confirmed stop; ``residual_rate``, ``rate_scatter`` (rad/s),
    ``centripetal_speed``, ``arrival_speed`` (m/s), ``tilt_jump`` (rad), ``relative_shake`` and
    ``motion_shake`` (dimensionless) are what the checks measured (NaN where a check did not
    apply).
    """

    start: int
    end: int
    reason: str
    residual_rate: float
    rate_scatter: float
    centripetal_speed: float
    arrival_speed: float
    tilt_jump: float = math.nan
    relative_shake: float = math.nan
    motion_shake: float = math.nan

    @property
    def confirmed(self) -> bool:
        return not self.reason


def _trim(
    a: int,
    b: int,
    smooth_rates: NDArray[np.float64],
    smooth_force: NDArray[np.float64],
    bands: tuple[float, float],
    least: int,
) -> tuple[int, int, bool]:
    """``a..b`` from its first to its last run of at least ``least`` samples that neither rotate
    beyond ``bands[0]`` (rad/s) from the candidate's median rate nor push beyond ``bands[1]``
    (m/s²) from its median specific force: what rotates or accelerates at its ends moves. The
    flag is False for a candidate without such a run: it is never still (its span is kept)."""
    span = slice(a, b + 1)
    rotation = np.abs(smooth_rates[span] - np.median(smooth_rates[span], axis=0)).max(axis=1)
    force = np.abs(smooth_force[span] - np.median(smooth_force[span], axis=0)).max(axis=1)
    still = (rotation <= bands[0]) & (force <= bands[1])
    runs = [run for run in intervals(still) if run[1] - run[0] + 1 >= least]
    if not runs:
        return a, b, False
    return a + runs[0][0], a + runs[-1][1], True


def _weighted_median(means: NDArray[np.float64], weights: NDArray[np.float64]) -> NDArray:
    """Weighted median of each column of ``means`` (the candidates' mean rates, rad/s, or any
    per-candidate levels) with weights ``weights`` (their durations)."""
    out = np.empty(means.shape[1])
    for k in range(means.shape[1]):
        order = np.argsort(means[:, k])
        cumulative = np.cumsum(weights[order])
        out[k] = means[order[np.searchsorted(cumulative, 0.5 * cumulative[-1])], k]
    return out


#: Scatter below which a sensor is taken as still for :func:`_shake_levels` (rad/s, m/s²):
#: under any MEMS gyro's or accelerometer's own noise over 0.2 s, it keeps the ratio finite.
SCATTER_FLOOR = (1e-4, 1e-3)


def _shake_levels(
    rate_shake: NDArray[np.float64],
    force_scatter: NDArray[np.float64],
    candidates: list[tuple[int, int]],
) -> NDArray[np.float64]:
    """Each candidate's median gyro scatter ``rate_shake`` (rad/s) and median specific-force
    scatter (m/s², per sample in ``force_scatter``), (k, 2), at least ``SCATTER_FLOOR``."""
    force = np.array([np.median(force_scatter[a : b + 1]) for a, b in candidates])
    return np.maximum(np.stack([rate_shake, force], axis=1), SCATTER_FLOOR)


def _relative_shake(
    levels: NDArray[np.float64], durations: NDArray[np.float64], settings: StopCheckSettings
) -> NDArray[np.float64]:
    """Each candidate's geometric mean of its :func:`_shake_levels` over the candidates'
    duration-weighted medians; NaN with fewer than ``min_relative_candidates`` candidates."""
    if len(levels) < settings.min_relative_candidates:
        return np.full(len(levels), math.nan)
    reference = _weighted_median(levels, durations)
    return np.sqrt(np.prod(levels / reference, axis=1))


def angle_random_walk(t: NDArray[np.float64], rate: NDArray[np.float64]) -> float:
    """Angle random walk (rad/√s) of one gyro axis from its sample-to-sample differences: for
    white rate noise of density N, std(Δω) = N √(2/Δt). Over a whole drive this also counts the
    vibration a log sampled below its bandwidth aliases, which integrates like noise too."""
    if rate.size < 3:
        return 0.0
    dt = float(np.median(np.diff(t)))
    return float(np.std(np.diff(rate))) * math.sqrt(dt / 2.0)


def _centripetal_speed(
    lateral: NDArray[np.float64], yaw_rate: NDArray[np.float64], min_spread: float
) -> float:
    """Least-squares V of f_y ≈ V ω_z + c over a candidate (m/s); NaN where ω_z barely varies."""
    spread = float(np.std(yaw_rate))
    if yaw_rate.size < 3 or spread < min_spread:
        return math.nan
    dw = yaw_rate - yaw_rate.mean()
    return abs(float(dw @ (lateral - lateral.mean()) / (dw @ dw)))


def confirm_stops(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    candidates: list[tuple[int, int]],
    settings: StopCheckSettings,
    *,
    rate_hz: float,
    initial_speed: float | None,
    initial_tilt: tuple[float, float],
    scatter: NDArray[np.float64] | None = None,
    vibration_scale: float = 1.0,
    motion: tuple[float, float] | None = None,
    force_scatter: NDArray[np.float64] | None = None,
) -> list[Candidate]:
    """Test each candidate stop against the physical checks of the module docstring.

    Parameters
    ----------
    t, acc, gyr : ndarray
        Times (s), specific force (m/s²) and body rates (rad/s), body axes.
    candidates : list of (int, int)
        Table 2's stops, in time order.
    settings : StopCheckSettings
    rate_hz : float
        The log's rate (Hz).
    initial_speed : float or None
        Speed (m/s) at the first sample of a log that starts moving, when the reference gives
        it; None where it is unknown (the motion model then starts at the first confirmed stop).
    initial_tilt : (float, float)
        Roll and pitch (rad) at the first sample of a log that starts moving.
    scatter : ndarray, shape (n,), optional
        :func:`.adaptation.rate_scatter` of ``gyr`` with 0.2-s smoothing, when the caller has it.
    vibration_scale : float
        The log's vibration adaptation (:func:`.adaptation.adapt_to_vibration`); above 1 (a
        rough vehicle) it scales ``max_rate_scatter``.
    motion : (float, float), optional
        The log's certain motion's median gyro (rad/s) and force (m/s²) scatter
        (:func:`.adaptation.motion_shake`) for ``max_motion_shake``; None leaves it out.
    force_scatter : ndarray, shape (n,), optional
        :func:`.adaptation.rate_scatter` of ``acc`` with 0.2-s smoothing, when the caller has it.
    """
    if not candidates:
        return []
    if not settings.enabled:
        return [Candidate(a, b, "", math.nan, math.nan, math.nan, math.nan) for a, b in candidates]
    smoothing = samples(settings.yaw_smoothing_s, rate_hz)
    smooth_rates = moving_average(gyr, smoothing)
    least = samples(settings.trim_still_s, rate_hz)
    smooth_force = moving_average(acc, smoothing)
    bands = (settings.trim_rate, settings.trim_force)
    trimmed = [_trim(a, b, smooth_rates, smooth_force, bands, least) for a, b in candidates]
    candidates = [(a, b) for a, b, _ in trimmed]
    steady = np.array([still for *_, still in trimmed])
    means = np.array([gyr[a : b + 1].mean(axis=0) for a, b in candidates])
    durations = np.array([t[b] - t[a] + 1.0 / rate_hz for a, b in candidates])
    if len(candidates) == 1:
        bias = np.zeros(3)
        band = np.array([settings.max_tilt_gyro_bias] * 2 + [settings.max_gyro_bias])
        band_names = ["max_tilt_gyro_bias"] * 2 + ["max_gyro_bias"]
    else:
        keep = steady.copy() if steady.any() else np.ones(len(candidates), bool)
        for _ in range(3):  # the median of the candidates that agree with it
            bias = _weighted_median(means[keep], durations[keep])
            keep = steady & (np.abs(means - bias).max(axis=1) <= settings.max_residual_rate)
            if not keep.any():
                keep[np.argmax(durations)] = True
        band = np.full(3, settings.max_residual_rate)
        band_names = ["max_residual_rate"] * 3
    if scatter is None:
        scatter = rate_scatter(gyr, rate_hz, 0.2)
    shaking = np.array([np.median(scatter[a : b + 1]) for a, b in candidates])
    if force_scatter is None:
        force_scatter = rate_scatter(acc, rate_hz, 0.2)
    levels = _shake_levels(shaking, force_scatter, candidates)
    relative = _relative_shake(levels, durations, settings)
    if motion is None:
        of_motion = np.full(len(candidates), math.nan)
    else:
        of_motion = np.sqrt(np.prod(levels / np.maximum(motion, SCATTER_FLOOR), axis=1))
    max_scatter = settings.max_rate_scatter * max(1.0, vibration_scale)
    walk = angle_random_walk(t, gyr[:, 1])
    yaw_rate = smooth_rates[:, 2]
    lateral = moving_average(acc[:, 1], smoothing)

    out: list[Candidate] = []
    rest_end = None  # last sample of the last confirmed stop
    speed0 = initial_speed
    for (a, b), mean, still, shake, loud, duration, moving_like in zip(
        candidates, means, steady, shaking, relative, durations, of_motion, strict=True
    ):
        residuals = np.abs(mean - bias)
        residual = float(residuals.max())
        beyond = int(np.argmax(residuals / band))
        short = duration < settings.short_candidate_s
        loudest = settings.max_relative_shake_short if short else settings.max_relative_shake
        centripetal = _centripetal_speed(
            lateral[a : b + 1], yaw_rate[a : b + 1], settings.min_yaw_spread
        )
        arrival, allowed, jump, jump_allowed = _arrival(
            t, acc, gyr, mean, (a, b), rest_end, speed0, initial_tilt, walk, settings
        )
        reasons = []
        if not still:
            reasons.append(
                f"never still for {settings.trim_still_s:g} s: it rotates beyond "
                f"stop_checks.trim_rate = {math.degrees(settings.trim_rate):g} °/s or accelerates "
                f"beyond stop_checks.trim_force = {settings.trim_force:g} m/s² throughout"
            )
        if residuals[beyond] > band[beyond]:
            reasons.append(
                f"rotating: {math.degrees(residuals[beyond]):.2f} °/s about {'xyz'[beyond]} beyond "
                f"the gyro bias (stop_checks.{band_names[beyond]} = "
                f"{math.degrees(band[beyond]):.2f} °/s)"
            )
        if shake > max_scatter:
            scaled_by = (
                f" × {vibration_scale:.2f} for a rough vehicle"
                if max_scatter > settings.max_rate_scatter
                else ""
            )
            reasons.append(
                f"rotation scatters by {shake:.3f} rad/s as a moving vehicle's does "
                f"(stop_checks.max_rate_scatter = {settings.max_rate_scatter:g} rad/s{scaled_by})"
            )
        if loud > loudest:
            name = "max_relative_shake_short" if short else "max_relative_shake"
            reasons.append(
                f"it shakes {loud:.2f} times as much as the log's stops do, as a creeping vehicle "
                f"does (stop_checks.{name} = {loudest:g})"
            )
        if moving_like > settings.max_motion_shake:
            reasons.append(
                f"it shakes {moving_like:.2f} as much as the log's certain motion does, as a "
                f"moving vehicle does (stop_checks.max_motion_shake = "
                f"{settings.max_motion_shake:g})"
            )
        if math.isfinite(centripetal) and centripetal > settings.max_centripetal_speed:
            reasons.append(
                f"centripetal force of {centripetal:.1f} m/s in the turn "
                f"(stop_checks.max_centripetal_speed = {settings.max_centripetal_speed:g} m/s)"
            )
        if math.isfinite(arrival) and arrival > allowed:
            reasons.append(
                f"arrives at {arrival:.1f} m/s without braking to rest "
                f"(allowed {allowed:.1f} m/s by stop_checks.max_arrival_speed and its uncertainty)"
            )
        if math.isfinite(jump) and jump > jump_allowed:
            reasons.append(
                f"its tilt is {math.degrees(jump):.1f}° from the one the gyros carried from the "
                f"last rest (allowed {math.degrees(jump_allowed):.1f}° by "
                "stop_checks.max_tilt_jump and its uncertainty): a steady acceleration, not gravity"
            )
        candidate = Candidate(
            a,
            b,
            "; ".join(reasons),
            residual,
            float(shake),
            centripetal,
            arrival,
            jump,
            loud,
            float(moving_like),
        )
        out.append(candidate)
        if candidate.confirmed:
            rest_end, speed0 = b, 0.0
    return out


def _arrival(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    bias: NDArray[np.float64],
    candidate: tuple[int, int],
    rest_end: int | None,
    speed0: float | None,
    initial_tilt: tuple[float, float],
    pitch_walk: float,
    settings: StopCheckSettings,
) -> tuple[float, float, float, float]:
    """The motion model from the last rest to the ``candidate``: the speed (m/s) eq. 7 reaches at
    its first sample, or at its last if higher (a vehicle at rest does not speed up either), and
    the largest one a vehicle at rest there may show; the largest |roll or pitch| difference (rad)
    between the candidate's static tilt and the tilt the gyros carried, and the largest allowed
    (NaN, inf: unknown; the tilt only from a confirmed rest).

    The tilt is carried from the rest by the full eq. 1-3 on the bias-compensated gyros. Its
    error is a constant rate (``arrival_rate_uncertainty``) and a random walk of intensity
    ``pitch_walk`` (rad/√s); eq. 7 integrates them into the speed's 1σ.
    """
    start, end = candidate
    unknown = (math.nan, math.inf, math.nan, math.inf)
    if speed0 is None:
        return unknown
    first = 0 if rest_end is None else rest_end
    if start <= first:
        return unknown
    span = slice(first, end + 1)
    if rest_end is None:
        (roll0, pitch0), g = initial_tilt, STANDARD_GRAVITY
    else:  # the rest's own tilt and g, from its averaged specific force (eq. 4-5)
        second = int(np.searchsorted(t, t[rest_end] - 1.0))
        rest = acc[second : rest_end + 1].mean(axis=0)
        g = float(np.linalg.norm(rest))
        roll, pitch = tilt_from_specific_force(rest)
        roll0, pitch0 = float(roll[0]), float(pitch[0])
    attitude = integrate_gyros(t[span], gyr[span] - bias, (roll0, pitch0, 0.0))
    dt = np.diff(t[span])
    accel = acc[span, 0] - g * np.sin(attitude[:, 1])
    gained = np.cumsum(0.5 * (accel[1:] + accel[:-1]) * dt)
    speed = speed0 + max(float(gained[start - first - 1]), float(gained[-1]))
    elapsed = float(t[end] - t[first])
    sigma = (
        settings.arrival_accel_uncertainty * elapsed
        + 0.5 * g * settings.arrival_rate_uncertainty * elapsed**2
        + g * pitch_walk * elapsed**1.5 / math.sqrt(3.0)
    )
    allowed = settings.max_arrival_speed + settings.arrival_sigmas * sigma
    if rest_end is None:
        return speed, allowed, math.nan, math.inf
    static = np.concatenate(tilt_from_specific_force(acc[start : end + 1].mean(axis=0)))
    carried = attitude[start - first : end + 1 - first, :2].mean(axis=0)
    jump = float(np.abs(np.remainder(static - carried + math.pi, 2 * math.pi) - math.pi).max())
    tilt_sigma = settings.arrival_rate_uncertainty * elapsed + pitch_walk * math.sqrt(elapsed)
    return speed, allowed, jump, settings.max_tilt_jump + settings.arrival_sigmas * tilt_sigma
