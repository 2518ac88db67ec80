"""``auto`` on archives in the shape of KeYmaera X's tutorials: the bouncing ball, ping-pong
and car families prove (with their annotations, and without where none is needed); their false
variants do not, and each fails where it must.  Also: symbolic execution after an ODE, and loop
invariants generated where none is annotated — each checked by the kernel."""
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.kernel import Provable, Sequent, replay
from dl.parse import parse_archive, parse_formula
from dl.tactics.auto import auto, loop_candidates
from dl.tactics.core import ProofSession
from dl.verify import resolve_target

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ARCHIVES = Path(__file__).resolve().parent / "corpus" / "auto_archives"
TRUE_FILES = ["bouncing_balls.kyx", "pingpong.kyx", "cars.kyx"]

# where each false variant must fail: the label of its first open goal
FALSE_FAILS_AT = {
    "False/ball bounces higher": "Step › after the ODE › choice right",       # the bounce
    "False/ball falls through the floor": "Step › after the ODE › choice left",  # ?true
    "False/one hop thrown upwards": "after the ODE",
    "False/ping-pong paddle too low": "Post",               # the invariant allows p up to 5
    "False/car forgets the reaction time": "Step › choice right",   # the accelerating branch
    "False/car drives backwards": "Step",                   # braking below v=0
}


def _results(file: str) -> dict:
    """The entries of one archive, by name: its pinned statuses' run (test_statuses.py), made
    once per process (conftest.verified); the tests that read it run on that run's worker."""
    model, proof = resolve_target(str(ARCHIVES / file))
    res = verified(model, proof)
    assert not res.error, res.error
    return {e.name: e for e in res.entries}


def _names(file: str) -> list[str]:
    return [e.name for e in parse_archive((ARCHIVES / file).read_text(), file).entries]


def _true_entries():
    return [pytest.param(f, name, id=name, marks=shares_proof(ARCHIVES / f))
            for f in TRUE_FILES for name in _names(f)]


@pytest.mark.parametrize("file, name", _true_entries())
def test_tutorial_shape_is_proved(file, name):
    e = _results(file)[name]
    assert e.status == "proved", f"{name}: {e.message}"
    # the kernel's own object, and it replays
    prov = e.session.provable
    assert type(prov) is Provable and replay(prov.conclusion, prov.steps).proved


@pytest.mark.parametrize("name", sorted(FALSE_FAILS_AT))
@shares_proof(ARCHIVES / "false_variants.kyx")
def test_false_variant_fails_where_it_must(name):
    e = _results("false_variants.kyx")[name]
    assert e.status in ("open", "refuted"), f"{name} must not be proved"
    first = e.session.goals()[0]
    assert e.session.label(first).startswith(FALSE_FAILS_AT[name]), e.session.label(first)


def test_every_false_variant_is_listed():
    names = [n for f in TRUE_FILES + ["false_variants.kyx"] for n in _names(f)]
    assert {n for n in names if n.startswith("False/")} == set(FALSE_FAILS_AT)


def _auto(text: str) -> ProofSession:
    s = ProofSession(parse_formula(text))
    auto(s)
    return s


def test_symbolic_execution_continues_after_an_ode():
    # the ODE keeps x>0 (a cut proved by dI), then the assignment is executed
    s = _auto("x>0 & c>=0 -> [{x'=c}; x:=x+1;] x>1")
    assert s.proved
    assert any(r.rule == "dW" and not _first_order(r.goal) for r in s.rule_log)


def _first_order(seq: Sequent) -> bool:
    from dl.semantics import is_first_order
    return all(is_first_order(f) for f in seq.succ)


def test_after_an_ode_a_wrong_claim_stays_open():
    s = _auto("x>0 & c>=0 -> [{x'=-c}; x:=x+1;] x>1")
    assert not s.proved


def test_domain_initially_holds_when_solving():
    # the run starts inside the domain x>=5, so after it x>=5 and (never moving down) x=5
    s = _auto("x<=5 & v<=0 & g>0 -> [{x'=v, v'=-g & x>=5}; ?x>=5;] x<=5")
    assert s.proved
    # but without the bound at the start the claim is false and stays open
    assert not _auto("v<=0 & g>0 -> [{x'=v, v'=-g & x>=5}; ?x>=5;] x<=5").proved


