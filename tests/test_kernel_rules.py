"""Every rule of the trusted kernel (dl.kernel.RULES): what it accepts and what it must refuse.

For each rule there is at least one accepted case, with the exact premises checked as
Sequents built from parsed formulas, and at least one refused case (wrong shape, wrong side,
or a failing side condition).  The end of the file has the Provable's own guarantees
(construction, immutability, replay) and end-to-end searches showing that known-false
statements are not provable by short rule sequences.

Regression tests for bugs found this way are kept, with a comment saying what went wrong:
the oracle once identified a constant symbol ``c()`` with the variable ``c`` and so proved
``x=0 -> [x:=1]x=0``.
"""
from __future__ import annotations

import gc
from fractions import Fraction

import pytest

from conftest import sharing_answers
from dl.arith.exact import eval_formula
from dl.kernel import RULES, ArithmeticNotProved, Provable, RuleError, Sequent, replay
from dl.parse import parse_formula, parse_term
from dl.syntax import (
    TRUE, And, Box, Cmp, Exists, Formula, Minus, Not, Number, ODE, Plus, Times, Var,
)


# ───────────────────────────── helpers ─────────────────────────────

def F(s: str | Formula) -> Formula:
    return parse_formula(s) if isinstance(s, str) else s


def T(s: str):
    return parse_term(s)


def S(ante=(), succ=()) -> Sequent:
    """A sequent from (strings of) formulas."""
    return Sequent(tuple(F(a) for a in ante), tuple(F(s) for s in succ))


def premises(goal, rule, *args) -> tuple[Sequent, ...]:
    """The premises a rule leaves for ``goal`` (through the public Provable API)."""
    p = Provable.start(goal).apply(0, rule, *args)
    assert p.conclusion == (goal if isinstance(goal, Sequent) else S((), (goal,)))
    return p.subgoals


def refuse(goal, rule, *args, exc=RuleError) -> RuleError:
    start = Provable.start(goal)
    with pytest.raises(exc) as info:
        start.apply(0, rule, *args)
    # the original Provable is untouched
    assert start.subgoals == ((goal if isinstance(goal, Sequent) else S((), (goal,))),)
    return info.value


# ───────────────────────────── accepted cases, exact premises ─────────────────────────────
# (rule, goal, args, expected premises)

