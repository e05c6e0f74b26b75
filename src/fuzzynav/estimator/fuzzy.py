"""The Mamdani fuzzy inference system that rates the vehicle's dynamics (the paper's Table 1).

Inputs: the accumulated jerk AJx, AJy, AJz (m/s², see :mod:`.features`), each with the terms Low,
Medium and High. Output: the dynamics rating on [0, 1] with the terms Stop, Uncertainty and Move.
Rules: exactly Table 1's eleven; AND is min, rules with the same output are aggregated by max, the
output sets are clipped at their strength (Mamdani implication) and the union is defuzzified by
its centroid (centre of area), computed exactly (the union is piecewise linear).

The output sets are symmetric triangles centred on 0.05 (Stop) and 0.95 (Move), and Uncertainty
spans [0.05, 0.95], so the rating always lies in [0.05, 0.95] and a rule set that fires only Stop
(or only Move), at any strength, defuzzifies to exactly 0.05 (0.95): Table 2's "equal 0.05/0.95".

Membership functions and rules are data (:class:`FuzzySettings`), loadable from TOML. The paper's
Figure 3 (the breakpoints) is not in our copy; the defaults were chosen from stopped and moving
statistics of simulated and real drives (docs/estimator.md).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fuzzynav.errors import FuzzynavError

INF = math.inf


@dataclass(frozen=True)
class Trapezoid:
    """Membership 0 below ``a``, rising to 1 at ``b``, 1 up to ``c``, falling to 0 at ``d``.

    ``a == b`` (or ``c == d``) is a vertical side; ``c = d = inf`` a right shoulder. A triangle has
    ``b == c``. Units are those of the variable.
    """

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        if not self.a <= self.b <= self.c <= self.d:
            raise FuzzynavError(
                f"membership function {self.as_list()}: points must satisfy a <= b <= c <= d"
            )

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Membership degree of ``x`` (array) in [0, 1]; NaN stays NaN."""
        x = np.asarray(x, float)
        with np.errstate(invalid="ignore", divide="ignore"):
            rise = (x - self.a) / (self.b - self.a)
            fall = (self.d - x) / (self.d - self.c)
        return np.select(
            [np.isnan(x), (x < self.a) | (x > self.d), x < self.b, x <= self.c],
            [np.nan, 0.0, rise, 1.0],
            fall,
        )

    def as_list(self) -> list[float]:
        return [self.a, self.b, self.c, self.d]


@dataclass(frozen=True)
class Variable:
    """A linguistic variable: its terms (name → membership function), unit and universe."""

    name: str
    unit: str
    terms: tuple[tuple[str, Trapezoid], ...]
    universe: tuple[float, float] = (0.0, INF)

    def term(self, name: str) -> Trapezoid:
        for term_name, mf in self.terms:
            if term_name == name:
                return mf
        raise FuzzynavError(
            f"variable {self.name!r} has no term {name!r} (terms: "
            f"{', '.join(n for n, _ in self.terms)})"
        )

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.terms)


@dataclass(frozen=True)
class Rule:
    """IF input₁ is t₁ AND input₂ is t₂ AND input₃ is t₃ THEN output is ``then``.

    ``when`` holds one term name per input, ``None`` where the rule does not look at that input.
    """

    when: tuple[str | None, ...]
    then: str


def _input(name: str, p1: float, p2: float, p3: float, p4: float, p5: float) -> Variable:
    """Low, Medium, High on breakpoints p1 < … < p5 (m/s²), staggered so that a term starts to
    fall only where its neighbour is already full: Low is 1 up to p2 and 0 from p3; Medium rises
    over [p1, p2], is 1 up to p4 and 0 from p5; High rises over [p3, p4]. Then max(Low, Medium) =
    max(Medium, High) = 1 everywhere, which makes the rating non-decreasing in every input (with
    plain overlapping triangles, Table 1's rule 4 dips the Move strength where Medium and High
    cross)."""
    return Variable(
        name=name,
        unit="m/s^2",
        terms=(
            ("Low", Trapezoid(0.0, 0.0, p2, p3)),
            ("Medium", Trapezoid(p1, p2, p4, p5)),
            ("High", Trapezoid(p3, p4, INF, INF)),
        ),
    )


