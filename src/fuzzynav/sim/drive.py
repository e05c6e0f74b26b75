"""Simulate a whole drive: truth, sensors, reference; write it as DESIGN.md's files."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import tomli_w
from numpy.typing import NDArray

from fuzzynav import __version__
from fuzzynav.atomic import write_text_atomic
from fuzzynav.conventions import ACC_COLUMNS, GYR_COLUMNS, MAG_COLUMNS, TRUTH_COLUMNS
from fuzzynav.errors import ScenarioError
from fuzzynav.geomagnetism import EarthField, earth_field
from fuzzynav.rotations import dcm_from_euler, wrap_angle
from fuzzynav.sensorlog import LogMetadata, SensorLog
from fuzzynav.sim.gnss import GnssModel, simulate_gnss
from fuzzynav.sim.grades import SensorGrade, grade
from fuzzynav.sim.magnetic import Disturbance, disturbance_field, draw_disturbances
from fuzzynav.sim.scenarios import named_scenario
from fuzzynav.sim.segments import Scenario, scenario_to_dict
from fuzzynav.sim.sensors import (
    Installation,
    TriadRun,
    draw_installation,
    measure_magnetometer,
    measure_triad,
)
from fuzzynav.sim.steering import draw_steering
from fuzzynav.sim.trajectory import (
    Kinematics,
    Plan,
    compile_scenario,
    evaluate,
    integrate_position,
    sample_times,
    stop_intervals,
)
from fuzzynav.sim.vehicles import Vehicle, vehicle
from fuzzynav.sim.vibration import VibrationModel, vibration
from fuzzynav.tables import write_log, write_table

#: Largest lane-keeping wander (deg/s of yaw rate at 30 m/s): 12× the real comma2k19 drive's.
MAX_STEERING_DEG_S = 2.0
#: Lowest and highest IMU rate the simulator accepts (Hz).
RATE_RANGE = (1.0, 2000.0)


@dataclass(frozen=True)
class SimulationSettings:
    """How to simulate a scenario.

    Parameters
    ----------
    rate_hz : float
        IMU (and magnetometer) rate (Hz).
    grade : str
        Sensor grade, one of :data:`fuzzynav.sim.grades.GRADES`.
    vehicle : str, optional
        Vehicle profile, one of :data:`fuzzynav.sim.vehicles.VEHICLES`: its vibration, suspension
        and top speed. Default: the scenario's own (``Scenario.vehicle``).
    seed : int
        Seed of the run: turn-on biases, bias walks, noise, vibration, disturbances, GNSS noise.
    sensor_seed : int
        Seed of the installation: scale factors, misalignments, hard and soft iron, mounting.
    mounting_deg : tuple of float
        Sensor attitude in the body frame, roll/pitch/yaw (deg); (0, 0, 0) is aligned.
    random_mounting_deg : float
        If > 0, each mounting angle gets a uniform draw in ± this (deg) from the sensor seed.
    vibration : bool
        Add vehicle vibration (engine and road).
    disturbances : bool
        Add transient magnetic disturbances.
    vibration_model : VibrationModel, optional
        Overrides the vehicle's vibration.
    gnss : GnssModel
    steering_deg_s : float
        The driver's lane keeping: standard deviation (deg/s) of the yaw rate its steering adds
        at 30 m/s, in proportion to speed (:mod:`~fuzzynav.sim.steering`); 0 drives the roads'
        straights straight. The real comma2k19 drive shows about 0.17.
    """

    rate_hz: float = 20.0
    grade: str = "mt9"
    vehicle: str | None = None
    seed: int = 1
    sensor_seed: int = 0
    mounting_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    random_mounting_deg: float = 0.0
    vibration: bool = True
    disturbances: bool = True
    vibration_model: VibrationModel | None = None
    gnss: GnssModel = field(default_factory=GnssModel)
    steering_deg_s: float = 0.0

    def vehicle_profile(self, scenario: Scenario) -> Vehicle:
        """The :class:`~fuzzynav.sim.vehicles.Vehicle` driven: ``vehicle``, else the scenario's."""
        return vehicle(self.vehicle or scenario.vehicle)

    def vibration_levels(self, scenario: Scenario) -> VibrationModel:
        """The vibration simulated: ``vibration_model`` if given, else the vehicle's."""
        return self.vibration_model or self.vehicle_profile(scenario).vibration


