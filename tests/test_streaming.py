"""An online run of a canonical log read in parts (fuzzynav.streaming, readers.canonical) against
the same run with the log read whole: the same tables, metrics and scores, whatever the parts'
size; bad input named by its file line across parts; bounded what-is-kept."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fuzzynav.cli import main
from fuzzynav.errors import LogFormatError
from fuzzynav.pipeline import ReadOptions, run
from fuzzynav.readers import canonical
from fuzzynav.readers.canonical import open_parts
from fuzzynav.streaming import RowKeeper
from fuzzynav.tables import write_table

TABLES = ("estimates.csv", "baseline.csv", "stops.csv", "diagnostics.csv", "errors.csv")


@pytest.fixture(scope="module")
def drive_dir(urban_log_dir):
    """A simulated urban drive at 50 Hz with its truth, as a canonical log on disk."""
    return urban_log_dir


@pytest.fixture(scope="module")
def whole(drive_dir, tmp_path_factory):
    """The online run with the log read whole, written."""
    out = tmp_path_factory.mktemp("whole")
    done = run(drive_dir, mode="online")
    assert not done.streamed
    done.write(out, report=False)
    return done, out


@pytest.mark.parametrize("rows", [997, 10_000, 1_000_000])
def test_a_log_read_in_parts_gives_the_run_read_whole(
    drive_dir, whole, tmp_path, monkeypatch, rows
):
    """Byte for byte the same tables, the same stops and notes; the metrics against the
    reference and the truth scores equal to rounding (the heading errors unwrap part by part)."""
    monkeypatch.setattr(canonical, "PART_ROWS", rows)
    expected, expected_dir = whole
    out = tmp_path / "parts"
    out.mkdir()
    done = run(drive_dir, mode="online", stream_to=out)
    assert done.streamed and done.samples == len(expected.result.estimates)
    done.write(out, report=False)
    for name in TABLES:
        assert (out / name).read_bytes() == (expected_dir / name).read_bytes(), name
    assert done.result.notes == expected.result.notes
    assert done.result.integrity == expected.result.integrity
    got, want = (json.loads((d / "metrics.json").read_text()) for d in (out, expected_dir))
    assert got["stops"] == want["stops"]  # sample-level F1 and latencies from the kept rows
    for solution in ("fused", "baseline"):
        for key, value in want[solution].items():
            assert got[solution][key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    for fused_or_base in range(2):
        a, b = done.truth_scores[fused_or_base], expected.truth_scores[fused_or_base]
        assert a.as_dict() == pytest.approx(b.as_dict(), rel=1e-12)
    # what is kept is a small share of the rows
    assert len(done.result.estimates) < 0.6 * done.samples


def test_parquet_parts_give_the_csv_parts(drive_dir, tmp_path):
    pytest.importorskip("pyarrow")
    log = open_parts(drive_dir)
    parquet = tmp_path / "log"
    parquet.mkdir()
    frame = pd.concat([part.imu for part in log], ignore_index=True)
    write_table(frame, parquet / "imu.parquet")
    write_table(log.reference, parquet / "reference.parquet")
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    run(drive_dir, mode="online", stream_to=a).write(a, report=False)
    run(parquet, mode="online", stream_to=b).write(b, report=False)
    for name in ("estimates.csv", "stops.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes()


def _broken(drive_dir, tmp_path, row: int, t=None, value=None) -> tuple:
    """The log with data row ``row`` (0-based) given time ``t`` or an unreadable acc_x."""
    imu = pd.read_csv(drive_dir / "imu.csv")
    if t is not None:
        imu.loc[row, "t"] = t(imu)
    if value is not None:
        imu["acc_x"] = imu["acc_x"].astype(object)
        imu.loc[row, "acc_x"] = value
    directory = tmp_path / "broken"
    directory.mkdir()
    imu.to_csv(directory / "imu.csv", index=False)
    return directory, row + 2  # the file line: a header, then 1-based rows


@pytest.mark.parametrize("row", [999, 1000, 1001, 2500])
def test_a_time_that_goes_back_is_named_by_its_line_across_parts(
    drive_dir, tmp_path, monkeypatch, capsys, row
):
    """Parts of 1,000 rows: a step back at a part's first row is seen against the part before."""
    monkeypatch.setattr(canonical, "PART_ROWS", 1000)
    directory, line = _broken(drive_dir, tmp_path, row, t=lambda imu: imu["t"].iloc[row - 1])
    out = tmp_path / "out"
    assert main(["-q", "run", "--online", str(directory), "--out", str(out)]) == 2
    message = capsys.readouterr().err
    assert f"line {line}, column 't'" in message and "repeats" in message
    assert not out.exists()  # no half-written outputs


