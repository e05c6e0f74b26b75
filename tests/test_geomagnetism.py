"""World Magnetic Model field used by the simulator."""

from __future__ import annotations

import datetime as dt
import math

import pytest

from fuzzynav.errors import ScenarioError
from fuzzynav.geomagnetism import decimal_year, earth_field


def test_seattle_declination_matches_the_published_wmm2025_example() -> None:
    """pygeomag's documented WMM-2025 value at the Space Needle, 2025.25: 15.0656 deg."""
    date = dt.date(2025, 4, 2)  # decimal year 2025.25
    assert decimal_year(date) == pytest.approx(2025.25, abs=1e-3)
    field = earth_field(47.6205, -122.3493, 0.0, date)
    assert math.degrees(field.declination) == pytest.approx(15.0656, abs=0.01)


def test_calgary_field_is_consistent() -> None:
    field = earth_field(51.0794, -114.1337, 1110.0, dt.date(2026, 6, 15))
    assert 50.0 < field.total < 60.0  # µT
    assert math.atan2(field.east, field.north) == pytest.approx(field.declination, abs=1e-9)
    horizontal = math.hypot(field.north, field.east)
    assert math.atan2(field.down, horizontal) == pytest.approx(field.inclination, abs=1e-6)
    assert 10.0 < math.degrees(field.declination) < 16.0  # east declination in southern Alberta


def test_dates_outside_the_shipped_models_are_refused() -> None:
    with pytest.raises(ScenarioError, match="outside the World Magnetic Models"):
        earth_field(51.0, -114.0, 0.0, dt.date(2031, 1, 1))
    with pytest.raises(ScenarioError, match="outside"):
        earth_field(51.0, -114.0, 0.0, dt.date(2004, 6, 1))
