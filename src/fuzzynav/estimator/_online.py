"""The online estimator's compiled core: one pass over the samples as they arrive.

Each arriving sample i goes through the causal stages (jerk and accumulated jerk, eq. 10-12;
the gyro and force scatter; the vibration scale; Table 1's rating; Table 2's state and the
look-back its rules take), and then sample k = i − L, whose L samples of look-ahead have now
arrived, is made final: its stop candidate judged by the physical checks, its attitude (eq. 1-5,
13), dead reckoning (eq. 7-9) and gyro-only baseline advanced. Everything the pass carries
between calls lives in the arrays of :func:`new_state`, and every sum is taken in the same order
whatever the chunking, so the output does not depend on how the samples were split into calls.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.core.cpu import CPUTargetOptions

from fuzzynav.estimator._kernels import (
    centroid_room,
    centroid_table,
    euler_rates,
    rate_one,
    speed_faked_tilt,
)

TWO_PI = 2.0 * np.pi  # rad
#: The pass allocates nothing (:func:`new_scratch`), so it is compiled without numba's reference
#: counts; the option is numba's own (private), and a numba without it compiles the pass with them.
NO_REFCOUNTS = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


def _layout(*names: str) -> tuple[int, ...]:
    """Consecutive indices for ``names``; a name ending in ``*k`` takes k slots."""
    out, at = [], 0
    for name in names:
        out.append(at)
        at += int(name.split("*")[1]) if "*" in name else 1
    out.append(at)  # the size
    return tuple(out)


# ring columns, per sample
(T, ACC, GYR, MAG, MEAN_F, MEAN_T, JERK, AJ_TERM, AJ, FWD_MEAN, FWD_T, FWD_JERK, SMOOTH_G, SMOOTH_F,
 SCATTER_G, SCATTER_F, RATING, STATE, AT_REST, TRAIL_YAW, TRAIL_FY, TRAIL_WZ, TURNING,
 COLUMNS) = _layout(
    "t", "acc*3", "gyr*3", "mag*3", "mean_f*3", "mean_t", "jerk*3", "aj_term*3", "aj*3", "fwd_mean",
    "fwd_t", "fwd_jerk", "smooth_g*3", "smooth_f*3", "scatter_g", "scatter_f", "rating", "state",
    "at_rest", "trail_yaw", "trail_fy", "trail_wz", "turning",
)  # fmt: skip

# float state
(S_LAG_F, S_LAG_T, S_AJ, S_FWD_F, S_FWD_T, S_SMOOTH_G, S_SMOOTH_F, S_SC_G, S_SC_G2, S_SC_F,
 S_SC_F2, T0, SCALE, STOPPED_SINCE, LOW_SINCE, ATT, BASE, SPEED, NORTH, EAST, ACCEL_PREV, GN_PREV,
 GE_PREV, B_SPEED, B_NORTH, B_EAST, B_ACCEL_PREV, B_GN_PREV, B_GE_PREV, GRAVITY, B_GRAVITY,
 RATE_APPLIED, STOP_TILT, STOP_GRAVITY, STOP_SUM, STOP_GYRO, BLOCK_SUM, BLOCK_M, BLOCK_M2,
 POOL_W, POOL_WR, POOL_WRR, RATE_SIGMA, ARW, LAST_REST_T, LAST_RATE_T, REF_G, SHAKE_W, SHAKE_G,
 SHAKE_F, INITIAL_YAW, INITIAL_SPEED, CAND_T, STOP_HEADING, ANCHOR_T, KF_P, KF_T, CORR_A, CORR_J,
 CORR_T, S_TRAIL_YAW, S_TRAIL_FY, S_TRAIL_WZ, SEG, STOP_FORCE, LAST_AID_T, INITIAL_TILT,
 TURNED, LEVEL_T, LEVEL_RAW, LEVEL_ROLL, LEVEL_FIT, LEVEL_PRIOR, ANCHORS, F_SIZE) = _layout(
    "s_lag_f*3", "s_lag_t", "s_aj*3", "s_fwd_f", "s_fwd_t", "s_smooth_g*3", "s_smooth_f*3",
    "s_sc_g*3", "s_sc_g2*3", "s_sc_f*3", "s_sc_f2*3", "t0", "scale", "stopped_since",
    "low_since", "att*3", "base*3", "speed", "north", "east", "accel_prev", "gn_prev", "ge_prev",
    "b_speed", "b_north", "b_east", "b_accel_prev", "b_gn_prev", "b_ge_prev", "gravity",
    "b_gravity", "rate_applied*3", "stop_tilt*3", "stop_gravity", "stop_sum*3", "stop_gyro*3",
    "block_sum*3", "block_m*3", "block_m2*3", "pool_w*3", "pool_wr*3", "pool_wrr*3", "rate_sigma",
    "arw", "last_rest_t", "last_rate_t", "ref_g*3", "shake_w", "shake_g", "shake_f",
    "initial_yaw", "initial_speed", "cand_t", "stop_heading", "anchor_t", "kf_p*9", "kf_t",
    "corr_a", "corr_j", "corr_t", "s_trail_yaw", "s_trail_fy", "s_trail_wz", "seg*3",
    "stop_force", "last_aid_t", "initial_tilt*2", "turned", "level_t", "level_raw*2",
    "level_roll", "level_fit*10", "level_prior*2", f"anchors*{3 * 10}",
)  # fmt: skip

# the angles whose sine and cosine :func:`_sin_cos` takes from an anchor (3 slots each, from
# ANCHORS): the fused, gyro-only and segment attitudes' roll, pitch and yaw, and a stop's tilt
(A_ROLL, A_PITCH, A_YAW, B_ROLL, B_PITCH, B_YAW, G_ROLL, G_PITCH, R_ROLL, R_PITCH) = (
    ANCHORS + 3 * j for j in range(10)
)

# int state
(N_SEEN, N_FINAL, MOTION, FIRED, CONFIRMED, PROV_STOP_START, SETTLE_ONSET, ACTIVE_COUNT,
 VERDICT, CAND_START, STOP_COUNT, BLOCK_COUNT, BLOCKS, RATED_STOPS, HAS_REF_G, ACCEPTED,
 DECIDED, STOP_BY_STOP, FIXED, TURN_COUNT, GYRO_YAW, REST_COUNT, INITIAL_REST, SEEN_MOTION,
 JUDGE_AT, LEVELLED, CANDIDATE_AT, I_SIZE) = _layout(
    "n_seen", "n_final", "motion", "fired", "confirmed", "prov_stop_start", "settle_onset",
    "active_count", "verdict", "cand_start", "stop_count", "block_count", "blocks",
    "rated_stops", "has_ref_g", "accepted", "decided", "stop_by_stop*3", "fixed",
    "turn_count", "gyro_yaw", "rest_count", "initial_rest", "seen_motion", "judge_at",
    "levelled*2", "candidate_at",
)  # fmt: skip

# float parameters
(P_MOVE_LEVEL, P_STOP_LEVEL, P_JERK_CRITERION, P_HOLD, P_CONFIRM, P_CONFIRM_LEVEL, P_PERSIST,
 P_ARM, P_ONSET_JERK, P_SETTLE_TOL, P_ACTIVE_STD, P_HIGH_ONSET, P_MIN_SCALE, P_MAX_SCALE,
 P_MAX_RESIDUAL, P_MAX_GYRO_BIAS, P_MAX_TILT_BIAS, P_MAX_SCATTER, P_MAX_RELATIVE,
 P_MAX_RELATIVE_SHORT, P_MAX_MOTION_SHAKE, P_MAX_ARRIVAL, P_ARRIVAL_ACCEL, P_ARRIVAL_RATE,
 P_ARRIVAL_SIGMAS, P_MAX_TILT_JUMP, P_MAX_TILT, P_MAX_SPEED, P_MAX_DRIFT, P_SIGNIFICANCE,
 P_CONSTANCY, P_DRIFT_WALK, P_MAX_UNAIDED, P_GRAVITY, P_OUT_LO, P_OUT_HI, P_HARD_IRON,
 P_SOFT_IRON, P_HEADING_BIAS, P_HEADING_SCALE, P_DECLINATION, P_FIELD_REF, P_FIELD_TOL,
 P_FIELD_VARIATION, P_FIX_SPREAD, P_FIX_MAX_SIGMA, P_FIX_ACCEL, P_FIX_RATE, P_FIX_INDEPENDENT,
 P_INITIAL_SPEED_SIGMA, P_TURN_RATE, P_TRIM_RATE, P_TRIM_FORCE, P_REST_QUANTILE, P_REST_HEADROOM,
 P_LOW_ALONE, P_LONE_WALK, P_LEVEL_MIN, P_LEVEL_TILT, P_LEVEL_MEMORY, P_LEVEL_SPEED,
 FP_SIZE) = _layout(
    "move_level", "stop_level", "jerk_criterion", "hold", "confirm", "confirm_level", "persist",
    "arm", "onset_jerk", "settle_tol", "active_std", "high_onset", "min_scale", "max_scale",
    "max_residual", "max_gyro_bias", "max_tilt_bias", "max_scatter", "max_relative",
    "max_relative_short", "max_motion_shake", "max_arrival", "arrival_accel", "arrival_rate",
    "arrival_sigmas", "max_tilt_jump", "max_tilt", "max_speed", "max_drift", "significance",
    "constancy", "drift_walk", "max_unaided", "gravity", "out_lo", "out_hi", "hard_iron*3",
    "soft_iron*9", "heading_bias", "heading_scale",
    "declination", "field_ref", "field_tol", "field_variation", "fix_spread", "fix_max_sigma",
    "fix_accel", "fix_rate", "fix_independent", "initial_speed_sigma", "turn_rate",
    "trim_rate", "trim_force", "rest_quantile", "rest_headroom", "low_alone*3", "lone_walk",
    "level_min", "level_tilt", "level_memory", "level_speed",
)  # fmt: skip

# int parameters
(P_LATENCY, P_LAG, P_WINDOW, P_FWD_LAG, P_SMOOTH, P_SCATTER_WINDOW, P_TRIM_END, P_MIN_STOP,
 P_MIN_RATE_STOP, P_SETTLE_WINDOW, P_MAX_SETTLE, P_MAX_BACKDATE, P_ACTIVE, P_SHORT,
 P_MIN_RELATIVE, P_RATE, P_CHECKS, P_ADAPT, P_BACKDATE, P_SETTLE, P_INTEGRITY, P_NON_NEGATIVE,
 P_USE_MAG, P_CALIBRATED, P_FIX, P_FIX_LENGTH, P_FIX_SMOOTH, P_TURN_LEN, P_ROLL_LEN, P_TURN_MARGIN,
 P_ACCEL_ROLL, P_ROLL_HOLD, P_CENTRIPETAL, P_GYRO_YAW, P_EXIT_PERSIST, P_MIN_RELATIVE_REST,
 P_STARTS_AT_REST, P_CHAIN, IP_SIZE) = _layout(
    "latency", "lag", "window", "fwd_lag", "smooth", "scatter_window", "trim_end", "min_stop",
    "min_rate_stop", "settle_window", "max_settle", "max_backdate", "active", "short",
    "min_relative", "rate", "checks", "adapt", "backdate", "settle", "integrity", "non_negative",
    "use_mag", "calibrated", "fix", "fix_length", "fix_smooth", "turn_len", "roll_len",
    "turn_margin", "accel_roll", "roll_hold", "centripetal", "gyro_yaw", "exit_persist",
    "min_relative_rest", "starts_at_rest", "chain",
)  # fmt: skip

#: Why a candidate was rejected (index: the reason code; 0 accepted).
REASONS = (
    "",
    "shorter than static.min_stop_s",
    "rotating: its gyro rates leave the bias band (stop_checks.max_residual_rate, "
    "max_gyro_bias, max_tilt_gyro_bias)",
    "shaking: its gyro scatter is above stop_checks.max_rate_scatter",
    "shaking like the log's motion (stop_checks.max_motion_shake)",
    "shaking more than the log's stops (stop_checks.max_relative_shake)",
    "the motion model cannot have come to rest (stop_checks.max_arrival_speed)",
    "its tilt is not where the gyros carried it (stop_checks.max_tilt_jump)",
    "the vehicle moved: for stop_checks.trim_still_s its gyros scattered or turned, or its "
    "forward force changed, as in motion (the stop it ended is the row before); until it was "
    "still again for as long",  # a rejected candidate, too, is judged anew once it has moved
    # and is still again
    "shaking more than the log's stops (stop_checks.max_relative_shake) at its start: judged "
    "again from where it shakes like them",
)
MOVED = 8
LATER = 9

#: Columns of the final samples' rows.
OUT_COLUMNS = (
    "t", "roll", "pitch", "yaw", "speed", "north", "east", "rating", "moving", "quality",
    "heading_sigma", "baseline_roll", "baseline_pitch", "baseline_yaw", "baseline_speed",
    "baseline_north", "baseline_east",
)  # fmt: skip
#: Columns of the closed candidates' rows.
STOP_COLUMNS = (
    "t_start", "t_end", "reason", "roll", "pitch", "heading", "roll_rate_error",
    "pitch_rate_error", "yaw_rate_error", "yaw_rate_sigma", "yaw_rate_applied", "rate_used",
)  # fmt: skip

HIST_LO, HIST_PER_DECADE, HIST_BINS = -5.0, 40, 360  # log10 bins from 1e-5
#: Largest |ω̄_z| (rad/s) at which eq. 4 takes the roll of a speed nothing bounds, with its
#: centripetal part left out: 0.15 °/s, where 30 m/s (a highway) reads as 0.46° of roll. At
#: 0.5 °/s it read as up to 1.5°, with each curve's sign, and the gyros carried that roll
#: through the curve into eq. 2's sin φ ω_z (docs/estimator.md). The real comma2k19 drive (one
#: minute at 8-20 m/s) has 81 % of its 2-s yaw-rate means below 0.15 °/s, so eq. 4 still takes
#: most of a real road's roll.
STRAIGHT = np.radians(0.15)
TILT_HELD, SPEED_AT_ZERO, SPEED_LIMITED, NO_DRIFT_RATE, LEVELLED_BIT = 2, 4, 8, 16, 32
SPEED_UNAIDED, TURN_SPEED = 256, 512


def new_state(capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fresh arrays for a pass: the ring of recent samples (capacity, COLUMNS), the float and
    int state, and the histograms of the certain motion's ΣAJ, gyro and force scatter and of the
    accepted stops' AJx, AJy, AJz."""
    ring = np.zeros((capacity, COLUMNS))
    f = np.zeros(F_SIZE)
    f[STOPPED_SINCE] = -np.inf
    f[LOW_SINCE] = np.inf
    f[SCALE] = 1.0
    f[RATE_SIGMA] = f[ARW] = f[LAST_RATE_T] = f[LAST_REST_T] = f[STOP_HEADING] = np.nan
    f[INITIAL_TILT] = f[INITIAL_TILT + 1] = np.nan
    f[ANCHORS:F_SIZE] = np.nan  # no anchor yet: the first use takes the sine and cosine exactly
    s = np.zeros(I_SIZE, np.int64)
    s[MOTION] = s[FIRED] = s[PROV_STOP_START] = s[SETTLE_ONSET] = -1
    s[VERDICT] = s[CAND_START] = s[DECIDED] = s[JUDGE_AT] = s[CANDIDATE_AT] = -1
    return ring, f, s, np.zeros((6, HIST_BINS))


