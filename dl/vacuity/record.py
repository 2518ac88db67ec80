"""What the vacuity checks found for one entry: plain data that every report reads.

A :class:`Check` is one question about the entry's runs (is the precondition satisfiable? is
this ODE's domain non-empty when it starts? can the controller act? can time reach the next
decision?) with its answer and its evidence.  The answers, and what each one establishes:

==============  ===========================================================================
``witness``     an exact rational state, checked by the exact evaluator (and, where it says
                *reachable*, reached by an exact re-run from a state satisfying the
                precondition): a theorem that the set is non-empty
``vacuous``     a kernel proof that the set is empty (``¬Pre``, ``Pre -> [ctrl]false``, ...):
                a theorem that the proof says nothing about the system's runs past this point
``not shown``   neither: the search found no witness within its budget and no emptiness proof
``time-lock``   a certified time-lock: an exactly re-run reachable state where ``t < T`` and no
                evolution of positive length stays in the domain (the blocking atom is named)
``none found``  the time-lock search found nothing: evidence, never a proof that none exists
``proved``      (non-blocking only) the kernel proved the formula that rules time-lock out
``not applicable``  the check does not apply to the entry's shape (said why)
==============  ===========================================================================

The record lives next to the entry's result (``EntryResult.vacuity``) and travels with it
(pickled between processes, as JSON in reports); nothing here decides a verdict: the entry's
status stays what the verdict step said, and :func:`gate_failures` only says what the gate
makes of the checks.
"""
from __future__ import annotations

from dl.records import record

# the kinds of check, in the order they are reported (issue 22: a, b, c, d, e)
KINDS = ("precondition", "loop-head", "domain", "controller", "time-lock", "non-blocking")
VACUOUS_KINDS = frozenset({"precondition", "loop-head", "domain", "controller"})
STATUSES = ("witness", "vacuous", "not shown", "time-lock", "none found", "proved",
            "not applicable")
EFFORTS = ("off", "quick", "full")


@record
class Check:
    kind: str                  # one of KINDS
    status: str                # one of STATUSES
    subject: str               # what was asked about (a formula, an atom, "ODE #1")
    detail: str                # the evidence in words: how the witness was found, which proof
    witness: dict[str, str]    # an exact state (variable -> rational as text), if any
    marked: bool               # a time-lock on an atom the model marks @saturation

    def __init__(self, kind: str, status: str, subject: str = "", detail: str = "",
                 witness: dict[str, str] | None = None, marked: bool = False) -> None:
        if kind not in KINDS:
            raise ValueError(f"unknown vacuity check {kind!r}")
        if status not in STATUSES:
            raise ValueError(f"unknown vacuity status {status!r}")
        self.kind = kind
        self.status = status
        self.subject = subject
        self.detail = detail
        self.witness = dict(witness or {})
        self.marked = marked

    def as_json(self) -> dict:
        out = {"check": self.kind, "status": self.status, "subject": self.subject,
               "detail": self.detail}
        if self.witness:
            out["witness"] = dict(self.witness)
        if self.kind == "time-lock":
            out["saturation"] = self.marked
        return out

    @classmethod
    def from_json(cls, d: dict) -> "Check":
        return cls(d["check"], d["status"], d.get("subject", ""), d.get("detail", ""),
                   d.get("witness"), bool(d.get("saturation", False)))

    def line(self) -> str:
        """One line for the text report."""
        head = f"{self.kind}: {self.status}"
        if self.subject:
            head += f" — {self.subject}"
        return head + (f" ({self.detail})" if self.detail else "")


_VACUOUS_NOTE = {
    "precondition": "the precondition is unsatisfiable (kernel proof of ¬Pre)",
    "loop-head": "no run reaches {0} (kernel proof of Pre -> [steps]false)",
    "domain": "{0} is false wherever the ODE starts (kernel proof of Pre -> [steps]¬Q)",
    "controller": "every branch of the {0} fails its tests (kernel proof of "
                  "Pre -> [steps; ctrl]false)",
}


@record
class VacuityReport:
    effort: str                # quick | full
    checks: list[Check]
    seconds: float

    def __init__(self, effort: str, checks: list[Check] | None = None,
                 seconds: float = 0.0) -> None:
        self.effort = effort
        self.checks = [] if checks is None else list(checks)
        self.seconds = seconds

    @property
    def vacuous(self) -> list[Check]:
        """Checks with a kernel proof that the runs they ask about do not exist."""
        return [c for c in self.checks if c.status == "vacuous" and c.kind in VACUOUS_KINDS]

    @property
    def time_locks(self) -> list[Check]:
        return [c for c in self.checks if c.status == "time-lock" and c.kind == "time-lock"]

    def note(self) -> str:
        """What the verdict line says in brackets, or "" for nothing to say."""
        if self.vacuous:
            c = self.vacuous[0]
            return f"vacuous: {_VACUOUS_NOTE[c.kind].format(c.subject)}"
        return ""

    def as_json(self) -> dict:
        return {"effort": self.effort, "vacuous": bool(self.vacuous),
                "time_lock": bool(self.time_locks), "seconds": round(self.seconds, 4),
                "checks": [c.as_json() for c in self.checks]}

    @classmethod
    def from_json(cls, d: dict | None) -> "VacuityReport | None":
        if not d:
            return None
        return cls(d.get("effort", "quick"), [Check.from_json(c) for c in d.get("checks", [])],
                   float(d.get("seconds", 0.0)))


def gate_failures(report: VacuityReport | None, allow_vacuous: bool = False,
                  strict: bool = False) -> list[str]:
    """Why the CI gate fails an entry whose proof is this vacuous (empty: it does not).

    A vacuous entry (precondition, loop head, domain or controller proved empty) fails unless
    ``allow_vacuous``; a certified time-lock fails only under ``strict``, and then unless its
    blocking atom is marked ``@saturation`` in the model."""
    if report is None:
        return []
    out = []
    if not allow_vacuous:
        out += [f"vacuous: {c.kind} — {c.subject}: {c.detail}" for c in report.vacuous]
    if strict:
        out += [f"time-lock: {c.subject} ({c.detail})" for c in report.time_locks
                if not c.marked]
    return out


__all__ = ["Check", "VacuityReport", "gate_failures", "KINDS", "STATUSES", "EFFORTS",
           "VACUOUS_KINDS"]
