"""Simulate the paper's test drive, write it, read it back and look at what was recorded.

Run: python examples/simulate_paper_drive.py [OUT_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import fuzzynav
from fuzzynav.sim import SimulationSettings, simulate


def main(out: Path) -> None:
    drive = simulate("paper", SimulationSettings(seed=1, sensor_seed=0, grade="mt9"))
    drive.write(out)
    log = fuzzynav.read_log(out)
    print(log)

    t_end = float(drive.kinematics.t[-1])
    inner = [(a, b) for a, b in drive.stops if a > 0.0 and b < t_end]
    print(f"{t_end:.0f} s, {drive.distance:.0f} m, {len(inner)} stops during the drive:")
    for a, b in inner:
        print(f"  stopped {a:6.1f}-{b:6.1f} s ({b - a:4.1f} s)")

    # At rest the accelerometers sense gravity only: the tilt of eq. 4-5 (with cos θ).
    still = drive.truth["t"] < 25.0
    f = log.acc[still].mean(axis=0)
    pitch = np.degrees(np.arcsin(f[0] / np.linalg.norm(f)))
    roll = np.degrees(-np.arcsin(f[1] / (np.linalg.norm(f) * np.cos(np.radians(pitch)))))
    print(
        f"tilt from the first 25 s at rest: roll {roll:+.2f} deg, pitch {pitch:+.2f} deg "
        f"(truth 0, 0; the difference is accelerometer bias and misalignment)"
    )

    # Integrating the raw gyro z while parked shows the drift the paper's stops correct.
    bias = log.gyr[still, 2].mean()
    print(
        f"gyro z bias at rest: {np.degrees(bias):+.3f} deg/s -> "
        f"{np.degrees(bias) * t_end:+.0f} deg of heading drift over the drive if uncorrected"
    )


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp))
