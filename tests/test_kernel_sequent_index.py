"""The sequent's index (names and classes -> positions) is what a plain recomputation gives.

The kernel derives each premise's index from its goal's by the formulas a rule changes
(``Sequent.replace``, ``add_ante``, ``add_succ``, ``_edited``), and ``assignb_eq`` trusts it
for two side conditions: which formulas mention the assigned variable (all of them are
renamed) and that the old value's name is fresh.  So every index the kernel makes is compared
here with the one computed from the formulas: along whole proofs (a long loop, an ODE cut
chain, the paper's models) and along random edit sequences; and the rules must still refuse
what they refused.
"""
from __future__ import annotations

import random

import pytest

from dl.kernel import Provable, RuleError, Sequent
from dl.kernel.proof import _ATOMS, _index_of
from dl.parse import parse_formula
from dl.semantics import all_vars, fresh_name, rename
from dl.syntax import And, Cmp, Exists, Formula, Not, Var

from tests.test_kernel_fast_paths import ForeignAnd, _assignb_eq_reference


def _plain(fs) -> dict:
    out: dict = {}
    for i, f in enumerate(fs):
        for n in all_vars(f):
            out.setdefault(n, set()).add(i)
    return {n: frozenset(ps) for n, ps in out.items()}


def _plain_classes(fs) -> dict:
    out: dict = {}
    for i, f in enumerate(fs):
        if type(f) not in _ATOMS:
            out.setdefault(type(f), set()).add(i)
    return {k: frozenset(ps) for k, ps in out.items()}


def check_index(seq: Sequent) -> None:
    """Every part of the index the sequent carries, and every answer it gives, is the plain
    recomputation's (an index not yet known is computed, and checked, too)."""
    if seq._ia is not None:
        assert seq._ia.as_dict() == _plain(seq.ante)
    if seq._is is not None:
        assert seq._is.as_dict() == _plain(seq.succ)
    if seq._ta is not None:
        assert seq._ta.as_dict() == _plain_classes(seq.ante)
    taken = frozenset().union(*(all_vars(f) for f in (*seq.ante, *seq.succ)))
    assert seq.names() == taken
    for n in taken | {"nobody", "x_999"}:
        assert seq.has_name(n) == (n in taken)
        assert seq.mentioning(n) == ([i for i, f in enumerate(seq.ante) if n in all_vars(f)],
                                     [i for i, f in enumerate(seq.succ) if n in all_vars(f)])
    for kinds in ((And,), (And, Exists, Not), (Cmp,), (Not, Cmp)):
        assert seq.ante_positions(*kinds) == [i for i, f in enumerate(seq.ante) if type(f) in kinds]
    for stem, i in (seq._free or {}).items():   # a lower bound: every index below is taken
        assert all(f"{stem}_{j}" in taken for j in range(i))


def _spy_subgoals(monkeypatch) -> list[Sequent]:
    seen: list[Sequent] = []
    original = Provable.apply

    def spy(self, goal, rule, *args):
        out = original(self, goal, rule, *args)
        seen.extend(out.subgoals)
        return out

    monkeypatch.setattr(Provable, "apply", spy)
    return seen


def _auto(formula):
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession
    s = ProofSession(formula)
    auto(s)
    return s


def test_the_index_along_a_long_loop_proof(monkeypatch):
    from bench.speed import loop_formula
    seen = _spy_subgoals(monkeypatch)
    s = _auto(loop_formula(40))
    assert s.proved
    derived = [q for q in seen if q._ia is not None]
    assert len(derived) > 60                 # the kernel did derive indexes (not all lazily)
    for q in seen:
        check_index(q)


def test_the_index_along_an_ode_cut_chain(monkeypatch):
    from bench.speed import ode_formula
    seen = _spy_subgoals(monkeypatch)
    s = _auto(ode_formula(6))
    assert s.proved
    for q in seen:
        check_index(q)


@pytest.mark.parametrize("model", ["intermediate.kyx"])
def test_the_index_along_a_paper_model(monkeypatch, model):
    from pathlib import Path

    from dl.verify import verify_file
    seen = _spy_subgoals(monkeypatch)
    verify_file(Path(__file__).parent.parent / "models" / model)
    assert len(seen) > 100
    for q in seen[::7]:
        check_index(q)


