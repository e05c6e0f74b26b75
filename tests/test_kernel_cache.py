"""numba's cache of the kernels follows their sources (``estimator/_cache.py``)."""

from __future__ import annotations

from fuzzynav.estimator._cache import SOURCES, STAMP, refresh


def _tree(tmp_path):
    for name in SOURCES:
        (tmp_path / name).write_text(f"# {name}\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    compiled = [cache / "_online.advance-1533.py311.nbi", cache / "_kernels.rate_one-9.py311.1.nbc"]
    for path in compiled:
        path.write_bytes(b"compiled")
    other = cache / "_online.cpython-311.pyc"  # Python's own, not numba's: left alone
    other.write_bytes(b"pyc")
    return compiled, other


def test_an_edit_to_one_kernel_source_drops_every_cached_kernel(tmp_path):
    compiled, other = _tree(tmp_path)
    assert refresh(tmp_path)  # no record yet: what is there cannot be trusted
    assert not any(p.exists() for p in compiled) and other.exists()
    assert (tmp_path / "__pycache__" / STAMP).read_text().isalnum()
    for path in compiled:  # numba compiles and caches them again
        path.write_bytes(b"compiled")
    assert not refresh(tmp_path)  # nothing changed: the cache stays
    assert all(p.exists() for p in compiled)
    # `_online.advance` has the `_kernels` functions it calls compiled in: an edit to
    # `_kernels.py` alone leaves `_online.py`'s own hash, numba's key, as it was
    (tmp_path / "_kernels.py").write_text("# _kernels.py, edited\n")
    assert refresh(tmp_path)
    assert not any(p.exists() for p in compiled) and other.exists()


def test_a_cache_that_cannot_be_written_is_left_to_numba(tmp_path):
    # a read-only install: numba keeps its cache elsewhere, and the import must not fail
    for name in SOURCES:
        (tmp_path / name).write_text(f"# {name}\n")
    (tmp_path / "__pycache__").write_text("not a directory")
    assert refresh(tmp_path)
    assert (tmp_path / "__pycache__").read_text() == "not a directory"
