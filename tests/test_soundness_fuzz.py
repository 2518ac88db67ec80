"""Differential soundness tests: whatever the prover proves must also hold when checked a
completely different way.

* First-order formulas: a proved formula is evaluated exactly (rationals) at many random
  points; it must be true at every one of them.
* ODE invariants: a proved ``P -> [{x'=f, y'=g}]P`` is checked by integrating the ODE with
  numpy from random initial states satisfying P; P must hold (up to integration error) along
  every trajectory.

Statements are random, so most are not provable; the point is that none of the proved ones
is refuted.  Deterministic (derandomized hypothesis, fixed numpy seed).
"""
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from dl.arith.exact import NotEvaluable, eval_formula, eval_term
from dl.syntax import And, Box, Cmp, Imply, Minus, Neg, Number, ODE, Or, Plus, Power, Times, Var
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

X, Y = Var("x"), Var("y")


def polys(depth=2):
    leaf = st.one_of(st.sampled_from([X, Y]), st.integers(-2, 2).map(Number))
    if depth == 0:
        return leaf
    sub = polys(depth - 1)
    return st.one_of(
        leaf,
        st.tuples(sub, sub).map(lambda p: Plus(*p)),
        st.tuples(sub, sub).map(lambda p: Minus(*p)),
        st.tuples(sub, sub).map(lambda p: Times(*p)),
        sub.map(Neg),
        sub.map(lambda p: Power(p, Number(2))),
    )


def atoms():
    return st.tuples(st.sampled_from([">=", ">", "<=", "<", "=", "!="]), polys(), polys()).map(
        lambda t: Cmp(*t))


def formulas(depth=2):
    if depth == 0:
        return atoms()
    sub = formulas(depth - 1)
    return st.one_of(atoms(),
                     st.tuples(sub, sub).map(lambda p: And(*p)),
                     st.tuples(sub, sub).map(lambda p: Or(*p)),
                     st.tuples(sub, sub).map(lambda p: Imply(*p)))


RNG = np.random.default_rng(0)
POINTS = [(Fraction(int(a), 4), Fraction(int(b), 4))
          for a, b in RNG.integers(-12, 13, size=(120, 2))]


def _proved(f, timeout=2.0) -> bool:
    s = ProofSession(f, timeout=timeout)
    auto(s)
    return s.proved


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(formulas())
def test_proved_first_order_formulas_hold_everywhere_we_look(f):
    if not _proved(f):
        return
    for x, y in POINTS:
        try:
            assert eval_formula(f, {"x": x, "y": y}), f"proved {f} but false at x={x}, y={y}"
        except NotEvaluable:
            pass


def _float_fn(t):
    """``t`` (a polynomial of ``polys``) as a float function of (x, y).  The integrator works in
    floats anyway; evaluating its right-hand side in exact rationals of float inputs (as before)
    took most of this file's time for the same trajectory up to rounding."""
    match t:
        case Var(name="x"):
            return lambda x, y: x
        case Var(name="y"):
            return lambda x, y: y
        case Number(value=v):
            c = float(v)
            return lambda x, y: c
        case Plus(left=a, right=b):
            fa, fb = _float_fn(a), _float_fn(b)
            return lambda x, y: fa(x, y) + fb(x, y)
        case Minus(left=a, right=b):
            fa, fb = _float_fn(a), _float_fn(b)
            return lambda x, y: fa(x, y) - fb(x, y)
        case Times(left=a, right=b):
            fa, fb = _float_fn(a), _float_fn(b)
            return lambda x, y: fa(x, y) * fb(x, y)
        case Neg(arg=a):
            fa = _float_fn(a)
            return lambda x, y: -fa(x, y)
        case Power(left=a, right=Number(value=2)):
            fa = _float_fn(a)
            return lambda x, y: (lambda v: v * v)(fa(x, y))
    raise TypeError(f"not a polynomial of this file's shape: {t!r}")


def _rk4(f, g, x, y, h, n):
    out = []
    ff, fg = _float_fn(f), _float_fn(g)
    for _ in range(n):
        def d(xx, yy):
            return ff(xx, yy), fg(xx, yy)
        k1 = d(x, y)
        k2 = d(x + h / 2 * k1[0], y + h / 2 * k1[1])
        k3 = d(x + h / 2 * k2[0], y + h / 2 * k2[1])
        k4 = d(x + h * k3[0], y + h * k3[1])
        x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        y += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        if not (np.isfinite(x) and np.isfinite(y)) or abs(x) + abs(y) > 1e6:
            break
        out.append((x, y))
    return out


def _margin(p: Cmp, x: float, y: float) -> float:
    env = {"x": Fraction(x), "y": Fraction(y)}
    d = float(eval_term(p.left, env) - eval_term(p.right, env))
    return d if p.op in (">=", ">") else -d


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(polys(1), polys(1), st.sampled_from([">=", "<="]), polys(2))
def test_proved_ode_invariants_hold_along_simulated_trajectories(f, g, op, p):
    inv = Cmp(op, p, Number(0))
    statement = Imply(inv, Box(ODE((("x", f), ("y", g))), inv))
    if not _proved(statement):
        return
    starts = [(float(x), float(y)) for x, y in POINTS[:40]
              if eval_formula(inv, {"x": x, "y": y})][:8]
    for x0, y0 in starts:
        for x, y in _rk4(f, g, x0, y0, 0.01, 100):
            scale = 1 + abs(x) + abs(y)
            assert _margin(inv, x, y) >= -1e-6 * scale ** 4, \
                f"proved {statement} but {inv} fails at ({x}, {y}) from ({x0}, {y0})"


@settings(max_examples=100, deadline=None, derandomize=True)
@given(polys(2))
def test_the_float_right_hand_side_agrees_with_exact_evaluation(p):
    # the integrator's float functions are the polynomials themselves, up to rounding
    f = _float_fn(p)
    for x, y in [(0.5, -1.25), (3.0, 2.0), (-0.1, 0.7)]:
        exact = float(eval_term(p, {"x": Fraction(x), "y": Fraction(y)}))
        assert abs(f(x, y) - exact) <= 1e-9 * (1 + abs(exact)), (p, x, y)
