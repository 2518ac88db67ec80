"""Laurent polynomials with exact rational coefficients: a normal form for Lie derivatives,
Darboux cofactors and ODE solutions without importing sympy.

Importing sympy costs about a second, several times what z3 needs for a whole model; most
Lie derivatives and Darboux divisions that ``auto`` asks about are plain polynomials, which
this module handles in a few microseconds.  Division by a monomial (``v/r``) gives negative
exponents (:func:`is_polynomial` tells them apart); anything else (a division by a sum, a
symbolic power, a function symbol, a differential) raises :class:`NotPolynomial`, and the
caller falls back to sympy.  The normal form is canonical: two terms denote the same
function iff their normal forms are equal, so the variables of the normal form are exactly
those the function depends on.

Untrusted, like everything in ``dl.arith`` but the oracle: a cofactor found here is handed to
the kernel's ``dbx`` rule, whose side conditions the oracle then proves.

A polynomial is a ``dict`` from monomials to nonzero :class:`Fraction` coefficients; a monomial
is a tuple of ``(variable, exponent)`` pairs sorted by variable name, exponents nonzero.
"""
from __future__ import annotations

from fractions import Fraction

from dl.syntax import (
    Divide, Minus, Neg, Number, ODE, Plus, Power, Term, Times, Var,
)

Monomial = tuple[tuple[str, int], ...]
Poly = dict[Monomial, Fraction]

#: exponents above this are refused (the expansion would be huge; sympy may try)
MAX_EXPONENT = 64


class NotPolynomial(ValueError):
    """The term is not a polynomial with rational coefficients."""


def _add_into(out: Poly, p: Poly, scale: Fraction = Fraction(1)) -> None:
    for m, c in p.items():
        v = out.get(m, 0) + scale * c
        if v:
            out[m] = v
        else:
            out.pop(m, None)


def _mono_mul(a: Monomial, b: Monomial) -> Monomial:
    if not a:
        return b
    if not b:
        return a
    exps = dict(a)
    for x, e in b:
        exps[x] = exps.get(x, 0) + e
    return tuple(sorted((x, e) for x, e in exps.items() if e))


def add(p: Poly, q: Poly) -> Poly:
    out = dict(p)
    _add_into(out, q)
    return out


def sub(p: Poly, q: Poly) -> Poly:
    out = dict(p)
    _add_into(out, q, Fraction(-1))
    return out


def mul(p: Poly, q: Poly) -> Poly:
    out: Poly = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            m = _mono_mul(m1, m2)
            v = out.get(m, 0) + c1 * c2
            if v:
                out[m] = v
            else:
                out.pop(m, None)
    return out


def power(p: Poly, n: int) -> Poly:
    if n < 0:
        if len(p) != 1:
            raise NotPolynomial("a negative power of a sum")
        ((m, c),) = p.items()
        return {tuple((x, e * n) for x, e in m): 1 / c ** -n}
    out: Poly = {(): Fraction(1)}
    base = p
    while n:
        if n & 1:
            out = mul(out, base)
        n >>= 1
        if n:
            base = mul(base, base)
    return out


def constant(c) -> Poly:
    c = Fraction(c)
    return {(): c} if c else {}


def variable(x: str) -> Poly:
    return {((x, 1),): Fraction(1)}


def as_constant(p: Poly) -> Fraction | None:
    """The value of a constant polynomial, else None."""
    if not p:
        return Fraction(0)
    if len(p) == 1 and () in p:
        return p[()]
    return None


def from_term(t: Term) -> Poly:
    """The expanded normal form of ``t``; raises :class:`NotPolynomial`.  Iterative over
    ``+``/``-`` chains is not needed: terms of the models are shallow, and a deep one raises
    RecursionError, which callers treat as not polynomial."""
    match t:
        case Number(v):
            return constant(v)
        case Var(name):
            return variable(name)
        case Neg(a):
            return {m: -c for m, c in from_term(a).items()}
        case Plus(a, b):
            return add(from_term(a), from_term(b))
        case Minus(a, b):
            return sub(from_term(a), from_term(b))
        case Times(a, b):
            return mul(from_term(a), from_term(b))
        case Divide(a, b):
            d = from_term(b)
            if len(d) != 1:
                raise NotPolynomial(f"division by a sum or by zero: {t}")
            return mul(from_term(a), power(d, -1))
        case Power(a, b):
            e = as_constant(from_term(b))
            if e is None or e.denominator != 1 or abs(e) > MAX_EXPONENT:
                raise NotPolynomial(f"not a natural exponent: {t}")
            return power(from_term(a), int(e))
    raise NotPolynomial(f"not a polynomial term: {t}")


