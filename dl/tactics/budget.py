"""A deterministic budget per entry, in proof steps (``dl verify --entry-budget N``).

One step is one kernel rule application attempted by a proof session — an arithmetic
question is one too (``qe`` is a kernel rule), whether z3 or the proof cache answers it, and
whether it comes back valid or not.  A step that fails or is rolled back (``attempt``) is
still spent.  So the same entry, with the same tactic and the same z3, spends the same steps
on a quiet and on a loaded machine: the verdict "over budget" never depends on the clock.
(Each question's own effort is bounded by z3's deterministic resource limit,
:mod:`dl.arith.z3bridge`; what is not counted is the work between steps: sympy's Lie
derivatives, auto's search for candidates.)

An entry over its budget is ``open`` with the reason "entry budget: N steps used up", never
proved and never an error; the session's tactic, the fallback to ``auto`` and auto's scratch
sessions all spend from the one budget of the entry.
"""
from __future__ import annotations


class BudgetExhausted(Exception):
    """The entry spent its budget.  Not a TacticFailed: no tactic may catch it and go on."""

    def __init__(self, limit: int):
        self.limit = limit
        super().__init__(f"entry budget: {limit} steps used up")


class StepBudget:
    """Steps left for one entry."""

    def __init__(self, limit: int):
        if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
            raise ValueError(f"an entry budget must be a positive number of steps, not {limit!r}")
        self.limit = limit
        self.spent = 0

    def spend(self) -> None:
        self.spent += 1
        if self.spent > self.limit:
            raise BudgetExhausted(self.limit)


class _EntryBudget:
    """The budget each entry of this run gets (``None``: unlimited); set by the gate for its
    run, in each worker process, like :data:`dl.pipeline.verdict.RECHECK`."""

    def __init__(self) -> None:
        self.limit: int | None = None

    def new(self) -> StepBudget | None:
        return None if self.limit is None else StepBudget(self.limit)


ENTRY_BUDGET = _EntryBudget()
