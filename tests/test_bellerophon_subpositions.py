"""Bellerophon tactics at positions inside formulas (``solve(1.1)``, ``testb(1.0.1)``,
``dI(1.0)``) and ``dG`` with a new postcondition: each runs as written, by contextual
rewriting in the kernel (CE/CMon), and the proof replays; a false variant is not proved."""
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.kernel import replay
from dl.parse import parse_archive, parse_formula
from dl.syntax import Forall
from dl.tactics.bellerophon import run_tactic
from dl.tactics.bellerophon.subpositions import our_path
from dl.tactics.core import ProofSession, TacticFailed
from dl.verify import resolve_target

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ARCHIVE = Path(__file__).resolve().parent / "corpus" / "auto_archives" / "subpositions.kyx"


# the archive's pinned statuses' run (test_statuses.py), made once per process
# (conftest.verified); the tests that read it run on that run's worker
_RESULTS = shares_proof(ARCHIVE)


@pytest.fixture(scope="module")
def results():
    model, proof = resolve_target(str(ARCHIVE))
    res = verified(model, proof)
    assert not res.error, res.error
    return {e.name: e for e in res.entries}


def _names(prefix_false: bool):
    names = [e.name for e in parse_archive(ARCHIVE.read_text(), ARCHIVE.name).entries]
    return [n for n in names if n.startswith("Sub/False") == prefix_false]


@pytest.mark.parametrize("name", _names(False))
@_RESULTS
def test_tactic_at_a_sub_position_runs_as_written(results, name):
    e = results[name]
    assert e.status == "proved", e.message
    assert e.method.startswith("Bellerophon"), e.message      # not the fallback to auto


@pytest.mark.parametrize("name", _names(True))
@_RESULTS
def test_false_variant_is_not_proved(results, name):
    e = results[name]
    assert e.status != "proved"
    assert "replay stopped" in e.message                       # the tactic itself failed


def _run(formula: str, tactic: str) -> ProofSession:
    s = ProofSession(parse_formula(formula))
    left = run_tactic(s, s.goals()[0], tactic)
    assert not left, [str(s.sequent(g)) for g in left]
    return s


def test_the_proof_replays_through_the_kernel():
    s = _run("v>=0 -> [{a:=1; ++ a:=0;}][?a>=0;](v+a>=0)",
             "implyR(1) ; choiceb(1) ; testb(1.0.1) ; testb(1.1.1) ; assignb(1.0) ; assignb(1.1) ; QE")
    p = s.provable
    assert p.proved and {st.rule for st in p.steps} >= {"CE"}
    assert replay(p.conclusion, p.steps).proved


def test_dG_with_a_postcondition_uses_monotonicity_under_the_ghost():
    s = _run("x>1 -> [{x'=-x}]x>0", 'implyR(1) ; dG("y\'=1/2*y", "x*y^2=1", 1) ; dI(1.0) ; QE')
    assert [st.rule for st in s.provable.steps].count("CMon") == 2


def test_dG_postcondition_that_does_not_imply_the_goal_fails():
    with pytest.raises(TacticFailed):
        _run("x>1 -> [{x'=-x}]x>0", 'implyR(1) ; dG("y\'=1/2*y", "x*y^2=-1", 1) ; dI(1.0) ; QE')


def test_solve_at_a_negative_position_puts_a_weaker_formula_there():
    # [ODE]P left of an implication: a stronger formula there would be unsound, so the box
    # becomes what it implies, the domain all along the solution (true here)
    assert _left("[{x'=1}]x>0 -> x>0", "solve(1.0)") == \
        ["  ⊢  \\forall t_ (t_ >= 0 -> t_ + x > 0) -> x > 0"]
    # below ↔ neither direction is allowed
    from dl.tactics.bellerophon import UnsupportedTactic
    with pytest.raises((TacticFailed, UnsupportedTactic)):
        _run("([{x'=1}]x>0 <-> x>0) | true", "solve(1.0.0)")


def test_a_tactic_that_needs_the_context_cannot_use_it_at_a_sub_position():
    # x>=5 is in Γ but the justification has no context: dIClose on [x'=1]x>=5 fails there
    with pytest.raises(TacticFailed):
        _run("x>=5 -> [x:=x;][{x'=1}]x>=5 | false", "implyR(1) ; dIClose(1.0.1) ; QE")


def test_kx_paths_through_quantifiers_of_several_variables():
    # KeYmaera X binds one variable per quantifier: \\forall x \\forall y is two nodes there
    f = Forall(("x", "y"), parse_formula("x>0 & y>0"))
    assert our_path(f, (0, 0, 1)) == (0, 1)
    with pytest.raises(TacticFailed):
        our_path(f, (0,))                      # between x and y: not a node of ours


def test_a_marked_search_must_mark_a_sub_formula_of_a_formula_that_is_there():
    with pytest.raises(TacticFailed):     # the marked part is not in the formula
        _run("x>=0 -> [x:=x+1;][x:=x+1;]x>=0",
             'implyR(1) ; assignb(\'R=="[x:=x+1;]#[x:=x+2;]x>=0#") ; assignb(1) ; QE')
    with pytest.raises(TacticFailed):     # no such formula on the right
        _run("x>=0 -> [x:=x+1;][x:=x+1;]x>=0",
             'implyR(1) ; assignb(\'R=="[x:=x+2;]#[x:=x+1;]x>=0#") ; assignb(1) ; QE')
    s = _run("x>=0 -> [x:=x+1;][x:=x+1;]x>=0",
             'implyR(1) ; assignb(\'R=="[x:=x+1;]#[x:=x+1;]x>=0#") ; assignb(1) ; QE')
    assert s.provable.proved


def _left(problem: str, tactic: str) -> list[str]:
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], tactic)
    return [str(s.sequent(h)) for h in left]


def test_marks_group_what_they_enclose():
    # [a]#true & P# marks the box's postcondition true & P, as KeYmaera X reads it
    assert _left("[x:=1;](true & x>0)", "trueAnd('R==\"[x:=1;]#true & x>0#\")") == \
        ["  ⊢  [x := 1;]x > 0"]


def test_simplify_makes_each_valid_first_order_part_true():
    assert _left("x>0 -> [{x'=1 & x>=0}](x>=0 -> x>=0)", "simplify(1)") == \
        ["  ⊢  x > 0 -> [{x'=1 & x >= 0}]true"]
    # a part that holds only in the context stays: CE's premise has no context
    assert _left("x>0 -> [{x'=1}]x>=0", "simplify(1)") == ["  ⊢  x > 0 -> [{x'=1}]x >= 0"]


def test_gv_at_a_sub_position_may_leave_a_propositional_goal():
    assert _left("x>0 -> [{x'=1 & x>=0}](x>=0 -> x>=0)", "GV(1.1)") == ["  ⊢  x > 0 -> true"]
    with pytest.raises(TacticFailed):        # [a]P with P not valid: GV alone does not prove it
        _left("x>0 -> [{x'=1 & x>=0}](x>=1)", "GV(1.1)")
