"""The errors of one solution, against a reference (GNSS, CAN) or against simulated truth: one
type, :class:`Metrics`, made by one function, :func:`metrics`, given by name by
:meth:`Metrics.as_dict`, with its units in :data:`UNITS`; and metrics.json's text, strict JSON,
from :func:`json_text`."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, is_dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Metrics:
    """Errors of one solution at the compared epochs (degrees, m/s, m, %).

    The attitude's (``pitch_*``, ``roll_*``) are None against a reference that has none (GNSS);
    a statistic of no epochs (no heading reference while the vehicle never moved) is NaN.
    ``distance`` is the reference's or the truth's path length (m), ``epochs`` how many epochs
    were compared.
    """

    heading_mean_deg: float
    heading_std_deg: float
    heading_rms_deg: float
    heading_max_deg: float
    speed_mean: float
    speed_std: float
    speed_rms: float
    final_position: float
    final_position_percent: float
    distance: float
    epochs: int
    pitch_mean_deg: float | None = None
    pitch_std_deg: float | None = None
    pitch_max_deg: float | None = None
    roll_std_deg: float | None = None
    roll_max_deg: float | None = None

    def as_dict(self) -> dict[str, float]:
        """The metrics that were measured, by name (units in :data:`UNITS`)."""
        return {name: value for name, value in asdict(self).items() if value is not None}


_NAMED_UNITS = {"final_position_percent": "% of distance", "epochs": "epochs compared"}


def _unit(name: str) -> str:
    if name in _NAMED_UNITS:
        return _NAMED_UNITS[name]
    return "deg" if name.endswith("_deg") else "m/s" if name.startswith("speed_") else "m"


#: The unit of each of :meth:`Metrics.as_dict`'s values, by name, for metrics.json.
UNITS = {field.name: _unit(field.name) for field in fields(Metrics)}


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if x.size else float("nan")


def _std(x: np.ndarray) -> float:
    return float(x.std()) if x.size else float("nan")


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    return float(np.abs(x).max()) if x.size else float("nan")


def metrics(
    heading_deg: ArrayLike,
    speed: ArrayLike,
    final_position: float,
    distance: float,
    *,
    pitch_deg: ArrayLike | None = None,
    roll_deg: ArrayLike | None = None,
) -> Metrics:
    """The :class:`Metrics` of the errors at the compared epochs: heading (deg, wrapped; only
    the epochs with a heading reference), speed (m/s), and, against truth, pitch and roll
    (deg); the final 2D position error and the path length (m)."""
    heading, speed = np.asarray(heading_deg, float), np.asarray(speed, float)
    attitude = {}
    if pitch_deg is not None and roll_deg is not None:
        pitch, roll = np.asarray(pitch_deg, float), np.asarray(roll_deg, float)
        attitude = {
            "pitch_mean_deg": _mean(pitch),
            "pitch_std_deg": _std(pitch),
            "pitch_max_deg": _max(pitch),
            "roll_std_deg": _std(roll),
            "roll_max_deg": _max(roll),
        }
    return Metrics(
        heading_mean_deg=_mean(heading),
        heading_std_deg=_std(heading),
        heading_rms_deg=_rms(heading),
        heading_max_deg=_max(heading),
        speed_mean=_mean(speed),
        speed_std=_std(speed),
        speed_rms=_rms(speed),
        final_position=float(final_position),
        final_position_percent=100.0 * final_position / distance if distance > 0 else float("nan"),
        distance=float(distance),
        epochs=int(speed.size),
        **attitude,
    )


def _plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        value = value.as_dict() if hasattr(value, "as_dict") else asdict(value)
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None  # a statistic of nothing (no stop, no heading reference): JSON has no NaN
    return value


def json_text(data: Any) -> str:
    """``data`` (dicts, lists, numbers, strings, :class:`Metrics` and other dataclasses) as the
    text of a strict JSON file such as metrics.json: numpy numbers as Python's, NaN and
    infinities, which JSON cannot hold, as null."""
    return json.dumps(_plain(data), indent=2, allow_nan=False) + "\n"
