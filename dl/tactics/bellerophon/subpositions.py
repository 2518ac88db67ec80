"""Tactics at positions inside a formula (``solve(1.1)``, ``choiceb(1.1.0)``, ``dI(1.0)``).

KeYmaera X applies an axiom at a sub-position by proving the axiom's instance and rewriting
in context.  We do the same through the kernel's contextual rules (:mod:`dl.kernel.congruence`):
the formula ``A`` at the sub-position is replaced by ``B``, and the justification is proved
as a goal of its own **with empty context** — ``⊢ A ↔ B`` for CE, ``⊢ B → A`` for CMon (a
positive hole).  Three families:

* **equivalences** (``composeb``, ``choiceb``, ``testb``, ``assignb``, ``boxAnd``,
  ``randomb``): B is what the kernel rule makes of A at the top level; ``⊢ A ↔ B`` is proved
  by ↔R and the same rule on each side, closed propositionally;
* **chase** (:func:`chase_at`): the equivalences above, one after the other, going on into
  what each leaves as KeYmaera X's chase does; ``[x:=θ]P`` where θ cannot be substituted
  becomes ``∀x (x=θ → P)`` (kernel rule ``assignb_forall``);
* **ODE steps** that only strengthen (``dI``/``dIClose``/``diffInd``: B is ``Q → P``;
  ``solve``: B is ``∀t≥0 (Q(x(t)) → P(x(t)))`` with the ODE's polynomial solution, the
  domain checked at the end point only): ``⊢ B → A`` by dI, or by the solution cuts;
* ``solve`` where a *weaker* formula may stand (a positive hole on the left of ⊢, a
  negative one on the right): B is ``∀τ≥0 (∀σ∈[0,τ] Q(y(σ)) → P(y(τ)))``, the domain all
  along, and ``⊢ A → B`` as the antecedent solve proves it
  (:func:`~dl.tactics.bellerophon.tactics_axioms.solve_weakening_at`);
* anything else that **proves A outright** from no assumptions (``dIClose``, ``ODE``,
  ``master``, ``QE`` …): ``⊢ A ↔ true``, and A is replaced by ``true``.

A justification that does not prove rolls everything back: the step fails, never unsound.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from dl.kernel import Provable, RuleError, Sequent
from dl.kernel.congruence import subformula
from dl.semantics import bound_vars, free_vars, fresh_name, is_first_order, mentions_dual, substitute
from dl.syntax import (
    TRUE, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Exists, Forall, Formula, Imply,
    Number, ODE, Test, TrueF, Var,
)
from dl.tactics.bellerophon.syntax import Call, PosArg
from dl.tactics.core import TacticFailed

if TYPE_CHECKING:
    from dl.tactics.bellerophon.interpreter import Interpreter

#: tactic name -> the kernel rule whose top-level step is an equivalence A ↔ B
EQUIVALENCE_RULES = {"composeb": "composeb", "choiceb": "choiceb", "testb": "testb",
                     "assignb": "assignb", "boxAnd": "box_and", "randomb": "randomb",
                     "diamondOr": "diamond_or",
                     # the game and diamond axioms (dl.kernel.games), equivalences too
                     "dualDirectb": "dualb", "dualDirectd": "duald", "assignd": "assignd", "randomd": "randomd",
                     "testd": "testd", "composed": "composed", "choiced": "choiced",
                     "iterated": "loop_unfold", "iterateb": "loop_unfold",
                     "iterate": "loop_unfold"}
_DI = ("dI", "dIClose", "diffInd", "dIRule")


def our_path(f: Formula, kx_path: tuple[int, ...]) -> tuple[int, ...]:
    """KeYmaera X's path into ``f`` as a path of our syntax tree.  KeYmaera X's quantifiers
    bind one variable each, ours several: ``\\forall x \\forall y P`` is one node here, so the
    extra ``0`` steps into the inner quantifiers are absorbed."""
    out: list[int] = []
    steps = list(kx_path)
    while steps:
        i = steps.pop(0)
        if isinstance(f, (Forall, Exists)) and i == 0:
            for _ in range(len(f.names) - 1):
                if not steps or steps.pop(0) != 0:
                    raise TacticFailed(f"the sub-position points between the variables of {f}")
        out.append(i)
        try:
            f, _ = subformula(f, (i,))
        except RuleError as exc:
            raise TacticFailed(str(exc)) from None
    return tuple(out)


def run_at_subposition(it: "Interpreter", node: Call, g: int, pos: PosArg) -> list[int]:
    """Run the tactic ``node`` at the sub-position ``pos`` of goal ``g``."""
    p = it.our_position(g, pos.base)
    whole = it.s.sequent(g).at(p)
    path = our_path(whole, pos.sub)
    a, polarity = subformula(whole, path)
    name = node.name
    from dl.tactics.bellerophon.tactics_axioms import subposition_rewrite
    from dl.tactics.bellerophon.tactics_kx5 import PROP_REWRITES, prop_rewrite
    done = subposition_rewrite(it, node, g, p, path)
    if done is not None:
        return done
    if name in PROP_REWRITES:
        return prop_rewrite(it, name, g, p, path)
    if name in ("chase", "chaseAt"):
        return [chase_at(it, g, p, path, it._program_constants())]
    if name in ("assignb", "assignEquality", "assignbeq") and isinstance(a, Box) \
            and isinstance(a.program, Assign):
        return [_assign_at(it, g, p, path, a, substitute_first=(name == "assignb"))[0]]
    if name in EQUIVALENCE_RULES:
        return _by_equivalence(it, g, p, path, a, EQUIVALENCE_RULES[name])
    if name == "solve" or name == "solveEnd":
        if polarity == 0:
            raise it.unsupported(node, "solve at a sub-position below ↔")
        if (polarity > 0) == (p < 0):             # a weaker formula may replace the box
            from dl.tactics.bellerophon.tactics_axioms import solve_weakening_at
            return solve_weakening_at(it, g, p, path)
        return _by_solution(it, g, p, path, a)
    if name in _DI and isinstance(a, Box) and isinstance(a.program, ODE) and polarity > 0 and p > 0:
        try:
            with it.s.attempt():
                return _by_dI(it, g, p, path, a)
        except TacticFailed:
            if name != "dIClose":
                raise
    if name in ("GV", "V") and isinstance(a, Box) and polarity > 0 and p > 0 \
            and not mentions_dual(a) and not (free_vars(a.body) & bound_vars(a.program)):
        return _by_vacuity(it, g, p, path, a)
    return _by_closing(it, node, g, p, path, a)


def _by_vacuity(it, g, p, path, a) -> list[int]:
    """``[b]Q`` at a positive sub-position, b changing no variable of Q: Q stands in its
    place (CMon, its premise ``⊢ Q → [b]Q`` by →R, V and id), as KeYmaera X's V/GV there."""
    main, side = it.apply(g, "CMon", p, path, a.body, labels=["", "V at a sub-position"])
    (h,) = it.apply(side, "implyR", 1)
    (h,) = it.apply(h, "vacuous", 1)
    it.apply(h, "close", -1, 1)
    return [main]


