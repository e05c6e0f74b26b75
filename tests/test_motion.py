"""Table 2's decision rules on hand-made rating sequences."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.estimator.motion import MotionSettings, decide_motion
from fuzzynav.runs import intervals, moving_average

PLAIN = MotionSettings(backdate_onset=False)


def decide(rating, jerk=None, settings=PLAIN, rate=10.0):
    rating = np.asarray(rating, float)
    t = np.arange(rating.size) / rate
    jerk = np.zeros_like(rating) if jerk is None else np.asarray(jerk, float)
    return decide_motion(t, rating, jerk, settings)


def test_rules_1_to_3() -> None:
    d = decide([0.95, 0.5, 0.05, 0.3, 0.948, 0.9495, 0.0505, 0.06])
    assert d.moving.tolist() == [True, True, False, False, False, True, False, False]
    assert d.rule.tolist() == [1, 3, 2, 3, 3, 1, 2, 3]  # 0.9495 and 0.0505 are "equal" (±0.001)


def test_start_before_any_decision_takes_the_first_decided_state() -> None:
    d = decide([np.nan, 0.5, 0.4, 0.05, 0.05])
    assert d.decided and not d.moving.any()
    assert d.rule.tolist() == [0, 0, 0, 2, 2]
    d = decide([0.5, 0.6, 0.7])
    assert not d.decided and d.moving.all()


def test_rule_4_moves_at_once_and_the_rating_confirms_it() -> None:
    """Stopped 2 s (armed after 1 s), a jolt: moving at once; the rating leaves 0.05 within the
    hold, so the state stays moving (rule 3) until rule 2 or 1 speak."""
    rating = [0.05] * 25 + [0.3] * 10 + [0.95] * 5
    jerk = [0.0] * 40
    jerk[20] = 5.0
    d = decide(rating, jerk)
    assert not d.moving[:20].any()
    assert d.rule[20] == 4
    assert d.moving[20:].all()


def test_an_unconfirmed_jolt_is_undone() -> None:
    """A jolt (a door, a passenger) with the rating staying at 0.05 for the whole 5-s hold:
    stopped all along."""
    rating = [0.05] * 100
    jerk = [0.0] * 100
    jerk[20] = 5.0
    d = decide(rating, jerk)
    assert not d.moving.any()
    assert d.rule[70] == 2


def test_rule_4_is_not_armed_right_after_a_stop() -> None:
    """The easing-off of the braking that ended the stop is a forward jerk, not a start."""
    rating = [0.95] * 5 + [0.05] * 30
    jerk = [0.0] * 35
    jerk[8] = 3.0  # 0.3 s into the stop: not armed (needs 2 x 0.5 s)
    jerk[25] = 3.0  # 2 s into the stop: armed
    d = decide(rating, jerk)
    assert not d.moving[5:25].any()
    assert d.moving[25] and d.rule[25] == 4


def test_rule_4_has_precedence_over_rule_2_only_when_stopped() -> None:
    rating = [0.05] * 20 + [0.95] + [0.05] * 5
    jerk = [0.0] * 26
    jerk[21] = 3.0  # moving, then rating says stop while the jerk is high: rule 2
    d = decide(rating, jerk)
    assert d.rule[21] == 2 and not d.moving[21]


def test_backdating_moves_the_onset_over_the_jerk_that_led_to_it() -> None:
    rate = 10.0
    rating = [0.05] * 30 + [0.95] * 10
    jerk = [0.0] * 25 + [0.4, 0.5, 0.6, 0.7, 0.75] + [0.75] * 10  # below rule 4's 0.8
    plain = decide(rating, jerk)
    assert plain.moving.tolist().index(True) == 30
    backdated = decide(rating, jerk, MotionSettings(), rate)
    # first sample above 0.3 m/s³ is 25, minus the 0.5-s jerk lag (5 samples)
    assert backdated.moving.tolist().index(True) == 20


def test_intervals() -> None:
    assert intervals(np.array([1, 1, 0, 1, 0, 0, 1], bool)) == [(0, 1), (3, 3), (6, 6)]
    assert intervals(np.zeros(4, bool)) == []


def test_a_creeping_start_does_not_restop_on_a_flickering_rating() -> None:
    """After a rule-4 start the rating grazes Uncertainty and dips back to 0.05 (a real car
    creeping off, ../shared/data): no new stop unless 0.05 persists for 1 s."""
    rating = [0.05] * 40 + [0.05, 0.37, 0.05, 0.05, 0.37, 0.46, 0.05, 0.47, 0.5, 0.95] + [0.95] * 5
    jerk = [0.0] * 55
    jerk[20] = 1.5
    d = decide(rating, jerk)
    assert d.moving[20:].all()
    rating = [0.05] * 30 + [0.95] * 5 + [0.05] * 30
    jerk = [0.0] * 65
    jerk[20] = 1.5
    d = decide(rating, jerk)  # rule 1 takes over from rule 4; then rule 2 as the paper has it
    assert d.moving[20:35].all() and not d.moving[35:].any()
    rating = [0.05] * 30 + [0.44] * 5 + [0.05] * 80
    d = decide(rating, [0.0] * 20 + [1.5] + [0.0] * 94)  # a settling jolt: Uncertainty only
    assert not d.moving.any()


def test_a_stop_onset_waits_for_the_brake_to_let_go() -> None:
    """Rule 2 stops the car at 5 s, but it brakes steadily at 0.4 m/s² until 7 s: the onset
    moves to where f_x settles on its value at rest (g sin θ = -0.2 m/s² on a slope)."""
    rate = 10.0
    t = np.arange(0.0, 20.0, 1 / rate)
    rating = np.where(t < 5.0, 0.95, 0.05)
    force_x = np.where(t < 7.0, -0.6, -0.2) + 0.02 * np.sin(7.0 * t)  # noise well below 0.1
    settle = MotionSettings(backdate_onset=False, settle_stop_onset=True)
    d = decide_motion(t, rating, np.zeros_like(t), settle, force_x)
    ((a, b),) = intervals(~d.moving)
    # the first 1-s mean within 0.1 of -0.2 holds at most 2 braking samples (2 · 0.4 / 10)
    assert t[a] == pytest.approx(6.8) and b == t.size - 1
    off = decide_motion(t, rating, np.zeros_like(t), MotionSettings(backdate_onset=False))
    assert t[np.flatnonzero(~off.moving)[0]] == 5.0  # without f_x the paper's onset stays
    still = decide_motion(t, rating, np.zeros_like(t), settle, np.full(t.size, -0.2))
    assert t[np.flatnonzero(~still.moving)[0]] == 5.0  # already at rest: nothing moves
    # never settling within max_settle_s: the onset is kept
    slow = np.where(t < 12.0, -0.6, -0.2)
    kept = decide_motion(t, rating, np.zeros_like(t), settle, slow)
    assert t[np.flatnonzero(~kept.moving)[0]] == 5.0


def test_moving_average_is_the_centred_mean_of_the_samples_that_exist() -> None:
    """Against its definition, sample by sample: logs shorter and longer than the window, even
    and odd windows, one and three columns."""
    rng = np.random.default_rng(8)
    for n in (0, 1, 2, 5, 9, 10, 11, 60):
        for length in (1, 2, 3, 4, 10, 11, 25):
            for shape in ((n,), (n, 3)):
                x = rng.normal(size=shape)
                half = length // 2
                expected = np.array(
                    [x[max(i - half, 0) : i - half + length].mean(axis=0) for i in range(n)]
                ).reshape(shape)
                np.testing.assert_allclose(
                    moving_average(x, length), expected, rtol=1e-12, atol=1e-12
                )
