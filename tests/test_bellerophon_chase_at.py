"""Bellerophon's ``chase``/``chaseAt`` at sub-positions and ``solve`` at a sub-position where
a weaker formula may stand (a positive hole on the left of ⊢, a negative one on the right).

The chase rewrites by the programs' equivalences (CE, each ``A ↔ B`` proved on its own) and
goes on into what each leaves, an assignment that cannot be substituted becoming
``∀x (x=θ → P)`` (kernel rule assignb_forall).  The solve replaces ``[x'=f&Q]P`` by
``∀τ≥0 (Q all along the solution to τ → P(y(τ)))`` (CMon, ``⊢ [x'=f&Q]P → B``).  Each shape
is checked exactly, each proof replays, and false variants are not proved."""
from __future__ import annotations

import pytest

from dl.kernel import replay
from dl.parse import parse_formula
from dl.tactics.bellerophon import run_tactic
from dl.tactics.core import ProofSession, TacticFailed

pytestmark = pytest.mark.usefixtures("shared_answers")


def _session(problem: str, tactic: str) -> tuple[ProofSession, list[str]]:
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], tactic)
    return s, [str(s.sequent(h)) for h in left]


def _left(problem: str, tactic: str) -> list[str]:
    return _session(problem, tactic)[1]


def _proved(problem: str, tactic: str) -> bool:
    try:
        s, left = _session(problem, tactic)
    except TacticFailed:
        return False
    if left:
        return False
    assert replay(s.provable.conclusion, s.provable.steps).proved
    return True


# ───────────────────────────── chase at a sub-position ─────────────────────────────

def test_chase_under_forall_and_implication_in_the_succedent():
    # x and t are bound by the ODE: both assignments become ∀x (x=θ → …)
    want = ["  ⊢  \\forall y (y > 0 -> \\forall x (x = y -> \\forall t (t = 0 -> "
            "[{x'=1, t'=1}]x > 0)))"]
    problem = "\\forall y (y>0 -> [x:=y;t:=0;{x'=1,t'=1}]x>0)"
    assert _left(problem, "chase(1.0.1)") == want
    assert _left(problem, "chaseAt('R==\"\\forall y (y>0->#[x:=y;t:=0;{x'=1,t'=1}]x>0#)\")") == want


def test_chase_substitutes_where_it_can():
    # a is not bound after its assignment: substituted, as KeYmaera X's [:=] does
    assert _left("\\forall v (v>=0 -> [a:=2;t:=0;{v'=a,t'=1}]v>=0)", "chase(1.0.1)") == \
        ["  ⊢  \\forall v (v >= 0 -> \\forall t (t = 0 -> [{v'=2, t'=1}]v >= 0))"]


def test_chase_in_the_antecedent_goes_into_both_branches_of_a_choice_and_past_a_test():
    assert _left("(\\forall y (y>0 -> [?y>1; ++ z:=y;]z>0)) -> true", "implyR(1) ; chase(-1.0.1)") \
        == ["\\forall y (y > 0 -> (y > 1 -> z > 0) & y > 0)  ⊢  true"]


def test_chase_goes_on_after_a_substitution_that_leaves_a_quantifier():
    # P(θ) is itself a ∀ (not the ∀ of [:=]∀, whose body is x=θ → P): the chase stops there
    # (it once took it for [:=]∀'s and looked for a child the comparison does not have)
    assert _left("y>0 -> [x:=y;]\\forall z z>x", "chase(1.1)") == ["  ⊢  y > 0 -> \\forall z z > y"]
    assert _left("y>0 -> [x:=y;]\\forall z [z:=x;]z>0", "chase(1.1)") == \
        ["  ⊢  y > 0 -> \\forall z [z := y;]z > 0"]


def test_chase_stops_at_an_assignment_it_cannot_rewrite():
    # x is free in x+1 and bound by the ODE: neither [:=] nor [:=]∀ applies; it stays
    assert _left("(\\forall y [x:=x+1;][{x'=1}]x>y) -> true", "implyR(1) ; chase(-1.0)") == \
        ["\\forall y [x := x + 1;][{x'=1}]x > y  ⊢  true"]


def test_chase_at_a_sub_position_proves_and_replays():
    assert _proved("\\forall y (y>0 -> [x:=y;t:=0;{x'=1,t'=1}]x>0)",
                   "chase(1.0.1) ; allR(1) ; implyR(1) ; allR(1) ; implyR(1) ; allR(1) ; implyR(1) ; "
                   "solve(1) ; QE")
    # the same in the antecedent: the chased fact is used by QE
    # (it says w <= 0)
    assert _proved("(\\forall y (y>0 -> [z:=y; ++ z:=y-w;]z>0)) -> [z:=w;]z<1",
                   "implyR(1) ; chase(-1.0.1) ; chase(1) ; QE")


def test_false_variants_of_a_chase_are_not_proved():
    assert not _proved("\\forall y (y>0 -> [x:=y-1;t:=0;{x'=1,t'=1}]x>0)",
                       "chase(1.0.1) ; allR(1) ; implyR(1) ; allR(1) ; implyR(1) ; allR(1) ; "
                       "implyR(1) ; solve(1) ; QE")
    # the assumption holds (it says y>0 → y>0), the conclusion does not
    assert not _proved("(\\forall y (y>0 -> [z:=y; ++ z:=y-1;]z>-1)) -> [z:=-1/2;]z>0",
                       "implyR(1) ; chase(-1.0.1) ; chase(1) ; QE")
    # w <= 0 does not give w < 0
    assert not _proved("(\\forall y (y>0 -> [z:=y; ++ z:=y-w;]z>0)) -> [z:=w;]z<0",
                       "implyR(1) ; chase(-1.0.1) ; chase(1) ; QE")


