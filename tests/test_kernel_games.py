"""The hybrid-game rules (dl.kernel.games) and the refusal of every dL-only rule on games.

Three kinds of evidence:
* accepted and refused cases of every game rule, and the refusal by each dL-only rule
  (Gödel, K/[]∧, V, V→, Barcan, M[] and loop with context, every ODE rule) of a formula
  with a dual ``{a}^@``;
* false game formulas — each one a dL theorem when ``^@`` is read as nothing — that the
  exhaustive bounded search of tests/test_kernel_rules.py over *all* kernel rules cannot
  prove;
* a finite model of dGL (variables over {0, 1, 2}, winning regions as sets of states,
  repetition as a least fixpoint): every equivalence the game rules use holds in it on
  random small games, every scheme the kernel refuses for games fails in it on some game,
  and the kernel's own premises are checked against it.
"""
from __future__ import annotations

import itertools
import random

import pytest

from conftest import sharing_answers
from dl.kernel import Provable, RuleError, Sequent
from dl.parse import parse_formula, parse_program
from dl.semantics import bound_vars, free_vars, must_bound_vars, mentions_dual, substitute
from dl.syntax import (
    And, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Dual, Equiv, Exists, FalseF,
    Forall, Formula, Imply, Loop, Minus, Not, Number, Or, Plus, TrueF, Var,
)
from dl.syntax import Test as TestProgram     # (named so that pytest does not collect it)


def F(s):
    return parse_formula(s) if isinstance(s, str) else s


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(F(a) for a in ante), tuple(F(s) for s in succ))


# ───────────────────────────── accepted and refused cases ─────────────────────────────
# (rule, goal, args, expected premises) — read by tests/test_kernel_rules.py's check that
# every rule of RULES has both

GAME_ACCEPT = [
    ("dualb", S([], ["[{x:=1;}^@]x>0"]), (1,), (S([], ["<x:=1;>x>0"]),)),
    ("dualb", S(["[{x:=1;}^@]x>0"], []), (-1,), (S(["<x:=1;>x>0"], []),)),
    ("duald", S([], ["<{x:=1;}^@>x>0"]), (1,), (S([], ["[x:=1;]x>0"]),)),
    ("box_dual", S([], ["[{x:=1;}^@]x>0"]), (1,), (S([], ["!<{x:=1;}^@>!x>0"]),)),
    ("assignd", S([], ["<x:=y+1;>x>0"]), (1,), (S([], ["y+1>0"]),)),
    ("randomd", S(["<x:=*;>x>0"], []), (-1,), (S(["\\exists x x>0"], []),)),
    ("testd", S([], ["<?y>0;>x>0"]), (1,), (S([], ["y>0 & x>0"]),)),
    ("composed", S([], ["<x:=1;y:=2;>x<y"]), (1,), (S([], ["<x:=1;><y:=2;>x<y"]),)),
    ("choiced", S([], ["<x:=1; ++ x:=2;>x>1"]), (1,), (S([], ["<x:=1;>x>1 | <x:=2;>x>1"]),)),
    ("loop_unfold", S([], ["[{x:=x+1;}*]x>0"]), (1,),
     (S([], ["x>0 & [x:=x+1;][{x:=x+1;}*]x>0"]),)),
    ("loop_unfold", S([], ["<{x:=x+1;}*>x>0"]), (1,),
     (S([], ["x>0 | <x:=x+1;><{x:=x+1;}*>x>0"]),)),
    ("game_loop", S(["x>=0", "a>0"], ["[{{x:=x+a;}^@}*]x>=0"]), (1, F("x>=0 & a>0")),
     (S(["x>=0", "a>0"], ["x>=0 & a>0"]), S(["x>=0 & a>0"], ["[{x:=x+a;}^@](x>=0 & a>0)"]),
      S(["x>=0 & a>0"], ["x>=0"]))),
    ("game_converge", S(["x>=0"], ["<{x:=x-1;}*>x<=0"]), (1, "v", F("v>=x & x>=0")),
     (S(["x>=0"], ["\\exists v (v>=x & x>=0)"]),
      S(["v>0 & (v>=x & x>=0)"], ["<x:=x-1;>(v-1>=x & x>=0)"]),
      S(["v<=0 & (v>=x & x>=0)"], ["x<=0"]))),
    ("game_monotone", S(["a>0"], ["[{x:=a;}^@]x>=0"]), (1, F("x>0")),
     (S(["a>0"], ["[{x:=a;}^@]x>0"]), S(["x>0"], ["x>=0"]))),
    ("diamond_or", S([], ["<x:=0; ++ x:=1;>(x=0 | x=2)"]), (1,),
     (S([], ["<x:=0; ++ x:=1;>x=0 | <x:=0; ++ x:=1;>x=2"]),)),
    ("diamond_or", S(["<x:=1;>(x=0 | x=2)"], []), (-1,), (S(["<x:=1;>x=0 | <x:=1;>x=2"], []),)),
    ("game_monotone", S(["a>0"], ["<{x:=a;}^@>x>=0"]), (1, F("x>0")),
     (S(["a>0"], ["<{x:=a;}^@>x>0"]), S(["x>0"], ["x>=0"]))),
]

