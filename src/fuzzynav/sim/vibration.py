"""Vehicle vibration: what the engine and the road add to the sensed specific force and rates.

Vibration is an oscillation: the body shakes about its mean attitude and velocity, it does not
drift. Each component is therefore the rate of a damped oscillator driven by white noise,

    ẍ + 2ζω₀ẋ + ω₀²x = w(t),   vibration ∝ ẋ,

a band-pass process (transfer s / (s² + 2ζω₀s + ω₀²)) with no power at DC: its integral (the
vibration angle, the vibration velocity) is a bounded stationary process, so integrating vibrating
gyros or accelerometers does not random-walk. The level varies with speed and engine, so the
shake angle δ and the vibration velocity are the level times the displacement x (they return
to zero with the level), and the sensors read their derivative; the shake also rotates what
the body senses (:func:`fuzzynav.sim.drive.simulate` applies u − δ × u). The oscillator is
discretised exactly (Van Loan) and each sample is the mean over its period, as an IMU reports it,
so logs at 10, 20 or 100 Hz see the same physical signal through their own sample-period average.

Up to three independent components per body axis: engine shake while the engine runs
(``idle_*``), the body's motion on its springs over the road (``drive_*``) and road harshness
(``harsh_*``: wheel hop and tyre, a higher resonance that a 100 Hz IMU sees and a 10 Hz one averages
away), the latter two scaled by
``w · roughness · (floor + (1 - floor) v / v_ref)`` with ``w = min(1, v / 1 m/s)``, so it grows
with speed and road roughness.

The defaults reproduce the 1-s statistics of the real drive in ``../shared/data/cloudpose_dataset1``
(10 Hz, phone on the dashboard, median speed about 12 m/s): accelerometer 0.03-0.06 m/s² stopped and
0.32-0.38 m/s² moving, gyro 0.002-0.005 rad/s stopped and 0.011-0.038 rad/s moving, with the
speed dependence seen there (about half the level at 3 m/s, 1.6 times at 22 m/s). See
docs/simulator.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm, solve_continuous_lyapunov

from fuzzynav.sim.noise import linear_filter


@dataclass(frozen=True)
class VibrationModel:
    """Levels (1σ per body axis x, y, z) and spectra of the vibration.

    Parameters
    ----------
    idle_acc : tuple of float
        Specific-force vibration of the running engine (m/s²).
    idle_gyr : tuple of float
        Rate vibration of the running engine (rad/s).
    drive_acc : tuple of float
        Specific-force vibration from the road at ``reference_speed``, roughness 1 (m/s²).
    drive_gyr : tuple of float
        Rate vibration from the road at ``reference_speed``, roughness 1 (rad/s).
    reference_speed : float
        Speed at which the driving levels apply (m/s).
    speed_floor : float
        Fraction of the driving level that does not scale with speed.
    idle_frequency, drive_frequency : float
        Resonance frequencies of the engine and road components (Hz).
    idle_damping, drive_damping : float
        Damping ratios ζ of the two components.
    harsh_acc, harsh_gyr : tuple of float
        Road harshness at ``reference_speed``, roughness 1 (m/s², rad/s); zero by default.
    harsh_frequency, harsh_damping : float
        Resonance (Hz) and damping ratio of the harshness.
    """

    idle_acc: tuple[float, float, float] = (0.100, 0.048, 0.098)
    idle_gyr: tuple[float, float, float] = (0.0030, 0.0080, 0.0032)
    drive_acc: tuple[float, float, float] = (0.67, 0.58, 0.65)
    drive_gyr: tuple[float, float, float] = (0.032, 0.072, 0.019)
    reference_speed: float = 12.0
    speed_floor: float = 0.35
    idle_frequency: float = 4.0
    idle_damping: float = 0.3
    drive_frequency: float = 3.0
    drive_damping: float = 0.5
    harsh_acc: tuple[float, float, float] = (0.0, 0.0, 0.0)
    harsh_gyr: tuple[float, float, float] = (0.0, 0.0, 0.0)
    harsh_frequency: float = 14.0
    harsh_damping: float = 0.4

    def drive_scale(
        self, speed: NDArray[np.float64], roughness: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Multiplier (n,) of the road levels: 0 at rest, 1 at ``reference_speed``, roughness 1."""
        ramp = np.minimum(1.0, speed / 1.0)
        return (
            ramp
            * roughness
            * (self.speed_floor + (1.0 - self.speed_floor) * speed / self.reference_speed)
        )