ACCEPT = [
    # structural
    ("close", S(["x>0", "y>0"], ["z>0", "y>0"]), (-2, 2), ()),
    ("close_true", S(["x>0"], ["x<0", "true"]), (2,), ()),
    ("close_false", S(["x>0", "false"], ["x<0"]), (-2,), ()),
    ("hide", S(["x>0", "y>0"], ["z>0"]), (-1,), (S(["y>0"], ["z>0"]),)),
    ("hide", S(["x>0", "y>0"], ["z>0", "w>0"]), (2,), (S(["x>0", "y>0"], ["z>0"]),)),
    ("weaken", S(["x>0", "y>0", "u>0"], ["z>0", "w>0"]), ((-3, -1), (2,)),
     (S(["x>0", "u>0"], ["w>0"]),)),
    ("cut", S(["x>0"], ["y>0"]), (F("z>0"),),
     (S(["x>0"], ["y>0", "z>0"]), S(["x>0", "z>0"], ["y>0"]))),
    ("ghost", S(["x>0"], ["x+1>0"]), ("z", T("x+1")), (S(["x>0", "z=x+1"], ["x+1>0"]),)),
    # propositional
    ("notL", S(["a>0", "!x>0"], ["y>0"]), (-2,), (S(["a>0"], ["y>0", "x>0"]),)),
    ("notR", S(["y>0"], ["!x>0", "b>0"]), (1,), (S(["y>0", "x>0"], ["b>0"]),)),
    ("andL", S(["a>0", "x>0&y>0", "b>0"], ["z>0"]), (-2,),
     (S(["a>0", "x>0", "y>0", "b>0"], ["z>0"]),)),
    ("andR", S(["a>0"], ["c>0", "x>0&y>0"]), (2,),
     (S(["a>0"], ["c>0", "x>0"]), S(["a>0"], ["c>0", "y>0"]))),
    ("orL", S(["x>0|y>0", "a>0"], ["z>0"]), (-1,),
     (S(["x>0", "a>0"], ["z>0"]), S(["y>0", "a>0"], ["z>0"]))),
    ("orR", S([], ["x>0|y>0", "z>0"]), (1,), (S([], ["x>0", "y>0", "z>0"]),)),
    ("implyL", S(["a>0", "x>0->y>0"], ["z>0"]), (-2,),
     (S(["a>0"], ["z>0", "x>0"]), S(["a>0", "y>0"], ["z>0"]))),
    ("implyR", S(["a>0"], ["x>0->y>0", "z>0"]), (1,), (S(["a>0", "x>0"], ["y>0", "z>0"]),)),
    ("equivL", S(["x>0<->y>0"], ["z>0"]), (-1,),
     (S(["x>0&y>0"], ["z>0"]), S(["!x>0&!y>0"], ["z>0"]))),
    ("equivR", S(["a>0"], ["x>0<->y>0"]), (1,),
     (S(["a>0", "x>0"], ["y>0"]), S(["a>0", "y>0"], ["x>0"]))),
    # quantifiers
    ("allR", S(["y>0"], ["\\forall x x^2>=0"]), (1,), (S(["y>0"], ["x^2>=0"]),)),
    ("allR", S(["x>0"], ["\\forall x x>=0"]), (1,), (S(["x>0"], ["x_0>=0"]),)),
    ("allR", S([], ["\\forall x \\forall y x+y=y+x"]), (1,), (S([], ["\\forall y x+y=y+x"]),)),
    ("existsL", S(["\\exists x x>y"], ["y<0"]), (-1,), (S(["x>y"], ["y<0"]),)),
    ("existsL", S(["\\exists x x>0", "x<0"], ["false"]), (-1,), (S(["x_0>0", "x<0"], ["false"]),)),
    ("allL", S(["\\forall x x>=0"], ["y>=0"]), (-1, T("y+1")), (S(["y+1>=0"], ["y>=0"]),)),
    ("allL", S(["\\forall x \\exists y y>x"], []), (-1, T("z")), (S(["\\exists y y>z"], []),)),
    ("existsR", S([], ["\\exists x x>y"]), (1, T("y+1")), (S([], ["y+1>y"]),)),
    ("existsR_assign", S([], ["\\exists x [x:=x+1]x>0"]), (1, T("0")),
     (S([], ["[x:=0][x:=x+1]x>0"]),)),
    # hybrid programs
    ("assignb", S([], ["[x:=y+1]x>y"]), (1,), (S([], ["y+1>y"]),)),
    ("assignb", S(["[x:=2]x>1"], ["z>0"]), (-1,), (S(["2>1"], ["z>0"]),)),
    ("assignb", S([], ["[x:=y][{z'=1}]x<=z"]), (1,), (S([], ["[{z'=1}]y<=z"]),)),
    ("assignb_eq", S(["x>=0", "y=x"], ["[x:=x+1][{x'=1}]x>0"]), (1,),
     (S(["x_0>=0", "y=x_0", "x=x_0+1"], ["[{x'=1}]x>0"]),)),
    ("assignb_eq", S([], ["[x:=y][{y'=1}]x<=y"]), (1,), (S(["x=y"], ["[{y'=1}]x<=y"]),)),
    ("assignb_eq", S(["x_0=1"], ["[x:=x+1]x>0", "x<0"]), (1,),
     (S(["x_0=1", "x=x_1+1"], ["x>0", "x_1<0"]),)),
    ("assignb_eq", S(["x>0", "[x:=x+1]x>1"], ["x<5"]), (-2,),
     (S(["x_0>0", "x>1", "x=x_0+1"], ["x_0<5"]),)),
    ("abbreviate", S(["x>b^2", "[{x'=b^2}]x>b^2"], ["[y:=b^2;]y>=0", "\\forall b b^2>=0"]),
     ("z", T("b^2")), (S(["x>z", "[{x'=z}]x>z", "z=b^2"], ["[y:=z;]y>=0", "\\forall b b^2>=0"]),)),
    ("abbreviate", S(["[{b'=1}]x>b^2"], ["(b^2)'>=0"]), ("z", T("b^2")),   # b changes; (θ)'
     (S(["[{b'=1}]x>b^2", "z=b^2"], ["(b^2)'>=0"]),)),
    ("assignb_forall", S(["t>1"], ["[t:=0][{t'=1}]t>=0"]), (1,),
     (S(["t>1"], ["\\forall t (t=0 -> [{t'=1}]t>=0)"]),)),
    ("assignb_forall", S(["[x:=y+1]x>y"], ["z>0"]), (-1,),
     (S(["\\forall x (x=y+1 -> x>y)"], ["z>0"]),)),
    ("randomb", S([], ["[x:=*]x^2>=0"]), (1,), (S([], ["\\forall x x^2>=0"]),)),
    ("randomb", S(["[x:=*]x>y"], []), (-1,), (S(["\\forall x x>y"], []),)),
    ("testb", S([], ["[?x>0;]x>=0"]), (1,), (S([], ["x>0 -> x>=0"]),)),
    ("testb", S(["[?x>0;]x>=0"], []), (-1,), (S(["x>0 -> x>=0"], []),)),
    ("composeb", S([], ["[x:=1;y:=2;]x<y"]), (1,), (S([], ["[x:=1;][y:=2;]x<y"]),)),
    ("choiceb", S([], ["[x:=1; ++ x:=2;]x>0"]), (1,), (S([], ["[x:=1;]x>0 & [x:=2;]x>0"]),)),
    ("choiceb", S(["[x:=1; ++ x:=2;]x>0"], []), (-1,), (S(["[x:=1;]x>0 & [x:=2;]x>0"], []),)),
    ("diamond", S([], ["<x:=1;>x>0"]), (1,), (S([], ["![x:=1;]!x>0"]),)),
    ("diamond", S(["<x:=1;>x>0"], []), (-1,), (S(["![x:=1;]!x>0"], []),)),
    ("box_and", S([], ["[x:=1;](x>0 & y>0)"]), (1,), (S([], ["[x:=1;]x>0 & [x:=1;]y>0"]),)),
    ("box_forall", S([], ["[y:=1;]\\forall x x^2*y>=0"]), (1,),
     (S([], ["\\forall x [y:=1;]x^2*y>=0"]),)),
    ("box_implies_constant", S(["d>0"], ["[x:=x+c;](c>0 -> x>0)"]), (1,),
     (S(["d>0", "c>0"], ["[x:=x+c;]x>0"]),)),
    ("vacuous", S(["y>1"], ["[x:=1;]y>0"]), (1,), (S(["y>1"], ["y>0"]),)),
    ("vacuous", S([], ["[{x'=1}]y>0"]), (1,), (S([], ["y>0"]),)),
    # godel keeps only the constant context; P goes to the end of the succedent
    ("godel", S(["c>0", "x>0"], ["[{x'=c}]x+c>=x", "y>0", "x<0"]), (1,),
     (S(["c>0"], ["y>0", "x+c>=x"]),)),
    # monotone: first premise keeps everything, second only constant context
    ("monotone", S(["c>0", "x>0"], ["[x:=x+c;]x>0", "x<c", "d>0"]), (1, F("x>c")),
     (S(["c>0", "x>0"], ["[x:=x+c;]x>c", "x<c", "d>0"]), S(["c>0", "x>c"], ["d>0", "x>0"]))),
    # loop: Init, Step, Post; y=x (x changes) dropped, c>0 and d>0 kept
    ("loop", S(["x>=0", "c>0", "y=x"], ["[{x:=x+c;}*]x>=0", "d>0"]), (1, F("x>=0")),
     (S(["x>=0", "c>0", "y=x"], ["x>=0", "d>0"]),
      S(["x>=0", "c>0"], ["[x:=x+c;]x>=0", "d>0"]),
      S(["x>=0", "c>0"], ["x>=0", "d>0"]))),
    # ODEs
    ("dW", S(["c>0", "x>0"], ["[{x'=c & x>=1}]x>=1", "d>0", "x<0"]), (1,),
     (S(["c>0", "x>=1"], ["x>=1", "d>0"]),)),
    ("dC", S(["x>0"], ["[{x'=1}]x>0"]), (1, F("x>=0")),
     (S(["x>0"], ["[{x'=1}]x>=0"]), S(["x>0"], ["[{x'=1 & true & x>=0}]x>0"]))),
    ("DCC", S(["y>0"], ["[{x'=-x & y>0}](x>=1 -> x<=2)"]), (1,),
     (S(["y>0"], ["[{x'=-x & y>0 & x>=1}]x<=2 & [{x'=-x & y>0}](!x>=1 -> [{x'=-x & y>0}]!x>=1)"]),)),
    ("dI", S(["x>=0", "y=x"], ["[{x'=-1}]x>=0"]), (1,),
     (S(["x>=0", "y=x", "true"], ["x>=0"]), S(["true"], ["-1>=0"]))),
    ("dI", S(["x>=0", "c>0"], ["[{x'=c & x<=5}]x>=0"]), (1,),
     (S(["x>=0", "c>0", "x<=5"], ["x>=0"]), S(["c>0", "x<=5"], ["c>=0"]))),
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("1/2"), T("0")),
     (S(["x>0"], ["\\exists y [{x'=-x, y'=1/2*y+0}]x>0"]),)),
    ("dG", S(["x>0"], ["[{x'=-x & c>0}]x>0"]), (1, "y", T("x^2"), T("1/c")),
     (S(["x>0"], ["\\exists y [{x'=-x, y'=x^2*y+1/c & c>0}]x>0"]),)),
    ("dropODE", S(["x>=0"], ["[{x'=1, y'=1/y & x>=0}]x>=0", "d>0"]), (1, ("y",)),
     (S(["x>=0"], ["[{x'=1 & x>=0}]x>=0", "d>0"]),)),
    # ODEs under a diamond (more in test_kernel_ode_diamond.py)
    ("diamond_solve", S(["t=0"], ["<{x'=v, t'=1 & t<=1}>t>=1", "d>0"]),
     (1, "s", "u", (("x", T("x+v*s")), ("t", T("t+s")))),
     (S(["t=0"], ["\\exists s (s>=0 & \\forall u (0<=u & u<=s -> t+u<=1) & t+s>=1)", "d>0"]),)),
    # an ODE box assumption by its solution (more in test_kernel_ode_solution.py)
    ("solveL", S(["[{x'=v, t'=1 & t<=1}]x<=m", "d>0"], ["x<=m"]),
     (-1, "s", "u", (("x", T("x+v*s")), ("t", T("t+s")))),
     (S(["\\forall s (s>=0 & \\forall u (0<=u & u<=s -> t+u<=1) -> x+v*s<=m)", "d>0"],
        ["x<=m"]),)),
    ("diamond_refine", S(["x=0"], ["<{x'=1 & x>=0}>x>=1"]), (1, F("true")),
     (S(["x=0"], ["<{x'=1 & true}>x>=1"]), S(["x=0"], ["[{x'=1 & true}]x>=0"]))),
    ("diamond_ghost", S([], ["<{x'=1, y'=x*y & x<=1}>x>=1", "d>0"]), (1, ("y",)),
     (S([], ["<{x'=1 & x<=1}>x>=1", "d>0"]),)),
    ("dbx", S(["x>0"], ["[{x'=-x}]x>0"]), (1, T("-1")),
     (S(["x>0", "true"], ["x-0>0"]), S(["true"], ["-x-0>=-1*(x-0)"]))),
    ("dbx", S(["x=0"], ["[{x'=x*y}]x=0"]), (1, T("y")),
     (S(["x=0", "true"], ["x-0=0"]), S(["true"], ["x*y-0=y*(x-0)"]))),
    ("dbx", S(["x<=0"], ["[{x'=x}]x<=0"]), (1, T("1/c")),
     (S(["x<=0", "true"], ["0-x>=0"]), S(["true"], ["0-x>=1/c*(0-x)"]))),
    ("barrier", S(["x>=1"], ["[{x'=x}]x>=1"]), (1,),
     (S(["x>=1", "true"], ["x-1>=0"]), S(["true", "x-1=0"], ["x-0>0"]))),
    ("barrier", S(["x<=1", "c>0"], ["[{x'=-c & x>=-9}]x<=1"]), (1,),
     (S(["x<=1", "c>0", "x>=-9"], ["1-x>=0"]), S(["c>0", "x>=-9", "1-x=0"], ["0-(-c)>0"]))),
    ("barrier", S(["x>1"], ["[{x'=x}]x>1"]), (1,),                          # strict
     (S(["x>1", "true"], ["x-1>0"]), S(["true", "x-1=0"], ["x-0>0"]))),
    ("barrier", S(["x<1"], ["[{x'=-x}]x<1"]), (1,),
     (S(["x<1", "true"], ["1-x>0"]), S(["true", "1-x=0"], ["0-(-x)>0"]))),
    # more ODE invariance (dl.kernel.ode_invariance; false goals in test_kernel_ode_invariance.py)
    ("dRI", S(["x=0", "y=0"], ["[{x'=y, y'=-x}]x=0"]), (1, (T("-1"), T("0"))),
     (S(["x=0", "y=0", "true"], ["x-0=0 & y-0=0"]), S(["true"], ["-x-0=-1*(x-0)+0*(y-0)"]))),
    ("dbx_rational", S(["x>0", "y>0"], ["[{x'=-x, y'=1 & y>0}]x>0"]), (1, T("-1"), T("y")),
     (S(["x>0", "y>0", "y>0"], ["x-0>0"]), S(["y>0"], ["y>0"]),
      S(["y>0"], ["y*(-x-0)>=-1*(x-0)"]))),
    ("real_induction", S(["x>=1"], ["[{x'=x^2}]x>=1"]), (1, (1,)),
     (S(["x>=1", "true"], ["x>=1"]), S(["true", "x-1>=0"], ["x-1>0 | x-1=0 & x^2-0>0"]),
      S(["true"], ["true"]))),
    ("real_induction", S(["x<1"], ["[{x'=-x}]x<1"]), (1, ((T("-1"),),)),
     (S(["x<1", "true"], ["x<1"]), S(["true", "-(1-x)>=0"], ["-(1-x)>=0"]),
      S(["true"], ["-(0-(-x))=-1*(-(1-x))"]))),
    # arithmetic
    ("qe", S(["x>0"], ["x^2>0"]), (), ()),
    # contextual rewriting (more in tests/test_kernel_congruence.py)
    ("CE", S(["a>0"], ["a>0 -> [x:=1;](x>0 & x<2)"]), (1, (1, 1), F("x<2 & x>0")),
     (S(["a>0"], ["a>0 -> [x:=1;](x<2 & x>0)"]), S([], ["x>0 & x<2 <-> x<2 & x>0"]))),
    ("CMon", S([], ["\\exists y [{x'=-x}]x>0"]), (1, (0,), F("x>0")),
     (S([], ["\\exists y x>0"]), S([], ["x>0 -> [{x'=-x}]x>0"]))),
]


