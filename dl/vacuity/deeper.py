"""The time-lock search past the first decision: exact runs through ODE segments.

The first-decision search (:mod:`dl.vacuity.checks`) finds a time-lock only where the
precondition already allows it.  A controller that drives the plant into its limit (a follower
that starts at rest and keeps accelerating at ``fvy = V``) is time-locked only after some
evolution.  This search follows such runs **exactly**:

1. a decision: z3 proposes the controller's choices from the current exact state (at the start:
   an initial state satisfying ``Pre``), preferring an environment that stands still (every
   environment ODE variable's derivative zero: the leader stops — one of the environment's
   own choices, and the one that keeps the flow polynomial); the choices are re-run exactly;
2. the ODE from the state reached: when its solution from that point is polynomial (checked:
   the Picard iteration reaches a fixpoint), the evolution goes on until the first controlled
   domain atom reaches its boundary, at a rational time found from the solution (degree 1 or 2
   in the time; an irrational crossing ends the search), or until the clock's bound; the
   segment is then re-run by :func:`dl.sim.ode_enclosure.integrate` on the exact path, the
   domain certain on the hull of every step (as a certified refutation's segments are);
3. repeat, and at each decision ask for a time-lock as at the first one.

A time-lock found this way is certified as the first decision's are — the state is reached by
an exact run from an exact initial state — and says after how many decisions.  Nothing found
is evidence only (one run, a few decisions, a standing environment).  The budget is a number of
decisions, never a clock.
"""
from __future__ import annotations

from fractions import Fraction
import math

from dl.arith import poly
from dl.semantics import substitute
from dl.sim.interval import Interval, Uncertain, holds
from dl.syntax import Cmp, Formula, Minus, Number, ODE, Var
from dl.vacuity.structure import conjuncts

TAU = "_tau_"
MAX_DEGREE = 6                           # of a polynomial solution followed here


def polynomial_flow(ode: ODE, state: dict[str, Fraction]) -> dict[str, dict] | None:
    """The solution of ``ode`` from the point ``state`` as polynomials in ``TAU`` (Picard
    iteration to a fixpoint), or None when it is not polynomial."""
    evolved = set(ode.variables)
    consts = {n: Number(v) for n, v in state.items() if n not in evolved}
    try:
        rhs = {x: poly.from_term(substitute(e, consts)) for x, e in ode.equations}
        flow = {x: poly.constant(state[x]) for x in ode.variables}
        for _ in range(MAX_DEGREE + 2):
            new = {x: poly.add(poly.constant(state[x]),
                               poly.integrate_from_zero(poly.substitute(rhs[x], flow), TAU))
                   for x in ode.variables}
            if new == flow:
                return flow
            # a polynomial solution has a low degree; a growing iterate is not one (and
            # squaring it again would take minutes)
            if any(_degree(p) > MAX_DEGREE for p in new.values()):
                return None
            flow = new
    except (poly.NotPolynomial, KeyError, ZeroDivisionError, RecursionError):
        return None
    return None


def _degree(p: dict) -> int:
    return max((sum(k for _, k in m) for m in p), default=0)


def _coefficients(p: dict) -> list[Fraction] | None:
    """A univariate polynomial in TAU as [c0, c1, ...]; None if another variable is left."""
    out: dict[int, Fraction] = {}
    for m, c in p.items():
        e = 0
        for x, k in m:
            if x != TAU or k < 0:
                return None
            e = k
        out[e] = out.get(e, Fraction(0)) + c
    n = max(out, default=0)
    return [out.get(i, Fraction(0)) for i in range(n + 1)]


def _rational_sqrt(q: Fraction) -> Fraction | None:
    if q < 0:
        return None
    a, b = math.isqrt(q.numerator), math.isqrt(q.denominator)
    return Fraction(a, b) if a * a == q.numerator and b * b == q.denominator else None


def first_crossing(cs: list[Fraction]) -> Fraction | None | str:
    """The least ``τ > 0`` where the slack ``c0 + c1 τ + ...`` (>= 0 at τ = 0) becomes 0 and
    goes negative: a rational, None (never, or only by touching), or "unknown" (an irrational
    root, or a degree above 2)."""
    while len(cs) > 1 and cs[-1] == 0:
        cs = cs[:-1]
    if len(cs) == 1:
        return None
    if len(cs) == 2:
        c0, c1 = cs
        return -c0 / c1 if c1 < 0 and -c0 / c1 > 0 else None
    if len(cs) == 3:
        c0, c1, c2 = cs
        disc = c1 * c1 - 4 * c2 * c0
        if disc < 0:
            return None
        r = _rational_sqrt(disc)
        if r is None:
            return "unknown"
        roots = sorted(x for x in ((-c1 - r) / (2 * c2), (-c1 + r) / (2 * c2)) if x > 0)
        for x in roots:
            # it must go negative there: the derivative at x is negative, or x is a double
            # root (a touch, no crossing)
            if c1 + 2 * c2 * x < 0:
                return x
        return None
    return "unknown"


def slack(atom: Cmp) -> object | None:
    """``b - a`` for ``a <= b``, ``a - b`` for ``a >= b`` (>= 0 where the atom holds)."""
    if atom.op == "<=":
        return Minus(atom.right, atom.left)
    if atom.op == ">=":
        return Minus(atom.left, atom.right)
    return None