GAME_REFUSE = [
    ("dualb", S([], ["<{x:=1;}^@>x>0"]), (1,)),                     # a diamond
    ("dualb", S([], ["[x:=1;]x>0"]), (1,)),                          # no dual
    ("duald", S([], ["[{x:=1;}^@]x>0"]), (1,)),
    ("box_dual", S([], ["<x:=1;>x>0"]), (1,)),
    ("assignd", S([], ["<x:=y;>\\forall y x>y"]), (1,)),             # y would be captured
    ("assignd", S([], ["[x:=1;]x>0"]), (1,)),
    ("assignd", S([], ["<x:=y;><{y'=1}>x>y"]), (1,)),            # y captured by the ODE
    ("randomd", S([], ["[x:=*;]x>0"]), (1,)),
    ("testd", S([], ["[?y>0;]x>0"]), (1,)),
    ("composed", S([], ["[x:=1;y:=2;]x<y"]), (1,)),
    ("choiced", S([], ["[x:=1; ++ x:=2;]x>1"]), (1,)),
    ("loop_unfold", S([], ["[x:=x+1;]x>0"]), (1,)),
    ("game_loop", S([], ["<{x:=x+1;}*>x>0"]), (1, F("x>0"))),        # Angel's goal
    ("game_loop", S(["[{x:=x+1;}*]x>0"], []), (-1, F("x>0"))),
    ("game_loop", S([], ["[{x:=x+1;}*]x>0"]), (1, Var("x"))),         # not a formula
    ("game_converge", S([], ["<{x:=x-1;}*>x<=0"]), (1, "x", F("x>=0"))),   # v in the game
    ("game_converge", S([], ["<{x:=x-1;}*>v<=0"]), (1, "v", F("v>=x"))),   # v free in P
    ("game_converge", S([], ["[{x:=x-1;}*]x<=0"]), (1, "v", F("v>=x"))),   # a box
    ("game_converge", S(["<{x:=x-1;}*>x<=0"], []), (-1, "v", F("v>=x"))),
    ("game_converge", S([], ["<{x:=x-1;}*>x<=0"]), (1, "v", Var("v"))),
    ("game_monotone", S([], ["x>0"]), (1, F("x>0"))),
    ("diamond_or", S([], ["<{x:=0; ++ x:=1;}^@>(x=0 | x=1)"]), (1,)),   # a game
    ("diamond_or", S([], ["<x:=1;>(x=0 & x=1)"]), (1,)),
    ("game_monotone", S(["[x:=1;]x>0"], []), (-1, F("x>0"))),
]


def _premises(goal, rule, *args):
    return Provable.start(goal).apply(0, rule, *args).subgoals


@pytest.mark.parametrize("rule,goal,args,expected", GAME_ACCEPT,
                         ids=[f"{r}-{i}" for i, (r, *_) in enumerate(GAME_ACCEPT)])
