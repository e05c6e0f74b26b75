"""The estimator online, as the paper runs it: samples in as they arrive, final estimates out
after a fixed, declared latency.

:class:`OnlineEstimator` keeps O(window) state: a ring of the last L + W samples (L the latency,
W the longest trailing window) and a few hundred numbers. Each call runs the compiled pass of
:mod:`._online` over the new samples and returns the rows that became final, which never change
afterwards; the rows do not depend on how the samples were split into calls.

What the online pass does, stage by stage (docs/estimator.md, "Online", compares each with the
batch):

* eq. 10-12 and rule 4's forward jerk as the batch; the gyro and force scatter over trailing
  windows;
* Table 1 with its breakpoints scaled by the median ΣAJ of the certain motion seen so far
  (Table 1's own until ``vibration.min_active_s`` of it), raised for the accepted stops' rest;
* Table 2, its rule-4 confirmation, the onset backdating and the stop-onset settling, all
  within the latency;
* each candidate judged once, on the still part of its first L seconds, by the checks of
  :mod:`.confirmation` that need no hindsight (rotation against the last rated stop's bias, gyro
  scatter, quieter than the motion so far, shaking like the stops so far, the motion model's
  arrival speed and tilt); an accepted stop ends where the vehicle moves off (gyro scatter,
  turning, or a push after rest, for ``stop_checks.trim_still_s``) though Table 2 still reads
  Stop; a refused candidate is judged anew once it has moved and is still again, or a window
  later; one that shakes more than the stops so far is judged again, once, from where it first
  shakes like them, on that part alone (a stop in crawling traffic); one that the log's end cuts
  shorter than ``static.min_stop_s`` is refused; a log known to start at rest
  (``starts_at_rest``) is a candidate from its first sample;
* at an accepted stop: eq. 4-5's tilt and the rest force from the medians of its judged window,
  the calibrated magnetometer's heading (eq. 6) where it is plausible, else the heading held,
  the speed zero; at its end eq. 13's rates (the mean Euler rates over the stop), screened and
  pooled per axis across the stops so far while they agree, in force until the next;
* while moving: eq. 4's roll from the averaged lateral force where not turning, the full eq. 1-3
  (Heun) less the rates in force, the gyros' own yaw where no yaw rate applies, a land
  vehicle's tilt bound, eq. 7-9 with the non-negative and ``max_speed`` limits; the gyro-only
  baseline beside it;
* the turns' speed fixes (:mod:`.speedaid`, f_y = V ω_z), one per half window, weighed by a
  three-state filter (speed error, acceleration error and its trend) against eq. 7's error model
  since the last rest, which also corrects the acceleration from then on.

The batch's closures, bracketing rates and level-on-average trend need the next stop or the whole
log and are not online; mode ``"closed"`` adds the closures one segment at a time
(:mod:`.closing`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, IMU_TIME, MAG_COLUMNS
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator import _online as core
from fuzzynav.estimator.adaptation import high_onset
from fuzzynav.estimator.calibration import Calibration
from fuzzynav.estimator.closing import ARRIVAL_S, CLOSED, StopCloser
from fuzzynav.estimator.frames import column_table, estimates_frame
from fuzzynav.estimator.fuzzy import FuzzyEngine
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.runs import second_means
from fuzzynav.sensorlog import LogMetadata, SensorLog

if TYPE_CHECKING:
    from fuzzynav.estimator.result import Result

#: The rows :meth:`OnlineEstimator.update` returns: ``estimates.csv``'s columns.
ONLINE_COLUMNS = core.OUT_COLUMNS[:11]
#: The gyro-only baseline's columns beside them (``baseline=True``).
BASELINE_COLUMNS = core.OUT_COLUMNS[11:]

#: 1σ (m/s) of the speed given for a log that starts moving, for the speed filter.
INITIAL_SPEED_SIGMA = 1.0

#: :func:`estimate_online` feeds a log this many samples at a time, reporting progress.
PROGRESS_SAMPLES = 200_000

#: Largest gap between samples, in sample periods, that :meth:`OnlineEstimator.update` accepts.
MAX_GAP_PERIODS = 10.0


@dataclass(frozen=True)
class _Compiled:
    fp: NDArray[np.float64]
    ip: NDArray[np.int64]
    fuzzy: tuple
    capacity: int
    latency: int


def _magnetometer(
    settings: EstimatorSettings, calibration: Calibration | None, metadata: LogMetadata | None
) -> tuple[dict[int, float], bool]:
    """The stop heading's parameters (as ``static.solve_stop``): calibration, declination from
    the World Magnetic Model at the log's place and date, the field magnitude to expect."""
    declination, expected = 0.0, math.nan
    if metadata is not None and metadata.place is not None and metadata.date is not None:
        from fuzzynav.geomagnetism import earth_field

        place = metadata.place
        earth = earth_field(place.lat_deg, place.lon_deg, place.alt_m, metadata.date)
        declination = earth.declination
        expected = math.sqrt(earth.north**2 + earth.east**2 + earth.down**2)
    use = calibration is not None or settings.static.use_uncalibrated_magnetometer
    values = {
        core.P_DECLINATION: declination,
        core.P_FIELD_REF: expected,
        core.P_FIELD_TOL: settings.static.field_tolerance,
        core.P_FIELD_VARIATION: settings.static.field_variation_max,
    }
    soft = np.eye(3)
    if calibration is not None:
        if not calibration.declination_included:
            values[core.P_DECLINATION] = 0.0  # eq. 6's bias carries it
        if math.isfinite(calibration.field_magnitude):
            values[core.P_FIELD_REF] = calibration.field_magnitude
        values[core.P_HEADING_BIAS] = calibration.heading_bias
        values[core.P_HEADING_SCALE] = calibration.heading_scale
        soft = np.asarray(calibration.soft_iron, float)
        for c in range(3):
            values[core.P_HARD_IRON + c] = calibration.hard_iron[c]
    for r in range(3):
        for c in range(3):
            values[core.P_SOFT_IRON + 3 * r + c] = soft[r, c]
    return values, use


