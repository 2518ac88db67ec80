"""The kernel's refusal messages read the same whether they are written at once or when read.

A refusal that names the refused formula (``_expect`` and ``_box`` in ``dl/kernel/proof.py``)
keeps the formula and writes its message only when someone reads it (``proof._Message``): a
proof search discards most refusals unread.  These tests pin the texts, taken from the kernel
as it was when every message was an f-string, and check that every way of reading an error
(``str``, ``repr``, formatting, a pickled copy) gives that text.
"""
from __future__ import annotations

import pickle

import pytest

from dl.kernel import RULES, Provable, RuleError, Sequent
from dl.parse import parse_formula as F


def _refusal(ante: str, succ: str, rule: str, pos: int) -> RuleError:
    with pytest.raises(RuleError) as info:
        Provable.start(Sequent((F(ante),), (F(succ),))).apply(0, rule, pos)
    return info.value


# (antecedent, succedent, rule, position) -> the message the eager kernel wrote.  One case for
# each template, on both sides, and formulas whose printed form has braces (an ODE, a loop):
# the formula is a part of the message, never read as a template.
_CASES = [
    ("x>0", "x>0", "andL", -1, "position -1 holds x > 0, not a conjunction"),
    ("x>0", "x>0", "implyR", 1, "position 1 holds x > 0, not an implication"),
    ("x>0", "[{x'=1}]x>0", "allR", 1, "position 1 holds [{x'=1}]x > 0, not a universal quantifier"),
    ("[{x:=1;}*]x>0", "x>0", "notL", -1, "position -1 holds [{x := 1;}*]x > 0, not a negation"),
    ("x>0", "[{x:=1;}*]x>0", "diamond", 1,
     "position 1 holds [{x := 1;}*]x > 0, not a diamond <a>P"),
    ("x>0", "[{x'=1}]x>0", "box_and", 1, "position 1 holds x > 0, not a box of a conjunction"),
    ("x>0", "x>0", "godel", 1, "position 1 holds x > 0, not a box"),
    # _box: not a box at all, then a box of the wrong program
    ("x>0", "x>0", "dI", 1, "position 1 holds x > 0, not a box [x'=f&Q]P"),
    ("x>0", "x>0", "assignb", -1, "position -1 holds x > 0, not a box [x:=e]P"),
    ("x>0", "[{x'=1}]x>0", "choiceb", 1, "position 1 holds [{x'=1}]…, not [a++b]…"),
    ("x>0", "[{x:=1;}*]x>0", "dW", 1, "position 1 holds [{x := 1;}*]…, not [x'=f&Q]…"),
    ("[{x:=1;}*]x>0", "x>0", "testb", -1, "position -1 holds [{x := 1;}*]…, not [?Q]…"),
]


@pytest.mark.parametrize("ante,succ,rule,pos,text", _CASES)
def test_a_refusal_reads_as_the_eager_message(ante, succ, rule, pos, text):
    e = _refusal(ante, succ, rule, pos)
    assert type(e) is RuleError
    assert str(e) == text
    assert f"{e}" == "%s" % e == text
    assert repr(e) == f"RuleError({text!r})"
    assert str(e.args[0]) == text
    copy = pickle.loads(pickle.dumps(e))
    assert type(copy) is RuleError and str(copy) == text and copy.args == (text,)


def test_every_refusal_of_every_rule_reads_the_same_every_way():
    # every rule at every position of sequents of several shapes: whatever the message, it is
    # one text, with no template left in it
    shapes = ["x>0", "[{x'=1}]x>0", "[{x:=1;}*]x>0", "[x:=1;]x>0", "\\forall x x>0", "x>0 & y>0"]
    seen = 0
    for a in shapes:
        for s in shapes:
            start = Provable.start(Sequent((F(a),), (F(s),)))
            for rule in RULES:
                for pos in (1, -1, 2):
                    try:
                        start.apply(0, rule, pos)
                    except RuleError as e:
                        text = str(e)
                        assert "{}" not in text
                        assert repr(e) == f"{type(e).__name__}({text!r})"
                        if type(e) is RuleError:    # (ArithmeticNotProved carries more)
                            assert str(pickle.loads(pickle.dumps(e))) == text
                        seen += 1
                    except Exception:
                        pass
    assert seen > 500