def test_game_rule_accepts(rule, goal, args, expected):
    assert _premises(goal, rule, *args) == expected


@pytest.mark.parametrize("rule,goal,args", GAME_REFUSE,
                         ids=[f"{r}-{i}" for i, (r, *_) in enumerate(GAME_REFUSE)])
def test_game_rule_refuses(rule, goal, args):
    with pytest.raises(RuleError):
        Provable.start(goal).apply(0, rule, *args)


# ───────────────────────────── dL-only rules refuse games ─────────────────────────────

DL_ONLY_ON_GAMES = [
    ("godel", S([], ["[{?false;}^@]true"]), (1,)),
    ("godel", S([], ["[x:=1;][{?false;}^@]true"]), (1,)),            # a game in the postcondition
    ("box_and", S([], ["[{x:=0; ++ x:=1;}^@](x=0 & x=1)"]), (1,)),
    ("diamond_or", S([], ["<{x:=0; ++ x:=1;}^@>(x=0 | x=1)"]), (1,)),
    ("vacuous", S([], ["[{?false;}^@]y=0"]), (1,)),
    ("box_implies_constant", S([], ["[{?false;}^@](false -> x=0)"]), (1,)),
    ("box_forall", S([], ["[{x:=0; ++ x:=1;}^@]\\forall y y=y"]), (1,)),
    ("monotone", S([], ["[{x:=1;}^@]x>0"]), (1, F("x=1"))),
    ("loop", S([], ["[{{?false;}^@}*]true"]), (1, F("true"))),
    ("loop", S([], ["[{x:=x+1;}*][{?false;}^@]true"]), (1, F("true"))),
    ("dW", S([], ["[{x'=1}][{?false;}^@]true"]), (1,)),
    ("dI", S([], ["[{x'=1}]<{?x>0;}^@>true"]), (1,)),
    ("dC", S([], ["[{x'=1}][{?false;}^@]true"]), (1, F("x>0"))),
    ("dG", S([], ["[{x'=1}][{?false;}^@]true"]), (1, "y", parse_formula("y=0").left,
                                                    parse_formula("y=0").left)),
    ("dropODE", S([], ["[{x'=1, z'=1}][{?false;}^@]true"]), (1, ("z",))),
    ("dbx", S([], ["[{x'=1 & [{?false;}^@]true}]x>0"]), (1, parse_formula("x=1").right)),
    ("barrier", S([], ["[{x'=1 & [{?false;}^@]true}]x>=0"]), (1,)),
    ("dRI", S([], ["[{x'=0 & [{?false;}^@]true}]x=0"]), (1, ())),
    ("dbx_rational", S([], ["[{x'=1 & [{?false;}^@]true}]x>0"]),
     (1, parse_formula("x=1").right, parse_formula("x=1").right)),
    ("real_induction", S([], ["[{x'=1 & [{?false;}^@]true}]x>=0"]), (1, (1,))),
    ("diamond_refine", S([], ["<{x'=1}>[{?false;}^@]true"]), (1, F("true"))),
    ("diamond_ghost", S([], ["<{x'=1, z'=1}>[{?false;}^@]true"]), (1, ("z",))),
]


@pytest.mark.parametrize("rule,goal,args", DL_ONLY_ON_GAMES,
                         ids=[f"{r}-{i}" for i, (r, *_) in enumerate(DL_ONLY_ON_GAMES)])
def test_dl_only_rule_refuses_games(rule, goal, args):
    with pytest.raises(RuleError) as info:
        Provable.start(goal).apply(0, rule, *args)
    assert "hybrid games" in str(info.value) or "dual" in str(info.value)


def test_dl_only_rules_still_apply_to_systems():
    # the same shapes without a dual are accepted as before
    assert _premises(S([], ["[?false;]true"]), "godel", 1) == (S([], ["true"]),)
    assert len(_premises(S([], ["[x:=0; ++ x:=1;](x=0 | x=1)"]), "monotone", 1, F("true"))) == 2


