"""Float evaluation of dL terms and formulas for the simulator, safety margins, z3 translation.

Terms are compiled once to Python lambdas (``compile_term``) over a state vector; formulas to
closures.  Three readings of a formula at a float state:

* :func:`compile_holds` — truth with a *slack*: ``slack > 0`` loosens every comparison by
  ``slack * (1 + |a| + |b|)`` (used for tests and domains, so that ``?h = 0`` after an ODE
  stopped at ``h >= 0`` by bisection still passes), ``slack < 0`` tightens it.  Negation
  flips the sign of the slack, so ``!P`` loosened is ``P`` tightened.
* :func:`compile_margin` — the signed safety margin (``a >= b`` -> ``a - b``, ``a <= b`` ->
  ``b - a``, ``a = b`` -> ``-|a - b|``, ``&`` min, ``|`` max, ``!`` negates).
* exact truth, elsewhere, by :func:`dl.arith.exact.eval_formula` on Fractions.

Division by zero, overflow and non-finite values raise :class:`EvalError`; the simulator then
abandons the branch (``x/0`` has no fixed value in dL, so no verdict may depend on it).
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import Callable, Mapping

import z3

from dl.syntax import (
    And, Apply, Cmp, Divide, Equiv, FalseF, Formula, Imply, Minus, Neg, Not, Number, Or, Plus,
    Power, PredApply, Term, Times, TrueF, Var, Forall, Exists, Box, Diamond,
)


class Unsupported(ValueError):
    """The problem uses something the simulator cannot run (quantifiers, symbols, ...)."""


class EvalError(ArithmeticError):
    """Division by zero, overflow or a non-real value during float evaluation."""


def _div(a: float, b: float) -> float:
    if b == 0:
        raise EvalError("division by zero")
    return a / b


def _pow(a: float, n) -> float:
    try:
        v = a ** n
    except (OverflowError, ZeroDivisionError) as exc:
        raise EvalError(str(exc)) from None
    if isinstance(v, complex):
        raise EvalError("non-real power")
    return v


# the interpreted functions of the reader (dl.parse.archive.INTERPRETED), by arity; the
# compiled source calls Python's own, which agree with z3's reading on the reals
_FUNCTIONS = {"abs": 1, "min": 2, "max": 2}
_GLOBALS = {"_div": _div, "_pow": _pow, "abs": abs, "min": min, "max": max,
            "__builtins__": {}}


def term_source(t: Term, resolve: Callable[[str], str]) -> str:
    """Python source for ``t``; ``resolve(name)`` gives the source of a variable."""
    match t:
        case Number(v):
            return repr(float(v))
        case Var(name):
            return resolve(name)
        case Neg(a):
            return f"(-{term_source(a, resolve)})"
        case Plus(a, b):
            return f"({term_source(a, resolve)} + {term_source(b, resolve)})"
        case Minus(a, b):
            return f"({term_source(a, resolve)} - {term_source(b, resolve)})"
        case Times(a, b):
            return f"({term_source(a, resolve)} * {term_source(b, resolve)})"
        case Divide(a, b):
            return f"_div({term_source(a, resolve)}, {term_source(b, resolve)})"
        case Power(a, Number(n)):
            e = int(n) if n.denominator == 1 else float(n)
            return f"_pow({term_source(a, resolve)}, {e!r})"
        case Apply(name, args) if _FUNCTIONS.get(name) == len(args):
            return f"{name}({', '.join(term_source(a, resolve) for a in args)})"
        case Apply(name, _):
            raise Unsupported(f"the simulator cannot evaluate the function symbol {name}")
    raise Unsupported(f"the simulator cannot evaluate the term {t}")


def compile_term(t: Term, index: Mapping[str, int]) -> Callable:
    """``f(s)`` evaluates ``t`` on a state vector ``s`` (``s[index[x]]`` is ``x``)."""
    def resolve(name: str) -> str:
        if name not in index:
            raise Unsupported(f"unknown variable {name}")
        return f"s[{index[name]}]"
    return eval(f"lambda s: {term_source(t, resolve)}", dict(_GLOBALS))  # noqa: S307 (own source)


def compile_vector(terms, index: Mapping[str, int], ode_index: Mapping[str, int] | None = None):
    """``f(y, s)`` -> list of the values of ``terms``; ODE variables are read from ``y``."""
    ode_index = ode_index or {}

    def resolve(name: str) -> str:
        if name in ode_index:
            return f"y[{ode_index[name]}]"
        if name not in index:
            raise Unsupported(f"unknown variable {name}")
        return f"s[{index[name]}]"
    body = ", ".join(term_source(t, resolve) for t in terms)
    return eval(f"lambda y, s: [{body}]", dict(_GLOBALS))  # noqa: S307


def _check_finite(v: float) -> float:
    if not math.isfinite(v):
        raise EvalError("non-finite value")
    return v


_OPS = {
    ">=": lambda a, b, tol: a - b >= -tol,
    ">": lambda a, b, tol: a - b > -tol,
    "<=": lambda a, b, tol: b - a >= -tol,
    "<": lambda a, b, tol: b - a > -tol,
    "=": lambda a, b, tol: abs(a - b) <= tol,
    "!=": lambda a, b, tol: abs(a - b) > -tol,
}


def compile_holds(f: Formula, index: Mapping[str, int]) -> Callable:
    """``h(s, slack)`` -> bool; see the module docstring for the meaning of ``slack``."""
    match f:
        case TrueF():
            return lambda s, slack: True
        case FalseF():
            return lambda s, slack: False
        case Cmp(op, a, b):
            fa, fb, cmp = compile_term(a, index), compile_term(b, index), _OPS[op]

            def h(s, slack):
                x, y = _check_finite(fa(s)), _check_finite(fb(s))
                return cmp(x, y, slack * (1.0 + abs(x) + abs(y)))
            return h
        case Not(p):
            hp = compile_holds(p, index)
            return lambda s, slack: not hp(s, -slack)
        case And(p, q):
            hp, hq = compile_holds(p, index), compile_holds(q, index)
            return lambda s, slack: hp(s, slack) and hq(s, slack)
        case Or(p, q):
            hp, hq = compile_holds(p, index), compile_holds(q, index)
            return lambda s, slack: hp(s, slack) or hq(s, slack)
        case Imply(p, q):
            hp, hq = compile_holds(p, index), compile_holds(q, index)
            return lambda s, slack: (not hp(s, -slack)) or hq(s, slack)
        case Equiv(p, q):
            hp, hq = compile_holds(p, index), compile_holds(q, index)
            return lambda s, slack: (((not hp(s, -slack)) or hq(s, slack))
                                     and ((not hq(s, -slack)) or hp(s, slack)))
    raise Unsupported(f"the simulator needs quantifier-free arithmetic, not {type(f).__name__}")


_MARGIN = {
    ">=": lambda a, b: a - b, ">": lambda a, b: a - b,
    "<=": lambda a, b: b - a, "<": lambda a, b: b - a,
    "=": lambda a, b: -abs(a - b), "!=": lambda a, b: abs(a - b),
}


def compile_margin(f: Formula, index: Mapping[str, int]) -> Callable:
    """``m(s)`` -> signed safety margin of ``f`` (>= 0 roughly means it holds)."""
    match f:
        case TrueF():
            return lambda s: math.inf
        case FalseF():
            return lambda s: -math.inf
        case Cmp(op, a, b):
            fa, fb, m = compile_term(a, index), compile_term(b, index), _MARGIN[op]
            return lambda s: m(fa(s), fb(s))
        case Not(p):
            mp = compile_margin(p, index)
            return lambda s: -mp(s)
        case And(p, q):
            mp, mq = compile_margin(p, index), compile_margin(q, index)
            return lambda s: min(mp(s), mq(s))
        case Or(p, q):
            mp, mq = compile_margin(p, index), compile_margin(q, index)
            return lambda s: max(mp(s), mq(s))
        case Imply(p, q):
            mp, mq = compile_margin(p, index), compile_margin(q, index)
            return lambda s: max(-mp(s), mq(s))
        case Equiv(p, q):
            mp, mq = compile_margin(p, index), compile_margin(q, index)
            return lambda s: min(max(-mp(s), mq(s)), max(-mq(s), mp(s)))
    raise Unsupported(f"the simulator needs quantifier-free arithmetic, not {type(f).__name__}")


def check_quantifier_free(f: Formula) -> None:
    match f:
        case TrueF() | FalseF() | Cmp():
            return
        case Not(p):
            check_quantifier_free(p)
        case And(p, q) | Or(p, q) | Imply(p, q) | Equiv(p, q):
            check_quantifier_free(p)
            check_quantifier_free(q)
        case PredApply(name, _):
            raise Unsupported(f"uninterpreted predicate {name}")
        case Forall() | Exists():
            raise Unsupported("quantifiers are not supported by the simulator")
        case Box() | Diamond():
            raise Unsupported("a modality inside a test, domain or postcondition is not supported")
        case _:
            raise Unsupported(f"cannot simulate {type(f).__name__}")


# ───────────────────────────── z3 ─────────────────────────────

def fraction_to_z3(v: Fraction):
    return z3.RealVal(f"{v.numerator}/{v.denominator}")


def to_z3_term(t: Term, env: Mapping[str, object]):
    """``env`` maps a name to a z3 expression (a variable or a constant)."""
    match t:
        case Number(v):
            return fraction_to_z3(v)
        case Var(name):
            return env[name]
        case Neg(a):
            return -to_z3_term(a, env)
        case Plus(a, b):
            return to_z3_term(a, env) + to_z3_term(b, env)
        case Minus(a, b):
            return to_z3_term(a, env) - to_z3_term(b, env)
        case Times(a, b):
            return to_z3_term(a, env) * to_z3_term(b, env)
        case Divide(a, b):
            return to_z3_term(a, env) / to_z3_term(b, env)
        case Power(a, Number(n)) if n.denominator == 1 and 0 <= n <= 64:
            base = to_z3_term(a, env)
            out = z3.RealVal(1)
            for _ in range(int(n)):
                out = out * base
            return out
        case Apply("abs", (a,)):
            x = to_z3_term(a, env)
            return z3.If(x >= 0, x, -x)
        case Apply("min" | "max" as name, (a, b)):
            x, y = to_z3_term(a, env), to_z3_term(b, env)
            return z3.If(x <= y, x, y) if name == "min" else z3.If(x >= y, x, y)
    raise Unsupported(f"cannot translate {t} to z3")


def to_z3(f: Formula, env: Mapping[str, object]):
    match f:
        case TrueF():
            return z3.BoolVal(True)
        case FalseF():
            return z3.BoolVal(False)
        case Cmp(op, a, b):
            x, y = to_z3_term(a, env), to_z3_term(b, env)
            return {"=": lambda: x == y, "!=": lambda: x != y, "<": lambda: x < y,
                    "<=": lambda: x <= y, ">": lambda: x > y, ">=": lambda: x >= y}[op]()
        case Not(p):
            return z3.Not(to_z3(p, env))
        case And(p, q):
            return z3.And(to_z3(p, env), to_z3(q, env))
        case Or(p, q):
            return z3.Or(to_z3(p, env), to_z3(q, env))
        case Imply(p, q):
            return z3.Implies(to_z3(p, env), to_z3(q, env))
        case Equiv(p, q):
            return to_z3(p, env) == to_z3(q, env)
    raise Unsupported(f"cannot translate {type(f).__name__} to z3")


def z3_value_to_float(v) -> float:
    """A z3 numeral (rational or algebraic) as the nearest float we can get."""
    if z3.is_rational_value(v):
        fr = v.as_fraction()
        return float(Fraction(fr.numerator, fr.denominator))
    if z3.is_algebraic_value(v):
        fr = v.approx(25).as_fraction()
        return float(Fraction(fr.numerator, fr.denominator))
    raise EvalError(f"not a real numeral: {v}")
