"""Benchmark: simulate a 1-hour drive at 100 Hz (360,000 samples) and write its files.

Issue 2's target: under 10 s on a 2-core machine like CI's. Prints the time of each part.

    python benchmarks/simulate_speed.py
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace

from fuzzynav.sim import SimulationSettings, named_scenario, simulate
from fuzzynav.sim.trajectory import compile_scenario

TARGET_S = 10.0


def one_hour_scenario():
    urban = named_scenario("urban")  # 15 min, starts and ends stopped
    return replace(urban, name="urban-1h", segments=urban.segments * 4)


def main() -> None:
    scenario = one_hour_scenario()
    minutes = compile_scenario(scenario).total_duration / 60.0
    settings = SimulationSettings(rate_hz=100.0, seed=1)
    simulate(named_scenario("paper"))  # warm up imports and the WMM coefficients
    start = time.perf_counter()
    drive = simulate(scenario, settings)
    simulated = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        drive.write(out)
        written = time.perf_counter() - start
    total = simulated + written
    print(f"1-hour drive at 100 Hz: {len(drive.truth):,} samples ({minutes:.1f} min)")
    print(f"  simulate          {simulated:6.2f} s")
    print(f"  write 5 files     {written:6.2f} s")
    print(
        f"  total             {total:6.2f} s   (target < {TARGET_S:.0f} s: "
        f"{'met' if total < TARGET_S else 'MISSED'})"
    )


if __name__ == "__main__":
    main()