def _compile(
    settings: EstimatorSettings,
    rate_hz: float,
    calibration: Calibration | None = None,
    metadata: LogMetadata | None = None,
    starts_at_rest: bool = False,
) -> _Compiled:
    """The kernel's parameter arrays for ``settings`` at ``rate_hz``."""
    at = settings.at_rate(rate_hz)
    motion, checks, integrity = settings.motion, settings.stop_checks, settings.integrity
    vibration, aid, attitude = settings.vibration, settings.speed_aid, settings.attitude
    engine = FuzzyEngine(settings.fuzzy)
    rows, terms, outputs, out_traps, static, lo, hi = engine.arrays
    fp = np.zeros(core.FP_SIZE)
    values = {
        core.P_MOVE_LEVEL: motion.move_rating - motion.rating_tolerance,
        core.P_STOP_LEVEL: motion.stop_rating + motion.rating_tolerance,
        core.P_JERK_CRITERION: motion.forward_jerk_criterion,
        core.P_HOLD: motion.move_hold_s,
        core.P_CONFIRM: motion.move_confirm_s,
        core.P_CONFIRM_LEVEL: motion.move_confirm_rating,
        core.P_PERSIST: motion.restop_persistence_s,
        core.P_ARM: 2.0 * motion.forward_jerk_timescale_s,
        core.P_ONSET_JERK: motion.onset_jerk_level,
        core.P_SETTLE_TOL: motion.settle_tolerance,
        core.P_ACTIVE_STD: vibration.active_rate_std,
        core.P_HIGH_ONSET: high_onset(settings.fuzzy),
        core.P_MIN_SCALE: vibration.min_scale,
        core.P_MAX_SCALE: vibration.max_scale,
        core.P_MAX_RESIDUAL: checks.max_residual_rate,
        core.P_MAX_GYRO_BIAS: checks.max_gyro_bias,
        core.P_MAX_TILT_BIAS: checks.max_tilt_gyro_bias,
        core.P_MAX_SCATTER: checks.max_rate_scatter,
        core.P_MAX_RELATIVE: checks.max_relative_shake,
        core.P_MAX_RELATIVE_SHORT: checks.max_relative_shake_short,
        core.P_MAX_MOTION_SHAKE: checks.max_motion_shake,
        core.P_MAX_ARRIVAL: checks.max_arrival_speed,
        core.P_ARRIVAL_ACCEL: checks.arrival_accel_uncertainty,
        core.P_ARRIVAL_RATE: checks.arrival_rate_uncertainty,
        core.P_ARRIVAL_SIGMAS: checks.arrival_sigmas,
        core.P_MAX_TILT_JUMP: checks.max_tilt_jump,
        core.P_MAX_TILT: integrity.max_tilt,
        core.P_MAX_SPEED: integrity.max_speed,
        core.P_MAX_DRIFT: integrity.max_drift_rate,
        core.P_SIGNIFICANCE: integrity.drift_significance,
        core.P_CONSTANCY: integrity.drift_constancy,
        core.P_DRIFT_WALK: integrity.drift_walk,
        core.P_MAX_UNAIDED: integrity.max_unaided_s,
        core.P_GRAVITY: math.nan if settings.static.gravity is None else settings.static.gravity,
        core.P_OUT_LO: lo,
        core.P_OUT_HI: hi,
        core.P_FIX_SPREAD: aid.min_yaw_spread,
        core.P_FIX_MAX_SIGMA: aid.max_sigma,
        core.P_FIX_ACCEL: aid.accel_uncertainty,
        core.P_FIX_RATE: aid.rate_uncertainty,
        core.P_FIX_INDEPENDENT: max(aid.window_s / aid.smoothing_s - 2.0, 1.0),
        core.P_INITIAL_SPEED_SIGMA: INITIAL_SPEED_SIGMA,
        core.P_TURN_RATE: attitude.turn_rate_threshold,
        core.P_TRIM_RATE: checks.trim_rate,
        core.P_TRIM_FORCE: checks.trim_force,
        core.P_REST_QUANTILE: vibration.rest_quantile,
        core.P_REST_HEADROOM: vibration.rest_headroom,
        core.P_LONE_WALK: integrity.lone_stop_walk,
        core.P_LEVEL_MIN: settings.online.level_min_s,
        core.P_LEVEL_TILT: integrity.level_tilt,
        core.P_LEVEL_MEMORY: settings.online.level_memory_s,
        core.P_LEVEL_SPEED: integrity.level_speed_change,
    }
    for c, variable in enumerate(settings.fuzzy.inputs):  # where Low alone holds (Medium's start)
        values[core.P_LOW_ALONE + c] = variable.term("Medium").a
    magnetometer, use_mag = _magnetometer(settings, calibration, metadata)
    for key, value in {**values, **magnetometer}.items():
        fp[key] = value
    ip = np.zeros(core.IP_SIZE, np.int64)
    counts = {
        core.P_LATENCY: at.latency,
        core.P_LAG: at.jerk_lag,
        core.P_WINDOW: at.window,
        core.P_FWD_LAG: at.forward_lag,
        core.P_SMOOTH: at.smoothing,
        core.P_SCATTER_WINDOW: at.scatter_window,
        core.P_TRIM_END: at.trim_end,
        core.P_MIN_STOP: at.min_stop,
        core.P_MIN_RATE_STOP: at.min_rate_stop,
        core.P_SETTLE_WINDOW: at.settle_window,
        core.P_MAX_SETTLE: at.max_settle,
        core.P_MAX_BACKDATE: at.max_backdate,
        core.P_ACTIVE: at.active,
        core.P_SHORT: at.short_candidate,
        core.P_MIN_RELATIVE: checks.min_relative_candidates,
        core.P_RATE: at.second,
        core.P_CHECKS: checks.enabled,
        core.P_ADAPT: vibration.enabled,
        core.P_BACKDATE: motion.backdate_onset,
        core.P_SETTLE: motion.settle_stop_onset,
        core.P_INTEGRITY: integrity.enabled,
        core.P_NON_NEGATIVE: settings.dead_reckoning.non_negative_speed,
        core.P_USE_MAG: use_mag,
        core.P_CALIBRATED: calibration is not None,
        core.P_FIX: aid.enabled,
        core.P_FIX_LENGTH: at.fix_window,
        core.P_FIX_SMOOTH: at.fix_smoothing,
        core.P_TURN_LEN: at.turn_smoothing,
        core.P_ROLL_LEN: at.roll_smoothing,
        core.P_TURN_MARGIN: at.turn_margin,
        core.P_ACCEL_ROLL: not attitude.full_euler,
        core.P_ROLL_HOLD: attitude.roll_during_turns == "hold",
        core.P_CENTRIPETAL: attitude.centripetal_correction,
        core.P_GYRO_YAW: attitude.full_yaw and integrity.enabled,
        core.P_EXIT_PERSIST: at.exit_persist,
        core.P_MIN_RELATIVE_REST: at.min_relative_rest,
        core.P_STARTS_AT_REST: starts_at_rest,
        core.P_CHAIN: engine.chain,
    }
    for key, value in counts.items():
        ip[key] = int(value)
    fuzzy = (rows, terms, outputs, out_traps, static)
    return _Compiled(fp, ip, fuzzy, at.ring, at.latency)


