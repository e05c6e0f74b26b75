"""Compiled kernels: Mamdani inference with an exact centroid, and Table 2's state machine.

The aggregated output μ(y) = max_j min(α_j, T_j(y)) is piecewise linear. For output sets that
form a chain (Table 1's Stop, Uncertainty and Move: in order, each overlapping its neighbours
alone) its area and first moment have a closed form in the clip levels α_j, integrated over the
height (:func:`_chain_centroid`). For any other sets, between the trapezoid vertices, the pairwise
intersections of their sides (fixed) and the points where a side reaches one of the clip levels
(per sample) μ is linear, so its area and first moment are summed exactly segment by segment
(:func:`_centroid`). numba compiles it once (cached on disk).
"""

from __future__ import annotations

import numba
import numpy as np

from fuzzynav.estimator._cache import refresh

refresh()  # before any kernel below is loaded from numba's cache (see there)


@numba.njit(cache=True, inline="always")
def trapezoid(y: float, a: float, b: float, c: float, d: float) -> float:
    """Membership of ``y`` in the trapezoid (a, b, c, d); the same piecewise rule as Python's."""
    if y < a or y > d:
        return 0.0
    if y < b:
        return (y - a) / (b - a)
    if y <= c:
        return 1.0
    return (d - y) / (d - c)


@numba.njit(cache=True, inline="always")
def _aggregate(y: float, alpha: np.ndarray, traps: np.ndarray) -> float:
    mu = 0.0
    for j in range(traps.shape[0]):
        mu = max(
            mu, min(alpha[j], trapezoid(y, traps[j, 0], traps[j, 1], traps[j, 2], traps[j, 3]))
        )
    return mu


@numba.njit(cache=True, inline="always")
def _centroid(
    alpha: np.ndarray,
    traps: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    points: np.ndarray,
) -> float:
    """The centroid of the aggregated output; ``points`` is room for the breakpoints
    (``static.size + 2 m²`` of them)."""
    m = traps.shape[0]
    s = static.shape[0]
    for p in range(s):  # a loop: a slice assignment compiles numba's shape-mismatch message (3 s)
        points[p] = static[p]
    count = s
    for k in range(m):
        level = alpha[k]
        if level <= 0.0:
            continue
        for j in range(m):
            a, b, c, d = traps[j, 0], traps[j, 1], traps[j, 2], traps[j, 3]
            if b > a:
                y = a + level * (b - a)
                if lo < y < hi:
                    points[count] = y
                    count += 1
            if d > c:
                y = d - level * (d - c)
                if lo < y < hi:
                    points[count] = y
                    count += 1
    for p in range(s, count):  # insertion sort of the added points into the sorted static ones
        value = points[p]
        q = p - 1
        while q >= 0 and points[q] > value:
            points[q + 1] = points[q]
            q -= 1
        points[q + 1] = value
    area = 0.0
    moment = 0.0
    y0 = points[0]
    mu0 = _aggregate(y0, alpha, traps)
    for p in range(1, count):
        y1 = points[p]
        mu1 = _aggregate(y1, alpha, traps)
        width = y1 - y0
        if width > 0.0:
            area += 0.5 * width * (mu0 + mu1)
            moment += width * (y0 * (2.0 * mu0 + mu1) + y1 * (mu0 + 2.0 * mu1)) / 6.0
        y0 = y1
        mu0 = mu1
    return moment / area if area > 0.0 else np.nan


@numba.njit(cache=True, inline="always")
def _linear_integral(u0: float, u1: float, h: float) -> float:
    """∫₀ʰ (u0 + u1·η) dη."""
    return h * (u0 + 0.5 * u1 * h)


@numba.njit(cache=True, inline="always")
def _square_integral(u0: float, u1: float, h: float) -> float:
    """∫₀ʰ (u0 + u1·η)² dη."""
    return h * (u0 * u0 + h * (u0 * u1 + h * u1 * u1 / 3.0))


