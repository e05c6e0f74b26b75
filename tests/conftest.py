"""Shared fixtures: the real recorded drives in ../shared/data (skipped when absent), and a
simulated urban drive written as a canonical log."""

from __future__ import annotations

from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def cloudpose_dir() -> Path:
    """The cloudpose iPhone + CAN drive; tests using it skip when ../shared/data is absent."""
    folder = SHARED_DATA / "cloudpose_dataset1"
    if not (folder / "dataset1_phone.csv").is_file():
        pytest.skip(f"real data not present at {folder} (it sits beside the checkout in CI)")
    return folder


@pytest.fixture(scope="session")
def husky_bag() -> Path:
    """The robot_localization Husky ROS 1 bag; tests using it skip when ../shared/data is
    absent."""
    bag = SHARED_DATA / "robot_localization_husky" / "test1.bag"
    if not bag.is_file():
        pytest.skip(f"real data not present at {bag} (it sits beside the checkout in CI)")
    return bag


@pytest.fixture(scope="session")
def urban_log_dir(tmp_path_factory) -> Path:
    """A simulated urban drive at 50 Hz (seed 4) with its truth, as a canonical log on disk."""
    from fuzzynav.sim import SimulationSettings, simulate
    from fuzzynav.tables import write_log, write_table

    drive = simulate("urban", SimulationSettings(seed=4, rate_hz=50.0))
    directory = tmp_path_factory.mktemp("urban") / "log"
    write_log(drive.log, directory)
    write_table(drive.truth, directory / "truth.csv")
    return directory
