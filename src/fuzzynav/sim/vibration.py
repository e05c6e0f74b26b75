"""Vehicle vibration: what the engine and the road add to the sensed specific force and rates.

The vibration is a continuous-time Ornstein-Uhlenbeck process per body axis (correlation time
``correlation_time``), sampled exactly at the IMU times, so logs at 10, 20 or 100 Hz see the same
physical signal. Its standard deviation follows the vehicle state:

* engine off and stopped: none;
* engine idling and stopped: the ``idle_*`` levels;
* driving: ``√(idle² + (w · roughness · drive · (floor + (1 - floor) v / v_ref))²)`` with
  ``w = min(1, v / 1 m/s)``, so it grows with speed and road roughness.

The defaults reproduce the 1-s statistics of the real drive in ``../shared/data/cloudpose_dataset1``
(10 Hz, phone on the dashboard, median speed about 12 m/s): accelerometer 0.03-0.06 m/s² stopped and
0.32-0.38 m/s² moving, gyro 0.002-0.005 rad/s stopped and 0.011-0.038 rad/s moving, with the
speed dependence seen there (about half the level at 3 m/s, 1.6 times at 22 m/s). The levels
are the process's σ; the standard deviation of 10 samples in a second reads about 0.85 of it, which
is what the real-drive figures are. See docs/simulator.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.sim.noise import gauss_markov


@dataclass(frozen=True)
class VibrationModel:
    """Levels (1σ per body axis x, y, z) and spectrum of the vibration.

    Parameters
    ----------
    idle_acc : tuple of float
        Specific-force vibration, stopped with the engine idling (m/s²).
    idle_gyr : tuple of float
        Rate vibration, stopped with the engine idling (rad/s).
    drive_acc : tuple of float
        Specific-force vibration driving at ``reference_speed`` on roughness 1 (m/s²).
    drive_gyr : tuple of float
        Rate vibration driving at ``reference_speed`` on roughness 1 (rad/s).
    reference_speed : float
        Speed at which the driving levels apply (m/s).
    speed_floor : float
        Fraction of the driving level that does not scale with speed.
    correlation_time : float
        Correlation time of the vibration process (s).
    """

    idle_acc: tuple[float, float, float] = (0.060, 0.033, 0.062)
    idle_gyr: tuple[float, float, float] = (0.0022, 0.0054, 0.0022)
    drive_acc: tuple[float, float, float] = (0.43, 0.38, 0.42)
    drive_gyr: tuple[float, float, float] = (0.022, 0.050, 0.012)
    reference_speed: float = 12.0
    speed_floor: float = 0.35
    correlation_time: float = 0.05

    def levels(
        self,
        speed: NDArray[np.float64],
        engine_on: NDArray[np.bool_],
        roughness: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Standard deviations (n, 3) of the specific-force (m/s²) and rate (rad/s) vibration."""
        ramp = np.minimum(1.0, speed / 1.0)
        scale = (
            ramp
            * roughness
            * (self.speed_floor + (1.0 - self.speed_floor) * speed / self.reference_speed)
        )
        on = engine_on.astype(float)[:, None]
        acc = np.hypot(on * np.asarray(self.idle_acc), scale[:, None] * np.asarray(self.drive_acc))
        gyr = np.hypot(on * np.asarray(self.idle_gyr), scale[:, None] * np.asarray(self.drive_gyr))
        return acc, gyr


def vibration(
    model: VibrationModel,
    rng: np.random.Generator,
    rate_hz: float,
    speed: NDArray[np.float64],
    engine_on: NDArray[np.bool_],
    roughness: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Specific-force (m/s²) and rate (rad/s) vibration in body axes, each (n, 3)."""
    acc_level, gyr_level = model.levels(speed, engine_on, roughness)
    count = speed.size
    dt, tau = 1.0 / rate_hz, model.correlation_time
    acc = gauss_markov(rng, count, dt, 1.0, tau) * acc_level
    gyr = gauss_markov(rng, count, dt, 1.0, tau) * gyr_level
    return acc, gyr
