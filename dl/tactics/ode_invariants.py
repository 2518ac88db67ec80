"""Invariant generation for ODEs without Mathematica: polynomial first integrals and
Darboux polynomials (below).

A first integral of ``x' = f(x)`` is a polynomial ``p`` whose Lie derivative vanishes
identically, so ``p(x) = p(x_0)`` holds all along the flow (the energy of the bouncing ball,
``v^2 + 2*g*h``).  We look for one with a polynomial template: ``p = Σ c_m · m`` over the
monomials ``m`` of the ODE's variables up to a small degree, with unknown coefficients
``c_m``; ``L_f(p) ≡ 0`` is linear in the ``c_m`` (the ODE's parameters stay symbols), and
sympy's linear algebra gives its solution space.  Each basis vector is one candidate.

Nothing here is believed: a candidate becomes a differential cut that the kernel proves by dI
(its derivative condition is the identity ``L_f(p) = 0``, checked by the oracle).  The search
is bounded by :data:`MAX_DEGREE` and :data:`MAX_INTEGRALS`.
"""
from __future__ import annotations

from itertools import combinations_with_replacement

import sympy

from dl.arith import sympy_bridge
from dl.syntax import ODE, Term

MAX_DEGREE = 2
MAX_INTEGRALS = 3
#: ODEs with more variables than this are not searched (the template grows quadratically)
MAX_VARIABLES = 5


def _polynomial_field(ode: ODE, max_variables: int, parameters: bool = True):
    """``(xs, rhs)``: the ODE's variables as sympy symbols and its right-hand sides expanded,
    by variable name — if it has 1 to ``max_variables`` variables and every right-hand side is
    a polynomial in them (other variables allowed as coefficients only if ``parameters``);
    else None.  The shared precondition of every search below."""
    names = list(ode.variables)
    if not names or len(names) > max_variables:
        return None
    xs = [sympy.Symbol(x, real=True) for x in names]
    try:
        rhs = {x: sympy.expand(sympy_bridge.to_sympy(t)) for x, t in ode.equations}
    except sympy_bridge.NotPolynomial:
        return None
    for e in rhs.values():
        if not e.is_polynomial(*xs) or e.has(sympy.Function) or \
                (not parameters and e.free_symbols - set(xs)):
            return None
    return xs, rhs


def first_integrals(ode: ODE, max_degree: int = MAX_DEGREE,
                    limit: int = MAX_INTEGRALS) -> list[Term]:
    """Polynomial first integrals of ``ode`` up to ``max_degree`` (at most ``limit``), each
    non-constant, as dL terms; ``[]`` if the right-hand sides are not polynomial."""
    field = _polynomial_field(ode, MAX_VARIABLES)
    if field is None:
        return []
    xs, rhs = field
    monomials = [sympy.Mul(*c) for d in range(1, max_degree + 1)
                 for c in combinations_with_replacement(xs, d)]
    cs = sympy.symbols(f"c0:{len(monomials)}")
    p = sum(c * m for c, m in zip(cs, monomials))
    lie = sympy.expand(sum(sympy.diff(p, x) * rhs[x.name] for x in xs))
    if lie == 0:
        return []
    equations = sympy.Poly(lie, *xs).coeffs()
    try:
        solution = sympy.linsolve(equations, cs)
    except (ValueError, TypeError, NotImplementedError):
        return []
    out: list[Term] = []
    for q in _basis_polynomials(solution, cs, monomials):
        if q == 0 or not (q.free_symbols & set(xs)):
            continue
        try:
            out.append(sympy_bridge.from_sympy(q))
        except sympy_bridge.NotPolynomial:
            continue
        if len(out) >= limit:
            return out
    return out


def _basis_polynomials(solution, cs, monomials):
    """The polynomials Σ cᵢ·mᵢ of a basis of the solution space of a linear system in the
    coefficients ``cs`` (one per free coefficient, set to 1 and the others to 0), each with its
    parameters' denominators cleared."""
    for sol in solution:
        free = sorted(set().union(*(sympy.sympify(v).free_symbols for v in sol)) & set(cs),
                      key=str)
        for k in free:
            vec = [sympy.sympify(v).subs({f: (1 if f == k else 0) for f in free}) for v in sol]
            q = sympy.expand(sum(v * m for v, m in zip(vec, monomials)))
            yield sympy.expand(q * sympy.denom(sympy.together(q)))


# ───────────────────────────── Darboux polynomials ─────────────────────────────
#
# A Darboux polynomial of x' = f(x) is a p with  L_f(p) = λ·p  for a cofactor λ; then p = 0,
# p > 0 and p ≥ 0 (and their negations' counterparts) are invariant — the kernel's dbx rule.
# For a constant cofactor λ the condition is *linear* in the template's coefficients, so for
# each candidate λ sympy's linear algebra gives every such p.  The candidates for λ are the
# eigenvalues of the ODE's linear part (a linear p = w·x with w A = λ w is a left eigenvector)
# and their pairwise sums (products of two linear ones); only rational ones are tried.

