"""The estimator's settings compiled for one log rate: every window in samples, one rounding rule.

:meth:`EstimatorSettings.at_rate <fuzzynav.estimator.settings.EstimatorSettings.at_rate>` makes a
:class:`RateSettings` once per log, and checks there the invariants that only hold at a rate: the
online estimator's declared latency must hold every look-ahead its rules take (Table 2's rule-4
confirmation and the onset backdating it may trigger, the settling of a stop's onset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fuzzynav.errors import FuzzynavError
from fuzzynav.runs import samples

if TYPE_CHECKING:
    from fuzzynav.estimator.settings import EstimatorSettings


@dataclass(frozen=True)
class OnlineSettings:
    """The online estimator (:class:`fuzzynav.OnlineEstimator`).

    Parameters
    ----------
    latency_s : float
        Declared latency L (s): a sample's estimate is final once the samples L seconds after it
        have arrived, and never changes after that. It must hold the look-ahead the rules take
        (:func:`required_latency_s`); default 8 s, the 7.5 s of the default rules (a rule-4 start
        confirmed up to 5 s after it fired, backdated by up to 2 s plus the 0.5-s jerk span).
    closing_hold_s : float
        Mode ``"closed"`` (:class:`fuzzynav.estimator.closing.StopCloser`): the longest moving
        segment (s) held until the stop it arrives at closes it; a longer one is given out as
        the online pass made it. It bounds the memory: at 100 Hz the default hour holds
        360,000 rows.
    level_min_s : float
        A moving segment that no stop gave a drift rate has its roll and pitch levelled
        (:func:`._online._level`; the batch's ``integrity.level_min_s``) once it has lasted this
        long (s) and the fitted drift moves the tilt over it by more than
        ``integrity.level_tilt`` (a road's) and, for the pitch, than
        ``integrity.level_speed_change`` could fake; after a stop's rate, its pitch alone, where
        the drift leaves that rate by as much. Default 20 s (the two bounds decide; on
        simulated cruise and mountain drives, every vehicle, no tactical gyro was levelled even
        at 10 s).
    level_memory_s : float
        The time constant (s) over which that fit forgets its samples. Default 120 s: short
        against the MEMS grades' in-run bias (τ = 300 s), so the fit follows the bias as it
        wanders; long against the vehicle's own accelerations, whose dV/dt is in f_x (10 m/s of
        speed change reads as 0.5° over 120 s); and 4× the 30 s at which the fit's scatter took a
        tactical gyro's tilt for drift on the mountain drive (at 60 s it did not; both measured
        before the speed bound, which only makes levelling rarer).
    """

    latency_s: float = 8.0
    closing_hold_s: float = 3600.0
    level_min_s: float = 20.0
    level_memory_s: float = 120.0


def required_latency_s(settings: EstimatorSettings) -> float:
    """The look-ahead (s) the online rules need: a rule-4 start is confirmed or undone up to
    ``motion.move_confirm_s`` after it fired and then backdated by up to ``max_backdate_s`` plus
    one forward-jerk time scale; a stop's onset settles up to ``max_settle_s`` after it, judged on
    the mean of ``settle_window_s`` that begins then against the median force from then on to the
    stop's end, or to the latency's if the stop lasts longer; a turn's speed fix is centred on its
    sample, half of ``speed_aid.window_s`` (plus half the smoothing) after it."""
    motion = settings.motion
    start = motion.move_confirm_s
    if motion.backdate_onset:
        start += motion.max_backdate_s + motion.forward_jerk_timescale_s
    settle = motion.max_settle_s + motion.settle_window_s if motion.settle_stop_onset else 0.0
    aid, attitude = settings.speed_aid, settings.attitude
    fix = 0.5 * (aid.window_s + aid.smoothing_s) if aid.enabled else 0.0
    roll = attitude.roll_smoothing_s + attitude.turn_smoothing_s  # the turn margin and its mean
    exit_ = settings.stop_checks.trim_still_s + 1.0  # a stop's exit: motion sustained that long
    return max(start, settle, fix, roll, exit_)


@dataclass(frozen=True)
class RateSettings:
    """:class:`EstimatorSettings` at one log rate (samples unless a unit is given).

    Attributes
    ----------
    rate_hz : float
        The log's rate (Hz).
    latency : int
        The online latency L.
    jerk_lag, window : int
        Eq. 10-12's jerk time scale and accumulation window.
    forward_lag : int
        Rule 4's forward-jerk time scale.
    smoothing, scatter_window : int
        The gyro and force averaging before their scatter is taken, and the scatter's window.
    trim_end : int
        Samples dropped at a stop's end before its eq. 13 rate.
    min_stop, min_rate_stop : int
        Shortest stop that gives a static solution, and an eq. 13 rate.
    settle_window, max_settle, max_backdate : int
        Table 2's onset settling and backdating.
    active : int
        Certain motion a log needs before its breakpoints are scaled (``vibration.min_active_s``).
    short_candidate : int
        Candidates shorter than this are held to ``max_relative_shake_short``.
    second : int
        One second: the 1-s blocks of eq. 13's noise, the scale's re-reading, the first second.
    fix_window, fix_smoothing : int
        A turn's speed fit and the averaging before it (``speed_aid``).
    turn_smoothing, roll_smoothing, turn_margin : int
        The yaw rate's averaging for turning, f_y's for eq. 4, and how far either side of a turn
        its centripetal force reaches the averaged f_y.
    exit_persist : int
        How long the signs of motion must last to end a stop (``stop_checks.trim_still_s``).
    min_relative_rest : int
        The accepted stops' samples that make a reference for the relative shake.
    history : int
        The longest trailing window any stage reads.
    ring : int
        Rows of the online ring: a power of two (its indices are masks) that holds the latency
        and every window read behind the sample being made final.
    """

    rate_hz: float
    latency: int
    jerk_lag: int
    window: int
    forward_lag: int
    smoothing: int
    scatter_window: int
    trim_end: int
    min_stop: int
    min_rate_stop: int
    settle_window: int
    max_settle: int
    max_backdate: int
    active: int
    short_candidate: int
    second: int
    fix_window: int
    fix_smoothing: int
    turn_smoothing: int
    roll_smoothing: int
    turn_margin: int
    exit_persist: int
    min_relative_rest: int
    history: int
    ring: int

    @property
    def latency_s(self) -> float:
        """The latency (s)."""
        return self.latency / self.rate_hz


def at_rate(settings: EstimatorSettings, rate_hz: float) -> RateSettings:
    """``settings`` compiled for a log at ``rate_hz`` (Hz).

    Raises
    ------
    FuzzynavError
        A rate that is not a positive finite number, or a latency shorter than the rules'
        look-ahead.
    """
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise FuzzynavError(f"rate_hz = {rate_hz!r}: must be a positive number of Hz")
    needed = required_latency_s(settings)
    if settings.online.latency_s < needed:
        raise FuzzynavError(
            f"[online] latency_s = {settings.online.latency_s:g}: must be at least {needed:g} s, "
            "the look-ahead of Table 2's rule 4 and its onset backdating "
            "(motion.move_confirm_s + max_backdate_s + forward_jerk_timescale_s) and of the "
            "stop-onset settling (max_settle_s + settle_window_s) and of the turns' speed fixes "
            "(speed_aid.window_s / 2)"
        )
    motion, vibration, aid, attitude = (
        settings.motion,
        settings.vibration,
        settings.speed_aid,
        settings.attitude,
    )
    windows = {
        "jerk_lag": settings.features.jerk_lag(rate_hz),
        "window": settings.features.window_length(rate_hz),
        "forward_lag": samples(motion.forward_jerk_timescale_s, rate_hz),
        "smoothing": samples(vibration.rate_smoothing_s, rate_hz),
        "scatter_window": samples(1.0, rate_hz, least=2),
        "trim_end": samples(settings.static.trim_end_s, rate_hz, least=0),
    }
    history = max(
        2 * windows["jerk_lag"],
        windows["window"],
        2 * windows["forward_lag"],
        windows["smoothing"] + windows["scatter_window"],
        windows["trim_end"],
        samples(1.0, rate_hz),
    )
    turns = {
        "fix_window": samples(aid.window_s, rate_hz, least=3),
        "fix_smoothing": samples(aid.smoothing_s, rate_hz),
        "turn_smoothing": samples(attitude.turn_smoothing_s, rate_hz),
        "roll_smoothing": samples(attitude.roll_smoothing_s, rate_hz),
        "turn_margin": samples(
            0.5 * (attitude.roll_smoothing_s + attitude.turn_smoothing_s), rate_hz, least=0
        ),
    }
    latency = samples(settings.online.latency_s, rate_hz)
    # behind the sample made final: a turn fit's first half and its averaging, the turning
    # flags one margin back, a stop's trimmed end, besides the trailing windows
    behind = max(
        history + 2,
        turns["fix_window"] + 2 * turns["fix_smoothing"],
        turns["turn_margin"] + 2,
    )
    needed = latency + behind + windows["trim_end"] + 8
    return RateSettings(
        rate_hz=float(rate_hz),
        latency=latency,
        min_stop=samples(settings.static.min_stop_s, rate_hz),
        min_rate_stop=samples(settings.static.min_rate_stop_s, rate_hz),
        settle_window=samples(motion.settle_window_s, rate_hz),
        max_settle=samples(motion.max_settle_s, rate_hz, least=0),
        max_backdate=samples(motion.max_backdate_s, rate_hz, least=0),
        active=samples(vibration.min_active_s, rate_hz),
        short_candidate=samples(settings.stop_checks.short_candidate_s, rate_hz),
        second=samples(1.0, rate_hz),
        exit_persist=samples(settings.stop_checks.trim_still_s, rate_hz),
        min_relative_rest=samples(settings.stop_checks.min_relative_rest_s, rate_hz),
        history=history + 2,
        ring=1 << (needed - 1).bit_length(),
        **windows,
        **turns,
    )
