"""Benchmark: the online estimator's memory on a long log, through ``fuzzynav run --online``,
``fuzzynav run --mode closed`` and ``fuzzynav follow``.

Issue 10's target: a 24-h, 100 Hz log (8.64 M samples) estimated online in at most 300 MB of
peak RSS. A simulated 15-minute ``urban`` drive at 100 Hz is repeated, end to end, until the log
lasts ``--hours``, and written in chunks as a canonical log (``imu.csv``, about 1 GB for 24 h,
and with ``--reference`` its 1 Hz ``reference.csv``) in a temporary folder. Each command then
runs in a child process under ``/usr/bin/time -v`` (or, without it, with the children's
``getrusage``), and its peak RSS, run time and rows are printed. The folder is removed
afterwards.

    python benchmarks/online_memory.py [--hours 24] [--reference] [--keep DIR]

``--keep DIR`` writes the log into DIR and keeps it (docs/architecture.md gives the command).
"""

from __future__ import annotations

import argparse
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fuzzynav.sim import SimulationSettings, simulate

TARGET_MB = 300.0


def write_long_log(folder: Path, hours: float, reference: bool) -> int:
    """A canonical log of the urban drive repeated for ``hours``; returns its IMU rows."""
    drive = simulate("urban", SimulationSettings(rate_hz=100.0, seed=1))
    imu = drive.log.imu
    block = imu.to_numpy()
    span = float(block[-1, 0] - block[0, 0]) + 0.01
    repeats = int(np.ceil(hours * 3600.0 / span))
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "imu.csv", "w", encoding="utf-8") as f:
        f.write(",".join(imu.columns) + "\n")
        for k in range(repeats):
            rows = block.copy()
            rows[:, 0] = rows[:, 0] - block[0, 0] + k * span
            np.savetxt(f, rows, fmt="%.6f", delimiter=",")
    if reference:
        ref = drive.log.reference
        fixes = ref.to_numpy()
        with open(folder / "reference.csv", "w", encoding="utf-8") as f:
            f.write(",".join(ref.columns) + "\n")
            for k in range(repeats):
                rows = fixes.copy()
                rows[:, 0] = rows[:, 0] - block[0, 0] + k * span
                np.savetxt(f, rows[rows[:, 0] < (k + 1) * span], fmt="%.9g", delimiter=",")
    return repeats * len(block)


def measured(command: list[str], stdout) -> tuple[int, float, float]:
    """Exit status, seconds and peak RSS (MB) of ``command``."""
    timer = shutil.which("time") or ("/usr/bin/time" if Path("/usr/bin/time").exists() else None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    if timer:
        done = subprocess.run(
            [timer, "-v", *command], stdout=stdout, stderr=subprocess.PIPE, text=True, check=False
        )
        seconds = time.perf_counter() - start
        found = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
        if found:
            return done.returncode, seconds, int(found.group(1)) / 1024.0
    else:
        done = subprocess.run(command, stdout=stdout, check=False)
        seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # kB on Linux, a running max
    return done.returncode, seconds, max(before, after) / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=24.0)
    parser.add_argument("--reference", action="store_true", help="write a 1 Hz reference too")
    parser.add_argument("--keep", type=Path, help="write the log here and keep it")
    parser.add_argument("--only", choices=("run", "closed", "follow"), help="measure one command")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.keep or Path(scratch) / "log"
        start = time.perf_counter()
        rows = write_long_log(folder, args.hours, args.reference)
        size = (folder / "imu.csv").stat().st_size / 1e9
        print(f"wrote {rows:,} rows ({args.hours:g} h at 100 Hz), {size:.2f} GB, in "
              f"{time.perf_counter() - start:.0f} s under {folder}")  # fmt: skip
        fuzzynav = [sys.executable, "-m", "fuzzynav", "-q"]
        commands = {
            "run": [*fuzzynav, "run", "--online", str(folder), "--out", f"{scratch}/out"],
            "closed": [
                *fuzzynav,
                "run",
                "--mode",
                "closed",
                str(folder),
                "--out",
                f"{scratch}/closed",
            ],
            "follow": [*fuzzynav, "follow", str(folder / "imu.csv"), "--idle", "0.5"],
        }
        for name, command in commands.items():
            if args.only and name != args.only:
                continue
            with open(Path(scratch) / "stdout.txt", "w", encoding="utf-8") as out:
                status, seconds, peak = measured(command, out)
            verdict = "met" if peak <= TARGET_MB and status == 0 else "MISSED"
            shown = " ".join(["fuzzynav", *command[4:]])
            print(
                f"{shown}: exit {status}, {seconds:.0f} s ({rows / seconds / 1e3:.0f} k samples/s, "
                f"CSV in and out); peak RSS {peak:.0f} MB (target <= {TARGET_MB:g} MB: {verdict})"
            )
            if status != 0:
                print((Path(scratch) / "stdout.txt").read_text()[-2000:])


if __name__ == "__main__":
    main()