class OnlineEstimator:
    """The fused estimate (and optionally the gyro-only baseline) of samples fed as they arrive.

    Parameters
    ----------
    settings : EstimatorSettings, optional
        ``settings.online.latency_s`` is the declared latency.
    calibration : Calibration, optional
        Hard and soft iron and eq. 6 for the stops' magnetometer headings; its level tilt is
        taken off the reported roll and pitch (as the batch estimator does). Without it the
        magnetometer is not used for heading (``static.use_uncalibrated_magnetometer``).
    rate_hz : float, optional
        The log's nominal rate (Hz), which sets every window; taken from ``metadata`` if not
        given.
    metadata : LogMetadata, optional
    initial_heading : float
        Heading at the first sample (rad), e.g. from the reference course; default 0.
    initial_speed : float
        Speed at the first sample (m/s) if the log starts moving; default 0.
    initial_tilt : (float, float), optional
        Roll and pitch at the first sample (rad) if the log starts moving, e.g. the first
        second's force less the vehicle's own acceleration from a reference; default: the first
        second's averaged force alone (a vehicle accelerating at a reads a pitch a/g too high).
    starts_at_rest : bool
        The log is known to start at rest (a reference says so): its first samples are a
        candidate stop until the vehicle moves off (gyro scatter, turning, forward force), whatever
        Table 1 reads; a rough engine's idle reads Medium until the motion has scaled the
        breakpoints. The candidate still has to pass the physical checks. Default False.
    baseline : bool
        Also return the gyro-only baseline's ``baseline_*`` columns.
    closing : bool
        Close each moving segment on the accepted stop it arrives at
        (:class:`~fuzzynav.estimator.closing.StopCloser`, mode ``"closed"``): a segment's rows
        are then given out once the first 5 s of that stop are final (all of a shorter one), or
        unclosed once the segment outlasts ``online.closing_hold_s``; their latency is no
        longer fixed. Default False.

    Examples
    --------
    >>> est = OnlineEstimator(rate_hz=100.0)  # doctest: +SKIP
    >>> rows = est.update(t, acc, gyr)  # the rows now final, maybe none  # doctest: +SKIP
    >>> rest = est.finish()  # doctest: +SKIP
    """

    def __init__(
        self,
        settings: EstimatorSettings | None = None,
        calibration: Calibration | None = None,
        rate_hz: float | None = None,
        metadata: LogMetadata | None = None,
        *,
        initial_heading: float = 0.0,
        initial_speed: float = 0.0,
        initial_tilt: tuple[float, float] | None = None,
        starts_at_rest: bool = False,
        baseline: bool = False,
        closing: bool = False,
    ) -> None:
        self.settings = settings or EstimatorSettings()
        if rate_hz is None:
            if metadata is None:
                raise FuzzynavError("OnlineEstimator needs rate_hz (Hz) or metadata with one")
            rate_hz = metadata.rate_hz
        for name, value in (("initial_heading", initial_heading), ("initial_speed", initial_speed)):
            if not math.isfinite(value):
                raise FuzzynavError(f"OnlineEstimator: {name} = {value!r} must be finite")
        self.rate_hz = float(rate_hz)
        self.metadata = metadata
        self.calibration = calibration
        self._compiled = _compile(
            self.settings, self.rate_hz, calibration, metadata, starts_at_rest
        )
        self._ring, self._f, self._s, self._hist = core.new_state(self._compiled.capacity)
        rows, rule_terms, _, out_traps, static = self._compiled.fuzzy
        self._scratch = core.new_scratch(
            self._compiled.capacity, rows, rule_terms, out_traps, static
        )
        self._f[core.INITIAL_YAW] = initial_heading
        self._f[core.INITIAL_SPEED] = initial_speed
        if initial_tilt is not None:
            if not all(math.isfinite(v) for v in initial_tilt):
                raise FuzzynavError(
                    f"OnlineEstimator: initial_tilt = {initial_tilt!r} must be finite"
                )
            self._f[core.INITIAL_TILT : core.INITIAL_TILT + 2] = initial_tilt
        self._baseline = baseline
        self._last_t = -math.inf
        self._finished = False
        self._stops: list[NDArray[np.float64]] = []
        self._source = (metadata.source if metadata is not None else "") or "OnlineEstimator"
        self.closer = None
        if closing:
            level = (
                (0.0, 0.0)
                if calibration is None
                else (calibration.level_pitch, calibration.level_roll)
            )
            self.closer = StopCloser(self.settings, self.rate_hz, *level)

    @property
    def latency_s(self) -> float:
        """The declared latency (s): a sample's row is final once the samples this long after
        it have arrived (with ``closing``, the online pass's: a segment's rows then wait for the
        stop that closes it)."""
        return self._compiled.latency / self.rate_hz

    @property
    def samples_seen(self) -> int:
        """Samples fed so far."""
        return int(self._s[core.N_SEEN])

    @property
    def vibration_scale(self) -> float:
        """The factor Table 1's breakpoints are scaled by now (1: the paper's)."""
        return float(self._f[core.SCALE])

    def update(
        self,
        t: ArrayLike | pd.DataFrame,
        acc: ArrayLike | None = None,
        gyr: ArrayLike | None = None,
        mag: ArrayLike | None = None,
    ) -> pd.DataFrame:
        """Feed samples; return the rows that are now final (maybe none).

        Parameters
        ----------
        t : array_like, shape (n,), or DataFrame
            Times (s), increasing, after every sample fed before; or a table with the canonical
            columns ``t acc_x .. gyr_z`` (``mag_*`` optional).
        acc, gyr : array_like, shape (n, 3)
            Specific force (m/s²) and body rates (rad/s) in body axes (x forward, y right, z
            down).
        mag : array_like, shape (n, 3), optional
            Magnetic field (µT) in body axes; NaN rows are samples without one.

        Raises
        ------
        FuzzynavError
            After :meth:`finish`; missing columns, shapes that disagree, values that are not
            finite, times that do not increase, or a gap of more than ``MAX_GAP_PERIODS``
            sample periods.
        """
        if self._finished:
            raise FuzzynavError(f"{self._source}: update() after finish(); start a new estimator")
        t, acc, gyr, mag = self._checked(t, acc, gyr, mag)
        columns = self._advance(t, acc, gyr, mag, finish=False)
        if self.closer is not None:
            columns = self.closer.push(columns, acc, gyr)
        return column_table(columns)

    def finish(self) -> pd.DataFrame:
        """End the log: return the rows of the samples still waiting for their look-ahead."""
        if self._finished:
            return column_table(self._columns(np.empty((len(core.OUT_COLUMNS), 0))))
        self._finished = True
        empty = np.empty((0, 3))
        columns = self._advance(np.empty(0), empty, empty, empty, finish=True)
        if self.closer is not None:
            columns = self.closer.finish(self.closer.push(columns, empty, empty))
        return column_table(columns)

    @property
    def stops(self) -> pd.DataFrame:
        """The candidate stops closed so far, accepted or rejected, with the reason and the
        eq. 13 rates (s, rad, rad/s)."""
        rows = np.array(self._stops).reshape(-1, len(core.STOP_COLUMNS))
        frame = pd.DataFrame(rows, columns=list(core.STOP_COLUMNS))
        reason = frame.pop("reason").astype(int)
        frame.insert(2, "duration", frame["t_end"] - frame["t_start"])
        frame.insert(3, "rejected_because", [core.REASONS[k] for k in reason])
        frame.insert(4, "used", reason == 0)
        frame["rate_used"] = frame["rate_used"] > 0
        return frame

    def _checked(
        self, t: ArrayLike | pd.DataFrame, acc: ArrayLike | None, gyr: ArrayLike | None, mag
    ) -> tuple[NDArray[np.float64], ...]:
        source = self._source
        if isinstance(t, pd.DataFrame):
            frame = t
            missing = [c for c in (IMU_TIME, *ACC_COLUMNS, *GYR_COLUMNS) if c not in frame]
            if missing:
                raise FuzzynavError(
                    f"{source}: the table lacks {', '.join(missing)}; it needs the canonical "
                    f"columns {IMU_TIME}, {', '.join(ACC_COLUMNS)}, {', '.join(GYR_COLUMNS)} "
                    f"({', '.join(MAG_COLUMNS)} optional)"
                )
            t = frame[IMU_TIME].to_numpy(float)
            acc = frame[list(ACC_COLUMNS)].to_numpy(float)
            gyr = frame[list(GYR_COLUMNS)].to_numpy(float)
            if all(c in frame for c in MAG_COLUMNS):
                mag = frame[list(MAG_COLUMNS)].to_numpy(float)
        elif acc is None or gyr is None:
            raise FuzzynavError(f"{source}: update(t, acc, gyr) needs acc and gyr, or a table")
        t = np.ascontiguousarray(t, dtype=float).reshape(-1)
        acc = np.ascontiguousarray(acc, dtype=float)
        gyr = np.ascontiguousarray(gyr, dtype=float)
        if mag is None:
            mag = np.full((t.size, 3), np.nan)
        mag = np.ascontiguousarray(mag, dtype=float)
        for name, values in (("acc", acc), ("gyr", gyr), ("mag", mag)):
            if values.shape != (t.size, 3):
                raise FuzzynavError(
                    f"{source}: {name} has shape {values.shape}, expected ({t.size}, 3) for "
                    f"{t.size} times"
                )
        for name, values in (("t", t), ("acc", acc), ("gyr", gyr)):
            if np.isfinite(values).all():  # one pass; the row only once something is wrong
                continue
            bad = ~np.isfinite(values.reshape(t.size, -1)).all(axis=1)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise FuzzynavError(
                    f"{source}: {name} at sample {self.samples_seen + k} is not finite "
                    f"({values[k]}); drop or fill it before feeding the estimator"
                )
        if t.size:
            steps = np.diff(np.concatenate([[self._last_t], t]))
            bad = steps <= 0
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise FuzzynavError(
                    f"{source}: t = {t[k]:.6f} s at sample {self.samples_seen + k} does not "
                    "increase on the sample before it; timestamps must be strictly increasing"
                )
            gap = MAX_GAP_PERIODS / self.rate_hz
            wide = steps[1:] > gap if self._last_t == -math.inf else steps > gap
            if wide.any():
                k = int(np.flatnonzero(wide)[0]) + (1 if self._last_t == -math.inf else 0)
                raise FuzzynavError(
                    f"{source}: a gap of {steps[k]:.3f} s before t = {t[k]:.6f} s (sample "
                    f"{self.samples_seen + k}), more than {MAX_GAP_PERIODS:g} periods at "
                    f"{self.rate_hz:g} Hz; split the log at the gap"
                )
            self._last_t = float(t[-1])
        return t, acc, gyr, mag

    def _advance(
        self, t: NDArray, acc: NDArray, gyr: NDArray, mag: NDArray, *, finish: bool
    ) -> dict[str, NDArray]:
        c = self._compiled
        waiting = int(self._s[core.N_SEEN] - self._s[core.N_FINAL])
        room = t.size + waiting + 1  # every sample not yet final may become final now
        out = np.empty((len(core.OUT_COLUMNS), room))  # by column: the table's own layout
        stops = np.empty((room + 1, len(core.STOP_COLUMNS)))
        t, acc, gyr, mag = (_read_only(a) for a in (t, acc, gyr, mag))
        n_out, n_stops = core.advance(
            self._ring, self._f, self._s, self._hist, c.fp, c.ip, *c.fuzzy, *self._scratch,
            t, acc, gyr, mag, finish, out, stops,
        )  # fmt: skip
        self._stops.extend(stops[:n_stops].copy())
        return self._columns(out[:, :n_out])

    def _columns(self, by_column: NDArray[np.float64]) -> dict[str, NDArray]:
        """The table's columns from the kernel's output (``OUT_COLUMNS``, n)."""
        names = core.OUT_COLUMNS if self._baseline else ONLINE_COLUMNS
        columns = {name: by_column[k] for k, name in enumerate(names)}
        if self.calibration is not None:
            columns["roll"] = columns["roll"] - self.calibration.level_roll
            columns["pitch"] = columns["pitch"] - self.calibration.level_pitch
        columns["moving"] = columns["moving"].astype(np.int8)
        columns["quality"] = columns["quality"].astype(np.int16)
        return columns