@pytest.mark.parametrize("rule,goal,args,expected", ACCEPT,
                         ids=[f"{r}-{i}" for i, (r, *_ ) in enumerate(ACCEPT)])
def test_rule_accepts_with_exact_premises(rule, goal, args, expected):
    assert premises(goal, rule, *args) == expected


# ───────────────────────────── refused cases ─────────────────────────────
# (rule, goal, args) — each must raise RuleError

REFUSE = [
    ("close", S(["x>0"], ["x>=0"]), (-1, 1)),                       # different formulas
    ("close", S(["<x:=1;>x>0"], ["[x:=1;]x>0"]), (-1, 1)),           # box vs diamond
    ("close", S(["x>0"], ["x>0"]), (1, -1)),                         # sides swapped
    ("close", S(["x>0", "x>0"], ["y>0"]), (-1, -2)),                 # both antecedent
    ("close", S(["x>0"], ["x>0"]), (-2, 1)),                         # no such position
    ("close_true", S([], ["x>0"]), (1,)),
    ("close_true", S(["true"], ["x>0"]), (-1,)),                     # true on the left
    ("close_false", S(["x>0"], []), (-1,)),
    ("close_false", S([], ["false"]), (1,)),                          # false on the right
    ("hide", S(["x>0"], ["y>0"]), (2,)),
    ("hide", S(["x>0"], ["y>0"]), (0,)),
    ("weaken", S(["x>0"], ["y>0"]), ((-2,), (1,))),                 # no such position
    ("cut", S(["x>0"], ["y>0"]), (T("x"),)),                          # a term is no formula
    ("ghost", S(["x>0"], ["y>0"]), ("x", T("1"))),                    # x occurs
    ("ghost", S(["x>0"], ["y>0"]), ("z", T("z+1"))),                  # z occurs in the value
    ("ghost", S([], ["\\forall z z^2>=0"]), ("z", T("1"))),           # z occurs bound
    ("ghost", S([], ["[{z'=1}]x>=0"]), ("z", T("1"))),                # z occurs in a program
    ("notL", S([], ["!x>0"]), (1,)),
    ("notL", S(["x>0"], []), (-1,)),
    ("notR", S(["!x>0"], []), (-1,)),
    ("notR", S([], ["x>0"]), (1,)),
    ("andL", S([], ["x>0&y>0"]), (1,)),
    ("andL", S(["x>0|y>0"], []), (-1,)),
    ("andR", S(["x>0&y>0"], []), (-1,)),
    ("andR", S([], ["x>0|y>0"]), (1,)),
    ("orL", S([], ["x>0|y>0"]), (1,)),
    ("orL", S(["x>0&y>0"], []), (-1,)),
    ("orR", S(["x>0|y>0"], []), (-1,)),
    ("orR", S([], ["x>0&y>0"]), (1,)),
    ("implyL", S([], ["x>0->y>0"]), (1,)),
    ("implyL", S(["x>0<->y>0"], []), (-1,)),
    ("implyR", S(["x>0->y>0"], []), (-1,)),
    ("implyR", S([], ["x>0<->y>0"]), (1,)),
    ("equivL", S([], ["x>0<->y>0"]), (1,)),
    ("equivL", S(["x>0->y>0"], []), (-1,)),
    ("equivR", S(["x>0<->y>0"], []), (-1,)),
    ("equivR", S([], ["x>0->y>0"]), (1,)),
    ("allR", S(["\\forall x x>0"], []), (-1,)),
    ("allR", S([], ["\\exists x x>0"]), (1,)),
    ("existsL", S([], ["\\exists x x>0"]), (1,)),
    ("existsL", S(["\\forall x x>0"], []), (-1,)),
    ("allL", S(["\\forall x \\exists y y>x"], []), (-1, T("y"))),      # capture
    ("allL", S(["\\forall x [{y'=1}]y>x"], []), (-1, T("y+1"))),       # capture by an ODE
    ("allL", S([], ["\\forall x x>0"]), (1, T("1"))),                   # wrong side
    ("allL", S(["\\forall x x>0"], []), (-1, F("x>0"))),                 # not a term
    ("existsR", S([], ["\\exists x \\forall y y<=x"]), (1, T("y+1"))),  # capture
    ("existsR", S([], ["\\exists x [y:=0;]x>y"]), (1, T("y"))),         # capture by :=
    ("existsR", S(["\\exists x x>0"], []), (-1, T("1"))),               # wrong side
    ("existsR_assign", S(["\\exists x x>0"], []), (-1, T("1"))),
    ("existsR_assign", S([], ["\\forall x x>0"]), (1, T("1"))),
    ("assignb", S([], ["[x:=y][{y'=1}]x<=y"]), (1,)),                  # y would be captured
    ("assignb", S([], ["[x:=x+1][{x'=1}]x>0"]), (1,)),                 # x is bound inside
    ("assignb", S([], ["[x:=y+1][y:=0;]x>y"]), (1,)),                   # y captured by :=
    ("assignb", S([], ["[x:=*]x>0"]), (1,)),                            # not an assignment
    ("assignb", S([], ["x>0"]), (1,)),
    ("assignb_eq", S([], ["[x:=*]x>0"]), (1,)),
    ("abbreviate", S(["z>0"], ["x>0"]), ("z", T("x"))),                  # z not fresh
    ("abbreviate", S([], ["x>0"]), ("x", T("x+1"))),                        # z in e
    ("abbreviate", S([], ["x'>0"]), ("z", T("x'"))),                        # a differential
    ("abbreviate", S([], ["x>0"]), ("z", F("x>0"))),                        # not a term
    ("assignb_forall", S([], ["[x:=x+1]x>x"]), (1,)),                 # x free in θ
    ("assignb_forall", S(["[x:=2*x]x>0"], []), (-1,)),                  # x free in θ
    ("assignb_forall", S([], ["<x:=1;>x>0"]), (1,)),                    # a diamond
    ("assignb_forall", S([], ["[x:=*]x>0"]), (1,)),
    ("assignb_eq", S([], ["<x:=1;>x>0"]), (1,)),
    ("randomb", S([], ["[x:=1;]x>0"]), (1,)),
    ("randomb", S([], ["\\forall x x>0"]), (1,)),
    ("testb", S([], ["[x:=1;]x>0"]), (1,)),
    ("testb", S([], ["<?x>0;>x>0"]), (1,)),
    ("composeb", S([], ["[x:=1; ++ y:=2;]x>0"]), (1,)),
    ("composeb", S([], ["x>0"]), (1,)),
    ("choiceb", S([], ["[x:=1;y:=2;]x>0"]), (1,)),
    ("choiceb", S([], ["<x:=1; ++ y:=2;>x>0"]), (1,)),
    ("diamond", S([], ["[x:=1;]x>0"]), (1,)),
    ("box_and", S([], ["[x:=1;](x>0 | y>0)"]), (1,)),
    ("box_and", S([], ["<x:=1;>(x>0 & y>0)"]), (1,)),
    ("box_forall", S([], ["[x:=1;]\\forall x x^2>=0"]), (1,)),          # program binds x
    ("box_forall", S([], ["[y:=x;]\\forall x x>y-1"]), (1,)),           # program reads x
    ("box_forall", S([], ["[{y'=x}]\\forall x x^2>=0"]), (1,)),
    ("box_forall", S(["[y:=1;]\\forall x x^2>=0"], []), (-1,)),         # wrong side
    ("box_forall", S([], ["[y:=1;]\\exists x x>y"]), (1,)),
    ("box_implies_constant", S([], ["[x:=x+1;](x>0 -> x>1)"]), (1,)),  # assumption changes
    ("box_implies_constant", S([], ["[{x'=1}](x>0 -> x>1)"]), (1,)),
    ("box_implies_constant", S(["[y:=1;](c>0 -> y>0)"], []), (-1,)),
    ("box_implies_constant", S([], ["[y:=1;](c>0 & y>0)"]), (1,)),
    ("vacuous", S([], ["[x:=1;]x>0"]), (1,)),                           # postcondition changes
    ("vacuous", S([], ["[{x'=1}]y>x"]), (1,)),
    ("vacuous", S([], ["[{x:=x+1;}*]x>0"]), (1,)),
    ("vacuous", S(["[x:=1;]y>0"], []), (-1,)),
    ("vacuous", S([], ["<x:=1;>y>0"]), (1,)),
    ("godel", S(["[x:=1;]x>0"], []), (-1,)),
    ("godel", S([], ["<x:=1;>x>0"]), (1,)),
    ("monotone", S(["[x:=1;]x>0"], []), (-1, F("x>0"))),
    ("monotone", S([], ["x>0"]), (1, F("x>0"))),
    ("loop", S([], ["[x:=x+1;]x>0"]), (1, F("x>0"))),                   # not a loop
    ("loop", S(["[{x:=x+1;}*]x>0"], []), (-1, F("x>0"))),              # wrong side
    ("dW", S([], ["[x:=1;]x>0"]), (1,)),
    ("dW", S(["[{x'=1}]x>0"], []), (-1,)),
    ("dC", S([], ["[{x'=1}]x>0"]), (1, F("[x:=1;]x>0"))),               # not first-order
    ("DCC", S([], ["[{x'=1}]x>0"]), (1,)),                                 # not P->Q
    ("DCC", S([], ["[{x'=1}]([x:=1;]x>0 -> x>0)"]), (1,)),                 # P not first-order
    ("DCC", S([], ["[{x'=1}](x>0 -> x'>0)"]), (1,)),                       # Q has x'
    ("DCC", S(["[{x'=1}](x>0 -> x>1)"], []), (-1,)),                       # antecedent
    ("DCC", S([], ["[x:=1;](x>0 -> x>1)"]), (1,)),                         # not an ODE
    ("dC", S([], ["[{x'=1}]x>0"]), (1, F("[{x'=1}]x>0"))),
    ("dC", S([], ["[x:=1;]x>0"]), (1, F("x>0"))),
    ("dC", S(["[{x'=1}]x>0"], []), (-1, F("x>0"))),
    ("dI", S([], ["[{x'=1}]\\forall y x>y"]), (1,)),                    # quantifier
    ("dI", S([], ["[{x'=1}]\\exists y x>y"]), (1,)),
    ("dI", S([], ["[{x'=1}](x>0 -> x>1)"]), (1,)),                       # implication
    ("dI", S([], ["[{x'=1}](x>0 <-> x>1)"]), (1,)),
    ("dI", S([], ["[{x'=1}]!x>0"]), (1,)),                               # negation
    ("dI", S([], ["[{x'=1}][x:=1;]x>0"]), (1,)),                         # modality
    ("dI", S([], ["[{x'=1}]x^y>0"]), (1,)),                              # non-natural power
    ("dI", S([], ["[{x'=1}]f(x)>0"]), (1,)),                             # function of x
    ("dI", S([], ["[x:=1;]x>0"]), (1,)),
    ("dI", S(["[{x'=1}]x>0"], []), (-1,)),
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "x", T("1"), T("0"))),      # not fresh
    ("dG", S(["y>0"], ["[{x'=-x}]x>0"]), (1, "y", T("1"), T("0"))),      # not fresh (context)
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("y"), T("0"))),      # ghost in a
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("1"), T("y^2"))),    # ghost in b
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("1"), T("1/x"))),    # divisor changes
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("1/(x+1)"), T("0"))),
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("x^(1/2)"), T("0"))),
    ("dG", S(["x>0"], ["[{x'=-x}]x>0"]), (1, "y", T("f(x)"), T("0"))),
    ("dG", S(["[{x'=-x}]x>0"], []), (-1, "y", T("1"), T("0"))),
    ("dropODE", S([], ["[{x'=1, y'=1}]x+y>0"]), (1, ("y",))),             # y in P
    ("dropODE", S([], ["[{x'=1, y'=1 & y>=0}]x>0"]), (1, ("y",))),        # y in Q
    ("dropODE", S([], ["[{x'=y, y'=1}]x>0"]), (1, ("y",))),               # y in a kept f
    ("dropODE", S([], ["[{x'=1, y'=1}]y'>0"]), (1, ("y",))),              # y' in P
    ("dropODE", S([], ["[{x'=1}]x>0"]), (1, ("x",))),                     # nothing kept
    ("dropODE", S([], ["[{x'=1, y'=1}]x>0"]), (1, ())),                   # nothing dropped
    ("dropODE", S([], ["[{x'=1, y'=1}]x>0"]), (1, ("z",))),               # not in the ODE
    ("dropODE", S([], ["[{x'=1, y'=1}]x>0"]), (1, "y")),                  # a name, not names
    ("diamond_solve", S([], ["<{x'=v}>x>=1"]), (1, "s", "u", (("x", T("x+s")),))),   # wrong
    ("diamond_solve", S([], ["<{x'=x^2}>x>=3"]), (1, "s", "u", (("x", T("x+x^2*s")),))),
    ("diamond_solve", S([], ["[{x'=1}]x>=1"]), (1, "s", "u", (("x", T("x+s")),))),   # a box
    ("solveL", S(["[{x'=v}]x>=1"], []), (-1, "s", "u", (("x", T("x+s")),))),       # wrong
    ("solveL", S([], ["[{x'=1}]x>=1"]), (1, "s", "u", (("x", T("x+s")),))),         # succedent
    ("solveL", S(["<{x'=1}>x>=1"], []), (-1, "s", "u", (("x", T("x+s")),))),       # a diamond
    ("diamond_refine", S([], ["<{x'=1 & x>=0}>x>=1"]), (1, F("[{x'=1}]x>=0"))),
    ("diamond_refine", S(["<{x'=1 & x>=0}>x>=1"], []), (-1, F("true"))),
    ("diamond_ghost", S([], ["<{x'=x^2, t'=1}>t>=1"]), (1, ("x",))),      # x can blow up
    ("diamond_ghost", S([], ["<{x'=1, t'=1 & x<=0}>t>=1"]), (1, ("x",))),  # x in Q
    ("dropODE", S(["[{x'=1, y'=1}]x>0"], []), (-1, ("y",))),              # wrong side
    ("dropODE", S([], ["[x:=1;]x>0"]), (1, ("x",))),                      # not an ODE
    ("dbx", S(["x>0"], ["[{x'=-x}]x>0"]), (1, T("1/x"))),                 # divisor changes
    ("dbx", S(["x>0"], ["[{x'=-x}]x>0"]), (1, T("2/(x-1)"))),
    ("dbx", S(["x>0"], ["[{x'=-x}]x!=0"]), (1, T("1"))),                  # != not allowed
    ("dbx", S(["x>0"], ["[{x'=-x}](x>0 & x<1)"]), (1, T("1"))),           # not a comparison
    ("dbx", S(["x>0"], ["[{x'=-x}]1/x>0"]), (1, T("1"))),                 # p not continuous
    ("dbx", S(["[{x'=-x}]x>0"], []), (-1, T("1"))),
    ("barrier", S(["x=1"], ["[{x'=0}]x=1"]), (1,)),
    ("barrier", S(["x>1"], ["[{x'=x}](x>1 & x>0)"]), (1,)),                # one comparison
    ("barrier", S(["x>=1"], ["[{x'=1}]1/x>=0"]), (1,)),                    # p not continuous
    ("barrier", S(["x>=1"], ["[x:=x+1;]x>=1"]), (1,)),
    ("barrier", S(["[{x'=x}]x>=1"], []), (-1,)),
    ("dRI", S(["x=0"], ["[{x'=1}]x>=0"]), (1, (T("0"),))),                  # not an equation
    ("dRI", S(["x=0"], ["[{x'=1}]x=0"]), (1, (T("1/x"),))),                # g not continuous
    ("dRI", S(["[{x'=1}]x=0"], []), (-1, (T("0"),))),
    ("dbx_rational", S(["x>0"], ["[{x'=-x}]x>0"]), (1, T("1"), T("1/x"))),  # h not continuous
    ("dbx_rational", S(["x>0"], ["[{x'=-x}](x>0 & x>-1)"]), (1, T("1"), T("1"))),
    ("real_induction", S(["x>0"], ["[{x'=-x}](x>0 & x>=0)"]), (1, (1, 1))),  # open and closed
    ("real_induction", S(["x>0"], ["[{x'=-x}]x>0"]), (1, (1, 1))),          # one order per atom
    ("qe", S(["x>0"], ["x>1"]), ()),
    ("qe", S([], ["x/x=1"]), ()),
    ("CE", S([], ["[x:=1;]x>0"]), (1, (0,), F("x>0"))),                  # a program is no hole
    ("CMon", S([], ["x>0 <-> y>0"]), (1, (0,), F("x>1"))),                # below <->
]


