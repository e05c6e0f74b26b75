"""Calibration of an installation: the magnetometer's hard and soft iron from a drive with heading
diversity, the heading bias and scale factor of the paper's eq. 6 against a reference heading,
and the tilt the sensor reads standing on level ground (accelerometer misalignment and mounting).

A land vehicle turns about its vertical axis only, so a drive shows the magnetometer a horizontal
ellipse, not a full ellipsoid: the fit is a 2-D ellipse in the level frame (hard iron x, y and a
2 × 2 soft-iron correction), with the vertical offset taken from the World Magnetic Model's
vertical component when the place is known (unobservable otherwise, and then said so). The
calibration is made on one drive and applied to others; it is its own TOML file.
"""

from __future__ import annotations

import datetime as _dt
import os
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import tomli_w
from numpy.typing import NDArray

from fuzzynav.atomic import write_text_atomic
from fuzzynav.calculus import cumulative_trapezoid
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.euler import magnetic_heading, tilt_from_specific_force
from fuzzynav.rotations import dcm_from_euler, wrap_angle
from fuzzynav.runs import samples
from fuzzynav.sensorlog import SensorLog

#: Heading coverage needed for a hard/soft-iron fit (deg of 360, in 10° bins).
MIN_HEADING_COVERAGE_DEG = 270.0