def _read_only(array: NDArray[np.float64]) -> NDArray[np.float64]:
    """A read-only view of ``array``: the kernel is compiled for one kind of input (numba types
    read-only and writable arrays apart, and each kind costs a compilation of seconds)."""
    view = array.view()
    view.flags.writeable = False
    return view


#: What some ``quality`` bits mean online, where no stop is known ahead.
ONLINE_QUALITY = {
    32: "tilt levelled: its drift fitted over the last online.level_memory_s, the pitch against "
    "the accelerometers' (f_x), and, where no stop gave a drift rate, the roll against the "
    "segment's first; after a stop's rate, the pitch alone, once the drift left that rate",
    256: "speed unaided: more than integrity.max_unaided_s since the last rest (eq. 7's error "
    "grows without bound until the next)",
    512: "speed corrected by the speed fixes of turns (f_y = V ω_z) since the last rest",
    CLOSED: "heading, pitch and speed closed on the stop the segment arrived at (mode closed)",
}


def _starts_at_rest(log: SensorLog, still: float = 0.3, within_s: float = 2.0) -> bool:
    """Whether the log's reference says the vehicle is at rest at the first sample: its fixes
    within ``within_s`` of it all below ``still`` (m/s)."""
    ref = log.reference
    if ref is None or "speed" not in ref:
        return False
    near = ref["speed"][(ref["t"] - log.t[0]).abs() <= within_s]
    return bool(len(near)) and bool((near < still).all())


