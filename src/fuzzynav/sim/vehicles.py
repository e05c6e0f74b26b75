"""Vehicle profiles: how each kind of vehicle vibrates, sits on its springs and moves.

A profile bundles what differs between vehicles: the vibration levels and spectra
(:class:`~fuzzynav.sim.vibration.VibrationModel`), the suspension's pitch and roll gradients
(:class:`~fuzzynav.sim.trajectory.Suspension`), the top speed, and whether it can turn in place.
Each profile's figures and where they come from are in docs/simulator.md:

* ``compact``: the default, matched to the real cloudpose drive (a phone on a compact car's
  dashboard, 10 Hz);
* ``sedan``: a smooth sedan with a good IMU, matched to the comma2k19 RAV4 minute at 104 Hz: quiet
  below 5 Hz, with its energy in wheel hop and tyre harshness at 10-50 Hz;
* ``van``: a van or light truck, rough: stiffer springs over a diesel's shake, more dive and roll;
* ``robot``: a skid-steer ground robot (Clearpath Husky class, ≤ 1.5 m/s), matched to the
  robot_localization Husky bag at 30 Hz; it turns in place, and its wheels scrub as it does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fuzzynav.errors import ScenarioError
from fuzzynav.sim.trajectory import Suspension
from fuzzynav.sim.vibration import VibrationModel

_PER_G = math.radians(1.0) / 9.80665  # rad per (m/s²) for a gradient of 1 deg/g


@dataclass(frozen=True)
class Vehicle:
    """A vehicle profile.

    Parameters
    ----------
    name : str
    description : str
    vibration : VibrationModel
        Engine and road vibration.
    suspension : Suspension
        Dive, squat and roll gradients.
    max_speed : float
        Top speed (m/s); a scenario faster than this is refused.
    skid_steer : bool
        Turns in place (``spin`` segments).
    turn_scrub : float
        Road-equivalent speed that the wheels' scrub adds to the vibration per unit yaw rate
        (m/s per rad/s); a skid-steer vehicle's wheels slide sideways whenever it turns.
    """

    name: str
    description: str
    vibration: VibrationModel
    suspension: Suspension
    max_speed: float
    skid_steer: bool = False
    turn_scrub: float = 0.0


VEHICLES: dict[str, Vehicle] = {
    v.name: v
    for v in (
        Vehicle(
            name="compact",
            description="compact car, phone on the dashboard (matched to cloudpose at 10 Hz)",
            vibration=VibrationModel(),
            suspension=Suspension(pitch_gradient=1.5 * _PER_G, roll_gradient=5.0 * _PER_G),
            max_speed=50.0,
        ),
        Vehicle(
            name="sedan",
            description="smooth sedan, good IMU (matched to comma2k19 at 104 Hz)",
            vibration=VibrationModel(
                idle_acc=(0.020, 0.015, 0.025),
                idle_gyr=(0.0008, 0.0008, 0.0004),
                drive_acc=(0.22, 0.19, 0.28),
                drive_gyr=(0.0145, 0.023, 0.0026),
                reference_speed=17.0,
                speed_floor=0.35,
                idle_frequency=25.0,
                idle_damping=0.2,
                drive_frequency=1.5,
                drive_damping=0.4,
                harsh_acc=(0.59, 0.40, 0.45),
                harsh_gyr=(0.0085, 0.020, 0.0031),
                harsh_frequency=14.0,
                harsh_damping=0.4,
            ),
            suspension=Suspension(pitch_gradient=1.2 * _PER_G, roll_gradient=4.0 * _PER_G),
            max_speed=60.0,
        ),
        Vehicle(
            name="van",
            description="van or light truck on a rough road: diesel shake, soft roll",
            vibration=VibrationModel(
                idle_acc=(0.22, 0.12, 0.25),
                idle_gyr=(0.006, 0.012, 0.005),
                drive_acc=(1.0, 0.85, 1.1),
                drive_gyr=(0.045, 0.10, 0.028),
                reference_speed=12.0,
                speed_floor=0.4,
                idle_frequency=3.0,
                idle_damping=0.25,
                drive_frequency=2.5,
                drive_damping=0.45,
                harsh_acc=(0.5, 0.4, 0.6),
                harsh_gyr=(0.01, 0.015, 0.006),
                harsh_frequency=11.0,
                harsh_damping=0.35,
            ),
            suspension=Suspension(pitch_gradient=2.5 * _PER_G, roll_gradient=7.0 * _PER_G),
            max_speed=40.0,
        ),
        Vehicle(
            name="robot",
            description="skid-steer ground robot at <= 1.5 m/s (matched to a Husky at 30 Hz)",
            vibration=VibrationModel(
                idle_acc=(0.02, 0.02, 0.01),
                idle_gyr=(0.0010, 0.0010, 0.0008),
                drive_acc=(0.55, 0.66, 0.32),
                drive_gyr=(0.035, 0.017, 0.0106),
                reference_speed=1.0,
                speed_floor=0.5,
                idle_frequency=20.0,
                idle_damping=0.3,
                drive_frequency=7.0,
                drive_damping=0.35,
            ),
            suspension=Suspension(pitch_gradient=0.3 * _PER_G, roll_gradient=0.5 * _PER_G),
            max_speed=1.5,
            skid_steer=True,
            turn_scrub=0.6,
        ),
    )
}


def vehicle(name: str) -> Vehicle:
    """The profile ``name`` (one of :data:`VEHICLES`)."""
    try:
        return VEHICLES[name]
    except KeyError:
        raise ScenarioError(
            f"unknown vehicle {name!r}; choose one of {', '.join(VEHICLES)}"
        ) from None
