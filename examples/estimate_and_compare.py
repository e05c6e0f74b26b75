"""Calibrate on one drive, estimate another, and compare the fused estimate with the gyro-only
baseline and the truth - the paper's experiment on the simulator, in a dozen lines - then the
estimator's three modes on the same drive.

Run: python examples/estimate_and_compare.py
"""

from __future__ import annotations

import fuzzynav
from fuzzynav.scoring import score, stop_scores
from fuzzynav.sim import SimulationSettings, simulate


def main() -> None:
    calibration_drive = simulate("calibration", SimulationSettings(seed=2, sensor_seed=0))
    stopped = calibration_drive.truth["moving"].to_numpy() == 0
    calibration = fuzzynav.calibrate(calibration_drive.log, stopped=stopped)

    drive = simulate("paper", SimulationSettings(seed=1, sensor_seed=0))  # the same installation
    result = fuzzynav.estimate(drive.log, calibration=calibration)

    print(f"{'':22s}{'fused':>10s}{'gyro only':>12s}")
    fused, base = score(result.estimates, drive.truth), score(result.baseline, drive.truth)
    for label, key in (
        ("heading std (deg)", "heading_std_deg"),
        ("speed std (m/s)", "speed_std"),
        ("final position (m)", "final_position"),
    ):
        print(f"{label:22s}{getattr(fused, key):>10.2f}{getattr(base, key):>12.2f}")
    t = drive.truth["t"].to_numpy()
    stops = stop_scores(
        t, drive.truth["moving"].to_numpy() == 0, result.estimates["moving"].to_numpy() == 0
    )
    print(
        f"stops found {stops.true_stops - stops.missed}/{stops.true_stops}, "
        f"false {stops.false_stops}, F1 {stops.f1:.3f}"
    )
    print(result.stops[["t_start", "t_end", "heading_source"]].to_string(index=False))

    # the three modes: the whole log (default), causal with an 8-s latency, and causal with each
    # stretch then closed on the stop it reaches (one stretch in memory at a time)
    print(f"\n{'mode':10s}{'heading std (deg)':>19s}{'speed std (m/s)':>17s}{'final (m)':>11s}")
    for mode in ("smoothed", "online", "closed"):
        s = score(
            fuzzynav.estimate(drive.log, calibration=calibration, mode=mode).estimates, drive.truth
        )
        print(f"{mode:10s}{s.heading_std_deg:>19.2f}{s.speed_std:>17.3f}{s.final_position:>11.1f}")


if __name__ == "__main__":
    main()