@numba.njit(cache=True, inline="always")
def _chain_centroid(alpha: np.ndarray, traps: np.ndarray) -> float:
    """The centroid of the aggregated output of a chain of output sets (:func:`.fuzzy.is_chain`),
    in closed form: integrated over the height η instead of along y.

    At height η ≤ α_j, set j's clipped trapezoid covers [l_j(η), r_j(η)] with
    l_j = a + (b - a)·η and r_j = d - (d - c)·η. In a chain only neighbours overlap, on
    [l_{j+1}, r_j], so the union's width is the sets' widths less their neighbours' overlaps;
    area = ∫ width dη and first moment = ∫ (r² - l²)/2 dη over those intervals, each the
    integral of a linear or a squared linear function of η up to a clip level (or to the height
    where two neighbours' sides cross). The same area and moment as :func:`_centroid`'s sum along
    y, with no breakpoints to find or sort."""
    m = traps.shape[0]
    area = 0.0
    moment = 0.0  # twice the first moment
    for j in range(m):
        h = alpha[j]
        if h > 0.0:
            a, b, c, d = traps[j, 0], traps[j, 1], traps[j, 2], traps[j, 3]
            area += _linear_integral(d - a, (c - d) - (b - a), h)
            moment += _square_integral(d, c - d, h) - _square_integral(a, b - a, h)
    for j in range(m - 1):
        h = min(alpha[j], alpha[j + 1])
        r0, r1 = traps[j, 3], traps[j, 2] - traps[j, 3]
        l0, l1 = traps[j + 1, 0], traps[j + 1, 1] - traps[j + 1, 0]
        gap, closing = r0 - l0, l1 - r1  # the overlap's width is gap - closing·η
        if h > 0.0 and gap > 0.0:
            if closing > 0.0:
                h = min(h, gap / closing)
            area -= _linear_integral(gap, -closing, h)
            moment -= _square_integral(r0, r1, h) - _square_integral(l0, l1, h)
    return 0.5 * moment / area if area > 0.0 else np.nan


@numba.njit(cache=True, inline="always")
def membership(x: float, rows: np.ndarray, q: int, term: int) -> float:
    """The degree of ``x`` in the trapezoid of a :func:`.fuzzy.membership_rows` row, without
    branches (the inputs of a drive's rating jump around the breakpoints): each side's line, 1
    from its inner vertex on, and the lower of the two, not below 0. ``trapezoid``'s rule: 0 outside
    [a, d], 1 on [b, c], and a vertical side is 1 from its point on."""
    rise = (x - rows[q, term, 0]) * rows[q, term, 4]
    fall = (rows[q, term, 3] - x) * rows[q, term, 5]
    rise = 1.0 if x >= rows[q, term, 1] else rise
    fall = 1.0 if x <= rows[q, term, 2] else fall
    return max(0.0, min(rise, fall))


@numba.njit(cache=True, inline="always")
def _strengths(
    x, input_rows, rule_terms, rule_output, memberships, rules, sets, inputs, terms, keep
):
    """Each rule's strength (written to ``rules`` with ``keep``) and each output set's (to
    ``sets``) for the input row ``x``, its ``inputs`` × ``terms`` degrees worked out once into
    ``memberships`` and shared by the rules. Returns whether an input is NaN."""
    missing = False
    for q in range(inputs):
        missing |= np.isnan(x[q])
        for term in range(terms):
            memberships[q, term] = membership(x[q], input_rows, q, term)
    sets[:] = 0.0
    for rule in range(rule_terms.shape[0]):
        strength = 1.0
        for q in range(inputs):
            term = rule_terms[rule, q]
            if term >= 0:
                strength = min(strength, memberships[q, term])
        if keep:
            rules[rule] = strength
        k = rule_output[rule]
        sets[k] = max(sets[k], strength)
    return missing


