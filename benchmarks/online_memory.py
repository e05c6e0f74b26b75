"""Benchmark: the online estimator's memory on a long log, through ``fuzzynav follow``.

Issue 10's target: a 24-h, 100 Hz log (8.64 M samples) estimated online in at most 300 MB of
peak RSS. A simulated 15-minute ``urban`` drive at 100 Hz is repeated, end to end, until the log
lasts ``--hours``, written as a canonical ``imu.csv`` in a temporary folder (about 1 GB for 24 h),
and piped through ``fuzzynav follow`` in a child process whose peak RSS, run time and rows are
printed. The file is removed afterwards.

    python benchmarks/online_memory.py [--hours 24]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fuzzynav.sim import SimulationSettings, simulate

TARGET_MB = 300.0


def write_long_log(path: Path, hours: float) -> int:
    """An ``imu.csv`` of the urban drive repeated for ``hours``; returns its rows."""
    drive = simulate("urban", SimulationSettings(rate_hz=100.0, seed=1))
    imu = drive.log.imu
    columns = list(imu.columns)
    block = imu.to_numpy()
    span = float(block[-1, 0] - block[0, 0]) + 0.01
    repeats = int(np.ceil(hours * 3600.0 / span))
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(columns) + "\n")
        for k in range(repeats):
            rows = block.copy()
            rows[:, 0] = rows[:, 0] - block[0, 0] + k * span
            np.savetxt(f, rows, fmt="%.6f", delimiter=",")
    return repeats * len(block)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=24.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "imu.csv"
        start = time.perf_counter()
        rows = write_long_log(path, args.hours)
        size = path.stat().st_size / 1e9
        print(f"wrote {rows:,} rows ({args.hours:g} h at 100 Hz), {size:.2f} GB, in "
              f"{time.perf_counter() - start:.0f} s")  # fmt: skip
        start = time.perf_counter()
        with open(Path(folder) / "estimates.csv", "w", encoding="utf-8") as out:
            done = subprocess.run(
                [sys.executable, "-m", "fuzzynav", "-q", "follow", str(path), "--idle", "0.5"],
                stdout=out,
                check=False,
            )
        seconds = time.perf_counter() - start
        with open(Path(folder) / "estimates.csv", encoding="utf-8") as result:
            written = sum(1 for _ in result) - 1
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # kB on Linux
    verdict = "met" if peak <= TARGET_MB and done.returncode == 0 else "MISSED"
    print(
        f"fuzzynav follow: exit {done.returncode}, {written:,} estimate rows in {seconds:.0f} s "
        f"({rows / seconds / 1e3:.0f} k samples/s, parsing and writing CSV included); peak RSS "
        f"{peak:.0f} MB (target <= {TARGET_MB:g} MB: {verdict})"
    )


if __name__ == "__main__":
    main()
