"""A DGPS-like reference at 1 Hz, as the paper's carrier-phase DGPS (a few cm to dm of error)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from fuzzynav.rotations import wrap_angle
from fuzzynav.sensorlog import Place
from fuzzynav.sim.noise import gauss_markov


@dataclass(frozen=True)
class GnssModel:
    """Errors of the simulated reference receiver.

    Parameters
    ----------
    rate_hz : float
        Fix rate (Hz).
    position_white : float
        White horizontal position noise per axis, 1σ (m).
    position_drift : float
        Gauss-Markov horizontal position error per axis, 1σ (m).
    position_tau : float
        Correlation time of the drifting error (s).
    vertical_factor : float
        Vertical errors are this many times the horizontal ones.
    velocity_white : float
        White velocity noise per axis, 1σ (m/s).
    course_min_speed : float
        Below this ground speed the course is held at its last value (m/s).
    """

    rate_hz: float = 1.0
    position_white: float = 0.02
    position_drift: float = 0.05
    position_tau: float = 60.0
    vertical_factor: float = 2.0
    velocity_white: float = 0.02
    course_min_speed: float = 0.5


def hermite(
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    slope: NDArray[np.float64],
    at: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The cubic Hermite interpolant of ``y`` (n, k) with the derivative ``slope`` (n, k) at the
    increasing times ``t`` (n,), at the times ``at`` within [t[0], t[-1]]: per interval
    c₃ + c₂s + c₁s² + c₀s³ with s from the interval's start, the coefficients and the sum in
    ``scipy.interpolate.CubicHermiteSpline``'s order (its result, bit for bit, without importing
    scipy.interpolate: half a second)."""
    i = np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 2)
    dt = (t[i + 1] - t[i])[:, None]  # each interval's coefficients, for the intervals asked of
    secant = (y[i + 1] - y[i]) / dt
    bend = (slope[i] + slope[i + 1] - 2 * secant) / dt
    s = (at - t[i])[:, None]
    s2 = s * s
    quadratic = (secant - slope[i]) / dt - bend
    return y[i] + slope[i] * s + quadratic * s2 + (bend / dt) * (s2 * s)


def simulate_gnss(
    t: NDArray[np.float64],
    position_n: NDArray[np.float64],
    vel_n: NDArray[np.float64],
    yaw: NDArray[np.float64],
    place: Place,
    model: GnssModel,
    rng: np.random.Generator,
) -> pd.DataFrame:
    """Reference table (DESIGN.md's ``reference.csv``) from the truth at the IMU rate.

    Fixes are at whole multiples of ``1 / rate_hz`` within the drive; truth position and velocity
    are interpolated there (cubic Hermite with the true velocity as slope). ``speed`` is the
    ground (horizontal) speed; ``course`` is the direction of the noisy horizontal velocity, held
    below ``course_min_speed`` and, before the first motion, back-filled with the first course
    (the true heading if the vehicle never moves).

    Returns
    -------
    pandas.DataFrame
        Columns ``t lat lon north east alt speed course`` (s, deg, deg, m, m, m, m/s, rad).
    """
    import pymap3d

    period = 1.0 / model.rate_hz
    t_ref = (
        np.arange(math.ceil(t[0] / period - 1e-9), math.floor(t[-1] / period + 1e-9) + 1) * period
    )
    pos = hermite(t, position_n, vel_n, t_ref)
    vel = np.stack([np.interp(t_ref, t, vel_n[:, k]) for k in range(3)], axis=1)
    count = t_ref.size
    scale = np.array([1.0, 1.0, model.vertical_factor])
    pos_err = (
        rng.standard_normal((count, 3)) * model.position_white
        + gauss_markov(rng, count, period, model.position_drift, model.position_tau)
    ) * scale
    vel_meas = vel + rng.standard_normal((count, 3)) * model.velocity_white * scale
    ground_speed = np.hypot(vel_meas[:, 0], vel_meas[:, 1])
    course = np.arctan2(vel_meas[:, 1], vel_meas[:, 0])
    valid = ground_speed >= model.course_min_speed
    if valid.any():
        last_valid = np.maximum.accumulate(np.where(valid, np.arange(count), -1))
        course = course[np.where(last_valid >= 0, last_valid, np.flatnonzero(valid)[0])]
    else:
        course = np.full(count, np.interp(t_ref[0], t, yaw))
    measured = pos + pos_err
    lat, lon, alt = pymap3d.ned2geodetic(
        measured[:, 0], measured[:, 1], measured[:, 2], place.lat_deg, place.lon_deg, place.alt_m
    )
    return pd.DataFrame(
        {
            "t": t_ref,
            "lat": np.asarray(lat, float),
            "lon": np.asarray(lon, float),
            "north": measured[:, 0],
            "east": measured[:, 1],
            "alt": np.asarray(alt, float),
            "speed": ground_speed,
            "course": wrap_angle(course),
        }
    )
