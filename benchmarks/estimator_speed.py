"""Benchmark: the batch estimator on a 1-hour 100 Hz log, and the fuzzy engine alone.

Issue 3's targets on a 2-core machine like CI's: the estimator (fused + baseline) on 360,000
samples in under 1 s; the fuzzy engine at 2,000,000 samples/s or more. scikit-fuzzy's rate on the
same inputs is measured in the same run for comparison. Compilation (numba, cached on disk after
the first run) is excluded by a warm-up on a short log, and printed.

    python benchmarks/estimator_speed.py
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from fuzzynav.estimator import estimate
from fuzzynav.estimator.fuzzy import FuzzyEngine, to_skfuzzy
from fuzzynav.sim import SimulationSettings, named_scenario, simulate

ESTIMATOR_TARGET_S = 1.0
FUZZY_TARGET = 2_000_000


def best_of(runs: int, work) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def skfuzzy_rate(samples: np.ndarray) -> float | None:
    try:
        simulation, labels = to_skfuzzy(FuzzyEngine().settings)
    except ImportError:
        return None

    def run() -> None:
        for label, column in zip(labels, samples.T, strict=True):
            simulation.input[label] = column
        simulation.compute()

    return samples.shape[0] / best_of(1, run)


def main() -> None:
    start = time.perf_counter()
    warm = simulate("paper", SimulationSettings(rate_hz=100.0))
    estimate(warm.log)
    print(f"warm-up (simulation, imports, compiled kernels): {time.perf_counter() - start:.2f} s")

    urban = named_scenario("urban")
    hour = replace(urban, name="urban-1h", segments=urban.segments * 4)
    drive = simulate(hour, SimulationSettings(rate_hz=100.0, seed=1))
    n = len(drive.log)
    seconds = best_of(3, lambda: estimate(drive.log))
    verdict = "met" if seconds < ESTIMATOR_TARGET_S else "MISSED"
    print(
        f"estimator (fused + baseline), 1-hour drive at 100 Hz, {n:,} samples: {seconds:.3f} s "
        f"({n / seconds / 1e6:.2f} M samples/s; target < {ESTIMATOR_TARGET_S:g} s: {verdict})"
    )

    engine = FuzzyEngine()
    samples = np.random.default_rng(0).uniform(0.0, 5.0, (2_000_000, 3))
    engine.evaluate(samples[:100])
    seconds = best_of(3, lambda: engine.evaluate(samples))
    rate = samples.shape[0] / seconds
    verdict = "met" if rate >= FUZZY_TARGET else "MISSED"
    print(
        f"fuzzy engine: {rate / 1e6:.2f} M samples/s on {samples.shape[0]:,} AJ triples "
        f"(target >= {FUZZY_TARGET / 1e6:g} M/s: {verdict})"
    )
    reference = skfuzzy_rate(samples[:5000])
    if reference is None:
        print("scikit-fuzzy: not installed (pip install -e '.[test]') - no comparison")
    else:
        print(
            f"scikit-fuzzy control API, same inputs (5,000 of them, array mode): "
            f"{reference:,.0f} samples/s - fuzzynav is {rate / reference:,.0f}x faster"
        )


if __name__ == "__main__":
    main()