def _by_equivalence(it, g, p, path, a, rule) -> list[int]:
    try:
        (b_seq,) = Provable.start(Sequent((), (a,))).apply(0, rule, 1).subgoals
    except (RuleError, ValueError) as exc:
        raise TacticFailed(str(exc)) from None
    if b_seq.ante or len(b_seq.succ) != 1:
        raise TacticFailed(f"{rule} on {a} is not a rewrite in place")
    b = b_seq.succ[0]
    main, side = it.apply(g, "CE", p, path, b, labels=["", f"{rule} as an equivalence"])
    left, right = it.apply(side, "equivR", 1)          # A ⊢ B   and   B ⊢ A
    (h,) = it.apply(left, rule, -1)
    _close_prop(it, h)
    (h,) = it.apply(right, rule, 1)
    _close_prop(it, h)
    return [main]


#: the chase's rewrite of ``[a]P`` or ``<a>P`` by the kind of ``a``, and where in what the
#: rewrite leaves the chase goes on (KeYmaera X's recursors: ``[a;b]P`` → ``[a][b]P`` chased
#: inside first, then as a whole; a choice's two conjuncts / disjuncts; the right of a test's
#: ``→`` / ``∧``; the body of ``[x:=*]``'s ``∀``).  An assignment is :func:`_assign_at`; a loop,
#: an ODE and a dual stop the chase.
_CHASE = {(Box, Compose): ("composeb", ((1,), ())), (Box, Choice): ("choiceb", ((0,), (1,))),
          (Box, Test): ("testb", ((1,),)), (Box, AssignAny): ("randomb", ((0,),)),
          (Diamond, Compose): ("composed", ((1,), ())), (Diamond, Choice): ("choiced", ((0,), (1,))),
          (Diamond, Test): ("testd", ((1,),)), (Diamond, AssignAny): ("randomd", ((0,),)),
          (Diamond, Assign): ("assignd", ((),))}


