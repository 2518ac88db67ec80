"""parse(pretty(t)) == t for random trees, with annotations surviving the round trip."""
from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings, strategies as st

from dl.parse import parse_formula, parse_program, parse_term
from dl.printer import format_number, pretty
from dl.syntax import (
    FALSE, TRUE, And, Apply, Assign, AssignAny, Box, Choice, Cmp, Compose, COMPARISONS, Diamond,
    DiffVar, Differential, Divide, Equiv, Exists, Expr, Forall, Imply, Loop, Minus, Neg, Not,
    Number, ODE, Or, Plus, Power, PredApply, ProgramSymbol, Times, Var,
)
from dl.syntax import Test as Tst  # renamed so that pytest does not try to collect it

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True)

NAMES = ["x", "y", "z", "v", "a1", "x_0", "lv"]
names = st.sampled_from(NAMES)

numbers = st.one_of(
    st.integers(-30, 30).map(Number),
    st.fractions(min_value=-10, max_value=10, max_denominator=12).map(Number),
    st.integers(-5000, 5000).map(lambda n: Number(Fraction(n, 1000))),
)


def terms(primes: bool = True, old: bool = False) -> st.SearchStrategy:
    base = [numbers, names.map(Var), st.just(Apply("c", ()))]
    if primes:
        base.append(names.map(DiffVar))
    if old:
        base.append(names.map(lambda n: Apply("old", (Var(n),))))

    def extend(t):
        ext = [
            t.map(Neg),
            st.builds(Plus, t, t), st.builds(Minus, t, t), st.builds(Times, t, t),
            st.builds(Divide, t, t), st.builds(Power, t, t),
            st.builds(lambda n, args: Apply(n, tuple(args)), st.sampled_from(["f", "g"]),
                      st.lists(t, min_size=1, max_size=3)),
        ]
        if primes:
            ext.append(t.map(Differential))
        return st.one_of(ext)

    return st.recursive(st.one_of(base), extend, max_leaves=6)


def cmps(t) -> st.SearchStrategy:
    return st.builds(Cmp, st.sampled_from(COMPARISONS), t, t)


# prime-free formulas without programs: ODE domains
domains = st.recursive(
    st.one_of(st.just(TRUE), cmps(terms(primes=False))),
    lambda f: st.one_of(f.map(Not), st.builds(And, f, f), st.builds(Or, f, f)),
    max_leaves=4)

formulas = st.deferred(lambda: _formulas(old=False))
annotation_formulas = st.deferred(lambda: _formulas(old=True))
programs = st.deferred(lambda: _programs())
invariant_lists = st.lists(annotation_formulas, max_size=2).map(tuple)


def _formulas(old: bool) -> st.SearchStrategy:
    t = terms(old=old)
    base = st.one_of(
        st.just(TRUE), st.just(FALSE), cmps(t),
        st.builds(lambda n, args: PredApply(n, tuple(args)), st.sampled_from(["p", "q"]),
                  st.lists(t, max_size=2)),
    )

    def extend(f):
        qnames = st.lists(names, min_size=1, max_size=2, unique=True).map(tuple)
        return st.one_of(
            f.map(Not), st.builds(And, f, f), st.builds(Or, f, f), st.builds(Imply, f, f),
            st.builds(Equiv, f, f), st.builds(Forall, qnames, f), st.builds(Exists, qnames, f),
            st.builds(Box, programs, f), st.builds(Diamond, programs, f),
        )

    return st.recursive(base, extend, max_leaves=5)


# built once: a strategy made inside a draw is validated again at every draw (most of this
# file's time went there), and drawing from one made once gives the same examples
_ode_rhs = terms(primes=False)


@st.composite
def odes(draw):
    xs = draw(st.lists(names, min_size=1, max_size=3, unique=True))
    rhs = [draw(_ode_rhs) for _ in xs]
    return ODE(tuple(zip(xs, rhs)), draw(domains), draw(invariant_lists))


def _programs() -> st.SearchStrategy:
    simple_tests = st.one_of(st.just(TRUE), cmps(terms()))
    base = st.one_of(
        st.builds(Assign, names, terms()), names.map(AssignAny),
        st.builds(Tst, simple_tests), st.sampled_from(["ctrl", "plant"]).map(ProgramSymbol),
        odes(),
    )

    def extend(p):
        return st.one_of(
            st.builds(Compose, p, p), st.builds(Choice, p, p),
            st.builds(Loop, p, invariant_lists),
            st.builds(Tst, formulas),
        )

    return st.recursive(base, extend, max_leaves=5)


def annotations(e) -> list:
    """Every annotation in the tree, in traversal order (they take no part in ==)."""
    out: list = []
    stack = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, (Loop, ODE)):
            out.append(x.invariants)
            stack.extend(reversed(x.invariants))
        if isinstance(x, tuple):
            stack.extend(reversed(x))
        elif isinstance(x, Expr):
            for f in reversed(x.__dataclass_fields__):
                if f != "invariants":
                    stack.append(getattr(x, f))
    return out


def deep_equal(a, b) -> bool:
    return a == b and annotations(a) == annotations(b)


@SETTINGS
@given(terms())
def test_terms_roundtrip(t):
    assert parse_term(pretty(t)) == t


@SETTINGS
@given(formulas)
def test_formulas_roundtrip(f):
    text = pretty(f)
    back = parse_formula(text)
    assert back == f, text
    assert annotations(back) == annotations(f), text


@SETTINGS
@given(programs)
def test_programs_roundtrip(p):
    text = pretty(p)
    back = parse_program(text)
    assert back == p, text
    assert annotations(back) == annotations(p), text