def unit_oscillator(
    rng: np.random.Generator,
    count: int,
    rate_hz: float,
    frequency: float,
    damping: float,
    axes: int = 3,
) -> NDArray[np.float64]:
    """Displacement x (count + 1, axes) of a white-noise-driven damped oscillator at the
    boundaries of ``count`` sample periods, scaled so that its rate ẋ has unit variance in
    continuous time (x then has σ = 1/ω₀).

    Parameters
    ----------
    rng : numpy.random.Generator
    count : int
        Number of sample periods.
    rate_hz : float
        Sample rate (Hz).
    frequency : float
        Natural frequency f₀ = ω₀ / 2π (Hz).
    damping : float
        Damping ratio ζ (0 < ζ).
    axes : int
        Independent components.
    """
    omega = 2.0 * math.pi * frequency
    a = np.array([[0.0, 1.0], [-(omega**2), -2.0 * damping * omega]])
    b = np.array([[0.0], [1.0]])
    dt = 1.0 / rate_hz
    # Van Loan: transition Φ and the covariance Q of the noise accumulated over one period.
    van_loan = expm(np.block([[-a, b @ b.T], [np.zeros((2, 2)), a.T]]) * dt)
    phi = van_loan[2:, 2:].T
    q = phi @ van_loan[:2, 2:]
    chol = np.linalg.cholesky(0.5 * (q + q.T))
    scale = 1.0 / math.sqrt(solve_continuous_lyapunov(a, -b @ b.T)[1, 1])
    # State x = [x, ẋ]; the displacement x = [1 0] x as two scalar filters of the two
    # independent driving sequences; started from rest and run past a warm-up of 10 time constants.
    denominator = [1.0, -np.trace(phi), np.linalg.det(phi)]
    warm_up = math.ceil(10.0 / (damping * omega) * rate_hz)
    noise = rng.standard_normal((warm_up + count + 1, 2, axes))
    displacement = np.zeros((warm_up + count + 1, axes))
    for j in range(2):
        numerator = [0.0, chol[0, j], phi[0, 1] * chol[1, j] - phi[1, 1] * chol[0, j]]
        displacement += linear_filter(numerator, denominator, noise[:, j, :])
    return displacement[warm_up:] * scale


def unit_oscillator_rate(
    rng: np.random.Generator,
    count: int,
    rate_hz: float,
    frequency: float,
    damping: float,
    axes: int = 3,
) -> NDArray[np.float64]:
    """Band-pass vibration (count, axes) as an IMU samples it: the mean of ẋ over each period.

    ẋ is the rate of :func:`unit_oscillator`. An IMU reports the average over its sample period
    (integrated increments), so each sample is (x(t_k) - x(t_k-1)) / Δt: the sum of the samples
    times Δt is exactly x(t_n) - x(t_0), bounded, at any rate; the averaging is the IMU's own
    anti-alias filter, so the sampled variance is below 1 and lower at low rates.
    """
    x = unit_oscillator(rng, count, rate_hz, frequency, damping, axes)
    return np.diff(x, axis=0) * rate_hz


@dataclass(frozen=True)
class Vibration:
    """What the vibration adds, in body axes, each (n, 3) at the n samples.

    Attributes
    ----------
    acc : ndarray
        Specific force of the shaking (m/s²): the mean over each sample period of the rate of
        the vibration velocity.
    shake : ndarray
        Shake angle δ (rad): the small rotation of the body about its mean attitude at each
        sample, so that the shaken body sees a vector u of the unshaken one as u − δ × u.
    gyr : ndarray
        Rate of the shaking (rad/s): the mean of δ̇ over each sample period, (δ_k − δ_k−1)/Δt.
    """

    acc: NDArray[np.float64]
    shake: NDArray[np.float64]
    gyr: NDArray[np.float64]


def vibration(
    model: VibrationModel,
    rng: np.random.Generator,
    rate_hz: float,
    speed: NDArray[np.float64],
    engine_on: NDArray[np.bool_],
    roughness: NDArray[np.float64],
) -> Vibration:
    """The vibration (:class:`Vibration`) a vehicle at ``speed`` with its engine ``engine_on`` on
    a road of ``roughness`` shakes with.

    Each component is a level times a unit oscillator's displacement, the level changing with
    the speed and the engine: the vibration velocity and the shake angle are that product, so
    they return to zero with the level (a car at rest is not left tilted by the road it drove),
    and the sensed force and rates are its mean derivative over each sample period.
    ``speed`` is the speed that excites the road components (m/s): the forward speed, plus the
    wheels' scrub of a skid-steer vehicle turning (see :class:`fuzzynav.sim.vehicles.Vehicle`).
    """
    count = speed.size
    engine = np.append(engine_on[:1], engine_on).astype(float)[:, None]  # at period boundaries
    road = model.drive_scale(np.append(speed[:1], speed), np.append(roughness[:1], roughness))
    road = road[:, None]
    out = []
    for idle_level, drive_level in (
        (model.idle_acc, model.drive_acc),
        (model.idle_gyr, model.drive_gyr),
    ):
        idle = unit_oscillator(rng, count, rate_hz, model.idle_frequency, model.idle_damping)
        drive = unit_oscillator(rng, count, rate_hz, model.drive_frequency, model.drive_damping)
        out.append(idle * engine * np.asarray(idle_level) + drive * road * np.asarray(drive_level))
    if any(model.harsh_acc) or any(model.harsh_gyr):  # drawn after, so older profiles keep theirs
        for k, harsh_level in enumerate((model.harsh_acc, model.harsh_gyr)):
            harsh = unit_oscillator(rng, count, rate_hz, model.harsh_frequency, model.harsh_damping)
            out[k] = out[k] + harsh * road * np.asarray(harsh_level)
    velocity, shake = out
    return Vibration(
        acc=np.diff(velocity, axis=0) * rate_hz,
        shake=shake[1:],
        gyr=np.diff(shake, axis=0) * rate_hz,
    )
