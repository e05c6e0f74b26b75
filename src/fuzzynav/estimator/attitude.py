"""Attitude while moving (the paper's eq. 1-3 with its simplifications), reset at every stop.

Simplified form (default, as the paper): pitch integrates θ̇ = cos φ ω_y − [turning] sin φ ω_z,
yaw integrates ψ̇ = cos φ / cos θ · ω_z, both compensated by the latest stop's attitude-error rate
(eq. 13); roll is taken from the y accelerometer while not turning, φ = −asin(f_y / (g cos θ))
(no lateral motion), smoothed, and across each turn interpolated between the values before and
after it (batch) or held at the value before it (causal). Full form: eq. 1-3 integrated as
written (compiled kernel). At each stop the attitude is reset to the stop's static solution
(heading only where the magnetometer was usable) and held while stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.euler import euler_rates, integrate_gyros
from fuzzynav.runs import intervals, moving_average, samples, second_means

#: Largest |ω̄_z| (rad/s) of the road, against the yaw rate's running median, at which eq. 4
#: takes the roll with no centripetal part where nothing bounds the speed: 0.5 °/s, where 20 m/s
#: of speed error would read as 1° of roll.
STRAIGHT = math.radians(0.5)
#: The window (s) of that running median: a road's curves last well under it; a MEMS gyro's
#: residual yaw bias, which walks past 0.5 °/s, changes over longer.
CURVE_REFERENCE_S = 120.0
#: The centred mean (s) of the yaw rate a long curve is found on; a short one (a lane change)
#: is found on the 1-s means where they leave 3σ of their own scatter about it.
CURVE_SMOOTHING_S = 5.0
#: The centred mean (s) of f_y, over the straight road's samples alone, that eq. 4 takes there:
#: a road's bank changes over hundreds of metres (600 m at 30 m/s), while a driver's lane
#: keeping puts a centripetal force of its own on f_y at 0.05-0.5 Hz (sim.steering), which a
#: 2-s mean reads as roll.
ROAD_ROLL_S = 20.0


@dataclass(frozen=True)
class AttitudeSettings:
    """How attitude is carried between stops.

    Parameters
    ----------
    full_euler : bool
        Integrate the full eq. 1-3 instead of the paper's simplified form.
    turn_rate_threshold : float
        The vehicle is turning while its compensated yaw rate, smoothed, exceeds this (rad/s);
        default 3 °/s (docs/estimator.md).
    turn_smoothing_s : float
        Centred moving average applied to the yaw rate for the turning test (s).
    roll_smoothing_s : float
        Centred moving average applied to f_y before eq. 4 while moving (s): vibration averages out.
    roll_during_turns : {"gyro", "interpolate", "hold"}
        How roll is carried through a turn, where the y accelerometer also feels the centripetal
        force: ``interpolate`` between the rolls before and after it (the paper, batch), ``hold``
        the roll from before it (the paper's causal variant), or ``gyro`` (beyond the paper, the
        default): integrate eq. 1 from the roll before the turn, compensated by the latest stop's
        roll-error rate. A banked curve rolls the vehicle mid-turn; interpolation misses that, and
        eq. 2's sin φ ω_z term turns the roll error δφ into a pitch error δφ·Δψ (8° on a 5°-banked
        right angle); the gyro over the few seconds of a turn does not drift.
    centripetal_correction : bool
        Beyond the paper: remove the centripetal acceleration ω_z·V from f_y before eq. 4
        (f_y = ω_z V − g sin φ cos θ for motion along x), using the dead-reckoned speed of a
        first pass. The turn tails the smoothing and the turning threshold let through otherwise
        bias the rolls around a turn, and eq. 2's sin φ ω_z term turns a roll error δφ into a
        pitch error δφ·Δψ over the turn. False is the paper exactly.
    error_rate_source : {"bracketing", "latest"}
        Which eq. 13 error rate compensates a moving segment: ``latest``, the last stop's (the
        paper); ``bracketing`` (beyond the paper, batch), the mean of the stops before and after
        it, and the first stop's for a log that starts moving (the paper's method leaves that
        first segment uncompensated: 36° of heading drift in the first 52 s of the real drive).
    heading_closure : bool
        Beyond the paper (batch): a moving segment that ends at a stop whose magnetometer heading
        is usable arrives there with the gyro drift eq. 13's compensation left over; the
        mismatch is spread back over the segment (:mod:`fuzzynav.estimator.smoothing`), so the
        heading meets the stop instead of jumping to it.
    pitch_speed_closure : bool
        Beyond the paper (batch): likewise for pitch, given both its mismatch with the stop's
        static pitch and the speed eq. 7 reaches at a stop where the vehicle is at rest.
    circle_levelling : bool
        Beyond the paper (``integrity`` must be enabled): a gyro-carried segment whose heading
        turns through a full circle or more has the part of its roll and pitch error that turns
        with the vehicle removed, from the accelerometers (:func:`.integrity.level_in_circles`).
    full_yaw : bool
        Beyond the paper: yaw integrates eq. 3 as written, ψ̇ = (sin φ ω_y + cos φ ω_z) / cos θ,
        with the segment's roll and pitch; the paper's simplified yaw drops sin φ ω_y, which a
        rolled vehicle pitching over hills and bumps integrates into heading (tactical grade,
        ``hilly``: the simplified heading was 0.14-0.16° RMS worse than the gyros alone). Where
        no yaw drift rate is applied, nothing but the gyros carries the heading, and the yaw is
        theirs: eq. 1-3 in full from the segment's start, with the tilt the gyros carry rather
        than the accelerometers' (whose errors, through ψ̇'s dependence on the tilt, made
        ``cruise``/tactical headings 0.02-0.16° RMS worse than the gyros alone).
    max_simplified_turn : float
        Beyond the paper: a moving segment with a continuous turn of more than this (rad) is
        carried by the full eq. 1-3 instead of the simplified form (``integrity`` must be
        enabled). The simplified pitch turns a roll error δφ into a pitch error δφ·Δψ, which
        grows without bound while a vehicle circles (the real roundabout drive: pitch to 146°);
        default 180°, where a 1° roll error becomes 3° of pitch.
    """

    full_euler: bool = False
    turn_rate_threshold: float = math.radians(3.0)
    turn_smoothing_s: float = 0.5
    roll_smoothing_s: float = 2.0
    roll_during_turns: str = "gyro"
    centripetal_correction: bool = True
    error_rate_source: str = "bracketing"
    heading_closure: bool = True
    pitch_speed_closure: bool = True
    circle_levelling: bool = True
    full_yaw: bool = True
    max_simplified_turn: float = math.pi

    def __post_init__(self) -> None:
        if self.error_rate_source not in ("bracketing", "latest"):
            raise FuzzynavError(
                "error_rate_source must be 'bracketing' or 'latest' "
                f"(got {self.error_rate_source!r})"
            )
        if self.roll_during_turns not in ("gyro", "interpolate", "hold"):
            raise FuzzynavError(
                "roll_during_turns must be 'gyro', 'interpolate' or 'hold' "
                f"(got {self.roll_during_turns!r})"
            )


def _roll_through_turns(
    roll: NDArray[np.float64],
    turns: list[tuple[int, int]],
    t: NDArray[np.float64],
    gyr: NDArray[np.float64],
    pitch: float | NDArray[np.float64],
    roll_error: float,
    mode: str,
) -> None:
    """Replace ``roll`` (in place) over each turn ``(first, last)`` as ``mode`` says."""
    n = roll.size
    pitch = np.broadcast_to(pitch, (n,))
    for a, b in turns:
        before = roll[a - 1]
        span = slice(a - 1, b + 1)
        if mode == "gyro":
            from fuzzynav.estimator._kernels import integrate_roll

            phi = integrate_roll(  # fresh writable arrays: one compiled signature
                np.array(t[span], dtype=float),
                np.array(gyr[span], dtype=float),
                np.array(pitch[span], dtype=float),
                float(before),
                float(roll_error),
            )
            roll[a : b + 1] = phi[1:]
        else:
            after = roll[b + 1] if b + 1 < n and mode == "interpolate" else before
            roll[a : b + 1] = np.interp(
                t[a : b + 1], [t[a - 1], t[min(b + 1, n - 1)]], [before, after]
            )


def _tilt_through_turns(
    t: NDArray[np.float64],
    gyr: NDArray[np.float64],
    roll: NDArray[np.float64],
    carried: NDArray[np.bool_],
    turning: NDArray[np.bool_],
    pitch0: float,
    error: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Roll and pitch (rad): ``roll`` outside ``carried``, eq. 1 through it, and eq. 2 on that
    roll from ``pitch0``, integrated together (``_kernels.integrate_tilt``)."""
    from fuzzynav.estimator._kernels import integrate_tilt

    return integrate_tilt(  # fresh writable arrays, as _roll_through_turns: one compiled signature
        np.array(t, dtype=float), np.array(gyr, dtype=float), np.array(roll, dtype=float),
        np.array(carried, dtype=bool), np.array(turning, dtype=bool),
        float(pitch0), float(error[0]), float(error[1]),
    )  # fmt: skip


