"""Stop identification: Table 2's decision rules on the dynamics rating.

1. rating "equal" 0.95 (within ``rating_tolerance``) → moving;
2. rating "equal" 0.05 → stopped;
3. in between → the previous state;
4. stopped and |forward jerk| above ``forward_jerk_criterion`` → moving (detects the start at once,
   before the accumulated jerk catches up).

Rule 4 is armed once the stop has lasted twice ``forward_jerk_timescale_s`` (the span of the
jerk's data: the easing-off of the braking that ended the stop is not a start); it takes
precedence over rule 2 when both hold for a stopped vehicle, and its "moving" stands against
rule 2 for ``move_hold_s``, longer while the rating has not left the stop level (up to
``move_confirm_s``; never confirmed, the jolt is undone): the accumulated jerk needs time to see
the motion, and without this rule 2 would undo rule 4 at the next sample.
Samples before the first decision (the start of a log whose first ratings are in between) take
the first decided state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.runs import intervals, nominal_rate, samples


@dataclass(frozen=True)
class MotionSettings:
    """Table 2's thresholds.

    Parameters
    ----------
    move_rating, stop_rating : float
        The ratings Table 2 calls "equal 0.95" and "equal 0.05".
    rating_tolerance : float
        How close counts as equal: rule 1 fires at ``rating >= move_rating - tolerance``, rule 2 at
        ``rating <= stop_rating + tolerance``. Pure firing of Move or Stop defuzzifies to exactly
        0.95 or 0.05, so the tolerance only absorbs rounding and the faint firing of a neighbouring
        set (default 0.001).
    forward_jerk_criterion : float
        Rule 4's threshold on |jerk_x| (m/s³) (docs/estimator.md).
    forward_jerk_timescale_s : float
        Time scale of rule 4's forward jerk (s): the change of 0.5-s means of f_x over 0.5 s.
        Vibration, an oscillation, averages out over it; the build-up of a real start's
        acceleration (1-2 m/s² within about a second) does not.
    move_hold_s : float
        How long (s) rule 4's "moving" stands against rule 2 at least (ours: the paper does not
        say how rule 4 and rule 2 combine; default 2 s, the accumulated-jerk window plus margin).
    move_confirm_s : float
        How long (s) it stands at most while the rating has not yet left the stop level;
        unconfirmed after that, the jolt was not a start and the samples since are stopped
        again. Default 5 s: the real car of ../shared/data creeping off at 1-2 m/s stays below
        the Low breakpoint for about 2 s.
    move_confirm_rating : float
        The rating that confirms rule 4's start (default 0.9: the accumulated jerk reaches Move).
        A still vehicle's rating can graze 0.05 + tolerance, and the jolt of a car settling
        after it stops raises it into Uncertainty (0.44 on the real drive) but not to Move.
    restop_persistence_s : float
        After a rule-4 start, rule 2 stops the vehicle again only when the rating has stayed at
        the stop level this long (s): a car creeping off at 1-2 m/s makes the rating flicker
        between 0.05 and Uncertainty.
    backdate_onset : bool
        Beyond the paper (batch): move each detected start of motion back over the contiguous
        samples before it whose |forward jerk| exceeds ``onset_jerk_level``, by at most
        ``max_backdate_s``: the build-up of the acceleration the detection needed to see. The
        speed integration then does not miss it. False is the paper exactly.
    onset_jerk_level : float
        |forward jerk| (m/s³) above which a sample before a detected start counts as moving;
        above the still vehicle's forward jerk (at most 0.2 m/s³ in simulated and real stops).
    max_backdate_s : float
        Largest backdating (s).
    settle_stop_onset : bool
        Beyond the paper (batch): move each detected stop's onset forward until the forward
        specific force has settled to its value at rest. Steady braking has little jerk, so the
        rating can read Stop while the car still rolls; at rest f_x is gravity's g sin θ alone,
        while the brake still decelerates the car it is not (the real drive's second stop: the
        rating reads Stop at 102.7 s, the car brakes gently at 0.3 m/s² until 104.9 s).
    settle_tolerance : float
        How close (m/s²) the mean of f_x over ``settle_window_s`` after a sample must come to the
        stop's median f_x (over its samples after ``max_settle_s``) for the vehicle to be at rest
        there (default 0.1: 6-8 σ of the 1-s mean at rest on the real drive, 0.013-0.018 m/s²;
        its largest excursion there is 0.06).
    settle_window_s : float
        The window (s) of that mean.
    max_settle_s : float
        Largest forward move (s); a stop whose f_x has not settled by then, or that is too short
        to tell, keeps its onset.
    """

    move_rating: float = 0.95
    stop_rating: float = 0.05
    rating_tolerance: float = 1e-3
    forward_jerk_criterion: float = 0.8
    forward_jerk_timescale_s: float = 0.5
    move_hold_s: float = 2.0
    move_confirm_s: float = 5.0
    move_confirm_rating: float = 0.9
    restop_persistence_s: float = 1.0
    backdate_onset: bool = True
    onset_jerk_level: float = 0.3
    max_backdate_s: float = 2.0
    settle_stop_onset: bool = True
    settle_tolerance: float = 0.1
    settle_window_s: float = 1.0
    max_settle_s: float = 3.0


@dataclass(frozen=True)
class MotionDecision:
    """Per-sample motion state.

    Attributes
    ----------
    moving : ndarray of bool, shape (n,)
    rule : ndarray of int8, shape (n,)
        Table 2 rule (1-4) that set the state at each sample; 0 before the first decision.
    decided : bool
        Whether any sample was decided; if not, ``moving`` is all True (no stop can be trusted).
    """

    moving: NDArray[np.bool_]
    rule: NDArray[np.int8]
    decided: bool


def decide_motion(
    t: NDArray[np.float64],
    rating: NDArray[np.float64],
    forward_jerk: NDArray[np.float64],
    settings: MotionSettings,
    force_x: NDArray[np.float64] | None = None,
) -> MotionDecision:
    """Apply Table 2 at times ``t`` (s) to the ratings (NaN where undefined) and the forward jerk
    (m/s³, NaN allowed); ``force_x`` (m/s², body x) settles the stop onsets when given."""
    from fuzzynav.estimator._kernels import decide

    state, rule = decide(
        np.ascontiguousarray(t, dtype=float),
        np.ascontiguousarray(rating, dtype=float),
        np.nan_to_num(np.asarray(forward_jerk, float)),
        settings.move_rating - settings.rating_tolerance,
        settings.stop_rating + settings.rating_tolerance,
        settings.forward_jerk_criterion,
        settings.move_hold_s,
        settings.move_confirm_s,
        settings.move_confirm_rating,
        settings.restop_persistence_s,
        2.0 * settings.forward_jerk_timescale_s,
    )
    if settings.backdate_onset:
        _backdate(np.asarray(t, float), state, np.nan_to_num(np.abs(forward_jerk)), settings)
    if settings.settle_stop_onset and force_x is not None:
        _settle_stop_onsets(np.asarray(t, float), state, np.asarray(force_x, float), settings)
    decided = bool((state >= 0).any())
    if decided:
        first = int(np.flatnonzero(state >= 0)[0])
        state[:first] = state[first]
    else:
        state[:] = 1
    return MotionDecision(moving=state.astype(bool), rule=rule, decided=decided)


def _backdate(
    t: NDArray[np.float64],
    state: NDArray[np.int8],
    jerk: NDArray[np.float64],
    settings: MotionSettings,
) -> None:
    """Move each stopped → moving transition back over the jerk that led up to it (in place).

    The jerk is the difference of two consecutive means over ``forward_jerk_timescale_s``, so it
    lags the motion by that much: the onset is put one time scale before the first sample of the
    run of |jerk| above ``onset_jerk_level`` that leads to the detection.
    """
    rate = nominal_rate(t)
    lag = samples(settings.forward_jerk_timescale_s, rate, least=0)
    quiet = jerk <= settings.onset_jerk_level
    for stop_start, stop_end in intervals(state == 0):
        k = stop_end + 1
        if k >= state.size or state[k] != 1:
            continue
        first = max(stop_start + 1, int(np.searchsorted(t, t[k] - settings.max_backdate_s)))
        run = quiet[first:k]
        j = first + (int(np.flatnonzero(run)[-1]) + 1 if run.any() else 0)
        if j < k:
            state[max(first, j - lag) : k] = 1


def _settle_stop_onsets(
    t: NDArray[np.float64],
    state: NDArray[np.int8],
    force_x: NDArray[np.float64],
    settings: MotionSettings,
) -> None:
    """Move each moving → stopped transition forward to where f_x has settled (in place)."""
    rate = nominal_rate(t)
    window = samples(settings.settle_window_s, rate)
    longest = samples(settings.max_settle_s, rate, least=0)
    cumulative = np.concatenate([[0.0], np.cumsum(force_x)])
    for k, end in intervals(state == 0):
        if k == 0 or state[k - 1] != 1:  # the log's start, or after an undecided stretch
            continue
        if end + 1 - (k + longest) < window:  # too short to know the force at rest
            continue
        at_rest = float(np.median(force_x[k + longest : end + 1]))
        starts = np.arange(k, k + longest + 1)
        means = (cumulative[starts + window] - cumulative[starts]) / window
        settled = np.flatnonzero(np.abs(means - at_rest) <= settings.settle_tolerance)
        if settled.size and settled[0] > 0:
            state[k : k + settled[0]] = 1
