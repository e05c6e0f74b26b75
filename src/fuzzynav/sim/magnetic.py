"""Transient magnetic disturbances: power lines and passing vehicles.

Each disturbance is a field of fixed direction in the navigation frame whose strength rises and
falls as a Gaussian in time (the vehicle passing under a line, a truck passing by). Power lines are
weaker and longer, vehicles stronger and shorter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Kinds of disturbance: (Gaussian σ range in s, peak amplitude range in µT).
DISTURBANCE_KINDS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "power_line": ((2.0, 6.0), (5.0, 20.0)),
    "vehicle": ((0.4, 1.5), (10.0, 60.0)),
}


@dataclass(frozen=True)
class Disturbance:
    """One transient disturbance.

    Attributes
    ----------
    kind : str
        ``"power_line"`` or ``"vehicle"``.
    t_center : float
        Time of the peak (s).
    width : float
        Gaussian σ in time (s).
    amplitude : float
        Peak strength (µT).
    direction_n : tuple of float
        Unit direction in NED.
    """

    kind: str
    t_center: float
    width: float
    amplitude: float
    direction_n: tuple[float, float, float]


def draw_disturbances(
    rng: np.random.Generator, duration: float, per_hour: float
) -> tuple[Disturbance, ...]:
    """Poisson number of disturbances (mean ``per_hour`` · duration/3600) at uniform times."""
    count = int(rng.poisson(per_hour * duration / 3600.0)) if per_hour > 0 else 0
    events = []
    kinds = list(DISTURBANCE_KINDS)
    for _ in range(count):
        kind = kinds[int(rng.integers(len(kinds)))]
        (w0, w1), (a0, a1) = DISTURBANCE_KINDS[kind]
        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        events.append(
            Disturbance(
                kind=kind,
                t_center=float(rng.uniform(0.0, duration)),
                width=float(rng.uniform(w0, w1)),
                amplitude=float(rng.uniform(a0, a1)),
                direction_n=tuple(float(x) for x in direction),
            )
        )
    return tuple(sorted(events, key=lambda e: e.t_center))


def disturbance_field(
    t: NDArray[np.float64], events: tuple[Disturbance, ...]
) -> NDArray[np.float64]:
    """Sum of the disturbances' fields (µT, NED) at times ``t``, shape (n, 3)."""
    field = np.zeros((t.size, 3))
    for event in events:
        lo, hi = np.searchsorted(
            t, [event.t_center - 6 * event.width, event.t_center + 6 * event.width]
        )
        z = (t[lo:hi] - event.t_center) / event.width
        field[lo:hi] += (
            event.amplitude * np.exp(-0.5 * z * z)[:, None] * np.asarray(event.direction_n)
        )
    return field