def diff(p: Poly, x: str) -> Poly:
    """∂p/∂x."""
    out: Poly = {}
    for m, c in p.items():
        for i, (y, e) in enumerate(m):
            if y == x:
                rest = m[:i] + (((x, e - 1),) if e != 1 else ()) + m[i + 1:]
                v = out.get(rest, 0) + c * e
                if v:
                    out[rest] = v
                else:
                    out.pop(rest, None)
                break
    return out


def lie_derivative(t: Term, ode: ODE) -> Poly:
    """``Σ ∂t/∂x · f_x`` over the ODE's equations, expanded; raises :class:`NotPolynomial`."""
    p = from_term(t)
    out: Poly = {}
    for x, rhs in ode.equations:
        d = diff(p, x)
        if d:
            _add_into(out, mul(d, from_term(rhs)))
    return out


def is_polynomial(p: Poly) -> bool:
    """No negative exponents."""
    return all(e > 0 for m in p for _, e in m)


def variables(p: Poly) -> frozenset[str]:
    return frozenset(x for m in p for x, _ in m)


def _lex_key(m: Monomial, order: tuple[str, ...]) -> tuple[int, ...]:
    exps = dict(m)
    return tuple(exps.get(x, 0) for x in order)


def exact_quotient(f: Poly, g: Poly) -> Poly | None:
    """``q`` with ``f = q·g``, or None if g does not divide f (or g is 0).

    Multivariate division by one polynomial in lex order: if g divides f, the leading term of
    g divides the leading term of every remainder on the way, so a leading term it does not
    divide proves that g does not divide f.  The quotient of an exact division is unique, so
    it is the same polynomial sympy's ``div`` returns with a zero remainder."""
    if not g or not (is_polynomial(f) and is_polynomial(g)):
        return None
    order = tuple(sorted(variables(f) | variables(g)))
    lead_g = max(g, key=lambda m: _lex_key(m, order))
    lead_gk = _lex_key(lead_g, order)
    cg = g[lead_g]
    r = dict(f)
    q: Poly = {}
    while r:
        lead_r = max(r, key=lambda m: _lex_key(m, order))
        lk = _lex_key(lead_r, order)
        if any(a < b for a, b in zip(lk, lead_gk)):
            return None
        t = tuple((x, e) for x, e in zip(order, (a - b for a, b in zip(lk, lead_gk))) if e)
        c = r[lead_r] / cg
        q[t] = q.get(t, 0) + c
        _add_into(r, mul({t: c}, g), Fraction(-1))
    return {m: c for m, c in q.items() if c}


def _sort_key(m: Monomial):
    # higher total degree first, then by variables and exponents: a fixed, readable order
    return (-sum(e for _, e in m), m)


def to_term(p: Poly) -> Term:
    """A dL term for ``p``: monomials by descending degree, coefficients in front."""
    if not p:
        return Number(0)
    out: Term | None = None
    for m in sorted(p, key=_sort_key):
        c = p[m]
        mag = _monomial_term(abs(c), m)
        if out is None:
            out = Neg(mag) if c < 0 else mag
        else:
            out = Minus(out, mag) if c < 0 else Plus(out, mag)
    return out


def _product(factors) -> Term | None:
    out = None
    for f in factors:
        out = f if out is None else Times(out, f)
    return out


def _power(x: str, e: int) -> Term:
    return Var(x) if e == 1 else Power(Var(x), Number(e))


def _monomial_term(c: Fraction, m: Monomial) -> Term:
    num = [_power(x, e) for x, e in m if e > 0]
    if c != 1 or not num:
        num.insert(0, Number(c))
    den = _product(_power(x, -e) for x, e in m if e < 0)
    out = _product(num)
    return out if den is None else Divide(out, den)


def to_text(p: Poly) -> str:
    """``p`` printed in dL syntax (for messages)."""
    return str(to_term(p))


def substitute(p: Poly, mapping: dict[str, Poly]) -> Poly:
    """``p`` with each variable of ``mapping`` replaced by its polynomial."""
    out: Poly = {}
    for m, c in p.items():
        term: Poly = {(): c}
        for x, e in m:
            if e < 0 and x in mapping:
                raise NotPolynomial("a negative power of a substituted variable")
            term = mul(term, power(mapping[x], e) if x in mapping else {((x, e),): Fraction(1)})
        _add_into(out, term)
    return out


def integrate_from_zero(p: Poly, s: str) -> Poly:
    """``∫₀^s p dr`` where ``s`` is the variable of integration in ``p``."""
    out: Poly = {}
    for m, c in p.items():
        exps = dict(m)
        if exps.get(s, 0) < 0:
            raise NotPolynomial("a negative power of the variable of integration")
        e = exps.get(s, 0) + 1
        exps[s] = e
        _add_into(out, {tuple(sorted(exps.items())): c / e})
    return out
