"""Proof sessions: the bookkeeping around a kernel Provable that tactics need.

A :class:`ProofSession` holds a kernel ``Provable`` and gives each open subgoal a stable id
and a human label ("Step › ODE › cut 2 › dI step").  Tactics ask the session to apply kernel
rules; the session cannot make anything the kernel would not.  Every arithmetic question is
recorded as an :class:`Obligation` with its label, status, time and (exactly checked)
counterexample — that record is what the reports print.

Tactics may fail (raise :class:`TacticFailed`); :meth:`ProofSession.attempt` rolls the session
back to where it was, which is cheap because the Provable is immutable.
"""
from __future__ import annotations

import time
from contextlib import contextmanager

from dl.arith import z3bridge
from dl.kernel import ArithmeticNotProved, Provable, RuleError, Sequent, arithmetic_obligation
from dl.records import record
from dl.syntax import Formula


class TacticFailed(Exception):
    """A tactic did not apply.  The session is unchanged when this reaches the caller of
    :meth:`ProofSession.attempt`."""


@record
class Obligation:
    """One arithmetic question of a proof and what became of it."""
    label: str
    status: str                       # proved | open | refuted
    seconds: float
    reason: str
    counterexample: dict[str, str]
    formula: str

    def __init__(self, label: str, status: str, seconds: float, reason: str = "",
                 counterexample: dict[str, str] | None = None, formula: str = "") -> None:
        self.label = label
        self.status = status
        self.seconds = seconds
        self.reason = reason
        self.counterexample = {} if counterexample is None else counterexample
        self.formula = formula

    def as_json(self) -> dict:
        out = {"label": self.label, "status": self.status, "reason": self.reason,
               "seconds": round(self.seconds, 4)}
        if self.counterexample:
            out["counterexample"] = dict(self.counterexample)
        return out


@record(frozen=True)
class RuleApplication:
    """One kernel rule applied during a session, for explanations: where (label), what, on
    which goal, and which premises it left."""
    label: str
    rule: str
    args: tuple
    detail: str
    goal: Sequent
    premises: tuple[Sequent, ...]

    def __init__(self, label: str, rule: str, args: tuple, detail: str, goal: Sequent,
                 premises: tuple[Sequent, ...]) -> None:
        _set = object.__setattr__       # frozen
        _set(self, "label", label)
        _set(self, "rule", rule)
        _set(self, "args", args)
        _set(self, "detail", detail)
        _set(self, "goal", goal)
        _set(self, "premises", premises)


@record
class OpenGoal:
    label: str
    reason: str

    def __init__(self, label: str, reason: str) -> None:
        self.label = label
        self.reason = reason


