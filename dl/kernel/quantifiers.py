"""Quantifier rules: ∀R/∃L by a fresh name, ∀L/∃R by instantiation with a term."""
from __future__ import annotations

from dl.kernel.proof import RuleError, Sequent, _expect, rule
from dl.semantics import all_vars, free_vars, fresh_name, rename, substitute
from dl.syntax import Assign, Box, Exists, Forall, Formula, Term

# ───────────────────────────── quantifier rules ─────────────────────────────

def _split_quantifier(f):
    """``∀x,y P`` as (x, ∀y P); ``∀x P`` as (x, P)."""
    first, rest = f.names[0], f.names[1:]
    body = type(f)(rest, f.body) if rest else f.body
    return first, body


def _skolem(goal: Sequent, pos: int, f) -> Formula:
    x, body = _split_quantifier(f)
    others = goal.replace(pos)
    if x not in frozenset().union(*(free_vars(g) for g in (*others.ante, *others.succ))):
        return body
    y = fresh_name(x, goal.names())
    return rename(body, x, y) if x in all_vars(body) else body


@rule
def allR(goal: Sequent, pos: int):
    """```
        Γ ⊢ P(y), Δ
      ─────────────── (∀R)    y fresh (x itself, if x is not free in Γ, Δ)
        Γ ⊢ ∀x P(x), Δ
    ```"""
    f = _expect(goal.at(pos), Forall, pos, "a universal quantifier")
    if pos < 0:
        raise RuleError("allR applies in the succedent")
    return (goal.replace(pos, _skolem(goal, pos, f)),)


@rule
def existsL(goal: Sequent, pos: int):
    """```
        Γ, P(y) ⊢ Δ
      ─────────────── (∃L)    y fresh (x itself, if x is not free in Γ, Δ)
        Γ, ∃x P(x) ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Exists, pos, "an existential quantifier")
    if pos > 0:
        raise RuleError("existsL applies in the antecedent")
    return (goal.replace(pos, _skolem(goal, pos, f)),)


def _instantiate(f, t: Term) -> Formula:
    x, body = _split_quantifier(f)
    if not isinstance(t, Term):
        raise RuleError("instantiate with a term")
    return substitute(body, {x: t})  # raises SubstitutionClash on capture


@rule
def allL(goal: Sequent, pos: int, t: Term):
    """```
        Γ, P(θ) ⊢ Δ
      ─────────────── (∀L)    P(θ) admissible: no free variable of θ captured
        Γ, ∀x P(x) ⊢ Δ
    ```"""
    f = _expect(goal.at(pos), Forall, pos, "a universal quantifier")
    if pos > 0:
        raise RuleError("allL applies in the antecedent")
    return (goal.replace(pos, _instantiate(f, t)),)


@rule
def existsR(goal: Sequent, pos: int, t: Term):
    """```
        Γ ⊢ P(θ), Δ
      ─────────────── (∃R)    P(θ) admissible: no free variable of θ captured
        Γ ⊢ ∃x P(x), Δ
    ```"""
    f = _expect(goal.at(pos), Exists, pos, "an existential quantifier")
    if pos < 0:
        raise RuleError("existsR applies in the succedent")
    return (goal.replace(pos, _instantiate(f, t)),)


@rule
def existsR_assign(goal: Sequent, pos: int, t: Term):
    """Witness an existential by an assignment (works even where ``x`` is bound inside P).
    ```
        Γ ⊢ [x:=θ]P, Δ
      ───────────────── (∃R:=)
        Γ ⊢ ∃x P, Δ
    ```"""
    f = _expect(goal.at(pos), Exists, pos, "an existential quantifier")
    if pos < 0:
        raise RuleError("existsR_assign applies in the succedent")
    x, body = _split_quantifier(f)
    return (goal.replace(pos, Box(Assign(x, t), body)),)


