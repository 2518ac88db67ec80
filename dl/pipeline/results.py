"""What verification produced, entry by entry: the data every report reads.

An entry is identified by ``(file, index)``: ``index`` is its 0-based position in its file.
Its ``name`` is only a label — two entries of one file may share a name, and nothing here
looks an entry up by it.
"""
from __future__ import annotations

from dl.digest import sha256
from dl.records import record
from dl.tactics.core import Obligation, ProofSession
from dl.vacuity.record import VacuityReport

SCHEMA_VERSION = 1       # of the --json report (dl/report/schema/report-v1.json)


@record
class EntryResult:
    name: str
    status: str                      # proved | open | refuted | error
    seconds: float
    message: str
    obligations: list[Obligation]
    method: str
    session: ProofSession | None
    input_error: bool                # the entry itself is malformed (exit code 2)
    index: int                       # 0-based position of the entry in its file
    problem: str                     # the expanded Problem, printed as .kyx text ("" if none)
    vacuity: VacuityReport | None    # what the vacuity checks found (dl.vacuity), if run

    def __init__(self, name: str, status: str, seconds: float, message: str,
                 obligations: list[Obligation] | None = None, method: str = "auto",
                 session: ProofSession | None = None, input_error: bool = False,
                 index: int = -1, problem: str = "",
                 vacuity: VacuityReport | None = None) -> None:
        self.name = name
        self.status = status
        self.seconds = seconds
        self.message = message
        self.obligations = [] if obligations is None else obligations
        self.method = method
        self.session = session
        self.input_error = input_error
        self.index = index
        self.problem = problem
        self.vacuity = vacuity

    @property
    def z3_seconds(self) -> float:
        return sum(o.seconds for o in self.obligations)

    @property
    def problem_sha256(self) -> str:
        """SHA-256 of :attr:`problem` (UTF-8): which statement this verdict is about."""
        return problem_digest(self.problem) if self.problem else ""

    def as_json(self) -> dict:
        return {"index": self.index, "name": self.name, "status": self.status,
                "seconds": round(self.seconds, 4), "message": self.message,
                "method": self.method, "input_error": self.input_error,
                "problem": self.problem or None,
                "problem_sha256": self.problem_sha256 or None,
                "obligations": [o.as_json() for o in self.obligations],
                **({"vacuity": self.vacuity.as_json()} if self.vacuity is not None else {})}


def problem_digest(text: str) -> str:
    return sha256(text.encode("utf-8")).hexdigest()


@record
class FileResult:
    file: str
    entries: list[EntryResult]
    error: str                       # the file as a whole cannot be read: file:line:col: message

    def __init__(self, file: str, entries: list[EntryResult], error: str = "") -> None:
        self.file = file
        self.entries = entries
        self.error = error

    @property
    def status(self) -> str:
        if self.error:
            return "error"
        return "proved" if all(e.status == "proved" for e in self.entries) else "failed"

    def as_json(self) -> dict:
        out = {"file": self.file, "entries": [e.as_json() for e in self.entries]}
        if self.error:
            out["error"] = self.error
        return out
