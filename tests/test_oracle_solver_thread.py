"""The oracle's helper thread starts with the second question (``z3bridge._FreshSolvers``): a
one-question run makes exactly one z3 context and no thread; from the second question on,
the next solver is made ahead as before.  Answers never depend on where a solver was made
(``tests/test_oracle_budget.py`` compares with solvers made on the spot)."""
from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import z3

from dl.arith import z3bridge
from dl.parse import parse_formula

ROOT = Path(__file__).resolve().parent.parent

TRIVIAL = """ArchiveEntry "trivial"
ProgramVariables Real x; End.
Problem x >= 0 -> x + 1 > 0 End.
End.
"""

# counts the contexts z3bridge makes during a `dl verify` and the threads alive at its end
# the entry is proved in a child process (dl/pipeline/isolate.py): the child reports what it
# made, at the end of its work, through a file
PROBE = """
import io, json, os, sys, contextlib, tempfile, threading
sys.path.insert(0, sys.argv[1])
from dl.arith import z3bridge
made = []
real = z3bridge._fresh_solver
z3bridge._fresh_solver = lambda *a: made.append(1) or real(*a)
import dl.cli as cli
import dl.gate as gate
where = tempfile.mktemp()
work = gate._item_in_child
def probed(*a, **k):
    out = work(*a, **k)
    with open(where, "w") as fh:
        json.dump({"contexts": len(made),
                   "threads": [t.name for t in threading.enumerate()]}, fh)
    return out
gate._item_in_child = probed
with contextlib.redirect_stdout(io.StringIO()) as out:
    code = cli.main(sys.argv[2:])
with open(where) as fh:
    child = json.load(fh)
os.unlink(where)
print(json.dumps({"code": code, "out": out.getvalue(), "contexts": len(made) + child["contexts"],
                  "threads": sorted({t.name for t in threading.enumerate()}
                                    | set(child["threads"]))}))
"""


def run_cli(*args: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, str(ROOT), *args], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_a_one_question_run_makes_one_context_and_no_helper(tmp_path):
    f = tmp_path / "trivial.kyx"
    f.write_text(TRIVIAL)
    result = run_cli("verify", "-q", "--no-cache", str(f))
    assert result["code"] == 0 and "PROVED" in result["out"]
    assert result["contexts"] == 1
    # no solver helper; the CPU-cap watch (z3bridge._CpuWatch) is started with the first
    # question, which it must watch too (a thread, no z3 context)
    assert set(result["threads"]) <= {"MainThread", "z3-cpu-cap"}
    assert "z3-solvers" not in result["threads"]


class _Marked(z3bridge._FreshSolvers):
    """A source whose helper thread is known as its own: other tests' helpers (or the
    module's) may still be making a solver with the patched ``_fresh_solver``."""

    def _run(self) -> None:
        threading.current_thread().source = self
        super()._run()


def _where(solvers) -> str:
    here = threading.current_thread()
    return "helper" if getattr(here, "source", None) is solvers else here.name


def test_the_helper_starts_with_the_second_question_and_then_works_ahead(monkeypatch):
    solvers = _Marked()
    made = []
    real = z3bridge._fresh_solver

    def counted(*a):
        if _where(solvers) in ("helper", "MainThread"):
            made.append(_where(solvers))
        return real(*a)
    monkeypatch.setattr(z3bridge, "_fresh_solver", counted)
    first = solvers.take()
    assert made == ["MainThread"] and solvers._thread is None       # made here, nothing ahead
    solvers.release(first)
    assert first.ctx is None                                         # deleted at once
    second = solvers.take()                                          # the helper made it
    assert solvers._thread is not None and made == ["MainThread", "helper"]
    with solvers._cv:                                                # and makes the third ahead
        assert solvers._cv.wait_for(lambda: solvers._slot is not None, timeout=120)
    assert made == ["MainThread", "helper", "helper"]
    solvers.release(second)
    third = solvers.take()
    assert third.solver is not None and third is not second
    solvers.release(third)


def test_a_failure_of_the_helper_reaches_the_second_asker(monkeypatch):
    # the first solver is made on the spot, so the helper's first one is the second question's
    solvers = _Marked()
    real = z3bridge._fresh_solver
    failed = []

    def failing(*a):
        if _where(solvers) == "helper" and not failed:
            failed.append(1)
            raise z3.Z3Exception("no memory")
        return real(*a)
    monkeypatch.setattr(z3bridge, "_fresh_solver", failing)
    got = []

    def ask():
        for _ in range(3):
            try:
                got.append(solvers.take())
            except z3.Z3Exception as exc:
                got.append(exc)
    asker = threading.Thread(target=ask, daemon=True)
    asker.start()
    asker.join(120)                      # a helper that died would leave take() waiting
    assert not asker.is_alive(), "take() waits forever after the helper failed"
    assert got[0].solver is not None and isinstance(got[1], z3.Z3Exception)
    assert got[2].solver is not None     # the helper goes on making solvers
    for prepared in (got[0], got[2]):
        solvers.release(prepared)


def test_answers_are_the_same_for_the_first_and_later_questions():
    f = parse_formula("x^2 + y^2 >= 2*x*y")
    g = parse_formula("x*y > 0 -> x > 0")
    solvers = z3bridge._FreshSolvers()
    saved, z3bridge._solvers = z3bridge._solvers, solvers
    try:
        answers = [(a.status, a.counterexample, a.resources)
                   for a in map(z3bridge.decide, [f, g, f, g])]
    finally:
        z3bridge._solvers = saved
    assert answers[0] == answers[2] and answers[1] == answers[3]
    assert answers[0][0] == "valid" and answers[1][0] == "invalid"
