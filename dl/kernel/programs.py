"""Hybrid-program axioms and rules: [:=] [:=]= [:=]∀ [:=*] [?] [;] [∪] ⟨·⟩ [] ∧, G, M, loop.

[:=] [:=*] [?] [;] [∪] and ⟨·⟩ are also axioms of differential game logic and apply to
hybrid games; []∧, <>∨, B, V→, V, G, M[] and loop are dL-only and refuse a formula that contains
a dual ``{a}^@`` (the audit and the game forms: ``dl.kernel.games``)."""
from __future__ import annotations

from dl.kernel.proof import (
    RuleError, Sequent, _box, _constant_context, _dl_only, _expect, rule,
)
from dl.semantics import all_vars, bound_vars, free_vars, rename, substitute
from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Forall, Formula, Imply, Loop,
    Not, Or, Test, Var,
)

# ───────────────────────────── hybrid program rules ─────────────────────────────

@rule
def assignb(goal: Sequent, pos: int):
    """Assignment by substitution, where admissible.
    ```
        Γ ⊢ P(θ), Δ
      ──────────────── ([:=])    P(θ) admissible: x is not bound and θ not captured in P
        Γ ⊢ [x:=θ]P(x), Δ
    ```
    (the same in the antecedent)."""
    f = _box(goal, pos, Assign, "x:=e")
    return (goal.replace(pos, substitute(f.body, {f.program.name: f.program.term})),)


@rule
def assignb_eq(goal: Sequent, pos: int):
    """Assignment as an equation; the old value of ``x`` is renamed to a fresh ``x_i``.
    ```
        Γ(x_i), x = θ(x_i) ⊢ P(x), Δ(x_i)
      ───────────────────────────────────── ([:=]=)    x_i fresh
             Γ(x) ⊢ [x:=θ(x)]P(x), Δ(x)
    ```
    In the antecedent, ``Γ, [x:=θ]P ⊢ Δ`` becomes ``Γ(x_i), x = θ(x_i), P ⊢ Δ(x_i)``."""
    f = _box(goal, pos, Assign, "x:=e")
    x, theta = f.program.name, f.program.term
    old, stem, index = _fresh(goal, x)

    def renamed(g: Formula) -> Formula:
        return rename(g, x, old) if x in all_vars(g) else g

    # Only the formulas that name x change: the sequent's index lists them (a plain pass would
    # cost as much as the antecedent is long, at every assignment of a long program).  The
    # formula at pos is replaced below, so it is not renamed (renaming it would cost a walk
    # over the whole remaining program at every assignment).
    in_ante, in_succ = goal.mentioning(x)
    skip_ante, skip_succ = (-pos - 1, None) if pos < 0 else (None, pos - 1)
    ante_changes = {i: rename(goal.ante[i], x, old) for i in in_ante if i != skip_ante}
    succ_changes = {i: rename(goal.succ[i], x, old) for i in in_succ if i != skip_succ}
    renamed_any = bool(ante_changes or succ_changes) or x in all_vars(theta)
    eq = Cmp("=", Var(x), renamed(theta))
    # the formula at pos becomes the postcondition itself, about the new value of x
    if pos > 0:
        succ_changes[pos - 1] = f.body
    else:
        ante_changes[-pos - 1] = f.body
    premise = goal._edited(ante_changes, succ_changes, ante_add=(eq,))
    # The premise names what the goal names, and old iff something was renamed ([x:=θ]P
    # names x, θ's names and P's; P stays, x and θ's names stay in eq, a renamed formula
    # trades x for old).  So the goal's record of free indices stays a lower bound, and for
    # this stem the next index is the least free one.
    if stem is not None:
        free = dict(goal._free or {})
        if renamed_any:                      # stem_index is taken now: the next free one
            index += 1
            while premise.has_name(f"{stem}_{index}"):
                index += 1
        free[stem] = index
        object.__setattr__(premise, "_free", free)
    elif goal._free is not None:
        object.__setattr__(premise, "_free", goal._free)
    return (premise,)


@rule
def assignb_forall(goal: Sequent, pos: int):
    """Assignment as a quantified equation, in place (KeYmaera X's ``[:=] assign equality``).
    ```
        Γ ⊢ ∀x (x=θ → P), Δ
      ─────────────────────── ([:=]∀)    x not free in θ
        Γ ⊢ [x:=θ]P, Δ
    ```
    (the same in the antecedent).  Unlike :func:`assignb` it needs no admissible
    substitution (``[t:=0][{t'=1}]t>=0``, where t is bound in P), and unlike
    :func:`assignb_eq` it rewrites the formula where it stands, so it can be used under a
    context by CE.

    Soundness: in a state ω, ``[x:=θ]P`` holds iff P holds in ω[x↦ω(θ)].  ``∀x (x=θ → P)``
    holds iff P holds in ω[x↦r] for every r with r = ω[x↦r](θ); as x is not free in θ,
    ω[x↦r](θ) = ω(θ), so the one such r is ω(θ) — the same condition.  The two are
    equivalent in every state, so either may replace the other on either side of ⊢ (and for
    games too: P is only evaluated in the state ω[x↦ω(θ)]).  Without the side condition it is
    false: ``[x:=x+1]x>x`` is false, ``∀x (x=x+1 → x>x)`` vacuously true."""
    f = _box(goal, pos, Assign, "x:=e")
    x, theta = f.program.name, f.program.term
    if x in free_vars(theta):
        raise RuleError(f"[:=]∀: {x} is free in {theta}, so x={theta} would speak of the new {x}")
    return (goal.replace(pos, Forall((x,), Imply(Cmp("=", Var(x), theta), f.body))),)


