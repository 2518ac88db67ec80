"""Rewriting inside a formula: contextual equivalence (CE) and contextual monotonicity (CMon).

A *context* ``C{_}`` is the formula at a sequent position with one sub-formula marked by a
*path*: a tuple of child indices, read from the top, through formula connectives only —
``¬`` (child 0), ``∧ ∨ → ↔`` (0 left, 1 right), ``∀ ∃`` (0 the body), ``[α] ⟨α⟩`` (1 the
postcondition; 0, the program, is refused: a hole inside a test or an ODE domain is not
a formula context here).  ``C{A}`` is that formula with ``A`` at the hole.

Both rules leave their justification as a premise **with empty context** (``⊢ A ↔ B``,
``⊢ B → A``): C may bind variables (``∀x``, ``[x:=e]``, an ODE) that Γ talks about, so a
fact of Γ must not be used to show the replacement — only a valid formula may be.
"""
from __future__ import annotations

from dl.kernel.proof import RuleError, Sequent, rule
from dl.syntax import (
    And, Box, Diamond, Equiv, Exists, Forall, Formula, Imply, Not, Or,
)


def _check_path(path) -> tuple[int, ...]:
    if not isinstance(path, tuple) or not path:
        raise RuleError("a sub-position is a non-empty tuple of child indices")
    for i in path:
        if type(i) is not int or i not in (0, 1):
            raise RuleError(f"a child index is 0 or 1, not {i!r}")
    return path


def _descend(f: Formula, i: int, polarity: int) -> tuple[Formula, int]:
    """Child ``i`` of ``f`` and the polarity of that child (+1 positive, -1 negative, 0
    neither: below ``↔``)."""
    match f:
        case Not(arg) if i == 0:
            return arg, -polarity
        case And(l, r) | Or(l, r):
            return (l if i == 0 else r), polarity
        case Imply(l, r):
            return (l, -polarity) if i == 0 else (r, polarity)
        case Equiv(l, r):
            return (l if i == 0 else r), 0
        case Forall(_, body) | Exists(_, body) if i == 0:
            return body, polarity
        case Box(_, body) | Diamond(_, body) if i == 1:
            return body, polarity
    raise RuleError(f"{f} has no formula child {i} (a program is not a formula context)")


def subformula(f: Formula, path: tuple[int, ...]) -> tuple[Formula, int]:
    """The sub-formula of ``f`` at ``path`` and its polarity in ``f``."""
    polarity = 1
    for i in _check_path(path):
        f, polarity = _descend(f, i, polarity)
    return f, polarity


def _rebuild(f: Formula, path: tuple[int, ...], new: Formula) -> Formula:
    """``f`` with the sub-formula at ``path`` replaced by ``new`` (everything else as is)."""
    if not path:
        return new
    i, rest = path[0], path[1:]
    match f:
        case Not(arg):
            return Not(_rebuild(arg, rest, new))
        case And(l, r) | Or(l, r) | Imply(l, r) | Equiv(l, r):
            return type(f)(_rebuild(l, rest, new), r) if i == 0 else type(f)(l, _rebuild(r, rest, new))
        case Forall(names, body) | Exists(names, body):
            return type(f)(names, _rebuild(body, rest, new))
        case Box(a, body) | Diamond(a, body):
            return type(f)(a, _rebuild(body, rest, new))
    raise RuleError(f"{f} has no formula child {i}")


def _context(goal: Sequent, pos: int, path, b) -> tuple[Formula, Formula, int]:
    """(the formula C{B} for the premise, the sub-formula A, its polarity)."""
    if not isinstance(b, Formula):
        raise RuleError("the replacement must be a formula")
    whole = goal.at(pos)
    path = _check_path(path)
    a, polarity = subformula(whole, path)
    return _rebuild(whole, path, b), a, polarity


@rule
def CE(goal: Sequent, pos: int, path: tuple[int, ...], b: Formula):
    """Contextual equivalence: replace a sub-formula by a provably equivalent one.
    ```
        Γ ⊢ C{B}, Δ        ⊢ A ↔ B
      ──────────────────────────── (CE)    A is the sub-formula at ``path`` of the formula
        Γ ⊢ C{A}, Δ                        at ``pos`` (either side); the second premise has
                                           no context (C may bind what Γ mentions)
    ```"""
    replaced, a, _ = _context(goal, pos, path, b)
    return (goal.replace(pos, replaced), Sequent((), (Equiv(a, b),)))


@rule
def CMon(goal: Sequent, pos: int, path: tuple[int, ...], b: Formula):
    """Contextual monotonicity: replace a sub-formula by a stronger one where the context is
    monotone (a weaker one where it is antitone).
    ```
        Γ ⊢ C{B}, Δ        ⊢ B → A
      ──────────────────────────── (CMon)   the hole of C is positive: under ∧ ∨ ∀ ∃ [α] ⟨α⟩,
        Γ ⊢ C{A}, Δ                         right of →, and an even number of ¬ and left-of-→;
                                            no ↔ above it; the second premise has no context
    ```
    A negative hole needs ``⊢ A → B`` instead; on the left of ⊢ the directions swap (there
    ``C{A} → C{B}`` is what is needed)."""
    replaced, a, polarity = _context(goal, pos, path, b)
    if polarity == 0:
        raise RuleError("CMon: the sub-formula is below ↔, which is neither monotone nor antitone")
    weaker_is_fine = (polarity > 0) == (pos < 0)      # the new formula may be weaker than A
    side = Imply(a, b) if weaker_is_fine else Imply(b, a)
    return (goal.replace(pos, replaced), Sequent((), (side,)))
