"""KeYmaera X's stability tactics for switched systems, as ordinary kernel proofs.

``stabilityCLF("V")`` (one common Lyapunov function) and ``stabilityStateMLF("V1::…::Vn::nil")``
(one Lyapunov function per mode, in the program's order of its ODEs) prove Lyapunov stability
of a switched system in KeYmaera X's specification shape::

    ∀ε (ε>0 → ∃δ (δ>0 ∧ ∀x1…∀xn (|x|² < δ² → [α] |x|² < ε²)))

where ``|x|²`` is ``x1^2+…+xn^2`` and α is ``{modes}*`` (state-dependent switching: each mode
an ODE with its domain Q_i) or ``pre; {switch; modes}*`` (guarded switching: a mode variable
set by ``pre``, tested as ``?u=M_i`` before mode i's ODE).

KeYmaera X (``SwitchedSystems.scala``) cuts in ``∃w>0 ∀x (|x|²=ε² → V ≥ w)`` and
``∃δ (0<δ<ε ∧ ∀x (|x|²<δ² → V < w))`` and leaves both to QE, then uses the invariant
``V<w ∧ |x|²<ε²`` with a differential cut by closure (``dCClosure``).  Quantifier alternation
is out of z3's reach and we have no closure rule, so we take a witness that is a term in ε:
for quadratic forms V_i, rational bounds ``a_i|x|² ≤ V_i ≤ b_i|x|²`` (from the eigenvalues,
computed here and trusted nowhere: every consequence is a kernel goal z3 closes), the level
``c = a·ε²`` with ``a ≤ min a_i``, and ``δ = r·ε`` with ``r ≤ 1``, ``r² ≤ a / max b_i``.  The
proof, every step a kernel rule:

* ∀R, →R, ∃R with δ := r·ε, ∧R (``r·ε > 0`` by QE), ∀R for each x_i, →R;
* the loop invariant ``J ≡ ⋀_i (P_i → V_i < c) ∧ |x|² < ε²`` where P_i is mode i's domain
  (state-dependent) or its test ``u = M_i`` (guarded); for a common V, ``V < c ∧ |x|² < ε²``;
  with a ``pre`` program first ``M[]`` to ``[pre]J``;
* the loop body taken apart by ``[;]``, ``[++]``/∧R, ``[?]``/→R, ``[:=]``, and each ODE of
  mode i by dC(``V_i < c``) — proved by dI (``V_i' ≤ 0`` on Q_i, and V_i < c at the start from
  J) — then dW, from which QE proves the postcondition: J itself, whose other conjuncts need
  ``V_j ≤ V_i`` where the modes meet and ``a_i|x|² ≤ V_i``.

Where a step does not go through (V not a positive definite quadratic form, a V that grows
along its mode, Lyapunov functions that disagree where modes meet, a program of another
shape), the tactic fails with the step and its reason; nothing here is trusted.
``attractivityCLF``/``attractivityStateMLF`` prove ``∀ε>0 ∀δ>0 ∃T≥0 ∀x (|x|²<δ² →
[t:=0; α](t≥T → |x|²<ε²))`` the same way, with a decrease rate ``V_i' ≤ −λ|x|²`` (from the
eigenvalues of −V_i', or the least of −V_i'/|x|² sampled on the unit sphere inside the mode's
domain) and DCC: see :func:`prove_attractivity`.  Box rules only, no liveness rule.
``stabilityTimeMLF`` and ``attractivityTimeMLF`` (dwell-time switching):
:mod:`.tactics_stability_timed` (for attractivity the claimed rates are used with a slack, so
that the weighted ``V_i·g_i(t)`` decays at a uniform rate; KeYmaera X's third argument, its
own decay rate, is not needed and is ignored).
"""
from __future__ import annotations

from fractions import Fraction
from typing import TYPE_CHECKING

from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Divide, Exists, Forall, Imply, Loop,
    Minus, Not, Number, ODE, Plus, Power, Term, Test, TrueF, Times, Var,
)
from dl.tactics.bellerophon.syntax import Call, StrArg
from dl.tactics.core import TacticFailed

if TYPE_CHECKING:
    from dl.tactics.bellerophon.interpreter import Interpreter


