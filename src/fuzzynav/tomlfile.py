"""Reading a TOML file a user gave: its contents, or a one-line error naming the file."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from fuzzynav.errors import FuzzynavError


def read_toml(
    path: str | os.PathLike[str], what: str, error: type[FuzzynavError] = FuzzynavError
) -> dict[str, Any]:
    """The parsed TOML at ``path``; ``error`` saying "no such ``what``" or "not valid TOML"."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
