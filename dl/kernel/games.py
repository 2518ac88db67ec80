"""Hybrid games (differential game logic, dGL): the rules that stay sound when a program
contains the dual ``{a}^@``, and the audit of every other kernel rule.

Semantics (Platzer, *Differential Game Logic*, ACM TOCL 17(1), 2015).  A hybrid game is
played by Angel and Demon; ``<a>P`` says Angel has a winning strategy to reach a state
where ``P`` holds (or Demon fails a test of his), ``[a]P`` that Demon has one.  In ``a``
itself every choice is Angel's: ``a ∪ b`` she picks a branch, ``a*`` she decides after each
round whether to repeat (but must stop eventually: the winning region of ``a*`` is a
*least* fixpoint), ``x'=f&Q`` she picks the duration, ``x:=*`` she picks the value, and a
failed test ``?Q`` loses the game for her.  ``a^d`` swaps the roles.  Hence, with X the
winning region of the postcondition, ``[a]`` is Demon's view of the same game:

    [x:=e]P ↔ P(e)     [x:=*]P ↔ ∀x P     [?Q]P ↔ (Q → P)     [a;b]P ↔ [a][b]P
    [a∪b]P ↔ [a]P ∧ [b]P     [a*]P ↔ P ∧ [a][a*]P     [a^d]P ↔ <a>P
    <a>P ↔ ¬[a]¬P   (determinacy: exactly one player has a winning strategy)

These are dL's axioms, read for games, and the kernel's ``assignb``, ``assignb_eq``,
``randomb``, ``testb``, ``composeb``, ``choiceb`` and ``diamond`` apply to games unchanged.
What fails for games is everything that rests on the program having *runs* whose end
states are all quantified over: the Gödel rule (``[?false^d]true`` is false — Demon
fails his test), the K axiom and ``[a](P∧Q) ↔ [a]P∧[a]Q`` (Angel's strategy against one
conjunct need not be the one against the other), vacuity ``P → [a]P`` (the same
``[?false^d]P``), Barcan ``∀x[a]P → [a]∀xP``, and the induction axiom I, whose proof uses G.
Monotonicity (M: from ``P → Q`` infer ``[a]P → [a]Q``) and the loop rule *without a
context* (from the fixpoint: J ⊆ X ∩ ς(J) implies J ⊆ [a*]X) stay.

Audit of every rule of ``dl/kernel`` (what each does when a game is involved):

* ``propositional`` (close, close_true, close_false, hide, weaken, cut, ghost, notL … equivR)
  and ``quantifiers`` (allR, existsL, allL, existsR, existsR_assign): sound for games
  unchanged — dGL is a classical first-order logic over states; they never look inside a
  modality.  ``ghost`` and ``allR``/``existsL`` need fresh names: ``all_vars`` reads games.
* ``arithmetic.qe``: weakens every formula that is not first-order (a game formula never
  is) before asking the oracle — sound.
* ``congruence`` (CE, CMon): dGL is compositional (CE) and ``[a]``, ``<a>`` are monotone
  for games too (M), and both leave their justification with an empty context — sound.
  ``abbreviate`` never replaces inside a modality whose game may change a variable of the
  term (``bound_vars`` reads duals), so every replaced occurrence has its value at the top,
  whoever plays — sound.
* ``programs``: ``assignb``, ``assignb_eq`` (a uniform renaming of the context),
  ``assignb_forall`` (P is evaluated in the one state ω[x↦θ] either way), ``randomb``,
  ``testb``, ``composeb``, ``choiceb``, ``diamond`` are dGL axioms — sound for games.
  ``box_and``, ``diamond_or``, ``box_forall``, ``box_implies_constant``, ``vacuous``, ``godel``,
  ``monotone`` (its constant context) and ``loop`` (its constant context) are dL-only:
  each refuses, with the reason, when the formula it acts on contains a dual; the game
  forms are :func:`game_monotone` and :func:`game_loop` here.  ``box_and`` and
  ``diamond_or`` look at the program only: a dual-free program's box is "in every state a
  run reaches", which distributes over ∧ whatever the postconditions are, game formulas
  included (the finite model checks it, ``tests/test_kernel_games.py``).
* every rule that keeps a *constant context* (``godel``, ``monotone``, ``loop``, ``dW``,
  ``dI``, ``dbx``, ``barrier``, ``dRI``, ``dbx_rational``, ``real_induction``): a context formula that contains a game is left out of
  the context (``proof._constant``) — a weakening, so no rule relies on the truth of a game
  formula being preserved, whatever the bound-effect lemma would allow.
* ``ode`` (dW, dC, dI, dG, dropODE, dbx, barrier), ``ode_invariance`` (dRI, dbx_rational,
  real_induction: through ``ode._ode``) and ``ode_diamond`` (diamond_solve, diamond_refine,
  diamond_ghost): an ODE is an atomic game whose only choice, its duration,
  is Angel's — ``[x'=f&Q]P`` and ``<x'=f&Q>P`` mean what they mean in dL.  These rules
  refuse when the modal formula they act on contains a dual anywhere (in the domain or
  the postcondition), so each of them reads a dL formula exactly as before.

The rules of this module are sound for games and for systems alike; those that would need
a context either keep the goal's context only where the goal itself is reduced by an
equivalence, or have none (their premises are valid formulas, as in dGL's proof calculus).
"""
from __future__ import annotations