def test_assignbeq_is_the_axiom_in_place_at_the_top_and_below():
    assert _left("[t:=0;][{t'=1}]t>=0", "assignbeq(1)") == ["  ⊢  \\forall t (t = 0 -> [{t'=1}]t >= 0)"]
    assert _left("y>0 -> [t:=y;][{t'=1}]t>=0", "assignbeq(1.1)") == \
        ["  ⊢  y > 0 -> \\forall t (t = y -> [{t'=1}]t >= 0)"]
    with pytest.raises(TacticFailed):                 # x free in x+1: not this axiom
        _left("y>0 -> [x:=x+1;]x>0", "assignbeq(1.1)")


# ───────────────────────────── chase at the top ─────────────────────────────

def test_chase_at_the_top_goes_on_inside_a_choice_and_a_test():
    assert _left("[?x>0; ++ x:=2;][y:=x;]y>0", "chase(1)") == ["  ⊢  (x > 0 -> x > 0) & 2 > 0"]


def test_chase_at_the_top_of_a_diamond():
    assert _left("<x:=1; y:=x;>y>0", "chase(1)") == ["  ⊢  1 > 0"]
    assert _left("<?x>0; ++ x:=2;>x>1", "chase(1)") == ["  ⊢  x > 0 & x > 1 | 2 > 1"]


# ───────────────────────────── solve at a sub-position, weaker side ─────────────────────────────

def test_solve_at_an_antecedent_sub_position_keeps_the_domain_all_along():
    assert _left("x=0 -> (\\forall y (y=1 -> [{x'=1 & x<=y}]x<=1/2)) -> false",
                 "implyR(1) ; implyR(1) ; solve(-2.0.1)") == \
        ["x = 0, \\forall y (y = 1 -> \\forall t_ (t_ >= 0 -> \\forall s_ (0 <= s_ & s_ <= t_ -> "
         "s_ + x <= y) -> t_ + x <= 1/2))  ⊢  false"]


def test_solve_at_an_antecedent_sub_position_proves_and_replays():
    # the box is false for y=1 (the run reaches x=1 inside the domain): the ∀ contradicts x=0
    assert _proved("x=0 -> (\\forall y (y=1 -> [{x'=1 & x<=y}]x<=1/2)) -> false",
                   "implyR(1) ; implyR(1) ; solve(-2.0.1) ; QE")
    # a negative hole on the right is the same direction
    assert _proved("x=0 -> ((\\forall y (y=1 -> [{x'=1 & x<=y}]x<=1/2)) -> false)",
                   "implyR(1) ; solve(1.0.0.1) ; QE")


def test_solve_in_the_antecedent_does_not_read_the_domain_at_the_end_point_only():
    # From x=-1 the domain x^2>=1 is left at once (x'=1), so [{x'=1 & x^2>=1}]x<=-1 holds
    # there; read at the end point only ("Q(y(τ)) → P(y(τ))"), τ=3 would give Q(2) and not
    # P(2), a contradiction, and false would follow from a true assumption.
    problem = "x=-1 -> (\\forall y (y=0 -> [{x'=1 & x^2>=1}]x<=-1)) -> false"
    assert not _proved(problem, "implyR(1) ; implyR(1) ; solve(-2.0.1) ; QE")
    left = _left(problem, "implyR(1) ; implyR(1) ; solve(-2.0.1)")
    assert "\\forall s_ (0 <= s_ & s_ <= t_ -> (s_ + x)^2 >= 1)" in left[0]


def test_solve_where_a_stronger_formula_is_needed_still_uses_the_end_point_form():
    # positive hole on the right: the old rewrite (B → A), unchanged
    assert _proved("x>=0 -> \\forall y (y>=0 -> [{x'=y}]x>=0)", "implyR(1) ; solve(1.0.1) ; QE")


def test_unfold_turns_a_diamond_of_an_assignment_into_an_existential():
    # as KeYmaera X's unfold: <y:=*;> becomes \exists y, for chase(1.0) to go on inside it
    # (and stops at the \exists, which it does not instantiate)
    assert _left("[x:=1;]<y:=*; z:=y;>z>x", "unfold") == ["  ⊢  \\exists y <z := y;>z > 1"]
    assert _proved("[x:=1;]<y:=*;>[{?y>x; ++ ?y>0;}]y>0", "unfold ; chase(1.0) ; existsR(\"2\", 1) ; QE")
    # false for every y (one of the tests passes, and y > x+y fails)
    assert not _proved("[x:=1;]<y:=*;>[{?y>x; ++ ?y<=x;}]y>x+y",
                       "unfold ; chase(1.0) ; existsR(\"2\", 1) ; QE")


def test_chaseAt_on_a_formula_with_modalities_inside_chases_each_of_them():
    assert _left("\\exists a (a>0 & \\forall x [y:=a*x^2; {x'=-x, y'=-2*y}]y>=0) & [z:=1;]z>0",
                 "chaseAt(1)") == \
        ["  ⊢  \\exists a (a > 0 & \\forall x \\forall y (y = a*x^2 -> [{x'=-x, y'=(-2)*y}]y >= 0)) "
         "& 1 > 0"]
    with pytest.raises(TacticFailed):                 # nothing to chase
        _left("\\exists a a>0", "chaseAt(1)")