L, M, H = "Low", "Medium", "High"
#: Table 1 of the paper, in its order.
TABLE_1: tuple[Rule, ...] = (
    Rule((H, None, None), "Move"),
    Rule((None, H, None), "Move"),
    Rule((None, None, H), "Move"),
    Rule((M, M, M), "Move"),
    Rule((M, M, L), "Uncertainty"),
    Rule((M, L, M), "Uncertainty"),
    Rule((M, L, L), "Uncertainty"),
    Rule((L, M, M), "Uncertainty"),
    Rule((L, M, L), "Uncertainty"),
    Rule((L, L, M), "Uncertainty"),
    Rule((L, L, L), "Stop"),
)


@dataclass(frozen=True)
class FuzzySettings:
    """Membership functions and rules of the dynamics-rating system.

    Parameters
    ----------
    inputs : tuple of Variable
        AJx, AJy, AJz (m/s²) with terms Low, Medium, High on staggered breakpoints p1..p5 (see
        ``_input``): x and z (1.8, 2.2, 2.6, 3.0, 3.6), y (0.9, 1.1, 1.4, 1.8, 2.2). Only Low
        below p1, about the 99th percentile of stopped samples; only High above p5, below the
        median of moving ones (docs/estimator.md).
    output : Variable
        The rating on [0, 1]: Stop (0, 0.05, 0.1), Uncertainty (0.05, 0.5, 0.95),
        Move (0.9, 0.95, 1), triangles.
    rules : tuple of Rule
        Table 1 by default.
    """

    inputs: tuple[Variable, ...] = (
        _input("AJx", 1.8, 2.2, 2.6, 3.0, 3.6),
        _input("AJy", 0.9, 1.1, 1.4, 1.8, 2.2),
        _input("AJz", 1.8, 2.2, 2.6, 3.0, 3.6),
    )
    output: Variable = field(
        default_factory=lambda: Variable(
            name="rating",
            unit="1",
            terms=(
                ("Stop", Trapezoid(0.0, 0.05, 0.05, 0.1)),
                ("Uncertainty", Trapezoid(0.05, 0.5, 0.5, 0.95)),
                ("Move", Trapezoid(0.9, 0.95, 0.95, 1.0)),
            ),
            universe=(0.0, 1.0),
        )
    )
    rules: tuple[Rule, ...] = TABLE_1

    def __post_init__(self) -> None:
        lo, hi = self.output.universe
        for name, mf in self.output.terms:
            inside_a = mf.a < mf.b or mf.a <= lo
            inside_d = mf.c < mf.d or mf.d >= hi
            if not (lo <= mf.a and mf.d <= hi and inside_a and inside_d):
                raise FuzzynavError(
                    f"output term {name!r} {mf.as_list()}: must lie within the universe "
                    f"[{lo:g}, {hi:g}] with sloped sides inside it"
                )
        for number, rule in enumerate(self.rules, start=1):
            if len(rule.when) != len(self.inputs):
                raise FuzzynavError(
                    f"rule {number}: {len(rule.when)} conditions for {len(self.inputs)} inputs"
                )
            for variable, term in zip(self.inputs, rule.when, strict=True):
                if term is not None:
                    variable.term(term)
            self.output.term(rule.then)

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready form (``inf`` is valid TOML)."""
        return {
            "inputs": {
                v.name: {"unit": v.unit, **{n: mf.as_list() for n, mf in v.terms}}
                for v in self.inputs
            },
            "output": {
                "name": self.output.name,
                "universe": list(self.output.universe),
                **{n: mf.as_list() for n, mf in self.output.terms},
            },
            "rules": [
                {
                    **{v.name: t for v, t in zip(self.inputs, r.when, strict=True) if t},
                    "then": r.then,
                }
                for r in self.rules
            ],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FuzzySettings:
        """Inverse of :meth:`to_dict`; missing parts keep their defaults."""
        default = cls()
        try:
            inputs = default.inputs
            if "inputs" in data:
                inputs = tuple(
                    Variable(
                        name=name,
                        unit=str(spec.get("unit", "m/s^2")),
                        terms=tuple(
                            (t, Trapezoid(*map(float, pts)))
                            for t, pts in spec.items()
                            if t != "unit"
                        ),
                    )
                    for name, spec in data["inputs"].items()
                )
            output = default.output
            if "output" in data:
                spec = data["output"]
                output = Variable(
                    name=str(spec.get("name", "rating")),
                    unit="1",
                    terms=tuple(
                        (t, Trapezoid(*map(float, pts)))
                        for t, pts in spec.items()
                        if t not in ("name", "universe")
                    ),
                    universe=tuple(map(float, spec.get("universe", (0.0, 1.0)))),
                )
            rules = default.rules
            if "rules" in data:
                names = [v.name for v in inputs]
                rules = tuple(
                    Rule(tuple(r.get(n) for n in names), str(r["then"])) for r in data["rules"]
                )
        except (TypeError, KeyError, ValueError) as exc:
            raise FuzzynavError(f"fuzzy settings are malformed ({exc})") from None
        return cls(inputs=inputs, output=output, rules=rules)


@dataclass(frozen=True)
class FuzzyOutput:
    """Result of the inference per sample.

    Attributes
    ----------
    rating : ndarray, shape (n,)
        Defuzzified dynamics rating in [0.05, 0.95] with the default output sets; NaN where an
        input is NaN (the first samples of a log).
    rule_strength : ndarray, shape (n, rules)
        Firing strength of each rule (min of its conditions).
    set_strength : ndarray, shape (n, output terms)
        Aggregated (max) strength per output term, in the order of ``output.terms``.
    """

    rating: NDArray[np.float64]
    rule_strength: NDArray[np.float64]
    set_strength: NDArray[np.float64]


def _static_points(output: Variable) -> NDArray[np.float64]:
    lo, hi = output.universe
    traps = [mf for _, mf in output.terms]
    points = {lo, hi}
    sides = []
    for mf in traps:
        points.update(p for p in mf.as_list() if lo <= p <= hi)
        if mf.b > mf.a:
            sides.append((mf.a, 0.0, mf.b, 1.0))
        if mf.d > mf.c:
            sides.append((mf.c, 1.0, mf.d, 0.0))
    for (x0, y0, x1, y1), (u0, v0, u1, v1) in itertools.combinations(sides, 2):
        # intersection of two segments' supporting lines, kept if inside both segments
        s1, s2 = (y1 - y0) / (x1 - x0), (v1 - v0) / (u1 - u0)
        if s1 == s2:
            continue
        x = (v0 - y0 + s1 * x0 - s2 * u0) / (s1 - s2)
        if max(x0, u0) < x < min(x1, u1):
            points.add(x)
    return np.array(sorted(points))


def membership_rows(input_traps: NDArray[np.float64]) -> NDArray[np.float64]:
    """The input trapezoids (p, t, 4) as the kernels read them (p, t, 6): a, b, c, d and the
    slopes of the rising and the falling side, 1/(b - a) and 1/(d - c) (inf for a vertical side
    or a shoulder)."""
    a, b, c, d = np.moveaxis(np.asarray(input_traps, dtype=float), -1, 0)
    rows = np.empty((*a.shape, 6))
    rows[..., :4] = input_traps
    rows[..., 4:] = np.inf
    with np.errstate(invalid="ignore"):  # a shoulder's inf - inf, masked out
        np.divide(1.0, b - a, out=rows[..., 4], where=b > a)
        np.divide(1.0, d - c, out=rows[..., 5], where=d > c)
    return rows


def is_chain(output_traps: NDArray[np.float64]) -> bool:
    """Whether the output trapezoids (m, 4) form a chain, whose centroid has a closed form
    (:func:`._kernels.infer_chained`): in order along y (every vertex of a set at or left of its
    successor's) and each overlapping its neighbours alone (a set ends where the one after its
    successor starts, or before). Table 1's Stop, Uncertainty and Move do."""
    traps = np.asarray(output_traps, dtype=float)
    ordered = bool(np.all(traps[:-1] <= traps[1:]))
    return ordered and bool(np.all(traps[:-2, 3] <= traps[2:, 0]))


