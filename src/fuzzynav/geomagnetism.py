"""Earth's magnetic field from the World Magnetic Model (via the maintained ``pygeomag``)."""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fuzzynav.errors import ScenarioError


@dataclass(frozen=True)
class EarthField:
    """The main field at a place and date.

    Attributes
    ----------
    north, east, down : float
        Field components in the navigation frame (µT, NED, relative to true north).
    declination : float
        Angle from true north to magnetic north, east positive (rad).
    inclination : float
        Dip angle below the horizontal (rad).
    model : str
        Model name, e.g. ``"WMM-2025"``.
    """

    north: float
    east: float
    down: float
    declination: float
    inclination: float
    model: str

    @property
    def vector_n(self) -> NDArray[np.float64]:
        """Field in NED (µT), shape (3,)."""
        return np.array([self.north, self.east, self.down])

    @property
    def total(self) -> float:
        """Total intensity (µT)."""
        return float(np.linalg.norm(self.vector_n))


def decimal_year(date: _dt.date) -> float:
    """Decimal year of a date (the WMM's time argument)."""
    start = _dt.date(date.year, 1, 1)
    days = (_dt.date(date.year + 1, 1, 1) - start).days
    return date.year + (date - start).days / days


def earth_field(lat_deg: float, lon_deg: float, alt_m: float, date: _dt.date) -> EarthField:
    """Main field from the World Magnetic Model whose life span covers ``date``.

    Parameters
    ----------
    lat_deg, lon_deg : float
        Geodetic latitude and longitude (deg, WGS84).
    alt_m : float
        Height above the ellipsoid (m).
    date : datetime.date
        Must lie within a shipped model's five-year life span (2010-2030 with pygeomag 1.1).

    Returns
    -------
    EarthField
    """
    from pygeomag import GeoMag

    year = decimal_year(date)
    try:
        model = GeoMag(base_year=min(int(year), 2029))
        lo, hi = model.life_span
        if not lo <= year <= hi:
            raise ValueError
        result = model.calculate(glat=lat_deg, glon=lon_deg, alt=alt_m / 1000.0, time=year)
    except (ValueError, FileNotFoundError, KeyError):
        raise ScenarioError(
            f"date {date.isoformat()} is outside the World Magnetic Models shipped with pygeomag "
            f"(2010-2030); choose a date in that range"
        ) from None
    return EarthField(
        north=result.x / 1000.0,
        east=result.y / 1000.0,
        down=result.z / 1000.0,
        declination=math.radians(result.d),
        inclination=math.radians(result.i),
        model=str(model.model),
    )
