"""Accuracy of the fused estimate and the gyro-only baseline on simulated drives with truth.

Issue 3's acceptance. For each seed: a ``calibration`` drive of the installation (sensor seed 0,
run seed 1000 + seed) calibrates the magnetometer; the ``paper`` drive (run seed ``seed``) is
estimated and scored against truth at 1 Hz, as the paper scored against its DGPS. The calibration
never comes from the drive it scores. Then: ``highway`` (no false stop), ``hilly`` (pitch while
stopped on a slope) and the ``tactical`` grade (the code, not the sensor, is the limit).

    python benchmarks/accuracy.py [--seeds 10] [--mode smoothed|online|closed]

``--mode online`` scores the causal estimator (issue 10's acceptance: medians heading std
≤ 1.2°, speed std ≤ 0.5 m/s, final position ≤ 35 m).
"""

from __future__ import annotations

import argparse

import numpy as np

from fuzzynav.estimator import calibrate, estimate
from fuzzynav.scoring import score, stop_scores
from fuzzynav.sim import SimulationSettings, simulate

PAPER = {
    "heading_mean_deg": -0.09,
    "heading_std_deg": 1.677,
    "speed_mean": -0.127,
    "speed_std": 0.639,
    "final_position": 50.0,
}
COLUMNS = [
    ("heading_mean_deg", "heading mean", "deg", 2),
    ("heading_std_deg", "heading std", "deg", 2),
    ("speed_mean", "speed mean", "m/s", 3),
    ("speed_std", "speed std", "m/s", 3),
    ("final_position", "final 2D position", "m", 1),
]


def calibration_for(grade: str, seed: int):
    drive = simulate(
        "calibration", SimulationSettings(seed=1000 + seed, sensor_seed=0, grade=grade)
    )
    return calibrate(drive.log, stopped=drive.truth["moving"].to_numpy() == 0)


MODE = "smoothed"


def run(scenario: str, seed: int, grade: str = "mt9"):
    drive = simulate(scenario, SimulationSettings(seed=seed, sensor_seed=0, grade=grade))
    result = estimate(drive.log, calibration=calibration_for(grade, seed), mode=MODE)
    return drive, result


def paper_table(seeds: list[int], grade: str) -> dict[str, list[float]]:
    print(
        f"\n== paper scenario, {grade} grade, seeds {seeds[0]}-{seeds[-1]} "
        "(errors vs truth at 1 Hz; calibration from another run of the installation)"
    )
    header = "seed  estimate  " + "  ".join(f"{name} ({unit})" for _, name, unit, _ in COLUMNS)
    print(header + "  stops found/true  false  F1     onset latency (s)")
    fused_all: dict[str, list[float]] = {key: [] for key, *_ in COLUMNS}
    base_all: dict[str, list[float]] = {key: [] for key, *_ in COLUMNS}
    extra = {"f1": [], "false": [], "missed": [], "onset": []}
    for seed in seeds:
        drive, result = run("paper", seed, grade)
        truth = drive.truth
        t = truth["t"].to_numpy()
        stops = stop_scores(
            t, truth["moving"].to_numpy() == 0, result.estimates["moving"].to_numpy() == 0
        )
        for label, est, store in (
            ("fused", result.estimates, fused_all),
            ("baseline", result.baseline, base_all),
        ):
            s = score(est, truth).as_dict()
            for key, *_ in COLUMNS:
                store[key].append(s[key])
            values = "  ".join(
                f"{s[key]:>{len(name) + len(unit) + 3}.{nd}f}" for key, name, unit, nd in COLUMNS
            )
            tail = (
                (
                    f"  {stops.true_stops - stops.missed:>5d}/{stops.true_stops:<5d}  "
                    f"{stops.false_stops:>5d}  "
                    f"{stops.f1:.3f}  {stops.onset_latency_s:+.2f}"
                )
                if label == "fused"
                else ""
            )
            print(f"{seed:>4d}  {label:8s}  {values}{tail}")
        extra["f1"].append(stops.f1)
        extra["false"].append(stops.false_stops)
        extra["missed"].append(stops.missed)
        extra["onset"].append(stops.onset_latency_s)
    print("median (fused | baseline | paper):")
    for key, name, unit, nd in COLUMNS:
        print(
            f"  {name:18s} {np.median(fused_all[key]):>9.{nd}f} | "
            f"{np.median(base_all[key]):>10.{nd}f} | "
            f"{PAPER[key]:>7.{nd}f}  {unit}"
        )
    print(
        f"  stop detection: F1 min {min(extra['f1']):.3f}, median {np.median(extra['f1']):.3f}; "
        f"missed {sum(extra['missed'])}, false {sum(extra['false'])} over {len(seeds)} drives; "
        f"median move-onset latency {np.median(extra['onset']):+.2f} s"
    )
    return fused_all


def highway(seeds: list[int]) -> None:
    print("\n== highway (no stop after the start; a detected stop elsewhere is false)")
    for seed in seeds:
        drive, result = run("highway", seed)
        t = drive.truth["t"].to_numpy()
        stops = stop_scores(
            t, drive.truth["moving"].to_numpy() == 0, result.estimates["moving"].to_numpy() == 0
        )
        print(
            f"  seed {seed}: detected stops {stops.detected_stops} (true {stops.true_stops}), "
            f"false stops {stops.false_stops}"
        )


def hilly(seeds: list[int]) -> None:
    print("\n== hilly (pitch error while stopped on slopes, |grade| > 5 %: static solutions, and")
    print("   separately the samples before a stop is detected, which carry the moving solution)")
    for seed in seeds:
        drive, result = run("hilly", seed)
        truth = drive.truth
        slope = (truth["moving"].to_numpy() == 0) & (np.abs(np.tan(truth["pitch"])) > 0.05)
        detected = result.estimates["moving"].to_numpy() == 0
        error = np.degrees(np.abs(result.estimates["pitch"] - truth["pitch"]).to_numpy())
        static, pending = error[slope & detected], error[slope & ~detected]
        print(
            f"  seed {seed}: static max {static.max():.3f} deg, mean {static.mean():.3f} deg "
            f"({static.size / drive.settings.rate_hz:.0f} s); before detection max "
            f"{pending.max() if pending.size else 0.0:.3f} deg "
            f"({pending.size / drive.settings.rate_hz:.2f} s)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--mode", choices=("smoothed", "online", "closed"), default="smoothed")
    args = parser.parse_args()
    global MODE
    MODE = args.mode
    print(f"mode: {MODE}")
    seeds = list(range(1, args.seeds + 1))
    paper_table(seeds, "mt9")
    paper_table(seeds[:3], "tactical")
    highway(seeds[:3])
    hilly(seeds[:3])


if __name__ == "__main__":
    main()
