"""The kernel's contextual rewriting rules CE and CMon (dl/kernel/congruence.py): the formula
at the position really is C{A}, the justification is a premise with EMPTY context, and the
direction of CMon follows the polarity of the hole (and the side of the sequent)."""
from __future__ import annotations

import pytest

from dl.kernel import Provable, RuleError, Sequent
from dl.kernel.congruence import subformula
from dl.parse import parse_formula


def F(s: str):
    return parse_formula(s)


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(F(a) for a in ante), tuple(F(s) for s in succ))


def apply(seq, rule, *args):
    return Provable.start(seq).apply(0, rule, *args).subgoals


# ───────────────────────────── CE ─────────────────────────────

def test_CE_rewrites_inside_a_box_and_leaves_an_equivalence_without_context():
    goal = S(["x>0", "y=1"], ["y=1 -> [x:=x+1;][{x'=y}]x>0"])
    main, side = apply(goal, "CE", 1, (1, 1), F("[{x'=y}]x>0"))
    assert main == S(["x>0", "y=1"], ["y=1 -> [x:=x+1;][{x'=y}]x>0"])
    assert side == S([], ["[{x'=y}]x>0 <-> [{x'=y}]x>0"])
    main, side = apply(goal, "CE", 1, (1,), F("[x:=x+1;]true"))
    assert side.ante == () and len(side.succ) == 1       # no context, whatever Γ holds


def test_CE_in_the_antecedent():
    goal = S(["!(x>0 & y>0)"], ["z>0"])
    main, side = apply(goal, "CE", -1, (0, 1), F("y>=1"))
    assert main == S(["!(x>0 & y>=1)"], ["z>0"])
    assert side == S([], ["y>0 <-> y>=1"])


@pytest.mark.parametrize("formula, path", [
    ("[x:=1;]x>0", (0,)),              # the program of a box is not a formula context
    ("[?x>0;]x>0", (0, 0)),
    ("x>0", (0,)),                     # a comparison has no formula children
    ("!x>0", (1,)),
    ("\\forall x x>0", (1,)),
])
def test_CE_refuses_a_path_that_is_not_a_formula_context(formula, path):
    with pytest.raises(RuleError):
        apply(S([], [formula]), "CE", 1, path, F("true"))


@pytest.mark.parametrize("path", [(), [1], (2,), (True,), ("1",), (-1,)])
def test_CE_refuses_malformed_paths(path):
    with pytest.raises(RuleError):
        apply(S([], ["x>0 & y>0"]), "CE", 1, path, F("true"))


def test_CE_refuses_a_non_formula_replacement_and_a_missing_position():
    with pytest.raises(RuleError):
        apply(S([], ["x>0 & y>0"]), "CE", 1, (0,), "x>0")
    with pytest.raises(RuleError):
        apply(S([], ["x>0 & y>0"]), "CE", 2, (0,), F("x>0"))


def test_CE_cannot_use_the_context_for_the_equivalence():
    # Γ says y=0, under which y>0 and false agree; but inside the context the equivalence
    # must hold everywhere: the premise ⊢ y>0 <-> false is not provable, so neither is the goal.
    goal = S(["y=0"], ["[y:=1;]y>0 -> false"])
    main, side = apply(goal, "CE", 1, (0, 1), F("false"))
    p = Provable.start(side)
    with pytest.raises(RuleError):
        p.apply(0, "qe")


def test_a_CE_proof_is_a_real_kernel_proof():
    # [x:=x+1;](x>0 & y>0) with the conjunction commuted inside the box, both premises closed
    goal = S(["x>=0", "y>0"], ["[x:=x+1;](y>0 & x>0)"])
    p = Provable.start(goal).apply(0, "CE", 1, (1,), F("x>0 & y>0"))
    p = p.apply(1, "qe")                                 # ⊢ (y>0&x>0) <-> (x>0&y>0)
    p = p.apply(0, "assignb", 1).apply(0, "qe")
    assert p.proved


# ───────────────────────────── CMon ─────────────────────────────

def test_CMon_positive_hole_on_the_right_needs_B_implies_A():
    goal = S(["x>1"], ["\\exists y [{x'=-x,y'=y/2}]x*y^2=1"])
    main, side = apply(goal, "CMon", 1, (0,), F("x*y^2=1"))
    assert main == S(["x>1"], ["\\exists y x*y^2=1"])
    assert side == S([], ["x*y^2=1 -> [{x'=-x,y'=y/2}]x*y^2=1"])


def test_CMon_negative_hole_on_the_right_needs_A_implies_B():
    goal = S([], ["(x>1 -> y>0) | !z>0"])
    main, side = apply(goal, "CMon", 1, (0, 0), F("x>2"))
    assert side == S([], ["x>1 -> x>2"])
    main, side = apply(goal, "CMon", 1, (1, 0), F("z>1"))
    assert side == S([], ["z>0 -> z>1"])


def test_CMon_on_the_left_swaps_the_direction():
    goal = S(["[x:=1;]x>0"], ["y>0"])
    main, side = apply(goal, "CMon", -1, (1,), F("x>=0"))
    assert main == S(["[x:=1;]x>=0"], ["y>0"])
    assert side == S([], ["x>0 -> x>=0"])           # the assumption may only get weaker
    goal = S(["!x>0"], ["y>0"])
    _, side = apply(goal, "CMon", -1, (0,), F("x>1"))
    assert side == S([], ["x>1 -> x>0"])


def test_CMon_refuses_a_hole_below_an_equivalence():
    with pytest.raises(RuleError):
        apply(S([], ["[x:=1;](x>0 <-> y>0)"]), "CMon", 1, (1, 0), F("x>1"))


def test_CMon_cannot_make_a_false_goal_provable():
    # x>0 -> [x:=-1;]x>0 is false; strengthening the postcondition to false needs ⊢ false -> x>0
    # (fine) but leaves x>0 -> [x:=-1;]false, which is not provable: and weakening it to true
    # would need ⊢ true -> x>0, which is not valid.
    goal = S([], ["x>0 -> [x:=-1;]x>0"])
    _, side = apply(goal, "CMon", 1, (1, 1), F("true"))
    assert side == S([], ["true -> x>0"])
    with pytest.raises(RuleError):
        Provable.start(side).apply(0, "qe")


def test_subformula_reports_polarity():
    f = F("!(a>0 -> \\forall x [x:=1;](b>0 & c>0))")
    assert subformula(f, (0, 0)) == (F("a>0"), 1)
    assert subformula(f, (0, 1, 0, 1, 1)) == (F("c>0"), -1)