@numba.njit(cache=True)
def _any_centroid(sets, output_traps, static, lo, hi, points, table, known):
    """:func:`_centroid` of any output sets, each all-or-nothing pattern of strengths worked out
    once into ``table`` (bit k: set k) and looked up after."""
    pattern = -1
    if table.shape[0] > 0:
        pattern = 0
        for k in range(sets.shape[0]):
            if sets[k] == 1.0:
                pattern |= 1 << k
            elif sets[k] != 0.0:
                pattern = -1
                break
        if pattern >= 0 and known[pattern]:
            return table[pattern]
    rating = _centroid(sets, output_traps, static, lo, hi, points)
    if pattern >= 0:
        table[pattern], known[pattern] = rating, True
    return rating


@numba.njit(cache=True)
def _blank(rules: np.ndarray, sets: np.ndarray) -> None:
    """NaN strengths, for a NaN input."""
    rules[:] = np.nan
    sets[:] = np.nan


@numba.njit(cache=True, inline="always")
def rate_one(
    x: np.ndarray,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_traps: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    memberships: np.ndarray,
    rules: np.ndarray,
    sets: np.ndarray,
    points: np.ndarray,
    table: np.ndarray,
    known: np.ndarray,
    inputs: int,
    terms: int,
    chain: bool,
    keep: bool,
) -> float:
    """Rate one input row ``x`` (p,) on the input trapezoids ``input_rows``
    (:func:`.fuzzy.membership_rows`): the rating, with each output set's strength written to
    ``sets`` (m,) and, with ``keep``, each rule's to ``rules`` (r,); NaN (and NaN strengths) for
    a NaN input. ``memberships`` (p, t) is room for the input's degrees; ``points``, ``table``
    and ``known`` are :func:`_any_centroid`'s (:func:`centroid_room`, :func:`centroid_table`),
    used unless ``chain`` (:func:`.fuzzy.is_chain`) takes the closed form. ``inputs`` and
    ``terms`` are p and t.

    This is inlined: where the loop is hot, give ``inputs``, ``terms``, ``chain`` and ``keep`` as
    constants (3, 3, True for Table 1). The compiler then unrolls the loops and drops the
    branches, which take two thirds of the time otherwise, even untaken."""
    missing = _strengths(
        x, input_rows, rule_terms, rule_output, memberships, rules, sets, inputs, terms, keep
    )
    if chain:
        rating = _chain_centroid(sets, output_traps)
    else:
        rating = _any_centroid(sets, output_traps, static, lo, hi, points, table, known)
    if missing:
        rating = np.nan
        if keep:
            _blank(rules, sets)
    return rating


#: Output sets up to which :func:`_any_centroid` keeps the centroids of all-or-nothing strengths.
TABLE_SETS = 12


