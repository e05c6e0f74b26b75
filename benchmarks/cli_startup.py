"""Benchmark: how fast ``fuzzynav --help`` answers (heavy modules are imported lazily).

Issue 2's target: well under a second. Prints the median of 10 runs in a fresh interpreter.

    python benchmarks/cli_startup.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

RUNS = 10
TARGET_S = 0.5


def main() -> None:
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "fuzzynav", "--help"], check=True, capture_output=True
        )
        times.append(time.perf_counter() - start)
    median = statistics.median(times)
    verdict = "met" if median < TARGET_S else "MISSED"
    print(
        f"fuzzynav --help: median {median * 1000:.0f} ms over {RUNS} runs, "
        f"max {max(times) * 1000:.0f} ms (target < {TARGET_S * 1000:.0f} ms: {verdict})"
    )


if __name__ == "__main__":
    main()
