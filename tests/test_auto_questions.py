"""How ``auto`` asks its arithmetic questions (``dl/tactics/questions.py``): fewer and smaller,
and never with another outcome than asking them in full.

- a question that did not come back valid is asked once per session, and recorded again as
  it was (:meth:`ProofSession.qe` with ``remember``);
- the kernel's ``close``/``close_true``/``close_false`` (after ``weaken`` and ``andL`` for a
  conjunct) settle a goal without z3;
- a question weakened to the facts that share variables with the goal proves the goal only
  when it is valid; otherwise the full question is asked, and only it may refute;
- none of this outside ``auto``: a proof script's questions stay exactly as written.

These tests count z3's questions (``z3bridge.settings.asked``), so they do not share answers.
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from dl.arith import z3bridge
from dl.arith.exact import eval_formula
from dl.kernel import Sequent, arithmetic_obligation, replay
from dl.parse import parse_formula
from dl.tactics import questions
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession

ROOT = Path(__file__).resolve().parent.parent


def F(s: str):
    return parse_formula(s)


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(map(F, ante)), tuple(map(F, succ)))


@pytest.fixture(autouse=True)
def no_cache():
    z3bridge.configure(cache=None, dump_dir=None)


def asked(fn) -> int:
    before = z3bridge.settings.asked
    fn()
    return z3bridge.settings.asked - before


def run_auto(goal) -> tuple[ProofSession, int]:
    s = ProofSession(goal)
    n = asked(lambda: auto(s))
    return s, n


def records(s: ProofSession) -> list[tuple]:
    return [(o.label, o.status, o.reason, dict(o.counterexample), o.formula)
            for o in s.obligations]


def switched(monkeypatch, cheap: bool, weaken: bool, remember: bool = True) -> None:
    monkeypatch.setattr(questions, "CHEAP_RULES", cheap)
    monkeypatch.setattr(questions, "WEAKEN", weaken)
    monkeypatch.setattr(questions, "REMEMBER", remember)


def intermediate_by_auto():
    from dl.verify import resolve_target, verify_file
    model, _ = resolve_target(str(ROOT / "models" / "intermediate.kyx"))
    result = {}
    result["n"] = asked(lambda: result.setdefault("r", verify_file(model, proof_module=None)))
    return result["r"].entries[0], result["n"]


# ───────────────────────────── 1. asked once ─────────────────────────────

def test_a_question_that_failed_is_not_asked_again_and_is_recorded_as_before(monkeypatch):
    switched(monkeypatch, cheap=False, weaken=False, remember=False)
    plain, n_plain = intermediate_by_auto()
    switched(monkeypatch, cheap=False, weaken=False, remember=True)
    memo, n_memo = intermediate_by_auto()
    assert memo.status == plain.status == "open"
    # the same records (label, status, reason, counterexample, formula), fewer questions
    assert [(o.label, o.status, o.reason, o.counterexample, o.formula) for o in memo.obligations] \
        == [(o.label, o.status, o.reason, o.counterexample, o.formula) for o in plain.obligations]
    assert n_memo < n_plain


def test_remembered_per_sequent_and_timeout():
    goal = S(["x > 0"], ["x > 1"])
    s = ProofSession(goal)
    s.in_auto = 1
    assert asked(lambda: questions.ask(s, 0)) == 1
    assert asked(lambda: questions.ask(s, 0)) == 0          # the same sequent: remembered
    assert [o.status for o in s.obligations] == ["refuted", "refuted"]
    assert s.obligations[0].counterexample == s.obligations[1].counterexample
    s.timeout = 3.0                                          # another budget: asked again
    assert asked(lambda: questions.ask(s, 0)) == 1
    other = ProofSession(goal)                               # another session: asked again
    other.in_auto = 1
    assert asked(lambda: questions.ask(other, 0)) == 1


def test_a_wall_clock_answer_is_not_remembered(monkeypatch):
    """The wall-clock cap depends on the machine's load: such an answer is asked again."""
    capped = z3bridge.OracleAnswer("unknown", 0.1, "z3 gave no answer (unknown): wall-clock "
                                   "cap hit (500 s) before the resource limit")
    limit = z3bridge.OracleAnswer("unknown", 0.1, "z3 gave no answer (unknown): resource "
                                  "limit reached (rlimit 30,000,000 z3 steps)")
    for answer, times in ((capped, 2), (limit, 1)):
        calls = []
        monkeypatch.setattr(z3bridge, "decide",
                            lambda f, timeout=None, rlimit=None, a=answer: calls.append(f) or a)
        s = ProofSession(S(["x > 0"], ["x > 1"]))
        s.in_auto = 1
        assert not questions.ask(s, 0) and not questions.ask(s, 0)
        assert len(calls) == times
        assert [o.reason for o in s.obligations] == [answer.reason] * 2