from dl.kernel.proof import RuleError, Sequent, _expect, _Message, rule
from dl.semantics import all_vars, free_vars, substitute
from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Dual, Exists, Formula, Loop,
    Minus, Not, Number, Or, Test, Var, check_name,
)


def _diamond(goal: Sequent, pos: int, kind, what: str) -> Diamond:
    f = goal.at(pos)
    if not isinstance(f, Diamond):
        raise RuleError(_Message("position {} holds {}, not a diamond <{}>P", pos, f, what))
    if not isinstance(f.program, kind):
        raise RuleError(_Message("position {} holds <{}>…, not <{}>…", pos, f.program, what))
    return f


def _modal(goal: Sequent, pos: int, kind, what: str) -> Box | Diamond:
    f = goal.at(pos)
    if not isinstance(f, (Box, Diamond)) or not isinstance(f.program, kind):
        raise RuleError(_Message("position {} holds {}, not [{}]P or <{}>P", pos, f, what, what))
    return f


# ───────────────────────────── the dual ─────────────────────────────

@rule
def dualb(goal: Sequent, pos: int):
    """The dual game swaps the players.
    ```
        Γ ⊢ <a>P, Δ
      ─────────────── ([^d])     [a^d]P ↔ <a>P
        Γ ⊢ [a^d]P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = goal.at(pos)
    if not isinstance(f, Box) or not isinstance(f.program, Dual):
        raise RuleError(_Message("position {} holds {}, not [{{a}}^@]P", pos, f))
    return (goal.replace(pos, Diamond(f.program.body, f.body)),)


@rule
def duald(goal: Sequent, pos: int):
    """```
        Γ ⊢ [a]P, Δ
      ─────────────── (<^d>)     <a^d>P ↔ [a]P
        Γ ⊢ <a^d>P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, Dual, "{a}^@")
    return (goal.replace(pos, Box(f.program.body, f.body)),)


@rule
def box_dual(goal: Sequent, pos: int):
    """Determinacy, read from the box: Demon wins P iff Angel cannot win ¬P.
    ```
        Γ ⊢ ¬<a>¬P, Δ
      ──────────────── ([·])     [a]P ↔ ¬<a>¬P  (dGL's determinacy; in dL, duality)
        Γ ⊢ [a]P, Δ
    ```
    (an equivalence: the same in the antecedent).  The converse of ``diamond``."""
    f = _expect(goal.at(pos), Box, pos, "a box [a]P")
    return (goal.replace(pos, Not(Diamond(f.program, Not(f.body)))),)


# ───────────────────────────── Angel's moves: the diamond axioms ─────────────────────────────

@rule
def assignd(goal: Sequent, pos: int):
    """```
        Γ ⊢ P(θ), Δ
      ───────────────── (<:=>)    P(θ) admissible: x is not bound and θ not captured in P
        Γ ⊢ <x:=θ>P(x), Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, Assign, "x:=e")
    return (goal.replace(pos, substitute(f.body, {f.program.name: f.program.term})),)