@pytest.mark.parametrize("rule,goal,args", REFUSE,
                         ids=[f"{r}-{i}" for i, (r, *_ ) in enumerate(REFUSE)])
def test_rule_refuses(rule, goal, args):
    refuse(goal, rule, *args)


def test_every_rule_has_accepted_and_refused_cases():
    from test_kernel_games import GAME_ACCEPT, GAME_REFUSE      # the rules of dl.kernel.games
    accepted = {r for r, *_ in ACCEPT + GAME_ACCEPT}
    refused = {r for r, *_ in REFUSE + GAME_REFUSE}
    assert set(RULES) - accepted == set(), "rules without an accepted case"
    assert set(RULES) - refused == set(), "rules without a refused case"


# ───────────────────────────── side conditions in detail ─────────────────────────────

def test_close_compares_whole_formulas_not_annotations():
    # annotations are not part of a formula's meaning, so they do not block `close`
    a = F("[{x:=x+1;}*@invariant(x>=0)]x>=0")
    b = F("[{x:=x+1;}*]x>=0")
    assert premises(Sequent((a,), (b,)), "close", -1, 1) == ()
    refuse(S(["[{x:=x+1;}*]x>=0"], ["[{x:=x+2;}*]x>=0"]), "close", -1, 1)
    refuse(S(["\\forall x x>0"], ["\\exists x x>0"]), "close", -1, 1)
    refuse(S(["x+1>0"], ["1+x>0"]), "close", -1, 1)


