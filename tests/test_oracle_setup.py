"""The oracle's cheaper set-up asks z3 exactly what the plain z3 API path asked.

The bridge now sets all solver parameters in one call before the solver is set up, parses
with a parser context made ahead of time, asserts without wrapping terms in Python, reads a
counterexample from the model's constants, and deletes used contexts on its helper thread.
Each question must still get the verdict, the counterexample and the amount of z3 work
(``rlimit count``) it got from the API path below (the bridge's code before this change):
a fresh context, ``Solver``, seed, set-up, the budget, ``parse_smt2_string``, ``add``,
``check``, ``model.eval`` of each variable.  ``bench/oracle_independence.py`` runs the same
comparison on every obligation of the corpus.
"""
from __future__ import annotations

from fractions import Fraction

import pytest
import z3

from dl.arith import z3bridge
from dl.parse import parse_formula


def reference(formula, timeout=z3bridge.DEFAULT_TIMEOUT, rlimit=None):
    """(z3's verdict, rlimit count, exact values of a rational model) by the plain API."""
    limit, cap = z3bridge.budget(timeout)
    limit = rlimit or limit
    query = z3bridge._Query(formula)
    ctx = z3.Context()
    solver = z3.Solver(ctx=ctx)
    solver.set("random_seed", 0)
    solver.num_scopes()
    solver.set("rlimit", limit, "timeout", max(1, int(cap * 1000)))
    solver.add(z3.parse_smt2_string(query.text, ctx=ctx))
    verdict = solver.check()
    used = int(solver.statistics().get_key_value("rlimit count"))
    values = {}
    if verdict == z3.sat:
        model = solver.model()
        for name in query.vars:
            v = model.eval(z3.Real(f"v_{name}", ctx), model_completion=True)
            values[name] = v.as_fraction() if z3.is_rational_value(v) else str(v)
    return str(verdict), used, values


# a question that needs more than 20,000 z3 steps (as in tests/test_oracle_budget.py)
HARD = "\\forall x \\forall y \\forall z (x^2+y^2+z^2<=1 -> x^3*y + y^3*z + z^3*x <= 1)"


FORMULAS = [
    # valid
    "x^2 + y^2 >= 2*x*y", "a > 0 & b > a -> b^2 > a^2", "x != 0 -> x/x = 1",
    "abs(x) >= 0 & min(x, y) <= max(x, y)", "\\forall y (y > x -> y^2 > x^2) | x < 0",
    "x > 0 & y > 0 -> x*y > 0 & x+y > 0", "f(x) = f(x)", "p() | !p()",
    # invalid, rational counterexamples (some variables unconstrained)
    "x*y > 0 -> x > 0", "x^3 > x", "x/3 = y -> y < 1/7", "a > b & b > c -> a < c + 1",
    "x > 0 -> y > 0", "x + y + z + w > 0", "x = 12345678901/3 -> x < 1",
    # an irrational model: checked next to it, or left unknown
    "x^2 = 2 -> x < 1", "x^2 = 2 -> x > 0",
    # quantifiers, uninterpreted symbols
    "\\exists y (y^2 = x)", "\\forall x (x^2 >= c)", "f(x) > 0 -> f(y) > 0",
]


@pytest.mark.parametrize("text", FORMULAS)
def test_same_answers_as_the_plain_api(text):
    f = parse_formula(text)
    verdict, used, values = reference(f)
    ans = z3bridge.decide(f)
    assert ans.resources == used, text
    if verdict == "unsat":
        assert ans.status == "valid", text
    elif verdict == "unknown":
        assert ans.status == "unknown", text
    else:
        assert ans.status in ("invalid", "unknown"), text
        if ans.status == "invalid" and all(isinstance(v, Fraction) for v in values.values()):
            assert {n: Fraction(v) for n, v in ans.counterexample.items()} == values, text


def test_same_answers_with_a_budget_other_than_the_default():
    # the helper sets the default budget ahead of time; another timeout sets its own, and
    # a resource limit reached must be reached at the same count
    for text, timeout, rlimit in [("x^2 + y^2 >= 2*x*y", 25.0, None), ("x^3 > x", 0.5, None),
                                  (HARD, 1000.0, 20_000), (HARD, 10.0, 20_000)]:
        f = parse_formula(text)
        verdict, used, _ = reference(f, timeout, rlimit)
        ans = z3bridge.decide(f, timeout, rlimit=rlimit)
        assert ans.resources == used, text
        assert (ans.status == "valid") == (verdict == "unsat"), text
    assert z3bridge.decide(parse_formula(HARD), rlimit=20_000).status == "unknown"


def test_model_values_are_model_eval():
    # the values read from the model's constants are those model.eval gives, for every
    # variable, including the ones the model leaves free
    ctx = z3.Context()
    s = z3.Solver(ctx=ctx)
    text = z3bridge._Query(parse_formula("x*y > 1 & z = 1/3 -> w > 0 | x^2 = 2")).text
    s.add(z3.parse_smt2_string(text, ctx=ctx))
    assert s.check() == z3.sat
    m = s.model()
    names = ["x", "y", "z", "w", "unused"]
    got = z3bridge._model_values(m, ctx, names)
    for n in names:
        want = m.eval(z3.Real(f"v_{n}", ctx), model_completion=True)
        mine = got[n]
        assert Fraction(mine if isinstance(mine, str) else str(mine.as_fraction())) \
            == want.as_fraction(), n


def test_parse_errors_are_z3_errors_and_leave_nothing_behind():
    prepared = z3bridge._fresh_solver()
    with pytest.raises(z3.Z3Exception):
        z3bridge._parse(prepared, "(assert (> v_x 0.0))")      # v_x is not declared
    assert prepared.parser is None                              # freed, even on an error
    z3bridge._discard(prepared)


def test_used_contexts_are_deleted_by_the_helper():
    # the helper deletes what was used: asking many questions keeps only a few contexts
    import gc
    before = sum(isinstance(o, z3.Context) for o in gc.get_objects())
    for i in range(30):
        z3bridge.decide(parse_formula(f"x^2 + {i} >= 0"))
    z3bridge.decide(parse_formula("x > 1 -> x > 0"))
    after = sum(isinstance(o, z3.Context) for o in gc.get_objects())
    assert after - before <= 3


def test_a_failure_of_the_helper_reaches_the_asking_thread(monkeypatch):
    # if z3 cannot make a context, the question fails loudly instead of waiting forever
    helper = z3bridge._FreshSolvers()
    real = z3bridge._fresh_solver
    calls = []

    def failing(*a):
        calls.append(1)
        if len(calls) == 1:
            raise z3.Z3Exception("no memory")
        return real(*a)
    monkeypatch.setattr(z3bridge, "_fresh_solver", failing)
    import threading
    got = []

    def ask():
        for _ in range(2):
            try:
                got.append(helper.take())
            except z3.Z3Exception as exc:
                got.append(exc)
    asker = threading.Thread(target=ask, daemon=True)
    asker.start()
    asker.join(60)                       # a helper that died would leave take() waiting
    assert not asker.is_alive(), "take() waits forever after the helper failed"
    assert isinstance(got[0], z3.Z3Exception)
    assert got[1].solver is not None     # the helper goes on making solvers
    helper.release(got[1])
