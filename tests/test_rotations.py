"""Rotation helpers against hand-computed values and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.rotations import (
    body_rates_from_euler_rates,
    dcm_from_euler,
    euler_from_dcm,
    wrap_angle,
)


def test_yaw_of_ninety_degrees_turns_forward_to_east() -> None:
    c = dcm_from_euler(0.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(c @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


def test_positive_pitch_raises_the_nose_and_positive_roll_lowers_the_right_side() -> None:
    np.testing.assert_allclose(
        dcm_from_euler(0.0, 0.1, 0.0) @ [1, 0, 0], [np.cos(0.1), 0, -np.sin(0.1)]
    )
    np.testing.assert_allclose(
        dcm_from_euler(0.1, 0.0, 0.0) @ [0, 1, 0], [0, np.cos(0.1), np.sin(0.1)]
    )


def test_euler_round_trip_and_orthonormality() -> None:
    rng = np.random.default_rng(0)
    roll, pitch, yaw = rng.uniform(-3, 3, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3, 3, 200)
    c = dcm_from_euler(roll, pitch, yaw)
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", c, c), np.broadcast_to(np.eye(3), c.shape), atol=1e-12
    )
    r, p, y = euler_from_dcm(c)
    np.testing.assert_allclose(r, roll, atol=1e-9)
    np.testing.assert_allclose(p, pitch, atol=1e-9)
    np.testing.assert_allclose(y, yaw, atol=1e-9)


def test_body_rates_match_finite_differences_and_invert_eq_1_to_3() -> None:
    rng = np.random.default_rng(1)
    angles = rng.uniform(-0.6, 0.6, (50, 3))
    rates = rng.uniform(-0.5, 0.5, (50, 3))
    h = 1e-6
    omega = body_rates_from_euler_rates(angles[:, 0], angles[:, 1], *rates.T)
    c0 = dcm_from_euler(*angles.T)
    c1 = dcm_from_euler(*(angles + h * rates).T)
    skew = np.einsum("nji,njk->nik", c0, (c1 - c0) / h)
    np.testing.assert_allclose(
        omega, np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], 1), atol=1e-5
    )
    # eq. 1-3 give the Euler rates back from the body rates
    phi, theta = angles[:, 0], angles[:, 1]
    wx, wy, wz = omega.T
    dphi = wx + np.sin(phi) * np.tan(theta) * wy + np.cos(phi) * np.tan(theta) * wz
    dtheta = np.cos(phi) * wy - np.sin(phi) * wz
    dpsi = np.sin(phi) / np.cos(theta) * wy + np.cos(phi) / np.cos(theta) * wz
    np.testing.assert_allclose(np.stack([dphi, dtheta, dpsi], 1), rates, atol=1e-12)


@pytest.mark.parametrize(
    ("angle", "wrapped"), [(np.pi, np.pi), (-np.pi, np.pi), (3 * np.pi / 2, -np.pi / 2), (0.1, 0.1)]
)
def test_wrap_angle(angle, wrapped) -> None:
    assert wrap_angle(angle) == pytest.approx(wrapped)