class StabilityTactics:
    """The tactics of this module (mixed into the interpreter)."""

    def t_stability(self: "Interpreter", node: Call, g: int) -> list[int]:
        other, _ = self.split_args(node)
        rates = None
        if node.name.endswith("TimeMLF"):
            if node.name == "attractivityTimeMLF" and len(other) == 3:
                other = other[:2]       # KeYmaera X's decay-rate argument: we find our own
            if len(other) != 2 or not all(isinstance(a, StrArg) for a in other):
                raise TacticFailed(f'{node.name} takes "V1::…::nil", "λ1>0::…::nil" and a '
                                   'position')
            rates = _rates(other[1])
            other = other[:1]
        if len(other) != 1 or not isinstance(other[0], StrArg):
            raise TacticFailed(f'{node.name} takes one quoted list "V1::…::nil" and a position')
        arg = other[0]
        texts = [t.strip() for t in arg.text.split("::")]
        if node.name.endswith("CLF"):
            if len(texts) != 1:
                raise TacticFailed(f"{node.name} takes one Lyapunov function")
        else:
            if not texts or texts[-1] != "nil" or len(texts) < 2:
                raise TacticFailed(f'{node.name} takes a list "V1::…::Vn::nil"')
            texts = texts[:-1]
        lyaps = [self.term(StrArg(t, arg.line, arg.col), g) for t in texts]
        common = node.name in ("stabilityCLF", "attractivityCLF")
        prove = prove_attractivity if node.name.startswith("attractivity") else prove_stability

        def run(p):
            before = set(self.s.goals())
            if rates is not None:
                prove(self, g, p, lyaps, False, rates)
            else:
                prove(self, g, p, lyaps, common)
            left = self.descendants(before)
            if left:        # every step closes what it opens; say so if one did not
                raise TacticFailed(f"{node.name} left {len(left)} goal(s) open")
            return []
        return self.at_some(node, g, run, "R")


def _rates(arg: StrArg) -> list[Fraction]:
    """``"λ1>0::λ2<=0::nil"``: the rates λ_i (numbers) of ``V_i' ≤ −λ_i·V_i``."""
    from dl.parse import ParseError, parse_formula
    texts = [t.strip() for t in arg.text.split("::")]
    if not texts or texts[-1] != "nil":
        raise TacticFailed(f'the rates {arg} are no list "λ1>0::…::nil"')
    out = []
    for t in texts[:-1]:
        try:
            f = parse_formula(t)
        except ParseError as exc:
            raise TacticFailed(f"the rate {t}: {exc.message}") from None
        ok = isinstance(f, Cmp) and f.right == Number(Fraction(0)) and (
            (f.op == ">" and _number(f.left) is not None and _number(f.left) > 0)
            or (f.op == "<=" and _number(f.left) is not None and _number(f.left) <= 0))
        if not ok:
            raise TacticFailed(f"the rate {t} is not a number λ with λ>0 or λ<=0 as stated")
        out.append(_number(f.left))
    return out


def _number(t) -> Fraction | None:
    from dl.tactics.bellerophon.tactics_stability_timed import _constant
    return _constant(t)


# ───────────────────────────── the shape of the goal ─────────────────────────────

def _norm_vars(t: Term) -> list[str] | None:
    """``x1^2+…+xn^2`` (any association) as [x1, …, xn]; None for anything else."""
    if isinstance(t, Plus):
        a, b = _norm_vars(t.left), _norm_vars(t.right)
        return None if a is None or b is None else a + b
    if isinstance(t, Power) and isinstance(t.left, Var) and t.right == Number(Fraction(2)):
        return [t.left.name]
    return None


def _square_of(t: Term, name: str) -> bool:
    return isinstance(t, Power) and t.left == Var(name) and t.right == Number(Fraction(2))


def _strip_foralls(f):
    names = []
    while isinstance(f, Forall):
        names.extend(f.names)
        f = f.body
    return names, f


def _odes(prog) -> list[ODE]:
    """The ODEs of a program, in its order."""
    if isinstance(prog, ODE):
        return [prog]
    if isinstance(prog, (Compose,)):
        return _odes(prog.first) + _odes(prog.second)
    if isinstance(prog, Choice):
        return _odes(prog.left) + _odes(prog.right)
    if isinstance(prog, Loop):
        return _odes(prog.body)
    return []