# the scratch rows of ``work`` (each ``capacity`` long): three series (a stop's mean forces or
# field, a turn's design matrix), a pair (a stop's scatters, a turn's yaw rate and lateral force),
# a turn's fit and residual, and three short rows for 3 × 3 matrices
W_SERIES, W_PAIR, W_FIT, W_RESIDUAL, W_SMALL = 0, 3, 5, 6, 7
WORK_ROWS = 10


def new_scratch(capacity: int, rows, rule_terms, out_traps, static) -> tuple[np.ndarray, ...]:
    """The pass's scratch, made once per estimator: the kernel allocates nothing, so that it is
    compiled without reference counting (``_nrt=False``; the counting of each array passed to a
    function took a fifth of the pass). ``work`` (``WORK_ROWS``, capacity), then the rating's
    room: its inputs, memberships, rule and set strengths, the centroid's points and table;
    last, the tile the output rows are gathered in (:func:`_flush`)."""
    table, known = centroid_table(out_traps)
    return (
        np.zeros((WORK_ROWS, capacity)),
        np.empty(3),
        np.empty(rows.shape[:2]),
        np.empty(rule_terms.shape[0]),
        np.empty(out_traps.shape[0]),
        np.empty(centroid_room(static, out_traps)),
        table,
        known,
        np.empty((TILE, len(OUT_COLUMNS))),
    )


#: Output rows gathered row by row before they go to the output's columns: one sample's row
#: written across 17 columns at once cost about an eighth of the pass.
TILE = 64


@numba.njit(cache=True, inline="always")
def _flush(tile, out, first, n):
    """Rows ``first`` .. n − 1 of the output from the tile (row ``first`` at tile row 0) into
    the output's columns."""
    for c in range(tile.shape[1]):
        for r in range(first, n):
            out[c, r] = tile[r - first, c]


@numba.njit(cache=True, inline="always")
def _bin(value: float) -> int:
    if not value > 0.0:
        return 0
    return min(max(int((np.log10(value) - HIST_LO) * HIST_PER_DECADE), 0), HIST_BINS - 1)


@numba.njit(cache=True)
def _quantile(hist: np.ndarray, q: float) -> float:
    """The ``q`` quantile of a histogram of :func:`_bin`, interpolated within its bin."""
    share = q * hist.sum()
    run = 0.0
    for k in range(hist.shape[0]):
        if hist[k] > 0 and run + hist[k] >= share:
            return 10.0 ** (HIST_LO + (k + (share - run) / hist[k]) / HIST_PER_DECADE)
        run += hist[k]
    return np.nan


@numba.njit(cache=True)
def _median(hist: np.ndarray) -> float:
    return _quantile(hist, 0.5)


