"""Compiled kernel of the Mamdani inference: memberships, rules, aggregation, exact centroid.

The aggregated output μ(y) = max_j min(α_j, T_j(y)) is piecewise linear; between the trapezoid
vertices, the pairwise intersections of their sides (fixed) and the points where a side reaches
one of the clip levels α_k (per sample) it is linear, so its area and first moment are summed
exactly segment by segment. numba compiles it once (cached on disk); samples run in parallel.
"""

from __future__ import annotations

import numba
import numpy as np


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
    alpha: np.ndarray, traps: np.ndarray, static: np.ndarray, lo: float, hi: float
) -> float:
    m = traps.shape[0]
    s = static.shape[0]
    points = np.empty(s + 2 * m * m)
    points[:s] = static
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


@numba.njit(cache=True, parallel=True)
def infer(
    inputs: np.ndarray,
    input_traps: np.ndarray,
    rule_terms: np.ndarray,
    rule_output: np.ndarray,
    output_traps: np.ndarray,
    static: np.ndarray,
    lo: float,
    hi: float,
):
    """Rate each row of ``inputs`` (n, p).

    Parameters
    ----------
    input_traps : (p, t, 4)
        Trapezoid of term ``t`` of input ``p``.
    rule_terms : (r, p) int
        Term index per input of each rule, -1 where the rule ignores that input.
    rule_output : (r,) int
        Output term of each rule.
    output_traps : (m, 4)
        Output trapezoids; ``static`` their fixed breakpoints in [lo, hi], sorted.

    Returns
    -------
    rating (n,), rule strength (n, r), output-set strength (n, m); NaN rows for NaN inputs.
    """
    n, p = inputs.shape
    r = rule_terms.shape[0]
    m = output_traps.shape[0]
    rating = np.empty(n)
    rules = np.empty((n, r))
    sets = np.empty((n, m))
    for i in numba.prange(n):
        has_nan = False
        for q in range(p):
            if np.isnan(inputs[i, q]):
                has_nan = True
        if has_nan:
            rating[i] = np.nan
            rules[i, :] = np.nan
            sets[i, :] = np.nan
            continue
        for k in range(m):
            sets[i, k] = 0.0
        for rule in range(r):
            strength = 1.0
            for q in range(p):
                term = rule_terms[rule, q]
                if term >= 0:
                    mf = input_traps[q, term]
                    strength = min(strength, trapezoid(inputs[i, q], mf[0], mf[1], mf[2], mf[3]))
            rules[i, rule] = strength
            k = rule_output[rule]
            sets[i, k] = max(sets[i, k], strength)
        rating[i] = _centroid(sets[i], output_traps, static, lo, hi)
    return rating, rules, sets