def _mode_conditions(body, odes: list[ODE]) -> list:
    """P_i for each ODE: the test ``?u=M`` right before it (guarded switching), else its domain."""
    tests: dict[int, object] = {}

    def walk(p):
        if isinstance(p, Compose):
            if isinstance(p.first, Test) and isinstance(p.second, ODE):
                for i, o in enumerate(odes):
                    if o is p.second and i not in tests:
                        tests[i] = p.first.cond
            walk(p.first)
            walk(p.second)
        elif isinstance(p, Choice):
            walk(p.left)
            walk(p.right)
        elif isinstance(p, Loop):
            walk(p.body)
    walk(body)
    return [tests.get(i, o.domain) for i, o in enumerate(odes)]


# ───────────────────────────── bounds (untrusted) ─────────────────────────────

def _quadratic_bounds(v: Term, xs: list[str]) -> tuple[Fraction, Fraction]:
    """Rationals a, b with a|x|² ≤ V ≤ b|x|² and a > 0, for V a positive definite quadratic
    form in xs (from its matrix's eigenvalues, with a margin).  Nothing rests on them: the
    kernel goals built from them are each decided by z3."""
    import numpy as np

    from dl.arith.sympy_bridge import NotPolynomial, sympy, to_sympy
    try:
        e = sympy.expand(to_sympy(v))
    except NotPolynomial as exc:
        raise TacticFailed(f"the Lyapunov function {v} is not a polynomial: {exc}") from None
    syms = [sympy.Symbol(x, real=True) for x in xs]
    if not e.free_symbols <= set(syms):
        raise TacticFailed(f"the Lyapunov function {v} mentions "
                           f"{sorted(str(s) for s in e.free_symbols - set(syms))}, not only "
                           f"{', '.join(xs)}")
    try:
        poly = sympy.Poly(e, *syms)
    except sympy.PolynomialError as exc:
        raise TacticFailed(f"the Lyapunov function {v} is not a polynomial: {exc}") from None
    if not poly.is_homogeneous or poly.total_degree() != 2:
        raise TacticFailed(f"the Lyapunov function {v} is not a quadratic form in "
                           f"{', '.join(xs)} (only those are bounded by multiples of |x|²)")
    n = len(xs)
    m = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            c = float(e.diff(syms[i]).diff(syms[j])) / 2
            m[i, j] = c
    eig = np.linalg.eigvalsh(m)
    lo, hi = float(eig[0]), float(eig[-1])
    if not lo > 1e-12:
        raise TacticFailed(f"the Lyapunov function {v} is not positive definite "
                           f"(its least eigenvalue is {lo:.3g})")
    a = Fraction(lo * 0.99).limit_denominator(10 ** 6)
    if a >= Fraction(lo) or a <= 0:
        a = Fraction(lo) / 2
    b = Fraction(hi * 1.01).limit_denominator(10 ** 6)
    if b <= Fraction(hi):
        b = Fraction(hi) * 2
    return a, b


def _ratio(a: Fraction, b: Fraction) -> Fraction:
    """A rational r with 0 < r ≤ 1 and r² ≤ a/b."""
    q = a / b
    r = Fraction(min(1.0, float(q) ** 0.5) * 0.99).limit_denominator(10 ** 4)
    while r * r > q or r > 1 or r <= 0:
        r = r / 2 if r > 0 else Fraction(1, 2)
    return r


# ───────────────────────────── the proof ─────────────────────────────