@rule
def randomd(goal: Sequent, pos: int):
    """Angel picks the value.
    ```
        Γ ⊢ ∃x P, Δ
      ───────────────── (<:*>)
        Γ ⊢ <x:=*>P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, AssignAny, "x:=*")
    return (goal.replace(pos, Exists((f.program.name,), f.body)),)


@rule
def testd(goal: Sequent, pos: int):
    """Angel must pass her test.
    ```
        Γ ⊢ Q ∧ P, Δ
      ──────────────── (<?>)
        Γ ⊢ <?Q>P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, Test, "?Q")
    return (goal.replace(pos, And(f.program.cond, f.body)),)


@rule
def composed(goal: Sequent, pos: int):
    """```
        Γ ⊢ <a><b>P, Δ
      ───────────────── (<;>)
        Γ ⊢ <a;b>P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, Compose, "a;b")
    return (goal.replace(pos, Diamond(f.program.first, Diamond(f.program.second, f.body))),)


@rule
def choiced(goal: Sequent, pos: int):
    """Angel picks the branch.
    ```
        Γ ⊢ <a>P ∨ <b>P, Δ
      ───────────────────── (<∪>)
        Γ ⊢ <a++b>P, Δ
    ```
    (an equivalence: the same in the antecedent)."""
    f = _diamond(goal, pos, Choice, "a++b")
    return (goal.replace(pos, Or(Diamond(f.program.left, f.body),
                                 Diamond(f.program.right, f.body))),)


# ───────────────────────────── repetition ─────────────────────────────

@rule
def loop_unfold(goal: Sequent, pos: int):
    """Unfold a repetition once: the winning regions of ``a*`` are fixpoints.
    ```
        Γ ⊢ P ∧ [a][a*]P, Δ                 Γ ⊢ P ∨ <a><a*>P, Δ
      ─────────────────────── ([*])      ─────────────────────── (<*>)
        Γ ⊢ [a*]P, Δ                        Γ ⊢ <a*>P, Δ
    ```
    (equivalences: the same in the antecedent).  ``<a*>P`` is the least fixpoint of
    ``Z ↦ P ∨ <a>Z`` (dGL's axiom ⟨*⟩); ``[a*]P`` is, by determinacy, the greatest of
    ``Z ↦ P ∧ [a]Z``.  Unfolding alone never proves an unbounded repetition; it is the
    finite part of what :func:`game_loop` and :func:`game_converge` do."""
    f = _modal(goal, pos, Loop, "a*")
    again = type(f)(f.program.body, f)
    return (goal.replace(pos, And(f.body, again) if isinstance(f, Box) else Or(f.body, again)),)


@rule
def game_loop(goal: Sequent, pos: int, inv: Formula):
    """Invariant induction for Demon against Angel's repetition, without context.
    ```
        Γ ⊢ J, Δ     J ⊢ [a]J     J ⊢ P
      ──────────────────────────────────── (ind)
                Γ ⊢ [a*]P, Δ
    ```
    Sound for games: the winning region of ``[a*]P`` is the greatest fixpoint of
    ``Z ↦ P ∧ [a]Z``, and the last two premises (valid formulas: no context) say the set of
    states of J is such a Z's subset; so J → [a*]P is valid and the first premise finishes.
    Facts the game cannot change go into J (``J ∧ A``): they do not pass from Γ by
    themselves, as dL's constant context does (``loop``), because here that would need a
    lemma about games the kernel does not state."""
    f = goal.at(pos)
    if not isinstance(f, Box) or not isinstance(f.program, Loop):
        raise RuleError(_Message("position {} holds {}, not [{{a}}*]P", pos, f))
    if pos < 0:
        raise RuleError("game_loop applies in the succedent")
    if not isinstance(inv, Formula):
        raise RuleError("game_loop: the invariant must be a formula")
    return (goal.replace(pos, inv),
            Sequent((inv,), (Box(f.program.body, inv),)),
            Sequent((inv,), (f.body,)))


