"""Locators and arguments written as KeYmaera X prints them: ``-a*b`` read as ``-(a*b)``
when a search formula is compared with the sequent, ``old(e)`` of a term in a cut, and
``t using …`` whose ``t`` leaves goals (they keep the hidden formulas)."""
import pytest

from dl.parse import parse_formula
from dl.syntax import Neg, Times, Var
from dl.tactics.bellerophon import run_tactic
from dl.tactics.bellerophon.positions import kx_normal
from dl.tactics.core import ProofSession, TacticFailed

pytestmark = pytest.mark.usefixtures("shared_answers")


def _left(problem: str, tactic: str) -> list[str]:
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], tactic)
    assert s.provable.proved == (not left)
    return [str(s.sequent(h)) for h in left]


def test_kx_normal_moves_a_minus_out_of_a_product():
    a, b = Var("a"), Var("b")
    assert kx_normal(Times(Neg(a), b)) == Neg(Times(a, b))
    assert kx_normal(parse_formula("[{x'=-(w-v)*y}]x>0")) == kx_normal(parse_formula("[{x'=-((w-v)*y)}]x>0"))
    assert kx_normal(parse_formula("x*y>0")) == parse_formula("x*y>0")


def test_a_search_finds_the_formula_keymaera_x_prints():
    assert _left("y>0 -> [{x'=-(2-1)*y}]x>0", "implyR(1); dW('R==\"[{x'=-((2-1)*y)}]x>0\")") == \
        ["y > 0, true  ⊢  x > 0"]
    with pytest.raises(TacticFailed):     # a different formula is still not found
        run_tactic(ProofSession(parse_formula("y>0 -> [{x'=-(2-1)*y}]x>0")), 0,
                   "implyR(1); dW('R==\"[{x'=-((2-1)*x)}]x>0\")")


def test_old_of_a_term_is_a_ghost_of_its_value():
    assert _left("x>0 & y>0 -> [{x'=y}]x>0", 'implyR(1); dC("x+y>=old(x+y)", 1); <(skip, dI(1))') == \
        ["x > 0 & y > 0, old = x + y  ⊢  [{x'=y & true & x + y >= old}]x > 0"]


def test_using_whose_tactic_leaves_goals_keeps_the_formulas():
    # KeYmaera X gives the hidden formulas back: y>1 is still there for the next step
    assert _left("x>0 & y>1 -> x>0 & y>1", 'implyR(1); andL(-1); andR(1) using "x>0 :: nil"') == \
        ["x > 0, y > 1  ⊢  x > 0", "x > 0, y > 1  ⊢  y > 1"]


def test_no_false_proof_through_using_again():
    s = ProofSession(parse_formula("x>0 & y>1 -> x>1"))
    try:
        run_tactic(s, s.goals()[0], 'implyR(1); andL(-1); prop using "x>0 :: nil"; QE')
    except TacticFailed:
        pass
    assert not s.provable.proved


def test_a_search_finds_a_box_keymaera_x_chased_deep_in_the_formula():
    # KeYmaera X records [t:=0; a]P under a quantifier as \forall t (t=0 -> [a]P)
    problem = "a>0 -> \\exists y (y>0 & [t:=0; {t'=1}]t>=0)"
    chased = "\\exists y (y>0 & \\forall t (t=0 -> [{t'=1}]t>=0))"
    left = _left(problem, f"implyR(1); existsR(\"1\", 'R==\"{chased}\")")
    assert left == ["a > 0  ⊢  1 > 0 & [t := 0; {t'=1}]t >= 0"]      # the formula as it is
    with pytest.raises(TacticFailed):     # a different chased formula is still not found
        run_tactic(ProofSession(parse_formula(problem)), 0,
                   "implyR(1); existsR(\"1\", 'R==\"\\exists y (y>0 & \\forall t (t=1 -> [{t'=1}]t>=0))\")")


def test_a_ghost_equation_is_kept_as_written():
    # dG("{z'=x/2*z}") gives z'=x/2*z+0, as KeYmaera X prints it and its scripts then name it
    left = _left("y>0 -> [{x'=1}]y>0",
                 "implyR(1); dG(\"{z'=x/2*z}\", 1); existsR(\"1\", 'R==\"\\exists z [{x'=1,z'=x/2*z+0}]y>0\")")
    assert left == ["y > 0, z = 1  ⊢  [{x'=1, z'=x/2*z + 0}]y > 0"]


def test_a_search_finds_a_sequence_grouped_either_way():
    # KeYmaera X prints {a;b}c where the problem reads a;b;c: the same program
    problem = "x>0 -> [x:=x+1; x:=x+1; x:=x+1;]x>0"
    left = _left(problem, "implyR(1); composeb('R==\"[{x:=x+1;x:=x+1;}x:=x+1;]x>0\")")
    assert left == ["x > 0  ⊢  [x := x + 1;][x := x + 1; x := x + 1;]x > 0"]
    with pytest.raises(TacticFailed):     # a different program is still not found
        run_tactic(ProofSession(parse_formula(problem)), 0,
                   "implyR(1); composeb('R==\"[{x:=x+1;x:=x+2;}x:=x+1;]x>0\")")


def test_a_search_finds_a_fact_whose_variables_were_renamed():
    # 'L~= unifies (KeYmaera X's unifier renames variables): xo read as xo_0 after a
    # skolemization renamed the context; 'L== too where one formula alone matches so
    problem = "x>xo & y>0 -> [xo:=*;]x>xo-1 | y>0"
    for search in ("~=", "=="):
        left = _left(problem, f"implyR(1); andL(-1); orR(1); randomb(1); allR(1); hideL('L{search}\"x>xo\")")
        assert left == ["y > 0  ⊢  y > 0, x > xo - 1"]
    two = "x>xo & x>y -> [xo:=*;][y:=*;]x>xo-1"        # x>xo_0 and x>y_0 both match x>z
    with pytest.raises(TacticFailed):
        run_tactic(ProofSession(parse_formula(two)), 0,
                   "implyR(1); andL(-1); randomb(1); allR(1); randomb(1); allR(1); hideL('L==\"x>z\")")
    with pytest.raises(TacticFailed):     # a renaming must be one to one
        run_tactic(ProofSession(parse_formula("x>xo & y>0 -> y>0")), 0,
                   "implyR(1); andL(-1); hideL('L~=\"x>x\")")


def test_abbrv_names_the_term_inside_a_modality_that_does_not_change_it():
    assert _left("x>b^2+1 -> [{x'=b^2+1}]x>b^2+1 & [b:=1;]x>b^2+1", 'implyR(1); abbrv("b^2+1", "m")') == \
        ["x > m, m = b^2 + 1  ⊢  [{x'=m}]x > m & [b := 1;]x > b^2 + 1"]
