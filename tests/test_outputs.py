"""Outputs that lose nothing (issue 9, part 3): µs times, the umask, one run per --out."""

from __future__ import annotations

import importlib
import os
import stat

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzynav import cli
from fuzzynav.cli import main
from fuzzynav.outdir import MARKER
from fuzzynav.sim import SimulationSettings, simulate
from fuzzynav.tables import read_table, write_log, write_table

EPOCH = 1_700_000_000.0


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(0, 10**12), min_size=1, max_size=20, unique=True))
def test_times_round_trip_to_a_microsecond(tmp_path_factory, micros) -> None:
    t = EPOCH + np.sort(np.array(micros)) * 1e-6
    path = tmp_path_factory.mktemp("t") / "times.csv"
    write_table(pd.DataFrame({"t": t, "x": np.arange(len(t)) / 3.0}), path)
    back, _ = read_table(path)
    assert np.max(np.abs(back["t"].to_numpy() - t)) <= 1e-6
    assert np.all(np.diff(back["t"].to_numpy()) > 0)


@pytest.fixture(scope="module")
def epoch_log(tmp_path_factory):
    """A simulated drive on the Unix clock, as ROS bags and loggers stamp them."""
    drive = simulate("paper", SimulationSettings(seed=1))
    log = drive.log
    imu = log.imu.assign(t=log.imu["t"] + EPOCH)
    reference = log.reference.assign(t=log.reference["t"] + EPOCH)
    directory = tmp_path_factory.mktemp("epoch") / "log"
    write_log(type(log).from_frames(imu, reference=reference, metadata=log.metadata), directory)
    return directory


def test_run_then_evaluate_reads_back_its_own_epoch_estimates(epoch_log, tmp_path) -> None:
    out = tmp_path / "run"
    assert main(["-q", "run", str(epoch_log), "--out", str(out)]) == 0
    estimates = pd.read_csv(out / "estimates.csv")
    imu = pd.read_csv(epoch_log / "imu.csv")
    np.testing.assert_allclose(estimates["t"], imu["t"], atol=1e-6, rtol=0)
    assert estimates["t"].diff().iloc[1:].gt(0).all()
    assert "t" in pd.read_csv(out / "diagnostics.csv", nrows=1).columns
    scored = tmp_path / "scored"
    status = main(
        [
            "-q",
            "evaluate",
            str(out / "estimates.csv"),
            str(epoch_log / "reference.csv"),
            "--baseline",
            str(out / "baseline.csv"),
            "--out",
            str(scored),
        ]
    )
    assert status == 0 and (scored / "metrics.json").is_file()


@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_files_follow_the_umask(tmp_path, mask) -> None:
    old = os.umask(mask)
    try:
        out = tmp_path / "drive"
        assert (
            main(["-q", "simulate", "--scenario", "static", "--rate", "2", "--out", str(out)]) == 0
        )
    finally:
        os.umask(old)
    for path in [out, *out.iterdir()]:
        mode = stat.S_IMODE(path.stat().st_mode)
        full = 0o777 if path.is_dir() else 0o666
        assert mode == full & ~mask, path


def _simulate(out, *extra) -> int:
    return main(
        ["-q", "simulate", "--scenario", "static", "--rate", "2", "--out", str(out), *extra]
    )


def test_an_existing_out_is_refused_unless_overwrite(tmp_path, capsys) -> None:
    out = tmp_path / "drive"
    assert _simulate(out) == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert _simulate(out) == cli.EXIT_INPUT_ERROR
    assert "already holds files; give --overwrite" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert _simulate(out, "--overwrite", "--seed", "2") == 0
    assert (out / MARKER).is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive"]  # no staging left


