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
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
import pandas as pd

from fuzzynav.atomic import write_text_atomic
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


def write_geojson(estimates: pd.DataFrame, path: str | os.PathLike[str], name: str) -> Path:
    """The fused track and its stops as a GeoJSON FeatureCollection (lon, lat order)."""
    points = _points(estimates)
    line = [
        [round(lon, DIGITS), round(lat, DIGITS)]
        for lat, lon in zip(points["lat"], points["lon"], strict=True)
    ]
    features = [
        {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": line},
            "properties": {
                "name": name,
                "t_start_s": float(estimates["t"].iloc[0]),
                "t_end_s": float(estimates["t"].iloc[-1]),
                "source": "fuzzynav fused estimate",
            },
        }
    ]
    moving = estimates["moving"].to_numpy()
    for a, b in intervals(moving == 0):
        row = estimates.iloc[a]
        features.append(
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
    text = json.dumps({"type": "FeatureCollection", "features": features})
    write_text_atomic(path, text + "\n")
    return Path(path)


def write_gpx(estimates: pd.DataFrame, path: str | os.PathLike[str], name: str) -> Path:
    """The fused track as a GPX 1.1 track."""
    points = _points(estimates)
    rows = []
    for t, lat, lon in zip(points["t"], points["lat"], points["lon"], strict=True):
        when = _time(float(t))
        inner = f"<time>{when}</time>" if when else ""
        rows.append(f'<trkpt lat="{lat:.{DIGITS}f}" lon="{lon:.{DIGITS}f}">{inner}</trkpt>')
    text = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<gpx version="1.1" creator="fuzzynav" xmlns="http://www.topografix.com/GPX/1/1">\n'
        f"<trk><name>{escape(name)}</name><trkseg>\n"
        + "\n".join(rows)
        + "\n</trkseg></trk>\n</gpx>\n"
    )
    write_text_atomic(path, text)
    return Path(path)
