"""The sympy-free polynomial normal form (``dl.arith.poly``) gives the same answers as sympy.

Lie derivatives, Darboux cofactors and ODE solutions are now computed without importing
sympy where the terms are (Laurent) polynomials.  The kernel re-checks every cofactor and
solution, so a difference could not make a false statement proved; but it could change what
``auto`` proves, so the answers must be the same: on every ODE and every comparison of every
model and corpus archive, and on hand-picked corner cases.
"""
from __future__ import annotations

from pathlib import Path

import pytest
import sympy

from dl.arith import poly, sympy_bridge
from dl.parse import parse_program, parse_term
from dl.parse.reader import parse_archive
from dl.syntax import Cmp, Minus, ODE

ROOT = Path(__file__).resolve().parent.parent


def _archives() -> list[Path]:
    return sorted((ROOT / "models").rglob("*.kyx")) + sorted((ROOT / "tests" / "corpus").rglob("*.kyx"))


def _nodes(e, out: dict):
    """Every ODE and comparison in ``e`` (by type), walked over the dataclass fields."""
    stack = [e]
    seen = set()
    while stack:
        x = stack.pop()
        if id(x) in seen:
            continue
        seen.add(id(x))
        if isinstance(x, (ODE, Cmp)):
            out.setdefault(type(x), []).append(x)
        for fld in getattr(x, "__dataclass_fields__", {}):
            v = getattr(x, fld)
            for item in (v if isinstance(v, tuple) else (v,)):
                for y in (item if isinstance(item, tuple) else (item,)):
                    if hasattr(y, "__dataclass_fields__"):
                        stack.append(y)


def _cases():
    cases = []
    for path in _archives():
        try:
            archive = parse_archive(path.read_text(), str(path))
        except Exception:            # archives that must fail to parse (corpus of bad input)
            continue
        for entry in archive.entries:
            try:
                problem = entry.expanded_problem()
            except Exception:
                continue
            found: dict = {}
            _nodes(problem, found)
            odes = list(dict.fromkeys(found.get(ODE, [])))
            cmps = list(dict.fromkeys(found.get(Cmp, [])))
            for ode in odes:
                cases.append((f"{path.name}:{entry.name}", ode, cmps))
    return cases


CASES = _cases()
# the whole corpus takes minutes (sympy's side of the comparison is the slow one): by default
# the paper's own models, with -m slow every archive
QUICK = {"simple1.kyx", "simple2.kyx", "intermediate.kyx", "complete1d.kyx"}


def _params():
    return [pytest.param(*c, id=c[0], marks=() if c[0].split(":")[0] in QUICK else pytest.mark.slow)
            for c in CASES]


def _same_term(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return sympy.expand(sympy_bridge.to_sympy(a) - sympy_bridge.to_sympy(b)) == 0


def test_the_models_have_odes_to_compare():
    assert len(CASES) > 20


@pytest.mark.parametrize("where, ode, cmps", _params())
def test_darboux_cofactors_are_sympys(where, ode, cmps):
    for c in cmps:
        for p in (Minus(c.left, c.right), Minus(c.right, c.left)):
            mine = sympy_bridge.darboux_cofactor(p, ode)
            theirs = sympy_bridge._darboux_cofactor_sympy(p, ode)
            assert _same_term(mine, theirs), (where, str(p), str(mine), str(theirs))


@pytest.mark.parametrize("where, ode, cmps", _params())
def test_polynomial_solutions_are_sympys(where, ode, cmps):
    initial = {x: f"{x}_0" for x in ode.variables}
    mine = sympy_bridge.polynomial_solution(ode, "s", initial)
    theirs = sympy_bridge._polynomial_solution_sympy(ode, "s", initial)
    assert (mine is None) == (theirs is None), where
    if mine is not None:
        assert mine.keys() == theirs.keys()
        for x in mine:
            assert _same_term(mine[x], theirs[x]), (where, x, str(mine[x]), str(theirs[x]))


@pytest.mark.parametrize("where, ode, cmps", _params())
def test_lie_derivatives_are_sympys(where, ode, cmps):
    for c in cmps:
        t = Minus(c.left, c.right)
        try:
            mine = poly.lie_derivative(t, ode)
        except poly.NotPolynomial:
            continue
        theirs = sympy_bridge._lie_derivative_raw(t, ode)
        assert sympy.expand(sympy_bridge.to_sympy(poly.to_term(mine)) - theirs) == 0, where


CORNERS = [
    # (p, ode, cofactor or None)
    ("x", "{x'=2*x}", "2"),
    ("x*y", "{x'=x, y'=y}", "2"),
    ("x^2+y^2", "{x'=-x, y'=-y}", "-2"),
    ("x-1", "{x'=x-1}", "1"),
    ("x", "{x'=1}", None),
    ("x", "{x'=x/r}", None),                 # a true quotient: no polynomial cofactor
    ("x*r", "{x'=x/r}", None),
    ("y", "{x'=1}", "0"),                    # y is constant along the ODE
    ("3", "{x'=1}", None),                   # constant: nothing to divide
    ("x/(y+1)", "{x'=x}", None),             # not a Laurent polynomial: sympy decides
    ("(x+1)^2 - x^2 - 2*x", "{x'=x}", None),
]


@pytest.mark.parametrize("p, ode, want", CORNERS)
def test_darboux_corner_cases(p, ode, want):
    p, ode = parse_term(p), parse_program(ode)
    got = sympy_bridge.darboux_cofactor(p, ode)
    assert _same_term(got, sympy_bridge._darboux_cofactor_sympy(p, ode))
    assert _same_term(got, parse_term(want) if want else None)


@pytest.mark.parametrize("ode, solvable", [
    ("{x'=v, v'=a, t'=1}", True),
    ("{x'=v, v'=-x}", False),                # cyclic
    ("{x'=x}", False),
    ("{x'=x-x+1}", None),                    # written deps block; sympy cancels x-x and solves
    ("{x'=v/r, v'=a}", None),                # a quotient: sympy decides (it solves it)
    ("{x'=-v*y/r, y'=v*x/r}", False),        # the leader's rotation: cyclic, no sympy needed
])
def test_polynomial_solution_corner_cases(ode, solvable):
    ode = parse_program(ode)
    initial = {x: f"{x}_0" for x in ode.variables}
    mine = sympy_bridge.polynomial_solution(ode, "s", initial)
    theirs = sympy_bridge._polynomial_solution_sympy(ode, "s", initial)
    assert (mine is None) == (theirs is None)
    if solvable is not None:
        assert (mine is not None) == solvable
        assert sympy_bridge._polynomial_solution_poly(ode, "s", initial) is not NotImplemented


def test_laurent_normal_form():
    t = parse_term("(x*y/r + 1)^2 - x^2*y^2/r^2")
    assert poly.to_text(poly.from_term(t)) == "2*x*y/r + 1"
    assert poly.from_term(parse_term("x/x")) == {(): 1}
    with pytest.raises(poly.NotPolynomial):
        poly.from_term(parse_term("x/(x+1)"))
    with pytest.raises(poly.NotPolynomial):
        poly.from_term(parse_term("x/0"))
