"""tarek.control.fuzzy: membership functions, rule tables, Mamdani/Larsen inference, look-up tables.

scikit-fuzzy is the oracle (a test dependency only): the same sets, the same rules, evaluated
rule by rule with ``interp_membership`` (or the skfuzzy membership function at the point),
``fmin``/product implication, ``fmax`` aggregation and ``skfuzzy.defuzz`` on the same sampled
output universe.
"""

import numpy as np
import pytest

from tarek.control.fuzzy import (
    DEFAULT_TERMS,
    FuzzySystem,
    Gaussian,
    LinguisticVariable,
    LookupTable,
    Rule,
    Trapezoidal,
    Triangular,
    defuzzify,
    diagonal_table,
    rules_from_table,
)
from tarek.errors import FuzzyError

fuzz = pytest.importorskip("skfuzzy")

# Table 5.1 of the dissertation (MacVicar-Whelan's generalized PI rules), rows = error.
TABLE_5_1 = [
    row.split()
    for row in """
    PB PB PB PB PM PS ZO
    PB PB PM PM PS ZO NS
    PB PM PS PS ZO NS NM
    PM PM PS ZO NS NM NM
    PM PS ZO NS NS NM NB
    PS ZO NS NM NM NB NB
    ZO NS NM NB NB NB NB""".strip().splitlines()
]


def seven(name, lo, hi):
    return LinguisticVariable.evenly_spaced(name, lo, hi)


# ------------------------------------------------------------------ membership functions
def test_triangle_trapezoid_gaussian_hand_values():
    """Exact to 1e-15 against values computed by hand."""
    tri = Triangular(-1.0, 0.0, 2.0)
    np.testing.assert_allclose(tri([-2, -1, -0.5, 0, 1, 1.5, 2, 3]), [0, 0, 0.5, 1, 0.5, 0.25, 0, 0], atol=1e-15)
    assert tri(0.5) == pytest.approx(0.75, abs=1e-15) and np.ndim(tri(0.5)) == 0
    assert tri.support == (-1.0, 2.0) and tri.peak == 0.0
    trap = Trapezoidal(0.0, 1.0, 2.0, 4.0)
    np.testing.assert_allclose(trap([-1, 0.25, 1, 1.5, 2, 3, 4, 5]), [0, 0.25, 1, 1, 1, 0.5, 0, 0], atol=1e-15)
    assert trap.core == (1.0, 2.0) and trap.peak == 1.5
    g = Gaussian(1.0, 0.5)
    np.testing.assert_allclose(g([1.0, 1.5, 0.0]), [1.0, np.exp(-0.5), np.exp(-2.0)], rtol=1e-15)
    assert Triangular(0, 0, 1)(0.0) == 1.0 and Triangular(0, 0, 1)(-1e-9) == 0.0  # vertical edge
    x = np.linspace(-3, 3, 12).reshape(3, 4)
    assert tri(x).shape == (3, 4)


def test_membership_matches_skfuzzy_generators():
    """trimf / trapmf / gaussmf give the same numbers (to 1e-15) on a universe."""
    x = np.linspace(-2, 5, 701)
    np.testing.assert_allclose(Triangular(-1, 0.3, 2)(x), fuzz.trimf(x, [-1, 0.3, 2]), atol=1e-15)
    np.testing.assert_allclose(Trapezoidal(-1, 0, 1, 3)(x), fuzz.trapmf(x, [-1, 0, 1, 3]), atol=1e-15)
    np.testing.assert_allclose(Gaussian(1, 0.7)(x), fuzz.gaussmf(x, 1, 0.7), atol=1e-15)