def chase_at(it, g: int, p: int, path: tuple[int, ...], constants=frozenset()) -> int:
    """KeYmaera X's ``chase`` at the sub-position ``path`` of the formula at ``p``: rewrite
    there by the programs' equivalence axioms and go on into what each leaves, as far as it
    goes without splitting the goal.  Each rewrite is a CE whose ``A ↔ B`` is proved by the
    kernel rule on both sides (:func:`_by_equivalence`); a program that is an archive's
    ``HP`` definition not ``expand``-ed is a program constant, stepped over (as in
    :meth:`t_chase`).  Returns the goal at the end; a step that does not apply stops there."""
    def go(h: int, path: tuple[int, ...], budget: list[int]) -> int:
        while budget[0] > 0:
            budget[0] -= 1
            f, _ = subformula(it.s.sequent(h).at(p), path)
            if not isinstance(f, (Box, Diamond)):
                return h
            a = f.program
            if a in constants:
                return go(h, path + (1,), budget)
            if isinstance(f, Box) and isinstance(a, Assign):
                try:
                    with it.s.attempt():
                        h, substituted = _assign_at(it, h, p, path, f, substitute_first=True)
                except TacticFailed:
                    return h
                if substituted:
                    continue                       # chase what P(θ) is
                return go(h, path + (0, 1), budget)     # ∀x (x=θ → P): on with P
            step = _CHASE.get((type(f), type(a)))
            if step is None:
                return h
            rule, next_paths = step
            try:
                with it.s.attempt():
                    (h,) = _by_equivalence(it, h, p, path, f, rule)
            except TacticFailed:
                return h
            for sub in next_paths[:-1]:
                h = go(h, path + sub, budget)
            if next_paths[-1] != ():
                path = path + next_paths[-1]       # the last place to go on: this loop
        return h
    return go(g, path, [400])


def chase_top(it, g: int, p: int, constants=frozenset()) -> int:
    """``chase`` of the box or diamond at the top of position ``p``.  The steps there are the
    kernel rules themselves; an assignment that cannot be substituted becomes an equation
    (``assignb_eq``, the old value renamed), and a sequence is executed from its first
    program on.  Where a step leaves a formula with programs below a connective (a choice's
    ``∧``, a test's ``→``, ``[x:=*]``'s ``∀``) the chase goes on there (:func:`chase_at`)."""
    h = g
    for _ in range(400):
        f = it.s.sequent(h).at(p)
        if not isinstance(f, (Box, Diamond)):
            return h
        a = f.program
        if a in constants:
            return chase_at(it, h, p, (1,), constants)
        if isinstance(f, Box) and isinstance(a, Assign):
            try:
                with it.s.attempt():
                    (h,) = it.apply(h, "assignb", p)
            except TacticFailed:
                (h,) = it.apply(h, "assignb_eq", p)
            continue
        step = _CHASE.get((type(f), type(a)))
        if step is None:
            return h
        rule, next_paths = step
        try:
            with it.s.attempt():
                (h,) = it.apply(h, rule, p)
        except TacticFailed:
            return h
        if rule in ("composeb", "composed") or next_paths == ((),):
            continue                               # [a][b]P: on with [a] at the top
        for sub in next_paths:
            h = chase_at(it, h, p, sub, constants)
        return h
    return h


def sub_paths(f: Formula, stop, here: tuple[int, ...] = ()):
    """The paths (below formula connectives, quantifiers and postconditions) of the outermost
    proper sub-formulas of ``f`` for which ``stop`` holds, left to right."""
    if stop(f):
        if here:
            yield here
        return
    for i in (0, 1):
        try:
            child, _ = subformula(f, (i,))
        except RuleError:
            continue
        yield from sub_paths(child, stop, here + (i,))


def modal_paths(f: Formula):
    """The paths of the outermost boxes and diamonds of ``f`` (below formula connectives and
    quantifiers only), left to right."""
    return sub_paths(f, lambda h: isinstance(h, (Box, Diamond)))


