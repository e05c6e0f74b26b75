"""The paper's fuzzy expert-rule estimator and the gyro-only baseline.

One stage, one module: :mod:`.features` (eq. 10-12), :mod:`.fuzzy` (Table 1), :mod:`.motion`
(Table 2), :mod:`.static` (eq. 4-6, 13), :mod:`.calibration` (hard/soft iron, eq. 6),
:mod:`.attitude` (eq. 1-3), :mod:`.deadreckoning` (eq. 7-9), :mod:`.startup` (the first
sample), :mod:`.baseline` (gyro only); :mod:`.estimate` runs them (the entry point).
"""

from fuzzynav.estimator.calibration import Calibration, calibrate
from fuzzynav.estimator.estimate import estimate
from fuzzynav.estimator.result import Result, check_estimable
from fuzzynav.estimator.settings import EstimatorSettings

__all__ = [
    "Calibration",
    "EstimatorSettings",
    "Result",
    "calibrate",
    "check_estimable",
    "estimate",
]