# ───────────────────────────── 2. without z3 ─────────────────────────────

@pytest.mark.parametrize("ante,succ", [
    (["y > 0", "x^2 > 3"], ["x^2 > 3"]),                     # close
    (["y > 0"], ["x > 0", "true"]),                          # close_true
    (["y > 0", "false"], ["x > 0"]),                         # close_false
    (["y > 0", "(a > 0 & (x^2 > 3 & b > 0)) & c > 0"], ["x^2 > 3"]),   # a conjunct
    (["y > 0", "a > 0 & (b > 0 & false)"], ["x > 0"]),       # false as a conjunct
])
def test_closed_by_the_kernels_cheap_rules(ante, succ):
    goal = S(ante, succ)
    s = ProofSession(goal)
    s.in_auto = 1
    assert asked(lambda: questions.ask(s, 0)) == 0
    assert s.proved and not s.obligations
    assert replay(goal, s.provable.steps).proved


@pytest.mark.parametrize("ante,succ", [
    (["x/x = 1 | x/x != 1"], ["x/x = 1 | x/x != 1"]),       # qe refuses: 1/0 is unspecified
    (["1/x > 0"], ["y > 0", "true"]),
    (["y > 0", "false"], ["f(1/x) > 0"]),                  # a division inside an argument
])
def test_not_closed_without_z3_where_a_division_needs_its_guard(ante, succ):
    s = ProofSession(S(ante, succ))
    assert not questions.close_cheaply(s, 0)
    assert s.provable.steps == ()
    # a nonzero number is a harmless divisor, and so is one the antecedent says is nonzero
    assert questions.close_cheaply(ProofSession(S(["x/2 > 0"], ["x/2 > 0"])), 0)
    assert questions.close_cheaply(ProofSession(S(["T > 0", "x/T > 0"], ["x/T > 0"])), 0)
    assert not questions.close_cheaply(ProofSession(S(["T >= 0", "x/T > 0"], ["x/T > 0"])), 0)
    assert questions.close_cheaply(ProofSession(S(["A > 0", "B > 0", "x/(2*(A+B)) > 0"],
                                                  ["x/(2*(A+B)) > 0"])), 0)
    assert questions.close_cheaply(ProofSession(S(["A < 0", "B != 0", "x/(-A*B^2*2) > 0"],
                                                  ["x/(-A*B^2*2) > 0"])), 0) is False  # B^2: no
    assert not questions.close_cheaply(ProofSession(S(["A > 0", "x/(A-1) > 0"],
                                                      ["x/(A-1) > 0"])), 0)


def test_not_closed_by_the_cheap_rules_when_nothing_matches():
    s = ProofSession(S(["x > 1", "a > 0 & b > 0"], ["x > 0"]))
    assert not questions.close_cheaply(s, 0)
    assert s.provable.steps == ()


def test_the_ode_chain_needs_almost_no_questions():
    import sys
    sys.path.insert(0, str(ROOT / "bench"))
    from speed import ode_formula
    s, n = run_auto(ode_formula(6))
    assert s.proved and n <= 1
    assert replay(s.provable.conclusion, s.provable.steps).proved


def test_the_intermediate_model_asks_fewer_questions_with_the_same_verdict(monkeypatch):
    switched(monkeypatch, cheap=False, weaken=False, remember=False)
    plain, n_plain = intermediate_by_auto()
    switched(monkeypatch, cheap=True, weaken=True, remember=True)
    now, n_now = intermediate_by_auto()
    assert now.status == plain.status == "open"
    failing = [(o.label, o.status, o.reason, o.counterexample) for o in now.obligations
               if o.status != "proved"]
    assert failing == [(o.label, o.status, o.reason, o.counterexample)
                       for o in plain.obligations if o.status != "proved"]
    assert n_now <= n_plain - 16