def test_a_bad_cell_in_a_later_part_is_named_by_its_line(drive_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(canonical, "PART_ROWS", 1000)
    directory, line = _broken(drive_dir, tmp_path, 4321, value="n/a")
    with pytest.raises(LogFormatError, match=rf"imu.csv: line {line}, column 'acc_x'"):
        run(directory, mode="online", stream_to=tmp_path)


def test_a_gap_between_two_parts_is_refused(drive_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(canonical, "PART_ROWS", 1000)
    imu = pd.read_csv(drive_dir / "imu.csv")
    imu.loc[1000:, "t"] += 5.0  # 5 s missing between the first part and the second
    directory = tmp_path / "gap"
    directory.mkdir()
    imu.to_csv(directory / "imu.csv", index=False)
    with pytest.raises(LogFormatError, match=r"gap.*line 1002"):
        run(directory, mode="online", stream_to=tmp_path)


def test_units_are_converted_and_checked_in_parts(drive_dir, tmp_path):
    """A file in g and deg/s read with its units given is the SI file; without, it is
    refused with the option that fixes it."""
    imu = pd.read_csv(drive_dir / "imu.csv")
    imu[["acc_x", "acc_y", "acc_z"]] /= 9.80665
    imu[["gyr_x", "gyr_y", "gyr_z"]] = np.degrees(imu[["gyr_x", "gyr_y", "gyr_z"]])
    directory = tmp_path / "units"
    directory.mkdir()
    imu.to_csv(directory / "imu.csv", index=False)
    with pytest.raises(LogFormatError, match="acc_unit='g'"):
        run(directory, mode="online", stream_to=tmp_path)
    options = ReadOptions(units={"acc": "g", "gyr": "deg/s"})
    done = run(directory, mode="online", options=options, stream_to=tmp_path)
    assert done.streamed and len(done.result.stops)


def test_runs_that_need_the_whole_log_read_it_whole(drive_dir, tmp_path):
    """Trimmed, auto-mounted or scored at every sample: read whole (and still online)."""
    done = run(drive_dir, mode="online", full_rate=True, stream_to=tmp_path)
    assert not done.streamed
    assert done.compared == "at every sample (50 Hz)"
    trimmed = run(drive_dir, mode="online", options=ReadOptions(trim=(0.0, 300.0)))
    assert not trimmed.streamed


def test_the_keeper_weighs_its_rows_to_score_stops_as_every_sample():
    """Kept rows (first, last, every change of either mask and the row before it) weighed by
    the rows up to the next kept one give every sample's stop scores."""
    from fuzzynav.scoring import stop_scores

    rng = np.random.default_rng(7)
    n = 5000
    t = np.arange(n) * 0.02
    moving = np.ones(n, np.int8)
    slow = np.zeros(n, bool)
    for start in rng.choice(n - 300, 12, replace=False):
        moving[start + 20 : start + 200] = 0
        slow[start : start + 210] = True
    keeper = RowKeeper(stride=97, slow=lambda times: np.interp(times, t, slow) > 0.5)
    frame = pd.DataFrame({"t": t, "moving": moving})
    for a, b in ((0, 1234), (1234, 1235), (1235, 4000), (4000, n)):
        keeper.add(frame.iloc[a:b])
    kept, index, weights = keeper.kept()
    assert weights.sum() == n and len(kept["t"]) == len(index) < n / 10
    full = stop_scores(t, slow, moving == 0)
    part = stop_scores(kept["t"], slow[index], kept["moving"] == 0, weights)
    assert part == full


def test_a_start_up_cut_short_says_so(drive_dir, tmp_path, monkeypatch):
    """A log whose reference first moves after the start-up's longest read (a long wait at
    the start) starts from the fixes within it, and says so; the rest of the run is whole."""
    from fuzzynav import streaming

    monkeypatch.setattr(streaming, "HEAD_MAX_S", 5.0)
    monkeypatch.setattr(canonical, "PART_ROWS", 100)
    done = run(drive_dir, mode="online", stream_to=tmp_path)
    assert any("start-up read the log's first" in note for note in done.result.notes)
    assert done.samples == len(pd.read_csv(drive_dir / "imu.csv"))


def test_a_run_read_in_parts_writes_anywhere(drive_dir, tmp_path):
    """Run.write to another directory than the one the tables were streamed to copies them."""
    staging, elsewhere = tmp_path / "staging", tmp_path / "elsewhere"
    staging.mkdir()
    done = run(drive_dir, mode="online", stream_to=staging)
    files = done.write(elsewhere, report=False)
    assert {f.name for f in files} >= {"estimates.csv", "stops.csv", "metrics.json"}
    for name in ("estimates.csv", "baseline.csv", "stops.csv", "diagnostics.csv"):
        assert (elsewhere / name).read_bytes() == (staging / name).read_bytes()
