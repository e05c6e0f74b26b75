"""What an estimate is, whichever way it was made (smoothed or online): :class:`Result`, the
``stops.csv`` columns, what a log must be to be estimated, and the estimate placed on the Earth."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import pandas as pd
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.settings import EstimatorSettings
from fuzzynav.sensorlog import SensorLog

#: ``stops.csv``: every candidate stop, confirmed or rejected (s, rad, rad/s, µT).
STOP_COLUMNS = (
    "t_start",
    "t_end",
    "duration",
    "rejected_because",
    "used",
    "rate_used",
    "roll",
    "pitch",
    "heading",
    "magnetic_heading",
    "field_uT",
    "field_std_uT",
    "roll_rate_error",
    "pitch_rate_error",
    "yaw_rate_error",
    "yaw_rate_sigma",
    "rate_model",
    "yaw_rate_applied",
    "heading_source",
)


@dataclass(frozen=True, eq=False)
class Result:
    """What :func:`estimate` returns.

    Attributes
    ----------
    estimates : pandas.DataFrame
        DESIGN.md's ``estimates.csv``: ``t roll pitch yaw speed north east rating moving``
        (s, rad, rad, rad, m/s, m, m, 1, 0/1), one row per IMU sample.
    baseline : pandas.DataFrame
        The gyro-only ("no aid") solution, same columns (``rating`` NaN, ``moving`` 1).
    stops : pandas.DataFrame
        One row per detected stop: times, static tilt and heading, field, error rates, notes.
    diagnostics : pandas.DataFrame
        Per sample: t (s), AJx/AJy/AJz (m/s²), forward jerk (m/s³), each rule's firing strength, the
        Stop/Uncertainty/Move strengths, the Table 2 rule that decided, turning. Built on first
        access from ``diagnostic_columns``.
    notes : tuple of str
        Limitations and choices a user should know (initial heading source, magnetometer state...).
    settings : EstimatorSettings
    integrity : dict
        What the integrity checks found: rejected stops and drift rates, seconds flagged per
        ``quality`` bit, the fused vs gyro-only heading disagreement (:mod:`.integrity`).
    reference : pandas.DataFrame or None
        The log's reference, which places the track on the Earth (:attr:`placed`).
    t0 : float
        The first sample's time (s).
    """

    estimates: pd.DataFrame
    baseline: pd.DataFrame
    stops: pd.DataFrame
    diagnostic_columns: dict[str, NDArray]
    notes: tuple[str, ...]
    settings: EstimatorSettings
    integrity: dict = field(default_factory=dict)
    reference: pd.DataFrame | None = None
    t0: float = 0.0

    @functools.cached_property
    def placed(self) -> pd.DataFrame:
        """``estimates`` with the attitude quaternion and, when the reference is geodetic, the
        track's latitude and longitude: what ``estimates.csv`` holds (:func:`with_placement`)."""
        return with_placement(self.estimates, self.reference, self.t0)

    @functools.cached_property
    def diagnostics(self) -> pd.DataFrame:
        """Per-sample diagnostics as a table (see the class docstring)."""
        return pd.DataFrame(self.diagnostic_columns)


def check_estimable(log: SensorLog, settings: EstimatorSettings | None = None) -> None:
    """What the estimator needs of a log beyond a valid table (``fuzzynav check`` runs it too).

    Raises
    ------
    FuzzynavError
        A log too slow (below ``min_rate_hz``) or shorter than the accumulation window.
    """
    settings = settings or EstimatorSettings()
    rate = log.metadata.rate_hz
    source = log.metadata.source or "log"
    if rate < settings.min_rate_hz:
        raise FuzzynavError(
            f"{source}: {rate:.3g} Hz is below {settings.min_rate_hz:g} Hz; vehicle jerk (the "
            f"fuzzy system's input) is not observable at this rate; record faster"
        )
    window_s = settings.features.window_length(rate) / rate
    if log.duration < window_s:
        raise FuzzynavError(
            f"{source}: the log lasts {log.duration:.2f} s, shorter than the {window_s:g} s "
            f"accumulation window (features.window_s)"
        )


def with_placement(
    solution: pd.DataFrame, reference: pd.DataFrame | None, t0: float
) -> pd.DataFrame:
    """``solution`` with the attitude quaternion ``qw qx qy qz`` (body to NED) and, when the
    ``reference`` has latitude and longitude, the track's ``lat lon`` (deg, WGS84), the track's
    start (its first sample, at ``t0``) placed where the reference is then."""
    from fuzzynav.geodesy import geodetic_track, has_geodetic_origin
    from fuzzynav.rotations import quaternion_from_euler

    out = solution.copy()
    q = quaternion_from_euler(out["roll"], out["pitch"], out["yaw"])
    for k, name in enumerate(("qw", "qx", "qy", "qz")):
        out[name] = q[:, k]
    if has_geodetic_origin(reference):
        lat, lon = geodetic_track(reference, t0, out["north"].to_numpy(), out["east"].to_numpy())
        out["lat"], out["lon"] = lat, lon
    return out
