"""The Mamdani engine against scikit-fuzzy, hand-computed values and properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzynav.errors import FuzzynavError
from fuzzynav.estimator.fuzzy import (
    TABLE_1,
    FuzzyEngine,
    FuzzySettings,
    Rule,
    Trapezoid,
    to_skfuzzy,
)

ENGINE = FuzzyEngine()


def _skfuzzy_rating(samples: np.ndarray, fuzzy: FuzzySettings) -> np.ndarray:
    """scikit-fuzzy's Mamdani result (control API, min AND, max aggregation, centroid)."""
    pytest.importorskip("skfuzzy")
    simulation, labels = to_skfuzzy(fuzzy)
    for label, column in zip(labels, samples.T, strict=True):
        simulation.input[label] = column
    simulation.compute()
    return np.asarray(simulation.output[fuzzy.output.name])


def test_agrees_with_scikit_fuzzy_on_ten_thousand_random_triples() -> None:
    """Acceptance: within 1e-3 of scikit-fuzzy's Mamdani result on 10,000 random AJ triples."""
    rng = np.random.default_rng(2024)
    samples = np.concatenate(
        [rng.uniform(0.0, 5.0, (8000, 3)), rng.uniform(0.0, 1.5, (2000, 3)) * [2.0, 1.0, 2.0]]
    )
    ours = ENGINE.evaluate(samples).rating
    reference = _skfuzzy_rating(samples, ENGINE.settings)
    assert np.abs(ours - reference).max() < 1e-3


def test_agrees_with_scikit_fuzzy_for_user_membership_functions() -> None:
    """Membership functions are data: a user's trapezoids and rules are honoured the same way."""
    default = FuzzySettings()
    custom = FuzzySettings.from_dict(
        {
            "inputs": {
                name: {
                    "Low": [0, 0, 0.5, 1.5],
                    "Medium": [0.5, 1.5, 2.0, 3.0],
                    "High": [2.0, 3.0, float("inf"), float("inf")],
                }
                for name in ("AJx", "AJy", "AJz")
            },
            "output": {
                "Stop": [0, 0.05, 0.05, 0.1],
                "Uncertainty": [0.05, 0.3, 0.7, 0.95],
                "Move": [0.9, 0.95, 0.95, 1.0],
            },
        }
    )
    assert custom.rules == default.rules
    samples = np.random.default_rng(7).uniform(0.0, 4.0, (3000, 3))
    ours = FuzzyEngine(custom).evaluate(samples).rating
    assert np.abs(ours - _skfuzzy_rating(samples, custom)).max() < 1e-3


def test_table_1_is_exactly_the_papers_rules() -> None:
    assert len(TABLE_1) == 11
    expected = [
        (("High", None, None), "Move"),
        ((None, "High", None), "Move"),
        ((None, None, "High"), "Move"),
        (("Medium",) * 3, "Move"),
        (("Medium", "Medium", "Low"), "Uncertainty"),
        (("Medium", "Low", "Medium"), "Uncertainty"),
        (("Medium", "Low", "Low"), "Uncertainty"),
        (("Low", "Medium", "Medium"), "Uncertainty"),
        (("Low", "Medium", "Low"), "Uncertainty"),
        (("Low", "Low", "Medium"), "Uncertainty"),
        (("Low",) * 3, "Stop"),
    ]
    assert [(r.when, r.then) for r in TABLE_1] == expected


def test_pure_stop_and_pure_move_give_exactly_the_bounds() -> None:
    out = ENGINE.evaluate(
        np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 1.7], [9.0, 0.0, 0.0], [0.0, 0.0, 5.0]])
    )
    np.testing.assert_allclose(out.rating, [0.05, 0.05, 0.95, 0.95], atol=1e-12)
    assert out.rule_strength[0, 10] == 1.0 and out.rule_strength[2, 0] == 1.0


def test_hand_computed_mixture_of_stop_and_uncertainty() -> None:
    """AJx half-way down Low (μ_L = 0.5, μ_M = 1), y and z fully Low: rule 7 (Uncertainty) fires
    at 1 and rule 11 (Stop) at 0.5.

    The union of Stop (0, .05, .1) clipped at 0.5 and the whole Uncertainty (.05, .5, .95):
    Uncertainty alone has its centroid at 0.5 and area 0.45; Stop adds the part of its clipped
    trapezoid above Uncertainty's left side, pulling the centroid a little below 0.5. Checked
    against a 2-million-point numerical integral of the same union.
    """
    x = np.array([[2.4, 0.0, 0.0]])  # Low falls over [2.2, 2.6]: μ_L = 0.5, μ_M = 1
    out = ENGINE.evaluate(x)
    np.testing.assert_allclose(out.set_strength, [[0.5, 1.0, 0.0]])
    grid = np.linspace(0.0, 1.0, 2_000_001)
    stop = np.minimum(0.5, Trapezoid(0.0, 0.05, 0.05, 0.1)(grid))
    unc = Trapezoid(0.05, 0.5, 0.5, 0.95)(grid)
    mu = np.maximum(stop, unc)
    expected = np.trapezoid(grid * mu, grid) / np.trapezoid(mu, grid)
    assert out.rating[0] == pytest.approx(expected, abs=1e-9)
    assert 0.45 < out.rating[0] < 0.5


