"""The fuzzy inputs adapted to each log's own vibration level (beyond the paper).

The accumulated jerk measures vibration, and vehicles and sensors differ by ×10: a smooth sedan
cruising reads as little accumulated jerk as a compact idling at a light. Table 1 and its
membership functions stay as they are; their breakpoints are scaled by one factor per log,

    s = clip(median ΣAJ of the samples that certainly move / ΣAJ at High's start, s_min, s_max),

where ΣAJ = AJx + AJy + AJz and "the start of High" is the sum of the inputs' breakpoints above
which only High holds (p5). The samples that certainly move are found without the accelerometers:
a vehicle at rest does not rotate, while a moving one pitches and rolls on its suspension, so
they are the samples whose gyro rates, averaged over ``rate_smoothing_s`` (which removes engine
vibration), scatter over 1 s by more than ``active_rate_std``. A quiet vehicle's breakpoints come
down; a rough one's go up (a diesel van idles at a ΣAJ that Table 1 reads as Medium), at most to
``max_scale``; a log with too little certain motion keeps Table 1's.

The motion alone does not place the rest: a van crawling in traffic moves at a ΣAJ barely above
its idle, and with the scale from its motion its engine's shake at rest reads Medium on one axis,
so that Table 2 sees Uncertainty through most of each stop and finds a stop only where the
rating happens to dip. Once the physical checks have confirmed stops, their own accumulated jerk
tells where the rest is (:func:`rest_scale`): the scale is raised until each axis's 90th
percentile at those stops lies where Low alone holds (below Medium's start), by at most
``rest_headroom`` times the motion's scale (the moving median then stays in Medium, near the
start of High).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from fuzzynav.estimator.fuzzy import FuzzySettings, Trapezoid
from fuzzynav.runs import moving_average, samples


@dataclass(frozen=True)
class VibrationAdaptationSettings:
    """How the membership breakpoints follow the log's vibration (docs/estimator.md).

    Parameters
    ----------
    enabled : bool
        Scale the breakpoints (False is the paper's fixed Figure 3).
    active_rate_std : float
        1-s scatter (rad/s, the norm of the three axes' standard deviations) of the averaged
        gyro rates above which a sample certainly moves; default 0.012 rad/s: twice the 99th
        percentile of simulated stops (0.006-0.008) and 2.4-4 times the real drives' stopped
        medians (0.003-0.005), below the moving medians (0.017-0.053).
    rate_smoothing_s : float
        Moving average (s) applied to the gyro rates before their scatter is taken.
    min_active_s : float
        Certain motion (s) a log needs before its breakpoints are scaled.
    min_scale : float
        Smallest scale factor.
    max_scale : float
        Largest scale factor (default 3: the simulated van's moving median ΣAJ is 19 m/s², twice
        the start of High, and its idle 5.6 m/s²).
    rest_quantile : float
        Quantile of each axis's accumulated jerk at the confirmed stops that must lie where Low
        alone holds, below Medium's start (:func:`rest_scale`).
    rest_headroom : float
        Largest factor by which the rest may raise the motion's scale; default 1.3, about
        √(9.4 / 5.5): the moving median then lies halfway (geometrically) between the end of
        Low's plateau and the start of High, in Table 1's ΣAJ.
    """

    enabled: bool = True
    active_rate_std: float = 0.012
    rate_smoothing_s: float = 0.2
    min_active_s: float = 10.0
    min_scale: float = 0.25
    max_scale: float = 3.0
    rest_quantile: float = 0.9
    rest_headroom: float = 1.3


def rate_scatter(
    gyr: NDArray[np.float64], rate_hz: float, smoothing_s: float, window_s: float = 1.0
) -> NDArray[np.float64]:
    """Norm over the axes of the centred ``window_s`` standard deviation of the gyro rates
    averaged over ``smoothing_s`` (rad/s), per sample."""
    smooth = moving_average(gyr, samples(smoothing_s, rate_hz))
    window = samples(window_s, rate_hz, least=2)
    mean = moving_average(smooth, window)
    square = moving_average(smooth**2, window)
    return np.sqrt(np.maximum(square - mean**2, 0.0).sum(axis=1))


def high_onset(settings: FuzzySettings) -> float:
    """Σ over the inputs of the level (m/s²) above which only High holds (Medium's end)."""
    return float(sum(variable.term("Medium").d for variable in settings.inputs))


def scaled(settings: FuzzySettings, scale: float) -> FuzzySettings:
    """``settings`` with every input breakpoint multiplied by ``scale``."""
    inputs = tuple(
        replace(
            variable,
            terms=tuple(
                (name, Trapezoid(*(scale * p for p in mf.as_list()))) for name, mf in variable.terms
            ),
        )
        for variable in settings.inputs
    )
    return replace(settings, inputs=inputs)


@dataclass(frozen=True)
class Adaptation:
    """The scale chosen for a log and what it was measured on.

    Attributes
    ----------
    scale : float
        Factor applied to the breakpoints (1: Table 1's own).
    active_s : float
        Seconds of certain motion found.
    active_level : float
        Median ΣAJ (m/s²) over them (NaN when none).
    """

    scale: float
    active_s: float
    active_level: float

    def apply(self, settings: FuzzySettings) -> FuzzySettings:
        return settings if self.scale == 1.0 else scaled(settings, self.scale)


def certain_motion(
    scatter: NDArray[np.float64], settings: VibrationAdaptationSettings
) -> NDArray[np.bool_]:
    """The samples that certainly move: their :func:`rate_scatter` (rad/s) above
    ``active_rate_std`` (a vehicle at rest does not rotate)."""
    return scatter > settings.active_rate_std


def adapt_to_vibration(
    gyr: NDArray[np.float64],
    accumulated: NDArray[np.float64],
    rate_hz: float,
    fuzzy: FuzzySettings,
    settings: VibrationAdaptationSettings,
    scatter: NDArray[np.float64] | None = None,
) -> Adaptation:
    """The breakpoint scale for a log from its gyro rates (rad/s) and accumulated jerk (m/s²);
    ``scatter`` is their :func:`rate_scatter` at ``settings.rate_smoothing_s`` when the caller
    has it."""
    if not settings.enabled:
        return Adaptation(1.0, 0.0, float("nan"))
    if scatter is None:
        scatter = rate_scatter(gyr, rate_hz, settings.rate_smoothing_s)
    total = accumulated.sum(axis=1)
    active = certain_motion(scatter, settings) & np.isfinite(total)
    active_s = float(active.sum()) / rate_hz
    if active_s < settings.min_active_s:
        return Adaptation(1.0, active_s, float("nan"))
    level = float(np.median(total[active]))
    scale = float(np.clip(level / high_onset(fuzzy), settings.min_scale, settings.max_scale))
    return Adaptation(scale, active_s, level)


def rest_scale(
    accumulated: NDArray[np.float64],
    stopped: NDArray[np.bool_],
    adaptation: Adaptation,
    fuzzy: FuzzySettings,
    settings: VibrationAdaptationSettings,
) -> Adaptation:
    """``adaptation`` with its scale raised so that the accumulated jerk (n, 3; m/s²) of the
    ``stopped`` samples (the confirmed stops) reads Low: each axis's ``rest_quantile`` at most
    the start of its Medium set, by at most ``rest_headroom`` and ``max_scale``. Unchanged when
    the adaptation is off, when there are no stops, or when the rest already reads Low."""
    if not settings.enabled or not stopped.any():
        return adaptation
    rest = accumulated[stopped]
    rest = rest[np.isfinite(rest).all(axis=1)]
    if rest.size == 0:
        return adaptation
    low_alone = np.array([variable.term("Medium").a for variable in fuzzy.inputs])
    needed = float(np.max(np.quantile(rest, settings.rest_quantile, axis=0) / low_alone))
    if needed <= adaptation.scale:
        return adaptation
    ceiling = min(adaptation.scale * settings.rest_headroom, settings.max_scale)
    return replace(adaptation, scale=min(needed, ceiling))


def motion_shake(
    rate_scatter_: NDArray[np.float64],
    force_scatter: NDArray[np.float64],
    rate_hz: float,
    settings: VibrationAdaptationSettings,
) -> tuple[float, float] | None:
    """Median gyro (rad/s) and specific-force (m/s²) scatter of the samples that certainly move
    (gyro scatter above ``active_rate_std``), the log's own level of motion; None with less than
    ``min_active_s`` of it. Both scatters are :func:`rate_scatter` at the same smoothing."""
    active = certain_motion(rate_scatter_, settings)
    if float(active.sum()) / rate_hz < settings.min_active_s:
        return None
    return float(np.median(rate_scatter_[active])), float(np.median(force_scatter[active]))
