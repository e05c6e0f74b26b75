"""Benchmark: the batch and online estimators on a 1-hour 100 Hz log, the fuzzy engine alone,
and the peers' per-sample filters on the same samples.

Issue 3's targets on a 2-core machine like CI's: the estimator (fused + baseline) on 360,000
samples in under 1 s; the fuzzy engine at 2,000,000 samples/s or more. Issue 10's, on one core:
the online estimator (fused + baseline) at 10 M samples/s or more; ``update`` at 200 k samples/s
with 100-sample chunks and 5 M/s with 10,000-sample chunks; the fuzzy engine at 10 M
evaluations/s. scikit-fuzzy's rate on the same inputs, imufusion's per-sample loop (``Bias`` and
``Ahrs.update_no_magnetometer``) and ahrs' Madgwick are measured in the same run; the peers come
with ``pip install 'fuzzynav[peers]'``, and without it they are skipped with a note. Compilation
(numba, cached on disk after the first run) is excluded by a warm-up on a short log, and printed.

    python benchmarks/estimator_speed.py
"""

from __future__ import annotations

import time
from dataclasses import replace

import numba
import numpy as np

from fuzzynav.estimator import estimate
from fuzzynav.estimator._kernels import full_rates
from fuzzynav.estimator.fuzzy import FuzzyEngine, to_skfuzzy
from fuzzynav.sim import SimulationSettings, named_scenario, simulate

ESTIMATOR_TARGET_S = 1.0
FUZZY_TARGET = 2_000_000
ONLINE_TARGET = 10_000_000  # fused + baseline, one core (issue 10)
UPDATE_TARGETS = {100: 200_000, 10_000: 5_000_000}
FUZZY_ONE_CORE_TARGET = 10_000_000


def status(rate: float, target: float) -> str:
    return "met" if rate >= target else "MISSED"


def online_rates(log) -> None:
    """The online estimator on ``log``: one call, then 100- and 10,000-sample chunks."""
    from fuzzynav.estimator.online import OnlineEstimator

    t, acc, gyr, mag = log.t, log.acc, log.gyr, log.mag
    n = t.size

    def feed(chunk: int) -> None:
        est = OnlineEstimator(metadata=log.metadata, baseline=True)
        for a in range(0, n, chunk):
            est.update(t[a : a + chunk], acc[a : a + chunk], gyr[a : a + chunk], mag[a : a + chunk])
        est.finish()

    feed(n)  # loads the compiled kernel
    seconds = best_of(3, lambda: feed(n))
    print(
        f"online estimator (fused + baseline), one call, {n:,} samples: {seconds:.3f} s "
        f"({n / seconds / 1e6:.2f} M samples/s; target >= {ONLINE_TARGET / 1e6:g} M/s: "
        f"{status(n / seconds, ONLINE_TARGET)})"
    )
    for chunk, target in UPDATE_TARGETS.items():
        seconds = best_of(1, lambda chunk=chunk: feed(chunk))
        rate = n / seconds
        print(
            f"  update() in {chunk:,}-sample chunks: {rate / 1e6:.3f} M samples/s "
            f"(target >= {target / 1e6:g} M/s: {status(rate, target)})"
        )


def closed_rates(log) -> None:
    """Mode "closed" (the online estimator with each segment closed on its stop): one call and
    100-sample chunks. No target of its own; the online pass is its floor."""
    from fuzzynav.estimator.online import OnlineEstimator

    t, acc, gyr, mag = log.t, log.acc, log.gyr, log.mag
    n = t.size

    def feed(chunk: int) -> None:
        est = OnlineEstimator(metadata=log.metadata, baseline=True, closing=True)
        for a in range(0, n, chunk):
            est.update(t[a : a + chunk], acc[a : a + chunk], gyr[a : a + chunk], mag[a : a + chunk])
        est.finish()

    whole = n / best_of(3, lambda: feed(n))
    chunked = n / best_of(1, lambda: feed(100))
    print(
        f"closed (online + each segment closed on its stop), one call: {whole / 1e6:.2f} M "
        f"samples/s; update() in 100-sample chunks: {chunked / 1e6:.3f} M samples/s"
    )


