"""Robustness matrix: every scenario × vehicle × grade, seeds 1-5, as a new user would run it.

Issue 8's acceptance. Each drive is simulated (sensor seed 0, run seed ``seed``) at its vehicle's
typical IMU rate and estimated with the default settings and no calibration file, as a user with a
fresh log would run ``fuzzynav run``; it is scored against truth at 1 Hz. Printed per scenario,
vehicle and grade, over the seeds: false stops (total), missed stops of 3 s or more (total of how
many), fused and gyro-only heading RMS with each heading aligned to truth at the first fix, as the
kept-aside drives are measured (worst seed), the worst fused-minus-gyro heading RMS, max
|pitch| and |roll| error of the fused estimate and of the gyros alone (worst seed), speed RMS and
final position error (median). Rows whose fused tilt is worse than the gyros' alone on some seed
are listed after the acceptance, which does not score them (issue 8's criteria do not).

A combination the vehicle cannot drive (the robot on a road drive, a car on the robot's spins) is
listed as such, with the reason. ``static`` is not a drive (two hours parked) and is left out.

    python benchmarks/robustness.py [--seeds 5] [--first-seed 1] [--jobs 2] [--scenarios a,b]
        [--vehicles a,b] [--grades a,b] [--rates compact=10,sedan=50] [--mode online|closed]
        [--steering 0.1]

``--first-seed`` and ``--rates`` check the thresholds on drives they were not chosen on (other
seeds, other IMU rates); ``--steering`` on roads driven as a person drives them, with the lane
keeping's yaw wander (:mod:`fuzzynav.sim.steering`).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from fuzzynav.errors import ScenarioError
from fuzzynav.estimator import estimate
from fuzzynav.scoring import Robustness, robustness
from fuzzynav.sim import GRADES, SCENARIOS, VEHICLES, SimulationSettings, simulate

#: IMU rate of each vehicle (Hz): the compact's phone as in the paper's drive, the sedan's and the
#: robot's navigation IMUs as in the kept-aside drives (100 Hz), the van's logger in between.
RATES = {"compact": 20.0, "sedan": 100.0, "van": 50.0, "robot": 100.0}
#: Acceptance: roll and pitch errors on these scenarios with mt9 stay below this (deg).
ATTITUDE_LIMIT = {"roundabout": 2.0, "garage": 2.0}


@dataclass(frozen=True)
class Case:
    scenario: str
    vehicle: str
    grade: str
    seed: int
    rate_hz: float | None = None  # the vehicle's own from RATES when None
    mode: str = "smoothed"
    steering_deg_s: float = 0.0


def run_case(case: Case) -> Robustness | str:
    """One drive's scores, or why the vehicle cannot drive the scenario."""
    settings = SimulationSettings(
        rate_hz=case.rate_hz or RATES[case.vehicle],
        grade=case.grade,
        vehicle=case.vehicle,
        seed=case.seed,
        steering_deg_s=case.steering_deg_s,
    )
    try:
        drive = simulate(case.scenario, settings)
    except ScenarioError as error:
        return str(error)
    result = estimate(drive.log, mode=case.mode)
    return robustness(result.estimates, result.baseline, drive.truth)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument(
        "--rates", default="", help="IMU rates to use instead, e.g. compact=10,sedan=50 (Hz)"
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--mode", choices=("smoothed", "online", "closed"), default="smoothed")
    parser.add_argument(
        "--steering",
        type=float,
        default=0.0,
        metavar="DEG_S",
        help="the driver's lane keeping (deg/s of yaw rate at 30 m/s; the real comma2k19 drive "
        "shows about 0.17)",
    )
    parser.add_argument("--scenarios", default=",".join(n for n in SCENARIOS if n != "static"))
    parser.add_argument("--vehicles", default=",".join(VEHICLES))
    parser.add_argument("--grades", default=",".join(GRADES))
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    rates = {
        **RATES,
        **{k: float(v) for k, v in (i.split("=") for i in args.rates.split(",") if i)},
    }
    combos = [
        (s, v, g)
        for s in args.scenarios.split(",")
        for v in args.vehicles.split(",")
        for g in args.grades.split(",")
    ]
    cases = [
        Case(s, v, g, seed, rates[v], args.mode, args.steering)
        for s, v, g in combos
        for seed in seeds
    ]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = dict(zip(cases, pool.map(run_case, cases, chunksize=1), strict=True))
    elapsed = time.perf_counter() - start

    print(
        f"== robustness matrix: {len(combos)} scenario × vehicle × grade, seeds "
        f"{seeds[0]}-{seeds[-1]}, {args.mode}, default settings, no calibration, steering "
        f"{args.steering:g} deg/s ({elapsed:.0f} s); "
        "IMU rates "
        + ", ".join(f"{v} {rates[v]:g} Hz" for v in dict.fromkeys(v for _, v, _ in combos))
    )
    print(
        "scenario    vehicle  grade     false  missed≥3s  aligned heading RMS fused | gyro (deg)"
        "  worst fused−gyro (deg)  max |pitch| |roll| err fused | gyro (deg)  speed RMS (m/s)"
        "  final (m)"
    )
    failures: list[str] = []
    tilt_worse: list[str] = []
    drives = scored = 0
    for s, v, g in combos:
        rows = [results[Case(s, v, g, seed, rates[v], args.mode, args.steering)] for seed in seeds]
        if isinstance(rows[0], str):
            print(f"{s:11s} {v:8s} {g:8s}  not drivable: {rows[0].split(': ', 1)[-1]}")
            continue
        drives += len(rows)
        scored += 1
        false = sum(r.false_stops for r in rows)
        missed = sum(r.missed_stops for r in rows)
        long = sum(r.long_stops for r in rows)
        fused = max(r.aligned_heading_rms_deg for r in rows)
        gyro = max(r.aligned_gyro_heading_rms_deg for r in rows)
        margin = max(r.aligned_heading_rms_deg - r.aligned_gyro_heading_rms_deg for r in rows)
        pitch = max(r.pitch_max_deg for r in rows)
        roll = max(r.roll_max_deg for r in rows)
        gyro_pitch = max(r.gyro_pitch_max_deg for r in rows)
        gyro_roll = max(r.gyro_roll_max_deg for r in rows)
        speed = float(np.median([r.speed_rms for r in rows]))
        final = float(np.median([r.final_position for r in rows]))
        print(
            f"{s:11s} {v:8s} {g:8s}  {false:5d}  {missed:3d}/{long:<5d}  {fused:19.2f} | "
            f"{gyro:8.2f}  {margin:+22.2f}  {pitch:17.2f} {roll:6.2f} | {gyro_pitch:7.2f} "
            f"{gyro_roll:7.2f}  {speed:15.2f}  {final:9.1f}"
        )
        where = f"{s}/{v}/{g}"
        tilt_margin = max(
            max(r.pitch_max_deg - r.gyro_pitch_max_deg, r.roll_max_deg - r.gyro_roll_max_deg)
            for r in rows
        )
        if tilt_margin > 0.0:
            tilt_worse.append(f"{where}: by up to {tilt_margin:.2f} deg")
        if false:
            failures.append(f"{where}: {false} false stops")
        if missed:
            failures.append(f"{where}: {missed} of {long} stops of 3 s or more missed")
        if margin > 0.0:
            worse = sum(r.aligned_heading_rms_deg > r.aligned_gyro_heading_rms_deg for r in rows)
            failures.append(
                f"{where}: fused heading worse than gyro-only on {worse} seeds (by up to "
                f"{margin:.2f} deg)"
            )
        limit = ATTITUDE_LIMIT.get(s)
        if limit is not None and g == "mt9" and max(pitch, roll) >= limit:
            failures.append(f"{where}: pitch/roll error {max(pitch, roll):.2f} deg >= {limit} deg")
    print(f"\n{drives} drives scored; acceptance: {'PASS' if not failures else 'FAIL'}")
    for line in failures:
        print(f"  {line}")
    print(
        f"\nnot scored: fused pitch or roll error worse than the gyros' alone on some seed, "
        f"{len(tilt_worse)} of {scored} rows"
    )
    for line in tilt_worse:
        print(f"  {line}")


if __name__ == "__main__":
    main()