def _widen(mask: NDArray[np.bool_], margin: int) -> NDArray[np.bool_]:
    """``mask`` with every run of True extended by ``margin`` samples on both sides."""
    if margin <= 0 or not mask.any():
        return mask.copy()
    count = np.concatenate([[0], np.cumsum(mask)])
    index = np.arange(mask.size)
    lo = np.clip(index - margin, 0, mask.size)
    hi = np.clip(index + margin + 1, 0, mask.size)
    return count[hi] - count[lo] > 0


def _integrate(
    rates: NDArray[np.float64], t: NDArray[np.float64], start: float
) -> NDArray[np.float64]:
    """Trapezoidal integral of ``rates`` over ``t`` starting at ``start`` one sample before."""
    increments = np.empty_like(rates)
    increments[0] = 0.0
    increments[1:] = 0.5 * (rates[1:] + rates[:-1]) * np.diff(t)
    return start + np.cumsum(increments)


def roll_from_lateral_force(
    force_y: NDArray[np.float64], pitch: NDArray[np.float64], gravity: float
) -> NDArray[np.float64]:
    """Eq. 4 with cos θ: φ = −asin(f_y / (g cos θ)) (rad)."""
    return -np.arcsin(np.clip(force_y / (gravity * np.cos(pitch)), -1.0, 1.0))


