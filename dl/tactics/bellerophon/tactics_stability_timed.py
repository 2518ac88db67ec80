"""``stabilityTimeMLF``: stability of time-dependent switching (dwell times), over our kernel.

The system is KeYmaera X's "timed" switched system: a mode variable u and a clock t
(``t'=1`` in every mode, reset by ``t:=0`` when the mode changes), mode i's ODE tested by
``?u=M_i``, a maximum dwell time ``t <= D_i`` in its domain, and switches out of mode i
guarded by ``?t >= τ_i`` (a minimum dwell time).  The tactic's second argument gives, for each
V_i, a rate λ_i with ``V_i' ≤ −λ_i·V_i`` (as ``λ_i>0`` or ``λ_i<=0``).

Where KeYmaera X multiplies by a Taylor expansion of e^(λt), so do we, with a polynomial g_i
for which ``V_i·g_i(t)`` cannot grow along mode i while ``t ≥ 0``:

* λ > 0 (V_i decays): ``g = Σ_{k≤n} (λt)^k/k!`` (g' = λ·(g minus its last term) ≤ λg);
* λ = −k ≤ 0 (V_i may grow, only for t ≤ D_i): ``g = (1 − k·t/n)^n`` with n > k·D_i
  (g' = −k(1 − kt/n)^(n−1) ≤ −k·g while 1 − kt/n > 0).

The invariant is ``⋀_i (u=M_i → V_i·g_i(t) < κ_i·ε²) ∧ ⋀_{growing i} (u=M_i → t ≤ D_i) ∧
t ≥ 0 ∧ |x|² < ε²``, with levels κ_i solving ``κ_j ≥ μ_ij·κ_i / h_i`` (μ_ij bounds V_j/V_i,
h_i is g_i at the dwell time where mode i may be left: g_i(τ_i) or g_i(D_i)) and
``κ_i ≤ a_i·min g_i`` (so V_i·g_i < κ_i·ε² gives |x|² < ε²); δ = r·ε with ``b_i·r² ≤ κ_i``.
All the numbers are exact rationals found here and trusted nowhere: each step is a kernel
rule and each arithmetic question z3's (the ODE of mode i by dC(t ≥ 0), dI, then
dI of ``t ≥ 0 ∧ V_i·g_i(t) < κ_i·ε²``, then dW).
"""
from __future__ import annotations

from fractions import Fraction
from math import factorial

from dl.syntax import (
    And, Cmp, Compose, Choice, Divide, Imply, Loop, Minus, Number, ODE, Plus, Power, Test, Times,
    Var,
)
from dl.tactics.core import TacticFailed


def _num(x) -> Number:
    return Number(Fraction(x))


def _clock(odes: list[ODE], exclude=()) -> str:
    common = None
    for o in odes:
        ones = {x for x, t in o.equations if t == _num(1) and x not in exclude}
        common = ones if common is None else common & ones
    if not common or len(common) != 1:
        raise TacticFailed("time-dependent switching needs one clock t'=1 in every mode, "
                           f"found {sorted(common or [])}")
    return next(iter(common))


def _conjuncts(f):
    if isinstance(f, And):
        return _conjuncts(f.left) + _conjuncts(f.right)
    return [f]


def _constant(e) -> Fraction | None:
    """The value of a term built from numbers by −, +, ·, / (None for anything else)."""
    from dl.syntax import Divide, Neg
    if isinstance(e, Number):
        return e.value
    if isinstance(e, Neg):
        v = _constant(e.arg)
        return None if v is None else -v
    if isinstance(e, (Plus, Minus, Times, Divide)):
        a, b = _constant(e.left), _constant(e.right)
        if a is None or b is None or (isinstance(e, Divide) and b == 0):
            return None
        return {Plus: a + b, Minus: a - b, Times: a * b}.get(type(e)) if not isinstance(e, Divide) \
            else a / b
    return None


def _max_dwell(o: ODE, t: str) -> Fraction | None:
    ds = [_constant(c.right) for c in _conjuncts(o.domain)
          if isinstance(c, Cmp) and c.op == "<=" and c.left == Var(t)]
    ds = [d for d in ds if d is not None]
    return min(ds) if ds else None


