"""Runs of a boolean series: the stops, turns and gaps of a drive as index intervals."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def intervals(mask: ArrayLike) -> list[tuple[int, int]]:
    """Maximal runs of True in ``mask`` as ``(first, last)`` sample indices (inclusive)."""
    padded = np.concatenate([[False], np.asarray(mask, bool), [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]