# ───────────────────────────── random sequents and edits ─────────────────────────────

ATOMS = ["x > 0", "x_0 = x + 1", "y >= x_1", "z = 2", "x_2 < y", "true", "q() > x"]
COMPOUND = ["x > 0 & y > 0", "!(x_0 = 1)", "\\exists z z > x", "\\forall x_1 x_1 > y",
            "[x := x + 1;] x > x_0", "[{x' = y}] x >= x_3", "x > 0 -> y > 0", "x = 1 | z = 2"]
POOL = [parse_formula(t) for t in ATOMS + COMPOUND]


def _random_edit(rng: random.Random, seq: Sequent) -> Sequent:
    f = lambda: rng.choice(POOL)  # noqa: E731
    kind = rng.randrange(5)
    sides = [p for p in (-1, 1) if (seq.ante if p < 0 else seq.succ)]
    if kind == 0 or not sides:
        return seq.add_ante(*[f() for _ in range(rng.randrange(1, 3))])
    if kind == 1:
        return seq.add_succ(f())
    side = rng.choice(sides)
    n = len(seq.ante if side < 0 else seq.succ)
    pos = side * (rng.randrange(n) + 1)
    if kind == 2:
        return seq.replace(pos, *[f() for _ in range(rng.randrange(3))])   # 0, 1 or 2 formulas
    if kind == 3:
        ante = {i: f() for i in rng.sample(range(len(seq.ante)), min(2, len(seq.ante)))}
        succ = {i: f() for i in rng.sample(range(len(seq.succ)), min(1, len(seq.succ)))}
        return seq._edited(ante, succ, ante_add=(f(),) * rng.randrange(2))
    x = rng.choice(["x", "y", "x_0", "z"])
    return seq._edited({i: rename(seq.ante[i], x, "x_9") for i in seq.mentioning(x)[0]}, {})


@pytest.mark.parametrize("seed", range(12))
def test_the_index_along_random_edits(seed):
    rng = random.Random(seed)
    seq = Sequent(tuple(rng.choice(POOL) for _ in range(rng.randrange(4))), (rng.choice(POOL),))
    seq.has_name("x")                    # the index is known from the start: edits derive it
    seq.ante_positions(And)
    for _ in range(40):
        seq = _random_edit(rng, seq)
        check_index(seq)


def test_an_index_built_late_is_the_plain_one():
    seq = Sequent(tuple(POOL), tuple(POOL[:3]))
    assert seq._ia is None and seq._is is None and seq._ta is None
    check_index(seq)
    assert seq._ia is not None and seq._ta is not None


# ───────────────────────────── what assignb_eq relies on ─────────────────────────────

@pytest.mark.parametrize("seed", range(8))
def test_assignb_eq_on_random_contexts_is_the_plain_rule(seed):
    """Random contexts (names bound by quantifiers, programs and ODEs included), edited so
    the index is derived, not recomputed: the premise is the plain rule's, name for name."""
    rng = random.Random(100 + seed)
    seq = Sequent(tuple(rng.choice(POOL) for _ in range(3)), (rng.choice(POOL),))
    seq.has_name("x")
    for _ in range(rng.randrange(1, 8)):
        seq = _random_edit(rng, seq)
    box = parse_formula(rng.choice(["[x := x + y;] x > x_0", "[x_0 := x_0 * 2;] x_0 > x",
                                    "[z := x;] z = x_1", "[w := 3;] w > 0"]))
    goal = seq.add_succ(box)
    (premise,) = Provable.start(goal).apply(0, "assignb_eq", len(goal.succ)).subgoals
    want = _assignb_eq_reference(goal, len(goal.succ))
    assert premise == want and str(premise) == str(want)
    check_index(premise)


def test_the_old_value_avoids_a_name_only_bound_somewhere():
    """x_0 occurs only as a quantified variable, x_1 only inside a program: both are names of
    the sequent, so the old value of x is x_2 — found by the index, which a lookup trusts."""
    goal = Sequent((parse_formula("\\forall x_0 x_0 > x"),),
                   (parse_formula("[x := x + 1;] x > 0"), parse_formula("[x_1 := 1;] true")))
    goal = goal.add_ante(parse_formula("y > 0"))          # a derived index, not a fresh one
    (premise,) = Provable.start(goal).apply(0, "assignb_eq", 1).subgoals
    assert premise.ante[-1] == parse_formula("x = x_2 + 1")
    assert premise.ante[0] == parse_formula("\\forall x_0 x_0 > x_2")
    check_index(premise)