class FuzzyEngine:
    """A compiled :class:`FuzzySettings`: evaluates whole arrays of AJ triples."""

    def __init__(self, settings: FuzzySettings | None = None) -> None:
        self.settings = settings = settings or FuzzySettings()
        out = settings.output
        self._output_traps = np.array([mf.as_list() for _, mf in out.terms], dtype=float)
        self._static = _static_points(out)
        terms = max(len(v.terms) for v in settings.inputs)
        self._input_traps = np.zeros((len(settings.inputs), terms, 4))
        for i, variable in enumerate(settings.inputs):
            for t, (_, mf) in enumerate(variable.terms):
                self._input_traps[i, t] = mf.as_list()
        self._rule_terms = np.array(
            [
                [
                    -1 if term is None else v.term_names.index(term)
                    for v, term in zip(settings.inputs, rule.when, strict=True)
                ]
                for rule in settings.rules
            ],
            dtype=np.int64,
        )
        self._rule_output = np.array(
            [out.term_names.index(rule.then) for rule in settings.rules], dtype=np.int64
        )
        self._input_rows = membership_rows(self._input_traps)
        #: Whether the output sets form a chain (:func:`is_chain`), rated in closed form.
        self.chain = is_chain(self._output_traps)

    @property
    def arrays(self) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, float, float]:
        """The compiled system for the kernels: the input trapezoids as
        :func:`membership_rows` (p, t, 6), each rule's term per input (r, p; -1 ignores it), each
        rule's output set (r,), the output trapezoids (m, 4), their fixed breakpoints, and the
        output universe's ends."""
        lo, hi = self.settings.output.universe
        return (
            self._input_rows,
            self._rule_terms,
            self._rule_output,
            self._output_traps,
            self._static,
            float(lo),
            float(hi),
        )

    def _inputs(self, accumulated: NDArray[np.float64]) -> NDArray[np.float64]:
        aj = np.ascontiguousarray(accumulated, dtype=float)
        if aj.ndim != 2 or aj.shape[1] != len(self.settings.inputs):
            raise FuzzynavError(
                f"fuzzy inputs must have shape (n, {len(self.settings.inputs)}), got {aj.shape}"
            )
        return aj

    def evaluate(self, accumulated: NDArray[np.float64]) -> FuzzyOutput:
        """Rate ``accumulated`` (n, inputs) AJ values (m/s²), with every rule's and output set's
        strength."""
        from fuzzynav.estimator._kernels import infer, infer_chained

        x = self._inputs(accumulated)
        if self.chain:
            rating, rules, sets = infer_chained(x, *self.arrays[:4])
        else:
            rating, rules, sets = infer(x, *self.arrays, True)
        return FuzzyOutput(rating=rating, rule_strength=rules, set_strength=sets)

    def rate(self, accumulated: NDArray[np.float64]) -> NDArray[np.float64]:
        """The rating alone (n,) of ``accumulated`` (n, inputs) AJ values (m/s²): what
        :meth:`evaluate` gives, bit for bit. Table 1's shape (three inputs of three terms,
        chained output sets) is rated by a loop compiled for it, which writes no strengths; sets
        that are no chain by the general kernel without them."""
        from fuzzynav.estimator._kernels import infer, infer_chained, ratings

        x = self._inputs(accumulated)
        if self.chain and self._input_rows.shape[:2] == (3, 3):
            return ratings(x, *self.arrays)
        if self.chain:
            return infer_chained(x, *self.arrays[:4])[0]
        return infer(x, *self.arrays, False)[0]