def _initial_rest_bias(log: SensorLog, margin_s: float = 1.0, spreads: float = 3.0) -> float:
    """The yaw gyro's rate at rest (rad/s) while the reference says the vehicle has not yet moved
    (before its first fix at 0.5 m/s or more, less ``margin_s``), to carry the first course back
    to the log's start; 0 without such a stretch of 2 s or more. It is the mean of the stretch's
    1-s means that lie within ``spreads`` robust σ (1.4826 × their median absolute deviation)
    of their median: a receiver's speed lags a creep, and the real NUANCE car turned at 3.5 °/s
    for the last 3 s of its 18 s "at rest" (GNSS 0.07-0.35 m/s), which made the plain mean
    −0.36 °/s against the rest's −0.03 °/s, and the initial heading 7° off for the whole drive."""
    ref = log.reference
    if ref is None or "speed" not in ref:
        return 0.0
    moving = ref["t"][ref["speed"] >= 0.5]
    if moving.empty:
        return 0.0
    still = log.t < float(moving.iloc[0]) - margin_s
    if log.t[still].size < 2 or log.t[still][-1] - log.t[0] < 2.0:
        return 0.0
    means = second_means(log.t[still], log.gyr[still, 2:3])[:, 0]
    centre = float(np.median(means))
    spread = 1.4826 * float(np.median(np.abs(means - centre)))
    kept = np.abs(means - centre) <= spreads * spread  # half the seconds at least (one MAD)
    return float(means[kept].mean())