def test_ghost_freshness_includes_differential_symbols():
    refuse(S(["x'>0"], []), "ghost", "x", T("0"))


def test_allR_existsL_rename_only_when_free_elsewhere():
    # x free only in the quantified formula itself: keep x
    assert premises(S(["\\forall x x>0"], ["\\forall x x>=0"]), "allR", 1) == (
        S(["\\forall x x>0"], ["x>=0"]),)
    # x free in the succedent elsewhere: rename to a fresh x_0, everywhere in the body
    assert premises(S([], ["\\forall x (x>=0 | [x:=x+1;]x>0)", "x<0"]), "allR", 1) == (
        S([], ["x_0>=0 | [x_0:=x_0+1;]x_0>0", "x<0"]),)
    # x_0 is taken too: x_1
    assert premises(S(["x_0=x"], ["\\forall x x>=0"]), "allR", 1) == (
        S(["x_0=x"], ["x_1>=0"]),)
    assert premises(S(["\\exists x x>y", "x=y"], []), "existsL", -1) == (
        S(["x_0>y", "x=y"], []),)
    # multi-variable quantifier: only the first variable is skolemised
    assert premises(S(["\\exists x \\exists y x>y"], ["y<0"]), "existsL", -1) == (
        S(["\\exists y x>y"], ["y<0"]),)


def test_allL_existsR_refuse_capture_but_allow_non_capturing_terms():
    refuse(S(["\\forall x \\exists y y>x"], []), "allL", -1, T("y"))
    refuse(S(["\\forall x \\exists y y>x"], []), "allL", -1, T("y*2+z"))
    assert premises(S(["\\forall x \\exists y y>x"], []), "allL", -1, T("x+1")) == (
        S(["\\exists y y>x+1"], []),)
    refuse(S([], ["\\exists x \\forall y y<=x"]), "existsR", 1, T("y"))
    assert premises(S([], ["\\exists x \\forall y y<=x"]), "existsR", 1, T("z")) == (
        S([], ["\\forall y y<=z"]),)
    # existsR_assign works where plain instantiation is refused (x bound inside)
    refuse(S([], ["\\exists x [x:=x+1;]x>0"]), "existsR", 1, T("0"))


def test_assignb_refuses_capture_and_assignb_eq_renames():
    refuse(S([], ["[x:=y][{y'=1}]x<=y"]), "assignb", 1)
    refuse(S([], ["[x:=x+1][{x'=1}]x>0"]), "assignb", 1)
    refuse(S(["[x:=x+1][{x'=1}]x>0"], []), "assignb", -1)
    # the equational version handles both, renaming the old x in the context
    assert premises(S(["x>0"], ["[x:=x+1][{x'=1}]x>0"]), "assignb_eq", 1) == (
        S(["x_0>0", "x=x_0+1"], ["[{x'=1}]x>0"]),)
    assert premises(S(["x>0", "[x:=x+1][{x'=1}]x>0"], ["x>9"]), "assignb_eq", -2) == (
        S(["x_0>0", "[{x'=1}]x>0", "x=x_0+1"], ["x_0>9"]),)
    # differential symbols of x in the context are renamed with x
    assert premises(S(["x'=2"], ["[x:=1;]x>0"]), "assignb_eq", 1) == (
        S(["x_0'=2", "x=1"], ["x>0"]),)


def test_assignb_substitutes_inside_compatible_programs():
    assert premises(S([], ["[x:=y+1;][{z'=x}]z>=x"]), "assignb", 1) == (
        S([], ["[{z'=y+1}]z>=y+1"]),)
    # x is overwritten by the inner program before it is read: untouched
    assert premises(S([], ["[x:=y;][x:=2;]x>0"]), "assignb", 1) == (S([], ["[x:=2;]x>0"]),)


def test_loop_premises_and_context():
    goal = S(["x>=0", "c>=0", "y=x", "[x:=0;]x=0"], ["[{x:=x+c; ++ y:=y+1;}*]x>=0", "y<0", "c<0"])
    init, step, post = premises(goal, "loop", 1, F("x>=0"))
    assert init == S(["x>=0", "c>=0", "y=x", "[x:=0;]x=0"], ["x>=0", "y<0", "c<0"])
    # y=x and y<0 dropped (x, y change); [x:=0]x=0 has no free variable and is kept
    assert step == S(["x>=0", "c>=0", "[x:=0;]x=0"], ["[x:=x+c; ++ y:=y+1;]x>=0", "c<0"])
    assert post == S(["x>=0", "c>=0", "[x:=0;]x=0"], ["x>=0", "c<0"])


def test_dI_step_drops_non_constant_context():
    goal = S(["x>=0", "y=x"], ["[{x'=-1}]x>=0"])
    first, step = premises(goal, "dI", 1)
    assert first == S(["x>=0", "y=x", "true"], ["x>=0"])
    assert step == S(["true"], ["-1>=0"])
    assert F("y=x") not in step.ante
    # x' counts as bound too: a context fact about x' is dropped
    _, step = premises(S(["x'=3", "c=1"], ["[{x'=c}]x>=0"]), "dI", 1)
    assert step == S(["c=1", "true"], ["c>=0"])


@pytest.mark.parametrize("post,ode,derivative", [
    ("x>0", "x'=v", "v>=0"),
    ("x>=y", "x'=v, y'=w", "v>=w"),
    ("x<y", "x'=v, y'=w", "v<=w"),
    ("x<=y", "x'=v, y'=w", "v<=w"),
    ("x=y", "x'=v, y'=w", "v=w"),
    ("x!=y", "x'=v, y'=w", "v=w"),
    ("x>=0 & y<=0", "x'=v, y'=w", "v>=0 & w<=0"),
    ("x>=0 | y<0", "x'=v, y'=w", "v>=0 & w<=0"),
    ("x*c>=0", "x'=v", "v*c + x*0 >= 0"),          # c not in the ODE: derivative 0
    ("x^2>=c", "x'=v", "2*x*v >= 0"),
    ("x-y>=0", "x'=v", "v-0>=0"),                   # y not in the ODE
    ("-x<=1", "x'=v", "-v<=0"),
    ("true", "x'=v", "true"),
])
def test_dI_derivative_conventions(post, ode, derivative):
    _, step = premises(S([], [f"[{{{ode}}}]({post})"]), "dI", 1)
    assert step == S(["true"], [derivative])


def test_dW_keeps_only_constant_context():
    goal = S(["x>=0", "y=x", "c>0", "[x:=1;]x>0"], ["[{x'=c, y'=1 & y>=0}]y>=0", "z>0", "x>5"])
    assert premises(goal, "dW", 1) == (S(["c>0", "[x:=1;]x>0", "y>=0"], ["y>=0", "z>0"]),)