def to_skfuzzy(settings: FuzzySettings, *, input_top: float = 12.0) -> tuple[Any, list[str]]:
    """The same system in scikit-fuzzy's control API (the reference it is tested against).

    Returns the ``ControlSystemSimulation`` and the input labels in order. Inputs are sampled on
    [0, ``input_top``] in 4,801 points (shoulders clipped there), the output on [0, 1] in 2,001;
    its result is ``simulation.output[settings.output.name]`` after ``compute()``. Needs the test
    extra (scikit-fuzzy, networkx, packaging).
    """
    import skfuzzy
    from skfuzzy import control as ctrl

    universe = np.linspace(0.0, input_top, 4801)
    antecedents = []
    for variable in settings.inputs:
        antecedent = ctrl.Antecedent(universe, variable.name)
        for name, mf in variable.terms:
            antecedent[name] = skfuzzy.trapmf(universe, [min(p, input_top) for p in mf.as_list()])
        antecedents.append(antecedent)
    lo, hi = settings.output.universe
    output = ctrl.Consequent(np.linspace(lo, hi, 2001), settings.output.name)
    for name, mf in settings.output.terms:
        output[name] = skfuzzy.trapmf(output.universe, mf.as_list())
    rules = []
    for rule in settings.rules:
        terms = [a[t] for a, t in zip(antecedents, rule.when, strict=True) if t is not None]
        condition = terms[0]
        for term in terms[1:]:
            condition = condition & term
        rules.append(ctrl.Rule(condition, output[rule.then]))
    simulation = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    return simulation, [a.label for a in antecedents]