@dataclass(frozen=True)
class Calibration:
    """An installation's calibration: ``m_cal = soft_iron @ (m - hard_iron)``, then eq. 6; and the
    level tilt subtracted from the reported roll and pitch.

    Attributes
    ----------
    hard_iron : tuple of float
        Offset h (µT) in sensor/body axes.
    soft_iron : tuple of tuples
        3 × 3 correction matrix (dimensionless).
    field_magnitude : float
        Field magnitude the calibrated samples should show (µT).
    heading_bias : float
        b_ψ of eq. 6 (rad).
    heading_scale : float
        s_ψ of eq. 6 (dimensionless), applied to ψ̂ in [0, 2π).
    level_roll, level_pitch : float
        Roll and pitch (rad) the sensor reads at rest on level ground: its mounting and
        accelerometer misalignment. Subtracted from the reported attitude; the dead reckoning
        keeps the sensor's own tilt, whose pitch balances the accelerometer's x offset in eq. 7.
    mounting : tuple of tuples or None
        ``C_bs`` estimated from the calibration drive (``--mounting auto``) and applied to its
        samples before the fit; ``fuzzynav run`` applies it to the installation's other drives.
    declination_included : bool
        Whether ψ̂ already had the declination added when eq. 6 was fitted (the World Magnetic
        Model was known); if not, b_ψ carries the declination.
    quality : dict
        How well determined the fit is: coverage (deg), residual (µT), eq. 6 points and
        residual (deg), notes.
    """

    hard_iron: tuple[float, float, float] = (0.0, 0.0, 0.0)
    soft_iron: tuple[tuple[float, float, float], ...] = (
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0),
    )
    field_magnitude: float = float("nan")
    heading_bias: float = 0.0
    heading_scale: float = 0.0
    level_roll: float = 0.0
    level_pitch: float = 0.0
    mounting: tuple[tuple[float, float, float], ...] | None = None
    declination_included: bool = True
    quality: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        check_calibration(self)

    def apply(self, mag: NDArray[np.float64]) -> NDArray[np.float64]:
        """Calibrated field (µT) of raw samples (n, 3)."""
        return (np.asarray(mag, float) - np.asarray(self.hard_iron)) @ np.asarray(self.soft_iron).T

    def correct_heading(self, heading: NDArray[np.float64]) -> NDArray[np.float64]:
        """Eq. 6: ψ = ψ̂ + b_ψ + s_ψ ψ̂ with ψ̂ in [0, 2π); returned in (-π, π]."""
        psi = np.mod(heading, 2.0 * np.pi)
        return wrap_angle(psi + self.heading_bias + self.heading_scale * psi)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the calibration as TOML (atomically)."""
        data = asdict(self)
        data["soft_iron"] = [list(row) for row in self.soft_iron]
        if self.mounting is None:
            data.pop("mounting")
        else:
            data["mounting"] = [list(row) for row in self.mounting]
        data["hard_iron"] = list(self.hard_iron)
        data = {"magnetometer": {k: v for k, v in data.items() if v == v}}  # drop NaN
        write_text_atomic(path, tomli_w.dumps(data))
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Calibration:
        """Read a calibration written by :meth:`save`."""
        path = Path(path)
        try:
            table = tomllib.loads(path.read_text(encoding="utf-8"))["magnetometer"]
            return cls(
                hard_iron=tuple(float(v) for v in table["hard_iron"]),
                soft_iron=tuple(tuple(float(v) for v in row) for row in table["soft_iron"]),
                field_magnitude=float(table.get("field_magnitude", float("nan"))),
                heading_bias=float(table.get("heading_bias", 0.0)),
                heading_scale=float(table.get("heading_scale", 0.0)),
                level_roll=float(table.get("level_roll", 0.0)),
                level_pitch=float(table.get("level_pitch", 0.0)),
                mounting=tuple(tuple(float(v) for v in row) for row in table["mounting"])
                if "mounting" in table
                else None,
                declination_included=bool(table.get("declination_included", True)),
                quality=dict(table.get("quality", {})),
            )
        except FileNotFoundError:
            raise FuzzynavError(f"{path}: no such calibration file") from None
        except FuzzynavError as exc:
            raise FuzzynavError(f"{path}: {exc}") from None
        except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
            raise FuzzynavError(f"{path}: not a fuzzynav calibration ({exc!r})") from None


#: Limits of a calibration a sensor could have: hard iron (µT), the soft-iron matrix's condition
#: number, eq. 6's scale, the level tilt (rad) and a field magnitude's range (µT).
MAX_HARD_IRON = 1000.0
MAX_SOFT_IRON_CONDITION = 10.0
MAX_HEADING_SCALE = 0.5
MAX_LEVEL_TILT = np.radians(30.0)
FIELD_RANGE = (1.0, 1000.0)


def check_calibration(cal: Calibration) -> None:
    """Every value finite and within what a magnetometer and an installation can be; one line
    naming the key.

    Raises
    ------
    FuzzynavError
    """
    values = {
        "hard_iron": np.asarray(cal.hard_iron, float),
        "soft_iron": np.asarray(cal.soft_iron, float),
        "heading_bias": np.asarray(cal.heading_bias, float),
        "heading_scale": np.asarray(cal.heading_scale, float),
        "level_roll": np.asarray(cal.level_roll, float),
        "level_pitch": np.asarray(cal.level_pitch, float),
    }
    shapes = {"hard_iron": (3,), "soft_iron": (3, 3)}
    for key, value in values.items():
        if value.shape != shapes.get(key, ()):
            raise FuzzynavError(f"calibration {key}: shape {value.shape}, {shapes.get(key)} needed")
        if not np.isfinite(value).all():
            raise FuzzynavError(f"calibration {key} = {value.tolist()}: must be finite numbers")
    if np.linalg.norm(values["hard_iron"]) > MAX_HARD_IRON:
        raise FuzzynavError(
            f"calibration hard_iron = {values['hard_iron'].tolist()} µT: beyond "
            f"{MAX_HARD_IRON:g} µT, no vehicle's offset"
        )
    soft = values["soft_iron"]
    if np.linalg.det(soft) <= 0 or np.linalg.cond(soft) > MAX_SOFT_IRON_CONDITION:
        raise FuzzynavError(
            f"calibration soft_iron = {soft.tolist()}: must be a correction with a positive "
            f"determinant and a condition number up to {MAX_SOFT_IRON_CONDITION:g}"
        )
    if abs(cal.heading_scale) > MAX_HEADING_SCALE:
        raise FuzzynavError(
            f"calibration heading_scale = {cal.heading_scale:g}: eq. 6's s_ψ must lie within "
            f"±{MAX_HEADING_SCALE:g}"
        )
    for key in ("level_roll", "level_pitch"):
        if abs(float(values[key])) > MAX_LEVEL_TILT:
            raise FuzzynavError(
                f"calibration {key} = {float(values[key]):g} rad: beyond ±30°; a sensor that "
                "tilted needs a mounting, not a level correction"
            )
    magnitude = cal.field_magnitude
    if magnitude == magnitude and not FIELD_RANGE[0] <= magnitude <= FIELD_RANGE[1]:
        raise FuzzynavError(
            f"calibration field_magnitude = {magnitude:g} µT: outside {FIELD_RANGE[0]:g}-"
            f"{FIELD_RANGE[1]:g} µT"
        )
    if cal.mounting is not None:
        c = np.asarray(cal.mounting, float)
        if c.shape != (3, 3) or not np.isfinite(c).all():
            raise FuzzynavError("calibration mounting: must be a 3 × 3 matrix of numbers")
        if np.abs(c @ c.T - np.eye(3)).max() > 1e-6 or np.linalg.det(c) < 0:
            raise FuzzynavError(
                f"calibration mounting = {c.tolist()}: must be a rotation (orthonormal, "
                "determinant +1)"
            )


def _fit_ellipse(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre c and shape M of the conic (p - c)ᵀ M (p - c) = 1 through 2-D points (LSQ)."""
    x, y = points[:, 0], points[:, 1]
    design = np.stack([x * x, x * y, y * y, x, y], axis=1)
    a, b, c, d, e = np.linalg.lstsq(design, np.ones_like(x), rcond=None)[0]
    shape = np.array([[a, b / 2.0], [b / 2.0, c]])
    try:
        centre = np.linalg.solve(2.0 * shape, -np.array([d, e]))
    except np.linalg.LinAlgError:  # a degenerate cloud (a stuck sensor): no conic through it
        raise FuzzynavError("the magnetometer samples do not outline an ellipse") from None
    scale = 1.0 + centre @ shape @ centre
    shape = shape / scale
    if np.any(np.linalg.eigvalsh(shape) <= 0.0):
        raise FuzzynavError("the magnetometer samples do not lie on an ellipse (fit is not one)")
    return centre, shape