@dataclass(frozen=True, eq=False)
class SimulatedDrive:
    """A simulated drive with everything that went into it.

    Attributes
    ----------
    log : SensorLog
        What a user would have recorded: IMU (+ magnetometer) in sensor axes and the GNSS reference.
    truth : pandas.DataFrame
        DESIGN.md's ``truth.csv`` columns at the IMU rate.
    kinematics : Kinematics
        Error-free motion at the IMU rate (true specific force and body rates in body axes).
    position_n : ndarray, shape (n, 3)
        True position in NED (m).
    """

    scenario: Scenario
    settings: SimulationSettings
    plan: Plan
    kinematics: Kinematics
    position_n: NDArray[np.float64]
    truth: pd.DataFrame
    log: SensorLog
    sensor_grade: SensorGrade
    vehicle: Vehicle
    installation: Installation
    gyro_errors: TriadRun
    accel_errors: TriadRun
    disturbances: tuple[Disturbance, ...]
    earth: EarthField

    @property
    def stops(self) -> list[tuple[float, float]]:
        """Intervals (s) where the vehicle stands still, including any at the start and end."""
        return stop_intervals(self.kinematics.t, self.truth["moving"].to_numpy() == 1)

    @property
    def distance(self) -> float:
        """Distance travelled (m)."""
        steps = np.diff(self.position_n, axis=0)
        return float(np.linalg.norm(steps, axis=1).sum())

    def describe(self) -> dict[str, Any]:
        """Everything simulated, as a TOML-ready dictionary (the ``scenario.toml`` file)."""
        s = self.settings
        inst = self.installation
        out = scenario_to_dict(self.scenario)
        out["scenario"]["vehicle"] = self.vehicle.name  # read back, it drives the same vehicle
        out["simulation"] = {
            "fuzzynav_version": __version__,
            "rate_hz": s.rate_hz,
            "grade": s.grade,
            "vehicle": self.vehicle.name,
            "seed": s.seed,
            "sensor_seed": s.sensor_seed,
            "vibration": s.vibration,
            "disturbances": s.disturbances,
            "steering_deg_s": s.steering_deg_s,
            "samples": len(self.truth),
            "duration_s": float(self.kinematics.t[-1]),
            "distance_m": self.distance,
            "stops_s": [[a, b] for a, b in self.stops],
        }
        out["earth_field"] = {
            "model": self.earth.model,
            "north_uT": self.earth.north,
            "east_uT": self.earth.east,
            "down_uT": self.earth.down,
            "total_uT": self.earth.total,
            "declination_deg": float(np.degrees(self.earth.declination)),
            "inclination_deg": float(np.degrees(self.earth.inclination)),
        }
        out["grade"] = {
            "name": self.sensor_grade.name,
            "description": self.sensor_grade.description,
            "gyro_si": asdict(self.sensor_grade.gyro),
            "accel_si": asdict(self.sensor_grade.accel),
            "mag_uT": asdict(self.sensor_grade.mag),
        }
        out["installation"] = {
            "gyro_matrix": inst.gyro_matrix.tolist(),
            "accel_matrix": inst.accel_matrix.tolist(),
            "mag_soft_iron": inst.soft_iron.tolist(),
            "mag_hard_iron_uT": inst.hard_iron.tolist(),
            "mounting_deg": inst.mounting_deg.tolist(),
            "c_bs": inst.c_bs.tolist(),
        }
        out["run"] = {
            "gyro_turn_on_bias_rad_s": self.gyro_errors.turn_on_bias.tolist(),
            "accel_turn_on_bias_m_s2": self.accel_errors.turn_on_bias.tolist(),
        }
        out["disturbance"] = [asdict(d) for d in self.disturbances]
        out["vehicle"] = {
            "name": self.vehicle.name,
            "description": self.vehicle.description,
            "pitch_gradient_rad_per_m_s2": self.vehicle.suspension.pitch_gradient,
            "roll_gradient_rad_per_m_s2": self.vehicle.suspension.roll_gradient,
            "max_speed_m_s": self.vehicle.max_speed,
        }
        if s.vibration:
            out["vibration"] = asdict(s.vibration_levels(self.scenario))
        out["gnss"] = asdict(s.gnss)
        return out

    def write(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``imu.csv``, ``reference.csv``, ``log.toml``, ``truth.csv``, ``scenario.toml``."""
        directory = Path(directory)
        description = tomli_w.dumps(self.describe())
        written = write_log(self.log, directory)
        written.append(write_table(self.truth, directory / "truth.csv"))
        write_text_atomic(directory / "scenario.toml", description)
        written.append(directory / "scenario.toml")
        return written


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross-product matrices [v×] (n, 3, 3) of vectors v (n, 3)."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def _check_drivable(plan: Plan, scenario: Scenario, profile: Vehicle) -> None:
    """Refuse a scenario the vehicle cannot drive: too fast, or spinning in place."""
    top = float(np.max(plan.base[:, 0] + np.maximum(plan.delta[:, 0], 0.0)))
    if top > profile.max_speed + 1e-9:
        raise ScenarioError(
            f"scenario {scenario.name!r} reaches {top:g} m/s; the {profile.name} tops out at "
            f"{profile.max_speed:g} m/s (choose another --vehicle)"
        )
    if not profile.skid_steer and "spin" in plan.kinds:
        number = plan.kinds.index("spin") + 1
        raise ScenarioError(
            f"scenario {scenario.name!r}, segment {number} (spin): only a skid-steer vehicle "
            "turns in place (--vehicle robot)"
        )


def simulate(
    scenario: Scenario | str,
    settings: SimulationSettings | None = None,
    *,
    progress: Callable[[str], None] | None = None,
) -> SimulatedDrive:
    """Simulate a drive: truth at the IMU rate, IMU and magnetometer output, GNSS reference.

    Parameters
    ----------
    scenario : Scenario or str
        A segment table or the name of a named scenario.
    settings : SimulationSettings, optional
    progress : callable, optional
        Called with a short description of each stage as it starts.

    Returns
    -------
    SimulatedDrive
    """
    settings = settings or SimulationSettings()
    report = progress or (lambda stage: None)
    if isinstance(scenario, str):
        scenario = named_scenario(scenario)
    if not RATE_RANGE[0] <= settings.rate_hz <= RATE_RANGE[1]:
        raise ScenarioError(
            f"rate {settings.rate_hz:g} Hz is outside {RATE_RANGE[0]:g}-{RATE_RANGE[1]:g} Hz"
        )
    if not 0.0 <= settings.steering_deg_s <= MAX_STEERING_DEG_S:
        raise ScenarioError(
            f"steering {settings.steering_deg_s:g} deg/s is outside 0-{MAX_STEERING_DEG_S:g} "
            "deg/s (the real comma2k19 drive shows about 0.17)"
        )
    sensor_grade = grade(settings.grade)
    profile = settings.vehicle_profile(scenario)
    report("trajectory")
    plan = compile_scenario(scenario)
    if settings.steering_deg_s > 0.0:  # the seed's seventh stream: the other six are as before
        steering_rng = np.random.default_rng(np.random.SeedSequence(settings.seed).spawn(7)[6])
        plan = replace(plan, steering=draw_steering(steering_rng, settings.steering_deg_s))
    _check_drivable(plan, scenario, profile)
    t = sample_times(plan, settings.rate_hz)
    kin = evaluate(plan, t, suspension=profile.suspension)
    position = integrate_position(plan, t)
    moving = (kin.speed > 0.0) | (kin.yaw_rate != 0.0)  # a skid-steer spin moves too
    truth = pd.DataFrame(
        {
            "t": t,
            "roll": kin.roll,
            "pitch": kin.pitch,
            "yaw": wrap_angle(kin.yaw),
            "speed": kin.speed,
            "north": position[:, 0],
            "east": position[:, 1],
            "moving": moving.astype(np.int8),
        },
        columns=list(TRUTH_COLUMNS),
    )

    report("sensors")
    installation = draw_installation(
        sensor_grade,
        settings.sensor_seed,
        mounting_deg=settings.mounting_deg,
        random_mounting_deg=settings.random_mounting_deg,
    )
    gyro_rng, accel_rng, mag_rng, vib_rng, dist_rng, gnss_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(settings.seed).spawn(6)
    )
    force_b, rate_b = kin.specific_force_b, kin.rate_b
    c_nb = dcm_from_euler(kin.roll, kin.pitch, kin.yaw)
    if settings.vibration:
        excitation = kin.speed + profile.turn_scrub * np.abs(kin.rate_b[:, 2])
        shaking = vibration(
            settings.vibration_levels(scenario),
            vib_rng,
            settings.rate_hz,
            excitation,
            kin.engine_on,
            kin.roughness,
        )
        # The shaken body is rotated by δ from the mean attitude: it sees the mean body's force
        # and rates (and field) as u − δ × u, and turns at δ̇ besides (to first order in δ).
        delta = shaking.shake
        force_b = force_b - np.cross(delta, force_b) + shaking.acc
        rate_b = rate_b - np.cross(delta, rate_b) + shaking.gyr
        c_nb = c_nb + c_nb @ _skew(delta)
    rate_hz = settings.rate_hz
    gyr, gyro_errors = measure_triad(
        rate_b, installation.gyro_matrix, installation.c_bs, sensor_grade.gyro, rate_hz, gyro_rng
    )
    acc, accel_errors = measure_triad(
        force_b,
        installation.accel_matrix,
        installation.c_bs,
        sensor_grade.accel,
        rate_hz,
        accel_rng,
    )
    place = scenario.place
    earth = earth_field(place.lat_deg, place.lon_deg, place.alt_m, scenario.date)
    events = (
        draw_disturbances(dist_rng, float(t[-1]), scenario.disturbances_per_hour)
        if settings.disturbances
        else ()
    )
    field_n = earth.vector_n + disturbance_field(t, events)
    mag = measure_magnetometer(field_n, c_nb, installation, sensor_grade.mag, mag_rng)

    report("reference")
    reference = simulate_gnss(t, position, kin.vel_n, kin.yaw, place, settings.gnss, gnss_rng)
    imu = pd.DataFrame({"t": t})
    for names, values in ((ACC_COLUMNS, acc), (GYR_COLUMNS, gyr), (MAG_COLUMNS, mag)):
        for k, name in enumerate(names):
            imu[name] = values[:, k]
    metadata = LogMetadata(
        rate_hz=rate_hz,
        source=f"fuzzynav simulator: {scenario.name}",
        place=place,
        date=scenario.date,
        description=(
            f"simulated {scenario.name!r}, grade {settings.grade}, seed {settings.seed}, "
            f"sensor seed {settings.sensor_seed}; samples in sensor axes"
        ),
    )
    log = SensorLog.from_frames(imu, reference=reference, metadata=metadata)
    return SimulatedDrive(
        scenario=scenario,
        settings=settings,
        plan=plan,
        kinematics=kin,
        position_n=position,
        truth=truth,
        log=log,
        sensor_grade=sensor_grade,
        vehicle=profile,
        installation=installation,
        gyro_errors=gyro_errors,
        accel_errors=accel_errors,
        disturbances=events,
        earth=earth,
    )
