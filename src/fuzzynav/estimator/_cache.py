"""numba's on-disk cache of the kernels, kept true to their sources.

numba keys a cached function by the contents of its own file, but ``_online.advance`` compiles
the ``_kernels`` functions it calls into itself. After an edit to ``_kernels.py`` alone, or an
upgrade that changes only that file (pip leaves numba's files in ``__pycache__``), the cache
would go on running the old code. :func:`refresh` runs before any kernel is loaded or compiled:
it compares one hash of all the kernel sources with the one the cache was made from, and drops
the cache's files when they differ. It looks after the cache beside the sources; one that
``NUMBA_CACHE_DIR`` moves elsewhere is the user's to clear.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The modules whose compiled functions call one another's (the estimator's kernels).
SOURCES = ("_kernels.py", "_online.py")
#: The file in ``__pycache__`` that holds the hash the cache was made from.
STAMP = "fuzzynav-kernels.sha256"


def refresh(directory: Path = Path(__file__).parent) -> bool:
    """Drop the cached kernels of ``directory``'s :data:`SOURCES` if any source changed since the
    cache was made. Returns whether it dropped them (or found no record of the sources)."""
    digest = hashlib.sha256()
    for name in SOURCES:
        digest.update((directory / name).read_bytes())
    wanted = digest.hexdigest()
    cache = directory / "__pycache__"
    stamp = cache / STAMP
    try:
        if stamp.read_text(encoding="ascii") == wanted:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    try:  # the stamp written whole or not at all: a test's workers may start together
        for name in SOURCES:
            for stale in cache.glob(f"{Path(name).stem}.*.nb[ic]"):
                stale.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        partial = cache / f"{STAMP}.{os.getpid()}"
        partial.write_text(wanted, encoding="ascii")
        os.replace(partial, stamp)
    except OSError:  # a read-only install: numba keeps its cache elsewhere, as said above
        pass
    return True
