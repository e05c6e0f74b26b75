"""The online estimator on the real drives in ../shared/data (skipped when absent; CI has them).

What online can and cannot do there: it finds the stops and keeps tilt and speed bounded, and its
heading is no worse than the gyros'. It cannot compensate what comes before the first stop: the
cloudpose phone's 0.7 °/s yaw bias turns its first 52 s (no stop, no calibrated magnetometer)
into some 36° of heading error that the smoothed estimate removes with the first stop's rate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzynav.estimator import estimate
from fuzzynav.evaluation import evaluate
from fuzzynav.readers import read
from fuzzynav.runs import intervals

pytestmark = pytest.mark.realdata


def _real(name: str):
    realdrives = pytest.importorskip("realdrives")
    where = realdrives.COMMA if name == "comma2k19" else realdrives.NUANCE
    if not where.exists():
        pytest.skip(f"real data not present at {where} (it sits beside the checkout)")
    return getattr(realdrives, name)()


def test_cloudpose_online_finds_the_can_stops(cloudpose_dir: Path) -> None:
    log = read(cloudpose_dir / "dataset1_phone.csv", can=cloudpose_dir / "dataset1_car.csv")
    result = estimate(log, mode="online")
    t = log.t
    can = np.interp(t, log.speed_reference["t"], log.speed_reference["speed"])
    detected = result.estimates["moving"].to_numpy() == 0
    stops = [(a, b) for a, b in intervals(can < 0.1) if t[b] - t[a] > 2.0]
    assert len(stops) == 3
    for a, b in stops:  # measured: 91-99 % of each CAN stop
        assert detected[a : b + 1].mean() >= 0.85
    assert can[detected].max() < 0.6  # no detected stop while the car moves
    scores = evaluate(result.estimates, log, baseline=result.baseline)
    assert scores.fused.heading_rms_deg < 0.5 * scores.baseline.heading_rms_deg  # 34° vs 118°


def test_comma2k19_online_never_stops_and_keeps_the_gyros_heading() -> None:
    log = _real("comma2k19")
    result = estimate(log, mode="online")
    assert (result.estimates["moving"] == 1).all()
    scores = evaluate(result.estimates, log, baseline=result.baseline)
    assert scores.fused.heading_rms_deg <= scores.baseline.heading_rms_deg + 0.05
    # the start-up tilt less the car's own acceleration (+5.5° of pitch without it: 16 m/s RMS)
    assert scores.fused.speed_rms < 6.0  # measured 4.4 m/s, smoothed 4.3


def test_nuance_online_keeps_tilt_and_speed_bounded() -> None:
    log = _real("nuance")
    result = estimate(log, mode="online")
    est = result.estimates
    assert np.degrees(np.abs(est[["roll", "pitch"]].to_numpy())).max() < 10.0  # measured 3.1°
    assert est["speed"].max() < 10.0  # truth up to 5.6 m/s
    scores = evaluate(est, log, baseline=result.baseline)
    assert scores.fused.heading_rms_deg <= scores.baseline.heading_rms_deg
    assert scores.fused.speed_rms < 3.0  # measured 1.8 m/s
    # the first course carried back by the rest's yaw rate: the car turns at 3.5 °/s in the last
    # 3 s of what the receiver calls rest; measured 6.8° RMS (smoothed 6.6°), 11.2° when that
    # turn went into the rest's mean rate (the initial heading 7° off)
    assert scores.fused.heading_rms_deg < 8.0


def test_cloudpose_closed_closes_the_speed_on_the_can_stops(cloudpose_dir: Path) -> None:
    """Mode "closed" on the phone drive: each segment's speed closed on the CAN stops it arrives
    at (measured 3.97 m/s RMS against the CAN speed; online 10.7, smoothed 3.8), the heading
    online's (no calibrated magnetometer to close it on)."""
    log = read(cloudpose_dir / "dataset1_phone.csv", can=cloudpose_dir / "dataset1_car.csv")
    online, closed = (_evaluated(log, mode) for mode in ("online", "closed"))
    assert closed.fused.speed_rms < 5.0
    assert closed.fused.speed_rms < 0.5 * online.fused.speed_rms
    assert closed.fused.heading_rms_deg <= online.fused.heading_rms_deg + 0.01


def _evaluated(log, mode: str):
    result = estimate(log, mode=mode)
    return evaluate(result.estimates, log, baseline=result.baseline)


def test_husky_keeps_the_speed_where_the_closure_breaks(husky_bag: Path) -> None:
    """The Husky robot's 237-s first segment: closed on its stop, eq. 7 sits at the clamp for
    18 % of it and misses the stop by 11 m/s, so its pitch and speed are left as they were and
    the notes say so. Measured: closed 2.22 m/s RMS as online (3.68 before the check),
    smoothed 0.94 (6.68 before)."""
    from fuzzynav.pipeline import run

    done = {mode: run(husky_bag, mode=mode) for mode in ("online", "closed", "smoothed")}
    scores = {
        mode: evaluate(d.result.estimates, d.log, baseline=d.result.baseline).fused
        for mode, d in done.items()
    }
    assert scores["closed"].speed_rms <= scores["online"].speed_rms + 0.01
    assert scores["smoothed"].speed_rms < 1.5
    assert any("kept as online" in note for note in done["closed"].result.notes)
    assert any("left as before it" in note for note in done["smoothed"].result.notes)
