"""Bellerophon: read and run the tactics of KeYmaera X archives through our kernel.

The package, by what each part does: :mod:`.syntax` (the tactic tree), :mod:`.reader`
(tactic text to tree), :mod:`.positions` (KeYmaera X's sequent order), :mod:`.tactics` (the
table of tactics we run; KeYmaera X 5's in :mod:`.tactics_kx5`, the axiom-shaped ones —
``useAt``, ``DW``, the diamond rules, … — in :mod:`.tactics_axioms`, the stability project's
``stabilityCLF``/``stabilityStateMLF``/``attractivity…`` in :mod:`.tactics_stability`, dwell times
in :mod:`.tactics_stability_timed`), :mod:`.kx_naming`
(KeYmaera X's names after ∀R/∃L), :mod:`.interpreter` (running a tree on a goal),
:mod:`.subpositions` (tactics at positions inside a formula).  Three layers:

* :func:`parse_tactic` turns tactic text into a small AST (:class:`Call`, :class:`Seq`,
  :class:`Branch`, :class:`Either`, :class:`Repeat`, :class:`Optional`, :class:`DoAll`,
  :class:`Nil`).  Errors are :class:`dl.parse.ParseError` located in the ``.kyx`` file (the
  tactic block's ``TacticText.line`` is added to the line).
* :func:`run_tactic` interprets the AST on a goal of a :class:`ProofSession`.  Every tactic is
  a kernel rule, a short fixed combination of kernel rules, or one of our own tactics
  (``auto``, ``prove_ode``, ``solve``); nothing here is trusted.
* Running an archive entry's own tactic (and falling back to ``auto``) is a step of the
  verify pipeline, :func:`dl.verify.verify_entry_with_tactic`: tactics produce proofs, only
  the pipeline's verdict decides what is proved.

Conventions (KeYmaera X's):

* Positions ``1, 2, ..`` are succedent and ``-1, -2, ..`` antecedent formulas of *our
  kernel's* sequent.  Our kernel orders formulas like KeYmaera X for ``implyR``, ``andR``,
  ``notL``, ``cut`` and for ``andL``/``orR`` on the last formula of a side; ``andL`` on an
  earlier formula puts both conjuncts in place (KeYmaera X appends the right one at the end).
  The search positions ``'R``, ``'L``, ``'Rlast``, ``'Llast`` and ``'R=="formula"`` /
  ``'L=="formula"`` do not depend on the order.  Sub-positions (``1.0.1``: child 0 or 1 of
  each connective, a box's postcondition is child 1) are run by contextual rewriting
  (:mod:`.subpositions`).
* Branch order after ``loop`` is Init, Post, Step (labels ``"Init"``, ``"Post"``,
  ``"Step"``); after ``cut`` and ``dC`` it is Use, Show (labels ``"Use"``, ``"Show"``);
  ``andR``/``orL``/``implyL``/``equivR``/``equivL`` give left before right.  With labels,
  branches are matched by label; without, by this order.
* ``t1 ; t2`` runs ``t2`` on every goal ``t1`` leaves (KeYmaera X insists on one goal, we are
  lenient); ``<(..)`` needs exactly as many branches as there are goals.
"""
from __future__ import annotations

from dl.tactics.bellerophon.interpreter import (
    EXPORT_PREFIX, SUPPORTED, Interpreter, run_tactic,
)
from dl.tactics.bellerophon.reader import parse_tactic
from dl.tactics.bellerophon.syntax import (
    Branch, Call, DoAll, Either, Nil, NumArg, Optional, PosArg, Repeat, Seq, StrArg,
    UnsupportedTactic,
)
from dl.tactics.core import TacticFailed

__all__ = ["parse_tactic", "run_tactic", "UnsupportedTactic", "Interpreter", "EXPORT_PREFIX",
           "TacticFailed", "SUPPORTED", "Call", "Seq", "Branch", "Either", "Repeat", "Optional",
           "DoAll", "Nil", "PosArg", "StrArg", "NumArg"]