def _min_dwell(body, cond, t: str) -> Fraction:
    """The least τ of the tests ``?t>=τ`` (``?true``: 0) in the switching branch ``?cond; …``
    (0 when there is none: the most cautious reading)."""
    found: list[Fraction] = []

    def tests(p):
        if isinstance(p, Test):
            c = p.cond
            if isinstance(c, Cmp) and c.op == ">=" and c.left == Var(t) \
                    and _constant(c.right) is not None:
                found.append(_constant(c.right))
            else:
                found.append(Fraction(0))
        elif isinstance(p, (Compose,)):
            tests(p.first)
            tests(p.second)
        elif isinstance(p, Choice):
            tests(p.left)
            tests(p.right)

    def walk(p):
        if isinstance(p, Compose):
            if isinstance(p.first, Test) and p.first.cond == cond and not isinstance(p.second, ODE):
                tests(p.second)
            walk(p.first)
            walk(p.second)
        elif isinstance(p, Choice):
            walk(p.left)
            walk(p.right)
        elif isinstance(p, Loop):
            walk(p.body)
    walk(body)
    return min(found) if found else Fraction(0)


class _Factor:
    """g(t) for one mode: a term and its exact values."""

    def __init__(self, lam: Fraction, n: int, dwell: Fraction | None, t: str):
        self.lam, self.n, self.dwell = lam, n, dwell
        tv = Var(t)
        if lam > 0:
            term = _num(1)
            for k in range(1, n + 1):
                term = Plus(term, Times(_num(lam ** k / factorial(k)), Power(tv, _num(k))))
            self.term = term
        elif lam == 0:
            self.term = _num(1)
        else:
            self.term = Power(Minus(_num(1), Times(_num(-lam / n), tv)), _num(n))

    def at(self, t: Fraction) -> Fraction:
        if self.lam > 0:
            return sum((self.lam * t) ** k / factorial(k) for k in range(self.n + 1))
        if self.lam == 0:
            return Fraction(1)
        return (1 - (-self.lam / self.n) * t) ** self.n


def _ratio_bound(vi, vj, xs) -> Fraction:
    """A rational μ ≥ max V_j/V_i (V_i positive definite quadratic forms)."""
    import numpy as np
    mi, mj = _matrix(vi, xs), _matrix(vj, xs)
    mu = float(max(np.linalg.eigvals(np.linalg.solve(mi, mj)).real))
    return Fraction(mu * 1.01 + 1e-9).limit_denominator(10 ** 6)


def _matrix(v, xs):
    import numpy as np

    from dl.arith.sympy_bridge import sympy, to_sympy
    e = sympy.expand(to_sympy(v))
    syms = [sympy.Symbol(x, real=True) for x in xs]
    return np.array([[float(e.diff(a).diff(b)) / 2 for b in syms] for a in syms])


