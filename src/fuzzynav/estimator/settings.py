"""All estimator settings in one frozen dataclass, loadable from and savable to TOML."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from fuzzynav.atomic import write_text_atomic
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.adaptation import VibrationAdaptationSettings
from fuzzynav.estimator.attitude import AttitudeSettings
from fuzzynav.estimator.compiled import OnlineSettings, RateSettings, at_rate
from fuzzynav.estimator.confirmation import StopCheckSettings
from fuzzynav.estimator.features import FeatureSettings
from fuzzynav.estimator.fuzzy import FuzzySettings
from fuzzynav.estimator.integrity import IntegritySettings
from fuzzynav.estimator.magdrift import MagneticDriftSettings
from fuzzynav.estimator.motion import MotionSettings
from fuzzynav.estimator.selfcal import SelfCalibrationSettings
from fuzzynav.estimator.speedaid import SpeedAidSettings
from fuzzynav.estimator.static import StaticSettings
from fuzzynav.tomlfile import read_toml


@dataclass(frozen=True)
class DeadReckoningSettings:
    """Eq. 7-9.

    Parameters
    ----------
    non_negative_speed : bool
        Clamp the forward speed at 0 (a vehicle that does not reverse).
    """

    non_negative_speed: bool = True


@dataclass(frozen=True)
class EstimatorSettings:
    """Every setting of :func:`fuzzynav.estimate`, grouped by stage (units in each docstring).

    Parameters
    ----------
    min_rate_hz : float
        Logs slower than this (Hz) are refused: vehicle jerk is not observable (default 5).
    """

    features: FeatureSettings = field(default_factory=FeatureSettings)
    fuzzy: FuzzySettings = field(default_factory=FuzzySettings)
    vibration: VibrationAdaptationSettings = field(default_factory=VibrationAdaptationSettings)
    motion: MotionSettings = field(default_factory=MotionSettings)
    stop_checks: StopCheckSettings = field(default_factory=StopCheckSettings)
    static: StaticSettings = field(default_factory=StaticSettings)
    attitude: AttitudeSettings = field(default_factory=AttitudeSettings)
    dead_reckoning: DeadReckoningSettings = field(default_factory=DeadReckoningSettings)
    integrity: IntegritySettings = field(default_factory=IntegritySettings)
    self_calibration: SelfCalibrationSettings = field(default_factory=SelfCalibrationSettings)
    magnetic_drift: MagneticDriftSettings = field(default_factory=MagneticDriftSettings)
    speed_aid: SpeedAidSettings = field(default_factory=SpeedAidSettings)
    online: OnlineSettings = field(default_factory=OnlineSettings)
    min_rate_hz: float = 5.0

    def __post_init__(self) -> None:
        check_settings(self)

    def at_rate(self, rate_hz: float) -> RateSettings:
        """These settings compiled for a log at ``rate_hz`` (Hz): every window in samples, and
        the invariants that hold only at a rate checked (:func:`.compiled.at_rate`)."""
        return at_rate(self, rate_hz)

    @classmethod
    def paper(cls) -> EstimatorSettings:
        """The paper's method: fixed membership breakpoints, every Table 2 stop a stop (no
        physical checks), no integrity checks, the magnetometer used even uncalibrated (and
        never calibrated from the drive itself, nor its trend used for yaw drift), no speed from
        turns, no onset backdating, no centripetal correction of f_y, roll interpolated across
        turns, the latest stop's error rate from every stop, no closure on the stops, the
        simplified yaw (the defaults go beyond the paper on these points; docs/estimator.md says
        why and by how much). Where the paper is silent (how rule 4 and rule 2 combine, the
        start-up of a log that starts moving) the defaults stay."""
        return cls(
            vibration=VibrationAdaptationSettings(enabled=False),
            motion=MotionSettings(backdate_onset=False, settle_stop_onset=False),
            stop_checks=StopCheckSettings(enabled=False),
            integrity=IntegritySettings(enabled=False),
            self_calibration=SelfCalibrationSettings(enabled=False),
            magnetic_drift=MagneticDriftSettings(enabled=False),
            speed_aid=SpeedAidSettings(enabled=False),
            static=StaticSettings(min_rate_stop_s=0.0, use_uncalibrated_magnetometer=True),
            attitude=AttitudeSettings(
                centripetal_correction=False,
                roll_during_turns="interpolate",
                error_rate_source="latest",
                heading_closure=False,
                pitch_speed_closure=False,
                circle_levelling=False,
                full_yaw=False,
            ),
        )

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready dictionary (None values are left out, they mean "default")."""
        out: dict[str, Any] = {"min_rate_hz": self.min_rate_hz}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "fuzzy":
                out["fuzzy"] = value.to_dict()
            elif dataclasses.is_dataclass(value):
                out[f.name] = {k: v for k, v in dataclasses.asdict(value).items() if v is not None}
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "settings") -> EstimatorSettings:
        """Settings from a dictionary; missing keys keep their defaults, unknown keys are errors."""
        known = {f.name: f for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key not in known:
                raise FuzzynavError(f"{source}: unknown section {key!r}; known: {', '.join(known)}")
            if key == "fuzzy":
                try:
                    kwargs[key] = FuzzySettings.from_dict(value)
                except FuzzynavError as exc:
                    raise FuzzynavError(f"{source}: [fuzzy] {exc}") from None
            elif key == "min_rate_hz":
                kwargs[key] = value
            else:
                group = type(getattr(cls(), key))
                names = {f.name for f in fields(group)}
                for name in value:
                    if name not in names:
                        raise FuzzynavError(
                            f"{source}: [{key}] has no setting {name!r}; "
                            f"known: {', '.join(sorted(names))}"
                        )
                try:
                    kwargs[key] = group(**value)
                except (TypeError, ValueError) as exc:
                    raise FuzzynavError(f"{source}: [{key}] {exc}") from None
                except FuzzynavError as exc:
                    raise FuzzynavError(f"{source}: [{key}] {exc}") from None
        try:
            return cls(**kwargs)
        except FuzzynavError as exc:
            raise FuzzynavError(f"{source}: {exc}") from None

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the settings as TOML (atomically)."""
        write_text_atomic(path, tomli_w.dumps(self.to_dict()))
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> EstimatorSettings:
        """Read settings written by :meth:`save` (or any subset of them)."""
        return cls.from_dict(read_toml(path, "settings file"), source=str(Path(path)))


#: Settings that must be above zero (every other number must be zero or more).
POSITIVE = frozenset(
    {
        "features.window_s",
        "features.jerk_timescale_s",
        "vibration.rate_smoothing_s",
        "vibration.active_rate_std",
        "vibration.min_scale",
        "motion.forward_jerk_timescale_s",
        "stop_checks.yaw_smoothing_s",
        "stop_checks.trim_still_s",
        "stop_checks.max_rate_scatter",
        "stop_checks.max_relative_shake",
        "stop_checks.max_motion_shake",
        "stop_checks.arrival_sigmas",
        "static.min_stop_s",
        "attitude.turn_smoothing_s",
        "attitude.roll_smoothing_s",
        "attitude.turn_rate_threshold",
        "attitude.max_simplified_turn",
        "integrity.max_tilt",
        "integrity.max_speed",
        "integrity.max_drift_rate",
        "integrity.max_unaided_s",
        "online.level_memory_s",
        "magnetic_drift.window_s",
        "speed_aid.window_s",
        "speed_aid.smoothing_s",
        "online.latency_s",
        "online.closing_hold_s",
        "min_rate_hz",
    }
)
#: Settings that are fractions of the rating's universe, or shares.
FRACTIONS = frozenset(
    {
        "motion.move_rating",
        "motion.stop_rating",
        "motion.move_confirm_rating",
        "motion.rating_tolerance",
        "static.field_tolerance",
        "vibration.rest_quantile",
    }
)
#: Counts of at least one.
COUNTS = frozenset(
    {
        "self_calibration.min_stops",
        "magnetic_drift.min_windows",
        "stop_checks.min_relative_candidates",
    }
)


def _number_error(key: str, value: Any, rule: str) -> FuzzynavError:
    return FuzzynavError(f"{key} = {value!r}: must be {rule}")


def _check_value(key: str, value: Any, default: Any) -> None:
    """A setting's type from its default's, and its range from the tables above; ``key`` is
    ``"[section] name"`` (or a top-level name)."""
    dotted = key.replace("[", "").replace("] ", ".")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _number_error(key, value, "true or false")
        return
    if isinstance(default, str):
        if not isinstance(value, str):
            raise _number_error(key, value, "text")
        return
    if default is None and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _number_error(key, value, "a number")
    if isinstance(default, int) and not isinstance(value, int):
        raise _number_error(key, value, "a whole number")
    if not np.isfinite(value):
        raise _number_error(key, value, "a finite number")
    if dotted in COUNTS and value < 1:
        raise _number_error(key, value, "1 or more")
    if dotted in FRACTIONS and not 0.0 <= value <= 1.0:
        raise _number_error(key, value, "between 0 and 1")
    if (dotted in POSITIVE or default is None) and value <= 0:
        raise _number_error(key, value, "above 0")
    if value < 0:
        raise _number_error(key, value, "0 or more")


def check_settings(settings: EstimatorSettings) -> None:
    """Every setting's type and range, and the invariants between stages (one-line errors
    naming the key and what it must be).

    Raises
    ------
    FuzzynavError
    """
    _check_value("min_rate_hz", settings.min_rate_hz, 5.0)
    for f in fields(settings):
        group = getattr(settings, f.name)
        if f.name == "fuzzy" or not dataclasses.is_dataclass(group):
            continue
        for g in fields(group):
            default = g.default if g.default is not dataclasses.MISSING else g.default_factory()
            _check_value(f"[{f.name}] {g.name}", getattr(group, g.name), default)
    motion, vibration = settings.motion, settings.vibration
    if not motion.stop_rating < motion.move_rating:
        raise FuzzynavError(
            f"[motion] stop_rating = {motion.stop_rating:g} and move_rating = "
            f"{motion.move_rating:g}: stop_rating must be below move_rating"
        )
    if not vibration.min_scale <= 1.0 <= vibration.max_scale:
        raise FuzzynavError(
            f"[vibration] min_scale = {vibration.min_scale:g}, max_scale = "
            f"{vibration.max_scale:g}: must bracket 1 (Table 1 as the paper gives it)"
        )
    if vibration.rest_headroom < 1.0:
        raise _number_error(
            "[vibration] rest_headroom",
            vibration.rest_headroom,
            "1 or more (1: the motion's scale)",
        )
    for name in ("max_relative_shake", "max_relative_shake_short"):
        if getattr(settings.stop_checks, name) <= 1.0:
            raise _number_error(
                f"[stop_checks] {name}",
                getattr(settings.stop_checks, name),
                "above 1 (a stop shakes as much as the log's stops do)",
            )
    if settings.integrity.max_tilt > np.pi / 2:
        raise _number_error("[integrity] max_tilt", settings.integrity.max_tilt, "at most π/2 rad")
    _check_output_sets(settings)


def _check_output_sets(settings: EstimatorSettings) -> None:
    """The rating a Stop or Move rule alone gives must pass the motion thresholds: the output
    sets and ``[motion]`` move together (issue 9: sets moved to 0.1/0.9 silently removed every
    stop while the thresholds waited for 0.05/0.95)."""
    motion = settings.motion
    for name, mf in settings.fuzzy.output.terms:
        x = np.linspace(mf.a, mf.d, 2001)
        weight = mf(x)
        centroid = float((x * weight).sum() / weight.sum()) if weight.sum() > 0 else mf.b
        if name.lower() == "stop" and centroid > motion.stop_rating + motion.rating_tolerance:
            raise FuzzynavError(
                f"[fuzzy.output] Stop defuzzifies to {centroid:.3g} but [motion] stop_rating = "
                f"{motion.stop_rating:g} (± rating_tolerance {motion.rating_tolerance:g}): no "
                "sample could be a stop; move stop_rating with the set"
            )
        if name.lower() == "move" and centroid < motion.move_rating - motion.rating_tolerance:
            raise FuzzynavError(
                f"[fuzzy.output] Move defuzzifies to {centroid:.3g} but [motion] move_rating = "
                f"{motion.move_rating:g} (± rating_tolerance {motion.rating_tolerance:g}): no "
                "sample could be moving; move move_rating with the set"
            )


def _field_docs(cls: type) -> dict[str, str]:
    """First sentence of each parameter's description in a numpydoc ``Parameters`` section."""
    import inspect

    lines = inspect.getdoc(cls).splitlines() if inspect.getdoc(cls) else []
    texts: dict[str, list[str]] = {}
    current: list[str] = []
    for line in lines:
        if line and not line.startswith(" ") and " : " in line:
            current = [name.strip() for name in line.split(" : ")[0].split(",")]
            for name in current:
                texts.setdefault(name, [])
        elif current and line.startswith("    ") and line.strip():
            for name in current:
                texts[name].append(line.strip())
        elif not line.startswith(" "):
            current = []
    import re

    sentence_end = re.compile(r"\.\s+(?=[A-Z])")  # not "eq. 13", not "e.g. the"
    docs = {}
    for name, words in texts.items():
        text = " ".join(words)
        end = sentence_end.search(text)
        docs[name] = text[: end.start() + 1] if end else text
    return docs


def settings_toml(settings: EstimatorSettings) -> str:
    """The settings as TOML, each value with its docstring's first sentence (units) as a comment."""
    data = settings.to_dict()
    out = ["# fuzzynav estimator settings (load with --config); units are in the comments", ""]
    out.append(f"min_rate_hz = {tomli_w.dumps({'v': data.pop('min_rate_hz')})[4:].strip()}")
    fuzzy = data.pop("fuzzy")
    for section, values in data.items():
        docs = _field_docs(type(getattr(settings, section)))
        out += ["", f"[{section}]"]
        for key, value in values.items():
            text = tomli_w.dumps({"v": value})[4:].strip()
            comment = f"  # {docs[key]}" if docs.get(key) else ""
            out.append(f"{key} = {text}{comment}")
    out += [
        "",
        "# the fuzzy system: membership functions (trapezoids a, b, c, d; AJ in m/s^2)",
        "# and Table 1's rules",
        tomli_w.dumps({"fuzzy": fuzzy}),
    ]
    return "\n".join(out)