def test_nan_inputs_give_nan() -> None:
    out = ENGINE.evaluate(np.array([[np.nan, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, np.nan]]))
    assert np.isnan(out.rating[[0, 2]]).all() and np.isfinite(out.rating[1])
    assert np.isnan(out.set_strength[[0, 2]]).all() and np.isnan(out.rule_strength[[0, 2]]).all()
    assert np.isfinite(out.set_strength[1]).all() and np.isfinite(out.rule_strength[1]).all()


def test_the_kernels_membership_is_the_trapezoids() -> None:
    """The kernels' branch-free degree equals :class:`Trapezoid`'s on its breakpoints exactly,
    around them and between, for sloped and vertical sides and for a shoulder."""
    from fuzzynav.estimator._kernels import membership
    from fuzzynav.estimator.fuzzy import membership_rows

    shapes = [(0.0, 0.0, 2.2, 2.6), (1.8, 2.2, 3.0, 3.6), (2.6, 3.0, np.inf, np.inf)]
    shapes += [(1.0, 1.0, 2.0, 2.0), (0.5, 1.5, 1.5, 2.5)]
    x = np.concatenate(
        [np.linspace(-1.0, 5.0, 6001), np.ravel(shapes)[np.isfinite(np.ravel(shapes))]]
    )
    x = np.concatenate([x, np.nextafter(x, -np.inf), np.nextafter(x, np.inf), [1e300]])
    rows = membership_rows(np.array([shapes]))
    for term, shape in enumerate(shapes):
        ours = np.array([membership(v, rows, 0, term) for v in x])
        np.testing.assert_allclose(ours, Trapezoid(*shape)(x), rtol=1e-15, atol=1e-15)


def _chain_and_general(alpha: np.ndarray, traps: np.ndarray, universe=(0.0, 1.0)):
    """Both centroids of the output sets ``traps`` clipped at each row of ``alpha``."""
    from fuzzynav.estimator._kernels import _centroid, _chain_centroid, centroid_room
    from fuzzynav.estimator.fuzzy import Variable, _static_points

    terms = tuple((f"s{j}", Trapezoid(*row)) for j, row in enumerate(traps))
    static = _static_points(Variable("rating", "1", terms, universe))
    points = np.empty(centroid_room(static, traps))
    general = [_centroid(a, traps, static, *universe, points) for a in alpha]
    return np.array([_chain_centroid(a, traps) for a in alpha]), np.array(general)


def test_the_closed_form_centroid_is_the_piecewise_one() -> None:
    """The chain's centroid integrated over the height equals the sum along y to 1e-12, for
    Table 1's output sets and 200 random chains of 2-5 sets, clip levels 0 to 1."""
    from fuzzynav.estimator.fuzzy import is_chain

    rng = np.random.default_rng(5)
    cases = [ENGINE.arrays[3]]
    while len(cases) < 200:
        m = int(rng.integers(2, 6))
        step = 1.0 / (m + 1)
        a = np.arange(m) * step + rng.uniform(0.0, 0.3, m) * step
        d = (np.arange(m) + 2) * step - rng.uniform(0.0, 0.3, m) * step
        inner = np.sort(rng.uniform(a[:, None], d[:, None], (m, 2)), axis=1)
        traps = np.column_stack([a, inner, d])
        if is_chain(traps):
            cases.append(traps)
    for traps in cases:
        alpha = rng.uniform(0.0, 1.0, (300, traps.shape[0]))
        alpha[rng.uniform(size=alpha.shape) < 0.3] = 0.0
        alpha[rng.uniform(size=alpha.shape) < 0.2] = 1.0
        chain, general = _chain_and_general(alpha, traps)
        np.testing.assert_array_equal(np.isnan(chain), np.isnan(general))
        np.testing.assert_allclose(chain, general, atol=1e-12, equal_nan=True)


