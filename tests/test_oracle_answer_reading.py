"""The oracle's faster reads of z3's answers say what the Python API's slower ones say:
rational values from z3's numeral text, the resource count from the statistics' text."""
from __future__ import annotations

import random
from fractions import Fraction

import z3

from dl.arith import z3bridge
from dl.parse import parse_formula


def test_numeral_text_is_as_fraction():
    rng = random.Random(14)
    ctx = z3.Context()
    values = ["0", "-0", "1/3", "-22/7", "12345678901234567890123/7", "-5"]
    values += [f"{rng.randint(-10**12, 10**12)}/{rng.randint(1, 10**9)}" for _ in range(200)]
    for v in values:
        x = z3.RealVal(v, ctx)
        assert Fraction(z3.Z3_get_numeral_string(x.ctx_ref(), x.as_ast())) == x.as_fraction() \
            == Fraction(v)


def test_counterexamples_are_the_models_values():
    # The values read from z3's numeral text must be a model of the negated obligation: every
    # variable given, exact rationals, and the formula false there.  (Comparing with a second
    # solve in z3's global context was flaky: that context's state depends on the tests that
    # ran before in the same worker, and z3 may then pick another model.)
    from dl.arith.exact import eval_formula
    for text in ("x^2 < 2 -> x < 1", "x*y > 0 -> x + y > 3", "x/3 = y -> y < 1/7",
                 "a > b & b > c -> a < c + 1"):
        f = parse_formula(text)
        ans = z3bridge.decide(f, timeout=5)
        assert ans.status == "invalid", text
        q = z3bridge._Query(f)
        assert set(ans.counterexample) == set(q.vars), text
        env = {name: Fraction(value) for name, value in ans.counterexample.items()}
        assert eval_formula(f, env) is False, (text, env)


def test_resource_count_from_text_is_the_keyed_statistic():
    for text in ("x^2 >= 0", "x^2 + y^2 >= 2*x*y", "x > 0 -> x^3 > 0", "x < 1"):
        s = z3.Solver()
        s.add(z3.parse_smt2_string(z3bridge._Query(parse_formula(text)).text))
        s.check()
        st = s.statistics()
        assert z3bridge._resources(s) == int(st.get_key_value("rlimit count")) > 0
