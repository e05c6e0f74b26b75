"""Estimate a drive as it is recorded: pipe a simulated drive into ``fuzzynav follow`` at
real-time speed and print each estimate row as it arrives, with how long after its sample.

Run: python examples/follow_realtime.py [SECONDS]   (default 12 s of the paper's drive)

The rows come out ``latency_s`` (8 s by default) after their samples: that is the look-ahead the
rules take, and nothing after it changes a row.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

from fuzzynav.sim import SimulationSettings, simulate


def main(seconds: float) -> None:
    drive = simulate("paper", SimulationSettings(seed=1, sensor_seed=0))
    imu = drive.log.imu
    imu = imu[imu["t"] < imu["t"].iloc[0] + seconds]
    follower = subprocess.Popen(
        [sys.executable, "-m", "fuzzynav", "-q", "follow", "-"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    start = time.monotonic()

    def record() -> None:  # the sensor: one row per sample period, as it happens
        follower.stdin.write(",".join(imu.columns) + "\n")
        for row in imu.itertuples(index=False):
            time.sleep(max(0.0, row.t - imu["t"].iloc[0] - (time.monotonic() - start)))
            follower.stdin.write(",".join(f"{v:.10g}" for v in row) + "\n")
            follower.stdin.flush()
        follower.stdin.close()

    threading.Thread(target=record, daemon=True).start()
    header = follower.stdout.readline().strip().split(",")
    print(f"columns: {', '.join(header)}")
    rows = 0
    for line in follower.stdout:
        values = dict(zip(header, line.strip().split(","), strict=True))
        rows += 1
        if rows % 20 == 1:  # one line a second at 20 Hz
            sample = float(values["t"])
            after = time.monotonic() - start - sample
            print(
                f"t = {sample:5.2f} s  moving {values['moving']}  pitch "
                f"{float(values['pitch']):+.4f} rad  speed {float(values['speed']):5.2f} m/s  "
                f"(printed {after:+5.2f} s after its sample)"
            )
    follower.wait()
    print(f"{rows} rows; the last ones came at the end of the stream, when it was finished")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 12.0)
