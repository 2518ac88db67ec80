"""The kernel's ``weaken`` rule (a goal down to a sub-sequent in one step) and its users.

What it must accept (any sub-sequent, in the goal's order), what it must refuse (anything
that is not a sub-sequent given by valid positions), that it never proves a false goal, that
it is exactly a chain of ``hide`` steps, and that ``lemma``'s weakening uses it once.
"""
from __future__ import annotations

import random

import pytest

from dl.kernel import Provable, RuleError, Sequent, replay
from dl.parse import parse_formula
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import _hide_all_but, flatten, lemma


def F(s: str):
    return parse_formula(s)


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(map(F, ante)), tuple(map(F, succ)))


def weaken(goal: Sequent, keep_ante, keep_succ) -> Sequent:
    (premise,) = Provable.start(goal).apply(0, "weaken", keep_ante, keep_succ).subgoals
    return premise


GOAL = S(["a>0", "b>0", "c>0", "d>0"], ["p>0", "q>0", "r>0"])


# ───────────────────────────── accepted ─────────────────────────────

@pytest.mark.parametrize("keep_ante,keep_succ,ante,succ", [
    ((-1, -3), (2,), ["a>0", "c>0"], ["q>0"]),
    ((-3, -1), (3, 1), ["a>0", "c>0"], ["p>0", "r>0"]),      # listed in any order, kept in the goal's
    ((), (), [], []),                                        # the empty sequent (never provable)
    ((-4, -3, -2, -1), (1, 2, 3), ["a>0", "b>0", "c>0", "d>0"], ["p>0", "q>0", "r>0"]),
    ((-4,), (), ["d>0"], []),
])
def test_weaken_keeps_exactly_the_listed_formulas_in_order(keep_ante, keep_succ, ante, succ):
    assert weaken(GOAL, keep_ante, keep_succ) == S(ante, succ)


def test_weaken_keeps_one_of_two_equal_formulas_by_position():
    goal = S(["x>0", "y>0", "x>0"], ["z>0"])
    assert weaken(goal, (-3,), (1,)) == S(["x>0"], ["z>0"])
    assert weaken(goal, (-1, -3), (1,)) == S(["x>0", "x>0"], ["z>0"])


def test_weaken_is_a_chain_of_hides():
    # on random sequents and random kept sets, one weaken gives the premise that hiding every
    # other formula (succedent, then antecedent, from the last position down) gives
    rng = random.Random(14)
    atoms = [F(f"x{i}>{j}") for i in range(4) for j in range(3)]
    for _ in range(200):
        goal = Sequent(tuple(rng.choice(atoms) for _ in range(rng.randrange(6))),
                       tuple(rng.choice(atoms) for _ in range(rng.randrange(4))))
        ka = tuple(-(i + 1) for i in range(len(goal.ante)) if rng.random() < 0.5)
        ks = tuple(i + 1 for i in range(len(goal.succ)) if rng.random() < 0.5)
        p = Provable.start(goal)
        for i in range(len(goal.succ), 0, -1):
            if i not in ks:
                p = p.apply(0, "hide", i)
        for i in range(len(goal.ante), 0, -1):
            if -i not in ka:
                p = p.apply(0, "hide", -i)
        assert weaken(goal, tuple(rng.sample(ka, len(ka))), ks) == p.subgoals[0]


def test_weaken_replays_and_its_premise_keeps_no_name_it_does_not_have():
    p = Provable.start(GOAL).apply(0, "weaken", (-2,), (1,))
    again = replay(GOAL, p.steps)
    assert again.subgoals == p.subgoals == (S(["b>0"], ["p>0"]),)
    assert p.subgoals[0].names() == frozenset({"b", "p"})


# ───────────────────────────── refused ─────────────────────────────

@pytest.mark.parametrize("keep_ante,keep_succ", [
    ((-5,), ()),              # no fifth antecedent formula
    ((), (4,)),               # no fourth succedent formula
    ((1,), ()),               # a succedent position among the antecedent's
    ((), (-1,)),              # an antecedent position among the succedent's
    ((0,), ()),               # no position 0
    ((), (0,)),
    ((-1, -1), ()),           # listed twice
    ((), (2, 2)),
    ([-1], ()),               # a list could change after the step is recorded
    ((), [1]),
    ((-1,), None),
    ((True,), ()),            # bool is not a position (True == 1)
    ((), (True,)),
    ((-1.0,), ()),
    (("-1",), ()),
    (-1, ()),
])
def test_weaken_refuses_what_is_not_a_sub_sequent(keep_ante, keep_succ):
    start = Provable.start(GOAL)
    with pytest.raises(RuleError):
        start.apply(0, "weaken", keep_ante, keep_succ)
    assert start.subgoals == (GOAL,)          # nothing changed