def test_loop_invariant_generated_from_preserved_initial_conditions():
    # x>=0 alone is not inductive (v changes); x>=0 & v>=0 is, and is found
    s = _auto("x>=0 & v>=0 -> [{v:=v+1; x:=x+v;}*] x>=0")
    assert s.proved
    s2 = ProofSession(parse_formula("x>=0 & v>=0 -> [{v:=v+1; x:=x+v;}*] x>=0"))
    (g,) = s2.apply(0, "implyR", 1)
    (g,) = s2.apply(g, "andL", -1)
    assert loop_candidates(s2, g, 1) == parse_formula("x>=0 & v>=0")


def test_generated_loop_invariant_never_proves_a_false_claim():
    assert not _auto("x>=0 & v>=-5 -> [{v:=v-1; x:=x+v;}*] x>=0").proved
    assert not _auto("x>=0 & v>=0 -> [{v:=v-1; x:=x+v;}*] x>=0").proved


# ───────────────────────────── bench/archives.py ─────────────────────────────

# HHLPy's problems: the translation is tested in tests/test_parse_hhl.py

def test_bench_reads_hhlpy_problems(tmp_path):
    from bench.archives import main
    (tmp_path / "stops.hhl").write_text("pre [x == 1]; {x_dot = 1 & x < 4} post [x == 4];")
    (tmp_path / "never.hhl").write_text("pre [x == 1]; {x_dot = 1 & x < 4} post [x < 4];")
    (tmp_path / "bad.hhl").write_text("pre [x == 1];\nwait(1);\npost [x == 1];")
    out = tmp_path / "rows.json"
    assert main([str(tmp_path), "--budget", "120", "--json", str(out)]) == 0
    import json
    saved = json.loads(out.read_text())
    status = {Path(r["file"]).name: r["status"] for r in saved["rows"]}
    assert status == {"stops.hhl": "proved (auto)", "never.hhl": "open"}
    (bad,) = saved["unread"]
    assert bad["error"].startswith(f"{tmp_path / 'bad.hhl'}:2:1: ")


def test_bench_reports_counts_and_alarms(tmp_path, capsys):
    from bench.archives import main
    (tmp_path / "a.kyx").write_text((ARCHIVES / "cars.kyx").read_text())
    # a true entry in a file named "false": proving it must raise the alarm
    (tmp_path / "b-false.kyx").write_text(
        'ArchiveEntry "x" ProgramVariables Real x; End. Problem x>0 -> [x:=x+1;]x>0 End. End.')
    (tmp_path / "c.kyx").write_text("ArchiveEntry \"broken\" Problem x> End. End.")
    assert main([str(tmp_path), "--budget", "120"]) == 0
    out = capsys.readouterr().out
    assert "per status:" in out and "per first open reason:" in out and "median" in out
    assert "proved (auto)" in out and "error" in out     # the broken entry, with its reason
    assert "soundness alarms (proved, but the name says false): 1" in out
    assert "ALARM" in out and "b-false.kyx" in out


def test_bench_reason_categories_are_a_fixed_small_set(capsys):
    from bench.archives import REASON_CATEGORIES, reason_category, report
    cases = {
        ("open", "ODE invariant step: arithmetic: counterexample (obligation false)"): 0,
        ("open", "after the ODE: arithmetic: counterexample (obligation false)"): 1,
        ("open", "loop, auto's guess: arithmetic: counterexample (obligation false)"): 2,
        ("open", "loop: arithmetic: counterexample (obligation false)"): 3,
        ("open", "a modal fact left out: arithmetic: counterexample (obligation false)"): 4,
        ("open", "arithmetic: counterexample (obligation false)"): 5,       # an old run's row
        ("open", "arithmetic: z3 unknown/timeout"): 6,
        ("open", "unsupported: exponent N is not a small natural number"): 7,
        ("open", "diamond modality"): 8,
        ("error", "error: hybrid games are not supported (the dual {...}^@)"): 9,
        ("error", "tactic stopped at dI"): 10,
        ("error", "error: a is declared twice"): 11,
        ("error", "error: __________ is an exercise blank: fill it in first"): 12,
        ("over budget", "entry budget"): 13,
        ("killed", "killed after 60 s (wall clock)"): 14,
        ("open", "auto cannot handle a program"): 15,
    }
    for (status, reason), k in cases.items():
        assert reason_category(status, reason) == REASON_CATEGORIES[k], reason
    assert len(set(REASON_CATEGORIES)) == len(REASON_CATEGORIES) <= 16
    rows = [{"status": st, "reason": why, "file": "/x/benchmarks/a.kyx", "index": i,
             "entry": f"e{i}", "method": "auto", "seconds": 1.0}
            for i, (st, why) in enumerate(cases)]
    rows.append({"status": "proved (auto)", "reason": "", "file": "/x/benchmarks/a.kyx",
                 "index": 99, "entry": "p", "method": "auto", "seconds": 1.0})
    report(Path("/x"), rows, [])
    out = capsys.readouterr().out
    table = out.split("not proved, by reason category:")[1]
    for cat in REASON_CATEGORIES:          # every category, in order, even when 0
        assert cat in table
    assert table.index(REASON_CATEGORIES[0]) < table.index(REASON_CATEGORIES[-1])