def start_online(
    head: SensorLog,
    settings: EstimatorSettings | None = None,
    calibration: Calibration | None = None,
    *,
    closing: bool = False,
) -> tuple[OnlineEstimator, tuple[str, ...], str | None]:
    """The estimator for a log, started from its first samples and its reference (start-up,
    part 7): the initial heading from the reference course carried back, the speed and tilt of
    a log that starts moving, and whether the reference says it starts at rest. ``head`` needs
    only the log's start: its first seconds and up to its first moving reference fix (a log
    read in parts passes those). Returns the estimator (with the gyro-only baseline), what was
    chosen, as notes, and the note on the initial speed, which holds only if the log's first
    row is moving (:class:`OnlineSummary` keeps it then). ``closing``: mode ``"closed"``."""
    from fuzzynav.estimator.startup import initial_speed, moving_start_tilt, start_course

    settings = settings or EstimatorSettings()
    course = start_course(head, _initial_rest_bias(head))
    speed, speed_note = initial_speed(head, True)
    roll, pitch, _, _ = moving_start_tilt(head, settings)
    est = OnlineEstimator(
        settings,
        calibration,
        metadata=head.metadata,
        initial_heading=0.0 if course is None else course[0],
        initial_speed=speed,
        initial_tilt=(roll, pitch),  # used if the log starts moving
        starts_at_rest=_starts_at_rest(head),
        baseline=True,
        closing=closing,
    )
    mode = (
        f"closed: the online estimate (final {est.latency_s:.2f} s after its sample) with each "
        "moving segment's heading, pitch and speed closed on the stop it arrives at, given out "
        f"once {ARRIVAL_S:g} s of that stop have come (segments up to "
        f"{settings.online.closing_hold_s:g} s)"
        if closing
        else f"online: every estimate final {est.latency_s:.2f} s after its sample (no closure "
        "on the next stop)"
    )
    notes = [
        mode,
        "initial heading from " + ("zero (no reference course)" if course is None else course[1]),
    ]
    return est, tuple(notes), speed_note


