"""The definitions mode of the soundness fuzzer (``bench/soundness_fuzz.py --definitions``).

Random Definitions blocks (constants, functions, predicates and programs using earlier ones,
parameters named like state variables on purpose) and a Problem using them: the reader's
expansion, evaluated exactly at random states, must mean what a direct reading of the
definitions means (a body's variables other than its parameters are the state's).  Before the
fix of ``tests/test_definitions_parameters.py`` the seeded sample below found 4 such
disagreements; the direct reading is tested on that hole so the sample can fail.
"""
import importlib.util
import random
import sys
from fractions import Fraction
from pathlib import Path

from dl.syntax import Apply, Box, Cmp, Number, PredApply, ProgramSymbol, Var, Assign, Plus

_PATH = Path(__file__).resolve().parents[1] / "bench" / "soundness_fuzz.py"
_spec = importlib.util.spec_from_file_location("soundness_fuzz", _PATH)
fuzz = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("soundness_fuzz", fuzz)
_spec.loader.exec_module(fuzz)

X, Y, Z = Var("x"), Var("y"), Var("z")
STATE = {"x": Fraction(0), "y": Fraction(5), "z": Fraction(1)}


def test_the_direct_reading_keeps_a_nested_bodys_state_variable():
    # h(y) = f(y), f(x) = x + y: h(x) at x=0, y=5 is 0 + 5 (the captured reading gave 0)
    defs = {"f": ("func", "f", ("x",), Plus(X, Y)), "h": ("func", "h", ("y",), Apply("f", (Y,)))}
    assert fuzz._dev(Apply("h", (X,)), STATE, defs) == 5
    # p(y) <-> [a;] z = y... with a ::= z := y: the program reads the state's y, the
    # postcondition the parameter
    defs = {"a": ("prog", "a", (), Assign("z", Y)),
            "p": ("pred", "p", ("y",), Box(ProgramSymbol("a"), Cmp("=", Z, Number(5))))}
    assert fuzz._dtruth(PredApply("p", (X,)), STATE, defs) is True
    # a parameter assigned by the program is the state's variable after it (replaced where free)
    defs = {"p": ("pred", "p", ("y",), Box(Assign("y", Number(2)), Cmp("=", Y, Number(2))))}
    assert fuzz._dtruth(PredApply("p", (X,)), STATE, defs) is True


def test_seeded_definitions_sample_has_no_expansion_hole():
    stats, holes = fuzz.definitions_campaign(count=400, seed=1, prove_every=0)
    assert stats.get("expanded", 0) > 300, stats        # most archives are expanded, not refused
    assert not holes, holes[0]["hole"] + "\n" + holes[0]["text"]


def test_seeded_definitions_sample_proved_ones_hold():
    # every 4th archive is also proved; a proved one is evaluated at random states
    stats, holes = fuzz.definitions_campaign(count=24, seed=7, prove_every=4)
    assert not holes, holes[0]["hole"] + "\n" + holes[0]["text"]
    assert sum(stats.get(k, 0) for k in ("proved", "open", "refuted")) == 6, stats