def test_a_game_formula_is_left_out_of_a_constant_context():
    goal = S(["[{y:=1;}^@]y>0", "a>0"], ["[{x'=a}]x>=0"])
    (premise,) = _premises(goal, "dW", 1)
    assert premise == S(["a>0", "true"], ["x>=0"])


def test_static_semantics_of_the_dual():
    a = parse_program("{x:=1; y:=z;}^@")
    assert isinstance(a, Dual)
    assert bound_vars(a) == {"x", "y"} and must_bound_vars(a) == {"x", "y"}
    assert free_vars(a) == {"z"}
    assert free_vars(F("[{x:=1;}^@]x>w")) == {"w"}          # MBV(a^d) = MBV(a)
    assert mentions_dual(F("[?[{x:=1;}^@]x>0;]true"))        # inside a test too
    assert not mentions_dual(F("[x:=1;]x>0"))
    # substitution is refused where the dual binds the replaced variable
    with pytest.raises(ValueError):
        substitute(F("[{x:=1;}^@]x>y"), {"y": Var("x")})


def test_reader_and_printer_round_trip():
    for text in ["[{x:=1;}^@]x=1", "<{x:=1; ++ x:=2;}^@; y:=3;>x>0",
                 "[{x:=1; -- x:=2; -- x:=3;}]x>0", "[{{x:=x+1;}*^@ ; ?x>0;}^@*]x>0",
                 "[{{v:=1;}^@ {v'=1}}*]v>0"]:
        f = F(text)
        assert F(str(f)) == f
    # Demon's choice is KeYmaera X's abbreviation
    assert F("[{x:=1; -- x:=2;}]x>0") == F("[{{x:=1;}^@ ++ {x:=2;}^@}^@]x>0")
    with pytest.raises(Exception) as info:
        F("[{x:=1; ++ x:=2; -- x:=3;}]x>0")
    assert "mixed" in str(info.value)


# ───────────────────────────── false goals: no rule sequence proves them ─────────────────────────────
# Each is a theorem of dL when ^@ is read as nothing, and false as a game.

FALSE_GAMES = [
    ("[{?false;}^@]true", 3),                                 # G would prove it
    ("[{x:=0; ++ x:=1;}^@]x=0 & [{x:=0; ++ x:=1;}^@]x=1 -> [{x:=0; ++ x:=1;}^@](x=0 & x=1)", 4),
    ("x=0 -> [{?false;}^@]x=0", 3),                           # V would prove it
    ("<{x:=0; ++ x:=1;}^@>(x=0 | x=1) -> <{x:=0; ++ x:=1;}^@>x=0 | <{x:=0; ++ x:=1;}^@>x=1",
     4),                                                      # <>∨ read in the antecedent
    ("[{?x>0;}^@]x>0", 3),                                    # Demon must pass the test
    ("[{x:=0; ++ x:=1;}{?x=0;}^@]true", 4),                   # Angel picks x=1, Demon fails
    ("[{{?false;}^@}*]true", 4),                              # Angel repeats once
    ("x=0 -> [{x:=x+1; {?x<2;}^@}*]true", 4),                 # Angel repeats twice
    ("x=0 -> [{{?x=0;}^@ x:=x+1;}*]true", 4),                 # Angel repeats twice
]
# false read as games and as systems alike, so also beyond the game rules' reach
FALSE_EITHER_WAY = [
    ("x=0 -> [{{x:=x+1;}^@}*]x=0", 4),
    ("<{x:=x-1;}*>false", 4),
]


@pytest.mark.parametrize("claim,depth", FALSE_GAMES + FALSE_EITHER_WAY)
@pytest.mark.xdist_group("kernel-rule-search")
def test_false_game_not_provable_by_short_rule_sequences(claim, depth):
    from test_kernel_rules import _min_steps
    assert not _holds(F(claim)), "the claim must be false in the finite model too"
    with sharing_answers():
        assert _min_steps(S([], [claim]), depth) is None


@pytest.mark.xdist_group("kernel-rule-search")
def test_search_proves_true_games():
    from test_kernel_rules import _min_steps
    with sharing_answers():
        assert _min_steps(S([], ["[{x:=1;}^@]x=1"]), 3) is not None