class ProofSession:
    """A proof in progress: a kernel Provable plus labels, notes and recorded obligations."""

    def __init__(self, conclusion: Sequent | Formula, timeout: float = z3bridge.DEFAULT_TIMEOUT,
                 progress=None, budget=None):
        self.provable = Provable.start(conclusion)
        self.timeout = timeout
        self.budget = budget            # a dl.tactics.budget.StepBudget, or None: unlimited
        self._ids: list[int] = [0]
        self._next = 1
        self.labels: dict[int, str] = {0: ""}
        self.obligations: list[Obligation] = []
        self.notes: dict[int, str] = {}        # why a goal was left open
        self.progress = progress               # callable(str) or None
        self.rule_log: list[RuleApplication] = []        # every rule applied, for explain
        # auto's questions (dl.tactics.questions): how deep inside ``auto`` the session is
        # (outside it, e.g. a proof script's own steps, every question is asked as written),
        # and the questions that did not come back valid here, by (sequent, timeout)
        self.in_auto = 0
        # formulas the entry's own tactic names as invariants (dl.tactics.bellerophon.hints):
        # auto's loop and ODE candidates, tried first; guesses, checked like any other
        self.hints: tuple = ()
        self.not_valid: dict[tuple[Sequent, float], tuple[z3bridge.OracleAnswer, str]] = {}

    # ── goals ──
    def goals(self) -> list[int]:
        return list(self._ids)

    def is_open(self, gid: int) -> bool:
        """Is goal ``gid`` still open? (without copying the list of goals)"""
        return gid in self._ids

    def sequent(self, gid: int) -> Sequent:
        return self.provable.subgoals[self._index(gid)]

    def label(self, gid: int) -> str:
        return self.labels.get(gid, "")

    def _index(self, gid: int) -> int:
        try:
            return self._ids.index(gid)
        except ValueError:
            raise TacticFailed(f"goal {gid} is not open") from None

    @property
    def proved(self) -> bool:
        return self.provable.proved

    # ── rules ──
    def apply(self, gid: int, rule: str, *args, labels: list[str] | None = None,
              detail: str = "") -> list[int]:
        """Apply a kernel rule to goal ``gid``; returns the ids of its premises.  Spends one
        step of the entry's budget first (BudgetExhausted when there is none left)."""
        if self.budget is not None:
            self.budget.spend()
        beat = z3bridge.settings.step_beat      # a proof step is progress (the watchdog's)
        if beat is not None:
            beat()
        i = self._index(gid)
        try:
            new = self.provable.apply(i, rule, *args)
        except RuleError as exc:
            raise TacticFailed(str(exc)) from exc
        k = len(new.subgoals) - len(self.provable.subgoals) + 1
        base = self.labels.pop(gid, "")
        self.notes.pop(gid, None)
        ids = list(range(self._next, self._next + k))
        self._next += k
        self._ids[i:i + 1] = ids
        for j, nid in enumerate(ids):
            sub = labels[j] if labels and j < len(labels) and labels[j] else ""
            self.labels[nid] = f"{base} › {sub}" if base and sub else (sub or base)
        goal_seq = self.provable.subgoals[i]
        self.provable = new
        self.rule_log.append(RuleApplication(base, rule, tuple(args), detail, goal_seq,
                                             tuple(new.subgoals[i:i + k])))
        return ids

    def relabel(self, gid: int, label: str) -> None:
        self.labels[gid] = label

    def sublabel(self, gid: int, part: str) -> None:
        base = self.labels.get(gid, "")
        self.labels[gid] = f"{base} › {part}" if base else part

    # ── arithmetic ──
    def qe(self, gid: int, label: str | None = None, record: bool = True,
           remember: bool = False) -> bool:
        """Close ``gid`` by real arithmetic if the oracle proves it; otherwise leave it open
        and record why.  Returns whether it closed.

        With ``remember`` (auto's questions only), a sequent whose question did not come back
        valid earlier in this session with the same timeout is not asked again: what it
        answered is recorded again.  The budget that decides is z3's
        deterministic resource limit, so asking again could only repeat the answer; an
        answer stopped by the wall-clock cap depends on the machine and is not remembered."""
        name = label or self.label(gid) or "arithmetic"
        if self.progress:
            self.progress(name)
        seq = self.sequent(gid)
        key = (seq, self.timeout) if remember else None
        if remember and key in self.not_valid:
            ans, text = self.not_valid[key]
            self._not_proved(gid, name, ans, ans.seconds, text, record)
            return False
        start = time.perf_counter()
        try:
            self.apply(gid, "qe", self.timeout, detail="z3")
        except TacticFailed as exc:
            cause = exc.__cause__
            seconds = time.perf_counter() - start
            if isinstance(cause, ArithmeticNotProved):
                ans = cause.answer
                text = _obligation_text(seq) if record or remember else ""
                if remember and not _machine_dependent(ans):
                    self.not_valid[key] = (ans, text)
                self._not_proved(gid, name, ans, ans.seconds, text, record)
            else:
                if record:
                    self.obligations.append(Obligation(name, "open", seconds, str(exc)))
                self.notes[gid] = str(exc)
            return False
        cert = self.provable.certificates[-1]
        if record:
            note = "proof cache" if cert.source == "proof cache" else ""
            self.obligations.append(Obligation(name, "proved", cert.seconds, note,
                                               formula=str(cert.obligation)))
        return True

    def _not_proved(self, gid: int, name: str, ans: z3bridge.OracleAnswer, seconds: float,
                    text: str, record: bool) -> None:
        """Record a question that did not come back valid, and note why on its goal."""
        if record:
            status = "refuted" if ans.status == "invalid" else "open"
            reason = ans.reason if ans.status != "invalid" else _false(self.sequent(gid))
            self.obligations.append(Obligation(name, status, seconds, reason,
                                               dict(ans.counterexample), text))
        self.notes[gid] = _describe(ans)

    def leave_open(self, gid: int, reason: str) -> None:
        self.notes[gid] = reason

    # ── backtracking ──
    def snapshot(self):
        return (self.provable, list(self._ids), self._next, dict(self.labels),
                len(self.obligations), dict(self.notes), len(self.rule_log))

    def restore(self, snap) -> None:
        (self.provable, ids, self._next, labels, n_obl, notes, n_log) = snap
        self._ids = ids
        self.labels = labels
        del self.obligations[n_obl:]
        self.notes = notes
        del self.rule_log[n_log:]

    @contextmanager
    def attempt(self):
        """``with session.attempt(): ...`` — on TacticFailed, undo everything done inside."""
        snap = self.snapshot()
        try:
            yield
        except TacticFailed:
            self.restore(snap)
            raise

    def open_goals(self) -> list[OpenGoal]:
        return [OpenGoal(self.label(g), self.notes.get(g, "not proved")) for g in self._ids]


FALSE_OBLIGATION = "the obligation is false"


def _false(seq: Sequent) -> str:
    """Why an obligation is not proved when z3 found its question false.  QE asks only the
    first-order formulas of the goal; when it left some out, what is false is the question,
    not (necessarily) the goal: ``⊢ (x)' = x'`` is true, and QE asked ``false``."""
    from dl.semantics import is_first_order
    left_out = sum(not is_first_order(f) for f in (*seq.ante, *seq.succ))
    if not left_out:
        return FALSE_OBLIGATION
    return (f"{FALSE_OBLIGATION} as asked: z3 was asked its first-order part, without the "
            f"{left_out} formula{'s' if left_out > 1 else ''} that "
            f"{'are' if left_out > 1 else 'is'} not first-order real arithmetic")


def _describe(ans: z3bridge.OracleAnswer) -> str:
    if ans.status == "invalid":
        cx = ", ".join(f"{k}={v}" for k, v in ans.counterexample.items())
        return f"counterexample to this obligation: {cx}" if cx else "the obligation is false"
    return ans.reason


def _machine_dependent(ans: z3bridge.OracleAnswer) -> bool:
    """Might asking again answer otherwise?  Only when the wall-clock cap stopped z3 (the one
    outcome that depends on the machine's load, see :mod:`dl.arith.z3bridge`) or z3 raised
    an error (e.g. interrupted); the resource limit, the CPU cap (it depends on the processor,
    which a session does not change), an unsupported formula and a checked counterexample are
    the same every time."""
    return ans.status == "unknown" and ("wall-clock cap" in ans.reason
                                        or ans.reason.startswith("z3 error"))


def _obligation_text(seq: Sequent) -> str:
    try:
        return str(arithmetic_obligation(seq))
    except Exception:  # only for display
        return str(seq)
