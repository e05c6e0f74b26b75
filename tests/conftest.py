"""Shared fixtures: the real recorded drives in ../shared/data (skipped when absent)."""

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
