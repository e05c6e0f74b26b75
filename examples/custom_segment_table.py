"""Write your own drive as a segment table (TOML) and simulate it with a phone-grade IMU.

Run: python examples/custom_segment_table.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from fuzzynav.sim import SimulationSettings, load_scenario, simulate

TABLE = """
[scenario]
name = "school run"
place = { lat_deg = 52.52, lon_deg = 13.40, alt_m = 40.0 }
date = 2027-09-01
initial_heading_deg = 45.0

[[segment]]
kind = "stop"
duration = 15

[[segment]]
kind = "accelerate"
speed = 12
accel = 1.8

[[segment]]
kind = "grade"
grade = 4
distance = 80

[[segment]]
kind = "turn"
direction = "right"
angle = 90
radius = 20

[[segment]]
kind = "lane_change"
direction = "left"
width = 3.5
duration = 4

[[segment]]
kind = "brake"
accel = 2.5

[[segment]]
kind = "stop"
duration = 30
engine = "off"
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "school_run.toml"
        path.write_text(TABLE)
        drive = simulate(load_scenario(path), SimulationSettings(grade="phone", rate_hz=50, seed=2))
        files = drive.write(Path(tmp) / "out")
        print(
            f"{drive.scenario.name}: {drive.kinematics.t[-1]:.1f} s, {drive.distance:.0f} m, "
            f"declination {drive.earth.declination * 57.2958:.2f} deg ({drive.earth.model})"
        )
        print("wrote", ", ".join(f.name for f in files))


if __name__ == "__main__":
    main()