@rule
def game_converge(goal: Sequent, pos: int, v: str, phi: Formula):
    """Angel's repetition by a variant that counts down to 0 (dGL's convergence rule).
    ```
        Γ ⊢ ∃v φ(v), Δ     v > 0 ∧ φ(v) ⊢ <a>φ(v-1)     v ≤ 0 ∧ φ(v) ⊢ P
      ──────────────────────────────────────────────────────────────────────── (con)
                                  Γ ⊢ <a*>P, Δ
    ```
    Side conditions: ``v`` does not occur in ``a`` and is not free in ``P``; ``φ(v-1)`` is
    an admissible substitution.  The last two premises have no context, and v is free in
    them: a sequent is valid in every state, so for every value of v (as ∀v (…) would say).  Sound for games: by induction on n, from every state
    where φ(r) holds for some r ≤ n (n = 0, 1, …) Angel wins ``<a*>P``: for r ≤ 0 she
    stops and P holds (v is not free in P); for r > 0 she plays her strategy for
    ``<a>φ(v-1)``, which cannot change v (not in a), so after one round φ(r-1) holds with
    r-1 ≤ n-1.  Every real r is below some n, and a state satisfying ``∃v φ`` has some r;
    v's value is irrelevant to ``<a*>P`` (v occurs in neither a nor P).  A variant that
    merely decreases (by less each time) would prove nothing: the decrement is 1."""
    f = goal.at(pos)
    if not isinstance(f, Diamond) or not isinstance(f.program, Loop):
        raise RuleError(_Message("position {} holds {}, not <{{a}}*>P", pos, f))
    if pos < 0:
        raise RuleError("game_converge applies in the succedent")
    if not isinstance(phi, Formula):
        raise RuleError("game_converge: the variant formula must be a formula")
    check_name(v)
    if v in all_vars(f.program):
        raise RuleError(f"game_converge: the variant {v} occurs in the game")
    if v in free_vars(f.body):
        raise RuleError(f"game_converge: the variant {v} is free in the goal {f.body}")
    x = Var(v)
    one_less = substitute(phi, {v: Minus(x, Number(1))})
    step = Sequent((And(Cmp(">", x, Number(0)), phi),), (Diamond(f.program.body, one_less),))
    use = Sequent((And(Cmp("<=", x, Number(0)), phi),), (f.body,))
    return (goal.replace(pos, Exists((v,), phi)), step, use)


# ───────────────────────────── monotonicity ─────────────────────────────

@rule
def game_monotone(goal: Sequent, pos: int, q: Formula):
    """Monotonicity for either player, without context.
    ```
        Γ ⊢ [a]Q, Δ     Q ⊢ P            Γ ⊢ <a>Q, Δ     Q ⊢ P
      ───────────────────────── (M[])   ───────────────────────── (M<>)
            Γ ⊢ [a]P, Δ                       Γ ⊢ <a>P, Δ
    ```
    Sound for games: winning regions are monotone in the goal (a strategy that reaches Q
    reaches P when Q → P is valid).  The second premise has no context: the game may
    change what Γ talks about."""
    f = goal.at(pos)
    if not isinstance(f, (Box, Diamond)):
        raise RuleError(_Message("position {} holds {}, not [a]P or <a>P", pos, f))
    if pos < 0:
        raise RuleError("game_monotone applies in the succedent")
    if not isinstance(q, Formula):
        raise RuleError("game_monotone: the new postcondition must be a formula")
    return (goal.replace(pos, type(f)(f.program, q)), Sequent((q,), (f.body,)))


def game_rules() -> tuple[str, ...]:
    """The names of this module's rules (for tactics and tests)."""
    return ("dualb", "duald", "box_dual", "assignd", "randomd", "testd", "composed", "choiced",
            "loop_unfold", "game_loop", "game_converge", "game_monotone")