def test_output_sets_that_are_no_chain_take_the_general_centroid() -> None:
    """Sets listed out of order, or one overlapping beyond its neighbours, are no chain; they are
    rated by the general centroid and still agree with scikit-fuzzy (NaN rows too)."""
    from fuzzynav.estimator.fuzzy import is_chain

    assert is_chain(ENGINE.arrays[3])
    shuffled = {"Move": [0.9, 0.95, 0.95, 1.0], "Stop": [0, 0.05, 0.05, 0.1]}
    wide = {"Stop": [0, 0.05, 0.05, 0.6], "Move": [0.4, 0.95, 0.95, 1.0]}
    for output in (shuffled, wide):
        custom = FuzzySettings.from_dict(
            {"output": {**output, "Uncertainty": [0.05, 0.5, 0.5, 0.95]}}
        )
        engine = FuzzyEngine(custom)
        assert not is_chain(engine.arrays[3])
        samples = np.random.default_rng(9).uniform(0.0, 5.0, (1000, 3))
        samples[7, 1] = np.nan
        ours = engine.rate(samples)
        assert np.isnan(ours[7]) and np.isfinite(np.delete(ours, 7)).all()
        np.testing.assert_array_equal(ours, engine.evaluate(samples).rating)
        reference = _skfuzzy_rating(np.delete(samples, 7, axis=0), custom)
        assert np.abs(np.delete(ours, 7) - reference).max() < 1e-3


aj = st.floats(min_value=0.0, max_value=8.0, allow_nan=False)


@settings(max_examples=400, deadline=None)
@given(st.tuples(aj, aj, aj))
def test_rating_stays_within_bounds(triple) -> None:
    rating = ENGINE.evaluate(np.array([triple])).rating[0]
    assert 0.05 - 1e-12 <= rating <= 0.95 + 1e-12


@settings(max_examples=400, deadline=None)
@given(st.tuples(aj, aj, aj), st.integers(0, 2), st.floats(0.0, 3.0))
def test_rating_never_lower_when_an_accumulated_jerk_grows(triple, axis, growth) -> None:
    before = np.array([triple])
    after = before.copy()
    after[0, axis] += growth
    ratings = ENGINE.evaluate(np.concatenate([before, after])).rating
    assert ratings[1] >= ratings[0] - 1e-9


def test_dense_sweep_is_monotonic_along_each_axis() -> None:
    rng = np.random.default_rng(3)
    base = rng.uniform(0.0, 5.0, (300, 3))
    steps = np.linspace(0.0, 4.0, 81)
    for axis in range(3):
        grid = np.repeat(base, steps.size, axis=0)
        grid[:, axis] += np.tile(steps, base.shape[0])
        ratings = ENGINE.evaluate(grid).rating.reshape(base.shape[0], steps.size)
        assert np.all(np.diff(ratings, axis=1) >= -1e-9)


def test_settings_round_trip_and_bad_settings() -> None:
    default = FuzzySettings()
    assert FuzzySettings.from_dict(default.to_dict()) == default
    with pytest.raises(FuzzynavError, match="a <= b <= c <= d"):
        Trapezoid(1.0, 0.5, 2.0, 3.0)
    with pytest.raises(FuzzynavError, match="no term 'Huge'"):
        FuzzySettings(rules=(Rule(("Huge", None, None), "Move"),))
    with pytest.raises(FuzzynavError, match="within the universe"):
        FuzzySettings.from_dict(
            {
                "output": {
                    "Stop": [-0.1, 0.05, 0.05, 0.1],
                    "Uncertainty": [0.05, 0.5, 0.5, 0.95],
                    "Move": [0.9, 0.95, 0.95, 1.0],
                }
            }
        )
    with pytest.raises(FuzzynavError, match="shape"):
        ENGINE.evaluate(np.zeros((4, 2)))


def test_the_rating_alone_is_the_evaluations_rating() -> None:
    """``rate`` writes no strengths but gives ``evaluate``'s rating bit for bit, NaN rows too,
    with the same shape check."""
    rng = np.random.default_rng(11)
    samples = rng.uniform(0.0, 5.0, (20_000, 3))
    samples[[3, 4096, 19_999], [0, 1, 2]] = np.nan
    full = ENGINE.evaluate(samples)
    alone = ENGINE.rate(samples)
    np.testing.assert_array_equal(alone, full.rating)
    assert (
        np.isnan(alone[[3, 4096, 19_999]]).all()
        and np.isfinite(np.delete(alone, [3, 4096, 19_999])).all()
    )
    assert full.rule_strength.shape == (20_000, len(TABLE_1))
    with pytest.raises(FuzzynavError, match="shape"):
        ENGINE.rate(np.zeros((4, 2)))
