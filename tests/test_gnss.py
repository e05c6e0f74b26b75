"""The simulated DGPS reference."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from fuzzynav.rotations import wrap_angle
from fuzzynav.sim import SimulationSettings, simulate


@pytest.fixture(scope="module")
def drive():
    return simulate("paper", SimulationSettings(seed=8))


def test_reference_is_one_hertz_on_whole_seconds(drive) -> None:
    ref = drive.log.reference
    assert np.allclose(ref["t"], np.arange(len(ref)))
    assert ref["t"].iloc[-1] <= drive.kinematics.t[-1]


def test_position_errors_are_centimetres_to_decimetres(drive) -> None:
    ref = drive.log.reference
    idx = np.searchsorted(drive.kinematics.t, ref["t"].to_numpy())
    error = ref[["north", "east"]].to_numpy() - drive.position_n[idx, :2]
    rms = np.sqrt(np.mean(error**2))
    assert 0.02 < rms < 0.2


def test_lat_lon_are_the_noisy_north_east_on_the_ellipsoid(drive) -> None:
    ref = drive.log.reference
    place = drive.scenario.place
    n, e, _ = pymap3d.geodetic2ned(
        ref["lat"], ref["lon"], ref["alt"], place.lat_deg, place.lon_deg, place.alt_m
    )
    np.testing.assert_allclose(n, ref["north"], atol=1e-4)
    np.testing.assert_allclose(e, ref["east"], atol=1e-4)


def test_speed_and_course_follow_the_truth_while_moving(drive) -> None:
    ref = drive.log.reference
    idx = np.searchsorted(drive.kinematics.t, ref["t"].to_numpy())
    speed = drive.kinematics.speed[idx]
    np.testing.assert_allclose(ref["speed"], speed, atol=0.1)
    moving = speed > 2.0
    course_error = wrap_angle(ref["course"].to_numpy() - drive.kinematics.yaw[idx])
    assert np.degrees(np.abs(course_error[moving])).max() < 2.0


def test_course_is_held_while_stopped(drive) -> None:
    ref = drive.log.reference
    slow = ref["speed"].to_numpy() < 0.5
    course = ref["course"].to_numpy()
    held = slow[1:] & slow[:-1]
    assert np.all(course[1:][held] == course[:-1][held])
    assert np.isfinite(course).all()


def test_the_hermite_interpolant_is_scipys_bit_for_bit() -> None:
    """``hermite`` (so that a simulation does not import scipy.interpolate) gives
    CubicHermiteSpline's values exactly, at random times, at the knots and at both ends, on
    uneven knots."""
    from scipy.interpolate import CubicHermiteSpline

    from fuzzynav.sim.gnss import hermite

    rng = np.random.default_rng(4)
    for _ in range(20):
        t = np.cumsum(rng.uniform(0.001, 0.05, 400))
        y, slope = rng.normal(size=(400, 3)) * 100.0, rng.normal(size=(400, 3))
        at = np.concatenate([rng.uniform(t[0], t[-1], 500), t, [t[0], t[-1]]])
        expected = CubicHermiteSpline(t, y, slope, axis=0)(at)
        np.testing.assert_array_equal(hermite(t, y, slope, at), expected)
