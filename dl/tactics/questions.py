"""How ``auto`` asks its arithmetic questions: fewer of them, and smaller.

Every question z3 is asked costs a fresh z3 context (a few milliseconds: contexts stay fresh
on purpose, see :mod:`dl.arith.z3bridge`), and the translation of every fact of the sequent.
Many of ``auto``'s questions need neither, so :func:`ask` tries, in order:

1. the kernel's cheap closing rules — ``close`` (a succedent formula is an antecedent
   formula, or a conjunct of one: ``weaken`` to the two, ``andL`` down to it), ``close_true``
   and ``close_false`` — which settle the goal without z3;
2. the question weakened (kernel rule ``weaken``) to the first-order facts that share
   variables, transitively, with the succedent, when a fact it drops is nonlinear (what z3
   pays for; see :func:`_nonlinear`).  Only a *valid* answer of the weakened question is
   used (it proves the full goal, by weakening); otherwise
3. the full question, which alone may refute the goal: an unrelated contradictory fact can
   be what makes a goal valid, so an ``invalid`` answer of the weakened question says nothing
   about the full one.

A question that did not come back valid is remembered for the rest of the session
(:meth:`ProofSession.qe` with ``remember``): ``auto`` rolls attempts back and tries again,
and the same sequent with the same budget gets the same answer.

All of this applies only while ``auto`` runs (``session.in_auto``); outside it — a proof
script's own steps, which also call auto's ODE methods — every question is asked exactly as
written, so a script's obligations stay the same.  Every step goes through the kernel: a
heuristic here changes which questions z3 is asked, and a goal closes only by a kernel rule
(``close``, ``weaken`` then ``qe``, ...) whose side conditions the kernel checks.  It could let
``auto`` prove a goal the full question would leave open (a weakened question z3 answers
within its budget); on the pinned corpus no status changed (``tests/test_statuses.py``).
"""
from __future__ import annotations

from itertools import repeat

from dl.arith import z3bridge
from dl.semantics import free_vars, is_first_order
from dl.syntax import (
    And, Apply, Cmp, Divide, Exists, Expr, FalseF, Forall, Formula, Neg, Number, Plus, Power,
    PredApply, Times, TrueF,
)
from dl.tactics.core import ProofSession, TacticFailed

#: switches, for tests and measurements; all on in auto
CHEAP_RULES = True
WEAKEN = True
REMEMBER = True


def ask(session: ProofSession, g: int, label: str | None = None) -> bool:
    """Close goal ``g`` by arithmetic the way ``auto`` does (see the module docstring);
    returns whether it closed.  What did not close is recorded and noted as by
    :meth:`ProofSession.qe`."""
    if not session.in_auto:
        return session.qe(g, label)
    if CHEAP_RULES and close_cheaply(session, g):
        return True
    seq = session.sequent(g)
    if WEAKEN and (seq, session.timeout) not in session.not_valid:
        kept = relevant_facts(seq)
        if kept is not None:
            try:
                with session.attempt():
                    (h,) = session.apply(g, "weaken", *kept,
                                         detail="the facts that share variables with the goal")
                    if not session.qe(h, label, remember=REMEMBER):
                        raise TacticFailed("the weakened question is not valid")
                return True
            except TacticFailed:
                pass        # rolled back: the full question decides (and alone may refute)
    return session.qe(g, label, remember=REMEMBER)


# ───────────────────────────── 1. without z3 ─────────────────────────────

