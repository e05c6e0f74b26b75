"""North/east (m) about a reference's first fix, and back to latitude and longitude (WGS84)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import NDArray


def has_geodetic_origin(reference: pd.DataFrame | None) -> bool:
    """Whether a reference table gives latitude and longitude (not only local north/east)."""
    return reference is not None and {"lat", "lon"} <= set(reference.columns)


#: The track is placed exactly at every this many samples and by the local derivative between.
ANCHOR_EVERY = 50


def geodetic_track(
    reference: pd.DataFrame,
    t0: float,
    north: NDArray[np.float64],
    east: NDArray[np.float64],
    *,
    anchor_every: int = ANCHOR_EVERY,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Latitude and longitude (deg) of a track that starts at (0, 0) at ``t0``, placed where the
    reference is at ``t0`` (its positions interpolated there), on the tangent plane of the
    reference's first fix.

    The exact transform (pymap3d) is taken at every ``anchor_every``-th sample and at 1 m north
    and east of it; the samples between are placed by that local derivative, which is good to
    well under a millimetre over the few tens of metres between anchors.
    """
    import pymap3d

    from fuzzynav.evaluation import reference_positions

    positions = reference_positions(reference)
    start = [float(np.interp(t0, reference["t"], positions[:, k])) for k in range(2)]
    lat0, lon0 = float(reference["lat"].iloc[0]), float(reference["lon"].iloc[0])
    alt0 = float(reference["alt"].iloc[0]) if "alt" in reference else 0.0
    n, e = north + start[0], east + start[1]
    anchor = (np.arange(n.size) // anchor_every) * anchor_every
    a = np.unique(anchor)
    offsets = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    lat = np.empty((3, a.size))
    lon = np.empty((3, a.size))
    for k, (dn, de) in enumerate(offsets):
        la, lo, _ = pymap3d.ned2geodetic(n[a] + dn, e[a] + de, np.zeros(a.size), lat0, lon0, alt0)
        lat[k], lon[k] = la, lo
    slot = np.searchsorted(a, anchor)
    dn, de = n - n[anchor], e - e[anchor]
    out_lat = lat[0, slot] + (lat[1, slot] - lat[0, slot]) * dn + (lat[2, slot] - lat[0, slot]) * de
    out_lon = lon[0, slot] + (lon[1, slot] - lon[0, slot]) * dn + (lon[2, slot] - lon[0, slot]) * de
    return out_lat, out_lon
