"""fuzzynav: drift-free land-vehicle attitude, forward speed and dead reckoning from MEMS sensors.

Implements Wang & Gao, "Fuzzy Logic Expert Rule-based Multi-Sensor Data Fusion for Land Vehicle
Attitude Estimation". See :mod:`fuzzynav.conventions` for frames, units and table names.

Heavy modules load on first use, so ``import fuzzynav`` and ``fuzzynav --help`` stay fast.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "SensorLog": "fuzzynav.sensorlog",
    "LogMetadata": "fuzzynav.sensorlog",
    "Place": "fuzzynav.sensorlog",
    "read_log": "fuzzynav.tables",
    "write_log": "fuzzynav.tables",
    "simulate": "fuzzynav.sim",
    "estimate": "fuzzynav.estimator",
    "OnlineEstimator": "fuzzynav.estimator.online",
    "run": "fuzzynav.pipeline",
    "Run": "fuzzynav.pipeline",
    "demo": "fuzzynav.pipeline",
    "Demo": "fuzzynav.pipeline",
    "ReadOptions": "fuzzynav.pipeline",
    "EstimatorSettings": "fuzzynav.estimator",
    "Calibration": "fuzzynav.estimator",
    "calibrate": "fuzzynav.estimator",
    "SimulationSettings": "fuzzynav.sim",
    "FuzzynavError": "fuzzynav.errors",
    "LogFormatError": "fuzzynav.errors",
    "ScenarioError": "fuzzynav.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fuzzynav' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