def close_cheaply(session: ProofSession, g: int) -> bool:
    """Close ``g`` by ``close_true``, ``close_false`` or ``close`` (after ``weaken`` and
    ``andL`` when the formula is a conjunct of an antecedent formula), if one applies."""
    seq = session.sequent(g)
    if not _guards_hold(seq):
        return False            # qe's division guards might refuse it: z3 decides
    for j, f in enumerate(seq.succ):
        if isinstance(f, TrueF):
            session.apply(g, "close_true", j + 1)
            return True
    for i, f in enumerate(seq.ante):
        if isinstance(f, FalseF):
            session.apply(g, "close_false", -(i + 1))
            return True
    where = {f: i for i, f in reversed(list(enumerate(seq.ante)))}   # the first position
    for j, f in enumerate(seq.succ):
        if f in where:
            session.apply(g, "close", -(where[f] + 1), j + 1)
            return True
    targets = {f: j for j, f in enumerate(seq.succ)}
    for i, f in enumerate(seq.ante):
        if isinstance(f, And):
            found = _conjunct_path(f, targets)
            if found is not None:
                target, path = found
                _close_conjunct(session, g, i, target, targets.get(target), path)
                return True
    return False


def _divisors(f: Formula) -> tuple | None:
    """The divisors of the first-order formula ``f`` (none for other formulas, which ``qe``
    ignores), or None when ``qe`` could not guard them (a quantified divisor).  The bridge's
    own memo (:func:`z3bridge.divisors_of`) serves both this check and ``qe``'s guards."""
    if not is_first_order(f):
        return ()
    try:
        return z3bridge.divisors_of(f)
    except z3bridge.Unsupported:
        return None


def _guards_hold(seq) -> bool:
    """Would ``qe``'s division guards hold at a glance?  ``qe`` asks z3 to prove every
    divisor of the sequent nonzero under the antecedent (``z3bridge.guard_divisors``), so
    ``x/x = 1 | x/x != 1`` is not proved.  The cheap rules close a goal only where each
    divisor is nonzero by the antecedent's sign facts at a glance (``x/T`` with ``T > 0``,
    ``x/(2*(A+B))`` with ``A > 0`` and ``B > 0``): they never close a goal that ``qe`` would
    refuse for its guards."""
    divs = []
    for f in seq.ante + seq.succ:
        found = _divisors(f)
        if found is None:
            return False
        divs.extend(found)
    if not divs:
        return True
    positive, nonzero = set(), set()
    for h in seq.ante:
        if isinstance(h, Cmp) and h.op in ("<", ">", "!="):
            if h.right == _ZERO:
                (positive if h.op == ">" else nonzero).add(h.left)
            elif h.left == _ZERO:
                (positive if h.op == "<" else nonzero).add(h.right)
    return all(_nonzero(d, positive, nonzero) for d in divs)


_ZERO = Number(0)


def _positive(t, positive: set) -> bool:
    """``t > 0`` follows from the facts ``p > 0`` (``p`` in ``positive``) by the signs of
    sums, products, quotients and powers of positive terms."""
    if isinstance(t, Number):
        return t.value > 0
    if t in positive:
        return True
    if isinstance(t, (Plus, Times, Divide)):
        return _positive(t.left, positive) and _positive(t.right, positive)
    if isinstance(t, Power):
        return _positive(t.left, positive)
    return False


def _nonzero(t, positive: set, nonzero: set) -> bool:
    """``t != 0`` follows from the facts (a positive term, a product of nonzero ones)."""
    if isinstance(t, Number):
        return t.value != 0
    if t in nonzero or _positive(t, positive):
        return True
    if isinstance(t, Times):
        return _nonzero(t.left, positive, nonzero) and _nonzero(t.right, positive, nonzero)
    if isinstance(t, Neg):
        return _nonzero(t.arg, positive, nonzero)
    return False


def _conjunct_path(f: And, targets: dict[Formula, int]) -> tuple[Formula, str] | None:
    """The shallowest conjunct of ``f`` (a leaf or inner node of its tree of ``And``) that is
    ``false`` or among ``targets``, with the path to it ("l"/"r" per ``And``), or None.
    Breadth first: a differential cut's domain ``((Q & C1) & C2) & C3`` holds the newest cut
    at the top, and a depth-first walk would go down the whole chain of older ones first."""
    level = [(f, "")]
    while level:
        deeper = []
        for x, path in level:
            for child, step in ((x.left, "l"), (x.right, "r")):
                if isinstance(child, FalseF) or child in targets:
                    return child, path + step
                if isinstance(child, And):
                    deeper.append((child, path + step))
        level = deeper
    return None


