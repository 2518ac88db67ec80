"""The kernel rule ``assignb_forall``: ``[x:=θ]P ↔ ∀x (x=θ → P)`` in place, x not free in θ.

What it accepts (on both sides of ⊢, where substitution is not admissible), what it must
refuse (x free in θ, where the quantified form says something else), that its premise is
equivalent to the assignment where z3 can check it, and false goals it must not help prove.
"""
from __future__ import annotations

import pytest

from conftest import sharing_answers
from dl.kernel import Provable, RuleError, Sequent
from dl.parse import parse_formula
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession

pytestmark = pytest.mark.usefixtures("shared_answers")


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(parse_formula(a) for a in ante), tuple(parse_formula(s) for s in succ))


def test_rewrites_in_place_where_substitution_is_not_admissible():
    # t is bound by the ODE: assignb refuses, this rule does not need a substitution
    goal = S(["t>1"], ["[t:=0][{t'=1}]t>=0", "y<0"])
    with pytest.raises(RuleError):
        Provable.start(goal).apply(0, "assignb", 1)
    (premise,) = Provable.start(goal).apply(0, "assignb_forall", 1).subgoals
    assert premise == S(["t>1"], ["\\forall t (t=0 -> [{t'=1}]t>=0)", "y<0"])
    # in the antecedent too, and the context is not renamed (nothing else changes)
    goal = S(["[x:=y+1][{x'=1}]x>y", "x=5"], ["z>0"])
    (premise,) = Provable.start(goal).apply(0, "assignb_forall", -1).subgoals
    assert premise == S(["\\forall x (x=y+1 -> [{x'=1}]x>y)", "x=5"], ["z>0"])


@pytest.mark.parametrize("box", ["[x:=x+1]x>x", "[x:=2*x][{x'=1}]x>0", "[x:=x]x>0"])
@pytest.mark.parametrize("pos", [1, -1])
def test_refuses_when_x_is_free_in_the_term(box, pos):
    goal = S([box], []) if pos < 0 else S([], [box])
    with pytest.raises(RuleError, match="free in"):
        Provable.start(goal).apply(0, "assignb_forall", pos)


def test_the_side_condition_is_what_keeps_it_sound():
    # without it, the false [x:=x+1]x>x would become ∀x (x=x+1 → x>x), which is valid
    vacuous = Provable.start(S([], ["\\forall x (x=x+1 -> x>x)"]))
    assert vacuous.apply(0, "allR", 1).apply(0, "qe").proved
    s = ProofSession(parse_formula("[x:=x+1]x>x"))
    assert not _auto_proves(s, s.goals()[0])


@pytest.mark.parametrize("theta,post", [("y+1", "x>y"), ("y*y", "x>=0 & z<x"),
                                        ("0", "x=0"), ("a-b", "x+b=a")])
def test_the_premise_is_equivalent_to_the_substitution(theta, post):
    # ⊢ [x:=θ]P ↔ ∀x (x=θ → P): ↔R, then assignb on one side and assignb_forall on the other
    # leave P(θ) ↔ ∀x (x=θ → P) twice over, first-order, which z3 decides
    f = parse_formula(f"[x:={theta}]({post}) <-> \\forall x (x={theta} -> {post})")
    with sharing_answers():
        p = Provable.start(Sequent((), (f,)))
        p = p.apply(0, "equivR", 1)                   # A ⊢ B   and   B ⊢ A
        p = p.apply(0, "assignb_forall", -1).apply(0, "close", -1, 1)
        p = p.apply(0, "assignb_forall", 1).apply(0, "close", -1, 1)
        assert p.proved


def _auto_proves(s: ProofSession, g: int) -> bool:
    auto(s, g)
    return not s.goals()


@pytest.mark.parametrize("problem,steps", [
    ("[t:=0][{t'=1}]t<0", [("assignb_forall", 1)]),                  # false at time 0
    ("[x:=y][{x'=1}]x<y+1", [("assignb_forall", 1)]),                # false after time 1
    ("y>0 -> [x:=y][{x'=-x}]x>=y", [("implyR", 1), ("assignb_forall", 1)]),  # x decreases
    # the box is true, so false does not follow from it
    ("[t:=1][{t'=1}]t>=1 -> false", [("implyR", 1), ("assignb_forall", -1)]),
])
def test_false_goals_are_not_proved_after_the_rewrite(problem, steps):
    s = ProofSession(parse_formula(problem))
    (g,) = s.goals()
    for rule, pos in steps:
        (g,) = s.apply(g, rule, pos)
    assert "\\forall" in str(s.sequent(g))
    assert not _auto_proves(s, g)