MAX_DARBOUX = 4


def darboux_polynomials(ode: ODE, max_degree: int = MAX_DEGREE,
                        limit: int = MAX_DARBOUX) -> list[tuple[Term, Term]]:
    """Polynomials p (degree ≥ 1, up to ``max_degree``) with ``p' = λ·p`` for a rational
    constant λ ≠ 0, as ``(p, λ)`` dL terms (at most ``limit``); ``[]`` when the right-hand
    sides are not polynomial with numeric coefficients."""
    # parameters would make λ symbolic: not searched
    field = _polynomial_field(ode, MAX_VARIABLES - 1, parameters=False)
    if field is None:
        return []
    xs, rhs = field
    jac = sympy.Matrix([[sympy.diff(rhs[x.name], y).subs({z: 0 for z in xs}) for y in xs]
                        for x in xs])
    try:
        eig = [e for e in jac.eigenvals() if e.is_rational]
    except (ValueError, NotImplementedError, TypeError):
        return []
    lambdas: list = []
    for e in eig + [a + b for i, a in enumerate(eig) for b in eig[i:]]:
        if e != 0 and e not in lambdas:
            lambdas.append(e)
    monomials = [sympy.Integer(1)] + [sympy.Mul(*c) for d in range(1, max_degree + 1)
                                      for c in combinations_with_replacement(xs, d)]
    cs = sympy.symbols(f"c0:{len(monomials)}")
    p = sum(c * m for c, m in zip(cs, monomials))
    lie = sympy.expand(sum(sympy.diff(p, x) * rhs[x.name] for x in xs))
    out: list[tuple[Term, Term]] = []
    seen: set = set()
    for lam in lambdas:
        equations = sympy.Poly(sympy.expand(lie - lam * p), *xs).coeffs()
        try:
            solution = sympy.linsolve(equations, cs)
        except (ValueError, TypeError, NotImplementedError):
            continue
        for q in _basis_polynomials(solution, cs, monomials):
            if q == 0 or not (q.free_symbols & set(xs)) or any(
                    sympy.rem(q, r, *xs) == 0 for r in seen):
                continue                    # (a power or multiple of one found already)
            seen.add(q)
            try:
                out.append((sympy_bridge.from_sympy(q), sympy_bridge.from_sympy(lam)))
            except sympy_bridge.NotPolynomial:
                continue
            if len(out) >= limit:
                return out
    return out


# ───────────────────────────── quadratic Lyapunov functions ─────────────────────────────
#
# For a linear ODE x' = A x, a quadratic form V = xᵀ P x with  Aᵀ P + P A = -I  has the Lie
# derivative  V' = -|x|²  ≤ 0, so  V(x) ≤ V(x₀)  is a differential invariant (dI proves it
# from V(x₀) = V(x) at the start; P need not even be positive definite).  The Lyapunov
# equation is linear in P's entries: sympy's linear algebra solves it exactly.

def lyapunov_function(ode: ODE) -> Term | None:
    """V for a homogeneous linear ODE with rational coefficients (V' = -Σ x² ≤ 0), or None."""
    field = _polynomial_field(ode, MAX_VARIABLES - 1, parameters=False)
    if field is None:
        return None
    xs, rhs = field
    n = len(xs)
    a = sympy.zeros(n, n)
    for i, x in enumerate(xs):
        e = rhs[x.name]
        if sympy.Poly(e, *xs).total_degree() > 1 or e.subs({z: 0 for z in xs}) != 0:
            return None                   # not x' = A x with numbers
        for j, y in enumerate(xs):
            a[i, j] = sympy.diff(e, y)
    if a.is_zero_matrix:
        return None
    ps = sympy.symbols(f"p0:{n * n}")
    p = sympy.Matrix(n, n, lambda i, j: ps[min(i, j) * n + max(i, j)])   # symmetric
    eqs = list(a.T * p + p * a + sympy.eye(n))
    try:
        sol = sympy.solve(eqs, sorted(set(p), key=str), dict=True)
    except (ValueError, NotImplementedError, TypeError):
        return None
    if len(sol) != 1:
        return None
    pm = p.subs(sol[0])
    if pm.free_symbols:
        return None
    x = sympy.Matrix(xs)
    v = sympy.expand((x.T * pm * x)[0, 0])
    v = sympy.expand(v * sympy.denom(sympy.together(v)))   # positive multiple: same invariant
    try:
        return sympy_bridge.from_sympy(v)
    except sympy_bridge.NotPolynomial:
        return None