def test_dC_refinement_keeps_context():
    goal = S(["x>=0", "v>=0"], ["[{x'=v, v'=1 & x<9}]x>=0"])
    show, use = premises(goal, "dC", 1, F("v>=0"))
    assert show == S(["x>=0", "v>=0"], ["[{x'=v, v'=1 & x<9}]v>=0"])
    assert use == Sequent(show.ante, (Box(ODE((("x", Var("v")), ("v", Number(1))),
                                               And(F("x<9"), F("v>=0"))), F("x>=0")),))
    refuse(goal, "dC", 1, F("x'>=0"))          # a differential is not first-order
    refuse(goal, "dC", 1, F("p(x)"))           # a predicate symbol is not first-order


def test_dG_side_conditions():
    goal = S(["x>0"], ["[{x'=-x*y, y'=1}]x>0"])
    refuse(goal, "dG", 1, "y", T("1"), T("0"))       # y is an ODE variable
    refuse(goal, "dG", 1, "z", T("1"), T("1/y"))     # divisor y changes along the ODE
    refuse(goal, "dG", 1, "z", T("1/x"), T("0"))
    refuse(goal, "dG", 1, "z", T("z"), T("0"))       # the ghost itself in a
    refuse(goal, "dG", 1, "z", T("0"), T("z"))       # the ghost itself in b
    # a constant divisor is fine
    (p,) = premises(goal, "dG", 1, "z", T("1/c"), T("y"))
    rhs = Plus(Times(T("1/c"), Var("z")), T("y"))
    assert p == Sequent(goal.ante, (Exists(("z",), Box(
        ODE((("x", T("-x*y")), ("y", Number(1)), ("z", rhs))), F("x>0"))),))


def test_dropODE_keeps_what_is_read_and_needs_no_existence_for_the_dropped():
    # several dropped at once; a dropped right-hand side may read kept and dropped variables,
    # blow up (y'=y^2) or divide by a changing variable: only runs of the full system are
    # projected, so no solution for y has to exist
    goal = S(["x>=0"], ["[{x'=v, y'=y^2+x, z'=1/y, v'=-v & v>=0}]x>=0"])
    (p,) = premises(goal, "dropODE", 1, ("y", "z"))
    assert p == S(["x>=0"], ["[{x'=v, v'=-v & v>=0}]x>=0"])
    # the ODE's @invariant hints about a dropped variable go with it
    hinted = S([], ["[{x'=1, y'=1}@invariant(x>=0, y>=0, y'>=0)]x>=0"])
    (p,) = premises(hinted, "dropODE", 1, ("y",))
    assert p.succ[0].program.invariants == (F("x>=0"),)
    # a proof through it: dropODE, then dI, then arithmetic
    q = Provable.start(S(["x>=0"], ["[{x'=1, y'=y^2}]x>=0"])).apply(0, "dropODE", 1, ("y",))
    q = q.apply(0, "dI", 1).apply(0, "qe").apply(0, "qe")
    assert q.proved and replay(q.conclusion, q.steps).proved


# Each statement is false — the run at time 2 (x, y, y' as functions of t) breaks it while
# the domain holds all along — and the reduced ODE an unchecked drop of y would leave is
# provable in two steps.  So each side condition of dropODE is what keeps it out.
_DROP_COUNTEREXAMPLES = [
    # y in Q: y grows with x, so x <= y allows every run; with y frozen at 0, none
    ("x=0 & y=0", "[{x'=1, y'=1 & x<=y}]x<=1", lambda t: {"x": t, "y": t}, "dW", "x"),
    # y in the kept right-hand side: x speeds up with y; with y frozen at 0, x stands still
    ("x=0 & y=0", "[{x'=y, y'=1}]x<=0", lambda t: {"x": t * t / 2, "y": t}, "dI", "x"),
    # y in P (dropping x is allowed here, and leaves the false [{y'=1}]y<=0)
    ("x=0 & y=0", "[{x'=1, y'=1}]y<=0", lambda t: {"x": t, "y": t}, "dW", None),
]


@pytest.mark.parametrize("pre,box,run,reduced_by,also_refused", _DROP_COUNTEREXAMPLES)
def test_dropODE_refuses_each_false_reduction(pre, box, run, reduced_by, also_refused):
    from dl.syntax import Box as _Box
    goal = S([pre], [box])
    f = goal.succ[0]
    ode = f.program
    # the statement is false: the run starts in pre, keeps the domain, and ends outside P
    start = {k: Fraction(v) for k, v in run(Fraction(0)).items()}
    assert eval_formula(F(pre), start)
    for i in range(0, 21):
        assert eval_formula(ode.domain, {k: Fraction(v) for k, v in run(Fraction(i, 10)).items()})
    assert not eval_formula(f.body, {k: Fraction(v) for k, v in run(Fraction(2)).items()})
    # dropODE refuses to drop y (alone or with x), and x where P or Q reads it
    for drop in [("y",), ("x", "y")] + ([(also_refused,)] if also_refused else []):
        refuse(goal, "dropODE", 1, drop)
    # what an unchecked drop of y would leave is provable: the side conditions are what stop it
    reduced = Sequent(goal.ante, (_Box(ODE(ode.equations[:1], ode.domain), f.body),))
    p = Provable.start(reduced).apply(0, "andL", -1).apply(0, reduced_by, 1)
    while p.subgoals:
        p = p.apply(0, "qe")
    assert p.proved


def test_dropODE_refuses_differential_symbols_of_dropped_variables():
    # after the ODE y' is 2; the reduced ODE would leave y' at its initial value 0
    refuse(S(["y'=0"], ["[{x'=1, y'=2}]y'<=0"]), "dropODE", 1, ("y",))
    refuse(S([], ["[{x'=1, y'=2}](x>=0 & (y)'>=0)"]), "dropODE", 1, ("y",))
    # an unexpanded program symbol may read any variable: nothing is known not to read y
    refuse(S([], ["[{x'=1, y'=1}][a;]x>0"]), "dropODE", 1, ("y",))


def test_dbx_and_barrier_context():
    goal = S(["x>0", "y=x", "c<0"], ["[{x'=c*x}]x>0", "x<0", "d>0"])
    first, step = premises(goal, "dbx", 1, T("c"))
    assert first == S(["x>0", "y=x", "c<0", "true"], ["x-0>0", "x<0", "d>0"])
    assert step == Sequent((F("c<0"), TRUE),
                           (Cmp(">=", Minus(T("c*x"), Number(0)), Times(T("c"), T("x-0"))),
                            F("d>0")))
    refuse(goal, "dbx", 1, T("1/x"))
    refuse(goal, "dbx", 1, T("c^x"))                 # non-natural power in the cofactor
    # strict: the same premises, the initial one strict
    first, step = premises(goal, "barrier", 1)
    assert first == S(["x>0", "y=x", "c<0", "true"], ["x-0>0", "x<0", "d>0"])
    assert step == Sequent((F("c<0"), TRUE, Cmp("=", Minus(T("x"), Number(0)), Number(0))),
                           (Cmp(">", Minus(T("c*x"), Number(0)), Number(0)), F("d>0")))
    first, step = premises(S(["x>=0", "y=x"], ["[{x'=1}]x>=0"]), "barrier", 1)
    assert first == S(["x>=0", "y=x", "true"], ["x-0>=0"])
    assert step == S(["true", "x-0=0"], ["1-0>0"])


def test_box_forall_implies_constant_vacuous():
    refuse(S([], ["[x:=*]\\forall x x^2>=0"]), "box_forall", 1)
    refuse(S([], ["[?x>0;]\\forall x x^2>=0"]), "box_forall", 1)   # even a test mentions x
    refuse(S([], ["[{y'=1}](y>0 -> y>1)"]), "box_implies_constant", 1)
    refuse(S([], ["[{y'=1}](y'>0 -> c>1)"]), "box_implies_constant", 1)  # y' is bound too
    assert premises(S([], ["[{y'=1}](c>0 -> y>1)"]), "box_implies_constant", 1) == (
        S(["c>0"], ["[{y'=1}]y>1"]),)
    refuse(S([], ["[{x'=1}]x'>0"]), "vacuous", 1)                  # x' is bound by the ODE
    refuse(S([], ["[x:=1; ++ y:=1;]y>0"]), "vacuous", 1)            # only one branch binds y
    assert premises(S([], ["[{x'=1}][x:=1;]x>0"]), "vacuous", 1) == (S([], ["[x:=1;]x>0"]),)


def test_godel_and_monotone_context_handling():
    goal = S(["x>0", "c>0", "\\forall x x>=c"], ["[x:=x+c;]x>0", "x<0", "c<9"])
    # \forall x x>=c has no free x: it is constant and kept
    assert premises(goal, "godel", 1) == (S(["c>0", "\\forall x x>=c"], ["c<9", "x>0"]),)
    show, use = premises(goal, "monotone", 1, F("x>c"))
    assert show == S(["x>0", "c>0", "\\forall x x>=c"], ["[x:=x+c;]x>c", "x<0", "c<9"])
    assert use == S(["c>0", "\\forall x x>=c", "x>c"], ["c<9", "x>0"])
    # the ODE binds x': a fact about x' is not constant
    assert premises(S(["x'=1"], ["[{x'=2}]x>0"]), "godel", 1) == (S([], ["x>0"]),)