def test_overwrite_never_replaces_a_directory_fuzzynav_did_not_write(tmp_path, capsys) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert _simulate(mine, "--overwrite") == cli.EXIT_INPUT_ERROR
    assert "fuzzynav did not write" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize(
    ("mode", "where"),
    [("smoothed", "fuzzynav.pipeline.draw_report"), ("online", "fuzzynav.streaming.split_online")],
)
def test_a_run_stopped_half_way_leaves_the_previous_outputs(
    epoch_log, tmp_path, monkeypatch, mode, where
):
    """Stopped while drawing the report, or (online, read in parts) while the tables are being
    written: the previous run's outputs stay as they were, and nothing half-written is left."""
    out = tmp_path / "run"
    assert main(["-q", "run", str(epoch_log), "--out", str(out), "--mode", mode]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    module, name = where.rsplit(".", 1)
    real = getattr(importlib.import_module(module), name)
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1 or mode == "smoothed":
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(where, interrupted)
    argv = ["-q", "run", str(epoch_log), "--out", str(out), "--overwrite", "--mode", mode]
    assert main(argv) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_run_exports_the_track_for_map_tools(epoch_log, tmp_path) -> None:
    import json
    import xml.etree.ElementTree as ET

    out = tmp_path / "run"
    assert main(["-q", "run", str(epoch_log), "--out", str(out)]) == 0
    estimates = pd.read_csv(out / "estimates.csv")
    assert {"lat", "lon", "qw", "qx", "qy", "qz"} <= set(estimates.columns)
    geo = json.loads((out / "track.geojson").read_text())
    line = geo["features"][0]["geometry"]
    assert line["type"] == "LineString"
    assert line["coordinates"][0] == pytest.approx(
        [estimates["lon"].iloc[0], estimates["lat"].iloc[0]], abs=1e-7
    )
    assert len(line["coordinates"]) == pytest.approx(estimates["t"].iloc[-1] - EPOCH, abs=2)
    stops = [f for f in geo["features"] if f["properties"].get("kind") == "stop"]
    assert len(stops) == 6
    gpx = ET.parse(out / "track.gpx").getroot()
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    points = gpx.findall(".//g:trkpt", ns)
    assert len(points) == len(line["coordinates"])
    assert points[0].find("g:time", ns).text.startswith("2023-11-14T22:13:20")


def test_the_track_written_in_pieces_is_the_track_written_whole(tmp_path, monkeypatch) -> None:
    """GeoJSON and GPX are written a chunk of points at a time (a day's track is never one
    string): any chunking gives the same bytes, and the GeoJSON parses to every point."""
    import json

    from fuzzynav import trackexport

    n = 95
    t = EPOCH + np.arange(n, dtype=float)
    moving = np.ones(n, np.int8)
    moving[40:52] = 0
    estimates = pd.DataFrame(
        {"t": t, "lat": 48.1 + 1e-5 * np.arange(n), "lon": 11.5 - 3e-6 * np.arange(n)}
    ).assign(moving=moving)
    whole = [
        trackexport.write_geojson(estimates, tmp_path / "whole.geojson", "a <drive>"),
        trackexport.write_gpx(estimates, tmp_path / "whole.gpx", "a <drive>"),
    ]
    monkeypatch.setattr(trackexport, "CHUNK_POINTS", 7)
    parts = [
        trackexport.write_geojson(estimates, tmp_path / "parts.geojson", "a <drive>"),
        trackexport.write_gpx(estimates, tmp_path / "parts.gpx", "a <drive>"),
    ]
    for a, b in zip(whole, parts, strict=True):
        assert a.read_bytes() == b.read_bytes()
    geo = json.loads(parts[0].read_text())
    line = geo["features"][0]["geometry"]["coordinates"]
    assert len(line) == n and line[-1] == [
        round(11.5 - 3e-6 * (n - 1), 7),
        round(48.1 + 1e-5 * (n - 1), 7),
    ]
    assert [f["properties"]["t_start_s"] for f in geo["features"][1:]] == [t[40]]
    assert parts[1].read_text().count("<trkpt") == n


def test_without_matplotlib_the_run_says_so_and_draws_nothing(tmp_path, monkeypatch) -> None:
    import importlib.util

    from fuzzynav.pipeline import Progress, draw_report

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "matplotlib" else real(name, *a),
    )
    said = []

    class Notes(Progress):
        def note(self, text: str) -> None:
            said.append(text)

    assert draw_report(tmp_path, None, None, None, None, "t", progress=Notes()) == []
    assert said == ["no report (matplotlib missing): pip install 'fuzzynav[plot]'"]
    assert not any(tmp_path.iterdir())
