"""The kernel's fast paths refuse what the full checks refuse and compute what they compute.

A sequent checks its formulas' types in one C-level pass and walks them with the full check
only on a miss; name sets are read from the nodes' memo; ``assignb_eq`` renames only the
formulas whose memoised name set holds the variable.  Each must agree with the plain
computation, and every formula from outside must still be checked.
"""
from __future__ import annotations

from dataclasses import dataclass

import pytest

from dl.kernel import Provable, RuleError, Sequent
from dl.kernel.proof import _all_vars_each, _mentioning
from dl.parse import parse_formula
from dl.semantics import all_vars, fresh_name, rename
from dl.syntax import And, Cmp, Number, Var


@dataclass(frozen=True, slots=True, eq=False)
class ForeignAnd(And):
    """A formula class from outside dl.syntax (it could redefine equality)."""


BAD = [Var("x"), Number(1), "x > 0", None, ForeignAnd(Cmp(">", Var("x"), Number(0)), Cmp(">", Var("y"), Number(0)))]


@pytest.mark.parametrize("bad", BAD, ids=lambda b: type(b).__name__)
def test_a_sequent_refuses_what_is_no_dl_formula_wherever_it_enters(bad):
    good = parse_formula("x > 0")
    s = Sequent((good,), (good,))
    for make in (lambda: Sequent((bad,), ()), lambda: Sequent((), (bad,)),
                 lambda: Sequent((good,) * 50 + (bad,), (good,)),
                 lambda: s.add_ante(bad), lambda: s.add_succ(bad),
                 lambda: s.replace(1, bad), lambda: s.replace(-1, bad)):
        with pytest.raises(TypeError):
            make()


def test_rules_still_refuse_a_foreign_formula_as_argument():
    p = Provable.start(parse_formula("x > 0 -> [{x := x + 1;}*] x > 0"))
    p = p.apply(0, "implyR", 1)
    with pytest.raises((RuleError, TypeError)):
        p.apply(0, "loop", 1, BAD[-1])
    with pytest.raises((RuleError, TypeError)):
        p.apply(0, "cut", BAD[0])


FORMULAS = [parse_formula(t) for t in (
    "x > 0", "[x := x + 1;] x > y", "\\forall z (z > x_0)", "x_0 = x_1 + 1", "true",
    "[{x' = v, v' = a & v >= 0}] x >= x_2", "y = 2")]


def test_name_sets_are_those_of_all_vars_new_formulas_included():
    fresh = [parse_formula("x_7 + q > 0"), parse_formula("[x := q;] x = x_3")]
    fs = tuple(FORMULAS + fresh)
    assert _all_vars_each(fs) == [all_vars(f) for f in fs]
    s = Sequent(fs[:4], fs[4:])
    want = frozenset().union(*(all_vars(f) for f in fs))
    assert s.names() == want
    for x in ("x", "x_0", "y", "q", "nobody"):
        assert _mentioning(fs, x) == [i for i, f in enumerate(fs) if x in all_vars(f)]


def _assignb_eq_reference(goal: Sequent, pos: int) -> Sequent:
    """The rule as written before the fast paths: rename every formula but the one at pos."""
    f = goal.at(pos)
    x, theta = f.program.name, f.program.term
    names = set()
    for g in (*goal.ante, *goal.succ):
        names |= all_vars(g)
    old = fresh_name(x, names | all_vars(theta))
    ren = lambda g: rename(g, x, old) if x in all_vars(g) else g  # noqa: E731
    ante = [g if -(i + 1) == pos else ren(g) for i, g in enumerate(goal.ante)]
    succ = [g if i + 1 == pos else ren(g) for i, g in enumerate(goal.succ)]
    if pos > 0:
        succ[pos - 1] = f.body
    else:
        ante[-pos - 1] = f.body
    return Sequent(tuple(ante) + (Cmp("=", Var(x), ren(theta)),), tuple(succ))


