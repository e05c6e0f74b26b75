"""``fuzzynav follow``: a growing file and a stream, estimated as they arrive."""

from __future__ import annotations

import io
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from fuzzynav.errors import LogFormatError
from fuzzynav.estimator.online import OnlineEstimator
from fuzzynav.follow import FollowSettings, follow
from fuzzynav.sim import SimulationSettings, simulate


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The first 120 s of the paper's drive as a canonical imu.csv, and its online rows."""
    drive = simulate("paper", SimulationSettings(seed=2, sensor_seed=0))
    directory = tmp_path_factory.mktemp("recorded")
    drive.write(directory)
    path = directory / "imu.csv"
    lines = path.read_text().splitlines(keepends=True)[: 1 + 2400]
    path.write_text("".join(lines))
    imu = pd.read_csv(path)
    est = OnlineEstimator(rate_hz=drive.log.metadata.rate_hz)
    cols = imu.to_numpy()
    rows = [est.update(cols[:, 0], cols[:, 1:4], cols[:, 4:7], cols[:, 7:10]), est.finish()]
    return lines, pd.concat(rows, ignore_index=True)


def _parse(text: str) -> pd.DataFrame:
    return pd.read_csv(io.StringIO(text))


def _agree(got: pd.DataFrame, expected: pd.DataFrame) -> None:
    assert list(got.columns) == list(expected.columns)
    assert len(got) == len(expected)
    np.testing.assert_allclose(got.to_numpy(float), expected.to_numpy(float), rtol=1e-8, atol=1e-9)


def test_follows_a_growing_file(tmp_path, recorded):
    """A writer appends the log in bursts (some lines cut in two) while follow reads it: the
    rows come out as they become final, and they are the online estimator's."""
    lines, expected = recorded
    path = tmp_path / "imu.csv"
    path.write_text(lines[0])
    out: list[tuple[float, str]] = []

    def writer() -> None:
        with open(path, "a", encoding="utf-8") as f:
            for start in range(1, len(lines), 300):
                burst = "".join(lines[start : start + 300])
                cut = len(burst) // 2
                f.write(burst[:cut])
                f.flush()
                time.sleep(0.02)
                f.write(burst[cut:])
                f.flush()
                time.sleep(0.05)

    thread = threading.Thread(target=writer)
    thread.start()
    follow(path, lambda text: out.append((time.monotonic(), text)),
           follow_settings=FollowSettings(poll_s=0.01, idle_s=1.0))  # fmt: skip
    thread.join()
    _agree(_parse("".join(text for _, text in out)), expected)
    # rows arrived in many writes while the file grew, not all at the end
    assert len(out) > 5


def test_follows_standard_input(recorded):
    lines, expected = recorded
    result = subprocess.run(
        [sys.executable, "-m", "fuzzynav", "-q", "follow", "-"],
        input="".join(lines),
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    _agree(_parse(result.stdout), expected)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "no header line"),
        ("t,acc_x,acc_y,acc_z\n0,0,0,9.8\n", "the header lacks gyr_x"),
        ("t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n", "no data rows"),
        ("t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z\n0,0,0,-9.8,0,0,x\n", "line 2: .* not 7 numbers"),
    ],
)
def test_bad_streams(text, message):
    with pytest.raises(LogFormatError, match=message) as error:
        follow(io.StringIO(text), lambda _: None)
    assert "\n" not in str(error.value)


def test_units_are_checked(recorded):
    lines, _ = recorded
    header, rows = lines[0], lines[1:400]
    in_g = [",".join([r.split(",")[0], *(f"{float(v) / 9.80665:.6f}" for v in r.split(",")[1:4]),
                      *r.split(",")[4:]]) for r in rows]  # fmt: skip
    with pytest.raises(LogFormatError, match="looks like g"):
        follow(io.StringIO(header + "".join(in_g)), lambda _: None)


def test_follow_closed_prints_the_closed_rows(recorded, tmp_path):
    """`--closed`: the rows of the stream, each segment closed on the stop it reaches (bit
    2048), the same as OnlineEstimator(closing=True) on the whole log."""
    lines, _ = recorded
    path = tmp_path / "imu.csv"
    path.write_text("".join(lines))
    result = subprocess.run(
        [sys.executable, "-m", "fuzzynav", "-q", "follow", str(path), "--closed", "--idle", "0.2"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    imu = pd.read_csv(path).to_numpy()
    est = OnlineEstimator(rate_hz=20.0, closing=True)
    whole = [est.update(imu[:, 0], imu[:, 1:4], imu[:, 4:7], imu[:, 7:10]), est.finish()]
    expected = pd.concat(whole, ignore_index=True)
    got = _parse(result.stdout)
    _agree(got, expected)
    assert (got["quality"] & 2048 > 0).any()