def _close_conjunct(session: ProofSession, g: int, i: int, target: Formula,
                    j: int | None, path: str) -> None:
    """``g`` has ``target`` (succedent position ``j + 1``, or ``false`` when ``j`` is None)
    as the conjunct at ``path`` of antecedent formula ``i``: weaken to those two, take the
    conjunction apart along the path by ``andL``, and close."""
    (g,) = session.apply(g, "weaken", (-(i + 1),), () if j is None else (j + 1,),
                         detail="a conjunct of an antecedent formula")
    k = 0                       # 0-based antecedent position of the conjunction being opened
    for step in path:
        (g,) = session.apply(g, "andL", -(k + 1))   # its left at k, its right at k + 1
        k += step == "r"
    if j is None:
        session.apply(g, "close_false", -(k + 1))
    else:
        session.apply(g, "close", -(k + 1), 1)


# ───────────────────────────── 2. smaller ─────────────────────────────

def relevant_facts(seq) -> tuple[tuple[int, ...], tuple[int, ...]] | None:
    """``(antecedent positions, succedent positions)`` for ``weaken``: the first-order
    succedent formulas and the first-order antecedent facts connected to them by shared
    free variables (transitively), and every fact with no free variable (``1 > 2`` could be
    what closes the goal).  None when no succedent formula is first-order (only the
    antecedent could close the goal then), or when the facts it would drop are all linear
    (:func:`_nonlinear`; none dropped: the weakened question would be the full one, as
    ``qe`` ignores the formulas that are not first-order anyway)."""
    succ = [j for j, f in enumerate(seq.succ) if is_first_order(f)]
    if not succ:
        return None
    ante = [i for i, f in enumerate(seq.ante) if is_first_order(f)]
    fvs = {i: free_vars(seq.ante[i]) for i in ante}
    by_var: dict[str, list[int]] = {}
    for i in ante:
        for v in fvs[i]:
            by_var.setdefault(v, []).append(i)
    seen: set[str] = set()
    for j in succ:
        seen |= free_vars(seq.succ[j])
    todo = list(seen)
    kept = {i for i in ante if not fvs[i]}
    while todo:
        for i in by_var.get(todo.pop(), ()):
            if i not in kept:
                kept.add(i)
                new = fvs[i] - seen
                seen |= new
                todo.extend(new)
    dropped = [i for i in ante if i not in kept]
    if not any(_nonlinear(seq.ante[i]) for i in dropped):
        return None
    return (tuple(-(i + 1) for i in sorted(kept)), tuple(j + 1 for j in succ))


def _nonlinear(f: Formula) -> bool:
    """Does ``f`` hold what makes z3's real arithmetic dear: a product or power of variables,
    a division by one, ``abs``/``min``/``max``, an uninterpreted symbol or a quantifier?

    Only then is weakening worth the risk of a second question.  Measured over every archive
    that ``tests/statuses.json`` pins (same verdicts in each case): weakening every question
    asked 13644 questions against 12956 without it, and was slower on most files — an
    unrelated *linear* fact costs z3 little, while each weakened question that is not valid
    costs a whole question more (a fresh context, several milliseconds); but dropping four
    unrelated *nonlinear* facts makes the largest questions of
    ``models/open/intermediate_turn_bound_chase.kyx`` (seconds each) much cheaper: weakening
    only where a dropped fact is nonlinear asked 13343 questions, and z3 worked 136 million
    resource units on that model against 162 million without weakening."""
    stack = [f]
    while stack:
        x = stack.pop()
        if isinstance(x, (Apply, PredApply, Forall, Exists)):
            return True
        if isinstance(x, Times) and free_vars(x.left) and free_vars(x.right):
            return True
        if isinstance(x, (Power, Divide)) and free_vars(x.left if isinstance(x, Power)
                                                       else x.right):
            return True
        stack.extend(v for v in map(getattr, repeat(x), x._compared) if isinstance(v, Expr))
    return False
