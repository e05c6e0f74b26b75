"""The online estimator's rows of a log fed in pieces, and their comparison to 1e-9: shared by
the online and the closed mode's chunking tests."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from fuzzynav.estimator.online import OnlineEstimator


def fed(log, cuts, **kwargs) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The online rows of ``log`` fed in the pieces that ``cuts`` (sample indices) separate, and
    the stops table; ``kwargs`` go to :class:`OnlineEstimator` (with the baseline)."""
    est = OnlineEstimator(metadata=log.metadata, baseline=True, **kwargs)
    edges = [0, *cuts, len(log)]
    rows = [
        est.update(log.t[a:b], log.acc[a:b], log.gyr[a:b], log.mag[a:b])
        for a, b in itertools.pairwise(edges)
    ]
    return pd.concat([*rows, est.finish()], ignore_index=True), est.stops


def rows_of(log, cuts, **kwargs) -> pd.DataFrame:
    """The online rows of ``log`` fed in the pieces that ``cuts`` (sample indices) separate."""
    return fed(log, cuts, **kwargs)[0]


def assert_chunking_changes_nothing(
    log, whole: pd.DataFrame, size: int, single_s: float, **kwargs
) -> None:
    """The rows of ``log`` fed in chunks of ``size`` samples are ``whole``, its rows fed at once;
    one sample at a time (``size`` 1) only over its first ``single_s`` (s), against that stretch
    fed at once. ``kwargs`` go to :class:`OnlineEstimator`."""
    if size == 1:
        log = log.between(log.t[0], log.t[0] + single_s)
        whole = rows_of(log, [], **kwargs)
    assert_same_rows(rows_of(log, list(range(size, len(log), size)), **kwargs), whole)


def assert_same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b)
    np.testing.assert_allclose(a.to_numpy(float), b.to_numpy(float), rtol=0, atol=1e-9)