# ───────────────────────────── a finite model of dGL ─────────────────────────────
# States give x, y values in D = {0, 1, 2}; a formula denotes a set of states; Angel's
# winning region ς_a(X) and Demon's δ_a(X) = ∁ς_a(∁X), repetition a least fixpoint.

D = (0, 1, 2)
NAMES = ("x", "y")
STATES = [dict(zip(NAMES, v)) for v in itertools.product(D, repeat=len(NAMES))]
KEYS = [tuple(s[n] for n in NAMES) for s in STATES]
ALL = frozenset(KEYS)


def _key(s):
    return tuple(s[n] for n in NAMES)


def _term(t, s):
    if isinstance(t, Number):
        return int(t.value)
    if isinstance(t, Var):
        return s[t.name]
    if isinstance(t, Plus):                          # arithmetic modulo 3 keeps states in D
        return (_term(t.left, s) + _term(t.right, s)) % 3
    if isinstance(t, Minus):
        return (_term(t.left, s) - _term(t.right, s)) % 3
    raise NotImplementedError(t)


def _sat(f: Formula) -> frozenset:
    return frozenset(_key(s) for s in STATES if _at(f, s))


def _at(f, s) -> bool:
    match f:
        case TrueF():
            return True
        case FalseF():
            return False
        case Cmp(op, l, r):
            a, b = _term(l, s), _term(r, s)
            return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[op]
        case Not(p):
            return not _at(p, s)
        case And(p, q):
            return _at(p, s) and _at(q, s)
        case Or(p, q):
            return _at(p, s) or _at(q, s)
        case Imply(p, q):
            return not _at(p, s) or _at(q, s)
        case Equiv(p, q):
            return _at(p, s) == _at(q, s)
        case Forall((x,), p):
            return all(_at(p, {**s, x: d}) for d in D)
        case Exists((x,), p):
            return any(_at(p, {**s, x: d}) for d in D)
        case Diamond(a, p):
            return _key(s) in _angel(a, _sat(p))
        case Box(a, p):
            return _key(s) in ALL - _angel(a, ALL - _sat(p))
    raise NotImplementedError(f)


def _angel(a, goal: frozenset) -> frozenset:
    """ς_a(goal): the states from which Angel has a winning strategy into ``goal``."""
    match a:
        case Assign(x, t):
            return frozenset(_key(s) for s in STATES if _key({**s, x: _term(t, s) % 3}) in goal)
        case AssignAny(x):
            return frozenset(_key(s) for s in STATES if any(_key({**s, x: d}) in goal for d in D))
        case TestProgram(q):
            return _sat(q) & goal
        case Compose(p, q):
            return _angel(p, _angel(q, goal))
        case Choice(p, q):
            return _angel(p, goal) | _angel(q, goal)
        case Dual(p):
            return ALL - _angel(p, ALL - goal)
        case Loop(p):
            z = frozenset()
            while True:                              # the least fixpoint of Z ↦ goal ∪ ς_p(Z)
                nxt = goal | _angel(p, z)
                if nxt == z:
                    return z
                z = nxt
    raise NotImplementedError(a)


def _holds(f) -> bool:
    return _sat(f) == ALL


def _random_game(rng: random.Random, depth: int):
    atoms = [Assign("x", Number(rng.choice(D))), Assign("y", Var("x")),
             Assign("x", Number(rng.choice(D))), AssignAny("y"),
             TestProgram(Cmp(rng.choice(["=", "<", ">="]), Var(rng.choice(NAMES)), Number(rng.choice(D))))]
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(atoms)
    kind = rng.choice(["compose", "choice", "dual", "dual", "loop"])
    if kind == "compose":
        return Compose(_random_game(rng, depth - 1), _random_game(rng, depth - 1))
    if kind == "choice":
        return Choice(_random_game(rng, depth - 1), _random_game(rng, depth - 1))
    if kind == "dual":
        return Dual(_random_game(rng, depth - 1))
    return Loop(_random_game(rng, depth - 1))


