"""The proof kernel of dL: sequents, proofs, and every rule.  Nothing else makes a proof.

A :class:`Provable` is a conclusion sequent together with the subgoals that still have to be
shown ("if all subgoals are valid, the conclusion is").  It starts as ``Provable.start(goal)``
with the single subgoal ``goal``; each rule replaces one subgoal by the rule's premises
(backward, goal-directed reasoning).  When no subgoal is left the conclusion is proved.

Only `dl.kernel.proof` constructs a Provable (its constructor demands a private token); every
step is recorded as data so :func:`replay` can re-check a proof from its conclusion.  Rules
are pure functions from a goal sequent and arguments to premises; each docstring shows the
inference rule, premises above the line, and its side conditions.  Positions follow KeYmaera
X: ``1, 2, ...`` are succedent formulas, ``-1, -2, ...`` antecedent formulas.

Notation: ``Γ ⊢ Δ`` means "the conjunction of Γ implies the disjunction of Δ".  ``Γc`` and
``Δc`` are the formulas of Γ and Δ that mention no variable the program changes (the
*constant context*): only those may be kept across a loop or an ODE.

The ODE rules are in :mod:`dl.kernel.ode` (dW, dC, DCC, dI, dG, dropODE, dbx, barrier),
:mod:`dl.kernel.ode_invariance` (dRI: differential radical invariants; dbx_rational: Darboux
with a cofactor g/h, h > 0 on the domain; real_induction: higher Lie derivatives' local
progress for closed and open semialgebraic postconditions) and :mod:`dl.kernel.ode_diamond`.

The syntactic derivative (:func:`derive`) knows the chain rule ``(f(e))' = f'(e)·(e)'`` for the
ODE-defined library functions only (exp, sin, cos, tanh, arctan: :mod:`dl.interpreted`, f'
read off the defining ODE); an archive's own function symbol is never differentiated.  In dI
only, a power ``e^r`` (r rational, not natural) has derivative ``r·e^(r−1)·(e)'`` and the
premise then also requires ``e > 0`` under the domain.

Hybrid games (dGL, a program with a dual ``{a}^@``): ``dl.kernel.games`` holds the rules
that are sound for games and the audit of every other rule; the dL-only ones refuse games.

Besides the textbook's rules, :mod:`.ode` has ``DCC``, KeYmaera X's differential conditional
cut (``[x'=f&R](P→Q)`` from ``[x'=f&R∧P]Q`` and ``[x'=f&R](¬P→[x'=f&R]¬P)``), which
Bellerophon's ``useAt("DCC")`` needs and dC/dW/dI do not derive.

Besides ``assignb`` (substitution) and ``assignb_eq`` (an equation, the old value renamed),
:mod:`.programs` has ``assignb_forall``, KeYmaera X's ``[:=] assign equality``
``[x:=θ]P ↔ ∀x (x=θ → P)`` (x not free in θ) as an in-place rewrite, which CE can use under a
context where P binds x (chase at a sub-position).

:mod:`.congruence` has, besides CE and CMon, ``abbreviate`` (KeYmaera X's ``abbrv``): a
fresh z names a term e wherever e has its value at the top (not under a binder of one of
its variables), ``Γ(z), z=e ⊢ Δ(z)`` for ``Γ(e) ⊢ Δ(e)``.

An ODE box in the antecedent is taken apart only by its checked polynomial solution
(:func:`dl.kernel.ode_solution.solveL`, the dual of ``diamond_solve``).

Arithmetic is the one thing the kernel does not do itself: :func:`qe` asks the oracle
``dl.arith.z3bridge.decide`` and closes a goal only when the oracle reports validity.
"""
from __future__ import annotations

# Importing the package imports every rule module; each registers its rules in RULES (by the
# ``@rule`` decorator), so ``Provable.apply`` knows every rule whichever module a caller imports.
from dl.kernel.proof import (  # noqa: F401
    RULES, ArithmeticCertificate, ArithmeticNotProved, Provable, RuleError, Sequent, Step, replay,
    rule,
)
from dl.kernel import arithmetic, ode, programs, propositional, quantifiers  # noqa: F401,E402
from dl.kernel import congruence  # noqa: F401,E402
from dl.kernel import ode_diamond  # noqa: F401,E402
from dl.kernel import games  # noqa: F401,E402
from dl.kernel import ode_invariance  # noqa: F401,E402
from dl.kernel import ode_solution  # noqa: F401,E402
from dl.kernel.arithmetic import arithmetic_obligation, qe  # noqa: F401,E402
from dl.kernel.ode import derive, lie_derivative, lie_derivative_formula  # noqa: F401,E402

__all__ = ["Sequent", "Provable", "RuleError", "ArithmeticNotProved", "replay", "RULES",
           "lie_derivative", "derive", "arithmetic_obligation"]