# ───────────────────────────── arithmetic ─────────────────────────────

def test_qe_proves_valid_and_records_certificate():
    p = Provable.start(S(["x>0", "y>x"], ["y^2>x*y"])).apply(0, "qe")
    assert p.proved
    (cert,) = p.certificates
    assert cert.obligation == F("x>0 & y>x -> y^2>x*y")
    assert cert.solver == "z3"


def test_qe_weakens_non_first_order_formulas():
    p = Provable.start(S(["[x:=1;]x<0", "x>0"], ["[{x'=1}]x<0", "x>=0"])).apply(0, "qe")
    assert p.proved
    assert p.certificates[0].obligation == F("x>0 -> x>=0")
    # dropping `[x:=1;]x<0` from the hypotheses means it cannot be used
    e = refuse(S(["[x:=1;]x<0"], ["false"]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status == "invalid"


@pytest.mark.parametrize("formula,cex", [
    ("x^2+y^2>0", {"x": "0", "y": "0"}),
    ("x=3 -> 2*x=7", {"x": "3"}),
    ("x=1/3 & y=x+1 -> y>2", {"x": "1/3", "y": "4/3"}),
])
def test_qe_refuses_invalid_with_exact_counterexample(formula, cex):
    e = refuse(S([], [formula]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status == "invalid"
    assert not e.answer.valid
    assert e.answer.counterexample == cex
    env = {k: Fraction(v) for k, v in cex.items()}
    assert eval_formula(e.obligation, env) is False


def test_qe_never_relies_on_division_by_zero():
    e = refuse(S([], ["x/x=1"]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status != "valid"
    assert e.answer.status == "invalid" and e.answer.counterexample == {"x": "0"}
    refuse(S([], ["x/x=1 | x/x!=1"]), "qe", exc=ArithmeticNotProved)   # the guard still applies
    refuse(S(["1/x>0"], ["x>0"]), "qe", exc=ArithmeticNotProved)        # 1/0 is unspecified
    refuse(S(["y=1/x"], ["y*x=1"]), "qe", exc=ArithmeticNotProved)
    p = Provable.start(F("x != 0 -> x/x = 1")).apply(0, "implyR", 1)
    assert p.subgoals == (S(["x!=0"], ["x/x=1"]),)
    assert p.apply(0, "qe").proved
    assert Provable.start(S(["x>0"], ["x/x=1"])).apply(0, "qe").proved


def test_qe_timeout_and_unsupported_are_left_open():
    hard = F("\\forall x \\forall y \\forall z (x^2+y^2+z^2<=1 -> x^3*y + y^3*z + z^3*x <= 1)")
    e = refuse(S([], [hard]), "qe", 0.05, exc=ArithmeticNotProved)
    assert e.answer.status == "unknown" and not e.answer.valid
    e = refuse(S([], ["x^y>0"]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status == "unknown" and "unsupported" in e.answer.reason
    e = refuse(S([], ["x^(1/2)>=0"]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status == "unknown"
    # a divisor under a quantifier cannot be guarded
    e = refuse(S([], ["\\forall y (y>0 -> y/y=1)"]), "qe", exc=ArithmeticNotProved)
    assert e.answer.status == "unknown"


def test_qe_distinguishes_constant_symbol_from_variable():
    with pytest.raises(ArithmeticNotProved):
        Provable.start(F("c() = c")).apply(0, "qe")


def test_false_statement_via_constant_symbol_confusion():
    try:
        p = Provable.start(F("x=0 -> [x:=1;]x=0")).apply(0, "implyR", 1)
        p = p.apply(0, "monotone", 1, F("x=x() & x()=0"))
        p = p.apply(1, "qe")                               # x=x() & x()=0 |- x=0: really valid
        p = p.apply(0, "box_and", 1).apply(0, "andR", 1)
        p = p.apply(0, "godel", 1).apply(0, "qe")          # |- x=x(): NOT valid
        p = p.apply(0, "assignb", 1).apply(0, "qe")        # x=0 |- x()=0: NOT valid
        proved = p.proved
    except RuleError:
        proved = False
    assert not proved, "the false x=0 -> [x:=1]x=0 was proved"


# ───────────────────────────── the Provable itself ─────────────────────────────

def test_provable_cannot_be_constructed_outside_the_kernel():
    goal = S([], ["x>0"])
    with pytest.raises(RuleError):
        Provable(object(), goal, (), (), ())
    with pytest.raises(RuleError):
        Provable(None, goal, (), (), ())
    with pytest.raises(TypeError):
        Provable.start("x>0")


def test_provable_is_immutable():
    p = Provable.start(F("x>0 -> x>0"))
    for attr, value in [("subgoals", ()), ("conclusion", S([], ["true"])), ("steps", ()),
                        ("certificates", ()), ("other", 1)]:
        with pytest.raises(AttributeError):
            setattr(p, attr, value)
    assert not p.proved and p.subgoals == (S([], ["x>0 -> x>0"]),)
    q = p.apply(0, "implyR", 1)
    assert p.subgoals == (S([], ["x>0 -> x>0"]),) and p.steps == ()
    assert q.subgoals == (S(["x>0"], ["x>0"]),) and len(q.steps) == 1
    with pytest.raises(AttributeError):
        q.steps[0].rule = "close"
    assert isinstance(q.subgoals, tuple) and isinstance(q.subgoals[0].ante, tuple)


def test_provable_attributes_cannot_be_deleted():
    p = Provable.start(F("x>0"))
    with pytest.raises(AttributeError):
        del p.subgoals
    assert p.subgoals == (S([], ["x>0"]),)


@pytest.mark.parametrize("rule,goal,args", [
    ("ghost", S(["x>0"], ["x>0"]), ("1z", T("1"))),                 # not an identifier
    ("ghost", S(["x>0"], ["x>0"]), ("z", F("x>0"))),                # value not a term
    ("existsR_assign", S([], ["\\exists x x>0"]), (1, F("x>0"))),  # witness not a term
    ("monotone", S([], ["[x:=1;]x>0"]), (1, T("x"))),               # Q not a formula
    ("dG", S([], ["[{x'=1}]x>0"]), (1, "1y", T("1"), T("0"))),      # not an identifier
    ("dG", S([], ["[{x'=1}]x>0"]), (1, "y", T("x'"), T("0"))),      # a differential in a
    ("qe", S([], ["x>0"]), ("fast",)),                              # timeout not a number
])
def test_ill_typed_arguments_raise_rule_error(rule, goal, args):
    with pytest.raises(RuleError):
        Provable.start(goal).apply(0, rule, *args)


def test_ill_typed_arguments_are_never_accepted():
    # whatever the exception type, nothing is accepted
    for rule, goal, args in [
        ("ghost", S(["x>0"], ["x>0"]), ("1z", T("1"))),
        ("ghost", S(["x>0"], ["x>0"]), ("z", F("x>0"))),
        ("existsR_assign", S([], ["\\exists x x>0"]), (1, F("x>0"))),
        ("monotone", S([], ["[x:=1;]x>0"]), (1, T("x"))),
        ("loop", S([], ["[{x:=1;}*]x>0"]), (1, T("x"))),
        ("dC", S([], ["[{x'=1}]x>0"]), (1, T("x"))),
        ("dG", S([], ["[{x'=1}]x>0"]), (1, "y", F("x>0"), T("0"))),
        ("dG", S([], ["[{x'=1}]x>0"]), (1, "y", T("x'"), T("0"))),
        ("dbx", S([], ["[{x'=1}]x>0"]), (1, F("x>0"))),
        ("allL", S(["\\forall x x>0"], []), (-1, "y")),
        ("cut", S([], []), ("x>0",)),
        ("hide", S([], ["x>0"]), (1.0,)),
        ("qe", S([], ["x>0"]), ("fast",)),
    ]:
        with pytest.raises(ValueError):   # RuleError and SyntaxInvariantError are ValueErrors
            Provable.start(goal).apply(0, rule, *args)


def test_apply_refuses_bad_goal_index_and_unknown_rule():
    p = Provable.start(F("x>0"))
    with pytest.raises(RuleError):
        p.apply(1, "hide", 1)
    with pytest.raises(RuleError):
        p.apply(-1, "hide", 1)
    with pytest.raises(RuleError):
        p.apply(0, "magic")
    with pytest.raises(RuleError):
        p.apply(0, "hide", "1")                # wrong argument type
    with pytest.raises(RuleError):
        p.apply(0, "close")                    # missing arguments


def test_apply_replaces_the_right_subgoal():
    p = Provable.start(F("x>0 & y>0")).apply(0, "andR", 1)
    assert p.subgoals == (S([], ["x>0"]), S([], ["y>0"]))
    q = p.apply(1, "cut", F("z>0"))
    assert q.subgoals == (S([], ["x>0"]), S([], ["y>0", "z>0"]), S(["z>0"], ["y>0"]))


def test_replay_reproduces_a_proof():
    goal = S(["x>=0", "v>=0"], ["[{x'=v}]x>=0"])
    p = Provable.start(goal).apply(0, "dI", 1).apply(0, "qe").apply(0, "qe")
    assert p.proved
    r = replay(goal, p.steps)
    assert r.proved and r.conclusion == goal and r.steps == p.steps
    assert [c.obligation for c in r.certificates] == [c.obligation for c in p.certificates]
    # replay re-checks: the recorded steps do not prove a different conclusion
    with pytest.raises(RuleError):
        replay(S(["x>=0"], ["[{x'=v}]x>=0"]), p.steps)
    # and replay with a timeout override still re-runs qe
    assert replay(goal, p.steps, qe_timeout=5.0).proved


def test_replay_of_partial_proof_keeps_open_goals():
    goal = F("x>=0 -> [{x:=x+1;}*]x>=0")
    p = Provable.start(goal).apply(0, "implyR", 1).apply(0, "loop", 1, F("x>=0"))
    r = replay(p.conclusion, p.steps)
    assert r.subgoals == p.subgoals and not r.proved


# ───────────────────────────── end-to-end: false statements stay unprovable ─────────────────────────────

_FORMULAS = [F(s) for s in ["x>=0", "x<0", "x=0", "x>0", "x<=0", "true", "false"]]
_TERMS = [T(s) for s in ["0", "1", "-1", "x"]]


def _positions(seq: Sequent):
    return [*range(1, len(seq.succ) + 1), *range(-1, -len(seq.ante) - 1, -1)]


def _candidate_args(rule: str, seq: Sequent):
    pos = _positions(seq)
    if rule == "close":
        return [(a, s) for a in pos if a < 0 for s in pos if s > 0]
    if rule == "cut":
        return [(f,) for f in _FORMULAS]
    if rule == "ghost":
        return [("z", t) for t in _TERMS]
    if rule in ("allL", "existsR", "existsR_assign", "dbx"):
        return [(p, t) for p in pos for t in _TERMS]
    if rule in ("monotone", "loop", "dC", "game_monotone", "game_loop"):
        return [(p, f) for p in pos for f in _FORMULAS]
    if rule == "game_converge":        # variants v>=x and v>=0 besides the formulas
        return [(p, "v", f) for p in pos
                for f in _FORMULAS + [parse_formula("v>=x"), parse_formula("v>=0")]]
    if rule == "dG":
        return [(p, "y", a, b) for p in pos for a in _TERMS[:3] for b in _TERMS[:2]]
    if rule in ("dropODE", "diamond_ghost"):
        return [(p, (v,)) for p in pos for v in ("x", "y")]
    if rule in ("diamond_solve", "solveL"):  # the solution of x'=c for every constant c tried
        return [(p, "s", "u", (("x", Plus(Var("x"), Times(t, Var("s")))),))
                for p in pos for t in _TERMS[:3]]
    if rule == "diamond_refine":
        return [(p, f) for p in pos for f in _FORMULAS]
    if rule == "weaken":     # drop one formula, as hide does (more would only widen the search)
        return [(tuple(a for a in pos if a < 0 and a != p),
                 tuple(s for s in pos if s > 0 and s != p)) for p in pos]
    if rule == "qe":
        return [(2.0,)]
    return [(p,) for p in pos]


_KNOWN_ARGS = {"close", "cut", "ghost", "allL", "existsR", "existsR_assign", "dbx", "monotone",
               "loop", "dC", "dG", "qe", "weaken", "diamond_solve", "diamond_refine",
               "diamond_ghost", "game_monotone", "game_loop", "game_converge", "solveL"}


# The search below is exhaustive: every rule of RULES with every candidate argument, on every
# subgoal, up to the depth bound.  Two caches make it cheap without making it smaller, and both
# are shared by all the searches of this file (they hold facts about the kernel, which is
# deterministic: the same sequent, rule and arguments give the same premises):
#   _EXPANSIONS  the premises of every rule application that the kernel accepts on a sequent,
#                computed once per sequent (the old search re-ran every rule, z3 included, for
#                every remaining budget at which it met the sequent again);
#   _MIN         per sequent, what is known of the true minimum number of steps: ("exactly", n)
#                or ("more than", b).  The minimum found within a budget is exact (subgoals are
#                independent, so the least total is the sum of their least counts), so one search
#                answers every other budget: n <= budget gives n, and "more than b" answers every
#                budget <= b with None.
# and the searches ask z3 each distinct question once (conftest.sharing_answers).  They share
# these caches best on one xdist worker: their tests are one xdist group.
_EXPANSIONS: dict = {}
_MIN: dict = {}


def _expansions(seq: Sequent) -> list[tuple[Sequent, ...]]:
    """The premises of every rule application on ``seq`` that the kernel accepts."""
    if seq not in _EXPANSIONS:
        start = Provable.start(seq)
        out = []
        for rule in RULES:
            for args in _candidate_args(rule, seq):
                try:
                    p = start.apply(0, rule, *args)
                except RuleError:
                    continue
                except Exception as exc:  # other exceptions are refusals too, but note them
                    assert type(exc).__name__ == "SyntaxInvariantError", exc
                    continue
                out.append(p.subgoals)
        # a closing step first: it ends the search of this sequent at once
        out.sort(key=len)
        _EXPANSIONS[seq] = out
    return _EXPANSIONS[seq]


def _min_steps(seq: Sequent, budget: int) -> int | None:
    """The fewest rule applications (at most ``budget``) that close ``seq``; None if none."""
    known = _MIN.get(seq)
    if known is not None:
        kind, n = known
        if kind == "exactly":
            return n if n <= budget else None
        if budget <= n:
            return None
    best = None
    if budget > 0:
        for subgoals in _expansions(seq):
            remaining, used = budget - 1, 1
            for sub in subgoals:
                n = _min_steps(sub, remaining)
                if n is None:
                    break
                remaining -= n
                used += n
            else:
                if best is None or used < best:
                    best = used
                    if best == 1:
                        break
                    budget = best - 1         # only a shorter proof can still improve on it
    _MIN[seq] = ("exactly", best) if best is not None else ("more than", budget)
    return best


def test_search_covers_every_rule():
    assert _KNOWN_ARGS <= set(RULES)
    seq = S(["x>0", "x>=0"], ["[{x'=-1}]x>=0"])
    for rule in RULES:
        assert _candidate_args(rule, seq), rule


_SEARCH = pytest.mark.xdist_group("kernel-rule-search")


@pytest.fixture
def fewer_collections():
    """The searches make about a million short-lived objects (most of them refused rule
    applications) beside the caches above, which only grow; with the default thresholds the
    cyclic collector scans those caches again and again (about a tenth of the searches' CPU).
    While a search runs, young objects are collected less often: later, not never."""
    saved = gc.get_threshold()
    gc.set_threshold(10_000, *saved[1:])
    yield
    gc.set_threshold(*saved)


@_SEARCH
@pytest.mark.usefixtures("fewer_collections")
def test_search_finds_real_proofs():
    # sanity: the search is strong enough to prove the true sibling statements
    with sharing_answers():
        assert _min_steps(S([], ["x>=0 -> [{x'=1}]x>=0"]), 4) is not None
        assert _min_steps(S([], ["x=0 -> [x:=x+1;]x=1"]), 3) is not None


@pytest.mark.parametrize("claim,depth", [
    ("x>=0 -> [{x'=-1}]x>=0", 4),
    ("x>=0 -> [{x:=x-1;}*]x>=0", 4),
    ("x=0 -> [x:=1;]x=0", 4),
    ("x>0 -> [{x'=-x}]x>1", 4),
    ("[x:=*]x>0", 3),
    ("\\exists x \\forall y y<x", 3),
])
@_SEARCH
@pytest.mark.usefixtures("fewer_collections")
def test_false_statement_not_provable_by_short_rule_sequences(claim, depth):
    # (how long the search takes is a benchmark's business, not this verdict's)
    with sharing_answers():
        assert _min_steps(S([], [claim]), depth) is None


def test_irrational_models_are_shown_only_at_an_exactly_checked_rational_point():
    from dl.arith import z3bridge
    # x^2 = 2 has only irrational solutions: no counterexample may be shown
    ans = z3bridge.decide(F("x^2 = 2 -> x > 2"), 5)
    assert ans.status == "unknown" and not ans.counterexample
    # an open set of counterexamples: a rational point is found and checked exactly
    ans = z3bridge.decide(F("x^2 < 2 & x > 0 -> x > 1.5"), 5)
    assert ans.status == "invalid"
    x = Fraction(ans.counterexample["x"])
    assert x * x < 2 and x > 0 and not x > Fraction(3, 2)