def _fresh(goal: Sequent, x: str) -> tuple[str, str | None, int]:
    """``fresh_name(x, goal.names())`` and, when it counted, its stem and index — counting
    from the goal's record of free indices where it has one (a program of n assignments would
    count up through n names at each), each candidate looked up in the goal's index.  The
    result is fresh because every candidate is looked up; it is fresh_name's (the least free
    index) because every index below the record is taken."""
    stem = x.split("_")[0] if "_" in x else x
    if stem == x and not goal.has_name(x):
        return x, None, 0
    index = (goal._free or {}).get(stem, 0)
    while goal.has_name(f"{stem}_{index}"):
        index += 1
    return f"{stem}_{index}", stem, index


@rule
def randomb(goal: Sequent, pos: int):
    """```
        Γ ⊢ ∀x P, Δ
      ───────────────── ([:*])
        Γ ⊢ [x:=*]P, Δ
    ```
    (the same in the antecedent)."""
    f = _box(goal, pos, AssignAny, "x:=*")
    return (goal.replace(pos, Forall((f.program.name,), f.body)),)


@rule
def testb(goal: Sequent, pos: int):
    """```
        Γ ⊢ Q→P, Δ
      ─────────────── ([?])
        Γ ⊢ [?Q]P, Δ
    ```
    (the same in the antecedent)."""
    f = _box(goal, pos, Test, "?Q")
    return (goal.replace(pos, Imply(f.program.cond, f.body)),)


@rule
def composeb(goal: Sequent, pos: int):
    """```
        Γ ⊢ [a][b]P, Δ
      ───────────────── ([;])
        Γ ⊢ [a;b]P, Δ
    ```
    (the same in the antecedent)."""
    f = _box(goal, pos, Compose, "a;b")
    return (goal.replace(pos, Box(f.program.first, Box(f.program.second, f.body))),)


@rule
def choiceb(goal: Sequent, pos: int):
    """```
        Γ ⊢ [a]P ∧ [b]P, Δ
      ───────────────────── ([++])
        Γ ⊢ [a++b]P, Δ
    ```
    (the same in the antecedent)."""
    f = _box(goal, pos, Choice, "a++b")
    return (goal.replace(pos, And(Box(f.program.left, f.body), Box(f.program.right, f.body))),)


@rule
def diamond(goal: Sequent, pos: int):
    """Duality: a diamond is a negated box of the negation.
    ```
        Γ ⊢ ¬[a]¬P, Δ
      ──────────────── (<·>)
        Γ ⊢ <a>P, Δ
    ```
    (the same in the antecedent)."""
    f = _expect(goal.at(pos), Diamond, pos, "a diamond <a>P")
    return (goal.replace(pos, Not(Box(f.program, Not(f.body)))),)


@rule
def box_and(goal: Sequent, pos: int):
    """```
        Γ ⊢ [a]P ∧ [a]Q, Δ
      ───────────────────── ([]∧)
        Γ ⊢ [a](P∧Q), Δ
    ```
    (the same in the antecedent).  ``a`` must be a hybrid system (no dual): for a system,
    ``[a]φ`` says φ holds in every state a run of ``a`` reaches, whatever φ is (also a game
    formula, which has its truth in each state), so the box distributes over ∧.  For a game
    ``a`` it does not: Angel's strategy against P need not be the one against Q."""
    f = _expect(goal.at(pos), Box, pos, "a box")
    body = _expect(f.body, And, pos, "a box of a conjunction")
    _dl_only(f.program, "box_and", "Angel's strategy against P need not be the one against Q")
    return (goal.replace(pos, And(Box(f.program, body.left), Box(f.program, body.right))),)


@rule
def diamond_or(goal: Sequent, pos: int):
    """Angel's choice of goal, for a system (the dual of []∧).
    ```
        Γ ⊢ <a>P ∨ <a>Q, Δ
      ───────────────────── (<>∨)    a a hybrid system (no dual)
        Γ ⊢ <a>(P∨Q), Δ
    ```
    (the same in the antecedent).  Derivable in dL from ⟨·⟩ and []∧:
    ``<a>(P∨Q) ↔ ¬[a](¬P∧¬Q) ↔ ¬([a]¬P ∧ [a]¬Q) ↔ <a>P ∨ <a>Q``.  Not sound for games:
    ``<{x:=0 ++ x:=1}^@>(x=0 ∨ x=1)`` holds, while Demon defeats each disjunct alone.  Only
    ``a`` must be a system: P and Q may be game formulas (each is true or false in a state)."""
    f = _expect(goal.at(pos), Diamond, pos, "a diamond")
    body = _expect(f.body, Or, pos, "a diamond of a disjunction")
    _dl_only(f.program, "diamond_or", "the dual of []∧: Demon may defeat each disjunct alone")
    return (goal.replace(pos, Or(Diamond(f.program, body.left), Diamond(f.program, body.right))),)


