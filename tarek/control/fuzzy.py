"""Fuzzy logic control (dissertation chapter V) and Palm's diagonal rule table (chapter VI).

The pieces follow section 5.3.2:

* fuzzy sets: :class:`Triangular`, :class:`Trapezoidal` (infinite feet make shoulders),
  :class:`Gaussian`; plain functions :func:`triangular`, :func:`trapezoidal`, :func:`gaussian`;
* linguistic variables: :class:`LinguisticVariable` (universe ``[lo, hi]`` and ordered terms;
  inputs are clipped to the universe, so the outer shoulders saturate beyond it);
* rule base: a list of :class:`Rule` (antecedent AND = min, ``None`` = "don't care"), or a
  table with one axis per input (rows = first input's terms), see :func:`rules_from_table`;
* decision making, rule by rule: Mamdani (min) or Larsen (product) implication, max
  aggregation, on the output universe sampled at ``resolution`` points;
* defuzzification, :func:`defuzzify`, named as in ``skfuzzy.defuzz``: ``"centroid"`` (centre
  of area, alias ``"coa"``), ``"mom"`` (mean of maxima), ``"som"`` (smallest of maxima = the
  dissertation's *max criterion*, which takes "the min. control action point", alias
  ``"max"``) and ``"lom"`` (largest of maxima);
* the off-line look-up table of section 5.3.2(2a): :meth:`FuzzySystem.compile` returns a
  :class:`LookupTable` (multilinear interpolation on a grid over the input universes, a
  pure-Python bilinear fast path for scalar calls of two-input systems).

The centroid is the exact centre of area of the piecewise-linear interpolant of the sampled
aggregate (the trapezoidal formula ``skfuzzy.defuzz`` uses), so both agree to rounding on the
same sampled universe.

:func:`diagonal_table` builds the diagonal form of Palm's sliding mode fuzzy controller: the
consequent depends only on the anti-diagonal ``i + j`` of the (normalized error, normalized
error derivative) table.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from tarek.errors import FuzzyError

__all__ = [
    "DEFAULT_TERMS",
    "triangular",
    "trapezoidal",
    "gaussian",
    "Triangular",
    "Trapezoidal",
    "Gaussian",
    "LinguisticVariable",
    "Rule",
    "rules_from_table",
    "diagonal_table",
    "defuzzify",
    "FuzzySystem",
    "LookupTable",
]

DEFAULT_TERMS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
_IMPLICATIONS = {"min": "min", "mamdani": "min", "prod": "prod", "product": "prod", "larsen": "prod"}
_DEFUZZIFIERS = {"centroid": "centroid", "coa": "centroid", "mom": "mom", "som": "som", "max": "som", "lom": "lom"}


# ----------------------------------------------------------------------------- fuzzy sets
def _ramp_up(x, a, b):
    """0 for x < a, 1 for x >= b, linear in between (a step at a == b; 1 everywhere if a = -inf)."""
    if a == -np.inf:
        return np.ones_like(x)
    if a == b:
        return (x >= b).astype(float)
    return np.clip((x - a) / (b - a), 0.0, 1.0)


def _ramp_down(x, c, d):
    """1 for x <= c, 0 for x > d, linear in between (a step at c == d; 1 everywhere if d = +inf)."""
    if d == np.inf:
        return np.ones_like(x)
    if c == d:
        return (x <= c).astype(float)
    return np.clip((d - x) / (d - c), 0.0, 1.0)


def trapezoidal(x, a: float, b: float, c: float, d: float) -> np.ndarray:
    """Trapezoid with feet ``a <= d`` and core ``[b, c]``; ``x`` any shape -> same shape in [0, 1].

    ``a = b = -inf`` gives a left shoulder (1 for all ``x <= c``), ``c = d = +inf`` a right one.
    """
    x = np.asarray(x, dtype=float)
    return np.minimum(_ramp_up(x, a, b), _ramp_down(x, c, d))


def triangular(x, a: float, b: float, c: float) -> np.ndarray:
    """Triangle with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``); same shape as ``x``."""
    return trapezoidal(x, a, b, b, c)


def gaussian(x, mean: float, sigma: float) -> np.ndarray:
    """``exp(-(x - mean)**2 / (2 sigma**2))`` (as ``skfuzzy.gaussmf``); same shape as ``x``."""
    x = np.asarray(x, dtype=float)
    return np.exp(-((x - mean) ** 2.0) / (2.0 * sigma**2.0))


def _scalarize(y):
    return y[()] if isinstance(y, np.ndarray) and y.ndim == 0 else y


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal fuzzy set; ``a = b = -inf`` / ``c = d = inf`` make left / right shoulders."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self):
        p = (self.a, self.b, self.c, self.d)
        if any(np.isnan(p)) or not self.a <= self.b <= self.c <= self.d or self.b == np.inf or self.c == -np.inf:
            raise FuzzyError(f"trapezoid needs a <= b <= c <= d with a finite core end, got {p}")

    def __call__(self, x):
        """Membership of ``x`` (scalar or array, any shape), values in [0, 1]."""
        return _scalarize(trapezoidal(x, self.a, self.b, self.c, self.d))

    @property
    def support(self) -> tuple[float, float]:
        """Open interval where the membership is positive."""
        return (self.a, self.d)

    @property
    def core(self) -> tuple[float, float]:
        """Closed interval where the membership is 1."""
        return (self.b, self.c)

    @property
    def peak(self) -> float:
        """Middle of the core; for a shoulder, its finite end (membership 1 beyond it)."""
        if self.b == -np.inf:
            return self.c
        if self.c == np.inf:
            return self.b
        return 0.5 * (self.b + self.c)


@dataclass(frozen=True)
class Triangular:
    """Triangular fuzzy set with feet ``a``, ``c`` and peak ``b`` (like ``skfuzzy.trimf``)."""

    a: float
    b: float
    c: float

    def __post_init__(self):
        if not (np.isfinite([self.a, self.b, self.c]).all() and self.a <= self.b <= self.c):
            raise FuzzyError(f"triangle needs finite a <= b <= c, got {(self.a, self.b, self.c)}")

    def __call__(self, x):
        """Membership of ``x`` (scalar or array, any shape), values in [0, 1]."""
        return _scalarize(triangular(x, self.a, self.b, self.c))

    support = property(lambda self: (self.a, self.c), doc="Open interval of positive membership.")
    peak = property(lambda self: self.b, doc="Point of membership 1.")


@dataclass(frozen=True)
class Gaussian:
    """Gaussian fuzzy set (like ``skfuzzy.gaussmf``); support is the whole real line."""

    mean: float
    sigma: float

    def __post_init__(self):
        if not (np.isfinite(self.mean) and np.isfinite(self.sigma) and self.sigma > 0):
            raise FuzzyError(f"Gaussian needs a finite mean and sigma > 0, got {self.mean}, {self.sigma}")

    def __call__(self, x):
        """Membership of ``x`` (scalar or array, any shape), values in (0, 1]."""
        return _scalarize(gaussian(x, self.mean, self.sigma))

    support = property(lambda self: (-np.inf, np.inf), doc="Open interval of positive membership.")
    peak = property(lambda self: self.mean, doc="Point of membership 1.")


# ---------------------------------------------------------------------- linguistic variables
@dataclass(frozen=True)
class LinguisticVariable:
    """A named universe of discourse ``[lo, hi]`` with ordered terms (name -> fuzzy set)."""

    name: str
    lo: float
    hi: float
    terms: Mapping[str, Callable] = field(hash=False)

    def __post_init__(self):
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.lo < self.hi):
            raise FuzzyError(
                f"variable {self.name!r}: universe [{self.lo}, {self.hi}] is empty or not finite; need finite lo < hi"
            )
        if not self.terms:
            raise FuzzyError(f"variable {self.name!r} has no terms; give at least one")
        for k, mf in self.terms.items():
            if not isinstance(k, str) or not callable(mf):
                raise FuzzyError(f"variable {self.name!r}: term {k!r} must be a name -> fuzzy set")
        object.__setattr__(self, "terms", MappingProxyType(dict(self.terms)))

    @classmethod
    def evenly_spaced(cls, name: str, lo: float, hi: float, terms: Sequence[str] = DEFAULT_TERMS) -> LinguisticVariable:
        """Triangles with peaks ``linspace(lo, hi, n)``, neighbours crossing at 0.5.

        The first term is a left shoulder (1 for x <= lo), the last a right shoulder.
        """
        terms = tuple(terms)
        if len(terms) < 2 or len(set(terms)) != len(terms):
            raise FuzzyError(f"variable {name!r}: need at least 2 distinct term names, got {terms}")
        if not (np.isfinite([lo, hi]).all() and lo < hi):
            raise FuzzyError(f"variable {name!r}: universe [{lo}, {hi}] is empty or not finite; need finite lo < hi")
        p = [float(v) for v in np.linspace(lo, hi, len(terms))]
        sets: dict[str, Any] = {
            terms[0]: Trapezoidal(-np.inf, -np.inf, p[0], p[1]),
            **{terms[k]: Triangular(p[k - 1], p[k], p[k + 1]) for k in range(1, len(p) - 1)},
            terms[-1]: Trapezoidal(p[-2], p[-1], np.inf, np.inf),
        }
        return cls(name, float(lo), float(hi), sets)

    @property
    def term_names(self) -> tuple[str, ...]:
        return tuple(self.terms)

    def index(self, term: str) -> int:
        """Position of ``term``; FuzzyError naming the allowed terms otherwise."""
        try:
            return self.term_names.index(term)
        except ValueError:
            raise FuzzyError(
                f"unknown term {term!r} for variable {self.name!r}; allowed: {', '.join(self.term_names)}"
            ) from None

    def fuzzify(self, x) -> np.ndarray:
        """Memberships of ``clip(x, lo, hi)`` in every term: shape ``x.shape + (n_terms,)``."""
        x = np.clip(np.asarray(x, dtype=float), self.lo, self.hi)
        return np.stack([np.broadcast_to(mf(x), x.shape) for mf in self.terms.values()], axis=-1)


# ------------------------------------------------------------------------------ rule base
@dataclass(frozen=True)
class Rule:
    """IF input_0 is antecedent[0] AND ... THEN output is consequent (``None`` = don't care)."""

    antecedent: tuple[str | None, ...]
    consequent: str

    def __post_init__(self):
        object.__setattr__(self, "antecedent", tuple(self.antecedent))


def rules_from_table(table, inputs: Sequence[LinguisticVariable]) -> list[Rule]:
    """Rules from a table with one axis per input, indexed by the inputs' terms in order.

    ``table`` is a nested list of shape ``(n_terms(inputs[0]), n_terms(inputs[1]), ...)``
    (rows = first input's terms, columns = second input's) whose entries are output term
    names or ``None`` (no rule), or a dict ``{(term_0, term_1, ...): output_term}``.
    """
    if isinstance(table, Mapping):
        return [Rule((k,) if isinstance(k, str) else k, v) for k, v in table.items()]
    shape = tuple(len(v.terms) for v in inputs)
    try:
        arr = np.array(table, dtype=object)
    except ValueError:  # ragged nesting
        arr = np.empty(0, dtype=object)
    if arr.shape != shape:
        raise FuzzyError(
            f"rule table must have shape {shape} (rows: terms of {inputs[0].name!r}"
            f"{', columns: terms of ' + repr(inputs[1].name) if len(inputs) > 1 else ''}"
            f"), got shape {arr.shape if arr.size else 'ragged/empty'}"
        )
    return [
        Rule(tuple(v.term_names[i] for v, i in zip(inputs, idx, strict=True)), arr[idx])
        for idx in np.ndindex(shape)
        if arr[idx] is not None
    ]


def diagonal_table(n: int | None = None, output_terms: Sequence[str] = DEFAULT_TERMS, sign: int = 1) -> list[list[str]]:
    """Palm's diagonal-form table: ``n x n`` list of lists of output term names.

    With ``M = len(output_terms)`` (odd) and ``mid = (M - 1) // 2`` (the zero term),
    ``table[i][j] = output_terms[clip(mid + sign * (i + j - (n - 1)), 0, M - 1)]``:
    the main anti-diagonal ``i + j = n - 1`` (the switching line ``e_N + de_N = 0`` for evenly
    spaced inputs on equal universes) gets the zero term, each step off it one term more,
    saturating at the outer terms.  ``sign=+1``: the output grows with ``i + j``;
    ``sign=-1`` gives ``u_N`` negative above the switching line, as in rule 1 of section 6.3.
    """
    m = len(output_terms)
    n = m if n is None else n
    if m % 2 == 0 or n < 1 or sign not in (1, -1):
        raise FuzzyError(
            f"diagonal_table needs an odd number of output terms (got {m}), "
            f"n >= 1 (got {n}) and sign +1 or -1 (got {sign})"
        )
    mid = (m - 1) // 2
    return [[output_terms[min(max(mid + sign * (i + j - (n - 1)), 0), m - 1)] for j in range(n)] for i in range(n)]


# --------------------------------------------------------------------- defuzzification
def defuzzify(universe: np.ndarray, membership: np.ndarray, mode: str = "centroid") -> np.ndarray:
    """Crisp value(s) of sampled fuzzy set(s) ``membership`` (shape ``(..., R)``) on ``universe`` (R,).

    Returns shape ``membership.shape[:-1]``; NaN where the set is empty (all zero).
    Modes: centroid/coa, mom, som/max, lom (see the module docstring).
    """
    key = _DEFUZZIFIERS.get(str(mode).lower())
    if key is None:
        raise FuzzyError(f"unknown defuzzifier {mode!r}; allowed: {', '.join(_DEFUZZIFIERS)}")
    u, m = np.asarray(universe, dtype=float), np.asarray(membership, dtype=float)
    if key == "centroid":
        dx, y1, y2 = np.diff(u), m[..., :-1], m[..., 1:]
        area = (0.5 * dx * (y1 + y2)).sum(axis=-1)
        moment = (0.5 * dx * u[:-1] * (y1 + y2) + dx * dx * (y1 + 2.0 * y2) / 6.0).sum(axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(area > 0, moment / area, np.nan)
    top = m.max(axis=-1, keepdims=True)
    mask = (m == top) & (top > 0)
    empty = ~mask.any(axis=-1)
    if key == "mom":
        with np.errstate(invalid="ignore", divide="ignore"):
            return (mask * u).sum(axis=-1) / mask.sum(axis=-1)
    k = mask.argmax(axis=-1) if key == "som" else u.size - 1 - mask[..., ::-1].argmax(axis=-1)
    return np.where(empty, np.nan, u[k])


# ------------------------------------------------------------------------ fuzzy system
class FuzzySystem:
    """Mamdani/Larsen fuzzy system: ``FuzzySystem(inputs, output, rules, ...)``.

    ``rules``: a sequence of :class:`Rule` or ``(antecedent_terms, consequent)`` pairs, a dict
    ``{antecedent_terms: consequent}``, or a table with one axis per input (:func:`rules_from_table`).
    ``implication``: "min" (Mamdani) or "prod" (Larsen); ``defuzzifier``: see :func:`defuzzify`;
    ``resolution``: points of the sampled output universe (1201: the peaks and crossovers of
    7 evenly spaced output terms are sample points, so e.g. a fully fired shoulder has its exact
    centroid; 1001 would not); ``default``: output where no rule fires (``None``: raise
    FuzzyError); ``conjunction``: antecedent AND, "min" (default, the intersection of section
    5.2.2) or "prod" (the product Cartesian product of 5.2.2(4)).
    """

    def __init__(
        self,
        inputs,
        output: LinguisticVariable,
        rules,
        implication: str = "min",
        defuzzifier: str = "centroid",
        resolution: int = 1201,
        default: float | None = None,
        conjunction: str = "min",
    ):
        self.inputs = (inputs,) if isinstance(inputs, LinguisticVariable) else tuple(inputs)
        if not self.inputs or not all(isinstance(v, LinguisticVariable) for v in self.inputs + (output,)):
            raise FuzzyError("inputs and output must be LinguisticVariable (at least one input)")
        self.output = output
        self.implication = _IMPLICATIONS.get(str(implication).lower())
        if self.implication is None:
            raise FuzzyError(f"unknown implication {implication!r}; allowed: {', '.join(_IMPLICATIONS)}")
        self.conjunction = {"min": "min", "prod": "prod", "product": "prod"}.get(str(conjunction).lower())
        if self.conjunction is None:
            raise FuzzyError(f"unknown conjunction {conjunction!r}; allowed: min, prod, product")
        chosen = _DEFUZZIFIERS.get(str(defuzzifier).lower())
        if chosen is None:
            raise FuzzyError(f"unknown defuzzifier {defuzzifier!r}; allowed: {', '.join(_DEFUZZIFIERS)}")
        self.defuzzifier: str = chosen
        if int(resolution) < 2:
            raise FuzzyError(f"resolution must be >= 2 output points, got {resolution}")
        self.default = default
        self.universe = np.linspace(output.lo, output.hi, int(resolution))
        self.rules = tuple(self._parse_rules(rules))
        if not self.rules:
            raise FuzzyError("the rule base is empty; give at least one rule")
        # antecedent term index per input and rule (n_terms = don't care -> column of ones)
        self._ante = [
            np.array([len(v.terms) if r.antecedent[k] is None else v.index(r.antecedent[k]) for r in self.rules])
            for k, v in enumerate(self.inputs)
        ]
        cons = np.array([output.index(r.consequent) for r in self.rules])
        self._groups = [
            (np.flatnonzero(cons == t), np.asarray(mf(self.universe), dtype=float))
            for t, mf in enumerate(output.terms.values())
            if (cons == t).any()
        ]

    def _parse_rules(self, rules):
        if isinstance(rules, Mapping) or (
            len(rules)
            and not all(
                isinstance(r, Rule)
                or (
                    isinstance(r, (tuple, list)) and len(r) == 2 and not isinstance(r[0], str) and isinstance(r[1], str)
                )
                for r in rules
            )
        ):
            rules = rules_from_table(rules, self.inputs)
        for r in rules:
            r = r if isinstance(r, Rule) else Rule(*r)
            if len(r.antecedent) != len(self.inputs):
                raise FuzzyError(
                    f"rule {r} has {len(r.antecedent)} antecedent terms; need one per input ({len(self.inputs)})"
                )
            yield r

    def firing(self, *x) -> np.ndarray:
        """Rule strengths for inputs broadcast to shape S: shape ``S + (n_rules,)``."""
        xs = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in self._check(x)])
        w: np.ndarray | None = None
        for var, idx, xk in zip(self.inputs, self._ante, xs, strict=True):
            mu = var.fuzzify(xk)
            mu = np.concatenate([mu, np.ones(mu.shape[:-1] + (1,))], axis=-1)[..., idx]
            w = mu if w is None else (np.minimum(w, mu) if self.conjunction == "min" else w * mu)
        assert w is not None  # a system has at least one input
        return w

    def aggregate(self, *x) -> np.ndarray:
        """Aggregated output fuzzy set sampled on ``self.universe``: shape ``S + (resolution,)``."""
        w = self.firing(*x)
        agg = np.zeros(w.shape[:-1] + self.universe.shape)
        op = np.minimum if self.implication == "min" else np.multiply
        for cols, mu in self._groups:
            agg = np.maximum(agg, op(w[..., cols].max(axis=-1, keepdims=True), mu))
        return agg

    def evaluate(self, *x, chunk: int = 2048) -> float | np.ndarray:
        """Crisp output for inputs ``x_0, ..., x_{n-1}`` (scalars -> float, arrays broadcast -> array)."""
        xs = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in self._check(x)])
        flat = [v.ravel() for v in xs]
        out = np.concatenate(
            [
                defuzzify(self.universe, self.aggregate(*[v[s : s + chunk] for v in flat]), self.defuzzifier)
                for s in range(0, max(flat[0].size, 1), chunk)
            ]
        )[: flat[0].size]
        if np.isnan(out).any():
            if self.default is None:
                bad = [float(v[np.isnan(out)][0]) for v in flat]
                raise FuzzyError(
                    f"no rule fires for input {bad} (or it is NaN); complete the rule base or set default="
                )
            out = np.where(np.isnan(out), self.default, out)
        out = out.reshape(xs[0].shape)
        return float(out) if out.ndim == 0 else out

    __call__ = evaluate

    def _check(self, x):
        if len(x) != len(self.inputs):
            raise FuzzyError(
                f"expected {len(self.inputs)} inputs ({', '.join(v.name for v in self.inputs)}), got {len(x)}"
            )
        return x

    def compile(self, resolution: int | Sequence[int] = 121) -> LookupTable:
        """Evaluate on a grid of ``resolution`` points per input universe -> :class:`LookupTable`.

        The table equals :meth:`evaluate` at the grid nodes (to ~1e-15).  Between nodes the
        error is first order in the spacing, because min/max make kinks along lines that are
        not grid lines: for Palm's 7 x 7 diagonal table with centroid, 121 points per axis
        (the default: every peak and crossover of 7 evenly spaced terms is a node) give a
        largest error of about 0.4 % (Mamdani) / 0.3 % (Larsen) of the output range, mean
        about 0.01 %; see tests/test_fuzzy.py.
        """
        if isinstance(resolution, (int, np.integer)):
            res = [int(resolution)] * len(self.inputs)
        else:
            res = [int(r) for r in resolution]
        if len(res) != len(self.inputs) or min(res) < 2:
            raise FuzzyError(
                f"compile resolution needs >= 2 points for each of {len(self.inputs)} inputs, got {resolution}"
            )
        axes = [np.linspace(v.lo, v.hi, r) for v, r in zip(self.inputs, res, strict=True)]
        return LookupTable(axes, np.asarray(self.evaluate(*np.meshgrid(*axes, indexing="ij"))))

    def __repr__(self):
        return (
            f"FuzzySystem(inputs={[v.name for v in self.inputs]}, output={self.output.name!r}, "
            f"{len(self.rules)} rules, implication={self.implication!r}, "
            f"defuzzifier={self.defuzzifier!r}, resolution={self.universe.size})"
        )