# ───────────────────────────── 3. smaller ─────────────────────────────

def test_weakened_to_the_connected_facts():
    seq = S(["y > 0", "x > y", "z^2 > 1", "1 > 0", "w > 0", "[z := 1]z > 0"], ["x > 0"])
    keep_ante, keep_succ = questions.relevant_facts(seq)
    kept = [seq.at(p) for p in keep_ante]
    assert kept == [F("y > 0"), F("x > y"), F("1 > 0")]      # z, w dropped, the ground fact kept
    assert keep_succ == (1,)
    assert questions.relevant_facts(S(["y > 0", "x > y"], ["x > 0"])) is None   # nothing dropped
    # only linear facts to drop: z3 pays little for them, not worth a second question
    assert questions.relevant_facts(S(["y > 0", "x > y", "z > 1", "w > z"], ["x > 0"])) is None
    assert questions.relevant_facts(S(["x > 1", "z*w > 1"], ["x > 0"])) == ((-1,), (1,))


def test_a_valid_weakened_question_proves_the_goal(monkeypatch):
    switched(monkeypatch, cheap=True, weaken=True)
    s, n = run_auto(F("x > 1 & z*z > 2 -> x > 0"))
    assert s.proved and n == 1
    (cert,) = s.provable.certificates
    assert "z" not in str(cert.obligation)                  # z3 was asked the smaller question
    assert replay(s.provable.conclusion, s.provable.steps).proved


def test_an_unrelated_contradiction_still_proves(monkeypatch):
    # the weakened question x > 0 -> x > 1 is false; y^2 < 0 is what makes the goal valid
    switched(monkeypatch, cheap=True, weaken=True)
    s, n = run_auto(F("x > 0 & y^2 < 0 -> x > 1"))
    assert s.proved and n == 2
    assert [o.status for o in s.obligations] == ["proved"]


def test_only_the_full_question_refutes(monkeypatch):
    switched(monkeypatch, cheap=True, weaken=True)
    from dl.pipeline.verdict import verdict
    problem = F("x > 0 & y^2 > 1 -> x > 1")
    s, n = run_auto(problem)
    assert not s.proved and n == 2
    (o,) = s.obligations
    # the counterexample is the full question's: it names y, and refutes the whole formula
    assert "y" in o.counterexample
    env = {k: Fraction(v) for k, v in o.counterexample.items()}
    assert eval_formula(problem, env) is False
    # the rolled-back weakening leaves no step behind: the statement itself is refuted
    assert verdict("t", problem, s, 0.0, "auto").status == "refuted"


def test_every_obligation_of_a_weakened_proof_is_about_its_goal(monkeypatch):
    switched(monkeypatch, cheap=True, weaken=True)
    s, _ = run_auto(F("a > 0 & b*b > 2 & x > 0 -> [x := x + a;]x > 0"))
    assert s.proved
    for c in s.provable.certificates:
        assert "b" not in str(c.obligation)


# ───────────────────────────── 4. only in auto ─────────────────────────────

def test_outside_auto_every_question_is_asked_as_written():
    goal = S(["y > 0", "x > 0"], ["x > 0"])
    s = ProofSession(goal)
    assert asked(lambda: questions.ask(s, 0)) == 1
    (cert,) = s.provable.certificates
    assert cert.obligation == arithmetic_obligation(goal)
    assert asked(lambda: questions.ask(ProofSession(S(["x > 0"], ["x > 1"])), 0)) == 1


def test_the_intermediate_proof_script_keeps_its_40_obligations(monkeypatch):
    from dl.verify import load_proof_module, resolve_target, verify_file
    model, proof = resolve_target(str(ROOT / "models" / "intermediate.kyx"))
    module = load_proof_module(proof)
    switched(monkeypatch, cheap=False, weaken=False, remember=False)
    plain = verify_file(model, proof_module=module).entries[0]
    switched(monkeypatch, cheap=True, weaken=True, remember=True)
    now = verify_file(model, proof_module=module).entries[0]
    assert now.status == plain.status == "proved"
    assert len(now.obligations) == 40
    assert [(o.label, o.formula) for o in now.obligations] == \
        [(o.label, o.formula) for o in plain.obligations]