def test_evenly_spaced_terms_and_saturating_shoulders():
    """Seven triangles on [-3, 3]: peaks at integers, neighbours cross at 0.5, NB/PB saturate."""
    v = seven("e", -3, 3)
    assert v.term_names == DEFAULT_TERMS
    assert [v.terms[t].peak for t in DEFAULT_TERMS] == [-3, -2, -1, 0, 1, 2, 3]
    mu = v.fuzzify([-2.5, 0.5, 1.25])
    np.testing.assert_allclose(mu[0], [0.5, 0.5, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(mu[1], [0, 0, 0, 0.5, 0.5, 0, 0], atol=1e-15)
    np.testing.assert_allclose(mu[2], [0, 0, 0, 0, 0.75, 0.25, 0], atol=1e-15)
    # the shoulders themselves are 1 beyond their peak, and the variable clips its input
    assert v.terms["NB"](-100.0) == 1.0 and v.terms["PB"](100.0) == 1.0
    np.testing.assert_array_equal(v.fuzzify([-1e6, 1e6, np.inf]), v.fuzzify([-3, 3, 3]))
    np.testing.assert_allclose(v.fuzzify(np.linspace(-5, 5, 101)).sum(axis=-1), 1.0, atol=1e-14)
    assert v.fuzzify(np.zeros((2, 3))).shape == (2, 3, 7)


def test_explicit_terms():
    v = LinguisticVariable(
        "t",
        0,
        50,
        {
            "Cold": Trapezoidal(-np.inf, -np.inf, 10, 25),
            "Comfortable": Triangular(10, 25, 40),
            "Hot": Trapezoidal(25, 40, np.inf, np.inf),
        },
    )
    np.testing.assert_allclose(v.fuzzify(17.5), [0.5, 0.5, 0.0])
    assert v.index("Hot") == 2


# ------------------------------------------------------------------------ rule tables
def test_diagonal_table_constant_on_anti_diagonals():
    """table[i][j] depends on i + j only: ZO on i + j = n - 1, one term per step, saturating."""
    for n, terms in [(7, DEFAULT_TERMS), (5, DEFAULT_TERMS), (7, ("N", "Z", "P"))]:
        for sign in (1, -1):
            t = diagonal_table(n, terms, sign=sign)
            assert len(t) == n and all(len(r) == n for r in t)
            for k in range(2 * n - 1):
                cells = {t[i][k - i] for i in range(n) if 0 <= k - i < n}
                assert len(cells) == 1
                idx = min(max((len(terms) - 1) // 2 + sign * (k - (n - 1)), 0), len(terms) - 1)
                assert cells == {terms[idx]}
    t = diagonal_table()
    assert t[0][6] == t[3][3] == t[6][0] == "ZO" and t[3][4] == "PS" and t[0][0] == "NB"
    assert t[6][6] == "PB" and diagonal_table(sign=-1)[6][6] == "NB"


def test_rules_from_table_and_dict():
    e, de = seven("e", -1, 1), seven("de", -1, 1)
    rules = rules_from_table(TABLE_5_1, [e, de])
    assert len(rules) == 49 and rules[0] == Rule(("NB", "NB"), "PB")
    assert Rule(("PB", "NB"), "ZO") in rules and Rule(("ZO", "PS"), "NS") in rules
    sparse = [[None] * 7 for _ in range(7)]
    sparse[3][3] = "ZO"
    assert rules_from_table(sparse, [e, de]) == [Rule(("ZO", "ZO"), "ZO")]
    assert rules_from_table({("NB", "PB"): "ZO"}, [e, de]) == [Rule(("NB", "PB"), "ZO")]


# --------------------------------------------------------------------- skfuzzy oracle
def sk_set(mf, x, var):
    """The skfuzzy generator of a tarek fuzzy set, sampled on x (shoulders cut at var's universe)."""
    if isinstance(mf, Triangular):
        return fuzz.trimf(x, [mf.a, mf.b, mf.c])
    if isinstance(mf, Trapezoidal):
        return fuzz.trapmf(x, np.clip([mf.a, mf.b, mf.c, mf.d], var.lo, var.hi))
    return fuzz.gaussmf(x, mf.mean, mf.sigma)


def oracle(system, point, interp=True):
    """Rule-by-rule inference with skfuzzy: interp_membership (or the generator at the point)."""
    u = system.universe
    out = {t: sk_set(mf, u, system.output) for t, mf in system.output.terms.items()}
    agg = np.zeros_like(u)
    for rule in system.rules:
        w = 1.0
        for var, term, xi in zip(system.inputs, rule.antecedent, point, strict=True):
            if term is None:
                continue
            xi = float(np.clip(xi, var.lo, var.hi))
            if interp:
                xu = np.linspace(var.lo, var.hi, 601)  # holds every breakpoint used below
                mu = fuzz.interp_membership(xu, sk_set(var.terms[term], xu, var), xi)
            else:
                mu = sk_set(var.terms[term], np.array([xi]), var)[0]
            w = np.fmin(w, mu)
        act = np.fmin(w, out[rule.consequent]) if system.implication == "min" else w * out[rule.consequent]
        agg = np.fmax(agg, act)
    return {m: fuzz.defuzz(u, agg, m) for m in ("centroid", "mom", "som", "lom")}, agg


def check_against_oracle(make, points, interp):
    """All defuzzifiers of tarek equal skfuzzy's to 1e-9 (observed: at most 7e-15)."""
    for implication in ("min", "prod"):
        systems = {m: make(implication, m) for m in ("centroid", "mom", "som", "lom")}
        for p in points:
            ref, agg = oracle(systems["centroid"], p, interp)
            np.testing.assert_allclose(systems["centroid"].aggregate(*p), agg, atol=1e-12)
            for mode, fs in systems.items():
                assert fs.evaluate(*p) == pytest.approx(ref[mode], abs=1e-9), (implication, mode, p)


@pytest.mark.parametrize("table", [diagonal_table(), TABLE_5_1], ids=["palm-diagonal", "table-5.1"])
def test_two_input_tables_match_skfuzzy(table):
    """Seven terms on e in [-1, 1], de in [-2, 2], u in [-1, 1]; 60 random points per case."""
    e, de, u = seven("e", -1, 1), seven("de", -2, 2), seven("u", -1, 1)
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-1.1, 1.1, 60), rng.uniform(-2.2, 2.2, 60)])
    check_against_oracle(lambda imp, m: FuzzySystem([e, de], u, table, imp, m), points, interp=True)


def test_three_inputs_mixed_sets_dont_care_match_skfuzzy():
    """Trapezoids, Gaussians, triangles, 'don't care' antecedents; 40 random points."""
    x0 = LinguisticVariable(
        "x0",
        -1,
        1,
        {
            "N": Trapezoidal(-np.inf, -np.inf, -0.5, 0.2),
            "Z": Triangular(-0.6, 0.0, 0.6),
            "P": Trapezoidal(-0.2, 0.5, np.inf, np.inf),
        },
    )
    x1 = LinguisticVariable("x1", 0, 10, {"L": Gaussian(0, 2), "M": Gaussian(5, 1.5), "H": Gaussian(10, 2)})
    x2 = LinguisticVariable.evenly_spaced("x2", -1, 1, ("N", "Z", "P"))
    y = LinguisticVariable(
        "y",
        0,
        5,
        {
            "A": Trapezoidal(0, 0, 0.5, 2),
            "B": Gaussian(2.5, 0.6),
            "C": Triangular(2, 3.5, 4.5),
            "D": Trapezoidal(3.5, 4.5, 5, 5),
        },
    )
    rng = np.random.default_rng(2)
    rules = [
        (tuple(rng.choice([*v.term_names, None]) for v in (x0, x1, x2)), str(rng.choice(list("ABCD"))))
        for _ in range(20)
    ] + [((None, "M", None), "B")]
    points = np.column_stack([rng.uniform(-1.2, 1.2, 40), rng.uniform(-1, 11, 40), rng.uniform(-1, 1, 40)])
    check_against_oracle(
        lambda imp, m: FuzzySystem([x0, x1, x2], y, rules, imp, m, resolution=501), points, interp=False
    )


def test_defuzzify_modes_by_hand_and_vectorized():
    """A plateau on [1, 2] of a trapezoid (0, 1, 2, 4): centroid 1.8889 (by hand), mom 1.5."""
    x = np.linspace(0, 4, 401)
    m = Trapezoidal(0, 1, 2, 4)(x)
    # area = 0.5 + 1 + 1 = 2.5; moment = 1/3 + 1.5 + (2 + 2/3) = 4.5 -> 1.8
    assert defuzzify(x, m, "centroid") == pytest.approx(4.5 / 2.5, abs=1e-12)
    assert defuzzify(x, m, "coa") == pytest.approx(1.8, abs=1e-12)
    assert defuzzify(x, m, "mom") == pytest.approx(1.5, abs=1e-12)
    assert defuzzify(x, m, "som") == defuzzify(x, m, "max") == pytest.approx(1.0, abs=1e-12)
    assert defuzzify(x, m, "lom") == pytest.approx(2.0, abs=1e-12)
    stacked = np.stack([m, 0.5 * m, np.zeros_like(m)])
    np.testing.assert_allclose(defuzzify(x, stacked, "centroid"), [1.8, 1.8, np.nan], atol=1e-12)
    assert np.isnan(defuzzify(x, np.zeros_like(x), "som"))


def test_vectorized_evaluate_equals_scalar_calls():
    e, de, u = seven("e", -1, 1), seven("de", -1, 1), seven("u", -1, 1)
    fs = FuzzySystem([e, de], u, diagonal_table(), "prod")
    rng = np.random.default_rng(3)
    X, Y = rng.uniform(-1.5, 1.5, (2, 4, 5))
    out = fs.evaluate(X, Y)
    assert out.shape == (4, 5)
    np.testing.assert_allclose(
        out, [[fs(x, y) for x, y in zip(a, b, strict=True)] for a, b in zip(X, Y, strict=True)], atol=1e-15
    )
    # PB fully fired is the half triangle (2/3, 1): centroid 1 - 1/9, exact as 2/3 is a node
    assert fs(5.0, 5.0) == fs(1.0, 1.0) == pytest.approx(1 - 1 / 9, abs=1e-12)
    assert isinstance(fs(0.1, 0.2), float)


def test_no_rule_fires():
    e, u = seven("e", -1, 1), seven("u", -1, 1)
    fs = FuzzySystem([e], u, [(("PB",), "PB")])
    with pytest.raises(FuzzyError, match="no rule fires"):
        fs(0.0)
    assert FuzzySystem([e], u, [(("PB",), "PB")], default=0.25)(0.0) == 0.25


# ------------------------------------------------------------------------ compiled tables
@pytest.fixture(scope="module")
def palm():
    e, de, u = seven("e", -1, 1), seven("de", -2, 2), seven("u", -1, 1)
    return {imp: FuzzySystem([e, de], u, diagonal_table(), imp) for imp in ("min", "prod")}


def test_compiled_equals_direct_at_nodes(palm):
    """At grid nodes the table is the direct inference, to 1e-12 (scalar and vector paths)."""
    fs = palm["min"]
    lt = fs.compile(41)
    rng = np.random.default_rng(4)
    i, j = rng.integers(0, 41, (2, 200))
    X, Y = lt.axes[0][i], lt.axes[1][j]
    direct = np.array([fs(x, y) for x, y in zip(X, Y, strict=True)])
    np.testing.assert_allclose(lt(X, Y), direct, atol=1e-12)
    np.testing.assert_allclose([lt(float(x), float(y)) for x, y in zip(X, Y, strict=True)], direct, atol=1e-12)
    corners = [(-1, -2), (-1, 2), (1, -2), (1, 2)]
    np.testing.assert_allclose([lt.scalar(*c) for c in corners], [fs(*c) for c in corners], atol=1e-12)


@pytest.mark.parametrize("implication, max_err", [("min", 0.009), ("prod", 0.0065)])
def test_compiled_between_nodes(palm, implication, max_err):
    """121 x 121 grid, 20000 random points in the universes (output range 2).

    Measured: max |error| 0.0077 (Mamdani) and 0.0056 (Larsen), mean 2.0e-4 / 1.2e-4; the
    error is first order in the spacing (min/max kinks off the grid lines): 0.019 / 0.011 at
    101 points, 0.0041 / 0.0030 at 241.  Beyond the universes the table clips its inputs like the inference does.
    """
    fs = palm[implication]
    lt = fs.compile()
    rng = np.random.default_rng(5)
    X, Y = rng.uniform(-1, 1, 20000), rng.uniform(-2, 2, 20000)
    direct = fs.evaluate(X, Y)
    err = np.abs(lt(X, Y) - direct)
    assert err.max() < max_err and err.mean() < 3e-4
    fast = np.array([lt.scalar(x, y) for x, y in zip(X[:3000], Y[:3000], strict=True)])
    np.testing.assert_allclose(fast, lt(X[:3000], Y[:3000]), atol=1e-13)
    out = np.array([[-3.0, -7.0], [3.0, 7.0], [0.5, -9.0], [-9.0, 0.3]])
    np.testing.assert_allclose([lt(*p) for p in out], fs.evaluate(out[:, 0], out[:, 1]), atol=max_err)
    np.testing.assert_allclose([lt(*p) for p in out], [lt(*np.clip(p, [-1, -2], [1, 2])) for p in out], atol=1e-15)


def test_compiled_one_input_smooth_is_second_order():
    """Larsen, one input, grid through every peak: max error 1.8e-4 at 121 points, 7.2e-4 at 61."""
    e, u = seven("e", -1, 1), seven("u", -1, 1)
    fs = FuzzySystem([e], u, [((t,), t) for t in DEFAULT_TERMS], "prod")
    X = np.linspace(-1, 1, 20001)
    direct = fs.evaluate(X)
    err = {r: np.abs(fs.compile(r)(X) - direct).max() for r in (61, 121)}
    assert err[121] < 2.5e-4 and err[61] / err[121] > 3.5


def test_lookup_table_three_inputs_multilinear():
    """A trilinear function is reproduced exactly (1e-12) by the N-d interpolation."""
    axes = [np.linspace(0, 1, 5), np.linspace(-1, 1, 3), np.linspace(2, 4, 4)]
    g = np.meshgrid(*axes, indexing="ij")
    lt = LookupTable(axes, 1 + 2 * g[0] - g[1] + 0.5 * g[0] * g[1] * g[2])
    rng = np.random.default_rng(6)
    p = [rng.uniform(a[0], a[-1], 50) for a in axes]
    np.testing.assert_allclose(lt(*p), 1 + 2 * p[0] - p[1] + 0.5 * p[0] * p[1] * p[2], atol=1e-12)


# --------------------------------------------------------------------------- bad inputs
def test_invalid_definitions_raise_config_error():
    e, u = seven("e", -1, 1), seven("u", -1, 1)
    assert issubclass(FuzzyError, ValueError)
    with pytest.raises(FuzzyError, match="empty"):
        LinguisticVariable.evenly_spaced("e", 1, 1)
    with pytest.raises(FuzzyError, match="empty"):
        LinguisticVariable("e", 2, 1, {"A": Triangular(0, 1, 2)})
    with pytest.raises(FuzzyError, match="no terms"):
        LinguisticVariable("e", 0, 1, {})
    with pytest.raises(FuzzyError, match="a <= b <= c"):
        Triangular(1, 0, 2)
    with pytest.raises(FuzzyError, match="sigma > 0"):
        Gaussian(0, 0)
    with pytest.raises(FuzzyError, match="unknown term 'XX'.*allowed: NB, NM, NS, ZO, PS, PM, PB"):
        FuzzySystem([e, e], u, [(("NB", "XX"), "ZO")])
    with pytest.raises(FuzzyError, match="unknown term 'ZERO' for variable 'u'"):
        FuzzySystem([e], u, [(("NB",), "ZERO")])
    with pytest.raises(FuzzyError, match=r"shape \(7, 7\)"):
        FuzzySystem([e, e], u, [row[:6] for row in TABLE_5_1])
    with pytest.raises(FuzzyError, match=r"shape \(7, 7\)"):
        FuzzySystem([e, e], u, TABLE_5_1[:6] + [["ZO"]])
    with pytest.raises(FuzzyError, match="one per input"):
        FuzzySystem([e, e], u, [(("NB",), "ZO")])
    with pytest.raises(FuzzyError, match="unknown defuzzifier 'bisector'; allowed: centroid"):
        FuzzySystem([e], u, [(("NB",), "ZO")], defuzzifier="bisector")
    with pytest.raises(FuzzyError, match="unknown implication 'zadeh'; allowed: min"):
        FuzzySystem([e], u, [(("NB",), "ZO")], implication="zadeh")
    with pytest.raises(FuzzyError, match="odd number of output terms"):
        diagonal_table(7, ("N", "P"))
    with pytest.raises(FuzzyError, match=">= 2 points"):
        FuzzySystem([e], u, [(("NB",), "ZO")]).compile(1)
    fs = FuzzySystem([e, e], u, diagonal_table())
    with pytest.raises(ValueError, match="expected 2 inputs"):
        fs(0.0)
    with pytest.raises(ValueError, match="no rule fires for input .* NaN"):
        fs(np.nan, 0.0)
    lt = fs.compile(13)
    assert np.isnan(lt(np.array([np.nan, 0.2]), 0.1)[0])
    with pytest.raises(ValueError):
        lt.scalar(np.nan, 0.1)