def _sqrtm_spd(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    values, vectors = np.linalg.eigh(matrix)
    return vectors @ np.diag(np.sqrt(values)) @ vectors.T


def calibrate(
    log: SensorLog,
    *,
    expected_field: tuple[float, float, float] | None = None,
    declination: float | None = None,
    stopped: NDArray[np.bool_] | None = None,
    min_reference_speed: float = 2.0,
) -> Calibration:
    """Fit hard/soft iron (and eq. 6 when ``log`` has a reference with ``course``).

    Parameters
    ----------
    log : SensorLog
        A drive on level ground with heading diversity (the simulator's ``calibration`` scenario
        or one's own circles), with magnetometer.
    expected_field : (north, east, down) µT, optional
        The Earth field there. Default: the World Magnetic Model at the log's place and date when
        its metadata has them; otherwise the horizontal radius is taken from the fit and the
        vertical offset is left at 0 (unobservable from a level drive).
    declination : float, optional
        Declination (rad) added to the magnetic heading before eq. 6 (default: the WMM's, as
        above); without one, b_ψ absorbs it.
    stopped : ndarray of bool, optional
        Samples at rest, whose mean specific force gives the sensor's tilt on the level ground
        (``level_roll``, ``level_pitch``); default: the whole drive's mean specific force (then
        the level tilt is not recorded: a moving mean is not a rest).
    min_reference_speed : float
        Reference fixes slower than this (m/s) carry no course for eq. 6.

    Raises
    ------
    FuzzynavError
        No magnetometer, or too little heading diversity for the fit (says how much there was).
    """
    if not log.has_magnetometer:
        raise FuzzynavError(f"{log.metadata.source}: the log has no magnetometer to calibrate")
    if expected_field is None and declination is None:
        wmm = expected_field_for(log)
        if wmm is not None:
            expected_field, declination = wmm
    mag, acc = log.mag, log.acc
    rest = stopped if stopped is not None and stopped.any() else np.ones(len(log), bool)
    roll0, pitch0 = tilt_from_specific_force(acc[rest].mean(axis=0))
    level = dcm_from_euler(roll0[0], pitch0[0], 0.0)  # sensor/body -> level frame
    points = mag @ level.T
    _require_heading_diversity(log, rest if stopped is not None else None)
    try:
        centre, shape = _fit_ellipse(points[:, :2])
    except FuzzynavError:
        raise FuzzynavError(
            f"{log.metadata.source}: too little heading diversity for a hard/soft-iron fit: the "
            f"field samples do not outline an ellipse; drive full circles both ways"
        ) from None
    notes = []
    if expected_field is not None:
        horizontal = float(np.hypot(expected_field[0], expected_field[1]))
        vertical = float(expected_field[2])
        centre_z = float(points[:, 2].mean() - vertical)
    else:
        horizontal = float(1.0 / np.sqrt(np.linalg.eigvalsh(shape)).mean())
        vertical = float(points[:, 2].mean())
        centre_z = 0.0
        notes.append("no World Magnetic Model: field radius from the fit, vertical offset 0")
    correction2 = horizontal * _sqrtm_spd(shape)
    corrected = (points[:, :2] - centre) @ correction2.T
    angles = np.degrees(np.arctan2(corrected[:, 1], corrected[:, 0]))
    coverage = 10.0 * np.unique(np.floor((angles + 180.0) / 10.0)).size
    radius = np.hypot(corrected[:, 0], corrected[:, 1])
    residual = float(np.sqrt(np.mean((radius - horizontal) ** 2)))
    if coverage < MIN_HEADING_COVERAGE_DEG:
        raise FuzzynavError(
            f"{log.metadata.source}: too little heading diversity for a hard/soft-iron fit: the "
            f"drive covers {coverage:.0f}° of 360° (needs {MIN_HEADING_COVERAGE_DEG:.0f}°); drive "
            f"full circles both ways (the 'calibration' scenario shows how)"
        )
    soft_level = np.eye(3)
    soft_level[:2, :2] = correction2  # maps the ellipse onto the circle of the horizontal field
    # in sensor axes: m_cal = Lᵀ S (L m - c) = (Lᵀ S L)(m - Lᵀ c)
    soft = level.T @ soft_level @ level
    hard = level.T @ np.array([centre[0], centre[1], centre_z])
    calibration = Calibration(
        hard_iron=tuple(float(v) for v in hard),
        soft_iron=tuple(tuple(float(v) for v in row) for row in soft),
        field_magnitude=float(np.hypot(horizontal, vertical)),
        level_roll=float(roll0[0]) if stopped is not None and stopped.any() else 0.0,
        level_pitch=float(pitch0[0]) if stopped is not None and stopped.any() else 0.0,
        declination_included=declination is not None,
        quality={
            "heading_coverage_deg": float(coverage),
            "horizontal_residual_uT": residual,
            "horizontal_field_uT": horizontal,
            "samples": len(log),
            "notes": notes,
        },
    )
    if log.reference is not None and "course" in log.reference:
        calibration = fit_heading_error(
            log,
            calibration,
            declination=declination or 0.0,
            tilt=(roll0[0], pitch0[0]),
            min_speed=min_reference_speed,
        )
    return calibration


def heading_coverage_deg(yaw: NDArray[np.float64]) -> float:
    """How much of the compass (deg of 360, in 10° bins) the headings ``yaw`` (rad) visit."""
    return 10.0 * np.unique(np.floor(np.mod(np.degrees(yaw), 360.0) / 10.0)).size


def _require_heading_diversity(log: SensorLog, stopped: NDArray[np.bool_] | None) -> None:
    """Refuse a drive whose gyro-integrated heading covers less than 270° (10° bins).

    The gyro's bias is taken from the stopped samples when they are given.
    """
    rate_z = log.gyr[:, 2]
    bias = float(rate_z[stopped].mean()) if stopped is not None and stopped.any() else 0.0
    t = log.t
    yaw = cumulative_trapezoid(rate_z - bias, t)
    coverage = heading_coverage_deg(yaw)
    if coverage < MIN_HEADING_COVERAGE_DEG:
        raise FuzzynavError(
            f"{log.metadata.source}: too little heading diversity for a hard/soft-iron fit: the "
            f"drive covers {coverage:.0f}° of 360° (needs {MIN_HEADING_COVERAGE_DEG:.0f}°); drive "
            f"full circles both ways (the 'calibration' scenario shows how)"
        )


def fit_heading_error(
    log: SensorLog,
    calibration: Calibration,
    *,
    declination: float,
    tilt: tuple[float, float],
    min_speed: float = 2.0,
) -> Calibration:
    """Least-squares b_ψ, s_ψ of eq. 6 against the reference course while moving.

    ψ̂ is the tilt-compensated heading of the calibrated field (1-s means) plus ``declination``;
    the residual wrap(ψ_ref − ψ̂) is fitted by b_ψ + s_ψ ψ̂ on samples whose field magnitude is
    within 10 % of the calibration's (no disturbance).
    """
    from dataclasses import replace

    ref = log.reference
    t = log.t
    fixes = ref[ref["speed"] >= min_speed] if "speed" in ref else ref
    if len(fixes) < 10:
        return replace(
            calibration,
            quality={
                **calibration.quality,
                "notes": [
                    *calibration.quality.get("notes", []),
                    "eq. 6 not fitted: fewer than 10 moving reference fixes",
                ],
            },
        )
    rate = log.metadata.rate_hz
    window = samples(1.0, rate)
    kernel = np.ones(window) / window
    mag = np.stack(
        [np.convolve(c, kernel, mode="same") for c in calibration.apply(log.mag).T], axis=1
    )
    index = np.clip(np.searchsorted(t, fixes["t"].to_numpy()), 0, len(t) - 1)
    m = mag[index]
    good = np.abs(np.linalg.norm(m, axis=1) / calibration.field_magnitude - 1.0) < 0.1
    psi_hat = np.mod(
        magnetic_heading(m, np.full(len(m), tilt[0]), np.full(len(m), tilt[1])) + declination,
        2.0 * np.pi,
    )
    residual = wrap_angle(fixes["course"].to_numpy() - psi_hat)
    design = np.stack([np.ones(good.sum()), psi_hat[good]], axis=1)
    (bias, scale), *_ = np.linalg.lstsq(design, residual[good], rcond=None)
    fitted = residual[good] - design @ [bias, scale]
    return replace(
        calibration,
        heading_bias=float(bias),
        heading_scale=float(scale),
        quality={
            **calibration.quality,
            "eq6_points": int(good.sum()),
            "eq6_residual_deg": float(np.degrees(fitted.std())),
        },
    )


def expected_field_for(log: SensorLog) -> tuple[tuple[float, float, float], float] | None:
    """(north, east, down) µT and declination (rad) from the WMM at the log's place and date."""
    from fuzzynav.geomagnetism import earth_field

    place, date = log.metadata.place, log.metadata.date
    if place is None or date is None:
        return None
    if not isinstance(date, _dt.date):
        return None
    earth = earth_field(place.lat_deg, place.lon_deg, place.alt_m, date)
    return (earth.north, earth.east, earth.down), earth.declination
