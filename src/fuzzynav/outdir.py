"""One run per output directory, replaced whole or not at all.

A command writes everything into a staging directory beside ``--out``; only when it has finished
is the staging directory renamed onto ``--out``. A failure or Ctrl-C leaves the previous outputs
(or none), never a mixture of two runs. An existing, non-empty ``--out`` is refused unless the
user asks for ``--overwrite``, and even then only a directory fuzzynav wrote (it holds
:data:`MARKER`) is replaced, so a mistyped ``--out ~`` cannot delete anything.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from fuzzynav import __version__
from fuzzynav.atomic import current_umask
from fuzzynav.errors import FuzzynavError

#: The file that marks a directory as one fuzzynav run's outputs.
MARKER = ".fuzzynav-run"


def check_output_directory(target: Path, overwrite: bool) -> None:
    """Refuse, before any work, an ``--out`` that the run may not replace."""
    if target.exists() and not target.is_dir():
        raise FuzzynavError(f"{target}: --out is a file, not a directory; choose another --out")
    if not target.is_dir() or not any(target.iterdir()):
        return
    if not overwrite:
        raise FuzzynavError(
            f"{target}: already holds files; give --overwrite to replace that run, or another --out"
        )
    if not (target / MARKER).is_file():
        raise FuzzynavError(
            f"{target}: holds files fuzzynav did not write (no {MARKER}); it is not replaced: "
            "choose another --out"
        )


@contextlib.contextmanager
def output_directory(target: Path, *, overwrite: bool, command: str) -> Iterator[Path]:
    """Yield a staging directory; on success it replaces ``target`` (see the module docstring).

    Parameters
    ----------
    target : Path
        The ``--out`` directory.
    overwrite : bool
        Whether a previous run's directory there may be replaced.
    command : str
        What wrote it, recorded in :data:`MARKER`.
    """
    target = Path(target)
    check_output_directory(target, overwrite)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent))
    try:
        yield staging
        marker = {"command": command, "fuzzynav": __version__}
        (staging / MARKER).write_text(json.dumps(marker) + "\n", encoding="utf-8")
        for path in [staging, *staging.rglob("*")]:
            if path.is_dir():
                os.chmod(path, 0o777 & ~current_umask())  # mkdtemp makes it private
        if target.exists():
            check_output_directory(target, overwrite)  # nothing else wrote there meanwhile
            old = Path(
                tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent)
            )
            os.replace(target, old / target.name)
            os.replace(staging, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(staging, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def final_paths(staging: Path, target: Path, paths: list[Path]) -> list[Path]:
    """Where ``paths`` written under ``staging`` are once it is ``target``."""
    return [target / Path(p).relative_to(staging) for p in paths]