def test_bench_cpu_seconds_counts_this_process_work():
    import os
    import sys

    from bench.archives import _used, cpu_seconds
    if not sys.platform.startswith("linux"):
        pytest.skip("/proc is Linux's")
    before = cpu_seconds(os.getpid())
    sum(i * i for i in range(300_000))          # some work of this process
    after = cpu_seconds(os.getpid())
    assert before is not None and after >= before >= 0
    assert cpu_seconds(2**22 + 12345) is None    # no such process
    assert _used(os.getpid(), 7.5, cpu=False) == 7.5   # without --cpu: the wall clock


def _spin(*args) -> None:          # a child that works and never answers
    while True:
        pass


def test_bench_cpu_budget_kills_by_the_entry_own_time(monkeypatch):
    """With cpu=True the budget counts the child's CPU seconds: a child that only works is
    killed once it has used the budget, and the row says CPU (the child never answers, so
    the verdict cannot depend on how fast the machine is)."""
    import sys

    import bench.archives as A
    if not sys.platform.startswith("linux"):
        pytest.skip("/proc is Linux's")
    monkeypatch.setattr(A, "_child", _spin)
    # the wall-clock safety net out of the way: on a busy machine the child may get its
    # 0.05 s of CPU only after CPU_WALL_FACTOR x 0.05 s of wall clock
    monkeypatch.setattr(A, "CPU_WALL_FACTOR", 100_000)
    rows = A.run([(ARCHIVES / "cars.kyx", 0, "x")], 0.05, 5.0, 1, False, cpu=True)
    assert [r["status"] for r in rows] == ["killed"] and "(CPU)" in rows[0]["reason"]


def test_bench_modelplex_inputs_are_apart_and_alarm_when_proved(capsys):
    """ModelPlex's monitor inputs (pre -> <ctrl>(xpost()=x & ...)) are false as theorems: they
    are left out of the main figure, and one reported proved raises the soundness alarm."""
    from bench.archives import file_class, report
    mx = "/c/casestudies/modelplex/fm11/llc-mx.key"
    assert file_class(mx) == "ModelPlex inputs"
    assert file_class("/c/casestudies/modelplex/iccps12/vsl-ctrl.key") == "ModelPlex inputs"
    assert file_class("/c/casestudies/modelplex/iccps12/vsl.key") == "case studies"
    rows = [{"status": "proved (auto)", "method": "auto", "reason": "", "seconds": 1.0,
             "file": mx, "index": 0, "entry": ""},
            {"status": "proved (auto)", "method": "auto", "reason": "", "seconds": 1.0,
             "file": "/c/casestudies/modelplex/iccps12/vsl.key", "index": 0, "entry": ""}]
    report(Path("/c"), rows, [])
    out = capsys.readouterr().out
    assert "ModelPlex inputs or parser tests: 1/1 proved" in out
    assert "soundness alarms (proved, but the name says false): 1" in out and "llc-mx.key" in out


def test_an_invariant_about_an_undefined_predicate_is_a_blank_auto_fills_itself(tmp_path):
    # KeYmaera X's cpsweek tutorial: @invariant(J(v)) with J declared, not defined — no step
    # can prove anything about J, so auto generates its own invariant (v<11 here)
    text = """Functions. R b. B J(R). End.
ProgramVariables. R x. R v. R a. End.
Problem.
  b>0 & v<10 -> [{{?false; ++ a:=-b;}; {x'=v,v'=a}}*@invariant(J(v))]v<11
End.
"""
    path = tmp_path / "blank.key"
    path.write_text(text)
    (entry,) = verified(path).entries
    assert entry.status == "proved", entry.message
    false = tmp_path / "blank_false.key"          # the same blank on a false claim: not proved
    false.write_text(text.replace("a:=-b;", "a:=b;"))
    (entry,) = verified(false).entries
    assert entry.status != "proved"
