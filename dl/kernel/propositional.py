"""Structural and propositional rules: close, hide, cut, ghost, and the left/right rules of ¬ ∧ ∨ → ↔."""
from __future__ import annotations

from dl.kernel.proof import RuleError, Sequent, _expect, rule
from dl.semantics import all_vars
from dl.syntax import And, Cmp, Equiv, FalseF, Formula, Imply, Not, Or, Term, TrueF, Var

# ───────────────────────────── structural rules ─────────────────────────────

@rule
def close(goal: Sequent, ante_pos: int, succ_pos: int):
    """Identity: a formula on both sides.
    ```
      ─────────────── (id)
        Γ, P ⊢ P, Δ
    ```"""
    if ante_pos >= 0 or succ_pos <= 0:
        raise RuleError("close needs an antecedent (negative) and a succedent (positive) position")
    if goal.at(ante_pos) != goal.at(succ_pos):
        raise RuleError(f"close: {goal.at(ante_pos)} and {goal.at(succ_pos)} differ")
    return ()


@rule
def close_true(goal: Sequent, pos: int):
    """```
      ────────────── (⊤R)
        Γ ⊢ true, Δ
    ```"""
    if pos <= 0 or not isinstance(goal.at(pos), TrueF):
        raise RuleError("close_true needs `true` in the succedent")
    return ()


@rule
def close_false(goal: Sequent, pos: int):
    """```
      ─────────────── (⊥L)
        Γ, false ⊢ Δ
    ```"""
    if pos >= 0 or not isinstance(goal.at(pos), FalseF):
        raise RuleError("close_false needs `false` in the antecedent")
    return ()


@rule
def hide(goal: Sequent, pos: int):
    """Weakening: drop a formula.
    ```
        Γ ⊢ Δ            Γ ⊢ Δ
      ─────────── (WL) ─────────── (WR)
        Γ, P ⊢ Δ         Γ ⊢ P, Δ
    ```"""
    return (goal.replace(pos),)


def _kept(positions, side: tuple[Formula, ...], sign: int, what: str) -> tuple[Formula, ...]:
    """The formulas of ``side`` at ``positions`` (sign -1: antecedent positions -1, -2, …;
    +1: succedent positions 1, 2, …), in the sequent's order."""
    # a tuple, not a list: the arguments are recorded in the proof's steps and must not
    # change after the rule has checked them
    if not isinstance(positions, tuple):
        raise RuleError(f"weaken: the kept {what} positions are a tuple of positions")
    seen = set()
    for p in positions:
        if type(p) is not int:             # bool is an int subclass; True is no position
            raise RuleError(f"weaken: {p!r} is not a position")
        if p * sign <= 0 or p * sign > len(side):
            raise RuleError(f"weaken: no {what} formula at position {p} in a sequent with "
                            f"{len(side)} {what} formulas")
        if p in seen:
            raise RuleError(f"weaken: position {p} is listed twice")
        seen.add(p)
    return tuple(side[i] for i in sorted(p * sign - 1 for p in positions))


@rule
def weaken(goal: Sequent, keep_ante: tuple[int, ...], keep_succ: tuple[int, ...]):
    """Weakening to a sub-sequent in one step: keep only the formulas at the listed positions.
    ```
         Γ' ⊢ Δ'
      ───────────── (W)    Γ' ⊆ Γ, Δ' ⊆ Δ: the formulas at the antecedent positions
         Γ ⊢ Δ             ``keep_ante`` (-1, -2, …) and the succedent positions ``keep_succ``
                           (1, 2, …), each listed once, in their order in Γ and Δ
    ```
    The same as one ``hide`` (WL / WR) for each formula left out; one step instead of one
    per formula, each of which built a new sequent (quadratic in the context's size)."""
    ante = _kept(keep_ante, goal.ante, -1, "antecedent")
    succ = _kept(keep_succ, goal.succ, 1, "succedent")
    return (Sequent(ante, succ),)


@rule
def cut(goal: Sequent, c: Formula):
    """```
        Γ ⊢ C, Δ     Γ, C ⊢ Δ
      ───────────────────────── (cut)
               Γ ⊢ Δ
    ```
    The first premise shows the cut formula, the second uses it."""
    if not isinstance(c, Formula):
        raise RuleError("cut needs a formula")
    return (goal.add_succ(c), goal.add_ante(c))