def _assign_at(it, g, p, path, a: Box, substitute_first: bool) -> tuple[int, bool]:
    """``[x:=θ]P`` at a sub-position: by substitution where admissible (``assignb``), else
    as ``∀x (x=θ → P)`` (KeYmaera X's assignEquality, the kernel's ``assignb_forall``).
    Returns the goal and whether θ was substituted."""
    if substitute_first:
        try:
            with it.s.attempt():
                (h,) = _by_equivalence(it, g, p, path, a, "assignb")
                return h, True
        except TacticFailed:
            pass
    (h,) = _by_equivalence(it, g, p, path, a, "assignb_forall")
    return h, False


def _close_prop(it, h) -> None:
    from dl.tactics.bellerophon.tactics import _prop_step
    work = [h]
    for _ in range(200):
        if not work:
            return
        k = work.pop(0)
        new = _prop_step(it, k)
        if new is None:
            raise TacticFailed(f"the rewrite does not close: {it.s.sequent(k)}")
        work[:0] = new
    raise TacticFailed("the rewrite does not close")


def _by_dI(it, g, p, path, a: Box) -> list[int]:
    """``[x'=f&Q]P`` ← ``Q → P`` when the derivative condition holds everywhere in Q."""
    ode: ODE = a.program
    b = a.body if isinstance(ode.domain, TrueF) else Imply(ode.domain, a.body)
    main, side = it.apply(g, "CMon", p, path, b, labels=["", "dI at a sub-position"])
    (h,) = it.apply(side, "implyR", 1)
    init, step = it.apply(h, "dI", 1, labels=["dI init", "dI step"])
    it.close_qe([init, step])
    return [main]


def _by_solution(it, g, p, path, a) -> list[int]:
    """``[x'=f&Q]P`` ← ``∀t (t≥0 → (Q → P)(x(t)))``: P and Q at the end of every run, which
    implies the box because the end point of each run is on the solution."""
    from dl.arith import sympy_bridge
    from dl.tactics.auto import _solution_cuts

    if not (isinstance(a, Box) and isinstance(a.program, ODE)):
        raise TacticFailed(f"{a} is not [x'=f&Q]P")
    ode: ODE = a.program
    if not (is_first_order(a.body) and is_first_order(ode.domain)):
        raise TacticFailed("solve at a sub-position needs a first-order postcondition")
    names = set(it.s.sequent(g).names())
    t = fresh_name("t", names)
    sol = sympy_bridge.polynomial_solution(ode, t, {x: x for x in ode.variables})
    if sol is None:
        raise TacticFailed("no polynomial solution")
    at_t = substitute(Imply(ode.domain, a.body) if not isinstance(ode.domain, TrueF) else a.body,
                      sol)
    b = Forall((t,), Imply(Cmp(">=", Var(t), Number(0)), at_t))
    main, side = it.apply(g, "CMon", p, path, b, labels=["", "solve at a sub-position"])
    (h,) = it.apply(side, "implyR", 1)                 # B ⊢ [x'=f&Q]P
    # B speaks of the initial state: restate it about ghosts x0 = x, which the ODE keeps
    initial = {}
    for x in ode.variables:
        x0 = fresh_name(x, names | {t})
        names.add(x0)
        initial[x] = x0
        (h,) = it.apply(h, "ghost", x0, Var(x))
    b0 = substitute(b, {x: Var(x0) for x, x0 in initial.items()})
    show, h = it.apply(h, "cut", b0, labels=["solve: the solution from the start", ""])
    # show: B, x0=x ⊢ B(x0): fix t, instantiate B with it, arithmetic
    (k,) = it.apply(show, "allR", len(it.s.sequent(show).succ))
    t1 = _instantiated_name(it.s.sequent(k), b0, t)
    bpos = -(it.s.sequent(k).ante.index(b) + 1)
    (k,) = it.apply(k, "allL", bpos, Var(t1))
    it.close_qe([k])
    (h,) = it.apply(h, "hide", -(it.s.sequent(h).ante.index(b) + 1))
    h = _solution_cuts(it.s, h, 1)
    clock = _clock_of(it.s.sequent(h).at(1), ode)
    (h,) = it.apply(h, "dW", 1, labels=["solve: at the end point"])
    (h,) = it.apply(h, "allL", -(it.s.sequent(h).ante.index(b0) + 1), Var(clock))
    it.close_qe([h])
    return [main]


