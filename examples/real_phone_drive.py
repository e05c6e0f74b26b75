"""A real drive from the library: an iPhone's SensorLog export with the car's CAN speed.

Reads the phone's log (landscape on the dashboard) and the CAN file, runs the fused estimator and
the gyro-only baseline, and scores both against the phone's GNSS course and position and the CAN
speed, stop by stop.

Run: python examples/real_phone_drive.py [FOLDER]
(FOLDER holds dataset1_phone.csv and dataset1_car.csv; default ../shared/data/cloudpose_dataset1
beside this checkout.)
"""

from __future__ import annotations

import sys
from pathlib import Path

import fuzzynav
from fuzzynav.evaluation import evaluate
from fuzzynav.readers import read

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cloudpose_dataset1"


def main(folder: Path) -> None:
    log = read(folder / "dataset1_phone.csv", can=folder / "dataset1_car.csv")
    print(f"read: {log.metadata.description}")
    result = fuzzynav.estimate(log)
    for note in result.notes:
        print(f"note: {note}")
    evaluation = evaluate(result.estimates, log, baseline=result.baseline)
    fused, base = evaluation.fused, evaluation.baseline
    print(f"{'':30s}{'fused':>10s}{'gyro only':>12s}")
    for label, key in (
        ("heading error RMS (deg)", "heading_rms_deg"),
        ("speed error RMS (m/s)", "speed_rms"),
        ("final position error (m)", "final_position"),
    ):
        print(f"{label:30s}{getattr(fused, key):>10.1f}{getattr(base, key):>12.1f}")
    print(f"distance driven {evaluation.distance:.0f} m; stops against the CAN speed:")
    for start, end, found, share in evaluation.stops.per_stop:
        print(
            f"  {start:6.1f}-{end:6.1f} s  {'found' if found else 'missed'}, "
            f"{100 * share:.0f} % detected"
        )
    print(f"false stops: {evaluation.stops.false_stops}")


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    if not (folder / "dataset1_phone.csv").is_file():
        print(f"no cloudpose drive at {folder}: pass the folder that holds dataset1_phone.csv")
    else:
        main(folder)
