"""Evaluation against a reference, on hand-made cases."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fuzzynav import SensorLog
from fuzzynav.errors import FuzzynavError
from fuzzynav.evaluation import evaluate, reference_heading
from fuzzynav.mounting import apply_mounting, parse_mounting


def _log(reference: pd.DataFrame, n: int = 201) -> SensorLog:
    t = np.arange(n) * 0.1
    acc = np.tile([0.0, 0.0, -9.81], (n, 1))
    return SensorLog.from_arrays(t, acc, np.zeros((n, 3)), reference=reference)


def _estimates(t, yaw, speed, north, east, moving):
    return pd.DataFrame(
        {
            "t": t,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": yaw,
            "speed": speed,
            "north": north,
            "east": east,
            "rating": 0.5,
            "moving": moving,
        }
    )


def test_heading_error_wraps_at_180_degrees() -> None:
    t_ref = np.arange(0.0, 21.0)
    ref = pd.DataFrame(
        {"t": t_ref, "north": 10.0 * t_ref, "east": 0.0, "speed": 10.0, "course": np.radians(179.0)}
    )
    log = _log(ref)
    t = log.t
    est = _estimates(t, np.radians(-179.0), 10.0, 10.0 * t, 0.0, 1)
    ev = evaluate(est, log)
    assert ev.fused.heading_mean_deg == pytest.approx(2.0, abs=1e-9)  # -179 - 179 = +2 wrapped
    assert ev.fused.speed_rms == pytest.approx(0.0, abs=1e-12)
    assert ev.fused.final_position == pytest.approx(0.0, abs=1e-9)


def test_reference_that_starts_later_and_has_gaps() -> None:
    t_ref = np.array([5.0, 6.0, 7.0, 12.0, 13.0, 14.0])  # starts at 5 s, a 5-s gap
    ref = pd.DataFrame({"t": t_ref, "north": 2.0 * t_ref, "east": 0.0, "speed": 2.0, "course": 0.0})
    log = _log(ref)
    t = log.t
    est = _estimates(t, 0.0, 2.0, 2.0 * t + 1.0, 0.0, 1)  # 1 m ahead all along
    ev = evaluate(est, log)
    assert ev.fused.epochs == 6
    # origin shifted to the reference at the estimate's first sample (extrapolated at t=0: 10 m)
    assert ev.fused.final_position == pytest.approx(1.0 + 10.0, abs=1e-9)
    assert ev.fused.heading_std_deg == pytest.approx(0.0)


def test_heading_reference_is_held_while_slow() -> None:
    ref = pd.DataFrame(
        {
            "t": [0, 1, 2, 3],
            "north": 0.0,
            "east": 0.0,
            "speed": [0.5, 5.0, 0.3, 0.2],
            "course": [1.0, 0.4, 2.0, 3.0],
        }
    )
    heading = reference_heading(ref, moving_speed=2.0)
    assert np.isnan(heading[0]) and list(heading[1:]) == [0.4, 0.4, 0.4]


def test_stops_are_scored_against_the_reference_speed() -> None:
    t_ref = np.arange(0.0, 21.0)
    speed = np.where((t_ref >= 5) & (t_ref <= 12), 0.0, 5.0)
    ref = pd.DataFrame({"t": t_ref, "north": 0.0, "east": 0.0, "speed": speed, "course": 0.0})
    log = _log(ref)
    t = log.t
    moving = ~((t >= 5.5) & (t <= 12.0))
    ev = evaluate(_estimates(t, 0.0, 0.0, 0.0, 0.0, moving.astype(int)), log)
    assert ev.stops.true_stops == 1 and ev.stops.missed == 0 and ev.stops.false_stops == 0
    assert ev.stops.precision == pytest.approx(1.0)


def test_no_reference_or_no_overlap() -> None:
    log = SensorLog.from_arrays(
        np.arange(50) * 0.1, np.tile([0, 0, -9.81], (50, 1)), np.zeros((50, 3))
    )
    est = _estimates(log.t, 0.0, 0.0, 0.0, 0.0, 1)
    with pytest.raises(FuzzynavError, match="no reference"):
        evaluate(est, log)
    ref = pd.DataFrame(
        {"t": [100.0, 101.0], "north": 0.0, "east": 0.0, "speed": 0.0, "course": 0.0}
    )
    with pytest.raises(FuzzynavError, match=r"do not overlap the log's .* same drive"):
        _log(ref, 50)  # refused as the log is read, before any estimation
    log = _log(ref.assign(t=[1.0, 2.0]), 50)
    with pytest.raises(FuzzynavError, match="does not overlap the estimates"):
        evaluate(est[est["t"] > 3.0], log)  # estimates of another stretch


def test_mounting_mapping_and_angles() -> None:
    c = parse_mounting("x=-z,y=y,z=x")
    np.testing.assert_array_equal(c @ [1.0, 2.0, 3.0], [-3.0, 2.0, 1.0])
    np.testing.assert_allclose(
        parse_mounting("0,0,90") @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15
    )
    for bad, message in (
        ("x=z,y=y,z=x", "mirror"),
        ("x=-z,y=y", "all three"),
        ("x=q,y=y,z=x", "not like"),
        ("1,2", "three angles"),
        ("x=z,y=z,z=x", "once"),
    ):
        with pytest.raises(FuzzynavError, match=message):
            parse_mounting(bad)
    log = _log(pd.DataFrame({"t": [0.0, 1.0], "north": 0.0, "east": 0.0}))
    rotated = apply_mounting(log, parse_mounting("x=-z,y=y,z=x"))
    np.testing.assert_allclose(rotated.acc[0], [9.81, 0.0, 0.0])


def test_generic_csv_with_a_mapping(tmp_path) -> None:
    from fuzzynav.readers import read
    from fuzzynav.sim import simulate

    imu = simulate("paper").log.imu.iloc[:400]
    other = pd.DataFrame(
        {
            "time_ms": imu["t"] * 1000.0,
            "ax": imu["acc_z"] / 9.80665,
            "ay": imu["acc_y"] / 9.80665,
            "az": -imu["acc_x"] / 9.80665,
            "gx": np.degrees(imu["gyr_z"]),
            "gy": np.degrees(imu["gyr_y"]),
            "gz": -np.degrees(imu["gyr_x"]),
        }
    )
    other.to_csv(tmp_path / "log.csv", index=False)
    (tmp_path / "map.toml").write_text(
        '[columns]\nt = "time_ms"\nacc_x = "ax"\nacc_y = "ay"\nacc_z = "az"\n'
        'gyr_x = "gx"\ngyr_y = "gy"\ngyr_z = "gz"\n'
        '[units]\nt = "ms"\nacc = "g"\ngyr = "deg/s"\n'
        '[mounting]\naxes = "x=-z,y=y,z=x"\n'
    )
    log = read(tmp_path / "log.csv", mapping=tmp_path / "map.toml")
    np.testing.assert_allclose(log.acc, imu[["acc_x", "acc_y", "acc_z"]].to_numpy(), atol=1e-9)
    np.testing.assert_allclose(log.gyr, imu[["gyr_x", "gyr_y", "gyr_z"]].to_numpy(), atol=1e-12)
    np.testing.assert_allclose(log.t, imu["t"].to_numpy(), atol=1e-12)
    (tmp_path / "bad.toml").write_text('[columns]\naccel_x = "ax"\n')
    with pytest.raises(FuzzynavError, match="not a canonical column"):
        read(tmp_path / "log.csv", mapping=tmp_path / "bad.toml")


def test_score_against_truth_at_1_hz_or_at_every_sample() -> None:
    """Truth at 4 Hz over 0-2 s; the estimate's heading is 10° off at 0.25 s only, its speed
    +1 m/s at whole seconds only. At 1 Hz (t = 0, 1, 2) the heading error vanishes and the speed
    error is +1 at each epoch; at every sample each appears in its own 1 or 3 of 9 samples."""
    from fuzzynav.scoring import score

    t = np.arange(0.0, 2.01, 0.25)
    truth = pd.DataFrame(
        {
            "t": t,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": np.radians(179.0),
            "speed": 5.0,
            "north": 5.0 * t,
            "east": 0.0,
        }
    )
    estimates = truth.copy()
    estimates.loc[1, "yaw"] = np.radians(-171.0)  # 10° past ±180°
    whole = np.isclose(t % 1.0, 0.0)
    estimates.loc[whole, "speed"] = 6.0
    at_1hz = score(estimates, truth)
    assert at_1hz.heading_max_deg == pytest.approx(0.0, abs=1e-9)
    assert at_1hz.speed_mean == pytest.approx(1.0) and at_1hz.speed_std == pytest.approx(0.0)
    every = score(estimates, truth, rate_hz=None)
    assert every.heading_max_deg == pytest.approx(10.0)
    assert every.heading_mean_deg == pytest.approx(10.0 / 9)
    assert every.speed_mean == pytest.approx(3.0 / 9)
    assert every.final_position == pytest.approx(0.0) and every.distance == pytest.approx(10.0)


def test_metrics_json_is_strict_json_with_null_for_what_was_not_measured(tmp_path) -> None:
    """A vehicle that never moves has no heading reference, no path to take a share of and no
    move-off: metrics.json says null for those, which any JSON parser reads, where json.dumps
    would write NaN, which strict ones refuse."""
    import json

    from fuzzynav.metrics import json_text
    from fuzzynav.pipeline import write_metrics

    t_ref = np.arange(0.0, 21.0)
    ref = pd.DataFrame({"t": t_ref, "north": 0.0, "east": 0.0, "speed": 0.0, "course": 0.0})
    log = _log(ref)
    ev = evaluate(_estimates(log.t, 0.0, 0.0, 0.0, 0.0, 0), log)
    assert np.isnan(ev.fused.heading_rms_deg) and np.isnan(ev.stops.onset_latency_s)
    assert np.isnan(ev.fused.final_position_percent)
    write_metrics(tmp_path, ev)

    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} in metrics.json")

    metrics = json.loads((tmp_path / "metrics.json").read_text(), parse_constant=refuse)
    assert (
        metrics["fused"]["heading_rms_deg"] is None and metrics["stops"]["onset_latency_s"] is None
    )
    assert metrics["fused"]["speed_rms"] == pytest.approx(0.0) and metrics["fused"]["epochs"] == 21
    assert "pitch_std_deg" not in metrics["fused"]  # a GNSS reference has no attitude
    assert json.loads(json_text({"a": [np.float64(1.5), np.inf], "b": np.int64(3)})) == {
        "a": [1.5, None],
        "b": 3,
    }
