"""Integrity of the fused solution (beyond the paper): what a land vehicle can do, checked.

* **Drift rates.** A stop's eq. 13 rate is the gyro bias seen through the Euler rates. It is
  accepted only inside ``max_drift_rate`` and, with three or more stops, in agreement with the
  median of the others within ``drift_agreement`` plus a bias random walk of ``drift_walk`` over
  the time between them; an outlier is not used, and the notes say so.
* **Combining them.** Each stop's rate comes with its own noise (the scatter of its 1-s means).
  When the yaw rates agree with one constant bias (χ² about their weighted mean within
  ``drift_constancy`` σ of its degrees of freedom) they are pooled into that mean, and a pooled
  mean within ``drift_significance`` of its own σ is not applied at all: a tactical gyro's bias is
  below what its stops can measure, and compensating noise would make the heading worse than the
  gyros alone. Rates that vary beyond their noise (a MEMS bias that wanders) are kept stop by stop.
  A lone stop cannot show how its bias wanders, and its rate is applied for as long as the drive
  lasts after it: its σ is widened by a walk of ``lone_stop_walk`` over that span.
* **Tilt.** A land vehicle's roll and pitch stay within ``max_tilt``. A moving segment whose
  attitude leaves that band is carried by the drift-compensated gyros alone (the full eq. 1-3);
  where even that leaves it, the last good roll and pitch are held.
* **Level on average.** A moving segment that no accepted stop gives a drift rate (a log that
  never stops, or whose stops were all rejected) has its roll and pitch drift rates taken from the
  trend of the gyros' own tilt: a land vehicle's tilt is bounded, so over ``level_min_s`` or more
  a steady slope of the integrated roll or pitch is the gyro's bias, not the road. The trend is
  used only where it exceeds what a road could show over the segment (``level_tilt``).
* **Speed.** The forward speed is limited to ``max_speed``; samples where the non-negative
  constraint holds the speed at 0 while the vehicle is marked moving are flagged, and so are
  those more than ``max_unaided_s`` into a moving segment that no stop ends (nothing bounds
  eq. 7's error there).

Every sample carries the ``quality`` bits below in ``estimates.csv`` (0: nothing to report).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.estimator._kernels import speed_faked_tilt
from fuzzynav.estimator.euler import integrate_gyros
from fuzzynav.estimator.static import StopSolution
from fuzzynav.runs import intervals, samples, second_means

#: ``quality`` bits of ``estimates.csv``.
QUALITY_BITS = {
    1: "attitude from the drift-compensated gyros alone (the simplified form left a land "
    "vehicle's tilt or a turn outlasted it)",
    2: "roll and pitch held at the last good values (the gyros too left a land vehicle's tilt)",
    4: "speed held at 0 by the non-negative constraint while moving",
    8: "speed limited to integrity.max_speed",
    16: "gyro drift not compensated (no accepted eq. 13 rate)",
    32: "roll and pitch drift from the tilt's own trend (no stop gave a rate: level on average)",
    64: "yaw drift from the magnetometer's trend against the gyros (no stop gave a rate)",
    128: "roll and pitch levelled in circles: the tilt error that turns with the vehicle removed",
    256: "speed unaided: no stop to close on for more than integrity.max_unaided_s",
    512: "speed corrected by the speed fixes of turns (f_y = V ω_z) where no stop ends the segment",
    1024: "pitch drift from the speed's trend where no stop ends the segment (eq. 7 left a land "
    "vehicle's speed)",
}
GYRO_ATTITUDE, TILT_HELD, SPEED_AT_ZERO, SPEED_LIMITED, NO_DRIFT_RATE = 1, 2, 4, 8, 16
LEVELLED, MAGNETIC_DRIFT, CIRCLE_LEVELLED, SPEED_UNAIDED, TURN_SPEED = 32, 64, 128, 256, 512
SPEED_TREND = 1024


@dataclass(frozen=True)
class IntegritySettings:
    """Bounds of a land vehicle and of its gyro drift (docs/estimator.md).

    Parameters
    ----------
    enabled : bool
        Apply the checks (False is the paper).
    max_tilt : float
        Largest |roll| and |pitch| (rad) of a land vehicle with its sensor; default 40°: roads and
        ramps reach 17° (30 %), banks 15°, and a phone on a dashboard adds its own tilt (the real
        phone drive reads up to 17° of roll).
    max_speed : float
        Largest forward speed (m/s); default 70 m/s (252 km/h).
    max_drift_rate : float
        Largest plausible eq. 13 rate (rad/s) on any axis; default 3 °/s, above every MEMS grade's
        turn-on bias at 3σ (phone 2.1 °/s).
    drift_agreement : float
        Largest difference (rad/s) between a stop's rate and the median of the other stops',
        before the random walk is added; default 0.2 °/s: the real drives' stops agree within
        0.06 °/s and simulated mt9 ones within 0.05 °/s.
    drift_walk : float
        Bias random walk (rad/s/√s) allowed between stops; default 0.005 °/s/√s, which is the
        mt9 grade's in-run bias (0.02 °/s, τ = 300 s) as a walk over its time constant, doubled.
    heading_tolerance : float
        How far (rad) the fused heading may stray from the gyro-only one beyond what the stops'
        drift rates and magnetometer headings explain before the run warns (default 5°).
    drift_significance : float
        A pooled yaw drift rate smaller than this many of its own σ is not applied (default 2).
    drift_constancy : float
        The stops' yaw rates are pooled when χ² about their weighted mean is within this many σ of
        its degrees of freedom, ν + k √(2ν) (default 3).
    lone_stop_walk : float
        Bias random walk q (rad/s/√s) assumed after a log's only rated stop: its yaw rate is
        applied only beyond ``drift_significance`` × √(σ² + q² T / 3), T the longest stretch of
        the log before or after it (s), the mean-square wander of the bias over T. Default
        0.0016 °/s/√s: the mt9 grade's in-run bias, 0.02 °/s with τ = 300 s, as σ √(2/τ), the
        largest of the grades. A tactical gyro's 0.002 °/s seen at one stop is then not applied
        over a 10-minute drive (on ``highway``/sedan/tactical, seed 5, the stop's +0.0020 °/s
        against a drive mean of +0.0007 °/s made the heading 0.12° RMS worse than the gyros'),
        while a MEMS bias (mt9 0.5 °/s 1σ) still is.
    max_unaided_s : float
        A moving segment that no stop ends (the log's last, or a log that never stops) has
        nothing to close eq. 7's speed on: its samples more than this long (s) after the segment
        began are flagged (quality bit 256). Default 30 s: on simulated no-stop drives (cruise,
        highway; every vehicle and grade) the speed error's 90th percentile is 0.9-1.3 m/s at
        20 s, 2.1-5.2 m/s at 40 s and 4-10 m/s at 60 s.
    level_min_s : float
        Shortest moving segment (s) whose roll and pitch drift the tilt trend may estimate where
        no stop gives a rate (default 60 s).
    level_tilt : float
        Largest change (rad) of a road's roll or pitch trend over a segment: a fitted trend whose
        change over the segment is below this is left alone (default 5°: a 9 % grade).
    level_speed_change : float
        The speed change (m/s) whose dV/dt in f_x a pitch trend fitted against f_x must not take for
        drift (:func:`._kernels.speed_faked_tilt`; batch and online). Default 20 m/s, a merge from
        10 to 30 m/s, at a segment's start: a good gyro's tilt is not levelled for it. The real
        comma2k19 minute speeds up from 11 to 20 m/s in its first 8 s, which read as 0.35 °/s of
        drift over its first 20 s: online, with 5° alone, its good gyros were levelled at 20 s and
        its speed went from 4.4 to 7.5 m/s RMS. At 10 m/s it was not levelled either, and
        ``cruise``'s MEMS pitch was levelled sooner (1.2° RMS after 90 s against 2.3°), but an
        on-ramp's 20 m/s would fake twice the bound.
    speed_trend : bool
        Beyond the paper (batch): a moving segment of ``level_min_s`` or more that no stop ends,
        after a stop, whose unclamped eq. 7 speed leaves ± ``max_speed``, has the pitch drift
        since that stop taken from that speed's quadratic trend
        (:func:`.smoothing.speed_trend_pitch`; quality bit 1024). A rated stop's rates leave the
        in-run bias change since (``highway``/mt9: pitch errors of 20-29° after 10 minutes); the
        speed's trend measures the pitch drift whatever the road's grade, where a tilt level on
        average would assume the road is.
    speed_trend_significance : float
        That drift is applied only beyond this many of its σ (default 3, as the magnetometer's
        trend): a trend the true speed's own wander could make is left alone.
    """

    enabled: bool = True
    max_tilt: float = math.radians(40.0)
    max_speed: float = 70.0
    max_drift_rate: float = math.radians(3.0)
    drift_agreement: float = math.radians(0.2)
    drift_walk: float = math.radians(0.005)
    heading_tolerance: float = math.radians(5.0)
    drift_significance: float = 2.0
    drift_constancy: float = 3.0
    lone_stop_walk: float = math.radians(0.0016)
    max_unaided_s: float = 30.0
    level_min_s: float = 60.0
    level_tilt: float = math.radians(5.0)
    level_speed_change: float = 20.0
    speed_trend: bool = True
    speed_trend_significance: float = 3.0


def level_gyros(
    t: NDArray[np.float64],
    gyr: NDArray[np.float64],
    acc: NDArray[np.float64],
    initial: tuple[float, float, float],
    gravity: float,
    settings: IntegritySettings,
) -> tuple[NDArray[np.float64], tuple[float, float]]:
    """Roll and pitch gyro biases of a moving segment from its tilt being bounded.

    Over a long drive a land vehicle's roll and pitch rates average to almost nothing, so the
    mean x and y body rates are the gyro biases (their coupling to the yaw rate through a few
    degrees of tilt is second order). What the mean leaves, the least-squares trend of the tilt
    that the corrected gyros integrate to (full eq. 1-3) gives as Euler-rate drift.

    Only where the gyros drift: the trend of the tilt they carry uncorrected, the roll's and the
    pitch's less the accelerometers' asin(f_x / g) (the road's grade is in both), must move an angle
    over the segment by more than ``level_tilt`` (and the pitch by more than
    :func:`._kernels.speed_faked_tilt` as well). The mean alone cannot tell: on a mountain road the
    yaw turned through the road's tilt is in it (ψ̇ sin θ in the x rate; a 150° hairpin on a 10 %
    grade adds 15° to its integral), and on the simulated one it read as 0.026 °/s of drift in a
    tactical gyro whose tilt stayed within 0.9° of the truth, and levelled it to 2.5° off.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times (s).
    gyr : ndarray, shape (n, 3)
        Body rates (rad/s).
    acc : ndarray, shape (n, 3)
        Specific force (m/s²).
    initial : tuple of float
        Roll, pitch, yaw (rad) at ``t[0]``.
    gravity : float
        g (m/s²).
    settings : IntegritySettings

    Returns
    -------
    bias : ndarray, shape (3,)
        Body-rate bias to subtract (rad/s); z is always 0 (heading is not bounded).
    drift : (float, float)
        Roll and pitch Euler-rate drift left after it (rad/s).

    Each part is zero where the segment is shorter than ``level_min_s`` or where it would change
    the angle by less than ``level_tilt`` over the segment, as a road's own trend could.
    """
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    bias = np.zeros(3)
    if span < settings.level_min_s:
        return bias, (0.0, 0.0)
    centred = t - t.mean()

    def slopes(tilt: NDArray[np.float64]) -> NDArray[np.float64]:  # least-squares trends (rad/s)
        return centred @ (tilt - tilt.mean(axis=0)) / (centred @ centred)

    along = np.arcsin(np.clip(acc[:, 0] / gravity, -1.0, 1.0))
    raw = integrate_gyros(t, gyr, initial)
    roll, pitch = np.abs(slopes(np.column_stack([raw[:, 0], raw[:, 1] - along]))) * span
    faked = speed_faked_tilt(span, gravity, settings.level_speed_change)
    if roll <= settings.level_tilt and pitch <= settings.level_tilt + faked:
        return bias, (0.0, 0.0)
    mean = gyr[:, :2].mean(axis=0)
    bias[:2] = np.where(np.abs(mean) * span > settings.level_tilt, mean, 0.0)
    attitude = integrate_gyros(t, gyr - bias, initial) if bias.any() else raw
    trends = slopes(attitude[:, :2])
    drift = tuple(float(k) if abs(k) * span > settings.level_tilt else 0.0 for k in trends)
    return bias, drift


def hold_tilt(attitude: NDArray[np.float64], bound: float, skip: int = 0) -> NDArray[np.bool_]:
    """Hold roll and pitch (in place) from the first sample of ``attitude`` (n, 3) rad, the
    first ``skip`` left unchecked, whose |roll| or |pitch| exceeds ``bound`` (rad), at the sample
    before it (its own where it is the first); returns the held samples."""
    outside = np.abs(attitude[skip:, :2]).max(axis=1) > bound
    held = np.zeros(len(attitude), bool)
    if outside.any():
        first = skip + int(np.argmax(outside))
        attitude[first:, :2] = attitude[max(first - 1, 0), :2]
        held[first:] = True
    return held


def screen_drift_rates(
    solutions: list[StopSolution], settings: IntegritySettings
) -> tuple[list[StopSolution], list[str]]:
    """The stops with an implausible or outlying eq. 13 rate no longer ``rate_used``, and notes."""
    if not settings.enabled:
        return solutions, []
    out = list(solutions)
    notes = []
    for k, stop in enumerate(out):
        worst = float(np.abs(stop.error_rate).max())
        if stop.rate_used and worst > settings.max_drift_rate:
            out[k] = replace(
                stop,
                rate_used=False,
                rate_note=f"{math.degrees(worst):.2f} °/s is beyond integrity.max_drift_rate",
            )
    rated = [k for k, s in enumerate(out) if s.rate_used]
    if len(rated) >= 3:
        rates = np.array([out[k].error_rate for k in rated])
        middle = np.array([0.5 * (out[k].t_start + out[k].t_end) for k in rated])
        for i, k in enumerate(rated):
            others = np.delete(np.arange(len(rated)), i)
            median = np.median(rates[others], axis=0)
            apart = float(np.median(np.abs(middle[others] - middle[i])))
            allowed = settings.drift_agreement + settings.drift_walk * math.sqrt(apart)
            off = float(np.abs(rates[i] - median).max())
            if off > allowed:
                out[k] = replace(
                    out[k],
                    rate_used=False,
                    rate_note=(
                        f"{math.degrees(off):.2f} °/s from the other stops' median "
                        f"(allowed {math.degrees(allowed):.2f} °/s)"
                    ),
                )
    for stop in out:
        if stop.rate_note:
            notes.append(
                f"the stop at {stop.t_start:.1f}-{stop.t_end:.1f} s gave a drift rate that is not "
                f"used: {stop.rate_note}"
            )
    return out, notes


def heading_drift_sigma(
    t: NDArray[np.float64], solutions: list[StopSolution], settings: IntegritySettings
) -> NDArray[np.float64]:
    """1σ (rad) of the heading error the gyros' drift has added since the heading was last set
    (the log's start, or a stop whose magnetometer heading was used): ``estimates.csv``'s
    ``heading_sigma``. It leaves out the error of that setting itself (the reference course or
    the magnetometer at the stop), which the log cannot show.

    With Δt since that anchor, σ = √((σ_r Δt)² + N² Δt): N the yaw gyro's angle random walk from
    the stops' 1-s means (their rate σ times √duration, median), σ_r the uncertainty of the rate
    in force: the pooled rate's σ (plus the rate itself where it was left out as below its noise),
    or, between stops rated one by one, the larger of the two bracketing stops' σ; past the last
    stop it grows by the bias walk ``drift_walk``·√(time since). NaN where no stop rated a drift.
    """
    rated = [s for s in solutions if s.rate_used and math.isfinite(s.rate_sigma[2])]
    out = np.full(t.size, np.nan)
    if not rated:
        return out
    sigma = np.array([s.rate_sigma[2] for s in rated])
    duration = np.array([max(s.t_end - s.t_start, 1e-3) for s in rated])
    walk = float(np.median(sigma * np.sqrt(duration)))
    ends = np.array([s.t_end for s in rated])
    if rated[0].rate_model in ("pooled", "none"):
        floor = np.maximum(sigma, walk / np.sqrt(duration))
        weight = 1.0 / floor**2
        spread = 1.0 / math.sqrt(weight.sum())
        mean = float(weight @ np.array([s.error_rate[2] for s in rated]) / weight.sum())
        left = abs(mean) if rated[0].rate_model == "none" else 0.0
        rate = np.full(t.size, math.hypot(spread, left))
    else:  # bracketing rates: the worse of the two stops around each sample
        after = np.clip(np.searchsorted(ends, t), 0, len(rated) - 1)
        before = np.clip(after - 1, 0, len(rated) - 1)
        rate = np.maximum(sigma[before], sigma[after])
    past = np.clip(t - ends[-1], 0.0, None)
    rate = np.hypot(rate, settings.drift_walk * np.sqrt(past))
    anchors = np.array([t[0]] + [s.t_end for s in solutions if math.isfinite(s.heading)])
    since = t - anchors[np.clip(np.searchsorted(anchors, t, side="right") - 1, 0, None)]
    return np.sqrt((rate * since) ** 2 + walk**2 * since)


def combine_drift_rates(
    solutions: list[StopSolution],
    settings: IntegritySettings,
    span: tuple[float, float] | None = None,
) -> tuple[list[StopSolution], list[str]]:
    """The stops' yaw drift rates pooled where they agree on one bias, and left out where that
    bias is below its noise (module docstring); ``applied_rate`` and ``rate_model`` ("stop",
    "pooled" or "none") say what each stop compensates, with a note. ``span`` is the log's first
    and last time (s), over which a lone stop's rate would be applied.

    Only yaw: roll and pitch are reset at every stop and closed on the next one's static pitch
    and rest, so their rates act within one segment, where a wandering bias shows (pooling them
    raised the paper drive's speed std, mt9, seeds 1-10, from 0.28 to 0.35 m/s).
    """
    rated = [k for k, s in enumerate(solutions) if s.rate_used]
    if not settings.enabled or not rated:
        return solutions, []
    rates = np.array([solutions[k].error_rate[2] for k in rated])
    sigma = np.array([solutions[k].rate_sigma[2] for k in rated])
    duration = np.array([solutions[k].t_end - solutions[k].t_start for k in rated])
    if not np.isfinite(sigma).all():
        return solutions, []
    # a stop's own scatter has few degrees of freedom: never below the stops' typical level
    sigma = np.maximum(sigma, np.median(sigma * np.sqrt(duration)) / np.sqrt(duration))
    weight = 1.0 / sigma**2
    mean = float(weight @ rates / weight.sum())
    spread = 1.0 / math.sqrt(weight.sum())
    dof = len(rated) - 1
    if dof and float(weight @ (rates - mean) ** 2) > dof + settings.drift_constancy * math.sqrt(
        2.0 * dof
    ):
        return solutions, []  # a bias that wanders beyond the noise: stop by stop
    if not dof and span is not None:
        lone = solutions[rated[0]]
        longest = max(lone.t_start - span[0], span[1] - lone.t_end, 0.0)
        spread = math.hypot(spread, settings.lone_stop_walk * math.sqrt(longest / 3.0))
    significant = abs(mean) > settings.drift_significance * spread
    model = "pooled" if significant else "none"
    out = list(solutions)
    for k in rated:
        roll, pitch, _ = out[k].error_rate
        out[k] = replace(
            out[k], applied_rate=(roll, pitch, mean if significant else 0.0), rate_model=model
        )
    verdict = "applied" if significant else "below its noise: not applied, as the gyros alone"
    source = f"{len(rated)} stops agreeing on one bias" if dof else "its one stop"
    return out, [
        f"yaw drift rate {math.degrees(mean):+.4f} ± {math.degrees(spread):.4f} °/s from "
        f"{source}, {verdict}"
    ]


def heading_disagreement(
    t: NDArray[np.float64],
    fused_yaw: NDArray[np.float64],
    gyro_yaw: NDArray[np.float64],
    applied_rate: NDArray[np.float64],
    headings: list[tuple[int, float]],
) -> tuple[float, float]:
    """Largest |fused − gyro-only| heading (rad) and what the stops explain of it (rad).

    The fused heading is the gyro-only one less the yaw rate it left out (``applied_rate``,
    rad/s per sample, integrated: the drift compensation while moving, the whole rate while it
    holds the heading at a stop), moved to each magnetometer heading
    ``headings`` (sample, rad) it met at a stop; the explained part is the largest compensation
    plus the sum of those moves.
    """
    gap = np.abs(np.remainder(fused_yaw - gyro_yaw + math.pi, 2.0 * math.pi) - math.pi)
    applied = cumulative_trapezoid(applied_rate, t)
    moved = total = 0.0
    for k, heading in headings:
        jump = math.remainder(heading - (gyro_yaw[k] - applied[k] + moved), 2.0 * math.pi)
        moved += jump
        total += abs(jump)
    return float(gap.max()), float(np.abs(applied).max() + total)


def level_in_circles(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    attitude: NDArray[np.float64],
    gravity: float,
    min_turn: float,
    turn_rate: float,
    rate_hz: float,
) -> tuple[NDArray[np.float64], bool]:
    """Roll and pitch through a long turn corrected by the part of their error that turns with
    the vehicle, from the accelerometers (beyond the paper).

    A gyro-carried tilt error fixed in the navigation frame (misalignment and bias change as the
    vehicle circles) appears in body roll and pitch as a sinusoid of the heading. The specific
    force less gravity at the carried tilt is the vehicle's own acceleration plus g times that
    error: f_x − g sin θ = a_x − g e_θ and f_y + g sin φ cos θ = a_y + g cos φ e_φ. Through a
    turn the vehicle's acceleration follows its own motion, a constant and a trend along, and
    V ω_z across, not the heading. Fitted over 1-s means of the longest continuous turn (yaw rate
    above ``turn_rate`` rad/s, 0.5-s mean) that turns through ``min_turn`` rad or more, the first
    harmonic of the heading is the error, and it is removed over that turn (``rate_hz``: the
    log's rate). Returns the attitude (a copy) and whether it was corrected.
    """
    from fuzzynav.runs import moving_average

    yaw_rate = moving_average(gyr[:, 2], samples(0.5, rate_hz))
    yaw = np.unwrap(attitude[:, 2])
    runs = [
        (a, b)
        for a, b in intervals(np.abs(yaw_rate) > turn_rate)
        if abs(yaw[b] - yaw[a]) >= min_turn
    ]
    if not runs:
        return attitude, False
    a, b = max(runs, key=lambda run: abs(yaw[run[1]] - yaw[run[0]]))
    span = slice(a, b + 1)
    columns = np.column_stack(
        [t[span], acc[span, :2], attitude[span, :2], yaw[span], yaw_rate[span]]
    )
    tm, fx, fy, roll, pitch, heading, omega = second_means(t[span], columns).T
    centred = tm - tm.mean()
    harmonic = np.column_stack([np.cos(heading), np.sin(heading)])
    base = np.column_stack([np.ones(tm.size), centred])
    along = fx - gravity * np.sin(pitch)
    across = fy + gravity * np.sin(roll) * np.cos(pitch)
    pitch_fit, *_ = np.linalg.lstsq(np.column_stack([base, harmonic]), along, rcond=None)
    roll_fit, *_ = np.linalg.lstsq(np.column_stack([base, omega, harmonic]), across, rcond=None)
    every = np.column_stack([np.cos(yaw[span]), np.sin(yaw[span])])
    out = attitude.copy()
    out[span, 1] += every @ pitch_fit[-2:] / gravity  # e_θ = −(harmonic of along) / g
    out[span, 0] -= every @ roll_fit[-2:] / (gravity * np.cos(attitude[span, 1]))
    return out, True
