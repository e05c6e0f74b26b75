"""The CAN reader's handling of its logger's export, on hand-built files."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzynav.readers.can import MPH, standstill_ramps


def _export(creeping: bool = False):
    """A log-on-change speed exported at 10 Hz with linear interpolation between the recorded
    values: braking to 0 at 10 s, standing until the car moves off at 30 s (first reading 1.25
    mph at 30.0 s), then accelerating."""
    t = np.round(np.arange(0.0, 40.0, 0.1), 3)
    knots_t = [0.0, 5.0, 10.0, 30.0, 31.0, 32.0, 40.0]
    knots_v = [20.0, 10.0, 0.0, 1.25, 3.75, 6.25, 26.25]
    mph = np.round(np.interp(t, knots_t, knots_v), 3)
    lat = np.full(t.size, 30.0)
    lon = np.full(t.size, -97.0)
    if creeping:  # the position says the car really crept the 7 m the ramp implies
        lat = lat + np.interp(t, [10.0, 30.0], [0.0, 7.0 / 111_195.0])
    return t, mph, np.column_stack([lat, lon])


def test_the_ramp_across_a_standstill_is_found() -> None:
    t, mph, position = _export()
    spans = standstill_ramps(t, mph, position)
    assert [(t[a], t[b]) for a, b in spans] == [(10.0, 30.0)]
    assert standstill_ramps(t, mph) == spans  # without a position column


def test_a_ramp_whose_position_moved_is_kept() -> None:
    t, mph, position = _export(creeping=True)
    assert standstill_ramps(t, mph, position) == []


def test_short_ramps_and_driving_are_not_standstills() -> None:
    t = np.round(np.arange(0.0, 10.0, 0.1), 3)
    mph = np.round(np.interp(t, [0.0, 1.0, 1.5, 10.0], [0.0, 0.625, 3.0, 20.0]), 3)
    assert standstill_ramps(t, mph) == []  # a 1-s ramp from 0 is a start, not a standstill


def test_read_can_speed_holds_the_standstill_and_keeps_the_rest(tmp_path) -> None:
    import pandas as pd

    from fuzzynav.readers.can import read_can_speed

    t, mph, position = _export()
    wall = pd.Timestamp("2018-04-08 10:31:37") + pd.to_timedelta(t, unit="s")
    path = tmp_path / "car.csv"
    pd.DataFrame(
        {
            "Time": wall.strftime("%Y-%m-%d %H:%M:%S.%f"),
            "Latitude / Y Position (Degrees)": position[:, 0],
            "Longitude / X Position (Degrees)": position[:, 1],
            "Speed (MPH)": mph,
        }
    ).to_csv(path, index=False)
    wall0 = (wall[0] - pd.Timestamp("1970-01-01")) / pd.Timedelta(seconds=1)
    speed, note = read_can_speed(path, wall0, 0.0, t, np.zeros_like(t), lag=0.0)
    assert "ramps across 1 standstills (20-20 s) held at 0" in note and "lag +0.00 s" in note
    v = np.interp(t, speed["t"], speed["speed"])
    assert v[(t >= 10.0) & (t <= 29.0)].max() == 0.0  # held until one update before 30 s
    assert v[t == 29.5][0] == pytest.approx(0.5 * 1.25 * MPH, abs=1e-3)  # then up to the reading
    driving = (t < 10.0) | (t >= 30.0)
    np.testing.assert_allclose(v[driving], mph[driving] * MPH, atol=1e-5)  # µs wall clock


def test_a_position_with_gaps_is_no_evidence_and_no_error() -> None:
    t, mph, position = _export(creeping=True)
    position[0:200] = np.nan  # no fix at the ramp's start: the position cannot tell
    assert [(t[a], t[b]) for a, b in standstill_ramps(t, mph, position)] == [(10.0, 30.0)]