def moving_segment(
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    start_attitude: tuple[float, float, float],
    rate_error: tuple[float, float, float],
    gravity: float,
    settings: AttitudeSettings,
    rate_hz: float,
    speed: NDArray[np.float64] | None = None,
    unbounded: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Attitude (n, 3) over one moving segment and its turning flags, simplified form.

    ``t``, ``acc``, ``gyr`` cover the segment plus the stop sample before it (index 0), whose
    attitude is ``start_attitude``; ``speed`` (m/s), when given, is used for the centripetal
    correction of f_y. Where it is ``unbounded`` (nothing has bounded its error for
    ``integrity.max_unaided_s``), the roll given out is :func:`_unbounded_roll`'s; the pitch and
    yaw are integrated on the roll as before.
    """
    roll0, pitch0, yaw0 = start_attitude
    error = np.asarray(rate_error)
    n = t.size
    lateral = acc[:, 1]
    if speed is not None and settings.centripetal_correction:
        lateral = lateral - (gyr[:, 2] - error[2]) * speed
    smooth_fy = moving_average(lateral, samples(settings.roll_smoothing_s, rate_hz))
    # turning from the compensated yaw rate at the start tilt (cos θ ≈ cos θ₀ within a segment)
    yaw_rate = math.cos(roll0) / math.cos(pitch0) * gyr[:, 2] - error[2]
    smooth_rate = moving_average(yaw_rate, samples(settings.turn_smoothing_s, rate_hz))
    turning = np.abs(smooth_rate) > settings.turn_rate_threshold
    turning[0] = False
    roll = roll_from_lateral_force(smooth_fy, np.full(n, pitch0), gravity)
    roll[0] = roll0
    # the smoothed f_y feels a turn's centripetal force half a smoothing window before and after
    # the smoothed yaw rate crosses the threshold: interpolate across the turn widened by that
    margin = samples(
        0.5 * (settings.roll_smoothing_s + settings.turn_smoothing_s), rate_hz, least=0
    )
    widened = _widen(turning, margin)
    widened[0] = False
    if settings.roll_during_turns == "gyro":
        # through a turn, roll and pitch are integrated together: each turn starts from the
        # pitch reached there, not the segment's first (on a hill they differ by degrees, and
        # eq. 1's tan θ ω_z over a turn's 90° then rolls the vehicle, and eq. 2's sin φ ω_z
        # tilts the pitch in turn); f_y's roll is then taken again with that pitch
        roll, pitch = _tilt_through_turns(t, gyr, roll, widened, turning, pitch0, error)
        roll[1:] = np.where(
            widened[1:], roll[1:], roll_from_lateral_force(smooth_fy[1:], pitch[1:], gravity)
        )
        roll, pitch = _tilt_through_turns(t, gyr, roll, widened, turning, pitch0, error)
        rates = euler_rates(roll, pitch, gyr, full=False, turning=turning)
    else:
        _roll_through_turns(
            roll, intervals(widened), t, gyr, pitch0, error[0], settings.roll_during_turns
        )
        rates = euler_rates(roll, np.full(n, pitch0), gyr, full=False, turning=turning)
        pitch = _integrate(rates[:, 1] - error[1], t, pitch0)
        roll[1:] = np.where(
            widened[1:], roll[1:], roll_from_lateral_force(smooth_fy[1:], pitch[1:], gravity)
        )
        rates = euler_rates(roll, pitch, gyr, full=False, turning=turning)
        pitch = _integrate(rates[:, 1] - error[1], t, pitch0)
    if settings.full_yaw and error[2] == 0.0:
        yaw = integrate_gyros(t, gyr, start_attitude, tuple(error))[:, 2]
    else:
        if settings.full_yaw:
            rates[:, 2] = euler_rates(roll, pitch, gyr, full=True)[:, 2]
        yaw = _integrate(rates[:, 2] - error[2], t, yaw0)
    unbounded_speed = unbounded is not None and unbounded.any() and speed is not None
    if unbounded_speed and settings.centripetal_correction and settings.roll_during_turns == "gyro":
        roll = _unbounded_roll(
            roll, t, acc, gyr, pitch, yaw_rate, smooth_rate, widened, speed, unbounded, error,
            gravity, settings, rate_hz,
        )  # fmt: skip
    return np.stack([roll, pitch, yaw], axis=1), turning


def _unbounded_roll(
    given: NDArray[np.float64],
    t: NDArray[np.float64],
    acc: NDArray[np.float64],
    gyr: NDArray[np.float64],
    pitch: NDArray[np.float64],
    yaw_rate: NDArray[np.float64],
    smooth_rate: NDArray[np.float64],
    widened: NDArray[np.bool_],
    speed: NDArray[np.float64],
    unbounded: NDArray[np.bool_],
    error: NDArray[np.float64],
    gravity: float,
    settings: AttitudeSettings,
    rate_hz: float,
) -> NDArray[np.float64]:
    """The segment's roll (rad) where its speed is ``unbounded``, and ``given`` elsewhere: there
    eq. 4 takes f_y with no centripetal part, and only on straight road; the gyros carry the
    roll through each curve (and turn) from the roll before it, closed on the straight road's
    roll after it (the mismatch spread linearly over the curve: a gyro's residual roll rate
    removed).

    A speed that nothing bounds can be tens of m/s off, and its ω_z V then rolls the vehicle
    in every curve (4.4-4.7° on `highway` with tactical gyros, whose own roll stays within 2°).
    On straight road f_y is averaged over ``ROAD_ROLL_S`` of its straight samples: the lane
    keeping's own centripetal force averages out there, and no curve enters the mean.
    A curve is where the compensated yaw rate leaves its ``CURVE_REFERENCE_S`` running median
    (a residual yaw bias is no curve) by more than ``STRAIGHT`` on ``CURVE_SMOOTHING_S`` means,
    or on the 1-s means by more than 3σ of their own scatter about those (a lane change, which
    the 5-s means average out; a MEMS gyro's 1-s means scatter by tenths of a degree per
    second). ``yaw_rate`` is the compensated yaw rate (rad/s), ``smooth_rate`` its 1-s means and
    ``widened`` the turns widened by the smoothing, as :func:`moving_segment` has them.
    """
    n = t.size
    lateral = acc[:, 1] - (gyr[:, 2] - error[2]) * np.where(unbounded, 0.0, speed)
    smooth_fy = moving_average(lateral, samples(settings.roll_smoothing_s, rate_hz))
    road = moving_average(yaw_rate, samples(CURVE_SMOOTHING_S, rate_hz))
    level = _running_median(t, road)
    scatter = (smooth_rate - road)[unbounded]
    spread = 1.4826 * np.median(np.abs(scatter - np.median(scatter)))
    curves = unbounded & (
        (np.abs(road - level) > STRAIGHT)
        | (np.abs(smooth_rate - level) > max(STRAIGHT, 3.0 * spread))
    )
    curve_margin = samples(0.5 * (settings.roll_smoothing_s + CURVE_SMOOTHING_S), rate_hz, least=0)
    carried = widened | _widen(curves, curve_margin)
    carried[0] = False
    # f_y's mean over the straight road's samples alone, where a fifth of the window (4 s) is
    # straight: a shorter straight between curves averages the lane keeping no better than 2 s
    straight = (~carried).astype(float)
    window = samples(ROAD_ROLL_S, rate_hz)
    share = moving_average(straight, window)
    averaged = share > 0.2
    road_fy = moving_average(lateral * straight, window) / np.where(averaged, share, 1.0)
    roll = roll_from_lateral_force(np.where(averaged, road_fy, smooth_fy), pitch, gravity)
    roll[0] = given[0]
    spans = intervals(carried)
    _roll_through_turns(roll, spans, t, gyr, pitch, error[0], "gyro")
    touched = [(a, b) for a, b in spans if unbounded[a : b + 1].any()]
    roll = _close_on_the_roll_after(roll, [(a, b) for a, b in touched if b + 1 < n], t)
    mine = unbounded.copy()
    for a, b in touched:
        mine[a : b + 1] = True
    return np.where(mine, roll, given)


def _running_median(
    t: NDArray[np.float64], x: NDArray[np.float64], window_s: float = CURVE_REFERENCE_S
) -> NDArray[np.float64]:
    """The running median of ``x`` over ``window_s`` (s), taken on its 1-s means and
    interpolated back to the times ``t`` from the middle of each second."""
    from scipy.ndimage import median_filter

    means = second_means(t, np.column_stack([t, x]))
    level = median_filter(means[:, 1], size=max(1, int(window_s)), mode="nearest")
    return np.interp(t, t[0] + np.floor(means[:, 0] - t[0]) + 0.5, level)


def _close_on_the_roll_after(
    roll: NDArray[np.float64], spans: list[tuple[int, int]], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``roll`` with each span ``(first, last)`` the gyros carried closed on the roll after it:
    their mismatch added linearly in time from 0 at the sample before (a constant residual
    roll-rate error removed)."""
    out = roll.copy()
    for a, b in spans:
        jump = roll[b + 1] - roll[b]
        out[a : b + 1] += jump * (t[a : b + 1] - t[a - 1]) / (t[b + 1] - t[a - 1])
    return out
