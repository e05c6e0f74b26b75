"""A driver's steering on a straight road: the yaw wander of lane keeping.

No road is driven straight to a hundredth of a degree per second. The driver keeps the lane with
small steering corrections, and the heading wanders about the road's by a fraction of a degree.
On the real comma2k19 drive (`../shared/data`; 8-20 m/s, median 17.6 m/s), the z gyro's 2-s
means, less their median, spread by about 0.1 °/s: 40 % lie below 0.05 °/s, 81 % below
0.15 °/s and 99 % below 0.5 °/s. Those figures include its gentle curves and its gyro's own
noise (about 0.02 °/s on 2-s means). That is about 0.17 °/s at 30 m/s. The simulator's
straights, without this, have 80-87 % of `highway` below 0.05 °/s.

The wander is a sum of sinusoids in heading, scaled by speed so that a stopped vehicle does not
steer and the path's curvature wander is the same at any speed:

    δψ(t) = v(t) / V_REF · Σ_i a_i sin(2π f_i t + φ_i),

with ``f_i`` log-uniform in 0.05-0.5 Hz and ``a_i`` set so that the yaw rate at ``V_REF`` has
the standard deviation asked for. Its derivatives are in closed form, as the rest of the
trajectory's (:mod:`~fuzzynav.sim.trajectory`). At 0.1 °/s the heading wanders by at most
0.4-0.6° on `highway` and the vehicle stays within 0.3-0.8 m of its lane's centre (three draws).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Speed (m/s) at which the yaw-rate standard deviation of the wander is given: a highway's.
V_REF = 30.0
#: Band of the steering corrections (Hz), and the number of sinusoids drawn in it.
BAND_HZ = (0.05, 0.5)
COMPONENTS = 8


@dataclass(frozen=True)
class Steering:
    """The heading wander's sinusoids: amplitudes (rad, at ``V_REF``), frequencies (Hz) and
    phases (rad)."""

    amplitude: NDArray[np.float64]
    frequency: NDArray[np.float64]
    phase: NDArray[np.float64]

    def wave(
        self, t: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Σ a_i sin(2π f_i t + φ_i) and its first and second time derivatives at ``t`` (s)."""
        w = 2.0 * math.pi * self.frequency
        arg = np.outer(t, w) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return s @ self.amplitude, c @ (self.amplitude * w), -(s @ (self.amplitude * w * w))


def draw_steering(rng: np.random.Generator, yaw_rate_std_deg_s: float) -> Steering:
    """A wander whose yaw rate at ``V_REF`` has ``yaw_rate_std_deg_s`` (deg/s) of standard
    deviation, drawn from ``rng``."""
    low, high = np.log(BAND_HZ[0]), np.log(BAND_HZ[1])
    frequency = np.exp(rng.uniform(low, high, COMPONENTS))
    phase = rng.uniform(0.0, 2.0 * math.pi, COMPONENTS)
    # each sinusoid's rate a_i 2π f_i cos(·) has variance (a_i 2π f_i)² / 2: share σ² equally
    rate = math.radians(yaw_rate_std_deg_s) * math.sqrt(2.0 / COMPONENTS)
    return Steering(rate / (2.0 * math.pi * frequency), frequency, phase)