def prove_stability(it: "Interpreter", g: int, p: int, lyaps: list[Term], common: bool,
                    rates: list[Fraction] | None = None) -> list[int]:
    s = it.s
    f = s.sequent(g).at(p)
    if not isinstance(f, Forall):
        raise TacticFailed(f"position {p} holds {f}, not ∀ε (ε>0 → ∃δ (…))")
    (g,) = s.apply(g, "allR", p)
    f = s.sequent(g).at(p)
    if not (isinstance(f, Imply) and isinstance(f.left, Cmp) and f.left.op == ">"
            and isinstance(f.left.left, Var) and f.left.right == Number(Fraction(0))
            and isinstance(f.right, Exists) and len(f.right.names) == 1):
        raise TacticFailed(f"not the stability specification ∀ε (ε>0 → ∃δ (δ>0 ∧ …)): {f}")
    eps = f.left.left.name
    delta = f.right.names[0]
    body = f.right.body
    if not (isinstance(body, And) and body.left == Cmp(">", Var(delta), Number(Fraction(0)))):
        raise TacticFailed(f"not the stability specification (no δ>0 ∧ …): {f.right}")
    xs, inner = _strip_foralls(body.right)
    if not (isinstance(inner, Imply) and isinstance(inner.left, Cmp) and inner.left.op == "<"
            and _square_of(inner.left.right, delta) and isinstance(inner.right, Box)
            and isinstance(inner.right.body, Cmp) and inner.right.body.op == "<"
            and _square_of(inner.right.body.right, eps)):
        raise TacticFailed(f"not the stability specification ∀x (|x|²<δ² → [α]|x|²<ε²): {inner}")
    norm = inner.left.left
    cvars = _norm_vars(norm)
    if cvars is None or inner.right.body.left != norm or sorted(cvars) != sorted(set(cvars)) \
            or set(cvars) != set(xs):
        raise TacticFailed(f"the norm {norm} is not the sum of the squares of the quantified "
                           f"variables {', '.join(xs)}")
    pre, loop_, odes = _system(inner.right.program, cvars)
    lyaps, bounds, ode_index = _per_mode(lyaps, odes, common, cvars, rates)
    if rates is not None:
        from dl.tactics.bellerophon.tactics_stability_timed import timed_design, timed_mode_proof
        r, inv, cuts, clock = timed_design(loop_, odes, lyaps, rates, bounds, cvars, norm, eps)
        step = _Steps(it, cuts, ode_index)
        step.mode_proof = timed_mode_proof(step, clock)
        return _delta_then_loop(s, g, p, r, eps, pre, loop_, inv, step)
    a = min(lo for lo, _ in bounds)
    b = max(hi for _, hi in bounds)
    r = _ratio(a, b)
    e2 = Power(Var(eps), Number(Fraction(2)))
    level = Times(Number(a), e2)
    below = [Cmp("<", v, level) for v in lyaps]
    small = Cmp("<", norm, e2)
    if common:
        inv = And(below[0], small)
    else:
        conds = _mode_conditions(loop_.body, odes)
        parts = [Imply(c, v) if not isinstance(c, TrueF) else v for c, v in zip(conds, below)]
        inv = parts[-1]
        for q in reversed(parts[:-1]):
            inv = And(q, inv)
        inv = And(inv, small)
    step = _Steps(it, below, ode_index)
    return _delta_then_loop(s, g, p, r, eps, pre, loop_, inv, step)


def _per_mode(lyaps: list[Term], odes: list[ODE], common: bool, cvars: list[str],
              rates) -> tuple[list[Term], list, dict[ODE, list[int]]]:
    """One Lyapunov function per mode (the common one repeated), each one's quadratic bounds,
    and the modes of each ODE; the argument counts checked."""
    if common:
        lyaps = [lyaps[0]] * len(odes)
    elif len(lyaps) != len(odes):
        raise TacticFailed(f"{len(lyaps)} Lyapunov function(s) for {len(odes)} mode(s): one "
                           f"for each mode's ODE is needed")
    if rates is not None and len(rates) != len(lyaps):
        raise TacticFailed(f"{len(rates)} rate(s) for {len(lyaps)} Lyapunov function(s)")
    bounds = [_quadratic_bounds(v, cvars) for v in lyaps]
    ode_index: dict[ODE, list[int]] = {}
    for i, o in enumerate(odes):
        ode_index.setdefault(o, []).append(i)
    return lyaps, bounds, ode_index


def _delta_then_loop(s, g, p, r, eps, pre, loop_, inv, step) -> list[int]:
    """→R, ∃R with δ := r·ε, ∧R (r·ε > 0 by QE), ∀R, →R, then the loop with invariant J."""
    (g,) = s.apply(g, "implyR", p)
    (g,) = s.apply(g, "existsR", p, Times(Number(r), Var(eps)))
    pos_goal, g = s.apply(g, "andR", p)
    step.qe(pos_goal, "δ > 0")
    while isinstance(s.sequent(g).at(p), Forall):
        (g,) = s.apply(g, "allR", p)
    (g,) = s.apply(g, "implyR", p)
    return _loop_proof(s, g, p, pre, loop_, inv, step)


