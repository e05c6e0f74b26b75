"""Compiled kernels: Mamdani inference with an exact centroid, and Table 2's state machine.

The aggregated output μ(y) = max_j min(α_j, T_j(y)) is piecewise linear; between the trapezoid
vertices, the pairwise intersections of their sides (fixed) and the points where a side reaches
one of the clip levels α_k (per sample) it is linear, so its area and first moment are summed
exactly segment by segment. numba compiles it once (cached on disk); samples run in parallel.
"""

from __future__ import annotations

import numba
import numpy as np

#: Columns of a membership row (:func:`membership_rows`): the trapezoid's a, b, c, d and the
#: reciprocals of its rise b − a and fall d − c (inf for a vertical side, NaN for a shoulder).
A, B, C, D, INV_RISE, INV_FALL = range(6)


def membership_rows(traps: np.ndarray) -> np.ndarray:
    """Trapezoids (..., 4) as the kernels' membership rows (..., 6): a, b, c, d, 1/(b − a),
    1/(d − c), so a membership costs no division."""
    traps = np.asarray(traps, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = 1.0 / (traps[..., B] - traps[..., A])
        fall = 1.0 / (traps[..., D] - traps[..., C])
    return np.ascontiguousarray(np.concatenate([traps, rise[..., None], fall[..., None]], -1))


@numba.njit(cache=True, inline="always", error_model="numpy")
def membership(
    y: float, a: float, b: float, c: float, d: float, inv_rise: float, inv_fall: float
) -> float:
    """Membership of ``y`` in the trapezoid of a membership row (a, b, c, d, 1/(b − a),
    1/(d − c)): 0 outside [a, d], rising to 1 at b, 1 up to c, falling to 0 at d; Python's rule
    (:class:`.fuzzy.Trapezoid`) to an ulp, but without a branch, so random inputs cost no
    mispredicted jumps."""
    rise = min((y - a) * inv_rise, 1.0)
    fall = min((d - y) * inv_fall, 1.0)
    inside = rise if y < b else (1.0 if y <= c else fall)
    return 0.0 if (y < a) | (y > d) else inside


@numba.njit(cache=True, inline="always", error_model="numpy")
def _aggregate(y: float, alpha: np.ndarray, rows: np.ndarray, active: np.ndarray, na: int) -> float:
    """μ(y) = max over the ``na`` active output sets j of min(α_j, T_j(y))."""
    mu = 0.0
    for q in range(na):
        j = active[q]
        mu = max(
            mu,
            min(
                alpha[j],
                membership(
                    y,
                    rows[j, A],
                    rows[j, B],
                    rows[j, C],
                    rows[j, D],
                    rows[j, INV_RISE],
                    rows[j, INV_FALL],
                ),
            ),
        )
    return mu


@numba.njit(cache=True, inline="always", error_model="numpy")
def _centroid(
    alpha: np.ndarray,
    rows: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    points: np.ndarray,
    active: np.ndarray,
) -> float:
    """The centroid of the aggregated output of set strengths ``alpha`` (m,); ``points`` and
    ``active`` are room for the breakpoints (:func:`fuzzy_work`) and the sets' indices.

    Only the sets with α > 0 shape μ, and only between the outermost ends of their supports,
    which are among the ``static`` points. Besides those, μ bends only where a side of an active
    set j reaches a clip level α_k ≤ α_j: its own (the flat top of its clipped set starts) or
    a lower one (it crosses the flat top of set k); a side cannot cross a higher top.
    """
    na = 0
    left, right = hi, lo
    for j in range(rows.shape[0]):
        if alpha[j] > 0.0:
            active[na] = j
            na += 1
            left = min(left, max(rows[j, A], lo))
            right = max(right, min(rows[j, D], hi))
    count = 0
    for p in range(static.shape[0]):  # none when no set is active: left > right
        if left <= static[p] <= right:
            points[count] = static[p]
            count += 1
    fixed = count
    for qk in range(na):
        level = alpha[active[qk]]
        for qj in range(na):
            j = active[qj]
            if alpha[j] < level or (alpha[j] == level and qj != qk):
                continue
            if rows[j, B] > rows[j, A]:
                y = rows[j, A] + level * (rows[j, B] - rows[j, A])
                if left < y < right:
                    points[count] = y
                    count += 1
            if rows[j, D] > rows[j, C]:
                y = rows[j, D] - level * (rows[j, D] - rows[j, C])
                if left < y < right:
                    points[count] = y
                    count += 1
    for p in range(fixed, count):  # insertion sort of the added points into the sorted static ones
        value = points[p]
        q = p - 1
        while q >= 0 and points[q] > value:
            points[q + 1] = points[q]
            q -= 1
        points[q + 1] = value
    area = 0.0
    moment = 0.0  # six times the first moment
    y0 = points[0] if count > 0 else 0.0
    mu0 = _aggregate(y0, alpha, rows, active, na)
    for p in range(1, count):
        y1 = points[p]
        mu1 = _aggregate(y1, alpha, rows, active, na)
        width = y1 - y0
        if width > 0.0:
            area += 0.5 * width * (mu0 + mu1)
            moment += width * (y0 * (2.0 * mu0 + mu1) + y1 * (mu0 + 2.0 * mu1))
        y0 = y1
        mu0 = mu1
    return moment / (6.0 * area) if area > 0.0 else np.nan


@numba.njit(cache=True, error_model="numpy")
def rate_rows(
    inputs: np.ndarray,
    first: int,
    stop: int,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_rows: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    rating: np.ndarray,
    rules: np.ndarray,
    sets: np.ndarray,
    work: tuple,
) -> None:
    """Rate the input rows ``first`` to ``stop`` − 1 of ``inputs`` (n, p) with the system of
    :attr:`.fuzzy.FuzzyEngine.arrays` into the same rows of ``rating``, and of ``rules`` (n, r)
    and ``sets`` (n, m), each rule's and output set's strength, unless those have no rows;
    ``work`` is :func:`fuzzy_work`'s. NaN throughout for a NaN input.

    The centroid of all-or-nothing set strengths (most of a drive's samples: its stops and its
    certain motion) is worked out once and looked up after. One call rates many rows: numba
    keeps every array argument of a call alive (a reference count each), which would cost more
    than the rating itself per sample.
    """
    mu, strength_of, set_of, points, active, table, known = work
    p, terms = input_rows.shape[0], input_rows.shape[1]
    r, m = rule_terms.shape[0], output_rows.shape[0]
    keep = rules.shape[0] > 0
    for i in range(first, stop):
        unknown = False
        for q in range(p):
            y = inputs[i, q]
            unknown |= np.isnan(y)
            for term in range(terms):
                mu[q * terms + term] = membership(
                    y,
                    input_rows[q, term, A],
                    input_rows[q, term, B],
                    input_rows[q, term, C],
                    input_rows[q, term, D],
                    input_rows[q, term, INV_RISE],
                    input_rows[q, term, INV_FALL],
                )
        value = np.nan
        if unknown:
            strength_of[:] = np.nan
            set_of[:] = np.nan
        else:
            set_of[:] = 0.0
            for rule in range(r):
                strength = 1.0
                for q in range(p):
                    strength = min(strength, mu[rule_terms[rule, q]])
                strength_of[rule] = strength
                k = rule_output[rule]
                set_of[k] = max(set_of[k], strength)
            pattern = 0 if table.shape[0] > 0 else -1
            for k in range(m if pattern == 0 else 0):
                if set_of[k] == 1.0:
                    pattern |= 1 << k
                elif set_of[k] != 0.0:
                    pattern = -1
            if pattern >= 0 and known[pattern]:
                value = table[pattern]
            else:
                value = _centroid(set_of, output_rows, static, lo, hi, points, active)
                if pattern >= 0:
                    table[pattern], known[pattern] = value, True
        rating[i] = value
        if keep:
            rules[i] = strength_of
            sets[i] = set_of


#: Output sets up to which :func:`rate_rows` keeps the centroids of all-or-nothing strengths.
TABLE_SETS = 12


@numba.njit(cache=True, inline="always")
def fuzzy_work(
    input_rows: np.ndarray, rule_terms: np.ndarray, output_rows: np.ndarray, static: np.ndarray
):
    """:func:`rate_rows`' work arrays: the input terms' memberships, with a last 1 that a rule's
    ignored input points at (p·t + 1); one sample's rule (r,) and output-set (m,) strengths; room
    for the centroid's breakpoints and active sets; the centroids of the all-or-nothing set
    strengths (bit k: set k; empty beyond ``TABLE_SETS`` sets) and which of them are known."""
    mu = np.empty(input_rows.shape[0] * input_rows.shape[1] + 1)
    mu[-1] = 1.0
    m = output_rows.shape[0]
    size = 1 << m if m <= TABLE_SETS else 0
    return (
        mu,
        np.empty(rule_terms.shape[0]),
        np.empty(m),
        np.empty(static.shape[0] + 2 * m * m),
        np.empty(m, np.int64),
        np.empty(size),
        np.zeros(size, np.bool_),
    )


#: Samples each task of :func:`infer` rates with one set of work arrays.
INFER_BLOCK = 4096


@numba.njit(cache=True, parallel=True)
def infer(
    inputs: np.ndarray,
    input_rows: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_rows: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
    strengths: bool,
):
    """Rate each row of ``inputs`` (n, p).

    Parameters
    ----------
    input_rows : (p, t, 6)
        Membership row (:func:`membership_rows`) of term ``t`` of input ``p``.
    rule_terms : (r, p) int
        Each rule's term per input as an index q·t + term into the memberships, p·t where the
        rule ignores that input.
    rule_output : (r,) int
        Output term of each rule.
    output_rows : (m, 6)
        Output membership rows; ``static`` their fixed breakpoints in [lo, hi], sorted.
    strengths : bool
        Also return every rule's and output set's strength; without, those arrays are (0, r)
        and (0, m), and the rating is all that is written.

    Returns
    -------
    rating (n,), rule strength (n, r), output-set strength (n, m); NaN rows for NaN inputs.
    """
    n = inputs.shape[0]
    kept = n if strengths else 0
    rating = np.empty(n)
    rules = np.empty((kept, rule_terms.shape[0]))
    sets = np.empty((kept, output_rows.shape[0]))
    for block in numba.prange((n + INFER_BLOCK - 1) // INFER_BLOCK):
        rate_rows(
            inputs,
            block * INFER_BLOCK,
            min(n, (block + 1) * INFER_BLOCK),
            input_rows,
            rule_terms,
            rule_output,
            output_rows,
            static,
            lo,
            hi,
            rating,
            rules,
            sets,
            fuzzy_work(input_rows, rule_terms, output_rows, static),
        )
    return rating, rules, sets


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
    sf, cf = np.sin(phi), np.cos(phi)
    tt, ct = np.tan(theta), np.cos(theta)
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
