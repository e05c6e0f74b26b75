"""``--mounting auto`` on random installations: does its stated uncertainty hold, and does it
refuse when it cannot know?

Issue 8's part 4. Each case is a drive simulated with the sensor mounted at a random orientation
(yaw uniform in ±180°, roll and pitch uniform in ±``--tilt`` degrees, drawn from the seed) and
estimated as ``fuzzynav run --mounting auto`` would (:func:`fuzzynav.mounting.auto_mounting`).
Printed per scenario and vehicle: how many answered and refused (with the first reason), the
largest down and forward errors, the largest error in units of the stated 1σ, and the share of
answers whose true mounting lies within 3σ on both axes; the acceptance is at least 95 % of the
answers, and a reversed forward axis never.

With ``--method speed`` the mounting comes instead from the vehicle's own speed (wheel odometry or
CAN, here the simulated truth speed) by :func:`fuzzynav.mounting.mounting_from_speed`, as the ROS
bag and phone readers do for an IMU in its own frame.

    python benchmarks/mounting.py [--seeds 20] [--jobs 2] [--tilt 15] [--method auto|speed]
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from fuzzynav.errors import FuzzynavError
from fuzzynav.mounting import auto_mounting, mounting_from_speed
from fuzzynav.rotations import dcm_from_euler
from fuzzynav.sim import SimulationSettings, simulate

#: Scenario, vehicle, grade, IMU rate (Hz): cars with stops, the robot, and drives that should
#: be refused (no stop at all).
CASES = (
    ("paper", "compact", "mt9", 20.0),
    ("urban", "sedan", "mt9", 100.0),
    ("calibration", "van", "phone", 50.0),
    ("hilly", "compact", "phone", 20.0),
    ("roundabout", "sedan", "tactical", 100.0),
    ("robot", "robot", "mt9", 100.0),
    ("cruise", "sedan", "mt9", 100.0),
)


@dataclass(frozen=True)
class Outcome:
    refused: str
    down_error_deg: float = np.nan
    forward_error_deg: float = np.nan
    down_sigma_deg: float = np.nan
    forward_sigma_deg: float = np.nan


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(u @ v, -1.0, 1.0))))


def run_case(case: tuple[str, str, str, float, int, float, str]) -> Outcome:
    scenario, vehicle, grade, rate, seed, tilt, method = case
    rng = np.random.default_rng(seed)
    angles = (rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt), rng.uniform(-180.0, 180.0))
    settings = SimulationSettings(
        rate_hz=rate, grade=grade, vehicle=vehicle, seed=seed, mounting_deg=angles
    )
    drive = simulate(scenario, settings)
    try:
        if method == "speed":
            speed = drive.truth["speed"].to_numpy()
            m = mounting_from_speed(drive.log, drive.truth["t"].to_numpy(), speed)
        else:
            m = auto_mounting(drive.log)
    except FuzzynavError as error:
        return Outcome(refused=str(error).split(": ", 1)[-1])
    truth = dcm_from_euler(*np.radians(angles))
    return Outcome(
        refused="",
        down_error_deg=_angle(m.c_bs[2], truth[2]),
        forward_error_deg=_angle(m.c_bs[0], truth[0]),
        down_sigma_deg=m.down_uncertainty_deg,
        forward_sigma_deg=m.forward_uncertainty_deg,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--tilt", type=float, default=15.0)
    parser.add_argument("--method", choices=("auto", "speed"), default="auto")
    args = parser.parse_args()
    cases = [(*c, seed, args.tilt, args.method) for c in CASES for seed in range(1, args.seeds + 1)]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        outcomes = list(pool.map(run_case, cases, chunksize=1))
    print(
        f"== {'--mounting auto' if args.method == 'auto' else 'mounting from the speed'} on "
        f"random installations, seeds 1-{args.seeds}, roll/pitch ±"
        f"{args.tilt:g}°, yaw ±180° ({time.perf_counter() - start:.0f} s)"
    )
    print(
        "scenario    vehicle  grade     answered refused  max err down | fwd (deg)  "
        "max err/σ  within 3σ  first refusal"
    )
    answered_all = covered_all = reversed_all = 0
    for c in CASES:
        rows = [o for case, o in zip(cases, outcomes, strict=True) if case[:4] == c]
        answers = [o for o in rows if not o.refused]
        refusals = [o.refused for o in rows if o.refused]
        if answers:
            down = max(o.down_error_deg for o in answers)
            fwd = max(o.forward_error_deg for o in answers)
            ratio = max(
                max(o.down_error_deg / o.down_sigma_deg, o.forward_error_deg / o.forward_sigma_deg)
                for o in answers
            )
            covered = sum(
                o.down_error_deg <= 3 * o.down_sigma_deg
                and o.forward_error_deg <= 3 * o.forward_sigma_deg
                for o in answers
            )
            reversed_count = sum(o.forward_error_deg > 90.0 for o in answers)
        else:
            down = fwd = ratio = np.nan
            covered = reversed_count = 0
        answered_all += len(answers)
        covered_all += covered
        reversed_all += reversed_count
        share = f"{100 * covered / len(answers):5.0f} %" if answers else "    -  "
        print(
            f"{c[0]:11s} {c[1]:8s} {c[2]:8s}  {len(answers):8d} {len(refusals):7d}  "
            f"{down:8.2f} | {fwd:6.2f}  {ratio:13.1f}  {share:>9s}  "
            f"{refusals[0][:70] if refusals else ''}"
        )
    coverage = covered_all / answered_all if answered_all else float("nan")
    verdict = "PASS" if coverage >= 0.95 and not reversed_all else "FAIL"
    print(
        f"\n{answered_all} answers, {100 * coverage:.1f} % within 3σ, {reversed_all} with forward "
        f"reversed; acceptance (≥ 95 %, none reversed): {verdict}"
    )


if __name__ == "__main__":
    main()
