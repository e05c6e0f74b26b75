"""The online estimate closed on the stops it arrives at, one segment at a time (mode "closed").

:class:`StopCloser` takes the rows :class:`~fuzzynav.estimator.online.OnlineEstimator` gives out
and holds those of a moving segment until the next accepted stop. There the stop reveals the
segment's errors (the batch's closures, :mod:`.smoothing`): the gyro heading against the stop's
heading, the gyro pitch against the stop's accelerometer pitch (eq. 4-5), and eq. 7's speed
against zero. They are spread back over the segment as the batch spreads them:

* heading, by the Brownian bridge δψ·τ/T; its 1σ becomes the bridge's, the online σ_f (grown
  since the stop the segment left) combined with the σ the drift would add back from the
  arrival, σ_f²(T) − σ_f²(τ) + σ_a² (:func:`_bridged_sigma`);
* roll and pitch through a turn of a full circle or more: the part of their error that turns
  with the vehicle, fitted to the accelerometers over that turn and removed
  (:func:`.integrity.level_in_circles`). A tilt error fixed in the navigation frame swings the
  pitch as the vehicle circles, which the closure's random walk would misread (robustness
  matrix, mt9: garage/van pitch 2.27° closed without it, 1.44° with it; online 1.70°);
* the speed it arrived with: the stop's first :data:`ARRIVAL_S` are held too, and the braking
  they still hold is the speed at the stop's onset, should the online pass have declared it
  before the vehicle was still (:func:`_arrival_speed`);
* pitch and speed, by :func:`.smoothing.close_pitch_and_speed_on_stops` on eq. 7 integrated
  afresh from the specific force, unclamped, aimed at that speed, part by part on the turns in
  place inside (:func:`.speedaid.spin_rests`, a skid-steer vehicle); the speed then clamped as
  eq. 7 is;
* the track (eq. 8-9), integrated again from the segment's first row through the stop's first
  rows, which brake from the arrival speed to rest. What this moves the track by is carried to
  every later row.

The roll elsewhere, the baseline and the stop rows are given out as the online pass made them
(their positions moved with the track, the speed of the rows still braking). A segment that
lasts longer than ``online.closing_hold_s`` is given out as the online pass made it, unclosed,
as is the log's last segment if no stop ends it. Memory: the rows of one segment, at most
``closing_hold_s`` of them, and :data:`ARRIVAL_S` of its stop (at 100 Hz and the default hour,
360,000 rows of 17 columns with 6 of force and rates: 66 MB).

What the batch's ``"smoothed"`` adds and this does not: drift rates interpolated between the
stops that bracket a segment, the interpolated roll and the joint tilt through turns, the
levelling on average where no stop gave a rate, the magnetometer's trend, and the turns' speed
fixes and speed-trend levelling where no stop ends a segment (docs/estimator.md, "Closed").
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.estimator.deadreckoning import _clamped_cumsum, track
from fuzzynav.estimator.integrity import (
    CIRCLE_LEVELLED,
    SPEED_AT_ZERO,
    SPEED_LIMITED,
    SPEED_UNAIDED,
    TURN_SPEED,
    level_in_circles,
)
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.estimator.smoothing import (
    CLAMP_SHARE,
    MISS_TOLERANCE,
    clamp_breaks,
    close_pitch_and_speed_on_stops,
)
from fuzzynav.estimator.speedaid import spin_rests

#: Rows of the online table, column by column (the closer works on them, not on DataFrames:
#: pandas' slicing and column assignment were most of its time in 100-sample chunks).
Rows = dict[str, NDArray]

#: ``quality`` bit of a row whose heading, pitch and speed were closed on the stop it arrived at.
CLOSED = 2048
#: What the closure makes of the online speed's bits: eq. 7 is closed on a stop, so it is
#: neither unaided nor corrected by the turns' fixes; the clamp and the limit are set afresh.
_SPEED_BITS = SPEED_AT_ZERO | SPEED_LIMITED | SPEED_UNAIDED | TURN_SPEED
#: Eq. 7's gravity is |f| averaged over this much (s) of the stop a segment leaves, its end.
REST_S = 2.0
#: A segment is closed once this much (s) of the stop it reached has come (or all of a shorter
#: stop): the braking those rows still hold is the speed the segment arrived with. Of 3,142
#: online stop onsets in the robustness matrix (seeds 1-10), 126 came while the truth still
#: moved at 0.3 m/s or more: up to 4.1 m/s, and up to 2.8 s (median 0.7 s) before it stopped.
#: The online pass now waits for a steady braking to end (none of 3,140); this stays for a
#: braking it cannot see.
ARRIVAL_S = 5.0


class StopCloser:
    """Close each moving segment of an online estimate on the accepted stop it arrives at.

    Parameters
    ----------
    settings : EstimatorSettings
        ``online.closing_hold_s`` (s): the longest segment held for its closure;
        ``dead_reckoning.non_negative_speed`` and ``integrity.max_speed`` as eq. 7 has them;
        ``attitude.heading_closure``, ``attitude.circle_levelling`` and
        ``attitude.pitch_speed_closure`` choose the steps; ``attitude.turn_rate_threshold``
        (rad/s) marks a turn.
    rate_hz : float
        The log's rate (Hz).
    level_pitch, level_roll : float
        The calibration's level tilt (rad), which the online rows have taken off: eq. 7 and the
        levelling need the tilt in the accelerometer's frame.

    Feed :meth:`push` the rows (column by column) the online pass gives out at every call, with
    the specific force and rates of the samples fed to it in that call, and :meth:`finish` the
    last; the rows they return are final. :class:`~fuzzynav.estimator.online.OnlineEstimator`
    with ``closing=True`` does this.
    """

    def __init__(
        self,
        settings: EstimatorSettings,
        rate_hz: float,
        level_pitch: float = 0.0,
        level_roll: float = 0.0,
    ):
        self.settings = settings
        self.hold_rows = max(1, round(settings.online.closing_hold_s * rate_hz))
        self.level_pitch = float(level_pitch)
        self.level_roll = float(level_roll)
        self.rate_hz = rate_hz
        self.closed = 0  #: segments closed on a stop
        self.spins = 0  #: turns in place a segment was also closed on (a skid-steer vehicle)
        self.refused = 0  #: segments whose pitch and speed closure missed the arrival speed
        self.released = 0  #: segments given out unclosed: longer than closing_hold_s
        self.open_end = False  #: the log's last segment, which no stop ends, given out unclosed
        self._waiting = np.empty((0, 6))  # force and rates of the samples fed, not given out
        self._held: list[Rows] = []
        self._held_imu: list[NDArray[np.float64]] = []
        self._held_rows = 0
        # the row given out before the held segment, with its force and rates
        self._origin: tuple[dict[str, float], NDArray[np.float64]] | None = None
        self._offset = np.zeros(2)  # north, east (m) the closures moved the track by
        self._open = False  # the current segment was given out unclosed
        self._was_moving = True  # the last row taken was moving (or none was taken)
        self._rest_rows = max(1, round(REST_S * rate_hz))
        self._rest = np.empty(0)  # |f| over the last stop's last REST_S (m/s²)
        self._arrival_rows = max(1, round(ARRIVAL_S * rate_hz))
        self._arriving: list[Rows] = []  # the first rows of the stop a segment reached
        self._arriving_imu: list[NDArray[np.float64]] = []

    def push(self, rows: Rows, acc: NDArray[np.float64], gyr: NDArray[np.float64]) -> Rows:
        """Take the online ``rows`` (column by column) and the specific force (m/s², (n, 3))
        and body rates (rad/s, (n, 3)) of the samples fed since the last call; return the rows
        now final."""
        self._waiting = np.concatenate([self._waiting, np.column_stack([acc, gyr])])
        n = _size(rows)
        mine, self._waiting = self._waiting[:n], self._waiting[n:]
        moving = rows["moving"] != 0
        bounds = [0, *(np.flatnonzero(np.diff(moving)) + 1), n] if n else []
        out: list[Rows] = [_part(rows, 0, 0)]
        for a, b in itertools.pairwise(bounds):
            part, part_imu = _part(rows, a, b), mine[a:b]
            if moving[a]:
                out += self._moving(part, part_imu)
            else:
                out += self._stopped(part, part_imu)
        return _joined(out)

    def record(self) -> dict[str, int | bool]:
        """What was closed, for the integrity record (``metrics.json``)."""
        return {
            "segments_closed": self.closed,
            "turns_in_place": self.spins,
            "pitch_and_speed_kept_online": self.refused,
            "segments_unclosed_longer_than_hold": self.released,
            "last_segment_unclosed": self.open_end,
        }

    def describe(self) -> str:
        """What was closed, as a note."""
        text = (
            f"{self.closed} moving segment(s) closed on the stop they arrived at (quality bit "
            f"{CLOSED})"
        )
        if self.spins:
            text += f", also on {self.spins} turns in place (a skid-steer vehicle spinning)"
        if self.refused:
            text += (
                f"; the pitch and speed of {self.refused} of them kept as online (closed, eq. 7 "
                f"sat at 0 for more than {CLAMP_SHARE:.0%} of it and missed the arrival's speed by "
                f"more than {MISS_TOLERANCE:g} m/s)"
            )
        if self.released:
            hold = self.settings.online.closing_hold_s
            text += f"; {self.released} longer than {hold:g} s given out unclosed"
        if self.open_end:
            text += "; the last, which no stop ends, given out unclosed"
        return text

    def finish(self, last: Rows) -> Rows:
        """``last`` (the rows of the last :meth:`push`) and the rows still held: a stop's first
        rows with the segment they close; a last segment no stop ends, given out unclosed."""
        out = [last, *(self._arrive() if self._arriving else [])]
        if self._held:
            self.open_end = True
            out.append(self._shifted(self._take_held()[0]))
        return _joined(out)

    def _moving(self, part: Rows, imu: NDArray[np.float64]) -> list[Rows]:
        out = self._arrive() if self._arriving else []  # a stop shorter than ARRIVAL_S
        self._was_moving = True
        if self._open:
            return [*out, self._shifted(part)]
        self._held.append(part)
        self._held_imu.append(imu)
        self._held_rows += _size(part)
        if self._held_rows <= self.hold_rows:
            return out
        self._open = True
        self.released += 1
        return [*out, self._shifted(self._take_held()[0])]

    def _stopped(self, part: Rows, imu: NDArray[np.float64]) -> list[Rows]:
        if not self._held:
            return self._stop_rows(part, imu)
        room = self._arrival_rows - sum(_size(rows) for rows in self._arriving)
        size = _size(part)
        self._arriving.append(_part(part, 0, room))  # the segment waits for ARRIVAL_S of it
        self._arriving_imu.append(imu[:room])
        if size < room:
            return []
        out = self._arrive()
        if size > room:
            out += self._stop_rows(_part(part, room, size), imu[room:])
        return out

    def _arrive(self) -> list[Rows]:
        """The held segment closed on the stop whose first rows are held, and those rows."""
        stop = _joined(self._arriving)
        imu = np.concatenate(self._arriving_imu)
        self._arriving, self._arriving_imu = [], []
        closed, stop = self._close(stop, imu)
        return [closed, *self._stop_rows(stop, imu, placed=True)]

    def _stop_rows(self, part: Rows, imu: NDArray[np.float64], placed: bool = False) -> list[Rows]:
        """A stop's rows given out, moved with the track (unless ``placed`` on it already); its
        rest force kept."""
        self._open = False
        stop = part if placed else self._shifted(part)
        magnitude = np.linalg.norm(imu[:, :3], axis=1)
        before = self._rest[:0] if self._was_moving else self._rest  # a new stop, or more of it
        self._was_moving = False
        self._rest = np.concatenate([before, magnitude])[-self._rest_rows :]
        self._origin = (_row(stop, -1), imu[-1])
        return [stop]

    def _take_held(self) -> tuple[Rows, NDArray[np.float64]]:
        """The held rows and their force and rates, no longer held."""
        rows, imu = _joined(self._held), np.concatenate(self._held_imu)
        self._held, self._held_imu, self._held_rows = [], [], 0
        return rows, imu

    def _shifted(self, part: Rows) -> Rows:
        """``part`` with the track moved by what the closures so far moved it."""
        if not self._offset.any():
            return part
        return part | {
            "north": part["north"] + self._offset[0],
            "east": part["east"] + self._offset[1],
        }

    def _close(self, stop: Rows, stop_imu: NDArray[np.float64]) -> tuple[Rows, Rows]:
        """The held segment closed on the stop whose first rows are ``stop`` (``stop_imu``:
        their specific force and rates), and those rows placed on the closed track; where the
        vehicle still had a speed at the onset, it brakes to rest through them."""
        arrival, arrival_imu = _row(stop, 0), stop_imu[0]
        segment, imu = self._take_held()
        if self._origin is None:  # the log starts moving: from its first row
            origin, first, body = _row(segment, 0), 0, _part(segment, 1, _size(segment))
            n0, e0 = origin["north"] + self._offset[0], origin["east"] + self._offset[1]
        else:
            (origin, origin_imu), first, body = self._origin, 1, segment
            imu = np.concatenate([origin_imu[None, :], imu])
            n0, e0 = origin["north"], origin["east"]  # given out already, shifted
        t, roll, pitch, yaw, speed = (
            np.concatenate([[origin[name]], body[name]])
            for name in ("t", "roll", "pitch", "yaw", "speed")
        )
        roll, pitch, yaw = roll + self.level_roll, pitch + self.level_pitch, np.unwrap(yaw)
        tau = t - t[0]
        duration = float(tau[-1])
        if duration <= 0.0:
            return self._shifted(segment), self._shifted(stop)
        self.closed += 1
        settings = self.settings
        attitude = settings.attitude
        rows = slice(first, None)  # the segment's rows among t's
        quality = segment["quality"] | CLOSED
        sigma = segment["heading_sigma"]
        gravity = self._gravity(arrival_imu)
        if attitude.heading_closure:
            mismatch = math.remainder(yaw[-1] - float(arrival["yaw"]), 2.0 * math.pi)
            yaw = yaw - mismatch * tau / duration
            sigma = _bridged_sigma(sigma, float(arrival["heading_sigma"]))
        if attitude.circle_levelling:
            levelled, done = level_in_circles(
                t,
                imu[:, :3],
                imu[:, 3:],
                np.column_stack([roll, pitch, yaw]),
                gravity,
                2.0 * math.pi,
                attitude.turn_rate_threshold,
                self.rate_hz,
            )
            if done:
                changed = (levelled[:, 0] != roll) | (levelled[:, 1] != pitch)
                roll, pitch = levelled[:, 0], levelled[:, 1].copy()
                quality |= np.where(changed[rows], CIRCLE_LEVELLED, 0)
        if attitude.pitch_speed_closure:
            closure = self._pitch_and_speed(
                t, pitch, speed, imu, first, arrival, stop, stop_imu, gravity
            )
            if closure is None:
                self.refused += 1
            else:
                pitch, speed, stop = closure
                quality &= ~_SPEED_BITS
                quality |= np.where(speed[rows] <= 0.0, SPEED_AT_ZERO, 0)
                quality |= np.where(speed[rows] >= settings.integrity.max_speed, SPEED_LIMITED, 0)
        through = np.concatenate([t, stop["t"]])  # the segment, the stop's first rows
        north, east = track(  # eq. 8-9 from the first row's position, as the online pass
            through,
            np.concatenate([speed, stop["speed"]]),
            np.concatenate([pitch, stop["pitch"] + self.level_pitch]),
            np.unwrap(np.concatenate([yaw, stop["yaw"]])),
        )
        north, east = north + n0, east + e0
        self._offset = np.array([north[-1] - stop["north"][-1], east[-1] - stop["east"][-1]])
        closed = segment | {
            "roll": roll[rows] - self.level_roll,
            "pitch": pitch[rows] - self.level_pitch,
            "yaw": np.remainder(yaw[rows] + np.pi, 2.0 * np.pi) - np.pi,
            "speed": speed[rows],
            "north": north[first : t.size],
            "east": east[first : t.size],
            "quality": quality.astype(np.int16),
            "heading_sigma": sigma,
        }
        return closed, stop | {"north": north[t.size :], "east": east[t.size :]}

    def _pitch_and_speed(
        self,
        t: NDArray[np.float64],
        pitch: NDArray[np.float64],
        speed: NDArray[np.float64],
        imu: NDArray[np.float64],
        first: int,
        arrival: dict[str, float],
        stop: Rows,
        stop_imu: NDArray[np.float64],
        gravity: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], Rows] | None:
        """The segment's pitch and speed closed on the stop, and the stop's first rows braked
        to rest from the arrival speed; None where the clamped speed so closed misses the
        arrival speed with much of the segment at the clamp (:func:`.smoothing.clamp_breaks`)."""
        fx, v0 = imu[:, 0], float(speed[0])
        last = t.size - 1
        arrival_pitch = float(arrival["pitch"]) + self.level_pitch
        stop_accel = np.concatenate([[fx[-1]], stop_imu[:, 0]]) - gravity * math.sin(arrival_pitch)
        still = _arrival_speed(np.concatenate([[t[-1]], stop["t"]]), stop_accel)
        spins = spin_rests(
            t, imu[:, :3], imu[:, 3:], np.arange(t.size) >= first, self.settings.speed_aid,
            self.rate_hz,
        )  # fmt: skip
        # eq. 7 aimed at the arrival's speed from the last rest inside (a turn in place) on
        aim = still * (np.arange(t.size) > max(spins, default=0))

        def unclamped(p: NDArray[np.float64]) -> NDArray[np.float64]:
            return v0 + cumulative_trapezoid(fx - gravity * np.sin(p), t) - aim

        closed = pitch.copy()
        close_pitch_and_speed_on_stops(
            t, closed, [(first, last)], {last + 1: arrival_pitch}, unclamped,
            np.full(t.size, gravity), anchors=spins,
        )  # fmt: skip
        speed = self._clamped(fx - gravity * np.sin(closed), t, v0)
        if clamp_breaks(speed[first:], still):
            return None
        self.spins += len(spins)
        return closed, speed, _braked(stop, stop_accel, t[-1], still)

    def _gravity(self, arrival_imu: NDArray[np.float64]) -> float:
        """|f| at rest (m/s²): its mean over the last :data:`REST_S` of the stop the segment
        left (the same numbers whatever the chunking), else the arrival's."""
        if self._rest.size:
            return float(self._rest.mean())
        return float(np.linalg.norm(arrival_imu[:3]))

    def _clamped(
        self, accel: NDArray[np.float64], t: NDArray[np.float64], v0: float
    ) -> NDArray[np.float64]:
        """Eq. 7 from ``v0`` (m/s) on the forward acceleration ``accel`` (m/s²), clamped at 0
        as it integrates if the settings say so, at most ``integrity.max_speed``."""
        increments = 0.5 * (accel[1:] + accel[:-1]) * np.diff(t)
        if self.settings.dead_reckoning.non_negative_speed:
            speed = np.concatenate([[v0], _clamped_cumsum(increments, max(v0, 0.0))])
        else:
            speed = v0 + np.concatenate([[0.0], np.cumsum(increments)])
        return np.minimum(speed, self.settings.integrity.max_speed)