def _rate_bound(v: Term, ode: ODE, xs: list[str], i: int) -> Fraction:
    """A rational λ > 0 with V' ≤ −λ|x|² along mode i (V' a negative definite quadratic form;
    untrusted like :func:`_quadratic_bounds`: z3 decides what is built from it)."""
    from dl.arith.sympy_bridge import NotPolynomial, sympy, to_sympy
    try:
        e = sympy.expand(to_sympy(v))
        rhs = {x: to_sympy(t) for x, t in ode.equations}
    except NotPolynomial as exc:
        raise TacticFailed(f"mode {i + 1}: {exc}") from None
    d = sympy.expand(sum(e.diff(sympy.Symbol(x, real=True)) * rhs[x] for x in xs if x in rhs))
    from dl.arith.sympy_bridge import from_sympy
    try:
        lam, _ = _quadratic_bounds(from_sympy(-d), xs)
        return lam
    except TacticFailed as exc:
        why = str(exc)
    # V' may be negative only on the mode's domain (a cone): the least of −V'/|x|² over the
    # sampled unit sphere inside the domain, with a margin
    low = _least_on_domain(-d, xs, ode.domain)
    if low is None or not low > 1e-9:
        raise TacticFailed(f"mode {i + 1}: −(V)' of {v} is no positive definite quadratic form"
                           f" on the mode's domain, so no decrease rate ({why})")
    return Fraction(low * 0.9).limit_denominator(10 ** 6) or Fraction(low) / 2


def _least_on_domain(e, xs: list[str], domain) -> float | None:
    """The least value of the quadratic form e on the unit sphere's sampled points that
    satisfy the domain (None when the domain cannot be evaluated or no point satisfies it)."""
    import numpy as np

    from dl.arith.sympy_bridge import NotPolynomial, sympy, to_sympy
    from dl.syntax import FalseF, Or
    syms = [sympy.Symbol(x, real=True) for x in xs]
    n = len(xs)
    if n == 2:
        ang = np.linspace(0.0, 2 * np.pi, 7200, endpoint=False)
        pts = np.stack([np.cos(ang), np.sin(ang)])
    else:
        pts = np.random.default_rng(0).standard_normal((n, 40000))
        pts = pts / np.linalg.norm(pts, axis=0)

    def holds(f):
        if isinstance(f, TrueF):
            return np.ones(pts.shape[1], dtype=bool)
        if isinstance(f, FalseF):
            return np.zeros(pts.shape[1], dtype=bool)
        if isinstance(f, And):
            return holds(f.left) & holds(f.right)
        if isinstance(f, Or):
            return holds(f.left) | holds(f.right)
        if isinstance(f, Not):
            return ~holds(f.arg)
        if isinstance(f, Cmp):
            expr = to_sympy(f.left) - to_sympy(f.right)
            if not expr.free_symbols <= set(syms):
                raise NotPolynomial("a domain with parameters")
            val = np.broadcast_to(np.asarray(sympy.lambdify(syms, expr, "numpy")(*pts),
                                             dtype=float), (pts.shape[1],))
            tol = 1e-12
            return {">=": val >= -tol, ">": val > tol, "<=": val <= tol, "<": val < -tol,
                    "=": abs(val) <= tol, "!=": abs(val) > tol}[f.op]
        raise NotPolynomial(f"cannot sample {f}")
    try:
        inside = holds(domain)
    except (NotPolynomial, TypeError, ValueError):
        return None
    if not inside.any():
        return None
    vals = np.broadcast_to(np.asarray(sympy.lambdify(syms, e, "numpy")(*pts), dtype=float),
                           (pts.shape[1],))
    return float(vals[inside].min())


def _system(prog, xs):
    pre, loop_ = (prog.first, prog.second) if isinstance(prog, Compose) else (None, prog)
    if not isinstance(loop_, Loop):
        raise TacticFailed(f"the program is not a loop (or a program then a loop): {prog}")
    odes = _odes(loop_.body)
    if not odes:
        raise TacticFailed("the loop has no ODE")
    return pre, loop_, odes


