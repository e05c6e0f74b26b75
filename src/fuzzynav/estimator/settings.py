"""All estimator settings in one frozen dataclass, loadable from and savable to TOML."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import tomli_w

from fuzzynav.atomic import write_text_atomic
from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.adaptation import VibrationAdaptationSettings
from fuzzynav.estimator.attitude import AttitudeSettings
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
    min_rate_hz: float = 5.0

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
                kwargs[key] = FuzzySettings.from_dict(value)
            elif key == "min_rate_hz":
                kwargs[key] = float(value)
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
        return cls(**kwargs)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the settings as TOML (atomically)."""
        write_text_atomic(path, tomli_w.dumps(self.to_dict()))
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> EstimatorSettings:
        """Read settings written by :meth:`save` (or any subset of them)."""
        return cls.from_dict(read_toml(path, "settings file"), source=str(Path(path)))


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