@pytest.mark.parametrize("pos", [1, 2, -1, -3])
def test_assignb_eq_gives_the_premise_of_the_plain_rule(pos):
    box = parse_formula("[x := x + y;] x > x_0")
    ante = (parse_formula("x > 0"), parse_formula("x_0 = x + 1"), parse_formula("y > 0"))
    succ = (parse_formula("x < 5"), parse_formula("z = x"))
    if pos > 0:
        succ = succ[:pos - 1] + (box,) + succ[pos - 1:]
    else:
        ante = ante[:-pos - 1] + (box,) + ante[-pos - 1:]
    goal = Sequent(ante, succ)
    (premise,) = Provable.start(goal).apply(0, "assignb_eq", pos).subgoals
    assert premise == _assignb_eq_reference(goal, pos)
    assert str(premise) == str(_assignb_eq_reference(goal, pos))


def test_fresh_name_counts_from_zero_as_before():
    taken = frozenset({"x"} | {f"x_{i}" for i in range(300)} - {"x_123"})
    assert fresh_name("x", taken) == "x_123"
    assert fresh_name("x", ["x", "x_0"]) == "x_1"
    assert fresh_name("x", iter(["y"])) == "x"
    assert fresh_name("x_4", {"x"}) == "x_0"


def _recomputed(seq: Sequent) -> frozenset[str]:
    return frozenset().union(*(all_vars(f) for f in (*seq.ante, *seq.succ)))


@pytest.mark.parametrize("text, pos_of_box", [
    ("[x := x + 1;] x > 0", 1),          # x renamed in the context
    ("[x := y + 1;] x > 0", 1),          # θ does not mention x
    ("[z := 3;] z > 0", 1),              # nothing mentions z: no old name appears
    ("[z := z;] z > 0", 1),              # only θ mentions z
])
def test_assignb_eq_names_ahead_are_the_premises_names(text, pos_of_box):
    contexts = [(), (parse_formula("x > 0"),), (parse_formula("x_0 = x"), parse_formula("q > x"))]
    for ante in contexts:
        goal = Sequent(ante, (parse_formula(text), parse_formula("x < 7")))
        (premise,) = Provable.start(goal).apply(0, "assignb_eq", pos_of_box).subgoals
        assert premise._ia is not None and premise._is is not None    # derived, not recomputed
        assert premise.names() == _recomputed(premise)


def test_names_along_a_long_loop_proof_are_exact():
    from bench.speed import loop_formula
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession
    s = ProofSession(loop_formula(30))
    seen = []
    original = Provable.apply

    def spy(self, goal, rule, *args):
        out = original(self, goal, rule, *args)
        seen.extend(out.subgoals)
        return out

    Provable.apply = spy
    try:
        auto(s)
    finally:
        Provable.apply = original
    assert s.proved
    assert len(seen) > 60
    recorded = 0
    for seq in seen:
        assert seq.names() == _recomputed(seq)
        assert fresh_name("x", seq.names()) == fresh_name("x", _recomputed(seq))
        for stem, i in (seq._free or {}).items():      # a lower bound: every index below is taken
            recorded += 1
            taken = _recomputed(seq)
            assert all(f"{stem}_{j}" in taken for j in range(i))
    assert recorded > 30


def test_assignb_eq_picks_the_name_plain_counting_picks(monkeypatch):
    from bench.speed import loop_formula
    from dl.kernel import programs
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession

    def premises() -> list[str]:
        s = ProofSession(loop_formula(40))
        auto(s)
        assert s.proved
        return [" | ".join(map(str, r.premises)) for r in s.rule_log]

    fast = premises()
    plain = programs._fresh

    def counting(goal, x):
        object.__setattr__(goal, "_free", None)           # forget the record: count
        return plain(goal, x)

    monkeypatch.setattr(programs, "_fresh", counting)
    assert premises() == fast
    assert any("x_38" in p for p in fast)   # one old value per assignment but the last