class _Plan:
    """What the dwell-time analysis found: the clock, each mode's test, maximum dwell time,
    factor g_i and level C_i (C_j ≥ μ_ij·C_i/h_i), the least of g_i, and the slack rate σ."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def timed_levels(loop_, odes, lyaps, rates, xs, exclude=(), slack=Fraction(0)) -> _Plan:
    """With ``slack`` θ > 0 each factor uses a rate θ-worse than the claimed one (λ(1−θ) for a
    decaying mode, λ(1+θ)−θ otherwise), so that V_i·g_i(t) decays at the rate σ > 0."""
    t = _clock(odes, exclude)
    from dl.tactics.bellerophon.tactics_stability import _mode_conditions
    conds = _mode_conditions(loop_.body, odes)
    for i, c in enumerate(conds):
        if not (isinstance(c, Cmp) and c.op == "=" and isinstance(c.left, Var)
                and isinstance(c.right, Number)):
            raise TacticFailed(f"mode {i + 1}'s ODE is not tested as ?u=M (time-dependent "
                               f"switching): {c}")
    m = len(odes)
    dwell = [_max_dwell(o, t) for o in odes]
    tau = [_min_dwell(loop_.body, c, t) for c in conds]
    used = [lam * (1 - slack) if lam > 0 else lam * (1 + slack) - slack for lam in rates]
    for i in range(m):
        if used[i] < 0 and dwell[i] is None:
            raise TacticFailed(f"mode {i + 1} may grow V (rate {rates[i]}) but has no maximum "
                               f"dwell time {t} <= D in its domain")
    mu = [[_ratio_bound(lyaps[i], lyaps[j], xs) if i != j else Fraction(1) for j in range(m)]
          for i in range(m)]
    for n in range(1, 9):
        factors = []
        for i in range(m):
            ni = n
            if used[i] < 0:
                ni = max(n, int(-used[i] * dwell[i]) + 1)
            factors.append(_Factor(used[i], ni, dwell[i], t))
        h = [f.at(tau[i]) if f.lam >= 0 else f.at(dwell[i]) for i, f in enumerate(factors)]
        gmin = [Fraction(1) if f.lam >= 0 else f.at(dwell[i]) for i, f in enumerate(factors)]
        if any(x <= 0 for x in h + gmin):
            continue
        levels = _levels(mu, h)
        if levels is not None:
            break
    else:
        raise TacticFailed("no degree of the Taylor factors up to 8 makes the dwell times "
                           "suffice")
    sigma = min(rates[i] - used[i] for i in range(m))
    return _Plan(t=t, conds=conds, dwell=dwell, used=used, factors=factors, levels=levels,
                 gmin=gmin, sigma=sigma)


def timed_design(loop_, odes, lyaps, rates, bounds, xs, norm, eps):
    """(r, J, cuts, clock): δ = r·ε, the loop invariant J and each mode's differential cut."""
    plan = timed_levels(loop_, odes, lyaps, rates, xs)
    t, conds, dwell, factors, levels, gmin = (plan.t, plan.conds, plan.dwell, plan.factors,
                                              plan.levels, plan.gmin)
    m = len(odes)
    scale = min(bounds[i][0] * gmin[i] / levels[i] for i in range(m))
    exact = scale
    scale = Fraction(float(scale) * 0.99).limit_denominator(10 ** 6)
    if not 0 < scale <= exact:
        scale = exact
    kappa = [scale * c for c in levels]
    q = min(kappa[i] / bounds[i][1] for i in range(m))
    r = Fraction(min(1.0, float(q) ** 0.5) * 0.99).limit_denominator(10 ** 4)
    while r * r > q or r > 1:
        r /= 2
    e2 = Power(Var(eps), _num(2))
    tv = Var(t)
    cuts = [And(Cmp(">=", tv, _num(0)),
                Cmp("<", Times(lyaps[i], factors[i].term), Times(_num(kappa[i]), e2)))
            for i in range(m)]
    parts = [Imply(conds[i], cuts[i].right) for i in range(m)]
    parts += [Imply(conds[i], Cmp("<=", tv, _num(dwell[i]))) for i in range(m)
              if plan.used[i] < 0]
    inv = And(Cmp(">=", tv, _num(0)), Cmp("<", norm, e2))
    for q_ in reversed(parts):
        inv = And(q_, inv)
    return r, inv, cuts, t


def _levels(mu, h) -> list[Fraction] | None:
    """Levels C_i > 0 with C_j ≥ μ_ij·C_i/h_i for all i ≠ j (None when a cycle forbids it)."""
    m = len(h)
    c = [Fraction(1)] * m
    for _ in range(m + 1):
        changed = False
        for i in range(m):
            for j in range(m):
                if i != j:
                    need = mu[i][j] * c[i] / h[i]
                    if c[j] < need:
                        c[j] = Fraction(float(need) * (1 + 1e-6)).limit_denominator(10 ** 6)
                        if c[j] < need:
                            c[j] = need
                        changed = True
        if not changed:
            return c
    return None


def timed_mode_proof(steps, t: str):
    """Γ ⊢ [x'=f&Q](t ≥ 0 ∧ V_i·g_i(t) < κ_i·ε²): dC(t ≥ 0) by dI, then dI on the
    conjunction with t ≥ 0 in the domain."""
    s = steps.s

    def run(show: int, p: int, i: int, what: str) -> None:
        cut = steps.below[i]
        first, second = s.apply(show, "dC", p, Cmp(">=", Var(t), _num(0)))
        a, b = s.apply(first, "dI", p)
        steps.qe(a, f"{what}: {t} >= 0 at the start of mode {i + 1}")
        steps.qe(b, f"{what}: {t} >= 0 along mode {i + 1}")
        a, b = s.apply(second, "dI", p)
        steps.qe(a, f"{what}: {cut.right} at the start of mode {i + 1}")
        steps.qe(b, f"{what}: {cut.right} is no differential invariant of mode {i + 1} (the "
                    f"rate or the Lyapunov function is wrong)")
    return run



