"""The real drives in ../shared/data, read by fuzzynav's own readers with ``--format`` and no hand
conversion (issue 9's acceptance). Nothing here is copied from the data."""

from __future__ import annotations

from pathlib import Path

from fuzzynav.readers import read
from fuzzynav.sensorlog import SensorLog

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
COMMA = SHARED_DATA / "comma2k19_example1"
NUANCE = SHARED_DATA / "nuance_ruggles_circles" / "data_going_in_circles.csv"


def comma2k19() -> SensorLog:
    """The comma2k19 RAV4 minute: 104 Hz IMU in [forward, right, down], u-blox reference and CAN
    speed; its magnetometer is left out by the reader (its axes are not the IMU's)."""
    return read(COMMA, fmt="comma2k19")


def nuance() -> SensorLog:
    """The NUANCE car round Ruggles Circle: VN-100 at 40 Hz, GPS moved onto the IMU clock."""
    return read(NUANCE, fmt="nuance")