@rule
def ghost(goal: Sequent, name: str, value: Term):
    """Discrete ghost: name the current value of a term by a fresh variable.
    ```
        Γ, z = e ⊢ Δ
      ──────────────── (iG)    z fresh: in no formula of the sequent, not in e
           Γ ⊢ Δ
    ```"""
    if name in goal.names() or name in all_vars(value):
        raise RuleError(f"ghost: {name} is not fresh")
    return (goal.add_ante(Cmp("=", Var(name), value)),)


# ───────────────────────────── propositional rules ─────────────────────────────

@rule
def notL(goal: Sequent, pos: int):
    """```
        Γ ⊢ P, Δ
      ──────────── (¬L)
       Γ, ¬P ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Not, pos, "a negation")
    if pos > 0:
        raise RuleError("notL applies in the antecedent")
    return (goal.replace(pos).add_succ(f.arg),)


@rule
def notR(goal: Sequent, pos: int):
    """```
        Γ, P ⊢ Δ
      ──────────── (¬R)
       Γ ⊢ ¬P, Δ
    ```"""
    f = _expect(goal.at(pos), Not, pos, "a negation")
    if pos < 0:
        raise RuleError("notR applies in the succedent")
    return (goal.replace(pos).add_ante(f.arg),)


@rule
def andL(goal: Sequent, pos: int):
    """```
        Γ, P, Q ⊢ Δ
      ─────────────── (∧L)
        Γ, P∧Q ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), And, pos, "a conjunction")
    if pos > 0:
        raise RuleError("andL applies in the antecedent")
    return (goal.replace(pos, f.left, f.right),)


@rule
def andR(goal: Sequent, pos: int):
    """```
        Γ ⊢ P, Δ     Γ ⊢ Q, Δ
      ───────────────────────── (∧R)
            Γ ⊢ P∧Q, Δ
    ```"""
    f = _expect(goal.at(pos), And, pos, "a conjunction")
    if pos < 0:
        raise RuleError("andR applies in the succedent")
    return (goal.replace(pos, f.left), goal.replace(pos, f.right))


@rule
def orL(goal: Sequent, pos: int):
    """```
        Γ, P ⊢ Δ     Γ, Q ⊢ Δ
      ───────────────────────── (∨L)
            Γ, P∨Q ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Or, pos, "a disjunction")
    if pos > 0:
        raise RuleError("orL applies in the antecedent")
    return (goal.replace(pos, f.left), goal.replace(pos, f.right))


@rule
def orR(goal: Sequent, pos: int):
    """```
        Γ ⊢ P, Q, Δ
      ─────────────── (∨R)
        Γ ⊢ P∨Q, Δ
    ```"""
    f = _expect(goal.at(pos), Or, pos, "a disjunction")
    if pos < 0:
        raise RuleError("orR applies in the succedent")
    return (goal.replace(pos, f.left, f.right),)


@rule
def implyL(goal: Sequent, pos: int):
    """```
        Γ ⊢ P, Δ     Γ, Q ⊢ Δ
      ───────────────────────── (→L)
            Γ, P→Q ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Imply, pos, "an implication")
    if pos > 0:
        raise RuleError("implyL applies in the antecedent")
    rest = goal.replace(pos)
    return (rest.add_succ(f.left), rest.add_ante(f.right))


@rule
def implyR(goal: Sequent, pos: int):
    """```
        Γ, P ⊢ Q, Δ
      ─────────────── (→R)
        Γ ⊢ P→Q, Δ
    ```"""
    f = _expect(goal.at(pos), Imply, pos, "an implication")
    if pos < 0:
        raise RuleError("implyR applies in the succedent")
    return (goal.replace(pos, f.right).add_ante(f.left),)


@rule
def equivL(goal: Sequent, pos: int):
    """```
        Γ, P∧Q ⊢ Δ     Γ, ¬P∧¬Q ⊢ Δ
      ─────────────────────────────── (↔L)
                Γ, P↔Q ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Equiv, pos, "an equivalence")
    if pos > 0:
        raise RuleError("equivL applies in the antecedent")
    return (goal.replace(pos, And(f.left, f.right)),
            goal.replace(pos, And(Not(f.left), Not(f.right))))


@rule
def equivR(goal: Sequent, pos: int):
    """```
        Γ, P ⊢ Q, Δ     Γ, Q ⊢ P, Δ
      ─────────────────────────────── (↔R)
                Γ ⊢ P↔Q, Δ
    ```"""
    f = _expect(goal.at(pos), Equiv, pos, "an equivalence")
    if pos < 0:
        raise RuleError("equivR applies in the succedent")
    rest = goal.replace(pos)
    return (rest.add_ante(f.left).add_succ(f.right), rest.add_ante(f.right).add_succ(f.left))


