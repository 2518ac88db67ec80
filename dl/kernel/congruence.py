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


# ───────────────────────────── abbreviation ─────────────────────────────

@rule
def abbreviate(goal: Sequent, name: str, value):
    """Abbreviation: a fresh variable z names the term e wherever e has its value here.
    ```
        Γ(z), z = e ⊢ Δ(z)
      ──────────────────────── (abbrv)    z fresh: in no formula of the sequent, not in e;
           Γ(e) ⊢ Δ(e)                    e has no differential symbol
    ```
    ``Γ(z)`` is ``Γ(e)`` with each occurrence of e replaced by z, except where e may mean
    something else than at the top: under a quantifier binding a variable of e, inside a
    modality whose program may change a variable of e (the whole modality is left as it is),
    inside a differential ``(θ)'`` (whose value is not a function of θ's value).

    Soundness: let ω satisfy Γ(e) and refute Δ(e); set ω' = ω with z := ω(e).  z is fresh,
    so ω' still satisfies Γ(e) and refutes Δ(e), and z = e holds in ω'.  At every replaced
    occurrence, each variable of e has its value of ω' (no binder of one lies above it), and
    z is never bound (fresh), so e and z have the same value there: each formula of Γ(z), Δ(z)
    has the truth value in ω' of the formula of Γ(e), Δ(e) it comes from.  So ω' satisfies
    Γ(z), z = e and refutes Δ(z): the premise is not valid either."""
    from dl.semantics import all_vars, free_vars, mentions_differential
    from dl.syntax import Cmp, Term, Var
    if not isinstance(value, Term) or not isinstance(name, str):
        raise RuleError("abbreviate needs a variable name and a term")
    if name in goal.names() or name in all_vars(value):
        raise RuleError(f"abbreviate: {name} is not fresh")
    if mentions_differential(value):
        raise RuleError(f"abbreviate: {value} has a differential symbol")
    z = Var(name)
    fv = free_vars(value)
    ante = tuple(_abbreviated(f, value, z, fv) for f in goal.ante) + (Cmp("=", z, value),)
    succ = tuple(_abbreviated(f, value, z, fv) for f in goal.succ)
    return (Sequent(ante, succ),)


def _abbreviated(x, value, z, fv):
    """``x`` with ``value`` replaced by ``z`` where it has its top-level value
    (:func:`abbreviate`)."""
    from dl.semantics import bound_vars
    from dl.syntax import Differential, Expr
    if x == value:
        return z
    if isinstance(x, tuple):
        new = tuple(_abbreviated(u, value, z, fv) for u in x)
        return x if all(a is b for a, b in zip(new, x)) else new
    if not isinstance(x, Expr) or isinstance(x, Differential):
        return x
    if isinstance(x, (Forall, Exists)) and set(x.names) & fv:
        return x
    if isinstance(x, (Box, Diamond)) and bound_vars(x.program) & fv:
        return x
    fields = getattr(type(x), "__match_args__", ())
    old = [getattr(x, f) for f in fields]
    new = [_abbreviated(v, value, z, fv) for v in old]
    if all(a is b for a, b in zip(new, old)):
        return x
    return type(x)(*new)