def _random_post(rng: random.Random):
    return Cmp(rng.choice(["=", "<", ">", "!="]), Var(rng.choice(NAMES)),
               rng.choice([Number(rng.choice(D)), Var(rng.choice(NAMES))]))


def test_finite_model_agrees_with_the_dual_and_determinacy():
    rng = random.Random(25)
    for _ in range(300):
        a, p = _random_game(rng, 3), _random_post(rng)
        assert _sat(Box(Dual(a), p)) == _sat(Diamond(a, p))
        assert _sat(Diamond(Dual(a), p)) == _sat(Box(a, p))
        assert _sat(Box(a, p)) == _sat(Not(Diamond(a, Not(p))))


def test_kernel_premises_agree_with_the_finite_model():
    """Every one-premise equivalence rule of the game calculus, applied by the kernel to a
    random game formula, leaves a premise with the same meaning in the finite model."""
    rng = random.Random(7)
    rules = ["dualb", "duald", "box_dual", "diamond", "assignb", "testb", "composeb",
             "choiceb", "randomb", "assignd", "randomd", "testd", "composed", "choiced",
             "loop_unfold"]
    applied = set()
    for _ in range(400):
        a, p = _random_game(rng, 3), _random_post(rng)
        for f in (Box(a, p), Diamond(a, p)):
            for r in rules:
                try:
                    (premise,) = _premises(Sequent((), (f,)), r, 1)
                except RuleError:
                    continue
                applied.add(r)
                assert len(premise.succ) == 1 and not premise.ante
                assert _sat(premise.succ[0]) == _sat(f), (r, str(f))
    assert applied == set(rules)


def test_box_and_on_a_system_with_game_postconditions_agrees_with_the_finite_model():
    """[a](P∧Q) ↔ [a]P ∧ [a]Q and <a>(P∨Q) ↔ <a>P ∨ <a>Q for a system a, whatever P and Q
    are (game formulas here): the kernel applies both, and the premise means the goal."""
    from dl.syntax import Or
    rng = random.Random(11)
    checked = 0
    while checked < 150:
        a = _random_game(rng, 3)
        if mentions_dual(a):
            continue
        p = Box(_random_game(rng, 2), _random_post(rng))
        q = Diamond(_random_game(rng, 2), _random_post(rng))
        for f, rule in ((Box(a, And(p, q)), "box_and"), (Diamond(a, Or(p, q)), "diamond_or")):
            (premise,) = _premises(Sequent((), (f,)), rule, 1)
            assert _sat(premise.succ[0]) == _sat(f), (rule, str(f))
        checked += 1


def test_finite_model_refutes_each_dl_only_scheme_on_games():
    """The schemes the kernel refuses for games are not valid for games: each has a game
    that falsifies it (so a refusal is needed, not merely cautious)."""
    g = parse_program("{x:=0; ++ x:=1;}^@")
    t = parse_program("{?false;}^@")
    # Gödel: true is valid, [?false^d]true is not
    assert not _holds(Box(t, TrueF()))
    # K / box_and
    assert not _holds(Imply(And(Box(g, F("x=0")), Box(g, F("x=1"))), Box(g, F("x=0 & x=1"))))
    # V
    assert not _holds(Imply(F("y=0"), Box(t, F("y=0"))))
    # Barcan ∀y[a]P → [a]∀yP (y not in a): Demon matches each y, not all at once
    a = parse_program("{x:=0; ++ x:=1;}^@")
    post = F("x=y | y=2")
    assert not _holds(Imply(Forall(("y",), Box(a, post)), Box(a, Forall(("y",), post))))
    # the induction axiom I, [a*]P ↔ P ∧ [a*](P → [a]P) (found by a search of random games):
    # Demon's strategy for the repetition need not be the one that wins one more round
    a = parse_program("{y:=x; ++ {y:=*; x:=0;}^@}")
    post = F("y!=0")
    assert not _holds(Equiv(Box(Loop(a), post), And(post, Box(Loop(a), Imply(post, Box(a, post))))))
    # ... while both are valid read as systems (in the finite model too)
    a = parse_program("{y:=x; ++ {y:=*; x:=0;}}")
    assert _holds(Equiv(Box(Loop(a), post), And(post, Box(Loop(a), Imply(post, Box(a, post))))))