def prove_attractivity(it: "Interpreter", g: int, p: int, lyaps: list[Term],
                       common: bool, rates: list[Fraction] | None = None) -> list[int]:
    """``∀ε (ε>0 → ∀δ (δ>0 → ∃T (T≥0 ∧ ∀x (|x|²<δ² → [t:=0; α](t≥T → |x|²<ε²)))))``, α's
    ODEs each with the clock ``t'=1``.  With ``a|x|² ≤ V_i ≤ b|x|²`` and ``V_i' ≤ −λ|x|²`` on
    mode i, the level ``L = a·ε²``, the start bound ``B = b·δ²`` and the rate
    ``μ = λ·a·ε²/b`` (where V_i ≥ L, |x|² ≥ L/b, so V_i' ≤ −μ): the loop invariant is
    ``⋀_i (P_i → (V_i ≥ L → V_i < B − μ·t)) ∧ (t ≥ T → |x|² < ε²)`` with ``T = B/μ``; at
    t ≥ T, V_i ≥ L would give V_i < 0.  Each mode's cut ``V_i ≥ L → V_i < B − μ·t`` is
    proved by DCC: dI on the runs that stay in V_i ≥ L, and V_i < L, once true, stays (dI
    with V_i' ≤ 0, under G).  Only box rules: no liveness rule is used or needed."""
    s = it.s
    shape = "∀ε (ε>0 → ∀δ (δ>0 → ∃T (T≥0 ∧ ∀x (|x|²<δ² → [t:=0; α](t≥T → |x|²<ε²)))))"
    names = []
    for _ in range(2):
        f = s.sequent(g).at(p)
        if not isinstance(f, Forall):
            raise TacticFailed(f"not the attractivity specification {shape}: {f}")
        (g,) = s.apply(g, "allR", p)
        f = s.sequent(g).at(p)
        if not (isinstance(f, Imply) and isinstance(f.left, Cmp) and f.left.op == ">"
                and isinstance(f.left.left, Var) and f.left.right == Number(Fraction(0))):
            raise TacticFailed(f"not the attractivity specification {shape}: {f}")
        names.append(f.left.left.name)
        (g,) = s.apply(g, "implyR", p)
    eps, delta = names
    f = s.sequent(g).at(p)
    if not (isinstance(f, Exists) and len(f.names) == 1 and isinstance(f.body, And)
            and f.body.left == Cmp(">=", Var(f.names[0]), Number(Fraction(0)))):
        raise TacticFailed(f"not the attractivity specification {shape}: {f}")
    big_t = f.names[0]
    xs, inner = _strip_foralls(f.body.right)
    ok = (isinstance(inner, Imply) and isinstance(inner.left, Cmp) and inner.left.op == "<"
          and _square_of(inner.left.right, delta) and isinstance(inner.right, Box)
          and isinstance(inner.right.program, Compose)
          and isinstance(inner.right.program.first, Assign)
          and inner.right.program.first.term == Number(Fraction(0)))
    if ok:
        clock = inner.right.program.first.name
        post = inner.right.body
        ok = (isinstance(post, Imply) and post.left == Cmp(">=", Var(clock), Var(big_t))
              and isinstance(post.right, Cmp) and post.right.op == "<"
              and _square_of(post.right.right, eps))
    if not ok:
        raise TacticFailed(f"not the attractivity specification {shape}: {inner}")
    norm = inner.left.left
    cvars = _norm_vars(norm)
    if cvars is None or post.right.left != norm or sorted(cvars) != sorted(set(cvars)) \
            or set(cvars) != set(xs):
        raise TacticFailed(f"the norm {norm} is not the sum of the squares of the quantified "
                           f"variables {', '.join(xs)}")
    pre, loop_, odes = _system(inner.right.program.second, cvars)
    for i, o in enumerate(odes):
        if dict(o.equations).get(clock) != Number(Fraction(1)):
            raise TacticFailed(f"mode {i + 1}'s ODE {o} has no clock {clock}'=1")
    lyaps, bounds, ode_index = _per_mode(lyaps, odes, common, cvars, rates)
    if rates is not None:
        from dl.tactics.bellerophon.tactics_stability_timed import timed_attractivity
        t_witness, inv, cuts, mode_proof_of = timed_attractivity(
            loop_, odes, lyaps, rates, bounds, cvars, norm, eps, delta, clock)
        steps = _Steps(it, cuts, ode_index)
        steps.mode_proof = mode_proof_of(steps)
        return _attractivity_tail(s, g, p, t_witness, pre, loop_, inv, steps)
    lam = min(_rate_bound(v, o, cvars, i) for i, (v, o) in enumerate(zip(lyaps, odes)))
    a = min(lo for lo, _ in bounds)
    b = max(hi for _, hi in bounds)
    two = Number(Fraction(2))
    e2, d2 = Power(Var(eps), two), Power(Var(delta), two)
    level = Times(Number(a), e2)
    mu = Times(Number(lam * a / b), e2)
    start = Times(Number(b), d2)
    t_witness = Times(Number(b * b / (lam * a)), Divide(d2, e2))
    cuts = [Imply(Cmp(">=", v, level), Cmp("<", v, Minus(start, Times(mu, Var(clock)))))
            for v in lyaps]
    late = Imply(Cmp(">=", Var(clock), t_witness), Cmp("<", norm, e2))
    if common:
        inv = And(cuts[0], late)
    else:
        conds = _mode_conditions(loop_.body, odes)
        parts = [Imply(c, v) if not isinstance(c, TrueF) else v for c, v in zip(conds, cuts)]
        inv = late
        for q in reversed(parts):
            inv = And(q, inv)

    def mode_proof(show: int, q: int, i: int, what: str) -> None:
        v = lyaps[i]
        (h,) = s.apply(show, "DCC", q)
        stay, below = s.apply(h, "andR", q)
        init, deriv = s.apply(stay, "dI", q)
        steps.qe(init, f"{what}: {cuts[i]} at the start of mode {i + 1}")
        steps.qe(deriv, f"{what}: {v} does not decrease at the rate {mu} in mode {i + 1} "
                        f"where {v} >= {level}")
        (k,) = s.apply(below, "godel", q)
        r = len(s.sequent(k).succ)
        (k,) = s.apply(k, "implyR", r)
        m1, m2 = s.apply(k, "monotone", r, Cmp("<", v, level))
        i1, i2 = s.apply(m1, "dI", r)
        steps.qe(i1, f"{what}: {v} < {level} at the start of mode {i + 1}")
        steps.qe(i2, f"{what}: {v} < {level} is no differential invariant of mode {i + 1}")
        steps.qe(m2, f"{what}: {v} < {level}")

    steps = _Steps(it, cuts, ode_index, mode_proof)
    return _attractivity_tail(s, g, p, t_witness, pre, loop_, inv, steps)