def flow_until_boundary(ode: ODE, state: dict[str, Fraction], clock: str, bound,
                        plant: list[Formula]) -> dict[str, Fraction] | None:
    """Evolve from ``state`` exactly until the first controlled atom reaches its boundary or
    the clock its bound; the exact end state, or None (not polynomial, an irrational or
    unknown crossing, or a domain not certain along the way)."""
    from dl.arith.exact import NotEvaluable, eval_term
    from dl.sim.ode_enclosure import StepFailed, integrate
    flow = polynomial_flow(ode, state)
    if flow is None:
        return None
    try:
        stop = eval_term(bound, state) - state[clock]
    except (NotEvaluable, KeyError):
        return None
    if stop <= 0:
        return None
    consts = {n: Number(v) for n, v in state.items() if n not in set(ode.variables)}
    for atom in plant:
        g = slack(atom) if isinstance(atom, Cmp) else None
        if g is None:
            continue
        try:
            cs = _coefficients(poly.substitute(poly.from_term(substitute(g, consts)), flow))
        except (poly.NotPolynomial, RecursionError):
            return None
        if cs is None:
            return None
        when = first_crossing(cs)
        if when == "unknown":
            return None
        if when is not None and when < stop:
            stop = when
    # the domain on the whole segment [0, stop]: exactly, from the solution, when every atom's
    # slack is of degree <= 2 in the time; else by validated enclosures
    if all(_holds_on(atom, consts, flow, stop) for atom in conjuncts(ode.domain)):
        end = {n: v for n, v in state.items()}
        for x, p in flow.items():
            end[x] = _at(p, stop)
        return end
    box = {n: Interval(v) for n, v in state.items()}

    def on_step(seg, t) -> bool:
        if holds(ode.domain, seg.hull) is not True or holds(ode.domain, seg.end) is not True:
            raise _NotCertain()
        return False
    try:
        end, t, exact = integrate(ode, box, stop, on_step=on_step)
    except (_NotCertain, StepFailed, Uncertain, ZeroDivisionError):
        return None
    if not exact or t != stop or not all(v.is_point for v in end.values()):
        return None
    return {n: v.lo for n, v in end.items()}


def holds_for_a_while(ode: ODE, state: dict[str, Fraction], atoms) -> bool:
    """Does every atom hold on some interval [0, ε], ε > 0, of the exact solution from
    ``state``?  Read from the solution's polynomial (so it needs one): the slack's first
    non-zero coefficient is positive, or the slack is 0 along the whole solution.  None of the
    atoms may be an equation unless its two sides stay equal along the solution."""
    flow = polynomial_flow(ode, state)
    if flow is None:
        return False
    consts = {n: Number(v) for n, v in state.items() if n not in set(ode.variables)}
    for atom in atoms:
        if not isinstance(atom, Cmp):
            return False
        diff = Minus(atom.left, atom.right) if atom.op in ("=", "!=", ">=", ">") \
            else Minus(atom.right, atom.left)
        try:
            cs = _coefficients(poly.substitute(poly.from_term(substitute(diff, consts)), flow))
        except (poly.NotPolynomial, RecursionError):
            return False
        if cs is None:
            return False
        first = next((c for c in cs if c != 0), Fraction(0))
        if atom.op == "=":
            ok = first == 0
        elif atom.op in ("!=", "<", ">"):
            # a strict atom must hold at the state itself (then near it, by continuity)
            ok = cs[0] != 0 if atom.op == "!=" else cs[0] > 0
        else:
            ok = first >= 0
        if not ok:
            return False
    return True


def _at(p: dict, tau: Fraction) -> Fraction:
    cs = _coefficients(p)
    return sum((c * tau ** i for i, c in enumerate(cs)), Fraction(0))


def _holds_on(atom, consts, flow, stop: Fraction) -> bool:
    """Does ``atom`` hold at every time of [0, stop] along the polynomial solution?  Exact for
    a slack of degree <= 2 (its least value is at an end or at the vertex); False otherwise
    (the caller then asks the validated enclosure)."""
    if not isinstance(atom, Cmp) or atom.op not in ("<=", ">=", "<", ">"):
        return False
    diff = Minus(atom.right, atom.left) if atom.op in ("<=", "<") else Minus(atom.left, atom.right)
    try:
        cs = _coefficients(poly.substitute(poly.from_term(substitute(diff, consts)), flow))
    except (poly.NotPolynomial, RecursionError):
        return False
    if cs is None or len(cs) > 3:
        return False
    cs = cs + [Fraction(0)] * (3 - len(cs))
    c0, c1, c2 = cs
    points = [Fraction(0), stop]
    if c2 != 0:
        v = -c1 / (2 * c2)
        if 0 < v < stop:
            points.append(v)
    least = min(c0 + c1 * x + c2 * x * x for x in points)
    return least > 0 if atom.op in ("<", ">") else least >= 0


class _NotCertain(Exception):
    pass


def fixed(state: dict[str, Fraction], names) -> Formula:
    """``x1 = v1 & ...``: the current exact state as a precondition."""
    from dl.vacuity.checks import conj_of
    return conj_of([Cmp("=", Var(n), Number(state[n])) for n in names if n in state])


def standing(ode: ODE, env_vars) -> list[Formula]:
    """Every environment ODE variable's right-hand side is 0: the environment stands still."""
    return [Cmp("=", rhs, Number(0)) for x, rhs in ode.equations if x in env_vars]


__all__ = ["holds_for_a_while", "polynomial_flow", "first_crossing", "flow_until_boundary",
           "fixed", "standing"]