def test_false_games_are_false_in_the_finite_model_and_true_read_as_systems():
    def system(f):
        """The dL reading: every dual dropped."""
        match f:
            case Box(a, p) | Diamond(a, p):
                return type(f)(_drop(a), system(p))
            case Not(p):
                return Not(system(p))
            case And(p, q) | Or(p, q) | Imply(p, q) | Equiv(p, q):
                return type(f)(system(p), system(q))
        return f

    def _drop(a):
        match a:
            case Dual(p):
                return _drop(p)
            case Compose(p, q) | Choice(p, q):
                return type(a)(_drop(p), _drop(q))
            case Loop(p):
                return Loop(_drop(p))
        return a

    for claim, _ in FALSE_GAMES:
        f = F(claim)
        assert not _holds(f), claim
        assert _holds(system(f)), claim


def test_kyx_writer_round_trip_of_a_game_archive():
    from dl.parse import parse_archive, write_archive
    text = """ArchiveEntry "a game"
Definitions
  HP ctrl ::= { {a:=1; -- a:=-1;} };
End.
ProgramVariables
  Real x; Real v; Real a;
End.
Problem
  v>=0 -> [{ctrl; {x'=v, v'=a}^@}*]v>=0 | <{{x:=x+1;}^@}*>x>0
End.
End.
"""
    archive = parse_archive(text, "<game>")
    again = parse_archive(write_archive(archive), "<written>")
    e, f = archive.entries[0], again.entries[0]
    assert e.expanded_problem() == f.expanded_problem()
    assert mentions_dual(e.expanded_problem())


def _random_system_free_game(rng: random.Random, depth: int):
    """A random game over x, y without x:=* and arithmetic: from a state with values in D
    it stays in D, so its real semantics there is the finite model's."""
    atoms = [Assign("x", Number(rng.choice(D))), Assign("y", Var("x")), Assign("x", Var("y")),
             TestProgram(Cmp(rng.choice(["=", "<", ">="]), Var(rng.choice(NAMES)),
                             Number(rng.choice(D))))]
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(atoms)
    kind = rng.choice(["compose", "choice", "dual", "dual", "loop"])
    if kind == "compose":
        return Compose(_random_system_free_game(rng, depth - 1), _random_system_free_game(rng, depth - 1))
    if kind == "choice":
        return Choice(_random_system_free_game(rng, depth - 1), _random_system_free_game(rng, depth - 1))
    if kind == "dual":
        return Dual(_random_system_free_game(rng, depth - 1))
    return Loop(_random_system_free_game(rng, depth - 1))


def test_what_auto_proves_of_random_games_holds_in_the_finite_model():
    """Soundness, end to end: every random game formula that auto proves through the kernel
    (over the reals) holds in every state of the finite model, where the two semantics
    agree (values in D, no x:=*, no arithmetic).  Some must be proved, or the check is idle."""
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession
    rng = random.Random(2025)
    in_d = Or(Cmp("=", Var("x"), Number(0)), Or(Cmp("=", Var("x"), Number(1)), Cmp("=", Var("x"), Number(2))))
    y_in_d = Or(Cmp("=", Var("y"), Number(0)), Or(Cmp("=", Var("y"), Number(1)), Cmp("=", Var("y"), Number(2))))
    proved = 0
    with sharing_answers():
        for _ in range(400):
            a = _random_system_free_game(rng, 3)
            post = _random_post(rng)
            body = Box(a, post) if rng.random() < 0.5 else Diamond(a, post)
            claim = Imply(And(in_d, y_in_d), body)
            s = ProofSession(claim)
            auto(s)
            if s.proved:
                proved += 1
                assert _holds(body), str(claim)
    assert proved >= 20, proved          # 45 of the 57 that hold, when this was written
