"""The track for map tools: GeoJSON (RFC 7946) and GPX 1.1, one point per second.

Written by ``fuzzynav run`` when the log's reference places the track on the Earth (estimates with
``lat``/``lon``). The GeoJSON holds the fused track as a LineString with the stops as Points; the
GPX holds it as one track segment. A point's time is written when the log's clock is the Unix
epoch (``t`` beyond 1e8 s); otherwise GPX points carry none (the element is optional).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Iterator
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
import pandas as pd

from fuzzynav.atomic import write_pieces_atomic
from fuzzynav.runs import intervals

#: Seconds between exported points.
STEP_S = 1.0
#: Decimal places of the coordinates (1e-7 deg is 1 cm).
DIGITS = 7


def _points(estimates: pd.DataFrame) -> pd.DataFrame:
    t = estimates["t"].to_numpy()
    bins = np.floor((t - t[0]) / STEP_S)
    keep = np.concatenate([[True], np.diff(bins) > 0])
    keep[-1] = True
    return estimates[keep]


def _time(t: float) -> str | None:
    if t < 1e8:
        return None
    stamp = _dt.datetime.fromtimestamp(t, tz=_dt.UTC)
    return stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z")


#: Points formatted at a time, so a day's track is never one string or list in memory.
CHUNK_POINTS = 10_000


def _coordinates(points: pd.DataFrame) -> Iterator[str]:
    """The points' ``[lon, lat]`` pairs as the JSON a list of them would give, in pieces."""
    lon, lat = points["lon"].to_numpy(), points["lat"].to_numpy()
    for a in range(0, len(points), CHUNK_POINTS):
        pairs = [
            [round(x, DIGITS), round(y, DIGITS)]
            for x, y in zip(
                lon[a : a + CHUNK_POINTS].tolist(), lat[a : a + CHUNK_POINTS].tolist(), strict=True
            )
        ]
        yield (", " if a else "") + json.dumps(pairs)[1:-1]


def write_geojson(estimates: pd.DataFrame, path: str | os.PathLike[str], name: str) -> Path:
    """The fused track and its stops as a GeoJSON FeatureCollection (lon, lat order)."""
    line = {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": []},
        "properties": {
            "name": name,
            "t_start_s": float(estimates["t"].iloc[0]),
            "t_end_s": float(estimates["t"].iloc[-1]),
            "source": "fuzzynav fused estimate",
        },
    }
    stops = []
    moving = estimates["moving"].to_numpy()
    for a, b in intervals(moving == 0):
        row = estimates.iloc[a]
        stops.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "Point",
                    "coordinates": [round(row["lon"], DIGITS), round(row["lat"], DIGITS)],
                },
                "properties": {
                    "kind": "stop",
                    "t_start_s": float(row["t"]),
                    "duration_s": float(estimates["t"].iloc[b] - row["t"]),
                },
            }
        )
    # the line's coordinates go in where its JSON has an empty list, the first in the text
    head, tail = json.dumps(line).split('"coordinates": []', 1)

    def pieces() -> Iterator[str]:
        yield '{"type": "FeatureCollection", "features": [' + head + '"coordinates": ['
        yield from _coordinates(_points(estimates))
        yield "]" + tail + "".join(", " + json.dumps(stop) for stop in stops) + "]}\n"

    write_pieces_atomic(path, pieces())
    return Path(path)


def write_gpx(estimates: pd.DataFrame, path: str | os.PathLike[str], name: str) -> Path:
    """The fused track as a GPX 1.1 track."""
    points = _points(estimates)

    def pieces() -> Iterator[str]:
        yield (
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            '<gpx version="1.1" creator="fuzzynav" xmlns="http://www.topografix.com/GPX/1/1">\n'
            f"<trk><name>{escape(name)}</name><trkseg>\n"
        )
        t, lat, lon = (points[c].to_numpy() for c in ("t", "lat", "lon"))
        for a in range(0, len(points), CHUNK_POINTS):
            rows = []
            for when, y, x in zip(
                *(v[a : a + CHUNK_POINTS].tolist() for v in (t, lat, lon)), strict=True
            ):
                stamp = _time(when)
                inner = f"<time>{stamp}</time>" if stamp else ""
                rows.append(f'<trkpt lat="{y:.{DIGITS}f}" lon="{x:.{DIGITS}f}">{inner}</trkpt>\n')
            yield "".join(rows)
        yield "</trkseg></trk>\n</gpx>\n"

    write_pieces_atomic(path, pieces())
    return Path(path)
