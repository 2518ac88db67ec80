"""A small seeded sample of the semantic soundness fuzzer (``bench/soundness_fuzz.py``).

Random hybrid programs (assignments, ``x:=*``, tests, choices, loops, ODEs with polynomial
solutions) are proved by ``auto`` through the reader and the verdict step; every ``proved``
statement is attacked with exact rational runs, every ``refuted`` one has its witness checked.
The long campaign is ``python bench/soundness_fuzz.py --count 2000``.

The fuzzer's own evaluator is tested too: a checker that cannot find a counterexample to a
false statement would make the sample a test that cannot fail.
"""
import importlib.util
import random
import sys
from fractions import Fraction
from pathlib import Path

import pytest

from dl.parse.reader import parse_archive

_PATH = Path(__file__).resolve().parents[1] / "bench" / "soundness_fuzz.py"
_spec = importlib.util.spec_from_file_location("soundness_fuzz", _PATH)
fuzz = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("soundness_fuzz", fuzz)
_spec.loader.exec_module(fuzz)

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")


def _problem(text: str):
    return parse_archive(f'ArchiveEntry "t" ProgramVariables Real x; Real y; Real v; End.\n'
                         f"Problem {text} End. End.").entries[0].expanded_problem()


@pytest.mark.parametrize("text", [
    # each is false; the comment is a counterexample the evaluator must find by itself
    "x = 0 -> [x := x + 1;] x = 0",                                  # x=0 ends at 1
    "x >= 0 -> [{x := x - 1;}*] x >= 0",                             # x=0, one round: -1
    "x = 0 & v = 1 -> [{x' = v}] x <= 1",                            # t = 3/2: x = 3/2
    "x = 0 & v = 0 -> [{x' = v, v' = 1}] x < 1/4",                   # x = t^2/2, t = 1
    "x = 0 -> [{x' = 1 & x <= 2}] x <= 1",                           # t = 3/2 (domain holds)
    "x = 0 -> [x := *;] x = 0",                                      # any x != 0
    "y = 0 -> [?x > 0; ++ y := 1;] y = 0",                           # the right branch
    "x = 0 -> [{x' = 1, y' = x}] y <= 0",                            # y = t^2/2 + y0 t
])
def test_the_evaluator_finds_counterexamples_to_false_statements(text):
    f = _problem(text)
    assert fuzz.search_counterexample(f, random.Random(0), states=200, runs=10) is not None


@pytest.mark.parametrize("text", [
    "x = 0 -> [{x' = 1 & x <= 1}] x <= 1",           # the domain stops every run at x = 1
    "x = 0 -> [{x' = 1 & x < 0}] false",             # no run at all: the domain fails at 0
    "x >= 0 -> [{x := x + 1;}*] x >= 0",
    "v >= 0 & x >= 0 -> [{x' = v}] x >= 0",
])
def test_the_evaluator_never_refutes_true_statements(text):
    f = _problem(text)
    assert fuzz.search_counterexample(f, random.Random(0), states=200, runs=10) is None


def test_the_exact_ode_solution_is_the_polynomial_one():
    ode = _problem("[{x' = v, v' = y}] true").program
    sol = fuzz.solution(ode, {"x": Fraction(1), "v": Fraction(2), "y": Fraction(3)})
    t = fuzz.T
    assert fuzz.sympy.expand(sol["x"] - (1 + 2 * t + fuzz.sympy.Rational(3, 2) * t**2)) == 0
    with pytest.raises(fuzz.Unknown):      # x' = x has no polynomial solution
        fuzz.solution(_problem("[{x' = x}] true").program, {"x": Fraction(1)})


def test_seeded_sample_has_no_soundness_hole():
    stats, holes = fuzz.campaign(count=16, seed=3, timeout=2.0)
    assert not holes, "\n".join(f"{h['formula']}: {h['hole']}" for h in holes)
    assert stats.get("proved", 0) >= 2, stats        # the sample must prove something to attack


def test_seeded_kernel_rule_attack_has_no_soundness_hole():
    # random kernel rules with random arguments (cuts, ghosts, dG/dbx/loop/allL arguments ...)
    # before auto; whatever the verdict step then calls proved must survive the exact runs
    stats, holes = fuzz.kernel_campaign(count=40, seed=2, timeout=2.0)
    assert not holes, "\n".join(f"{h['formula']}: {h['hole']}" for h in holes)
    assert stats.get("proved", 0) >= 2, stats