def _attractivity_tail(s, g, p, t_witness, pre, loop_, inv, steps) -> list[int]:
    """∃R with T := the witness, ∧R (T ≥ 0 by QE), ∀R, →R, [t:=0] as an equation, the loop."""
    (g,) = s.apply(g, "existsR", p, t_witness)
    nonneg, g = s.apply(g, "andR", p)
    steps.qe(nonneg, "T >= 0")
    while isinstance(s.sequent(g).at(p), Forall):
        (g,) = s.apply(g, "allR", p)
    (g,) = s.apply(g, "implyR", p)
    (g,) = s.apply(g, "composeb", p)
    (g,) = s.apply(g, "assignb_eq", p)
    return _loop_proof(s, g, p, pre, loop_, inv, steps)


def _loop_proof(s, g: int, p: int, pre, loop_, inv, steps) -> list[int]:
    """``Γ ⊢ [pre; loop]P`` (or ``[loop]P``) by M[] to ``[pre]J`` and loop induction with J."""
    if pre is not None:
        (g,) = s.apply(g, "composeb", p)
        first, g = s.apply(g, "monotone", p, inv)
        steps.program(first, p, "the start (before the loop)")
        p = len(s.sequent(g).succ)      # M[]'s second premise: J, Γc ⊢ Δc, [loop]post
    init, ind, post = s.apply(g, "loop", p, inv)
    steps.conclude(init, "the loop invariant at the start")
    steps.program(ind, 1, "the loop step")
    steps.conclude(post, "the postcondition from the loop invariant")
    return []