def test_weaken_refuses_missing_arguments():
    with pytest.raises(RuleError):
        Provable.start(GOAL).apply(0, "weaken", (-1,))


# ───────────────────────────── false goals stay unproved ─────────────────────────────

def test_weaken_cannot_move_a_formula_to_the_other_side():
    # ⊢ x>0 is not valid; "keeping" succedent position 1 as an antecedent formula would give
    # x>0 ⊢ x>0, which closes
    goal = S([], ["x>0"])
    for args in [((1,), (1,)), ((-1,), (1,)), ((1,), ())]:
        with pytest.raises(RuleError):
            Provable.start(goal).apply(0, "weaken", *args)


def test_weakened_false_goals_are_not_proved():
    # every sub-sequent of an invalid sequent is invalid: z3 must not close any of them
    goal = S(["x>0", "y>x"], ["y<0", "x<0"])
    for ka in [(), (-1,), (-2,), (-1, -2)]:
        for ks in [(), (1,), (2,), (1, 2)]:
            p = Provable.start(goal).apply(0, "weaken", ka, ks)
            with pytest.raises(RuleError):
                p.apply(0, "qe", 5.0)
            with pytest.raises(RuleError):
                p.apply(0, "close", -1, 1)


def test_weaken_then_close_only_when_the_kept_formulas_close():
    goal = S(["x>0", "y>0"], ["y>0", "z>0"])
    p = Provable.start(goal).apply(0, "weaken", (-2,), (1,)).apply(0, "close", -1, 1)
    assert p.proved
    with pytest.raises(RuleError):        # y>0 dropped from the antecedent: nothing to close
        Provable.start(goal).apply(0, "weaken", (-1,), (1,)).apply(0, "close", -1, 1)


# ───────────────────────────── lemma's weakening ─────────────────────────────

def test_hide_all_but_is_one_weaken_step():
    s = ProofSession(F("a>0 & b>0 & c>0 & d>0 -> a+b>0"))
    g = flatten(s, 0)
    before = len(s.provable.steps)
    g = _hide_all_but(s, g, [F("a>0"), F("b>0")], [F("a+b>0")])
    assert [st.rule for st in s.provable.steps[before:]] == ["weaken"]
    assert s.sequent(g) == S(["a>0", "b>0"], ["a+b>0"])
    assert s.qe(g) and s.proved


def test_hide_all_but_takes_no_step_when_nothing_is_dropped():
    s = ProofSession(S(["a>0"], ["a>0"]))
    g = _hide_all_but(s, 0, [F("a>0")], [F("a>0")])
    assert g == 0 and s.provable.steps == ()


def test_lemma_refuses_a_fact_not_in_the_context():
    s = ProofSession(S(["a>0"], ["a+1>0"]))
    with pytest.raises(TacticFailed):
        lemma(s, 0, "a+1>0", "from b", using=["b>0"])


def test_lemma_from_too_few_facts_stays_open():
    # the weakening keeps only b>0, from which a+1>0 does not follow: the lemma stays open
    s = ProofSession(S(["a>0", "b>0"], ["a+1>0"]))
    lemma(s, 0, "a+1>0", "from b", using=["b>0"])
    assert not s.proved
    assert any(o.status != "proved" for o in s.obligations)


def test_hide_all_but_matches_equal_formulas_that_are_other_objects():
    # the facts are parsed again (other objects, equal trees): matched as == matches, every
    # copy kept, in place; a second lemma in the same session matches the same way
    s = ProofSession(S(["a>0", "b>0", "a>0", "c>0"], ["a+b>0", "c>0"]))
    a, b = parse_formula("a>0"), parse_formula("b>0")
    assert a is not s.sequent(0).ante[0] and a == s.sequent(0).ante[0]
    g = _hide_all_but(s, 0, [a, b], [parse_formula("a+b>0")])
    assert s.sequent(g) == S(["a>0", "b>0", "a>0"], ["a+b>0"])
    g = _hide_all_but(s, g, [parse_formula("a>0")], [parse_formula("a+b>0")])
    assert s.sequent(g) == S(["a>0", "a>0"], ["a+b>0"])
    with pytest.raises(TacticFailed):
        _hide_all_but(s, g, [parse_formula("b>0")], [])
    assert _hide_all_but(s, g, [parse_formula("b>0"), a], [], strict=False) != g