@numba.njit(cache=True, inline="always")
def centroid_table(output_traps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Room for :func:`_any_centroid`'s centroids of the output-set strengths that are all 0 or 1
    (bit k: set k), and which of them are known; empty beyond ``TABLE_SETS`` sets."""
    size = 1 << output_traps.shape[0] if output_traps.shape[0] <= TABLE_SETS else 0
    return np.empty(size), np.zeros(size, np.bool_)


@numba.njit(cache=True, inline="always")
def centroid_room(static: np.ndarray, output_traps: np.ndarray) -> int:
    """How many breakpoints :func:`_centroid` may need."""
    return static.shape[0] + 2 * output_traps.shape[0] ** 2


@numba.njit(cache=True)
def infer(
    inputs: np.ndarray,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_traps: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    strengths: bool,
):
    """Rate each row of ``inputs`` (n, p) with the general centroid (:func:`_centroid`): for
    output sets that are no chain (:func:`infer_chained` rates a chain).

    Parameters
    ----------
    input_rows : (p, t, 6)
        Trapezoid of term ``t`` of input ``p``, as :func:`.fuzzy.membership_rows` gives it.
    rule_terms : (r, p) int
        Term index per input of each rule, -1 where the rule ignores that input.
    rule_output : (r,) int
        Output term of each rule.
    output_traps : (m, 4)
        Output trapezoids; ``static`` their fixed breakpoints in [lo, hi], sorted.
    strengths : bool
        Also return each rule's and output set's strength per sample; without, those arrays
        have no rows and only the rating is written (each sample's strengths then go to work
        arrays used again for the next).

    Returns
    -------
    rating (n,), rule strength (n, r), output-set strength (n, m); NaN rows for NaN inputs.
    """
    n = inputs.shape[0]
    r = rule_terms.shape[0]
    m = output_traps.shape[0]
    kept = n if strengths else 0
    rating = np.empty(n)
    rules = np.empty((kept, r))
    sets = np.empty((kept, m))
    points = np.empty(centroid_room(static, output_traps))
    table, known = centroid_table(output_traps)
    rule_work, set_work = np.empty(r), np.empty(m)
    memberships = np.empty(input_rows.shape[:2])
    # one core: compiled for two, it took 2 s longer to compile (once per install) than two cores
    # save on any log a person runs (36 ms an hour at 100 Hz)
    p, t = input_rows.shape[0], input_rows.shape[1]
    for i in range(n):
        rating[i] = rate_one(
            inputs[i], input_rows, rule_terms, rule_output, output_traps, static, lo, hi,
            memberships, rules[i] if strengths else rule_work, sets[i] if strengths else set_work,
            points, table, known, p, t, False, strengths,
        )  # fmt: skip
    return rating, rules, sets


@numba.njit(cache=True)
def infer_chained(
    inputs: np.ndarray,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_traps: np.ndarray,
):
    """:func:`infer` with the strengths, for output sets that form a chain
    (:func:`.fuzzy.is_chain`, Table 1's): their centroid in closed form
    (:func:`_chain_centroid`), bit for bit what :func:`infer` gives them. The batch's kernel: it
    compiles in a third of :func:`infer`'s time (1.5 s against 4.5 s, once per install), as it
    holds neither the general centroid nor the branches for the choice."""
    n = inputs.shape[0]
    rating = np.empty(n)
    rules = np.empty((n, rule_terms.shape[0]))
    sets = np.empty((n, output_traps.shape[0]))
    memberships = np.empty(input_rows.shape[:2])
    p, t = input_rows.shape[0], input_rows.shape[1]
    for i in range(n):
        missing = _strengths(
            inputs[i], input_rows, rule_terms, rule_output, memberships, rules[i], sets[i], p, t,
            True,
        )  # fmt: skip
        if missing:
            rating[i] = np.nan
            _blank(rules[i], sets[i])
        else:
            rating[i] = _chain_centroid(sets[i], output_traps)
    return rating, rules, sets


@numba.njit(cache=True)
def ratings(
    inputs: np.ndarray,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_traps: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
) -> np.ndarray:
    """The rating alone of each row of ``inputs`` (n, p), as :func:`infer` gives it, for Table
    1's shape (three inputs of three terms, chained output sets): a loop compiled for it
    (constants to :func:`rate_one`). A kernel of its own, so that a run that never asks for it
    (the batch keeps the strengths) does not compile it."""
    n = inputs.shape[0]
    rating = np.empty(n)
    rule_work, set_work = np.empty(rule_terms.shape[0]), np.empty(output_traps.shape[0])
    memberships = np.empty((3, 3))
    points = np.empty(0)  # unused with chained sets, as is the table
    table, known = np.empty(0), np.zeros(0, np.bool_)
    for i in range(n):
        rating[i] = rate_one(
            inputs[i], input_rows, rule_terms, rule_output, output_traps, static, lo, hi,
            memberships, rule_work, set_work, points, table, known, 3, 3, True, False,
        )  # fmt: skip
    return rating


@numba.njit(cache=True)
def decide(
    t: np.ndarray,
    rating: np.ndarray,
    forward_jerk: np.ndarray,
    move_level: float,
    stop_level: float,
    jerk_criterion: float,
    hold: float,
    confirm: float,
    confirm_level: float,
    persist: float,
    arm: float,
):
    """Table 2: the motion state per sample and the rule that set it.

    Rule 4 is armed once the vehicle has been stopped for ``arm`` seconds (the span of the
    forward jerk's data, so the easing-off of the braking that ended the stop does not count).
    After it fires the vehicle is starting: rule 2 stops it again only once ``hold`` seconds have
    passed, the rating has risen above ``confirm_level`` (the accumulated jerk has seen the
    motion) and has then stayed at the stop level for ``persist`` seconds; or, if the rating never
    rose within ``confirm`` seconds, the jolt was not a start and the samples since are stopped
    again. Returns ``moving`` (int8: 1 moving, 0 stopped, -1 undetermined before the first
    decision) and ``rule`` (int8: 1-4 as Table 2, 0 undetermined).
    """
    n = rating.shape[0]
    moving = np.empty(n, dtype=np.int8)
    rule = np.zeros(n, dtype=np.int8)
    state = -1
    fired = -1  # index where rule 4 fired while the start is not settled, else -1
    confirmed = False
    stopped_since = -np.inf
    low_since = np.inf
    for i in range(n):
        r = rating[i]
        low = r <= stop_level
        if not low:
            low_since = np.inf
        elif low_since == np.inf:
            low_since = t[i]
        if fired >= 0 and r > confirm_level:
            confirmed = True
        jolt = abs(forward_jerk[i]) > jerk_criterion and t[i] - stopped_since >= arm
        if state == 0 and jolt and not r >= move_level:
            state = 1
            rule[i] = 4
            fired, confirmed = i, False
        elif r >= move_level:
            state = 1
            rule[i] = 1
            fired = -1
        elif low:
            stop = True
            if fired >= 0:
                elapsed = t[i] - t[fired]
                settled = confirmed and elapsed >= hold and t[i] - low_since >= persist
                stop = settled or (not confirmed and elapsed >= confirm)
                if stop and not confirmed:  # a jolt, not a start: stopped all along
                    for k in range(fired, i):
                        moving[k] = 0
                        rule[k] = 2
                if stop:
                    fired = -1
            if stop:
                if state != 0:
                    stopped_since = t[i]
                state = 0
                rule[i] = 2
            else:
                rule[i] = 3
        elif state >= 0:
            rule[i] = 3
        moving[i] = state
    return moving, rule


@numba.njit(cache=True)
def integrate_full(
    t: np.ndarray,
    gyr: np.ndarray,
    error_rate: np.ndarray,
    reset: np.ndarray,
    reset_value: np.ndarray,
    initial: np.ndarray,
) -> np.ndarray:
    """Integrate the full eq. 1-3 (Heun) from ``initial`` (roll, pitch, yaw; rad).

    At samples with ``reset`` the attitude is set to ``reset_value`` (NaN components keep the
    current value) and held; elsewhere the Euler rates minus ``error_rate`` (n, 3) are integrated.
    """
    n = t.shape[0]
    out = np.empty((n, 3))
    a0, a1, a2 = initial[0], initial[1], initial[2]
    for i in range(n):
        if reset[i]:
            v = reset_value[i]
            a0 = a0 if np.isnan(v[0]) else v[0]
            a1 = a1 if np.isnan(v[1]) else v[1]
            a2 = a2 if np.isnan(v[2]) else v[2]
        elif i > 0:
            w, u, e = gyr[i - 1], gyr[i], error_rate[i]
            a0, a1, a2 = heun_step(
                a0, a1, a2, w[0], w[1], w[2], u[0], u[1], u[2], e[0], e[1], e[2], t[i] - t[i - 1]
            )
        out[i, 0], out[i, 1], out[i, 2] = a0, a1, a2
    return out


@numba.njit(cache=True, inline="always")
def heun_step(a0, a1, a2, wx0, wy0, wz0, wx1, wy1, wz1, e0, e1, e2, dt):
    """One Heun step of the full eq. 1-3 from roll, pitch, yaw (a0, a1, a2; rad) over ``dt`` (s),
    the body rates (rad/s) at its start (w*0) and end (w*1) less the Euler-rate errors (e0, e1,
    e2; rad/s): the attitude at its end."""
    r0, r1, r2 = full_rates(a0, a1, wx0, wy0, wz0)
    r0, r1, r2 = r0 - e0, r1 - e1, r2 - e2
    q0, q1, q2 = full_rates(a0 + dt * r0, a1 + dt * r1, wx1, wy1, wz1)
    q0, q1, q2 = q0 - e0, q1 - e1, q2 - e2
    return a0 + 0.5 * dt * (r0 + q0), a1 + 0.5 * dt * (r1 + q1), a2 + 0.5 * dt * (r2 + q2)


@numba.njit(cache=True, inline="always")
def full_rates(phi: float, theta: float, wx: float, wy: float, wz: float):
    """The full eq. 1-3: the Euler rates (rad/s) of the body rates (wx, wy, wz; rad/s) at roll
    φ and pitch θ (rad)."""
    return euler_rates(np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta), wx, wy, wz)


@numba.njit(cache=True, inline="always")
def euler_rates(sf: float, cf: float, tt: float, ct: float, wx: float, wy: float, wz: float):
    """Eq. 1-3 with the trigonometry given: sin φ, cos φ, tan θ and cos θ, and the body rates
    (wx, wy, wz; rad/s). Returns the Euler rates (rad/s)."""
    return wx + sf * tt * wy + cf * tt * wz, cf * wy - sf * wz, (sf * wy + cf * wz) / ct


@numba.njit(cache=True)
def integrate_roll(
    t: np.ndarray, gyr: np.ndarray, pitch: np.ndarray, start: float, roll_error: float
) -> np.ndarray:
    """Eq. 1 alone, explicit Euler: φ from ``start`` at t[0] with pitch θ given (rad)."""
    n = t.shape[0]
    out = np.empty(n)
    out[0] = start
    for k in range(1, n):
        phi, tt = out[k - 1], np.tan(pitch[k - 1])
        w = gyr[k - 1]
        rate = w[0] + tt * (np.sin(phi) * w[1] + np.cos(phi) * w[2]) - roll_error
        out[k] = phi + rate * (t[k] - t[k - 1])
    return out


@numba.njit(cache=True)
def integrate_tilt(
    t: np.ndarray,
    gyr: np.ndarray,
    given_roll: np.ndarray,
    carried: np.ndarray,
    turning: np.ndarray,
    start_pitch: float,
    roll_error: float,
    pitch_error: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch (rad) integrated together over a segment from ``start_pitch`` at t[0].

    The roll is ``given_roll`` where ``carried`` is False and eq. 1 (explicit Euler, from the
    roll before, with the pitch as it is integrated) where it is True; the pitch is the
    simplified eq. 2, θ̇ = cos φ ω_y − [turning] sin φ ω_z (trapezoid), on that roll. Each is
    less its error rate (rad/s).
    """
    n = t.shape[0]
    roll = given_roll.copy()
    pitch = np.empty(n)
    pitch[0] = start_pitch
    previous = np.cos(roll[0]) * gyr[0, 1] - pitch_error
    if turning[0]:
        previous -= np.sin(roll[0]) * gyr[0, 2]
    for k in range(1, n):
        dt = t[k] - t[k - 1]
        if carried[k]:
            phi, w = roll[k - 1], gyr[k - 1]
            rate = w[0] + np.tan(pitch[k - 1]) * (np.sin(phi) * w[1] + np.cos(phi) * w[2])
            roll[k] = phi + (rate - roll_error) * dt
        rate = np.cos(roll[k]) * gyr[k, 1] - pitch_error
        if turning[k]:
            rate -= np.sin(roll[k]) * gyr[k, 2]
        pitch[k] = pitch[k - 1] + 0.5 * (previous + rate) * dt
        previous = rate
    return roll, pitch


@numba.njit(cache=True, inline="always")
def speed_faked_tilt(span: float, gravity: float, speed_change: float) -> float:
    """The tilt (rad) that a speed change of ``speed_change`` (m/s) fakes over ``span`` s in the
    trend of a pitch taken against f_x, whose dV/dt is in f_x: an impulse of ΔV / g at the end
    of the fit tilts the least-squares line by 6 ΔV / (g T²), 6 ΔV / (g T) over the span (the
    levelling's bound, batch and online: ``integrity.level_speed_change``)."""
    return 6.0 * speed_change / (gravity * span)