@numba.njit(cache=True)
def _sample_median(y):
    """``np.median`` of the finite samples ``y``, by a Shell sort of ``y`` in place (Ciura's
    gaps): numba compiles ``np.median`` (and ``np.sort``) for over a second, this for a tenth.
    Its callers pass scratch rows (``work``) that they do not read again."""
    n = y.shape[0]
    if n == 0:
        return np.nan
    for gap in (3937, 1750, 701, 301, 132, 57, 23, 10, 4, 1):
        for i in range(gap, n):
            value = y[i]
            j = i
            while j >= gap and y[j - gap] > value:
                y[j] = y[j - gap]
                j -= gap
            y[j] = value
    return 0.5 * (y[(n - 1) // 2] + y[n // 2])


@numba.njit(cache=True, inline="always")
def _slide(f, at, value, old, has_old):
    f[at] += value
    if has_old:
        f[at] -= old


@numba.njit(cache=True, inline="always")
def _causal(ring, f, s, hist, fp, ip, i):
    """The stages before the rating that need samples up to i alone: features, scatter, scale."""
    cap = ring.shape[0]
    mask = cap - 1
    row = i & mask
    t = ring[row, T]
    rel = t - f[T0]  # times from the first sample keep the running sums small
    lag, window, fwd = ip[P_LAG], ip[P_WINDOW], ip[P_FWD_LAG]
    # lag means of the force and of t
    old = (i - lag) & mask
    for c in range(3):
        _slide(f, S_LAG_F + c, ring[row, ACC + c], ring[old, ACC + c], i >= lag)
    _slide(f, S_LAG_T, rel, ring[old, T] - f[T0], i >= lag)
    inv = 1.0 / min(i + 1, lag)  # each mean a product with its count's inverse
    for c in range(3):
        ring[row, MEAN_F + c] = f[S_LAG_F + c] * inv
    ring[row, MEAN_T] = f[S_LAG_T] * inv
    # jerk (eq. 10-12 over the time scale), and its term of the accumulated jerk
    first = 2 * lag - 1 if lag > 1 else 1
    valid = i >= first
    back = (i - lag) & mask
    dt = t - ring[(i - 1) & mask, T] if i > 0 else 0.0
    if not valid:
        for c in range(3):
            ring[row, JERK + c] = np.nan
            ring[row, AJ_TERM + c] = 0.0
    else:
        at, span = (
            (ACC, t - ring[back, T])
            if lag == 1
            else (MEAN_F, ring[row, MEAN_T] - ring[back, MEAN_T])
        )
        for c in range(3):
            jerk = (ring[row, at + c] - ring[back, at + c]) / span
            ring[row, JERK + c] = jerk
            ring[row, AJ_TERM + c] = abs(jerk) * dt
    old = (i - window) & mask
    count = min(i + 1 - first, window) if valid else 0
    per = window / count if count > 0 else np.nan  # NaN before the first jerk
    for c in range(3):
        _slide(f, S_AJ + c, ring[row, AJ_TERM + c], ring[old, AJ_TERM + c], i >= window)
        ring[row, AJ + c] = f[S_AJ + c] * per
    # rule 4's forward jerk
    old = (i - fwd) & mask
    _slide(f, S_FWD_F, ring[row, ACC], ring[old, ACC], i >= fwd)
    _slide(f, S_FWD_T, rel, ring[old, T] - f[T0], i >= fwd)
    inv = 1.0 / min(i + 1, fwd)
    ring[row, FWD_MEAN] = f[S_FWD_F] * inv
    ring[row, FWD_T] = f[S_FWD_T] * inv
    ring[row, FWD_JERK] = 0.0
    if i >= 2 * fwd - 1:
        back = (i - fwd) & mask
        ring[row, FWD_JERK] = (ring[row, FWD_MEAN] - ring[back, FWD_MEAN]) / (
            ring[row, FWD_T] - ring[back, FWD_T]
        )
    # the 1-s scatter of the averaged gyro and force
    smooth, sw = ip[P_SMOOTH], ip[P_SCATTER_WINDOW]
    old = (i - smooth) & mask
    inv = 1.0 / min(i + 1, smooth)
    for c in range(3):
        _slide(f, S_SMOOTH_G + c, ring[row, GYR + c], ring[old, GYR + c], i >= smooth)
        _slide(f, S_SMOOTH_F + c, ring[row, ACC + c], ring[old, ACC + c], i >= smooth)
        ring[row, SMOOTH_G + c] = f[S_SMOOTH_G + c] * inv
        ring[row, SMOOTH_F + c] = f[S_SMOOTH_F + c] * inv
    old = (i - sw) & mask
    inv = 1.0 / min(i + 1, sw)
    var_g = var_f = 0.0
    for c in range(3):
        g, a = ring[row, SMOOTH_G + c], ring[row, SMOOTH_F + c]
        g0, a0 = ring[old, SMOOTH_G + c], ring[old, SMOOTH_F + c]
        _slide(f, S_SC_G + c, g, g0, i >= sw)
        _slide(f, S_SC_G2 + c, g * g, g0 * g0, i >= sw)
        _slide(f, S_SC_F + c, a, a0, i >= sw)
        _slide(f, S_SC_F2 + c, a * a, a0 * a0, i >= sw)
        mg, ma = f[S_SC_G + c] * inv, f[S_SC_F + c] * inv
        var_g += max(f[S_SC_G2 + c] * inv - mg * mg, 0.0)
        var_f += max(f[S_SC_F2 + c] * inv - ma * ma, 0.0)
    ring[row, SCATTER_G] = np.sqrt(var_g)
    ring[row, SCATTER_F] = np.sqrt(var_f)
    # trailing means for the roll while moving: the yaw rate, f_y and ω_z for its centripetal part
    turn_len, roll_len = ip[P_TURN_LEN], ip[P_ROLL_LEN]
    old = (i - turn_len) & mask
    _slide(f, S_TRAIL_YAW, ring[row, GYR + 2], ring[old, GYR + 2], i >= turn_len)
    ring[row, TRAIL_YAW] = f[S_TRAIL_YAW] / min(i + 1, turn_len)
    old = (i - roll_len) & mask
    _slide(f, S_TRAIL_FY, ring[row, ACC + 1], ring[old, ACC + 1], i >= roll_len)
    _slide(f, S_TRAIL_WZ, ring[row, GYR + 2], ring[old, GYR + 2], i >= roll_len)
    inv = 1.0 / min(i + 1, roll_len)
    ring[row, TRAIL_FY] = f[S_TRAIL_FY] * inv
    ring[row, TRAIL_WZ] = f[S_TRAIL_WZ] * inv
    # the certain motion so far, and the vibration scale from it (re-read once a second)
    total = ring[row, AJ] + ring[row, AJ + 1] + ring[row, AJ + 2]
    if i >= sw and ring[row, SCATTER_G] > fp[P_ACTIVE_STD] and np.isfinite(total):
        hist[0, _bin(total)] += 1.0
        hist[1, _bin(ring[row, SCATTER_G])] += 1.0
        hist[2, _bin(ring[row, SCATTER_F])] += 1.0
        s[ACTIVE_COUNT] += 1
    if ip[P_ADAPT] and i % ip[P_RATE] == 0:
        _adapt(f, s, hist, fp, ip)


@numba.njit(cache=True)
def _adapt(f, s, hist, fp, ip):
    """Table 1's scale (``adaptation``): the certain motion's median ΣAJ over the start of High,
    once ``min_active_s`` of it is seen; then raised, by at most ``rest_headroom``, until the
    accepted stops' ``rest_quantile`` of each AJ lies where Low alone holds (``rest_scale``)."""
    motion = 1.0
    if s[ACTIVE_COUNT] >= ip[P_ACTIVE]:
        level = _median(hist[0])
        motion = min(max(level / fp[P_HIGH_ONSET], fp[P_MIN_SCALE]), fp[P_MAX_SCALE])
    scale = motion
    if s[REST_COUNT] >= ip[P_MIN_STOP]:
        needed = 0.0
        for c in range(3):
            needed = max(needed, _quantile(hist[3 + c], fp[P_REST_QUANTILE]) / fp[P_LOW_ALONE + c])
        if needed > motion:
            scale = min(needed, motion * fp[P_REST_HEADROOM], fp[P_MAX_SCALE])
    f[SCALE] = scale


@numba.njit(cache=True, inline="always")
def _table2(ring, f, s, fp, ip, work, i):
    """Table 2 at sample i (the batch's :func:`._kernels.decide`, one step), with the look-back
    its rules take: an unconfirmed rule-4 start undone, a confirmed start backdated over the
    jerk that led to it, a stop's onset settled once its force at rest is known."""
    cap = ring.shape[0]
    mask = cap - 1
    row = i & mask
    r, t = ring[row, RATING], ring[row, T]
    low = r <= fp[P_STOP_LEVEL]
    if not low:
        f[LOW_SINCE] = np.inf
    elif f[LOW_SINCE] == np.inf:
        f[LOW_SINCE] = t
    fired = s[FIRED]
    if fired >= 0 and r > fp[P_CONFIRM_LEVEL] and not s[CONFIRMED]:
        s[CONFIRMED] = 1
        _backdate(ring, s, fp, ip, fired)
    jolt = abs(ring[row, FWD_JERK]) > fp[P_JERK_CRITERION] and t - f[STOPPED_SINCE] >= fp[P_ARM]
    state = s[MOTION]
    was = state
    if state == 0 and jolt and not r >= fp[P_MOVE_LEVEL]:
        state = 1
        s[FIRED], s[CONFIRMED] = i, 0
    elif r >= fp[P_MOVE_LEVEL]:
        if state == 0:
            _backdate(ring, s, fp, ip, i)
        state = 1
        s[FIRED] = -1
    elif low:
        stop = True
        if fired >= 0:
            elapsed = t - ring[fired & mask, T]
            confirmed = s[CONFIRMED] == 1
            settled = confirmed and elapsed >= fp[P_HOLD] and t - f[LOW_SINCE] >= fp[P_PERSIST]
            stop = settled or (not confirmed and elapsed >= fp[P_CONFIRM])
            if stop and not confirmed:  # a jolt, not a start: stopped all along
                for k in range(max(fired, s[N_FINAL]), i):
                    ring[k & mask, STATE] = 0
            if stop:
                s[FIRED] = -1
        if stop:
            if state != 0:
                f[STOPPED_SINCE] = t
            state = 0
    ring[row, STATE] = state
    s[MOTION] = state
    if s[DECIDED] < 0 and state >= 0:  # samples before the first decision take it
        s[DECIDED] = i
        for k in range(max(0, s[N_FINAL], i - cap + 1), i):
            ring[k & mask, STATE] = state
    previous = ring[(i - 1) & mask, STATE] if i > 0 else -1.0
    if state == 0 and was != 0:
        if previous != 0:
            s[PROV_STOP_START] = i
        if previous == 1:
            s[SETTLE_ONSET] = i
    onset = s[SETTLE_ONSET]
    # a rule-4 start not yet confirmed may be a jolt, after which the stop goes on (urban, van,
    # seed 3: a jolt 1.3 s into a stop's braking had ended its settling, and the onset stayed
    # 2 s before the van was still, at 3.8 m/s): settled once it is confirmed or undone
    unsure = state != 0 and s[FIRED] >= 0 and not s[CONFIRMED]
    if onset >= 0 and ((state != 0 and not unsure) or i == onset + ip[P_LATENCY]):
        # the stop is over, or its onset is about to be made final: settle it on what is known
        end = onset
        while end + 1 <= i and ring[(end + 1) & mask, STATE] == 0:
            end += 1
        if state != 0 and s[FIRED] >= 0 and not s[CONFIRMED]:  # a rule-4 start, backdated
            end = min(end, _backdated(ring, s, fp, ip, s[FIRED]) - 1)  # only once confirmed
        if ip[P_SETTLE] and end + 1 - (onset + ip[P_MAX_SETTLE]) >= ip[P_SETTLE_WINDOW]:
            _settle(ring, s, fp, ip, work, onset, end)
        s[SETTLE_ONSET] = -1


@numba.njit(cache=True)
def _backdate(ring, s, fp, ip, onset):
    """Move the start detected at ``onset`` back over the run of |forward jerk| above
    ``onset_jerk_level`` that led to it, by at most ``max_backdate_s``; the jerk lags the motion
    by its time scale, which goes back too (the batch's ``motion._backdate``)."""
    mask = ring.shape[0] - 1
    for k in range(_backdated(ring, s, fp, ip, onset), onset):
        ring[k & mask, STATE] = 1


@numba.njit(cache=True)
def _backdated(ring, s, fp, ip, onset):
    """Where :func:`_backdate` puts the start detected at ``onset`` (``onset`` itself when it
    stays)."""
    if not ip[P_BACKDATE]:
        return onset
    mask = ring.shape[0] - 1
    first = max(s[PROV_STOP_START] + 1, onset - ip[P_MAX_BACKDATE], s[N_FINAL])
    j = first
    for k in range(onset - 1, first - 1, -1):
        if abs(ring[k & mask, FWD_JERK]) <= fp[P_ONSET_JERK]:
            j = k + 1
            break
    return max(first, j - ip[P_FWD_LAG]) if j < onset else onset


@numba.njit(cache=True)
def _settle(ring, s, fp, ip, work, onset, end):
    """Move a stop's onset forward to where f_x has settled to its value at rest: the first
    ``settle_window_s`` mean, starting at most ``max_settle_s`` after the onset, within
    ``settle_tolerance`` of the median f_x from ``max_settle_s`` after the onset to the stop's
    last sample known, ``end`` (the batch's ``motion._settle_stop_onsets``, whose median runs to
    the stop's end; online that is the same once the stop ends within the latency)."""
    mask = ring.shape[0] - 1
    rest = _settled_force(ring, ip, work, onset, end)
    for j in range(onset, onset + ip[P_MAX_SETTLE] + 1):
        if abs(_window_force(ring, ip, j) - rest) <= fp[P_SETTLE_TOL]:
            for k in range(max(onset, s[N_FINAL]), j):
                ring[k & mask, STATE] = 1
            return


@numba.njit(cache=True)
def _braking(ring, fp, ip, work, k, last):
    """Whether the forward force at k (its ``settle_window_s`` mean) is off the value that the
    samples from ``max_settle_s`` later settle to (their median, up to ``last``) by more than
    ``settle_tolerance``, the test :func:`_settle` makes of an onset: a vehicle braking
    steadily, which :func:`_motion`'s still (no scatter, no turning, a steady force) cannot
    tell from one at rest. A stop judged anew from there began up to 3 s before the vehicle was
    still (creep, sedan, tactical, seed 6: at 2.75 m/s under 1 m/s² of braking), and its speed
    went to 0 at once. False where less than a window is known beyond ``max_settle_s``."""
    if last + 1 - (k + ip[P_MAX_SETTLE]) < ip[P_SETTLE_WINDOW]:
        return False
    rest = _settled_force(ring, ip, work, k, last)
    return abs(_window_force(ring, ip, k) - rest) > fp[P_SETTLE_TOL]


@numba.njit(cache=True, inline="always")
def _settled_force(ring, ip, work, onset, end):
    """The median f_x (m/s²) from ``max_settle_s`` after ``onset`` to ``end``: the force a stop
    that began at ``onset`` settles to."""
    mask = ring.shape[0] - 1
    first = onset + ip[P_MAX_SETTLE]
    force = work[W_SERIES, : end + 1 - first]
    for k in range(first, end + 1):
        force[k - first] = ring[k & mask, ACC]
    return _sample_median(force)


@numba.njit(cache=True, inline="always")
def _window_force(ring, ip, j):
    """The mean f_x (m/s²) over the ``settle_window_s`` from sample j on."""
    mask = ring.shape[0] - 1
    window = ip[P_SETTLE_WINDOW]
    mean = 0.0
    for k in range(j, j + window):
        mean += ring[k & mask, ACC]
    return mean / window


@numba.njit(cache=True, inline="always")
def _tilt(fx, fy, fz, gravity):
    """Eq. 4-5 (with eq. 4's cos θ): roll and pitch (rad) from the specific force at rest."""
    g = np.sqrt(fx * fx + fy * fy + fz * fz) if np.isnan(gravity) else gravity
    pitch = np.arcsin(min(max(fx / g, -1.0), 1.0))
    roll = -np.arcsin(min(max(fy / (g * np.cos(pitch)), -1.0), 1.0))
    return roll, pitch, g


@numba.njit(cache=True)
def _still_until(ring, fp, ip, k, end, last):
    """The last sample of k..end before the yaw rate leaves the candidate's first value by more
    than ``trim_rate`` for ``trim_still_s``: a robot that stops and then spins in place is judged
    on its stop, not on the spin that follows (the batch trims the candidate's ends)."""
    persist = ip[P_EXIT_PERSIST]
    if end - k < 2 * persist:
        return end
    base = _centred(ring, TRAIL_YAW, GYR + 2, ip[P_TURN_LEN], k + persist // 2, last)
    run = 0
    for j in range(k, end + 1):
        rate = _centred(ring, TRAIL_YAW, GYR + 2, ip[P_TURN_LEN], j, last)
        run = run + 1 if abs(rate - base) > fp[P_TRIM_RATE] else 0
        if run > persist:
            return max(j - run, k)
    return end


@numba.njit(cache=True)
def _rest_force(ring, work, k, n, block):
    """The force at rest over samples k..k + n − 1: the median of the means of its seconds (the
    samples cut into as many equal blocks as they hold whole ``block``s of one second, or one
    block if fewer). A vehicle's vibration has no power at DC and averages out within a second,
    where the median of single samples of a lightly damped shake wanders by a tenth of a degree
    of tilt; the median across the seconds is not moved by a braking tail or a slow crawl the
    candidate took in."""
    mask = ring.shape[0] - 1
    blocks = max(n // block, 1)
    size = n // blocks
    means = work[W_SERIES : W_SERIES + 3, :blocks]
    means[:, :] = 0.0
    for b in range(blocks):
        for j in range(k + b * size, k + (b + 1) * size):
            for c in range(3):
                means[c, b] += ring[j & mask, ACC + c] / size
    return _sample_median(means[0]), _sample_median(means[1]), _sample_median(means[2])


@numba.njit(cache=True)
def _judge(ring, f, s, hist, fp, ip, work, k, last):
    """The physical checks on the candidate that begins at k, over its samples up to ``last``
    (the latest arrived): the reason code (0 accepted). Sets the stop's tilt and gravity."""
    cap = ring.shape[0]
    mask = cap - 1
    end = last
    for j in range(k + 1, last + 1):
        if ring[j & mask, STATE] != 0 and not s[INITIAL_REST]:  # the initial rest: all ahead
            end = j - 1
            break
    end = _still_until(ring, fp, ip, k, end, last)
    # the accepted stops' scatter, the reference of max_relative_shake (NaN before any)
    ref_g = ref_f = np.nan
    if f[SHAKE_W] > 0:
        ref_g, ref_f = np.exp(f[SHAKE_G] / f[SHAKE_W]), np.exp(f[SHAKE_F] / f[SHAKE_W])
    again = s[JUDGE_AT] == k and f[SHAKE_W] > 0  # judged again from where it began to shake like
    if again:  # the stops: once, and on its quiet part alone, to where it shakes more again
        first = k + ip[P_SCATTER_WINDOW]
        shakes = _shake_run(ring, ip, first, end, ref_g, ref_f, fp[P_MAX_RELATIVE], False)
        end = end if shakes < 0 else shakes - 1
    n = end - k + 1
    g0 = g1 = g2 = 0.0  # the mean gyro
    for j in range(k, end + 1):
        g0 += ring[j & mask, GYR] / n
        g1 += ring[j & mask, GYR + 1] / n
        g2 += ring[j & mask, GYR + 2] / n
    mean_g = (g0, g1, g2)
    fx, fy, fz = _rest_force(ring, work, k, n, ip[P_RATE])
    roll, pitch, g = _tilt(fx, fy, fz, fp[P_GRAVITY])
    f[STOP_TILT], f[STOP_TILT + 1], f[STOP_GRAVITY] = roll, pitch, g
    f[STOP_FORCE] = fx
    if n < ip[P_MIN_STOP] and (end < last or last - k < ip[P_LATENCY]):
        return 1  # too short: it ended, or the log's end cut it short (too little to judge)
    if not ip[P_CHECKS]:
        _stop_heading(ring, f, fp, ip, work, k, end, roll, pitch)
        return 0
    # the scatter after its trailing window has left the motion before the stop
    skip = ip[P_SCATTER_WINDOW] if n > 2 * ip[P_SCATTER_WINDOW] else 0
    scatter_g = work[W_PAIR, : n - skip]
    scatter_f = work[W_PAIR + 1, : n - skip]
    for j in range(k + skip, end + 1):
        scatter_g[j - k - skip] = ring[j & mask, SCATTER_G]
        scatter_f[j - k - skip] = ring[j & mask, SCATTER_F]
    sg = max(_sample_median(scatter_g), 1e-9)
    sf = max(_sample_median(scatter_f), 1e-9)
    if s[HAS_REF_G]:
        for c in range(3):
            if abs(mean_g[c] - f[REF_G + c]) > fp[P_MAX_RESIDUAL]:
                return 2
    elif (
        abs(mean_g[2]) > fp[P_MAX_GYRO_BIAS]
        or max(abs(mean_g[0]), abs(mean_g[1])) > fp[P_MAX_TILT_BIAS]
    ):
        return 2
    # the reference's rest at the log's start is the evidence this check stands in for: a rough
    # idle, before any motion has scaled the limit, is not a crawl
    if sg > fp[P_MAX_SCATTER] * max(1.0, f[SCALE]) and not s[INITIAL_REST]:
        return 3
    if s[ACTIVE_COUNT] >= ip[P_ACTIVE]:  # quieter than the log's certain motion
        motion = np.sqrt(sg / _median(hist[1]) * sf / _median(hist[2]))
        if motion > fp[P_MAX_MOTION_SHAKE]:
            return 4
    enough = s[ACCEPTED] >= ip[P_MIN_RELATIVE] or f[SHAKE_W] >= ip[P_MIN_RELATIVE_REST]
    if enough:  # shaking like the log's stops so far
        limit = fp[P_MAX_RELATIVE_SHORT] if n < ip[P_SHORT] else fp[P_MAX_RELATIVE]
        if np.sqrt(sg / ref_g * sf / ref_f) > limit:
            quiet = _shake_run(ring, ip, k + skip, end, ref_g, ref_f, fp[P_MAX_RELATIVE], True)
            quiet -= ip[P_SCATTER_WINDOW]  # its trailing window's start: judged from there,
            if quiet > k and end + 1 - quiet >= ip[P_MIN_STOP] and not again:  # skip lands on it
                s[JUDGE_AT] = quiet
                return LATER
            return 5
    if k > 0:
        since = ring[k & mask, T] - (f[LAST_REST_T] if np.isfinite(f[LAST_REST_T]) else f[T0])
        sigma_rate = fp[P_ARRIVAL_RATE] * since
        sigma = np.hypot(fp[P_ARRIVAL_ACCEL] * since, 0.5 * g * sigma_rate * since)
        if f[SPEED] > fp[P_MAX_ARRIVAL] + fp[P_ARRIVAL_SIGMAS] * sigma:
            return 6
        jump = max(abs(roll - f[ATT]), abs(pitch - f[ATT + 1]))
        if jump > fp[P_MAX_TILT_JUMP] + fp[P_ARRIVAL_SIGMAS] * sigma_rate:
            return 7
    _stop_heading(ring, f, fp, ip, work, k, end, roll, pitch)
    s[ACCEPTED] += 1
    return 0


@numba.njit(cache=True)
def _shake_run(ring, ip, first, end, ref_g, ref_f, limit, quiet):
    """The first sample of the first ``trim_still_s`` run in first..end whose trailing gyro and
    force scatter over the stops' (their geometric mean) stay within ``limit`` (``quiet``) or
    exceed it (not ``quiet``); -1 where there is none. A car crawling in traffic shakes on the
    road before it stops and after, and a candidate's median scatter takes in the crawls (the
    batch trims the candidate's ends)."""
    mask = ring.shape[0] - 1
    run = 0
    for j in range(first, end + 1):
        row = j & mask
        within = ring[row, SCATTER_G] / ref_g * ring[row, SCATTER_F] / ref_f <= limit * limit
        run = run + 1 if within == quiet else 0
        if run >= ip[P_EXIT_PERSIST]:
            return j - run + 1
    return -1


@numba.njit(cache=True)
def _stop_heading(ring, f, fp, ip, work, k, end, roll, pitch):
    """The stop's heading from its magnetometer (the batch's ``static.solve_stop``): the mean
    calibrated field over samples k..end, used where its magnitude is within ``field_tolerance``
    of the expected one and its scatter below ``field_variation_max``; tilt-compensated, plus
    declination, then eq. 6. NaN where it is not usable (the heading is then held)."""
    f[STOP_HEADING] = np.nan
    if not ip[P_USE_MAG]:
        return
    cap = ring.shape[0]
    mask = cap - 1
    n = end - k + 1
    field = work[W_SERIES : W_SERIES + 3, :n]  # by axis
    for j in range(k, end + 1):
        row = j & mask
        x = ring[row, MAG] - fp[P_HARD_IRON]
        y = ring[row, MAG + 1] - fp[P_HARD_IRON + 1]
        z = ring[row, MAG + 2] - fp[P_HARD_IRON + 2]
        for r in range(3):
            a = P_SOFT_IRON + 3 * r
            value = fp[a] * x + fp[a + 1] * y + fp[a + 2] * z
            if np.isnan(value):
                return
            field[r, j - k] = value
    m0 = m1 = m2 = 0.0
    for j in range(n):
        m0 += field[0, j]
        m1 += field[1, j]
        m2 += field[2, j]
    mean = (m0 / n, m1 / n, m2 / n)
    size = np.sqrt(mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2])
    spread = 0.0
    for j in range(n):
        d0, d1, d2 = field[0, j] - mean[0], field[1, j] - mean[1], field[2, j] - mean[2]
        spread += (d0 * d0 + d1 * d1 + d2 * d2) / n
    if np.isnan(fp[P_FIELD_REF]):
        plausible = 22.0 <= size <= 67.0  # the Earth's field anywhere (static.EARTH_FIELD_RANGE)
    else:
        plausible = abs(size / fp[P_FIELD_REF] - 1.0) <= fp[P_FIELD_TOL]
    if not plausible or np.sqrt(spread) > fp[P_FIELD_VARIATION]:
        return
    sf, cf, st, ct = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    xh = mean[0] * ct + mean[1] * sf * st + mean[2] * cf * st
    yh = mean[1] * cf - mean[2] * sf
    psi = np.arctan2(-yh, xh) + fp[P_DECLINATION]
    if ip[P_CALIBRATED]:  # eq. 6 on ψ̂ in [0, 2π)
        psi = np.mod(psi, 2.0 * np.pi)
        psi = psi + fp[P_HEADING_BIAS] + fp[P_HEADING_SCALE] * psi
    f[STOP_HEADING] = np.arctan2(np.sin(psi), np.cos(psi))


@numba.njit(cache=True)
def _centred(ring, column, source, length, j, last):
    """The centred mean over ``length`` samples at j (as ``runs.moving_average``: shorter
    at the log's ends), from the trailing means in ``column`` (of ring column ``source``)."""
    mask = ring.shape[0] - 1
    end = j - length // 2 + length - 1
    if end <= last:
        return ring[end & mask, column]
    lo = max(j - length // 2, 0)
    total = 0.0
    for q in range(lo, last + 1):
        total += ring[q & mask, source]
    return total / (last + 1 - lo)


@numba.njit(cache=True, inline="always")
def _turning_ahead(ring, f, s, fp, ip, k, last):
    """Whether sample k lies within ``turn_margin`` of a turn (the compensated yaw rate's
    centred mean above ``turn_rate_threshold``): the turning flag of k + margin is taken now,
    and a running count of the flags within the margin either side of k kept."""
    mask = ring.shape[0] - 1
    m = ip[P_TURN_MARGIN]
    first = 0 if k == 0 else k + m
    for j in range(first, min(k + m, last) + 1):
        rate = _centred(ring, TRAIL_YAW, GYR + 2, ip[P_TURN_LEN], j, last)
        flag = abs(rate - f[RATE_APPLIED + 2]) > fp[P_TURN_RATE]
        ring[j & mask, TURNING] = 1.0 if flag else 0.0
        s[TURN_COUNT] += 1 if flag else 0
    if k - m - 1 >= 0:
        s[TURN_COUNT] -= int(ring[(k - m - 1) & mask, TURNING])
    return s[TURN_COUNT] > 0


#: How far (rad) an angle may be from its anchor for :func:`_sin_cos`'s series: at 1/64 rad the
#: first terms left out, d⁷/7! and d⁸/8!, are below 5e-17, less than half a unit in the last
#: place of a sine or cosine near 1.
ANCHOR_REACH = 1.0 / 64.0


@numba.njit(cache=True, inline="always")
def _sin_cos(f, at, x):
    """sin x and cos x (x in rad) from the anchor in f[at : at + 3], an angle and its sine and
    cosine: by the angle sum, with the Taylor series of the difference d from the anchor while
    |d| ≤ ``ANCHOR_REACH``; beyond it exactly, and x is the new anchor. An attitude moves by far
    less than that from one sample to the next, so the pass calls libm seldom (its sines,
    cosines and tangents had been a fifth to a third of the pass), and each value is within an
    ulp or two of libm's whatever the history: the anchor's own are exact."""
    d = x - f[at]
    if abs(d) <= ANCHOR_REACH:  # False for the NaN of no anchor
        d2 = d * d
        sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
        cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
        s0, c0 = f[at + 1], f[at + 2]
        return s0 * cd + c0 * sd, c0 * cd - s0 * sd
    sx, cx = np.sin(x), np.cos(x)
    f[at], f[at + 1], f[at + 2] = x, sx, cx
    return sx, cx


@numba.njit(cache=True, inline="always")
def _rates(f, anchor, phi, theta, wx, wy, wz):
    """Eq. 1-3 (:func:`._kernels.euler_rates`) at roll φ and pitch θ (rad), their sines and
    cosines from the anchors ``anchor`` and ``anchor + 3``."""
    sf, cf = _sin_cos(f, anchor, phi)
    st, ct = _sin_cos(f, anchor + 3, theta)
    return euler_rates(sf, cf, st / ct, ct, wx, wy, wz)


@numba.njit(cache=True, inline="always")
def _heun(f, at, anchor, ring, before, now, e0, e1, e2, dt):
    """One Heun step of the full eq. 1-3 (as :func:`._kernels.heun_step`), less the drift rates
    (e0, e1, e2; rad/s), from the attitude in f[at : at + 3] between ring rows ``before`` and
    ``now``, its roll's and pitch's sines and cosines from the anchors at ``anchor``; returns
    the new attitude without storing it."""
    w, u = ring[before], ring[now]
    a0, a1, a2 = f[at], f[at + 1], f[at + 2]
    r0, r1, r2 = _rates(f, anchor, a0, a1, w[GYR], w[GYR + 1], w[GYR + 2])
    r0, r1, r2 = r0 - e0, r1 - e1, r2 - e2
    q0, q1, q2 = _rates(f, anchor, a0 + dt * r0, a1 + dt * r1, u[GYR], u[GYR + 1], u[GYR + 2])
    q0, q1, q2 = q0 - e0, q1 - e1, q2 - e2
    return a0 + 0.5 * dt * (r0 + q0), a1 + 0.5 * dt * (r1 + q1), a2 + 0.5 * dt * (r2 + q2)


@numba.njit(cache=True)
def _close_stop(ring, f, s, fp, ip, k, stops, n_stops):
    """The candidate that ended at k − 1: its row, and an accepted stop's eq. 13 rates (the mean
    Euler rates over the stop less its last ``trim_end`` samples, their σ from the 1-s blocks)
    screened, pooled across stops and put in force."""
    cap = ring.shape[0]
    mask = cap - 1
    verdict = s[VERDICT]
    row = stops[n_stops]
    row[:] = np.nan
    row[0] = f[CAND_T]
    row[1] = ring[(k - 1) & mask, T]
    row[2] = verdict
    row[11] = 0.0
    if verdict == 0:
        row[3], row[4], row[5] = f[STOP_TILT], f[STOP_TILT + 1], f[STOP_HEADING]
        count = s[STOP_COUNT]
        used = count - ip[P_TRIM_END]
        rates = (0.0, 0.0, 0.0)
        if used > 0:
            e0, e1, e2 = f[STOP_SUM], f[STOP_SUM + 1], f[STOP_SUM + 2]
            for j in range(k - ip[P_TRIM_END], k):
                g = j & mask
                r0, r1, r2 = _rates(
                    f, R_ROLL, f[STOP_TILT], f[STOP_TILT + 1], ring[g, GYR], ring[g, GYR + 1],
                    ring[g, GYR + 2],
                )  # fmt: skip
                e0 -= r0
                e1 -= r1
                e2 -= r2
            rates = (e0 / used, e1 / used, e2 / used)
        f[LAST_REST_T] = row[1]
        blocks = s[BLOCKS]
        if used >= ip[P_MIN_RATE_STOP] and blocks >= 3:
            sigma = (
                _block_sigma(f, 0, blocks),
                _block_sigma(f, 1, blocks),
                _block_sigma(f, 2, blocks),
            )
            row[6], row[7], row[8], row[9] = rates[0], rates[1], rates[2], sigma[2]
            plausible = True
            if ip[P_INTEGRITY]:
                for c in range(3):
                    if abs(rates[c]) > fp[P_MAX_DRIFT]:
                        plausible = False
            if plausible:  # the bias the next candidates' rotation is judged against
                for c in range(3):
                    f[REF_G + c] = f[STOP_GYRO + c] / count
                s[HAS_REF_G] = 1
                row[11] = 1.0
                _apply_rates(f, s, fp, ip, rates, sigma, row[1], used / ip[P_RATE])
                row[10] = f[RATE_APPLIED + 2]
    return n_stops + 1


@numba.njit(cache=True, inline="always")
def _block_sigma(f, c, blocks):
    """1σ (rad/s) of a stop's mean Euler rate on axis c from the scatter of its 1-s blocks."""
    mean = f[BLOCK_M + c] / blocks
    spread = max(f[BLOCK_M2 + c] / blocks - mean * mean, 0.0)
    return max(np.sqrt(spread / (blocks - 1)), 1e-12)


@numba.njit(cache=True)
def _apply_rates(f, s, fp, ip, rates, sigma, t_end, duration):
    """A stop's eq. 13 rates in force, axis by axis: pooled with the earlier stops' while they
    agree on one bias (χ² within ``constancy`` σ of its degrees of freedom) and applied only
    beyond ``significance`` of the pooled σ; once they disagree (a bias that wanders), each stop's
    own from then on. Online there is no next stop to close roll and pitch on, so they are
    pooled as yaw is (:func:`.integrity.combine_drift_rates` pools yaw alone)."""
    s[RATED_STOPS] += 1
    f[ARW] = sigma[2] * np.sqrt(duration)
    f[LAST_RATE_T] = t_end
    dof = s[RATED_STOPS] - 1
    for c in range(3):
        weight = 1.0 / sigma[c] ** 2
        f[POOL_W + c] += weight
        f[POOL_WR + c] += weight * rates[c]
        f[POOL_WRR + c] += weight * rates[c] ** 2
        mean = f[POOL_WR + c] / f[POOL_W + c]
        chi2 = f[POOL_WRR + c] - f[POOL_WR + c] * mean
        if dof > 0 and chi2 > dof + fp[P_CONSTANCY] * np.sqrt(2.0 * dof):
            s[STOP_BY_STOP + c] = 1
        if s[STOP_BY_STOP + c] or not ip[P_INTEGRITY]:
            f[RATE_APPLIED + c] = rates[c]
            spread = sigma[c]
        else:
            spread = 1.0 / np.sqrt(f[POOL_W + c])
            significant = abs(mean) > fp[P_SIGNIFICANCE] * spread
            f[RATE_APPLIED + c] = mean if significant else 0.0
            if not significant:
                spread = np.hypot(spread, mean)
        if c == 2:
            f[RATE_SIGMA] = spread
        else:  # the stops' tilt rate, which a segment the levelling took over starts from
            f[LEVEL_PRIOR + c] = f[RATE_APPLIED + c]


@numba.njit(cache=True, inline="always")
def _lone_stop_wander(f, fp, t):
    """A log's only rated stop cannot show how its bias wanders: its yaw rate stays in force only
    while it is significant against ``integrity.lone_stop_walk`` over the time since (the batch
    weighs it over the span it is applied to, which online is not known ahead)."""
    since = max(t - f[LAST_RATE_T], 0.0)
    spread = np.hypot(1.0 / np.sqrt(f[POOL_W + 2]), fp[P_LONE_WALK] * np.sqrt(since / 3.0))
    if abs(f[RATE_APPLIED + 2]) <= fp[P_SIGNIFICANCE] * spread:
        f[RATE_APPLIED + 2] = 0.0
        f[RATE_SIGMA] = np.hypot(f[RATE_SIGMA], f[POOL_WR + 2] / f[POOL_W + 2])


@numba.njit(cache=True)
def _open_candidate(ring, f, s, hist, fp, ip, work, k, last, t, n_stops):
    """A candidate stop opens at k: judged (:func:`_judge`), its sums reset."""
    s[VERDICT] = _judge(ring, f, s, hist, fp, ip, work, k, last)
    s[SEEN_MOTION] = 0
    s[CAND_START] = k
    f[CAND_T] = t
    s[STOP_COUNT] = s[BLOCK_COUNT] = s[BLOCKS] = 0
    for c in range(3):
        f[STOP_SUM + c] = f[STOP_GYRO + c] = f[BLOCK_SUM + c] = 0.0
        f[BLOCK_M + c] = f[BLOCK_M2 + c] = 0.0
    return n_stops


@numba.njit(cache=True, inline="always")
def _fit_add(f, c, t, d, keep):
    """A sample (t s, d rad) of axis c's least-squares line (:func:`_fit`), the earlier ones'
    weights multiplied by ``keep``."""
    at = LEVEL_FIT + 5 * c
    f[at] = keep * f[at] + 1.0
    f[at + 1] = keep * f[at + 1] + t
    f[at + 2] = keep * f[at + 2] + t * t
    f[at + 3] = keep * f[at + 3] + d
    f[at + 4] = keep * f[at + 4] + t * d


@numba.njit(cache=True, inline="always")
def _fit(f, c):
    """Axis c's least-squares line d = a + b t: (a rad, b rad/s); NaN with fewer than 3."""
    at = LEVEL_FIT + 5 * c
    n, st, stt, sd, std = f[at], f[at + 1], f[at + 2], f[at + 3], f[at + 4]
    spread = n * stt - st * st
    if n < 3.0 or spread <= 0.0:
        return np.nan, np.nan
    slope = (n * std - st * sd) / spread
    return (sd - slope * st) / n, slope


@numba.njit(cache=True)
def _level(f, s, fp, c, t, angle, reference, keep, stop_ahead):
    """The tilt's axis c (0 roll, 1 pitch) levelled in a moving segment (the batch's
    :func:`.integrity.level_gyros`, causal, and also where a stop gave a drift rate, which a
    segment that no stop ends for minutes outlives). A line in the time ``t`` (s) since the
    segment began is fitted to the tilt the gyros carry from its start (``LEVEL_RAW``, no drift
    rate taken out) less a ``reference`` (rad), by least squares that forget at ``keep`` per
    sample (``level_memory_s``):

    * pitch: the accelerometers' asin(f_x / g). The road's grade is in both, so it does not read
      as drift, and the vehicle's dV/dt in f_x averages out, its speed being bounded;
    * roll: the roll at the segment's start (the installation's, from the stop or the log's
      first second): a land vehicle's roll is bounded and averages to almost nothing. (f_y would
      bring V ω_z, with no speed to take it out.)

    Its slope is the gyros' drift. It is applied (renewed at each sample) once ``level_min_s``
    has passed (after a stop's rate, ``level_memory_s``: the caller levels only the pitch then)
    and the drift, less the stops' rate in force (``LEVEL_PRIOR``, 0 before any),
    moves the tilt over the fit's span T (the time so far, at most two memories) by more than
    ``level_tilt`` (more than a road could), and for the pitch by more than a speed change of
    ``level_speed_change`` at the fit's edge could fake as well (dV/dt in f_x: 6 ΔV / (g T) rad
    of tilt). Not while a stop candidate has arrived within the latency (``stop_ahead``): the
    braking into it is in f_x at the fit's very edge, from a speed that may be all the segment's,
    and a stop that ends the segment rates the drift itself. Then the angle is the gyros' less
    the whole line: the reference's on average over the memory. Returns ``angle`` (rad), so
    levelled."""
    _fit_add(f, c, t, f[LEVEL_RAW + c] - reference, keep)
    # after a stop's rate, not before a memory: the rate holds that long, and the departure from
    # the stop, at the fit's edge, fakes no more than a road then (the real cloudpose phone's
    # last segment: 59 s, its pitch levelled at 34 s by 17° and its speed worse against the CAN)
    if t < (fp[P_LEVEL_MIN] if s[RATED_STOPS] == 0 else fp[P_LEVEL_MEMORY]):
        return angle
    offset, drift = _fit(f, c)
    if not np.isfinite(drift):
        return angle
    span = min(t, 2.0 * fp[P_LEVEL_MEMORY])  # the fit's: a uniform one of 2.3 memories is as sure
    bound = fp[P_LEVEL_TILT]
    if c == 1:  # as much as a speed change at the fit's edge can fake
        bound += speed_faked_tilt(span, f[GRAVITY], fp[P_LEVEL_SPEED])
    if not (s[LEVELLED + c] or stop_ahead) and abs(drift - f[LEVEL_PRIOR + c]) * span > bound:
        s[LEVELLED + c] = 1
    if not s[LEVELLED + c]:
        return angle
    f[RATE_APPLIED + c] = drift
    return f[LEVEL_RAW + c] - offset - drift * t


@numba.njit(cache=True, inline="always")  # as the per-sample helpers it calls: 16 % faster
def _finalize(ring, f, s, hist, fp, ip, work, k, last, tile, out, n_out, stops, n_stops):
    """Make sample k final, with the samples up to ``last`` known: its candidate judged (when it
    opens one), its attitude, speed, track, quality and baseline advanced and written."""
    cap = ring.shape[0]
    mask = cap - 1
    row = k & mask
    t = ring[row, T]
    candidate = ring[row, STATE] == 0
    if k == 0:
        s[INITIAL_REST] = ip[P_STARTS_AT_REST] and ip[P_CHECKS]
    if s[INITIAL_REST]:  # a log known to start at rest: at rest until it moves, whatever the
        candidate = s[VERDICT] != MOVED and (s[VERDICT] <= 0)  # rating (a rough idle)
        s[INITIAL_REST] = candidate
    if not candidate and s[VERDICT] >= 0:
        n_stops = _close_stop(ring, f, s, fp, ip, k, stops, n_stops)
        s[VERDICT] = -1
    if candidate and s[VERDICT] < 0:
        n_stops = _open_candidate(ring, f, s, hist, fp, ip, work, k, last, t, n_stops)
    elif candidate and s[VERDICT] == LATER and k >= s[JUDGE_AT]:  # it shakes like the stops
        n_stops = _close_stop(ring, f, s, fp, ip, k, stops, n_stops)
        n_stops = _open_candidate(ring, f, s, hist, fp, ip, work, k, last, t, n_stops)
    at_rest = candidate and s[VERDICT] == 0
    refused = s[VERDICT] >= 2  # moved off, or rejected by a check other than its length
    if candidate and ip[P_CHECKS] and (refused or (
        at_rest and s[STOP_COUNT] >= ip[P_EXIT_PERSIST]
    )):  # fmt: skip
        moving, still = _motion(ring, f, s, fp, ip, k, last, refused)
        if at_rest and moving:  # the vehicle moved off: the stop ended at k - 1
            n_stops = _close_stop(ring, f, s, fp, ip, k, stops, n_stops)
            s[VERDICT], s[CAND_START], f[CAND_T] = MOVED, k, t
            s[SEEN_MOTION] = 1
            at_rest = False
        elif refused and moving:
            s[SEEN_MOTION] = 1
        elif (
            refused
            and still
            and (s[SEEN_MOTION] or k - s[CAND_START] >= ip[P_LATENCY])
            and not (ip[P_SETTLE] and _braking(ring, fp, ip, work, k, last))
        ):  # still again after moving, or a window later: judged anew on what follows
            n_stops = _close_stop(ring, f, s, fp, ip, k, stops, n_stops)
            n_stops = _open_candidate(ring, f, s, hist, fp, ip, work, k, last, t, n_stops)
            at_rest = s[VERDICT] == 0
    quality = 0
    before = (k - 1) & mask
    turning = _turning_ahead(ring, f, s, fp, ip, k, last)
    if k == 0:
        _start(ring, f, s, fp, ip, at_rest, last)
    else:
        dt = t - ring[before, T]
        base = _heun(f, BASE, B_ROLL, ring, before, row, 0.0, 0.0, 0.0, dt)
        f[BASE], f[BASE + 1], f[BASE + 2] = base
        sin_pitch, cos_pitch = _sin_cos(f, B_PITCH, base[1])
        accel = ring[row, ACC] - f[B_GRAVITY] * sin_pitch
        speed = f[B_SPEED] + 0.5 * (f[B_ACCEL_PREV] + accel) * dt
        f[B_SPEED] = max(speed, 0.0) if ip[P_NON_NEGATIVE] else speed
        f[B_ACCEL_PREV] = accel
        ground = f[B_SPEED] * cos_pitch
        sin_yaw, cos_yaw = _sin_cos(f, B_YAW, base[2])
        north, east = ground * cos_yaw, ground * sin_yaw
        f[B_NORTH] += 0.5 * (f[B_GN_PREV] + north) * dt
        f[B_EAST] += 0.5 * (f[B_GE_PREV] + east) * dt
        f[B_GN_PREV], f[B_GE_PREV] = north, east
        if at_rest:
            if s[STOP_COUNT] == 0:  # the stop's static tilt (eq. 4-5) and heading
                f[ATT], f[ATT + 1] = f[STOP_TILT], f[STOP_TILT + 1]
                f[GRAVITY] = f[STOP_GRAVITY]
                if np.isfinite(f[STOP_HEADING]):  # else the heading is held
                    f[ATT + 2] = f[STOP_HEADING]
                    f[ANCHOR_T] = t
            f[SPEED] = 0.0
        else:
            e = RATE_APPLIED
            if ip[P_INTEGRITY] and s[RATED_STOPS] == 1 and f[e + 2] != 0.0:
                _lone_stop_wander(f, fp, t)
            if ring[before, AT_REST] == 1.0:  # a segment begins: its gyro-only yaw from here
                f[SEG], f[SEG + 1], f[SEG + 2] = f[ATT], f[ATT + 1], f[ATT + 2]
                s[GYRO_YAW] = ip[P_GYRO_YAW] and f[e + 2] == 0.0
            level = ip[P_INTEGRITY]  # every moving segment's tilt is fitted (:func:`_level`)
            if level and (ring[before, AT_REST] == 1.0 or k == 1):  # from here
                f[LEVEL_T] = 0.0
                f[LEVEL_RAW], f[LEVEL_RAW + 1] = f[ATT], f[ATT + 1]
                f[LEVEL_ROLL] = f[ATT]
                f[LEVEL_FIT : LEVEL_FIT + 10] = 0.0
                s[LEVELLED] = s[LEVELLED + 1] = 0
                f[e], f[e + 1] = f[LEVEL_PRIOR], f[LEVEL_PRIOR + 1]  # the stops' (0 with none)
            roll, pitch, yaw = _heun(
                f, ATT, A_ROLL, ring, before, row, f[e], f[e + 1], f[e + 2], dt
            )
            if level:  # the gyros' own tilt, no drift rate taken out
                f[LEVEL_T] += dt
                f[LEVEL_RAW] += roll - f[ATT] + f[e] * dt
                f[LEVEL_RAW + 1] += pitch - f[ATT + 1] + f[e + 1] * dt
                gravity = f[GRAVITY]
                along = min(max(ring[row, ACC] / gravity, -1.0), 1.0)
                keep = np.exp(-dt / fp[P_LEVEL_MEMORY])
                ahead = s[CANDIDATE_AT] > k  # a stop may end the segment within the latency
                pitch = _level(f, s, fp, 1, f[LEVEL_T], pitch, np.arcsin(along), keep, ahead)
                if s[RATED_STOPS] == 0:  # after a rated stop, the pitch alone: the stop's
                    # roll is a ramp's or a cross-slope's, not the road's after it (hilly,
                    # tactical: roll 0.5° → 4.8° levelled against it); f_x carries the road
                    roll = _level(f, s, fp, 0, f[LEVEL_T], roll, f[LEVEL_ROLL], keep, ahead)
            if s[GYRO_YAW]:  # no yaw rate to apply: the yaw is the gyros' (eq. 1-3 in full),
                e0, e1 = (f[LEVEL_PRIOR], f[LEVEL_PRIOR + 1]) if level else (f[e], f[e + 1])
                seg = _heun(f, SEG, G_ROLL, ring, before, row, e0, e1, 0.0, dt)
                f[SEG], f[SEG + 1], f[SEG + 2] = seg
                yaw = seg[2]
            # eq. 4 on the averaged f_y while moving and not turning; its centripetal part ω̄_z V
            # taken with a speed that a rest or a turn's fix bounds; without one, only where
            # the road is straight enough that no speed matters (no loop from a diverging speed
            # through the roll back into the speed); else the gyros carry the roll
            aided = t - f[LAST_AID_T] <= fp[P_MAX_UNAIDED]
            if ip[P_ACCEL_ROLL] and not turning:
                lateral = _accelerometer_roll(ring, f, ip, k, last, pitch, aided)
                roll = roll if np.isnan(lateral) else lateral
            elif ip[P_ACCEL_ROLL] and ip[P_ROLL_HOLD]:
                roll = f[ATT]  # through a turn, the roll from before it
            if ip[P_INTEGRITY] and max(abs(roll), abs(pitch)) > fp[P_MAX_TILT]:
                roll, pitch = f[ATT], f[ATT + 1]  # a land vehicle's tilt is bounded: hold it
                quality |= TILT_HELD
            if level and (s[LEVELLED] or s[LEVELLED + 1]):
                quality |= LEVELLED_BIT
            f[ATT], f[ATT + 1], f[ATT + 2] = roll, pitch, yaw
            f[TURNED] += abs(ring[row, GYR + 2] - f[e + 2]) * dt
            accel = ring[row, ACC] - f[GRAVITY] * _sin_cos(f, A_PITCH, pitch)[0] - _correction(f, t)
            speed = f[SPEED] + 0.5 * (f[ACCEL_PREV] + accel) * dt
            if ip[P_NON_NEGATIVE] and speed <= 0.0:
                speed = 0.0
                quality |= SPEED_AT_ZERO
            if ip[P_INTEGRITY] and speed > fp[P_MAX_SPEED]:
                speed = fp[P_MAX_SPEED]
                quality |= SPEED_LIMITED
            f[SPEED] = speed
    ring[row, AT_REST] = 1.0 if at_rest else 0.0
    if at_rest:
        _rest_filter(f, fp, t, 0.0)
        f[LAST_AID_T] = t
    elif k == 0:
        _rest_filter(f, fp, t, fp[P_INITIAL_SPEED_SIGMA])
    elif ip[P_FIX] and k % max(1, ip[P_FIX_LENGTH] // 2) == 0:
        fix, sigma = _turn_fix(ring, f, fp, ip, work, k, last)
        if np.isfinite(fix):
            _speed_update(f, fp, work, t, fix, sigma)
            f[LAST_AID_T] = t
            s[FIXED] = 1
    if s[FIXED] and not at_rest:
        quality |= TURN_SPEED
    if at_rest:
        s[FIXED] = 0
    roll, pitch, yaw = f[ATT], f[ATT + 1], f[ATT + 2]
    sin_pitch, cos_pitch = _sin_cos(f, A_PITCH, pitch)
    f[ACCEL_PREV] = ring[row, ACC] - f[GRAVITY] * sin_pitch - _correction(f, t)
    if k > 0:
        ground = f[SPEED] * cos_pitch
        sin_yaw, cos_yaw = _sin_cos(f, A_YAW, yaw)
        north, east = ground * cos_yaw, ground * sin_yaw
        dt = t - ring[before, T]
        f[NORTH] += 0.5 * (f[GN_PREV] + north) * dt
        f[EAST] += 0.5 * (f[GE_PREV] + east) * dt
        f[GN_PREV], f[GE_PREV] = north, east
    if at_rest:
        _accumulate_stop(f, s, ip, ring, row)
        if np.isfinite(ring[row, AJ]):
            for c in range(3):
                hist[3 + c, _bin(ring[row, AJ + c])] += 1.0
            s[REST_COUNT] += 1
        if s[STOP_COUNT] > ip[P_SCATTER_WINDOW]:  # the stops' shake, once the arrival has left
            f[SHAKE_W] += 1.0  # the trailing scatter window
            f[SHAKE_G] += np.log(max(ring[row, SCATTER_G], 1e-9))
            f[SHAKE_F] += np.log(max(ring[row, SCATTER_F], 1e-9))
    elif ip[P_INTEGRITY]:
        if s[RATED_STOPS] == 0:
            quality |= NO_DRIFT_RATE
        rest = f[LAST_REST_T] if np.isfinite(f[LAST_REST_T]) else f[T0]
        if t - rest > fp[P_MAX_UNAIDED]:
            quality |= SPEED_UNAIDED
    written = (  # straight into the output's columns (a view of a row was counted in and out)
        t, roll, pitch, _wrap(yaw), f[SPEED], f[NORTH], f[EAST], ring[row, RATING],
        0.0 if at_rest else 1.0, float(quality), _heading_sigma(f, fp, t),
        f[BASE], f[BASE + 1], _wrap(f[BASE + 2]), f[B_SPEED], f[B_NORTH], f[B_EAST],
    )  # fmt: skip
    at = n_out % TILE
    for c in range(len(written)):
        tile[at, c] = written[c]
    if at == TILE - 1:
        _flush(tile, out, n_out - at, n_out + 1)
    s[N_FINAL] = k + 1
    return n_out + 1, n_stops


@numba.njit(cache=True, inline="always")
def _wrap(angle):
    """``rotations.wrap_angle`` of one angle (rad) to (-π, π], bit for bit (numba's float % is
    numpy's mod), without the remainder within a turn of π either way."""
    x = np.pi - angle
    if 0.0 <= x < TWO_PI:
        return np.pi - x
    if -TWO_PI <= x < 0.0:
        return np.pi - (x + TWO_PI)
    return np.pi - x % TWO_PI


@numba.njit(cache=True, inline="always")
def _accelerometer_roll(ring, f, ip, k, last, pitch, aided):
    """Eq. 4 while moving, with cos θ: φ = −asin(f̄_y / (g cos θ)), f̄_y the centred mean of the
    lateral force over ``roll_smoothing_s`` less its centripetal part ω̄_z V (the compensated
    yaw rate's mean over the same window, at the current speed). With a speed nothing has
    bounded for ``max_unaided_s`` (not ``aided``), only where ω̄_z is below ``STRAIGHT`` and the
    centripetal part is left out; NaN elsewhere."""
    length = ip[P_ROLL_LEN]
    lateral = _centred(ring, TRAIL_FY, ACC + 1, length, k, last)
    if ip[P_CENTRIPETAL]:
        rate = _centred(ring, TRAIL_WZ, GYR + 2, length, k, last) - f[RATE_APPLIED + 2]
        if aided:
            lateral -= rate * f[SPEED]
        elif abs(rate) > STRAIGHT:
            return np.nan
    ratio = lateral / (f[GRAVITY] * _sin_cos(f, A_PITCH, pitch)[1])
    return -np.arcsin(min(max(ratio, -1.0), 1.0))


@numba.njit(cache=True)
def _motion(ring, f, s, fp, ip, k, last, need_still):
    """What the samples from k on show for ``trim_still_s``: (moving, still). Moving: all the
    while the gyros scatter as certain motion does (above ``active_rate_std``, times a rough
    vehicle's vibration scale), or turn by more than ``trim_rate`` against the stop's bias, or
    push (the forward force's 0.5-s mean off the stop's by more than ``trim_force``). Still: no
    scatter and no turning all the while, and a steady forward force (within ``trim_force`` of
    its value at k). Neither where the log has not gone that far yet. Without ``need_still``
    (a stop asks only whether it has ended) the look ends at the first sample that shows none
    of the three, and ``still`` is not set."""
    mask = ring.shape[0] - 1
    half = ip[P_SCATTER_WINDOW] // 2
    end = k + ip[P_EXIT_PERSIST]
    if end + half > last:
        return False, False
    level = fp[P_ACTIVE_STD] * max(1.0, f[SCALE])
    bias, rest = f[STOP_GYRO + 2] / max(s[STOP_COUNT], 1), f[STOP_FORCE]
    shaking = turning = pushing = still = True
    start = _centred(ring, FWD_MEAN, ACC, ip[P_FWD_LAG], k, last)
    for j in range(k, end + 1):
        shakes = ring[(j + half) & mask, SCATTER_G] > level
        rate = _centred(ring, TRAIL_YAW, GYR + 2, ip[P_TURN_LEN], j, last)
        turns = abs(rate - bias) > fp[P_TRIM_RATE]
        force = _centred(ring, FWD_MEAN, ACC, ip[P_FWD_LAG], j, last)
        shaking &= shakes
        turning &= turns
        pushing &= abs(force - rest) > fp[P_TRIM_FORCE]
        if not (need_still or shaking or turning or pushing):
            return False, False
        steady = abs(force - start) <= fp[P_TRIM_FORCE]
        still &= not (shakes or turns) and steady
    if pushing and not (shaking or turning):  # a push moves off only a vehicle that was at rest:
        for j in range(max(k - ip[P_EXIT_PERSIST], 0), k):  # not the tail of its braking
            force = _centred(ring, FWD_MEAN, ACC, ip[P_FWD_LAG], j, last)
            if abs(force - rest) > fp[P_TRIM_FORCE]:
                return False, still
    return shaking or turning or pushing, still


@numba.njit(cache=True, inline="always")
def _correction(f, t):
    """The error (m/s²) the speed fixes found in eq. 7's forward acceleration at time t."""
    return f[CORR_A] + f[CORR_J] * (t - f[CORR_T])


@numba.njit(cache=True)
def _rest_filter(f, fp, t, speed_sigma):
    """Restart the speed filter at a rest (``speed_sigma`` 0) or a log's moving start: eq. 7's
    error model since then, δV̇ = δa, δȧ = j with δa ~ N(0, σ_a²) (accelerometer bias, the rest's
    tilt) and j ~ N(0, (g σ_r)²) (a pitch-rate error: the stop checks' and the closure's model)."""
    for c in range(9):
        f[KF_P + c] = 0.0
    f[KF_P] = speed_sigma**2
    f[KF_P + 4] = fp[P_FIX_ACCEL] ** 2
    f[KF_P + 8] = (9.80665 * fp[P_FIX_RATE]) ** 2
    f[KF_T] = f[CORR_T] = t
    f[CORR_A] = f[CORR_J] = f[TURNED] = 0.0


@numba.njit(cache=True)
def _speed_update(f, fp, work, t, fix, sigma):
    """A speed fix (m/s, 1σ) at time t: the filter's covariance carried to t, the speed, and the
    acceleration error and its trend, corrected by their gains."""
    dt = t - f[KF_T]
    half = 0.5 * dt * dt
    # P = F P Fᵀ with F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]], in scalars (no matrix
    # products: numba compiles those, with their shape checks, for seconds)
    carried = work[W_SMALL : W_SMALL + 3, 0:3]  # F P
    for j in range(3):
        p0, p1, p2 = f[KF_P + j], f[KF_P + 3 + j], f[KF_P + 6 + j]
        carried[0, j], carried[1, j], carried[2, j] = p0 + dt * p1 + half * p2, p1 + dt * p2, p2
    P = work[W_SMALL : W_SMALL + 3, 3:6]
    for i in range(3):
        a, b, c = carried[i, 0], carried[i, 1], carried[i, 2]
        P[i, 0], P[i, 1], P[i, 2] = a + dt * b + half * c, b + dt * c, c
    # a tilt error fixed in the navigation frame turns with the vehicle: through Δψ of turning
    # the bias-sized part of eq. 7's acceleration error changes by up to σ_a Δψ
    P[1, 1] += (fp[P_FIX_ACCEL] * f[TURNED]) ** 2
    f[TURNED] = 0.0
    z = f[SPEED] - fix
    innovation = P[0, 0] + sigma * sigma
    g0, g1, g2 = P[0, 0] / innovation, P[1, 0] / innovation, P[2, 0] / innovation
    f[SPEED] = max(f[SPEED] - g0 * z, 0.0)
    f[CORR_A] = _correction(f, t) + g1 * z
    f[CORR_J] += g2 * z
    f[CORR_T] = t
    gains = (g0, g1, g2)
    for i in range(3):  # P - gain P[0, :]
        for j in range(3):
            f[KF_P + 3 * i + j] = P[i, j] - gains[i] * P[0, j]
    f[KF_T] = t


@numba.njit(cache=True, inline="always")
def _std(x, first, end):
    """The standard deviation (ddof 0) of x[first:end] in two passes, as ``np.std`` (which sums
    pairwise: equal to rounding)."""
    mean = 0.0
    for j in range(first, end):
        mean += x[j]
    mean /= end - first
    square = 0.0
    for j in range(first, end):
        square += (x[j] - mean) ** 2
    return np.sqrt(square / (end - first))


@numba.njit(cache=True)
def _inverse3(a, out):
    """The inverse of the symmetric 3 × 3 matrix ``a`` by its cofactors, into ``out``; NaN
    where it is singular (to the precision of its entries)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    scale = abs(a[0, 0] * a[1, 1] * a[2, 2]) + 1e-300
    if not abs(det) > 1e-13 * scale:
        out[:, :] = np.nan
        return
    out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) / det
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) / det
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) / det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det


@numba.njit(cache=True)
def _turn_fix(ring, f, fp, ip, work, k, last):
    """The speed (m/s) and its 1σ from the turn around sample k (the batch's
    ``speedaid.turn_speed_fixes``): over the window of ``speed_aid.window_s`` centred on k, all
    of it moving, the least-squares V of f_y + g Δφ = V ω_z + L ω̇_z + c on the smoothed yaw rate
    and lateral force; NaN where the yaw rate does not vary enough or the fit is too loose."""
    cap = ring.shape[0]
    mask = cap - 1
    length, sm = ip[P_FIX_LENGTH], ip[P_FIX_SMOOTH]
    first = k - length // 2
    end = first + length - 1
    if first < 1 or end + 1 > last or first - 1 - sm < last - cap + 1:
        return np.nan, np.nan
    for j in range(first, end + 1):
        if (j <= k and ring[j & mask, AT_REST] != 0.0) or (j > k and ring[j & mask, STATE] == 0):
            return np.nan, np.nan
    n = length + 2
    w, lateral = work[W_PAIR, :n], work[W_PAIR + 1, :n]
    sw = sl = 0.0
    lo = hi = max(first - 1 - sm // 2, 0)
    for m in range(n):  # centred means (as runs.moving_average), one sample beyond each end
        j = first - 1 + m  # the window [lo, hi) slides: its ends never move back
        start, stop = max(j - sm // 2, 0), min(j - sm // 2 + sm, last + 1)
        for q in range(hi, stop):
            sw += ring[q & mask, GYR + 2]
            sl += ring[q & mask, ACC + 1]
        for q in range(lo, start):
            sw -= ring[q & mask, GYR + 2]
            sl -= ring[q & mask, ACC + 1]
        lo, hi = start, stop
        w[m], lateral[m] = sw / (hi - lo), sl / (hi - lo)
    spread = _std(w, 1, n - 1)
    if spread < fp[P_FIX_SPREAD]:
        return np.nan, np.nan
    design = work[W_SERIES : W_SERIES + 3, :length]  # by column
    y = work[W_FIT, :length]
    rolled = 0.0
    for m in range(length):
        j = first + m
        if m > 0:
            dt = ring[j & mask, T] - ring[(j - 1) & mask, T]
            rate0 = ring[(j - 1) & mask, GYR] - f[RATE_APPLIED]
            rate1 = ring[j & mask, GYR] - f[RATE_APPLIED]
            rolled += 0.5 * (rate0 + rate1) * dt
        span = ring[(j + 1) & mask, T] - ring[(j - 1) & mask, T]
        design[0, m] = w[m + 1]
        design[1, m] = (w[m + 2] - w[m]) / span
        design[2, m] = 1.0
        y[m] = lateral[m + 1] + 9.80665 * rolled
    small = work[W_SMALL : W_SMALL + 3]  # the normal equations, in scalars (see _speed_update)
    normal, inverse, right, solution = small[:, 0:3], small[:, 3:6], small[:, 6], small[:, 7]
    small[:, :8] = 0.0
    for m in range(length):
        for a in range(3):
            right[a] += design[a, m] * y[m]
            for b in range(3):
                normal[a, b] += design[a, m] * design[b, m]
    _inverse3(normal, inverse)
    if not np.isfinite(inverse[0, 0]):
        return np.nan, np.nan
    for a in range(3):
        for b in range(3):
            solution[a] += inverse[a, b] * right[b]
    residual = work[W_RESIDUAL, :length]
    for m in range(length):
        residual[m] = y[m] - (
            design[0, m] * solution[0] + design[1, m] * solution[1] + design[2, m] * solution[2]
        )
    sigma = _std(residual, 0, length) * np.sqrt(inverse[0, 0] * length / fp[P_FIX_INDEPENDENT])
    if not 0.0 < sigma <= fp[P_FIX_MAX_SIGMA]:
        return np.nan, np.nan
    return max(solution[0], 0.0), sigma


@numba.njit(cache=True)
def _start(ring, f, s, fp, ip, at_rest, last):
    """The first sample: the tilt of the stop the log begins in, or (it starts moving) the tilt
    given, else its first second's averaged force's; heading and speed as given."""
    cap = ring.shape[0]
    mask = cap - 1
    if at_rest:
        roll, pitch, g = f[STOP_TILT], f[STOP_TILT + 1], f[STOP_GRAVITY]
        speed = 0.0
    else:
        n = min(ip[P_RATE], last + 1)
        fx = fy = fz = 0.0
        for j in range(n):
            fx += ring[j & mask, ACC] / n
            fy += ring[j & mask, ACC + 1] / n
            fz += ring[j & mask, ACC + 2] / n
        roll, pitch, g = _tilt(fx, fy, fz, fp[P_GRAVITY])
        if np.isfinite(f[INITIAL_TILT]):  # given: the first second's force less the motion
            roll, pitch = f[INITIAL_TILT], f[INITIAL_TILT + 1]
        speed = f[INITIAL_SPEED]
    yaw = f[INITIAL_YAW]
    if at_rest and np.isfinite(f[STOP_HEADING]):
        yaw = f[STOP_HEADING]
    s[GYRO_YAW] = ip[P_GYRO_YAW] and not at_rest  # a log that starts moving: no rate yet
    for target in (ATT, BASE, SEG):
        f[target], f[target + 1], f[target + 2] = roll, pitch, yaw
    f[GRAVITY] = f[B_GRAVITY] = g
    f[SPEED] = f[B_SPEED] = speed
    f[B_ACCEL_PREV] = ring[0, ACC] - g * np.sin(pitch)
    ground = speed * np.cos(pitch)
    f[GN_PREV] = f[B_GN_PREV] = ground * np.cos(yaw)
    f[GE_PREV] = f[B_GE_PREV] = ground * np.sin(yaw)
    f[ANCHOR_T] = f[LAST_AID_T] = ring[0, T]


@numba.njit(cache=True)
def _accumulate_stop(f, s, ip, ring, row):
    """A final stop sample's Euler rates (at the stop's attitude) into the stop's sums and its
    1-s blocks (eq. 13)."""
    gx, gy, gz = ring[row, GYR], ring[row, GYR + 1], ring[row, GYR + 2]
    r0, r1, r2 = _rates(f, R_ROLL, f[STOP_TILT], f[STOP_TILT + 1], gx, gy, gz)
    f[STOP_SUM] += r0
    f[STOP_SUM + 1] += r1
    f[STOP_SUM + 2] += r2
    f[STOP_GYRO] += gx
    f[STOP_GYRO + 1] += gy
    f[STOP_GYRO + 2] += gz
    f[BLOCK_SUM] += r0
    f[BLOCK_SUM + 1] += r1
    f[BLOCK_SUM + 2] += r2
    s[STOP_COUNT] += 1
    s[BLOCK_COUNT] += 1
    if s[BLOCK_COUNT] == ip[P_RATE]:
        for c in range(3):
            mean = f[BLOCK_SUM + c] / ip[P_RATE]
            f[BLOCK_M + c] += mean
            f[BLOCK_M2 + c] += mean * mean
            f[BLOCK_SUM + c] = 0.0
        s[BLOCK_COUNT] = 0
        s[BLOCKS] += 1


@numba.njit(cache=True, inline="always")
def _heading_sigma(f, fp, t):
    """1σ (rad) of the heading error the gyros' drift has added since the heading was last set
    (the log's start, or a stop's magnetometer heading): the rate
    in force's σ, grown by the bias walk since the stop that gave it, and the angle random walk
    (NaN before any stop gave a rate)."""
    if not np.isfinite(f[RATE_SIGMA]):
        return np.nan
    since = t - f[ANCHOR_T]
    walk = fp[P_DRIFT_WALK]
    rate2 = f[RATE_SIGMA] ** 2 + walk * walk * max(t - f[LAST_RATE_T], 0.0)  # (rad/s)²
    return np.sqrt(rate2 * since * since + f[ARW] ** 2 * since)


@numba.njit(cache=True, **NO_REFCOUNTS)
def advance(
    ring, f, s, hist, fp, ip, rows, rule_terms, rule_output, out_traps, static,
    work, x, memberships, rules, sets, points, table, known, tile,
    t_new, acc_new, gyr_new, mag_new, finish, out, stops,
):  # fmt: skip
    """Feed the samples ``t_new`` (s), ``acc_new`` (m/s²), ``gyr_new`` (rad/s), ``mag_new``
    (µT, NaN without a magnetometer) and, with ``finish``, end the log; the samples now final go
    to ``out`` (``OUT_COLUMNS``, room), one column each, closed candidates to ``stops``. Returns
    how many of each were written. The state is :func:`new_state`'s, the fuzzy sets the
    engine's arrays, and ``work`` to ``known`` :func:`new_scratch`'s, which carry nothing from
    one call to the next."""
    cap = ring.shape[0]
    mask = cap - 1
    latency = ip[P_LATENCY]
    n_out = n_stops = np.int64(0)  # int64 throughout, as _finalize returns them
    chain = ip[P_CHAIN] != 0
    table1 = chain and rows.shape[0] == 3 and rows.shape[1] == 3
    lo, hi = fp[P_OUT_LO], fp[P_OUT_HI]
    arrived = t_new.shape[0]
    for j in range(arrived + 1):  # the samples, then the end of the log: one place finalizes
        if j < arrived:
            i = s[N_SEEN]
            if i == 0:
                f[T0] = t_new[j]
            row = i & mask
            ring[row, T] = t_new[j]
            for c in range(3):
                ring[row, ACC + c] = acc_new[j, c]
                ring[row, GYR + c] = gyr_new[j, c]
                ring[row, MAG + c] = mag_new[j, c]
            _causal(ring, f, s, hist, fp, ip, i)
            # Table 1 on AJ / scale: the breakpoints scaled by the log's vibration
            for c in range(3):
                x[c] = ring[row, AJ + c] / f[SCALE]
            if table1:  # constants to rate_one (see there)
                ring[row, RATING] = rate_one(
                    x, rows, rule_terms, rule_output, out_traps, static, lo, hi, memberships,
                    rules, sets, points, table, known, 3, 3, True, False,
                )  # fmt: skip
            else:
                ring[row, RATING] = rate_one(
                    x, rows, rule_terms, rule_output, out_traps, static, lo, hi, memberships,
                    rules, sets, points, table, known, rows.shape[0], rows.shape[1],
                    chain, False,
                )  # fmt: skip
            _table2(ring, f, s, fp, ip, work, i)
            if ring[row, STATE] == 0:  # the latest stop candidate (what the levelling waits on)
                s[CANDIDATE_AT] = i
            s[N_SEEN] = i + 1
            known_until, final_until = i, i - latency
        elif finish:  # every sample left is final, with what has arrived
            known_until = final_until = s[N_SEEN] - 1
        else:
            break
        while s[N_FINAL] <= final_until:
            n_out, n_stops = _finalize(
                ring, f, s, hist, fp, ip, work, s[N_FINAL], known_until, tile, out, n_out, stops,
                n_stops,
            )  # fmt: skip
    if finish and s[N_SEEN] > 0 and s[VERDICT] >= 0:
        n_stops = _close_stop(ring, f, s, fp, ip, s[N_SEEN], stops, n_stops)
        s[VERDICT] = -1
    _flush(tile, out, n_out - n_out % TILE, n_out)
    return n_out, n_stops