@SETTINGS
@given(annotation_formulas)
def test_old_parses_with_allow_old(f):
    assert parse_formula(pretty(f), allow_old=True) == f


@SETTINGS
@given(st.fractions(max_denominator=1000))
def test_numbers_roundtrip(q):
    assert parse_term(format_number(q)) == Number(q)
    assert parse_term(pretty(Neg(Number(q)))) == Neg(Number(q))


# ───────────── hand-picked cases: association and the tricky number forms ─────────────

x, y, z = Var("x"), Var("y"), Var("z")
P, Q, R = (Cmp(">", v, Number(0)) for v in (x, y, z))
a, b, c = (Assign(n, Number(1)) for n in "xyz")

CASES = [
    (Plus(Plus(x, y), z), "x + y + z"),
    (Plus(x, Plus(y, z)), "x + (y + z)"),
    (Minus(x, Minus(y, z)), "x - (y - z)"),
    (Times(Divide(x, y), z), "x/y*z"),
    (Divide(x, Times(y, z)), "x/(y*z)"),
    (Power(x, Power(y, z)), "x^y^z"),
    (Power(Power(x, y), z), "(x^y)^z"),
    (Neg(Power(x, Number(2))), "-x^2"),
    (Power(Neg(x), Number(2)), "(-x)^2"),
    (Neg(Number(5)), "-(5)"),
    (Number(-5), "(-5)"),
    (Number(Fraction(1, 2)), "0.5"),
    (Number(Fraction(-1, 3)), "(-1/3)"),
    (Number(Fraction(1, 3)), "(1/3)"),
    (Divide(Number(1), Number(3)), "1/3"),
    (Times(x, Divide(Number(1), Number(3))), "x*(1/(3))"),
    (Differential(Plus(x, y)), "(x + y)'"),
    (Differential(x), "(x)'"),
    (DiffVar("x"), "x'"),
    (Minus(x, Neg(y)), "x - -y"),
    (Power(x, Neg(y)), "x^(-y)"),
]

FCASES = [
    (And(And(P, Q), R), "(x > 0 & y > 0) & z > 0"),
    (And(P, And(Q, R)), "x > 0 & y > 0 & z > 0"),
    (Imply(Imply(P, Q), R), "(x > 0 -> y > 0) -> z > 0"),
    (Imply(P, Imply(Q, R)), "x > 0 -> y > 0 -> z > 0"),
    (Equiv(Equiv(P, Q), R), "(x > 0 <-> y > 0) <-> z > 0"),
    (Or(And(P, Q), R), "x > 0 & y > 0 | z > 0"),
    (And(Or(P, Q), R), "(x > 0 | y > 0) & z > 0"),
    (And(Box(a, P), Q), "[x := 1;]x > 0 & y > 0"),
    (Box(a, And(P, Q)), "[x := 1;](x > 0 & y > 0)"),
    (Not(And(P, Q)), "!(x > 0 & y > 0)"),
    (Forall(("x",), Imply(P, Q)), "\\forall x (x > 0 -> y > 0)"),
    (Forall(("x", "y"), P), "\\forall x, y x > 0"),
    (Forall(("x",), Forall(("y",), P)), "\\forall x \\forall y x > 0"),
    (Diamond(Tst(P), Q), "<?x > 0;>y > 0"),
]

PCASES = [
    (Compose(a, Compose(b, c)), "x := 1; y := 1; z := 1;"),
    (Compose(Compose(a, b), c), "{x := 1; y := 1;} z := 1;"),
    (Choice(a, Choice(b, c)), "{x := 1; ++ y := 1; ++ z := 1;}"),
    (Choice(Choice(a, b), c), "{{x := 1; ++ y := 1;} ++ z := 1;}"),
    (Choice(a, Compose(b, c)), "{x := 1; ++ y := 1; z := 1;}"),
    (Compose(Choice(a, b), c), "{x := 1; ++ y := 1;} z := 1;"),
    (Loop(Choice(a, b), (P,)), "{x := 1; ++ y := 1;}* @invariant(x > 0)"),
    (ODE((("x", y), ("y", Neg(x))), P, (Q, R)), "{x'=y, y'=-x & x > 0} @invariant(y > 0, z > 0)"),
    (Loop(ODE((("x", y),))), "{{x'=y}}*"),
]


@pytest.mark.parametrize("t,text", CASES)
def test_term_cases(t, text):
    assert pretty(t) == text
    assert parse_term(text) == t


@pytest.mark.parametrize("f,text", FCASES)
def test_formula_cases(f, text):
    assert pretty(f) == text
    assert parse_formula(text) == f


@pytest.mark.parametrize("p,text", PCASES)
def test_program_cases(p, text):
    assert pretty(p) == text
    back = parse_program(text)
    assert deep_equal(back, p)


def test_str_uses_printer():
    assert str(Plus(x, Number(1))) == "x + 1"


def test_long_chains_print_without_recursion_error():
    f = TRUE
    for i in range(3000):
        f = And(Cmp("<", Var("x"), Number(i)), f)
    assert pretty(f).count("&") == 3000
    t = Var("x")
    for i in range(3000):
        t = Plus(t, Number(i))
    assert pretty(t).count("+") == 3000


@settings(max_examples=100, deadline=None, derandomize=True)
@given(formulas, st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=20))
def test_archive_writer_roundtrip(f, description):
    from dl.parse import Definitions, Entry, parse_archive, write_entry
    e = Entry("Lemma", "random", (("Description", description),), Definitions(), (), f)
    back = parse_archive(write_entry(e)).entries[0]
    assert back == e
    assert annotations(back.problem) == annotations(f)