class OnlineSummary:
    """What an online run's notes and integrity record, counted over its rows as they come.

    Feed every frame :meth:`OnlineEstimator.update` and :meth:`~OnlineEstimator.finish` return
    (with the baseline) to :meth:`add`; :meth:`finish` gives the notes, the stops table and the
    integrity record :class:`~fuzzynav.estimator.estimate.Result` holds. Memory is O(1).
    """

    def __init__(
        self, rate_hz: float, start_notes: tuple[str, ...], moving_note: str | None = None
    ) -> None:
        from fuzzynav.estimator.integrity import QUALITY_BITS

        self.rate_hz = rate_hz
        self.start_notes = start_notes
        self.moving_note = moving_note
        self.bits = {**QUALITY_BITS, **ONLINE_QUALITY}
        self.flagged = dict.fromkeys(self.bits, 0)
        self.max_gap = 0.0
        self.starts_moving: bool | None = None
        self.rows = 0

    def add(self, frame: pd.DataFrame) -> None:
        """Count one frame of rows (with the ``baseline_*`` columns)."""
        if not len(frame):
            return
        if self.starts_moving is None:
            self.starts_moving = bool(frame["moving"].iloc[0])
        self.rows += len(frame)
        quality = frame["quality"].to_numpy()
        for bit in self.bits:
            self.flagged[bit] += int(np.count_nonzero(quality & bit))
        gap = np.remainder(frame["yaw"] - frame["baseline_yaw"] + np.pi, 2 * np.pi) - np.pi
        self.max_gap = max(self.max_gap, float(np.abs(gap).max()))

    def finish(
        self, stops: pd.DataFrame, closer: StopCloser | None = None
    ) -> tuple[tuple[str, ...], pd.DataFrame, dict]:
        """The notes, the ``stops.csv`` table and the integrity record, from ``stops``
        (:attr:`OnlineEstimator.stops` once finished) and, in mode ``"closed"``, the estimator's
        ``closer``."""
        from fuzzynav.estimator.integrity import QUALITY_BITS
        from fuzzynav.estimator.result import STOP_COLUMNS

        notes = list(self.start_notes)
        if self.moving_note and self.starts_moving:
            notes.append(self.moving_note)
        rejected = int((~stops["used"]).sum())
        if rejected:
            notes.append(
                f"{rejected} of {len(stops)} candidate stops rejected by the physical checks "
                "(stops.csv says why); their samples count as moving"
            )
        if not stops["rate_used"].any():
            notes.append("no stop gave an eq. 13 rate: gyro drift is not compensated")
        if closer is not None:
            notes.append(closer.describe())
        seconds = {bit: count / self.rate_hz for bit, count in self.flagged.items()}
        notes += [
            f"{text}: {seconds[bit]:.1f} s (quality bit {bit})"
            for bit, text in self.bits.items()
            if seconds[bit]
        ]
        table = stops.reindex(columns=list(STOP_COLUMNS))
        table["heading_source"] = np.where(np.isfinite(table["heading"]), "magnetometer", "gyros")
        table["rate_model"] = "online"
        integrity = {
            "rejected_stops": rejected,
            "rejected_drift_rates": int((stops["used"] & ~stops["rate_used"]).sum()),
            "flagged_s": {text: float(seconds[bit]) for bit, text in QUALITY_BITS.items()},
            "heading_disagreement": {"max_heading_gap_deg": math.degrees(self.max_gap)},
        }
        if closer is not None:
            integrity["closing"] = closer.record() | {"closed_s": float(seconds[CLOSED])}
        return tuple(notes), table, integrity


