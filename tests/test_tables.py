"""Canonical tables on disk: round trips, Parquet, metadata, atomic writes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fuzzynav import read_log, write_log
from fuzzynav.atomic import atomic_path
from fuzzynav.sim import simulate
from fuzzynav.tables import TableWriter, write_table


@pytest.fixture(scope="module")
def drive():
    return simulate("paper")


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_round_trip_keeps_samples_and_metadata(tmp_path, drive, fmt) -> None:
    files = write_log(drive.log, tmp_path, fmt=fmt)
    assert {f.name for f in files} == {f"imu.{fmt}", f"reference.{fmt}", "log.toml"}
    log = read_log(tmp_path)
    atol = 1e-9 * np.abs(drive.log.imu.to_numpy()).max() if fmt == "csv" else 0.0
    np.testing.assert_allclose(log.imu.to_numpy(), drive.log.imu.to_numpy(), rtol=1e-9, atol=atol)
    np.testing.assert_allclose(log.reference.to_numpy(), drive.log.reference.to_numpy(), rtol=1e-9)
    assert log.metadata.place == drive.log.metadata.place
    assert log.metadata.date == drive.log.metadata.date
    assert log.metadata.source == drive.log.metadata.source


def test_reading_the_imu_file_itself_finds_the_reference_beside_it(tmp_path, drive) -> None:
    write_log(drive.log, tmp_path)
    log = read_log(tmp_path / "imu.csv")
    assert log.reference is not None
    other = tmp_path / "elsewhere.csv"
    drive.log.reference.iloc[:10].to_csv(other, index=False)
    assert len(read_log(tmp_path / "imu.csv", reference=other).reference) == 10


def test_failed_write_leaves_no_file_behind(tmp_path) -> None:
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_previous_file(tmp_path, monkeypatch) -> None:
    target = tmp_path / "out.csv"
    write_table(pd.DataFrame({"a": [1.0]}), target)
    before = target.read_bytes()

    real = TableWriter.write

    def crash_half_way(self, frame):
        real(self, frame.iloc[:1])  # a row on disk, in the temporary file
        self._file.flush()
        raise OSError("no space left on device")

    monkeypatch.setattr(TableWriter, "write", crash_half_way)
    with pytest.raises(OSError, match="no space"):
        write_table(pd.DataFrame({"a": [2.0, 3.0]}), target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_table_written_in_parts_equals_it_written_whole(tmp_path, suffix) -> None:
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    rng = np.random.default_rng(3)
    frame = pd.DataFrame(
        {"t": np.arange(10) * 0.01 + 1.7e9, "x": rng.normal(size=10), "n": np.arange(10)}
    )
    whole = write_table(frame, tmp_path / f"whole{suffix}")
    with TableWriter(tmp_path / f"parts{suffix}") as out:
        for part in (frame[:3], frame[3:3], frame[3:]):
            out.write(part)
        assert not (tmp_path / f"parts{suffix}").exists()  # only once the block ends
    assert out.rows == 10
    if suffix == ".csv":
        assert (tmp_path / "parts.csv").read_bytes() == whole.read_bytes()
    else:
        back = pd.read_parquet(tmp_path / "parts.parquet")
        pd.testing.assert_frame_equal(back, pd.read_parquet(whole))


def test_a_table_written_in_parts_is_not_left_half_written(tmp_path) -> None:
    with pytest.raises(RuntimeError), TableWriter(tmp_path / "t.csv") as out:
        out.write(pd.DataFrame({"a": [1.0]}))
        raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []


def test_csv_is_written_with_enough_digits(tmp_path) -> None:
    """10 significant digits: t to 10 µs below 10⁵ s, small rates to 1e-9 relative."""
    frame = pd.DataFrame({"t": [3599.99], "gyr_x": [1.234567890123e-5]})
    path = write_table(frame, tmp_path / "x.csv")
    back = pd.read_csv(path)
    assert back["t"].iloc[0] == 3599.99
    assert back["gyr_x"].iloc[0] == pytest.approx(1.234567890123e-5, rel=1e-9)


def test_parquet_without_pyarrow_says_how_to_get_it(tmp_path, monkeypatch, drive) -> None:
    import sys

    from fuzzynav.errors import LogFormatError

    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(LogFormatError, match=r"writing Parquet needs pyarrow.*fuzzynav\[parquet\]"):
        write_log(drive.log, tmp_path, fmt="parquet")
    (tmp_path / "imu.parquet").write_bytes(b"PAR1")
    with pytest.raises(LogFormatError, match="reading Parquet needs pyarrow"):
        read_log(tmp_path / "imu.parquet")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["imu.parquet"]


def test_corrupt_parquet_is_one_line(tmp_path) -> None:
    from fuzzynav.errors import LogFormatError

    (tmp_path / "imu.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(LogFormatError, match="not a readable Parquet file") as info:
        read_log(tmp_path)
    assert "\n" not in str(info.value)