def timed_attractivity(loop_, odes, lyaps, rates, bounds, xs, norm, eps, delta, clock):
    """(T, J, cuts, mode proof) for ``attractivityTimeMLF``.  With a slack θ in the rates,
    ``W_i = V_i·g_i(t)/C_i`` decays at the rate σ along every mode and does not grow at a
    switch; with ``L = s·ε²`` (W_i < L gives |x|² < ε²), the start bound ``B·δ²`` and
    ``μ = σ·L``, the invariant is ``⋀_i (u=M_i → (W_i ≥ L → W_i < B·δ² − μ·t_)) ∧ … ∧
    (t_ ≥ T → |x|² < ε²)`` with ``T = B·δ²/μ``; each mode's cut by DCC as for
    ``attractivityStateMLF``."""
    reasons = []
    for theta in (Fraction(1, 2), Fraction(1, 4), Fraction(1, 10), Fraction(1, 20)):
        try:
            plan = timed_levels(loop_, odes, lyaps, rates, xs, exclude={clock}, slack=theta)
            break
        except TacticFailed as exc:
            reasons.append(str(exc))
    else:
        raise TacticFailed(reasons[-1])
    m = len(odes)
    t, conds, factors, c = plan.t, plan.conds, plan.factors, plan.levels
    s_exact = min(bounds[i][0] * plan.gmin[i] / c[i] for i in range(m))
    s_ = Fraction(float(s_exact) * 0.99).limit_denominator(10 ** 6)
    if not 0 < s_ <= s_exact:
        s_ = s_exact
    b_exact = max(bounds[i][1] / c[i] for i in range(m))
    b_ = Fraction(float(b_exact) * 1.01).limit_denominator(10 ** 6)
    if b_ < b_exact:
        b_ = b_exact
    sigma = plan.sigma
    e2, d2 = Power(Var(eps), _num(2)), Power(Var(delta), _num(2))
    tv, clk = Var(t), Var(clock)
    t_witness = Times(_num(b_ / (sigma * s_)), Divide(d2, e2))
    weighted = [Times(lyaps[i], factors[i].term) for i in range(m)]
    high = [Cmp(">=", weighted[i], Times(_num(c[i] * s_), e2)) for i in range(m)]
    falling = [Cmp("<", weighted[i], Times(_num(c[i]), Minus(Times(_num(b_), d2),
                                                            Times(Times(_num(sigma * s_), e2),
                                                                  clk))))
               for i in range(m)]
    below = [Cmp("<", weighted[i], Times(_num(c[i] * s_), e2)) for i in range(m)]
    cuts = [And(Cmp(">=", tv, _num(0)), Imply(high[i], falling[i])) for i in range(m)]
    parts = [Imply(conds[i], cuts[i].right) for i in range(m)]
    parts += [Imply(conds[i], Cmp("<=", tv, _num(plan.dwell[i]))) for i in range(m)
              if plan.used[i] < 0]
    inv = And(Cmp(">=", tv, _num(0)),
              Imply(Cmp(">=", clk, t_witness), Cmp("<", norm, e2)))
    for q_ in reversed(parts):
        inv = And(q_, inv)

    def mode_proof_of(steps):
        s = steps.s

        def run(show: int, p: int, i: int, what: str) -> None:
            first, second = s.apply(show, "dC", p, Cmp(">=", tv, _num(0)))
            a, b = s.apply(first, "dI", p)
            steps.qe(a, f"{what}: {t} >= 0 at the start of mode {i + 1}")
            steps.qe(b, f"{what}: {t} >= 0 along mode {i + 1}")
            (h,) = s.apply(second, "box_and", p)
            nonneg, cond = s.apply(h, "andR", p)
            (w,) = s.apply(nonneg, "dW", p)
            steps.qe(w, f"{what}: {t} >= 0")
            (h,) = s.apply(cond, "DCC", p)
            stay, low = s.apply(h, "andR", p)
            a, b = s.apply(stay, "dI", p)
            steps.qe(a, f"{what}: {cuts[i].right} at the start of mode {i + 1}")
            steps.qe(b, f"{what}: {weighted[i]} does not decrease at the rate needed in mode "
                        f"{i + 1} (the rate or the Lyapunov function is wrong)")
            (k,) = s.apply(low, "godel", p)
            r = len(s.sequent(k).succ)
            (k,) = s.apply(k, "implyR", r)
            m1, m2 = s.apply(k, "monotone", r, below[i])
            a, b = s.apply(m1, "dI", r)
            steps.qe(a, f"{what}: {below[i]} at the start of mode {i + 1}")
            steps.qe(b, f"{what}: {below[i]} is no differential invariant of mode {i + 1}")
            steps.qe(m2, f"{what}: {below[i]}")
        return run
    return t_witness, inv, cuts, mode_proof_of
