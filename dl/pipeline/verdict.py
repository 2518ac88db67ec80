"""The verdict: the one step that decides what became of an entry.

A proof attempt (a proof script, a Bellerophon tactic, ``auto``) leaves a
:class:`~dl.tactics.core.ProofSession`; nothing it says is believed.  The entry is ``proved``
only when the session holds the kernel's own :class:`~dl.kernel.Provable`, with no open
premise, whose conclusion is exactly ``⊢ P`` for the entry's expanded Problem ``P`` (and, with
``--recheck``, the recorded rule applications replay through the kernel to the same result).
``refuted`` needs a checked counterexample to the statement itself; everything else is
``open`` (or ``error`` when the proof attempt broke down).
"""
from __future__ import annotations

from dl.arith import z3bridge
from dl.kernel import Provable, RuleError, Sequent, replay
from dl.pipeline.results import EntryResult
from dl.printer import pretty
from dl.semantics import is_first_order
from dl.syntax import Formula
from dl.tactics.core import FALSE_OBLIGATION, Obligation, ProofSession


class RECHECK:
    """``dl verify --recheck``: replay every proved entry's recorded rule applications
    through the kernel once more (a proof script cannot have tampered with the result)."""
    enabled = False


def problem_text(problem: Formula) -> str:
    """The expanded Problem as .kyx text (``parse(pretty(f)) == f``): what a verdict is about."""
    return pretty(problem)


def verdict(name: str, problem: Formula, session: ProofSession, seconds: float,
            method: str, index: int = -1) -> EntryResult:
    """Decide the entry's status from the kernel's object in ``session``, nothing else."""
    obligations = session.obligations
    shown = problem_text(problem)

    def result(status: str, message: str, how: str = method) -> EntryResult:
        return EntryResult(name, status, seconds, message, obligations, how, session,
                           index=index, problem=shown)

    if session.proved:
        # the kernel's verdict is about its own conclusion: it must be this problem, and it
        # must be the kernel's own object
        if type(session.provable) is not Provable or \
                session.provable.conclusion != Sequent((), (problem,)):
            return result("error", "the proof's conclusion is not the entry's problem")
        if RECHECK.enabled:
            try:
                again = replay(session.provable.conclusion, session.provable.steps)
            except RuleError as exc:
                again, why = None, str(exc)
            if again is None or not again.proved:
                return result("error", "re-checking the recorded proof through the kernel failed"
                              + (f": {why}" if again is None else ""))
            method += ", re-checked"
        return result("proved", f"{len(obligations)} obligation(s) proved", method)
    failing = [o for o in obligations if o.status != "proved"]
    # "refuted" only for the statement itself: a first-order problem with a checked
    # counterexample to the whole formula.
    if is_first_order(problem) and failing and failing[0].status == "refuted" \
            and not _has_division(problem) \
            and len(session.provable.steps) <= _propositional_steps(session):
        return result("refuted", f"the statement is false: counterexample {_cx(failing[0])}")
    for o in obligations:
        if o.status == "refuted":     # an obligation being false does not refute the entry
            o.status = "open"
            if o.counterexample and "counterexample" not in o.reason:
                asked = "the question asked" if o.reason.startswith(FALSE_OBLIGATION + " as") \
                    else "this obligation"
                o.reason = (o.reason + "; " if o.reason and o.reason != FALSE_OBLIGATION
                            else "") + f"counterexample to {asked}: {_cx(o)}"
    if failing:
        o = failing[0]
        msg = f"{o.label or 'arithmetic'}: {o.reason}"
    else:
        open_goals = session.open_goals()
        msg = "; ".join(f"{g.label or 'goal'}: {g.reason}" for g in open_goals[:3])
    return result("open", msg)


def _has_division(f: Formula) -> bool:
    try:
        return bool(z3bridge.divisors(f))
    except z3bridge.Unsupported:
        return True


def _propositional_steps(session: ProofSession) -> int:
    """A first-order problem is refuted when only propositional steps preceded the failing
    QE (so the obligation is equivalent to the statement)."""
    prop = {"implyR", "andL", "notR", "notL", "orR", "allR", "existsL", "qe"}
    steps = session.provable.steps
    if all(st.rule in prop for st in steps) and sum(st.rule == "qe" for st in steps) <= 1:
        return len(steps) + 1
    return -1


def _cx(o: Obligation) -> str:
    return ", ".join(f"{k}={v}" for k, v in o.counterexample.items()) or "(any state)"