def split_online(frame: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, NDArray]]:
    """An online frame with the baseline as ``estimates.csv``'s rows, ``baseline.csv``'s and
    the diagnostics' columns."""
    estimates = frame[list(ONLINE_COLUMNS)]
    baseline = estimates_frame(
        frame["t"],
        *(frame[name] for name in BASELINE_COLUMNS[:3]),
        *(frame[name] for name in BASELINE_COLUMNS[3:]),
        np.nan,
        np.ones(len(frame)),
    )
    diagnostics = {name: frame[name].to_numpy() for name in ("t", "rating", "moving")}
    return estimates, baseline, diagnostics


def estimate_online(
    log: SensorLog,
    settings: EstimatorSettings | None = None,
    *,
    calibration: Calibration | None = None,
    progress: Callable[[int, int, float], None] | None = None,
    closing: bool = False,
) -> Result:
    """:func:`fuzzynav.estimate` with ``mode="online"`` (``"closed"`` with ``closing``): the
    whole log through one :class:`OnlineEstimator` (in chunks of :data:`PROGRESS_SAMPLES`,
    after each of which ``progress(done, total, samples per second)`` is called; the rows do
    not depend on the chunks), then :meth:`~OnlineEstimator.finish`; started by
    :func:`start_online`."""
    from fuzzynav.estimator.result import Result, check_estimable

    settings = settings or EstimatorSettings()
    check_estimable(log, settings)
    est, start_notes, speed_note = start_online(log, settings, calibration, closing=closing)
    start, n, mag = time.perf_counter(), len(log), log.mag
    frames = []
    for a in range(0, n, PROGRESS_SAMPLES):
        b = min(n, a + PROGRESS_SAMPLES)
        frames.append(
            est.update(log.t[a:b], log.acc[a:b], log.gyr[a:b], None if mag is None else mag[a:b])
        )
        if progress is not None:
            progress(b, n, b / max(1e-9, time.perf_counter() - start))
    frame = pd.concat([*frames, est.finish()], ignore_index=True)
    summary = OnlineSummary(log.metadata.rate_hz, start_notes, speed_note)
    summary.add(frame)
    notes, stops, integrity = summary.finish(est.stops, est.closer)
    estimates, baseline, diagnostics = split_online(frame)
    return Result(
        estimates=estimates,
        baseline=baseline,
        stops=stops,
        diagnostic_columns=diagnostics,
        notes=notes,
        settings=settings,
        integrity=integrity,
        reference=log.reference,
        t0=float(log.t[0]),
    )
