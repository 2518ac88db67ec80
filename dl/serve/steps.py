"""Step a proof rule by rule, as KeYmaera X's web UI does: for ``dl serve``.

A :class:`Stepper` holds one kernel :class:`~dl.kernel.Provable` for an entry's expanded
Problem.  It lists the kernel rules that apply at a position of a subgoal (each tried through
``Provable.apply`` — a Provable is immutable, so a try changes nothing — with the premises it
would leave), applies the one the student picks, and undoes.  Every step is a kernel rule
application; nothing here is a verdict (``Check`` runs the entry's proof through the pipeline,
and only the verdict step says ``proved``).
"""
from __future__ import annotations

import inspect

from dl.kernel import RULES, Provable, RuleError, Sequent
from dl.printer import pretty_formula

#: rules that take a formula the student types, after the position (``cut`` takes no position)
WITH_FORMULA = {"loop": "the loop invariant J", "dC": "the differential cut C",
                "cut": "the formula to cut in", "monotone": "the weaker postcondition Q"}
#: rules that are tried at a position and need nothing else
AT_POSITION = sorted(name for name, fn in RULES.items()
                     if list(inspect.signature(fn).parameters) == ["goal", "pos"])


def sequent_data(s: Sequent) -> dict:
    """The sequent as .kyx text, each formula with its position (antecedent -1, -2, ...;
    succedent 1, 2, ...)."""
    return {"ante": [{"pos": -(i + 1), "text": pretty_formula(f)} for i, f in enumerate(s.ante)],
            "succ": [{"pos": i + 1, "text": pretty_formula(f)} for i, f in enumerate(s.succ)]}


class Stepper:
    """One proof being stepped by hand, with its history for undo."""

    def __init__(self, problem, qe_timeout: float = 10.0) -> None:
        self.history = [Provable.start(problem)]
        self.qe_timeout = qe_timeout
        self.last_rule = ""

    @property
    def provable(self) -> Provable:
        return self.history[-1]

    def state(self) -> dict:
        p = self.provable
        return {"subgoals": [sequent_data(s) for s in p.subgoals], "steps": len(p.steps),
                "closed": p.proved, "last": self.last_rule}

    def _goal(self, goal: int) -> Sequent:
        subgoals = self.provable.subgoals
        if not isinstance(goal, int) or not 0 <= goal < len(subgoals):
            raise RuleError(f"no subgoal {goal}; there are {len(subgoals)}")
        return subgoals[goal]

    def applicable(self, goal: int, pos: int) -> list[dict]:
        """The rules that apply at ``pos`` of subgoal ``goal``, each with its premises; and
        those that need a formula, offered when ``pos`` holds a formula they could take."""
        sequent = self._goal(goal)
        if not isinstance(pos, int) or isinstance(pos, bool):
            raise RuleError(f"a position is a number, not {pos!r}")
        sequent.at(pos)                          # a RuleError when there is none
        out = []
        for name in AT_POSITION:
            try:
                after = self.provable.apply(goal, name, pos)
            except RuleError:
                continue
            made = len(after.subgoals) - len(self.provable.subgoals) + 1
            out.append({"rule": name, "premises": [sequent_data(s) for s in
                                                   after.subgoals[goal:goal + made]]})
        if pos < 0 and any(g == sequent.at(pos) for g in sequent.succ):
            out.append({"rule": "close", "premises": []})
        for name, what in WITH_FORMULA.items():
            if name == "cut" or pos > 0:
                out.append({"rule": name, "needs": what})
        return out

    def apply(self, goal: int, rule: str, pos: int | None = None, formula: str = "") -> dict:
        """Apply ``rule`` (with the student's ``formula``, parsed by the reader, for the rules
        that take one; ``qe`` asks z3 within the budget) and return the new state."""
        self._goal(goal)
        if rule == "qe":
            args: tuple = (self.qe_timeout,)
        elif rule in WITH_FORMULA:
            from dl.parse import parse_formula
            f = parse_formula(formula)          # a ParseError says line:col of the text
            args = (f,) if rule == "cut" else (pos, f)
        elif rule == "close":
            args = (pos, _matching_succ(self._goal(goal), pos))
        elif rule in AT_POSITION:
            args = (pos,)
        else:
            raise RuleError(f"the explorer does not offer the rule {rule!r}")
        self.history.append(self.provable.apply(goal, rule, *args))
        self.last_rule = rule
        return self.state()

    def undo(self) -> dict:
        if len(self.history) > 1:
            self.history.pop()
        return self.state()


def _matching_succ(s: Sequent, ante_pos: int) -> int:
    """For ``close`` at an antecedent position: the succedent position of the same formula."""
    if not isinstance(ante_pos, int) or ante_pos >= 0:
        raise RuleError("close: pick a formula of the antecedent")
    f = s.at(ante_pos)
    for i, g in enumerate(s.succ):
        if g == f:
            return i + 1
    raise RuleError("close: that formula is not in the succedent")
