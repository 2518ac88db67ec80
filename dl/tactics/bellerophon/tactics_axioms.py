"""KeYmaera X's axiom-shaped tactics, each derived over our kernel: ``useAt`` of the axioms the
corpus names, ``DW``, the diamond rules (``assignd``, ``testd``, ``composed``, ``choiced``,
``randomd``, ``diamondd``), ``diffUnpackEvolDomain``, ``compatCut``, ``abbrv``, ``solve`` on a
diamond and in the antecedent, ``notLess``/``notGreaterEqual``/…, ``boxTrue``, ``implyRi``,
``loopRule``; and the tactics refused here, each
with the reason (:data:`REFUSED`).

An axiom used as a rewrite is a :class:`Rewrite`: the formula A at the position becomes B.
Where it stands decides what must be proved (never assumed):

* at a sub-position, CE (``⊢ A ↔ B``) or, for an axiom that is only an implication, CMon
  (``⊢ B → A`` where the hole is positive);
* at the top level of the succedent, ``cut B`` and ``B ⊢ A``; of the antecedent, ``A ⊢ B``.

Each proof of ``A ⊢ B`` / ``B ⊢ A`` is made of kernel rules (``diamond`` duality, the box
rules, ``monotone``, ``dW``, ``box_and``, propositional and quantifier rules) or, for DCC,
the kernel rule ``DCC``; a proof that does not close rolls the step back.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from dl.semantics import SubstitutionClash, substitute
from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Compose, Diamond, Exists, Forall, Formula, Imply, Not,
    ODE, Or, Test, Var,
)
from dl.tactics.bellerophon.syntax import Call, PosArg, StrArg, UnsupportedTactic
from dl.tactics.core import TacticFailed

if TYPE_CHECKING:
    from dl.tactics.bellerophon.interpreter import Interpreter


@dataclass(frozen=True)
class Rewrite:
    """An axiom ``A ↔ B`` (or ``B → A`` only, ``equivalence=False``) used left to right:
    ``shape(A)`` is B (TacticFailed if A has the wrong shape); ``prove(it, h, forward)``
    closes goal h, which is ``A ⊢ B`` (forward) or ``B ⊢ A`` with no other formula."""
    name: str
    shape: Callable[[Formula], Formula]
    prove: Callable[["Interpreter", int, bool], None]
    equivalence: bool = True


# ───────────────────────────── the proofs ─────────────────────────────

def _close_by_unfolding(it: "Interpreter", h: int, limit: int = 400, hint: str | None = None) -> None:
    """Close h by propositional steps, the box rules, diamond duality, quantifier steps
    (instantiating with the variable itself, or with ``hint``) and monotonicity of a box in the succedent by
    a box of the same program in the antecedent; TacticFailed if it does not close."""
    from dl.tactics.bellerophon.tactics import _prop_step
    work = [h]
    steps = 0
    while work:
        k = work.pop(0)
        steps += 1
        if steps > limit:
            raise TacticFailed("the derivation does not close (step limit)")
        new = _prop_step(it, k)
        if new is None:
            new = _program_step(it, k, hint)
        if new is None:
            raise TacticFailed(f"the derivation does not close: {it.s.sequent(k)}")
        work[:0] = new


_BOX_RULES = {Compose: "composeb", Test: "testb", Choice: "choiceb", AssignAny: "randomb",
              Assign: "assignb"}


def _program_step(it: "Interpreter", k: int, hint: str | None = None):
    seq = it.s.sequent(k)
    positions = [i + 1 for i in range(len(seq.succ))] + [-(i + 1) for i in range(len(seq.ante))]
    for p in positions:
        f = seq.at(p)
        if isinstance(f, Diamond):
            return it.s.apply(k, "diamond", p)
        if isinstance(f, Box) and type(f.program) in _BOX_RULES:
            try:
                with it.s.attempt():
                    return it.s.apply(k, _BOX_RULES[type(f.program)], p)
            except TacticFailed:
                pass
        if p > 0 and isinstance(f, Forall) or p < 0 and isinstance(f, Exists):
            return it.s.apply(k, "allR" if p > 0 else "existsL", p)
    for p in positions:
        f = seq.at(p)
        if p < 0 and isinstance(f, Forall) or p > 0 and isinstance(f, Exists):
            return it.s.apply(k, "allL" if p < 0 else "existsR", p, Var(hint or f.names[0]))
    for p in positions:              # [a]Y ⊢ [a]X: monotonicity, then Y ⊢ X
        f = seq.at(p)
        if p > 0 and isinstance(f, Box):
            for y in seq.ante:
                if isinstance(y, Box) and y.program == f.program:
                    try:
                        with it.s.attempt():
                            first, second = it.s.apply(k, "monotone", p, y.body)
                            _close_by_unfolding(it, first, 50)
                            _close_by_unfolding(it, second, 200)
                            return []
                    except TacticFailed:
                        continue
    return None


def _by_unfolding(it: "Interpreter", h: int, forward: bool) -> None:
    _close_by_unfolding(it, h)


def _prove_dw(it: "Interpreter", h: int, forward: bool) -> None:
    """``[x'=f&Q]P ⊢ [x'=f&Q](Q→P)`` by monotonicity; the converse by monotonicity with
    ``Q ∧ (Q→P)``, ``[]∧``, and ``[x'=f&Q]Q`` by dW."""
    seq = it.s.sequent(h)
    goal = seq.succ[0]
    ode: ODE = goal.program
    if forward:                               # [c&Q]P ⊢ [c&Q](Q→P)
        first, second = it.s.apply(h, "monotone", 1, seq.ante[0].body)
        _close_by_unfolding(it, first)
        _close_by_unfolding(it, second)
        return
    q = ode.domain                            # [c&Q](Q→P) ⊢ [c&Q]P
    first, second = it.s.apply(h, "monotone", 1, And(q, Imply(q, goal.body)))
    _close_by_unfolding(it, second)
    (k,) = it.s.apply(first, "box_and", 1)
    left, right = it.s.apply(k, "andR", 1)
    (w,) = it.s.apply(left, "dW", 1)
    _close_by_unfolding(it, w)
    _close_by_unfolding(it, right)


def _prove_dcc(it: "Interpreter", h: int, forward: bool) -> None:
    """``B ⊢ [x'=f&R](P→Q)`` by the kernel rule DCC (B is its premise)."""
    if forward:
        raise TacticFailed("DCC is an implication: it is used backwards only")
    (k,) = it.s.apply(h, "DCC", 1)
    _close_by_unfolding(it, k)


# ───────────────────────────── the shapes ─────────────────────────────

def _need(ok: bool, name: str, a) -> None:
    if not ok:
        raise TacticFailed(f"{name} does not apply to {a}")


def _dw_shape(a):
    _need(isinstance(a, Box) and isinstance(a.program, ODE), "DW", a)
    return Box(a.program, Imply(a.program.domain, a.body))


def _dcc_shape(a):
    _need(isinstance(a, Box) and isinstance(a.program, ODE) and isinstance(a.body, Imply), "DCC", a)
    ode, p, q = a.program, a.body.left, a.body.right
    refined = ODE(ode.equations, And(ode.domain, p), ode.invariants)
    return And(Box(refined, q), Box(ode, Imply(Not(p), Box(ode, Not(p)))))


def _assignd_shape(a):
    _need(isinstance(a, Diamond) and isinstance(a.program, Assign), "assignd", a)
    try:
        return substitute(a.body, {a.program.name: a.program.term})
    except SubstitutionClash:
        raise TacticFailed(f"assignd: {a.program} cannot be substituted into {a.body} "
                           "(KeYmaera X would keep an equation; not run here)") from None


def _diamond_of(kind, name: str, make):
    def shape(a):
        _need(isinstance(a, Diamond) and isinstance(a.program, kind), name, a)
        return make(a.program, a.body)
    return shape


def _not_not(a):
    _need(isinstance(a, Not) and isinstance(a.arg, Not), "!! double negation", a)
    return a.arg.arg


def _dual(kind, name):
    """``<a>P`` → ``¬[a]¬P`` (kind Diamond) or ``[a]P`` → ``¬<a>¬P`` (kind Box)."""
    other = Box if kind is Diamond else Diamond

    def shape(a):
        _need(isinstance(a, kind), name, a)
        return Not(other(a.program, Not(a.body)))
    return shape


def _undual(kind, name):
    """``¬[a]¬P`` → ``<a>P`` (kind Diamond) or ``¬<a>¬P`` → ``[a]P``."""
    other = Box if kind is Diamond else Diamond

    def shape(a):
        _need(isinstance(a, Not) and isinstance(a.arg, other) and isinstance(a.arg.body, Not),
              name, a)
        return kind(a.arg.program, a.arg.body.arg)
    return shape


def _by_arithmetic(it: "Interpreter", h: int, forward: bool) -> None:
    it.close_qe([h])


_NEGATED = {"notLess": ("<", ">="), "notLessEqual": ("<=", ">"), "notGreater": (">", "<="),
            "notGreaterEqual": (">=", "<"), "notEqual": ("=", "!="), "notNotEqual": ("!=", "=")}


def _not_cmp(name: str):
    from dl.syntax import Cmp
    op, new = _NEGATED[name]

    def shape(a):
        _need(isinstance(a, Not) and isinstance(a.arg, Cmp) and a.arg.op == op, name, a)
        return Cmp(new, a.arg.left, a.arg.right)
    return shape


def _diamondd_shape(a):
    """``<a>P`` → ``¬[a]¬P``, and ``¬[a]¬P`` → ``<a>P`` (KeYmaera X's ``diamondd``)."""
    if isinstance(a, Diamond):
        return _dual(Diamond, "diamondd")(a)
    return _undual(Diamond, "diamondd")(a)


DW = Rewrite("DW", _dw_shape, _prove_dw)
#: ¬(f<g) ↔ f≥g and its kin: first-order identities, each proved by QE with no context
COMPARISON_REWRITES = {n: Rewrite(n, _not_cmp(n), _by_arithmetic) for n in _NEGATED}
DIAMONDD = Rewrite("diamondd", _diamondd_shape, _by_unfolding)
DCC = Rewrite("DCC", _dcc_shape, _prove_dcc, equivalence=False)

#: the diamond rules (dL's, no game): each ⟨α⟩P ↔ B proved through duality and the box rule
DIAMOND_RULES = {
    "assignd": Rewrite("assignd", _assignd_shape, _by_unfolding),
    "testd": Rewrite("testd", _diamond_of(Test, "testd", lambda a, p: And(a.cond, p)), _by_unfolding),
    "composed": Rewrite("composed", _diamond_of(
        Compose, "composed", lambda a, p: Diamond(a.first, Diamond(a.second, p))), _by_unfolding),
    "choiced": Rewrite("choiced", _diamond_of(
        Choice, "choiced", lambda a, p: Or(Diamond(a.left, p), Diamond(a.right, p))), _by_unfolding),
    "randomd": Rewrite("randomd", _diamond_of(
        AssignAny, "randomd", lambda a, p: Exists((a.name,), p)), _by_unfolding),
}

#: ``useAt("axiom", "key", pos)``: (axiom name, key) -> the rewrite (key "0": the axiom's
#: left side is the formula at pos; "1": its right side, i.e. the conclusion of ``A <- B``)
USE_AT: dict[tuple[str, str], Rewrite] = {
    ("DW differential weakening", "0"): DW, ("DW", "0"): DW,
    ("DCC", "1"): DCC,
    ("!! double negation", "0"): Rewrite("!! double negation", _not_not, _by_unfolding),
    ("!! double negation", "1"): Rewrite("!! double negation", lambda a: Not(Not(a)), _by_unfolding),
    ("<> diamond", "1"): Rewrite("<> diamond", _dual(Diamond, "<> diamond"), _by_unfolding),
    ("<> diamond", "0"): Rewrite("<> diamond", _undual(Diamond, "<> diamond"), _by_unfolding),
    ("[] box", "1"): Rewrite("[] box", _dual(Box, "[] box"), _by_unfolding),
    ("[] box", "0"): Rewrite("[] box", _undual(Box, "[] box"), _by_unfolding),
}
for _n, _r in DIAMOND_RULES.items():
    USE_AT[(_n, "0")] = _r
USE_AT_DEFAULT_KEY = {"DCC": "1"}

#: KeYmaera X's names with no derivation here, and why (said where the tactic stands)
USE_AT_REFUSED = {
    ", commute": "reordering an ODE's equations is no rule of our kernel",
    "D[;] differential self compose": "[x'=f]P <-> [x'=f][x'=f]P is no rule of our kernel",
    "<*> merge": "a hybrid game axiom (dL only here)",
}

#: tactic names we refuse, with the reason (the interpreter says it before running a step)
REFUSED = {
    "gEx": "global existence of an ODE's solution needs an existence rule our kernel lacks",
    "kDomainDiamond": "refining an ODE diamond by a box of the negation is no rule of our kernel",
    "cutTM": "Taylor-model enclosures are not implemented",
    "dCClosure": "cutting in the closure of a postcondition (KeYmaera X's semi-algebraic "
                 "normal forms) is not implemented",
}


# ───────────────────────────── applying a rewrite ─────────────────────────────

def apply_rewrite(it: "Interpreter", rw: Rewrite, g: int, p: int, path: tuple = ()) -> list[int]:
    """Rewrite the formula at (p, path) of goal g by ``rw``; the one goal left."""
    from dl.kernel.congruence import subformula
    whole = it.s.sequent(g).at(p)
    if path:
        a, polarity = subformula(whole, path)
        b = rw.shape(a)
        if rw.equivalence:
            main, side = it.apply(g, "CE", p, path, b, labels=["", f"{rw.name} as an equivalence"])
            there, back = it.s.apply(side, "equivR", 1)          # A ⊢ B   and   B ⊢ A
            rw.prove(it, there, True)
            rw.prove(it, back, False)
            return [main]
        if polarity == 0 or (polarity > 0) == (p < 0):
            raise TacticFailed(f"{rw.name} is an implication: it applies only where the "
                               "formula may be strengthened")
        main, side = it.apply(g, "CMon", p, path, b, labels=["", f"{rw.name} as an implication"])
        (h,) = it.s.apply(side, "implyR", 1)                     # B ⊢ A
        rw.prove(it, h, False)
        return [main]
    a = whole
    b = rw.shape(a)
    if not rw.equivalence and p < 0:
        raise TacticFailed(f"{rw.name} is an implication: it applies in the succedent only")
    before = it.kx_sequent(g)
    show, use = it.apply(g, "cut", b, labels=[rw.name, f"{rw.name}: agreement"])
    check, rest = (use, show) if p > 0 else (show, use)
    seq = it.s.sequent(check)
    if p > 0:           # Γ, B ⊢ A, Δ: keep B ⊢ A
        (h,) = it.s.apply(check, "weaken", (-(seq.ante.index(b) + 1),), (seq.succ.index(a) + 1,))
    else:               # Γ, A ⊢ Δ, B: keep A ⊢ B
        (h,) = it.s.apply(check, "weaken", (-(seq.ante.index(a) + 1),), (seq.succ.index(b) + 1,))
    rw.prove(it, h, p < 0)
    seq = it.s.sequent(rest)
    at = (seq.succ.index(a) + 1) if p > 0 else -(seq.ante.index(a) + 1)
    (out,) = it.apply(rest, "hide", at)
    # KeYmaera X rewrites in place: B where A was, in its order of the sequent
    ante, succ = before
    if p > 0:
        i = succ.index(a)
        succ = succ[:i] + (b,) + succ[i + 1:]
    else:
        i = ante.index(a)
        ante = ante[:i] + (b,) + ante[i + 1:]
    it.kx_order[out] = (ante, succ)
    return [out]


def use_at_rewrite(it: "Interpreter", node: Call) -> Rewrite:
    """The rewrite ``useAt("axiom", "key", pos)`` names (UnsupportedTactic if none here)."""
    texts = [a for a in node.args if isinstance(a, StrArg)]
    if not texts:
        raise it.unsupported(node, 'useAt takes "axiom name", an optional "key" and a position')
    name = texts[0].text.strip()
    key = texts[1].text.strip() if len(texts) > 1 else USE_AT_DEFAULT_KEY.get(name, "0")
    if len(texts) > 2:
        raise it.unsupported(node, "useAt with an instantiation argument")
    rw = USE_AT.get((name, key))
    if rw is None:
        why = USE_AT_REFUSED.get(name)
        known = sorted({n for n, _ in USE_AT})
        raise it.unsupported(node, f'useAt("{name}", "{key}"): '
                             + (why if why else "no derivation of this axiom (key) here")
                             + "; derived here: " + ", ".join(known))
    return rw


def subposition_rewrite(it: "Interpreter", node: Call, g: int, p: int, path: tuple):
    """Run a tactic of this module at a sub-position (None: not one of ours)."""
    if node.name == "useAt":
        return apply_rewrite(it, use_at_rewrite(it, node), g, p, path)
    if node.name == "DW":
        return apply_rewrite(it, DW, g, p, path)
    if node.name in DIAMOND_RULES:
        return apply_rewrite(it, DIAMOND_RULES[node.name], g, p, path)
    if node.name in COMPARISON_REWRITES:
        return apply_rewrite(it, COMPARISON_REWRITES[node.name], g, p, path)
    if node.name == "diamondd":
        return apply_rewrite(it, DIAMONDD, g, p, path)
    if node.name == "compatCut":
        from dl.kernel.congruence import subformula
        a, _ = subformula(it.s.sequent(g).at(p), path)
        return _compat_cut(it, node, g, a)
    return None


def _compat_cut(it: "Interpreter", node: Call, g: int, a) -> list[int]:
    other = [x for x in node.args if not isinstance(x, PosArg)]
    if len(other) != 1:
        raise TacticFailed("compatCut takes a formula and a position")
    if not (isinstance(a, (Box, Diamond)) and isinstance(a.program, ODE)):
        raise TacticFailed(f"compatCut needs [x'=f&Q]P or <x'=f&Q>P, not {a}")
    r = it.formula(other[0], g)
    c = Box(a.program, r)
    show, use = it.apply(g, "cut", c, labels=["compatCut", ""], kx=["Show", "Use"])
    return [use, show]


# ───────────────────────── solve on a diamond, and in the antecedent ─────────────────────────

def _time_names(it: "Interpreter", g: int) -> tuple[str, str]:
    """KeYmaera X's ``t_`` and ``s_`` for the solution's time, or fresh names if taken."""
    from dl.semantics import fresh_name
    names = set(it.s.sequent(g).names())
    t = "t_" if "t_" not in names else fresh_name("t", names)
    s = "s_" if "s_" not in names | {t} else fresh_name("s", names | {t})
    return t, s


def _solved_diamond(it: "Interpreter", g: int, p: int, tau: str, sigma: str) -> int:
    """``<x'=f&Q>P`` at succedent p becomes ``∃τ (τ≥0 ∧ ∀σ (0≤σ≤τ → Q(y(σ))) ∧ P(y(τ)))``
    (kernel rule diamond_solve, the polynomial solution found here and checked there); with
    Q = true, KeYmaera X's ``∃τ (τ≥0 ∧ P(y(τ)))`` (the trivial ∀σ removed by CE)."""
    from dl.syntax import TrueF
    from dl.tactics.ode_diamond import polynomial_solution
    f = it.s.sequent(g).at(p)
    solution = polynomial_solution(f.program, tau)
    if solution is None:
        raise TacticFailed(f"no polynomial solution of {f.program}")
    (h,) = it.apply(g, "diamond_solve", p, tau, sigma, solution, labels=["solution"])
    if isinstance(f.program.domain, TrueF):
        body = it.s.sequent(h).at(p).body.right            # ∀σ (… → true) ∧ P(y(τ))
        main, side = it.apply(h, "CE", p, (0, 1), body.right, labels=["", "solve: domain true"])
        there, back = it.s.apply(side, "equivR", 1)
        _close_by_unfolding(it, there)
        _close_by_unfolding(it, back)
        h = main
    return h


def solve_diamond(it: "Interpreter", g: int, p: int) -> list[int]:
    """``solve`` on ``<x'=f&Q>P`` in the succedent, KeYmaera X's shape (:func:`_solved_diamond`)."""
    tau, sigma = _time_names(it, g)
    return [_solved_diamond(it, g, p, tau, sigma)]


def _solution_formula(ode: ODE, body, tau: str, sigma: str):
    """(KeYmaera X's ``∀τ (τ≥0 → ∀σ (0≤σ≤τ → Q(y(σ))) → P(y(τ)))`` for ``[x'=f&Q]P`` — with
    Q = true ``∀τ (τ≥0 → P(y(τ)))`` —, and ``P(y(τ))``), y the ODE's polynomial solution."""
    from dl.kernel.ode_diamond import domain_all_way
    from dl.syntax import Cmp, Number, TrueF
    from dl.tactics.ode_diamond import polynomial_solution
    solution = polynomial_solution(ode, tau)
    if solution is None:
        raise TacticFailed(f"no polynomial solution of {ode}")
    y = dict(solution)
    try:
        post = substitute(body, y)
        if isinstance(ode.domain, TrueF):
            inner = post
        else:
            inner = Imply(domain_all_way(ode, y, tau, sigma), post)
    except SubstitutionClash:
        raise TacticFailed("solve: the solution cannot be substituted into the postcondition") from None
    return Forall((tau,), Imply(Cmp(">=", Var(tau), Number(0)), inner)), post


def _box_implies_solution(it: "Interpreter", show: int, f, b, post) -> None:
    """Close ``Γ, [x'=f&Q]P ⊢ B, Δ`` (B from :func:`_solution_formula`): only the box and B
    are kept; ``cut <x'=f&Q>¬P``, whose solution (kernel rule diamond_solve: the run to
    every τ exists) contradicts B's negation, and whose use contradicts the box (duality,
    monotonicity)."""
    from dl.semantics import fresh_name
    from dl.syntax import TrueF
    from dl.tactics.ode_diamond import polynomial_solution
    ode: ODE = f.program
    tau = b.names[0]
    seq = it.s.sequent(show)                      # Γ, [x'=f&Q]P ⊢ Δ, B: keep [..]P ⊢ B
    if f not in seq.ante or b not in seq.succ:
        raise TacticFailed(f"solve: expected {f} ⊢ {b}, not {seq}")
    (h,) = it.s.apply(show, "weaken", (-(seq.ante.index(f) + 1),), (seq.succ.index(b) + 1,))
    (h,) = it.s.apply(h, "allR", 1)               # τ is fresh: it keeps its name
    for _ in range(1 if isinstance(ode.domain, TrueF) else 2):
        (h,) = it.s.apply(h, "implyR", 1)
    if it.s.sequent(h).succ != (post,):
        raise TacticFailed("solve: the solution's time was renamed")
    bad = Diamond(ode, Not(f.body))
    run_exists, contradiction = it.s.apply(h, "cut", bad)
    _close_by_unfolding(it, contradiction)        # [..]P, <..>¬P ⊢ P(y(τ)): duality, monotone
    # ⊢ P(y(τ)), <..>¬P: the solution's run to τ exists and ends in ¬P unless P(y(τ))
    names = set(it.s.sequent(run_exists).names())
    tau2 = fresh_name("t", names)
    sigma2 = fresh_name("s", names | {tau2})
    solution2 = polynomial_solution(ode, tau2)
    (k,) = it.s.apply(run_exists, "diamond_solve", 2, tau2, sigma2, solution2)
    (k,) = it.s.apply(k, "existsR", 2, Var(tau))
    _close_by_unfolding(it, k, hint=sigma2)


def solve_in_antecedent(it: "Interpreter", g: int, p: int) -> list[int]:
    """``solve`` on ``[x'=f&Q]P`` in the antecedent: it becomes KeYmaera X's
    ``∀τ (τ≥0 → ∀σ (0≤σ≤τ → Q(y(σ))) → P(y(τ)))`` (with Q = true, ``∀τ (τ≥0 → P(y(τ)))``).
    Derived: ``cut B``; ``[x'=f&Q]P ⊢ B`` by :func:`_box_implies_solution`."""
    f = it.s.sequent(g).at(p)
    tau, sigma = _time_names(it, g)
    b, post = _solution_formula(f.program, f.body, tau, sigma)
    before = it.kx_sequent(g)
    show, use = it.apply(g, "cut", b, labels=["solve", "solve: the solution"])
    _box_implies_solution(it, show, f, b, post)
    seq = it.s.sequent(use)
    (out,) = it.apply(use, "hide", -(seq.ante.index(f) + 1))
    ante, succ = before
    i = ante.index(f)
    it.kx_order[out] = (ante[:i] + (b,) + ante[i + 1:], succ)
    return [out]


def solve_weakening_at(it: "Interpreter", g: int, p: int, path: tuple) -> list[int]:
    """``solve`` at a sub-position where a *weaker* formula may replace ``[x'=f&Q]P`` (a
    positive hole on the left of ⊢, a negative one on the right): it becomes the formula of
    :func:`solve_in_antecedent`, with ``Q`` all along the solution up to the end time (the
    end point alone would be too weak a hypothesis: a run that leaves Q and comes back is no
    run).  CMon, its premise ``⊢ [x'=f&Q]P → B`` proved as :func:`solve_in_antecedent` does
    it, in an empty context."""
    from dl.kernel.congruence import subformula
    f, _ = subformula(it.s.sequent(g).at(p), path)
    if not (isinstance(f, Box) and isinstance(f.program, ODE)):
        raise TacticFailed(f"{f} is not [x'=f&Q]P")
    tau, sigma = _time_names(it, g)
    b, post = _solution_formula(f.program, f.body, tau, sigma)
    main, side = it.apply(g, "CMon", p, path, b, labels=["", "solve at a sub-position"])
    (h,) = it.apply(side, "implyR", 1)            # [x'=f&Q]P ⊢ B
    _box_implies_solution(it, h, f, b, post)
    return [main]


# ───────────────────────────── abbrv ─────────────────────────────

def _replace_term(f, e, x: Var):
    """f with every occurrence of the term e replaced by x, except under a quantifier that
    binds a variable of e (where e means something else)."""
    from dl.semantics import free_vars
    from dl.syntax import Expr
    if f == e:
        return x
    if isinstance(f, (Forall, Exists)) and set(f.names) & free_vars(e):
        return f
    args = []
    for name in type(f).__match_args__:
        v = getattr(f, name)
        if isinstance(v, Expr):
            v = _replace_term(v, e, x)
        elif isinstance(v, tuple):
            v = tuple(_replace_term(u, e, x) if isinstance(u, Expr) else u for u in v)
        args.append(v)
    return type(f)(*args)


def abbreviate(it: "Interpreter", node: Call, g: int) -> list[int]:
    """``abbrv("e", "x")``: ``Γ(e) ⊢ Δ(e)`` becomes ``Γ(x), x=e ⊢ Δ(x)`` — the kernel's
    abbreviation rule: e replaced by the fresh x wherever e has its value here (not under a
    binder of one of its variables: a quantifier, a program that changes one), as KeYmaera X's
    abbrv, inside modalities too."""
    from dl.semantics import fresh_name
    other = [a for a in node.args if not isinstance(a, PosArg)]
    if not other or len(other) > 2 or not all(isinstance(a, StrArg) for a in other):
        raise TacticFailed('abbrv takes "term" and an optional "name"')
    e = it.term(other[0], g)
    names = it.s.sequent(g).names()
    if len(other) == 2:
        name = other[1].text.strip()
        if not name.isidentifier():
            raise TacticFailed(f"abbrv: {other[1]} is not a variable name")
    else:
        name = fresh_name("x", names)
    before = it.kx_sequent(g)
    seq = it.s.sequent(g)
    (h,) = it.s.apply(g, "abbreviate", name, e)
    # KeYmaera X's order: each rewritten formula where it was, the equation last
    new = it.s.sequent(h)
    renamed = dict(zip(seq.ante, new.ante)) | dict(zip(seq.succ, new.succ))
    ante, succ = before
    it.kx_order[h] = (tuple(renamed.get(f, f) for f in ante) + (new.ante[-1],),
                      tuple(renamed.get(f, f) for f in succ))
    return [h]


class AxiomTactics:
    """The tactics of this module (mixed into the interpreter)."""

    def t_useAt(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``useAt("axiom", "key", pos)``: the axiom's instance at pos, derived (:data:`USE_AT`)."""
        rw = use_at_rewrite(self, node)
        if not any(isinstance(a, PosArg) for a in node.args):
            raise self.unsupported(node, "useAt without a position")
        return self.at_some(node, g, lambda p: apply_rewrite(self, rw, g, p), "RL")

    def t_DW(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``DW(pos)``: ``[x'=f&Q]P`` becomes ``[x'=f&Q](Q→P)`` (KeYmaera X's axiom DW)."""
        return self.at_some(node, g, lambda p: apply_rewrite(self, DW, g, p), "RL")

    def t_diamond_rule(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``assignd``/``testd``/``composed``/``choiced``/``randomd``: ⟨α⟩P ↔ B (:data:`DIAMOND_RULES`)."""
        rw = DIAMOND_RULES[node.name]
        return self.at_some(node, g, lambda p: apply_rewrite(self, rw, g, p), "RL")

    def t_diffUnpackEvolDomain(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``diffUnpackEvolDomain(pos)``: ``Γ ⊢ [x'=f&Q]P, Δ`` becomes ``Γ, Q ⊢ [x'=f&Q]P, Δ``
        — ``cut Q``; where Q fails initially no run exists: ``dC(false)`` (its dI init premise
        assumes Q, its derivative is true) and dW close the other branch."""
        from dl.syntax import FALSE

        def run(p):
            f = self.s.sequent(g).at(p)
            if p < 0 or not (isinstance(f, Box) and isinstance(f.program, ODE)):
                raise TacticFailed(f"diffUnpackEvolDomain needs [x'=f&Q]P in the succedent, not {f}")
            q = f.program.domain
            show, use = self.apply(g, "cut", q, labels=["diffUnpackEvolDomain", ""])
            at = self.s.sequent(show).succ.index(f) + 1
            never, refined = self.s.apply(show, "dC", at, FALSE)
            init, step = self.s.apply(never, "dI", at)
            for h in (init, step):
                _close_by_unfolding(self, h)
            (w,) = self.s.apply(refined, "dW", at)
            _close_by_unfolding(self, w)
            return [use]
        return self.at_some(node, g, run, "R")

    def t_rewrite(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``notLess``, ``notGreaterEqual``, … (:data:`COMPARISON_REWRITES`) and ``diamondd``."""
        rw = DIAMONDD if node.name == "diamondd" else COMPARISON_REWRITES[node.name]
        return self.at_some(node, g, lambda p: apply_rewrite(self, rw, g, p), "RL")

    def t_boxTrue(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``boxTrue``: ``[a]true`` closes (Gödel, then ⊢ true)."""
        def run(p):
            f = self.s.sequent(g).at(p)
            from dl.syntax import TrueF
            if p < 0 or not (isinstance(f, Box) and isinstance(f.body, TrueF)):
                raise TacticFailed(f"boxTrue needs [a]true in the succedent, not {f}")
            (h,) = self.apply(g, "godel", p)
            self.apply(h, "close_true", len(self.s.sequent(h).succ))
            return []
        return self.at_some(node, g, run, "R")

    def t_implyRi(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``implyRi(-i, j)``: ``Γ, A ⊢ B, Δ`` becomes ``Γ ⊢ A→B, Δ`` (``cut A→B``; its use
        closes by →L and id; A and B hidden on the other branch)."""
        pos = [a for a in node.args if isinstance(a, PosArg)]
        if len(pos) not in (0, 2) or any(a.search is not None or a.sub for a in pos):
            raise self.unsupported(node, "implyRi takes two positions, or none (-1, 1)")
        pa, pb = ((self.our_position(g, pos[0].base), self.our_position(g, pos[1].base))
                  if pos else (self.our_position(g, -1), self.our_position(g, 1)))
        if pa > 0 or pb < 0:
            raise TacticFailed("implyRi needs an antecedent and a succedent position")
        seq = self.s.sequent(g)
        a, b = seq.at(pa), seq.at(pb)
        c = Imply(a, b)
        before = self.kx_sequent(g)
        show, use = self.apply(g, "cut", c, labels=["implyRi", ""])
        k = self.s.sequent(use)
        left, right = self.s.apply(use, "implyL", -(k.ante.index(c) + 1))
        _close_by_unfolding(self, left)
        _close_by_unfolding(self, right)
        h = show
        (h,) = self.apply(h, "hide", self.s.sequent(h).succ.index(b) + 1)
        (h,) = self.apply(h, "hide", -(self.s.sequent(h).ante.index(a) + 1))
        ante, succ = before
        i = succ.index(b)
        self.kx_order[h] = (tuple(f for f in ante if f != a), succ[:i] + (c,) + succ[i + 1:])
        return [h]

    def t_loopRule(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``loopRule("J", pos)``: loop induction wiping the context — ``Γ ⊢ J, Δ``,
        ``J ⊢ [a]J``, ``J ⊢ P`` (our loop rule, then weakening), in KeYmaera X's order."""
        other = [a for a in node.args if not isinstance(a, PosArg)]
        if len(other) != 1:
            raise TacticFailed("loopRule takes an invariant and a position")
        inv = self.formula(other[0], g)

        def run(p):
            init, step, post = self.apply(g, "loop", p, inv, labels=["Init", "Step", "Post"],
                                          kx=["Init", "Step", "Post"])
            out = [init]
            for h, lab in ((step, "Step"), (post, "Post")):
                (k,) = self.apply(h, "weaken", (-1,), (1,))
                self.kx_label[k] = lab
                out.append(k)
            return out
        return self.at_some(node, g, run, "R")

    def t_transformEquality(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``transformEquality("a=b", pos)``: a becomes b in the formula at pos, when real
        arithmetic proves the agreement from the first-order facts of the context (as
        ``transform``: a cut and QE)."""
        from dl.syntax import Cmp
        other = [a for a in node.args if not isinstance(a, PosArg)]
        if len(other) != 1:
            raise TacticFailed('transformEquality takes "a=b" and a position')
        eq = self.formula(other[0], g)
        if not (isinstance(eq, Cmp) and eq.op == "="):
            raise TacticFailed(f"transformEquality needs an equation, not {eq}")

        def run(p):
            a = self.s.sequent(g).at(p)
            return self._replace_by_arithmetic(g, p, _replace_term(a, eq.left, eq.right),
                                               "transformEquality")
        return self.at_some(node, g, run, "RL")

    def t_abbrv(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``abbrv("e", "x")``: name the term e by x everywhere (:func:`abbreviate`)."""
        return abbreviate(self, node, g)

    def t_compatCut(self: "Interpreter", node: Call, g: int) -> list[int]:
        """``compatCut("R", pos)``: with the ODE of pos, ``cut [x'=f&Q]R`` (Use, then Show)."""
        return self.at_some(node, g, lambda p: _compat_cut(self, node, g, self.s.sequent(g).at(p)), "RL")


AXIOM_TACTICS: dict[str, tuple[str, str]] = {
    "useAt": ("t_useAt", "RL"), "DW": ("t_DW", "RL"),
    "diffUnpackEvolDomain": ("t_diffUnpackEvolDomain", "R"), "compatCut": ("t_compatCut", "RL"),
    "abbrv": ("t_abbrv", ""), "diamondd": ("t_rewrite", "RL"), "boxTrue": ("t_boxTrue", "R"),
    "implyRi": ("t_implyRi", ""), "loopRule": ("t_loopRule", "R"),
    "transformEquality": ("t_transformEquality", "RL"),
}
AXIOM_TACTICS.update({name: ("t_rewrite", "RL") for name in COMPARISON_REWRITES})
AXIOM_TACTICS.update({name: ("t_diamond_rule", "RL") for name in DIAMOND_RULES})


def refused(node: Call) -> UnsupportedTactic | None:
    why = REFUSED.get(node.name)
    return UnsupportedTactic(node.name, node.line, node.col, why) if why else None