def _arrival_speed(t: NDArray[np.float64], accel: NDArray[np.float64]) -> float:
    """The speed (m/s) a vehicle still had at a stop's onset ``t[0]`` (s), from the forward
    acceleration ``accel`` (m/s², f_x − g sin θ at the stop's pitch) over the stop's first rows:
    the braking they still hold. A stop's onset can come before the vehicle is still (creep,
    sedan, tactical, seed 6, before the online pass waited for a steady braking to end:
    2.75 m/s, 3.0 s before; this read 2.80 m/s); the closure then aims eq. 7 at this speed,
    not at zero. At least 0."""
    return max(0.0, -float(cumulative_trapezoid(accel, t)[-1]))


def _braked(stop: Rows, accel: NDArray[np.float64], t0: float, v0: float) -> Rows:
    """A stop's first rows with the speed (m/s) that a vehicle arriving with ``v0`` at ``t0``
    (s), the segment's end (:func:`_arrival_speed`), keeps through them on the forward
    acceleration ``accel`` (m/s², at ``t0`` and at each row) until it first reaches rest, 0
    from there; the rows still moving are marked closed. Unchanged if it arrived at rest."""
    if v0 <= 0.0:
        return stop
    t = np.concatenate([[t0], stop["t"]])
    speed = v0 + cumulative_trapezoid(accel, t)[1:]
    rolling = np.cumprod(speed > 0.0).astype(bool)
    quality = (stop["quality"] | np.where(rolling, CLOSED, 0)).astype(np.int16)
    return stop | {"speed": np.where(rolling, speed, 0.0), "quality": quality}


def _part(rows: Rows, a: int, b: int) -> Rows:
    return {name: column[a:b] for name, column in rows.items()}


def _joined(parts: list[Rows]) -> Rows:
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def _size(rows: Rows) -> int:
    return len(rows["t"])


def _row(rows: Rows, k: int) -> dict[str, float]:
    return {name: column[k] for name, column in rows.items()}


def _bridged_sigma(sigma: NDArray[np.float64], arrival: float) -> NDArray[np.float64]:
    """The heading's 1σ (rad) once it is closed on a stop's heading: σ_f (the online σ, grown
    since the heading was last set) and the σ the arrival's drift would add back from the stop,
    σ_f²(T) − σ_f²(τ), combined. Unchanged where the arrival did not set the heading anew (its
    σ is not below the segment's last) or σ is not known."""
    end = sigma[-1]
    if not (math.isfinite(arrival) and math.isfinite(end)) or arrival >= end:
        return sigma
    forward = sigma**2
    backward = end**2 - forward + arrival**2
    with np.errstate(invalid="ignore", divide="ignore"):
        combined = np.sqrt(forward * backward / (forward + backward))
    return np.where(forward + backward > 0.0, combined, sigma)