class LookupTable:
    """Values on a uniform grid, read by multilinear interpolation; inputs clipped to the grid.

    ``axes``: one increasing uniform 1-D array per input; ``values``: shape ``(len(axes[0]), ...)``.
    ``table(*x)`` broadcasts arrays (NaN -> NaN); for two inputs, ``table.scalar(x, y)`` (also
    used by ``table(x, y)`` for Python/NumPy scalars) is a pure-Python bilinear read, about
    0.5 us (0.8 us through ``table(x, y)``), against ~30 us for the array path.
    """

    def __init__(self, axes: Sequence[np.ndarray], values: np.ndarray):
        self.axes = tuple(np.asarray(a, dtype=float) for a in axes)
        self.values = np.asarray(values, dtype=float)
        if self.values.shape != tuple(a.size for a in self.axes) or min(self.values.shape) < 2:
            raise FuzzyError(f"values shape {self.values.shape} must match the axes and have >= 2 points per axis")
        self._lo = [float(a[0]) for a in self.axes]
        self._inv = [(a.size - 1) / float(a[-1] - a[0]) for a in self.axes]
        self._top = [float(a.size - 1) for a in self.axes]
        if self.values.ndim == 2:
            self._flat = self.values.ravel().tolist()
            self._n1 = self.values.shape[1]

    def __call__(self, *x):
        if len(x) != len(self.axes):
            raise FuzzyError(f"expected {len(self.axes)} inputs, got {len(x)}")
        if len(x) == 2 and isinstance(x[0], (float, int, np.floating)) and isinstance(x[1], (float, int, np.floating)):
            return self.scalar(float(x[0]), float(x[1]))
        idx, frac = [], []
        for lo, inv, top, v in zip(
            self._lo, self._inv, self._top, np.broadcast_arrays(*map(np.asarray, x)), strict=True
        ):
            f = np.clip((v - lo) * inv, 0.0, top)  # NaN stays NaN and gives NaN
            i = np.minimum(np.nan_to_num(f).astype(np.intp), int(top) - 1)
            idx.append(i)
            frac.append(f - i)
        out = 0.0
        for corner in itertools.product((0, 1), repeat=len(x)):
            w = 1.0
            for c, t in zip(corner, frac, strict=True):
                w = w * (t if c else 1.0 - t)
            out = out + w * self.values[tuple(i + c for i, c in zip(idx, corner, strict=True))]
        return float(out) if np.ndim(out) == 0 else out

    def scalar(self, x: float, y: float) -> float:
        """Bilinear read of a two-input table at one point (NaN raises FuzzyError); ~0.5 us."""
        fx = (float(x) - self._lo[0]) * self._inv[0]  # float(): NumPy scalars are slow here
        fy = (float(y) - self._lo[1]) * self._inv[1]
        tx, ty = self._top
        fx = 0.0 if fx <= 0.0 else (tx if fx >= tx else fx)
        fy = 0.0 if fy <= 0.0 else (ty if fy >= ty else fy)
        i = int(fx) - (fx == tx)
        j = int(fy) - (fy == ty)
        fx -= i
        fy -= j
        v, k = self._flat, i * self._n1 + j
        a = v[k] + (v[k + 1] - v[k]) * fy
        b = v[k + self._n1] + (v[k + self._n1 + 1] - v[k + self._n1]) * fy
        return a + (b - a) * fx