@rule
def box_forall(goal: Sequent, pos: int):
    """Move a universal quantifier over a box of a program that does not mention its variable.
    ```
        Γ ⊢ ∀x [a]P, Δ
      ───────────────── (B)    x does not occur in a
        Γ ⊢ [a]∀x P, Δ
    ```"""
    f = _expect(goal.at(pos), Box, pos, "a box")
    q = _expect(f.body, Forall, pos, "a box of a universal quantifier")
    if pos < 0:
        raise RuleError("box_forall applies in the succedent")
    _dl_only(f, "box_forall", "the Barcan formula fails for games")
    clash = set(q.names) & all_vars(f.program)
    if clash:
        raise RuleError(f"box_forall: the program mentions {', '.join(sorted(clash))}")
    return (goal.replace(pos, Forall(q.names, Box(f.program, q.body))),)


@rule
def box_implies_constant(goal: Sequent, pos: int):
    """An assumption the program cannot change may be assumed up front.
    ```
        Γ, A ⊢ [a]P, Δ
      ───────────────── (V→)    FV(A) ∩ BV(a) = ∅
        Γ ⊢ [a](A→P), Δ
    ```"""
    f = _expect(goal.at(pos), Box, pos, "a box")
    body = _expect(f.body, Imply, pos, "a box of an implication")
    if pos < 0:
        raise RuleError("box_implies_constant applies in the succedent")
    _dl_only(f, "box_implies_constant", "with A false it would prove [a]true, false for [?false^d]")
    if free_vars(body.left) & bound_vars(f.program):
        raise RuleError(f"box_implies_constant: {body.left} mentions variables the program changes")
    return (goal.replace(pos, Box(f.program, body.right)).add_ante(body.left),)


@rule
def vacuous(goal: Sequent, pos: int):
    """```
        Γ ⊢ P, Δ
      ─────────────── (V)    FV(P) ∩ BV(a) = ∅
        Γ ⊢ [a]P, Δ
    ```"""
    f = _expect(goal.at(pos), Box, pos, "a box")
    if pos < 0:
        raise RuleError("vacuous applies in the succedent")
    _dl_only(f, "vacuous", "P -> [?false^d]P is false")
    if free_vars(f.body) & bound_vars(f.program):
        raise RuleError("vacuous: the postcondition mentions variables the program changes")
    return (goal.replace(pos, f.body),)


@rule
def godel(goal: Sequent, pos: int):
    """Gödel generalisation, keeping the constant context.
    ```
        Γc ⊢ P, Δc
      ─────────────── (G)
        Γ ⊢ [a]P, Δ
    ```"""
    f = _expect(goal.at(pos), Box, pos, "a box")
    if pos < 0:
        raise RuleError("godel applies in the succedent")
    _dl_only(f, "godel", "[?false^d]true is false; Demon may have no move that wins at all")
    ante, succ = _constant_context(goal, pos, bound_vars(f.program))
    return (Sequent(ante, succ + (f.body,)),)


@rule
def monotone(goal: Sequent, pos: int, q: Formula):
    """Monotonicity: prove a stronger postcondition.
    ```
        Γ ⊢ [a]Q, Δ     Γc, Q ⊢ P, Δc
      ──────────────────────────────── (M[])
              Γ ⊢ [a]P, Δ
    ```"""
    f = _expect(goal.at(pos), Box, pos, "a box")
    if pos < 0:
        raise RuleError("monotone applies in the succedent")
    _dl_only(f, "monotone", "its constant context; use game_monotone")
    ante, succ = _constant_context(goal, pos, bound_vars(f.program))
    return (goal.replace(pos, Box(f.program, q)), Sequent(ante + (q,), succ + (f.body,)))


@rule
def loop(goal: Sequent, pos: int, inv: Formula):
    """Loop induction with invariant J.
    ```
        Γ ⊢ J, Δ     J, Γc ⊢ [a]J, Δc     J, Γc ⊢ P, Δc
      ──────────────────────────────────────────────────── (loop)
                        Γ ⊢ [a*]P, Δ
    ```
    Premises in order: Init, Step, Post."""
    f = _box(goal, pos, Loop, "a*")
    if pos < 0:
        raise RuleError("loop applies in the succedent")
    _dl_only(f, "loop", "its constant context; use game_loop")
    ante, succ = _constant_context(goal, pos, bound_vars(f.program))
    return (goal.replace(pos, inv),
            Sequent((inv,) + ante, (Box(f.program.body, inv),) + succ),
            Sequent((inv,) + ante, (f.body,) + succ))