@numba.njit(cache=True)
def _two_heun_steps(t, gyr):
    """The fused and the gyro-only attitude of the online pass alone: two Heun steps of the full
    eq. 1-3 per sample (``_kernels.full_rates``), nothing else."""
    fused = np.zeros(3)
    gyro = np.zeros(3)
    for i in range(1, t.shape[0]):
        dt = t[i] - t[i - 1]
        for a in (fused, gyro):
            r0, r1, r2 = full_rates(a[0], a[1], gyr[i - 1, 0], gyr[i - 1, 1], gyr[i - 1, 2])
            q0, q1, q2 = full_rates(a[0] + dt * r0, a[1] + dt * r1, gyr[i, 0], gyr[i, 1], gyr[i, 2])
            a[0] += 0.5 * dt * (r0 + q0)
            a[1] += 0.5 * dt * (r1 + q1)
            a[2] += 0.5 * dt * (r2 + q2)
    return fused[2] + gyro[2]


def attitude_ceiling(log) -> None:
    """How fast the online pass could be if it did nothing but its two attitude integrations."""
    _two_heun_steps(log.t[:10], log.gyr[:10])
    seconds = best_of(3, lambda: _two_heun_steps(log.t, log.gyr))
    print(
        f"  ceiling: the fused and gyro-only eq. 1-3 integrations alone (two Heun steps per "
        f"sample, 8 sines, cosines and tangents): {log.t.size / seconds / 1e6:.1f} M samples/s"
    )


def peer_rates(log, limit: int = 200_000) -> None:
    """imufusion's and ahrs' per-sample filters on the first ``limit`` samples of ``log``."""
    t, acc, gyr = log.t[:limit], log.acc[:limit], log.gyr[:limit]
    period = float(np.median(np.diff(t)))
    try:
        import imufusion
    except ImportError:
        print("imufusion: not installed (pip install 'fuzzynav[peers]') - skipped")
    else:
        gyr_deg, acc_g = np.degrees(gyr), -acc / 9.80665

        def fusion() -> None:
            settings = imufusion.BiasSettings()
            settings.sample_rate = round(1.0 / period)
            bias = imufusion.Bias()
            bias.set_settings(settings)
            ahrs = imufusion.Ahrs()
            ahrs_settings = imufusion.AhrsSettings()
            ahrs_settings.sample_rate = round(1.0 / period)
            ahrs.set_settings(ahrs_settings)
            for k in range(t.size):
                ahrs.update_no_magnetometer(bias.update(gyr_deg[k]), acc_g[k])
                ahrs.get_quaternion()

        seconds = best_of(1, fusion)
        print(f"imufusion Bias + Ahrs per sample: {t.size / seconds / 1e6:.2f} M samples/s")
    try:
        from ahrs.filters import Madgwick
    except ImportError:
        print("ahrs: not installed (pip install 'fuzzynav[peers]') - skipped")
    else:
        seconds = best_of(1, lambda: Madgwick(gyr=gyr, acc=-acc, frequency=1.0 / period))
        rate = t.size / seconds / 1e6
        print(f"ahrs Madgwick (its own loop over the arrays): {rate:.3f} M samples/s")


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

    online_rates(drive.log)
    closed_rates(drive.log)
    attitude_ceiling(drive.log)
    peer_rates(drive.log)

    engine = FuzzyEngine()
    samples = np.random.default_rng(0).uniform(0.0, 5.0, (2_000_000, 3))
    engine.evaluate(samples[:100])
    engine.rate(samples[:100])
    seconds = best_of(3, lambda: engine.rate(samples))
    full = best_of(3, lambda: engine.evaluate(samples))
    rate = samples.shape[0] / seconds
    print(
        f"fuzzy engine (FuzzyEngine.rate, one core): {rate / 1e6:.2f} M samples/s on "
        f"{samples.shape[0]:,} AJ triples (target >= {FUZZY_TARGET / 1e6:g} M/s: "
        f"{status(rate, FUZZY_TARGET)}; >= {FUZZY_ONE_CORE_TARGET / 1e6:g} M/s: "
        f"{status(rate, FUZZY_ONE_CORE_TARGET)}); with every rule's and set's strength "
        f"(FuzzyEngine.evaluate): {samples.shape[0] / full / 1e6:.2f} M/s"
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