def test_every_formula_naming_x_is_renamed_wherever_it_is():
    ante = tuple(parse_formula(t) for t in ("y = 1", "x > 0", "z = 2", "[{x' = 1}] x > 0"))
    goal = Sequent(ante, (parse_formula("[x := 5;] x > 0"), parse_formula("x < 9")))
    goal = goal.replace(-3, parse_formula("z = x"))          # index derived through replace
    (premise,) = Provable.start(goal).apply(0, "assignb_eq", 1).subgoals
    for f in (*premise.ante[:-1], *premise.succ[1:]):
        assert "x" not in all_vars(f)
    assert premise == _assignb_eq_reference(goal, 1)


def test_a_long_run_of_assignments_counts_names_as_fresh_name_does(monkeypatch):
    from bench.speed import loop_formula
    seen = _spy_subgoals(monkeypatch)
    assert _auto(loop_formula(25)).proved
    for q in seen:
        assert fresh_name("x", q.names()) == fresh_name(
            "x", frozenset().union(*(all_vars(f) for f in (*q.ante, *q.succ))))


# ───────────────────────────── what the kernel still refuses ─────────────────────────────

BAD = [Var("x"), "x > 0", None, ForeignAnd(parse_formula("x > 0"), parse_formula("y > 0"))]


@pytest.mark.parametrize("bad", BAD, ids=lambda b: type(b).__name__)
def test_the_kernel_constructors_check_what_they_bring(bad):
    good = parse_formula("x > 0")
    s = Sequent((good,) * 5, (good,))
    s.has_name("x")
    for make in (lambda: s._edited({2: bad}, {}), lambda: s._edited({}, {0: bad}),
                 lambda: s._edited(ante_add=(bad,)), lambda: s._edited(succ_add=(bad,)),
                 lambda: s.replace(-2, good, bad), lambda: s.replace(1, bad, good),
                 lambda: s.replace(-5, bad)):
        with pytest.raises(TypeError):
            make()


def test_edits_outside_the_sequent_are_refused():
    s = Sequent((parse_formula("x > 0"),), ())
    with pytest.raises(RuleError):
        s._edited({1: parse_formula("y > 0")}, {})
    with pytest.raises(RuleError):
        s.replace(-2, parse_formula("y > 0"))


@pytest.mark.parametrize("rule, args", [
    ("assignb_eq", (2,)),                 # no box there
    ("assignb_eq", (-1,)),                # not an assignment
    ("ghost", ("x_0", parse_formula("y > 0").left)),     # x_0 is not fresh
    ("dG", (1, "x_0", Var("y"), Var("y"))),              # not an ODE there
])
def test_rules_refuse_as_before_on_a_derived_sequent(rule, args):
    goal = Sequent((parse_formula("x_0 = x"),), (parse_formula("[x := x + 1;] x > 0"),))
    goal = goal.add_ante(parse_formula("y = 1"))          # derived index
    with pytest.raises(RuleError):
        Provable.start(goal).apply(0, rule, *args)


def test_the_index_of_a_removed_formula_is_gone():
    s = Sequent(tuple(parse_formula(t) for t in ("x_5 = 1", "y = 2", "x_5 > 0")), ())
    s.has_name("x")
    t = s.replace(-3).replace(-1)            # the last, then the first (a shift): recomputed
    assert not t.has_name("x_5")
    check_index(t)
    assert _index_of([]).as_dict() == {}


@pytest.mark.parametrize("text", ATOMS + COMPOUND + ["[{x' = x_0, y' = x & x > 0}@invariant(x_0 > 0)] x' > 0",
                                                     "[{x := x + 1; ?x > x_0;}*@invariant(x > 0)] x > 0"])
def test_rename_keeps_the_names_a_recomputation_gives(text):
    for old in ("x", "x_0", "y", "nobody"):
        f = parse_formula(text)
        all_vars(f)                                   # known names: rename derives the result's
        r = rename(f, old, "w_7")
        want = all_vars(parse_formula(str(r)))        # fresh nodes, computed from scratch
        assert r._av == want
        assert all_vars(r) == want