def _instantiated_name(seq: Sequent, b0: Forall, t: str) -> str:
    """The variable allR chose for ``t`` (the one free in the new succedent formula)."""
    inner = seq.succ[-1]
    fresh = free_vars(inner) - free_vars(b0)
    if len(fresh) != 1:
        raise TacticFailed("solve: cannot find the instantiated time")
    return next(iter(fresh))


def _clock_of(f: Formula, ode: ODE) -> str:
    """The clock the solution cuts added to the ODE (the one new variable, ``s' = 1``)."""
    new = [x for x, rhs in f.program.equations if x not in ode.variables]
    if len(new) != 1:
        raise TacticFailed("solve: no clock after the solution cuts")
    return new[0]


def _by_closing(it, node: Call, g, p, path, a) -> list[int]:
    """The tactic proves A with no assumptions: A ↔ true, and A becomes true."""
    main, side = it.apply(g, "CE", p, path, TRUE, labels=["", f"{node.name} at a sub-position"])
    left, right = it.apply(side, "equivR", 1)          # A ⊢ true   and   true ⊢ A
    it.apply(left, "close_true", 1)
    (h,) = it.apply(right, "hide", -1)
    top = Call(node.name, tuple(x for x in node.args if not isinstance(x, PosArg))
               + (PosArg(1, line=node.line, col=node.col),), node.line, node.col)
    left_open = it.run(top, [h])
    try:            # what is left may be closed propositionally (GV on [a]true leaves ⊢ true)
        for k in left_open:
            _close_prop(it, k)
    except TacticFailed:
        raise TacticFailed(f"{node.name} does not prove {a} on its own (needed at a sub-position)") from None
    return [main]


# ───────────────────────── 'R=="…#A#…": a search with a marked sub-formula ─────────────────────────

def resolve_marked(it: "Interpreter", node: Call, g: int) -> Call:
    """``'R=="P(#A#)"`` names the formula ``P(A)`` on the right and, inside it, the marked
    ``A``: the call with that search replaced by the numeric sub-position it denotes."""
    args = list(node.args)
    for k, a in enumerate(args):
        if not (isinstance(a, PosArg) and a.formula is not None and "#" in a.formula.text):
            continue
        text = a.formula.text
        if text.count("#") != 2:
            raise it.unsupported(node, "a search formula marks one sub-formula with two #")
        i, j = text.index("#"), text.rindex("#")
        # the marks group what they enclose, as parentheses would: in ``[a]#true&P#`` the
        # marked formula is the box's postcondition true&P (without them [a]true & P)
        grouped = text[:i] + "(" + text[i + 1:j] + ")" + text[j + 1:]
        whole = it.formula(type(a.formula)(grouped, a.formula.line, a.formula.col), g)
        marked = it.formula(type(a.formula)(text[i + 1:j], a.formula.line, a.formula.col + i + 1), g)
        kante, ksucc = it.kx_sequent(g)
        side, sign = (ksucc, 1) if a.search.startswith("R") else (kante, -1)
        if a.search in ("Rlast", "Llast"):
            indices = [len(side) - 1] if side else []
        else:
            indices = range(len(side))
        for n in indices:
            if side[n] == whole:
                paths = list(_paths_to(whole, marked))
                if not paths:
                    raise TacticFailed(f"the marked {text[i + 1:j]} is not a sub-formula")
                sub = _kx_path(whole, paths[0])
                args[k] = PosArg(sign * (n + 1), sub, line=a.line, col=a.col) if sub else \
                    PosArg(sign * (n + 1), line=a.line, col=a.col)
                break
        else:
            raise TacticFailed(f"no formula {text.replace('#', '')} on the "
                               f"{'right' if sign > 0 else 'left'}")
    return Call(node.name, tuple(args), node.line, node.col)


def _paths_to(f: Formula, target: Formula, here: tuple[int, ...] = ()):
    """Our paths (pre-order, outermost first) at which ``target`` occurs in ``f``."""
    if f == target:
        yield here
    for i in (0, 1):
        try:
            child, _ = subformula(f, (i,))
        except RuleError:
            continue
        yield from _paths_to(child, target, here + (i,))


def _kx_path(f: Formula, path: tuple[int, ...]) -> tuple[int, ...]:
    """Our path as KeYmaera X numbers it (one quantifier per variable)."""
    out: list[int] = []
    for i in path:
        if isinstance(f, (Forall, Exists)):
            out.extend([0] * (len(f.names) - 1))
        out.append(i)
        f, _ = subformula(f, (i,))
    return tuple(out)