class _Steps:
    """The loop body taken apart by the kernel's program rules, each ODE by dC/dI/dW."""

    def __init__(self, it, cuts, ode_index, mode_proof=None):
        self.it, self.s, self.below, self.ode_index = it, it.s, cuts, ode_index
        self.mode_proof = mode_proof or self.decreasing

    def qe(self, h: int, what: str) -> None:
        if not self.s.qe(h):
            raise TacticFailed(f"{what}: {self.s.notes.get(h, 'arithmetic failed')}")

    def conclude(self, h: int, what: str) -> None:
        """A first-order goal: its conjunctions and implications on the right split, each by QE."""
        s = self.s
        work = [h]
        while work:
            k = work.pop()
            seq = s.sequent(k)
            at = next((j + 1 for j, x in enumerate(seq.succ) if isinstance(x, (And, Imply))), None)
            if at is None:
                self.qe(k, what)
            elif isinstance(seq.at(at), And):
                work.extend(s.apply(k, "andR", at))
            else:
                work.extend(s.apply(k, "implyR", at))

    def program(self, h: int, p: int, what: str) -> None:
        s = self.s
        f = s.sequent(h).at(p)
        if not isinstance(f, Box):
            self.conclude(h, what)
            return
        a = f.program
        if isinstance(a, Compose):
            (h,) = s.apply(h, "composeb", p)
            self.program(h, p, what)
        elif isinstance(a, Choice):
            (h,) = s.apply(h, "choiceb", p)
            left, right = s.apply(h, "andR", p)
            self.program(left, p, what)
            self.program(right, p, what)
        elif isinstance(a, Test):
            (h,) = s.apply(h, "testb", p)
            (h,) = s.apply(h, "implyR", p)
            self.program(h, p, what)
        elif isinstance(a, Assign):
            try:
                with s.attempt():
                    (k,) = s.apply(h, "assignb", p)
            except TacticFailed:
                (k,) = s.apply(h, "assignb_eq", p)
            self.program(k, p, what)
        elif isinstance(a, AssignAny):
            (h,) = s.apply(h, "randomb", p)
            (h,) = s.apply(h, "allR", p)
            self.program(h, p, what)
        elif isinstance(a, ODE):
            self.ode(h, p, a, what)
        else:
            raise TacticFailed(f"{what}: cannot take apart {a}")

    def ode(self, h: int, p: int, ode: ODE, what: str) -> None:
        s = self.s
        post = s.sequent(h).at(p).body
        if isinstance(post, Box):
            raise TacticFailed(f"{what}: a program after the ODE {ode} (only ODEs last in a mode)")
        reasons = []
        for i in self.ode_index.get(ode, []):
            cut = self.below[i]
            try:
                with s.attempt():
                    show, use = s.apply(h, "dC", p, cut)
                    self.mode_proof(show, p, i, what)
                    (w,) = s.apply(use, "dW", p)
                    self.conclude(w, f"{what}: after mode {i + 1}")
                    return
            except TacticFailed as exc:
                reasons.append(str(exc))
        raise TacticFailed("; ".join(reasons) or f"{what}: no Lyapunov function for {ode}")

    def decreasing(self, show: int, p: int, i: int, what: str) -> None:
        """Γ ⊢ [x'=f&Q] V_i < c by dI: V_i < c at the start (from J), V_i' ≤ 0 on Q."""
        cut = self.below[i]
        init, deriv = self.s.apply(show, "dI", p)
        self.qe(init, f"{what}: {cut} at the start of mode {i + 1}")
        self.qe(deriv, f"{what}: {cut} is no differential invariant of mode {i + 1} "
                       f"(its derivative along the ODE is not ≤ 0 on the domain)")


STABILITY_TACTICS: dict[str, tuple[str, str]] = {
    "stabilityCLF": ("t_stability", "R"), "stabilityStateMLF": ("t_stability", "R"),
    "stabilityTimeMLF": ("t_stability", "R"),
    "attractivityCLF": ("t_stability", "R"), "attractivityStateMLF": ("t_stability", "R"),
    "attractivityTimeMLF": ("t_stability", "R"),
}