def test_annotation_vars_of_a_long_program_and_as_before():
    """Iterative (a loop body of 3000 assignments passed the recursion limit), and the
    variables of the annotations, exactly."""
    from bench.speed import loop_formula
    from dl.tactics.auto import annotation_vars
    assert annotation_vars(loop_formula(3000)) == {"x"}
    f = parse_formula("[{a := 1; {x' = v & true}@invariant(v >= w)}*@invariant(y > z)] q > 0")
    assert annotation_vars(f) == {"v", "w", "y", "z"}
    assert annotation_vars(parse_formula("[x := 1;] x > 0")) == set()


@pytest.mark.parametrize("seed", range(3))
def test_the_index_along_long_random_edit_runs(seed):
    """Long enough for the index's overlay to be merged into a new base many times."""
    rng = random.Random(1000 + seed)
    seq = Sequent(tuple(rng.choice(POOL) for _ in range(30)), (rng.choice(POOL),))
    seq.has_name("x")
    seq.ante_positions(And)
    merges = 0
    for step in range(600):
        before = seq._ia._base
        f = lambda: rng.choice(POOL)  # noqa: E731
        match rng.randrange(3):      # edits that keep positions: the index is derived throughout
            case 0:
                seq = seq.add_ante(f())
            case 1:
                seq = seq.replace(-(rng.randrange(len(seq.ante)) + 1), f())
            case 2:
                x = rng.choice(["x", "y", "x_0", "z"])
                seq = seq._edited({i: rename(seq.ante[i], x, f"w_{step}")
                                   for i in seq.mentioning(x)[0]}, {})
        assert seq._ia is not None
        merges += seq._ia._base is not before
        if step % 10 == 0:
            check_index(seq)
    check_index(seq)
    assert merges >= 3


@pytest.mark.parametrize("seed", range(4))
def test_memoised_answers_inside_a_walk_are_the_walk_s(seed):
    """mentions_differential and is_first_order use the answers known for subformulas: the
    same as a walk over fresh nodes, whatever was asked before."""
    from dl.semantics import is_first_order, mentions_differential
    rng = random.Random(seed)
    pool = POOL + [parse_formula(t) for t in ("x' >= 0", "(x + y)' = 0", "[{x' = 1}] x' > 0")]
    for _ in range(30):
        parts = [rng.choice(pool) for _ in range(3)]
        for p in parts[: rng.randrange(4)]:
            mentions_differential(p)
            is_first_order(p)
        f = And(parts[0], Not(And(parts[1], parts[2])))
        fresh = parse_formula(str(f))
        assert mentions_differential(f) == mentions_differential(fresh)
        assert is_first_order(f) == is_first_order(fresh)


def test_the_children_table_is_the_match_definition():
    """``_children`` reads a table by class; ``_children_of`` is the match over node classes
    it must agree with, node for node; ``_collect_names`` skips the classes naming nothing."""
    from dl.semantics import _children, _children_of, _collect_names
    from dl.syntax import Assign, AssignAny, DiffVar, ODE, Forall as All, Exists as Ex
    texts = ATOMS + COMPOUND + [
        "[{x' = x_0 * y, y' = -x & x > 0 & y < 1}] (x + y)' >= 0", "<{a := *; ?a > 0;}*> f(a, b) > 2",
        "[{x := 1; ++ y := x / 2 ^ 3;}] (x - -y <= 3 <-> p(x))", "\\exists u [u := u;] u' = 1"]
    seen = 0
    for t in texts:
        stack = [parse_formula(t)]
        while stack:
            x = stack.pop()
            seen += 1
            assert _children(x) == _children_of(x)
            got: set = set()
            _collect_names(x, got)
            match x:
                case Var(n) | DiffVar(n) | Assign(n, _) | AssignAny(n):
                    want = {n}
                case All(ns, _) | Ex(ns, _):
                    want = set(ns)
                case ODE(eqs, _):
                    want = {v for v, _ in eqs}
                case _:
                    want = set()
            assert got == want
            stack.extend(_children_of(x))
    assert seen > 100
