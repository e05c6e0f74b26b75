"""The one in-memory type for a recorded or simulated drive: :class:`SensorLog`."""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS
from fuzzynav.errors import LogFormatError
from fuzzynav.runs import nominal_rate
from fuzzynav.validation import (
    DEFAULT_MAX_GAP_PERIODS,
    Origin,
    require_overlap,
    screen_spikes,
    validate_imu_frame,
    validate_reference_frame,
    validate_speed_frame,
)

#: ``C_bs`` of a sensor whose axes already are the body axes.
IDENTITY_MOUNTING = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Place:
    """Where a drive happened: geodetic latitude and longitude (deg, WGS84), altitude (m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


@dataclass(frozen=True)
class SensorRanges:
    """The largest magnitude a sensor axis can report: beyond it a sample is a spike.

    Parameters
    ----------
    acc : float
        Accelerometer full scale (m/s²); default 16 g, the widest common MEMS range.
    gyr : float
        Gyro full scale (rad/s); default 2000 °/s.
    mag : float
        Magnetometer full scale (µT); default 5000 µT.
    """

    acc: float = 16.0 * 9.80665
    gyr: float = 2000.0 * np.pi / 180.0
    mag: float = 5000.0


@dataclass(frozen=True)
class InputChecks:
    """What reading a log checks beyond the tables' form: the input options every command shares.

    Parameters
    ----------
    max_gap_periods : float or None
        Largest time step allowed, in median sample periods (None: any).
    magnetometer : bool
        False leaves the magnetometer out before it is checked (``--no-mag``).
    ranges : SensorRanges
        Each sensor's full scale (``--acc-range``, ``--gyr-range``).
    bridge_spikes : bool
        Replace isolated samples beyond ``ranges`` (at most ``MAX_SPIKE_SAMPLES`` in a row) by
        interpolating their neighbours, and say so, instead of refusing the log.
    """

    max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS
    magnetometer: bool = True
    ranges: SensorRanges = SensorRanges()
    bridge_spikes: bool = False


@dataclass(frozen=True)
class LogMetadata:
    """What is known about a drive besides its samples.

    Parameters
    ----------
    rate_hz : float
        Nominal IMU rate (Hz): the inverse of the median sample period.
    source : str
        Where the samples came from (file path, ``"simulator: paper"``, ...).
    units : dict
        The units the source used before conversion to SI at the edge, e.g.
        ``{"acc": "g", "gyr": "rad/s", "mag": "uT"}``.
    mounting : tuple of tuples
        ``C_bs``, the rotation from sensor axes to body FRD already applied to the samples.
    place : Place or None
        Where the drive was, when known (needed for the World Magnetic Model).
    date : datetime.date or None
        When the drive was, when known.
    description : str
        Free text.
    """

    rate_hz: float
    source: str = ""
    units: dict[str, str] = field(
        default_factory=lambda: {"acc": "m/s^2", "gyr": "rad/s", "mag": "uT"}
    )
    mounting: tuple[tuple[float, float, float], ...] = IDENTITY_MOUNTING
    place: Place | None = None
    date: _dt.date | None = None
    description: str = ""


@dataclass(frozen=True, eq=False)
class SensorLog:
    """A drive: the IMU table, an optional GNSS reference and metadata.

    ``imu`` holds DESIGN.md's canonical columns ``t acc_x acc_y acc_z gyr_x gyr_y gyr_z`` and,
    optionally, ``mag_x mag_y mag_z`` (s, m/s², rad/s, µT); ``reference`` holds ``t`` and
    ``lat lon`` and/or ``north east`` and optionally ``alt speed course`` (s, deg, m, m/s, rad);
    ``speed_reference`` (optional) holds ``t speed`` (s, m/s) from a better speed source than the
    GNSS, such as a vehicle's CAN bus, used for stops and speed in evaluation; ``odometry``
    (optional) holds ``t north east`` (s, m) of a track the vehicle measured itself (wheel
    odometry) in its own frame, which need not point north: the report rotates it onto the
    reference.
    Build it with :meth:`from_frames` or :meth:`from_arrays`, or read files with
    :func:`fuzzynav.read_log`: those validate the tables (the constructor itself does not).
    """

    imu: pd.DataFrame
    metadata: LogMetadata
    reference: pd.DataFrame | None = None
    speed_reference: pd.DataFrame | None = None
    odometry: pd.DataFrame | None = None

    @classmethod
    def from_frames(
        cls,
        imu: pd.DataFrame,
        *,
        reference: pd.DataFrame | None = None,
        metadata: LogMetadata | None = None,
        origin: Origin | None = None,
        reference_origin: Origin | None = None,
        speed_reference: pd.DataFrame | None = None,
        speed_origin: Origin | None = None,
        max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS,
        check_units: bool = True,
        magnetometer: bool = True,
        checks: InputChecks | None = None,
    ) -> SensorLog:
        """Validate canonical tables and wrap them; ``metadata.rate_hz`` is taken from the data.

        ``magnetometer=False`` leaves the magnetometer columns out before they are checked (a
        dead or unwanted sensor: ``--no-mag``). ``checks``, when given, replaces
        ``max_gap_periods`` and ``magnetometer`` and adds the sensors' ranges (spikes refused, or
        bridged and described in ``metadata.description``).
        """
        checks = checks or InputChecks(max_gap_periods=max_gap_periods, magnetometer=magnetometer)
        origin = origin or Origin("SensorLog.imu")
        if not checks.magnetometer:
            imu = imu.drop(columns=[c for c in MAG_COLUMNS if c in imu.columns])
        imu = validate_imu_frame(
            imu, origin, max_gap_periods=checks.max_gap_periods, check_units=check_units
        )  # units first: a file in nT or deg/s is not a file of spikes
        imu, bridged = screen_spikes(imu, origin, checks.ranges, bridge=checks.bridge_spikes)
        t = imu["t"].to_numpy()
        if reference is not None:
            reference_origin = reference_origin or Origin("SensorLog.reference")
            reference = validate_reference_frame(reference, reference_origin)
            require_overlap(reference["t"].to_numpy(), t, reference_origin)
        if speed_reference is not None:
            speed_origin = speed_origin or Origin("SensorLog.speed_reference")
            speed_reference = validate_speed_frame(speed_reference, speed_origin)
            require_overlap(speed_reference["t"].to_numpy(), t, speed_origin)
        rate = nominal_rate(imu["t"].to_numpy())
        metadata = replace(metadata or LogMetadata(rate_hz=rate), rate_hz=rate)
        if bridged:
            text = "; ".join(filter(None, [metadata.description, bridged]))
            metadata = replace(metadata, description=text)
        return cls(imu=imu, metadata=metadata, reference=reference, speed_reference=speed_reference)

    @classmethod
    def from_arrays(
        cls,
        t: ArrayLike,
        acc: ArrayLike,
        gyr: ArrayLike,
        mag: ArrayLike | None = None,
        *,
        reference: pd.DataFrame | None = None,
        metadata: LogMetadata | None = None,
        max_gap_periods: float | None = DEFAULT_MAX_GAP_PERIODS,
        check_units: bool = True,
    ) -> SensorLog:
        """Build a log from arrays in SI units: ``t`` (n,), ``acc``/``gyr``/``mag`` (n, 3)."""
        columns = {"t": np.asarray(t, float)}
        groups = [(ACC_COLUMNS, acc), (GYR_COLUMNS, gyr)]
        if mag is not None:
            groups.append((MAG_COLUMNS, mag))
        for names, values in groups:
            values = np.asarray(values, float).reshape(-1, 3)
            columns.update({name: values[:, i] for i, name in enumerate(names)})
        return cls.from_frames(
            pd.DataFrame(columns),
            reference=reference,
            metadata=metadata,
            max_gap_periods=max_gap_periods,
            check_units=check_units,
        )

    @property
    def t(self) -> NDArray[np.float64]:
        """Sample times (s)."""
        return self.imu["t"].to_numpy()

    @property
    def acc(self) -> NDArray[np.float64]:
        """Specific force f_b (m/s²), shape (n, 3)."""
        return self.imu[list(ACC_COLUMNS)].to_numpy()

    @property
    def gyr(self) -> NDArray[np.float64]:
        """Body rate ω_b (rad/s), shape (n, 3)."""
        return self.imu[list(GYR_COLUMNS)].to_numpy()

    @property
    def has_magnetometer(self) -> bool:
        """Whether the log has the three magnetometer columns."""
        return all(c in self.imu.columns for c in MAG_COLUMNS)

    @property
    def mag(self) -> NDArray[np.float64] | None:
        """Magnetic field (µT), shape (n, 3), or ``None`` without a magnetometer."""
        return self.imu[list(MAG_COLUMNS)].to_numpy() if self.has_magnetometer else None

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        t = self.t
        return float(t[-1] - t[0])

    def noted(self, text: str) -> SensorLog:
        """A copy with ``text`` appended to ``metadata.description`` (what a reader did)."""
        description = "; ".join(filter(None, [self.metadata.description, text]))
        return replace(self, metadata=replace(self.metadata, description=description))

    def between(self, start: float, end: float) -> SensorLog:
        """The samples from ``start`` to ``end`` seconds after the first one (``--trim``), with
        the reference tables cut to the same span."""
        t0 = float(self.t[0])
        keep = (self.imu["t"] >= t0 + start) & (self.imu["t"] <= t0 + end)
        if keep.sum() < 2:
            raise LogFormatError(
                f"{self.metadata.source or 'log'}: --trim {start:g}:{end:g} keeps "
                f"{int(keep.sum())} samples of a {self.duration:.1f}-s log"
            )
        lo, hi = t0 + start, t0 + end

        def cut(frame: pd.DataFrame | None) -> pd.DataFrame | None:
            if frame is None:
                return None
            inside = frame[(frame["t"] >= lo) & (frame["t"] <= hi)].reset_index(drop=True)
            return inside if len(inside) else None

        return replace(
            self,
            imu=self.imu[keep].reset_index(drop=True),
            reference=cut(self.reference),
            speed_reference=cut(self.speed_reference),
            odometry=cut(self.odometry),
        )

    def __len__(self) -> int:
        return len(self.imu)

    def __repr__(self) -> str:
        mag = "with magnetometer" if self.has_magnetometer else "no magnetometer"
        ref = (
            f"{len(self.reference)} reference fixes"
            if self.reference is not None
            else "no reference"
        )
        return (
            f"SensorLog({len(self)} samples, {self.duration:.1f} s at "
            f"{self.metadata.rate_hz:.4g} Hz, "
            f"{mag}, {ref}, source={self.metadata.source!r})"
        )
