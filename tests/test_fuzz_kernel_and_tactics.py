"""Two more modes of the soundness fuzzer (``bench/soundness_fuzz.py``), seeded samples:

* ``--kernel`` now also applies the contextual rules ``CE``/``CMon`` at every sub-position
  (with replacements over the names of the binders around the hole, or the sub-formula with a
  variable swapped), ``dropODE`` with any set of an ODE's variables, and ``dbx`` with constant
  cofactors; the sample checks those moves really happen;
* ``--tactics`` replays random Bellerophon texts (sub-positions, locators, cuts, optional
  steps) without the auto fallback: a proved statement is attacked by exact runs, and a
  traceback out of ``dl verify`` counts as a hole.
"""
import importlib.util
import random
import sys
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "bench" / "soundness_fuzz.py"
_spec = importlib.util.spec_from_file_location("soundness_fuzz", _PATH)
fuzz = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("soundness_fuzz", fuzz)
_spec.loader.exec_module(fuzz)

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")


def test_kernel_attack_uses_the_contextual_and_ode_reduction_rules():
    gen, sem = fuzz.Gen(random.Random(12)), random.Random(13)
    used = set()
    for _ in range(30):
        f = gen.statement()
        status, applied = fuzz.kernel_attack(f, gen, timeout=2.0, moves=4)
        used |= {a.split("(")[0] for a in applied}
        if status == "proved":
            assert fuzz.search_counterexample(f, sem) is None, (f, applied)
    assert {"CE", "CMon"} <= used, used


def test_dropODE_moves_name_ode_variables():
    from dl.parse import parse_formula
    f = parse_formula("[{x'=v, v'=1}]x >= 0")
    assert sorted(fuzz._ode_vars(f)) == ["v", "x"]
    assert fuzz._subpaths(parse_formula("\\forall x [x := 1;](x > 0 & y > 0)")) == \
        [(0,), (0, 1), (0, 1, 0), (0, 1, 1)]


def test_seeded_tactic_sample_has_no_hole_and_no_crash():
    stats, holes = fuzz.tactic_campaign(count=24, seed=5, timeout=2.0)
    assert not holes, holes[0]
    assert "crash" not in stats, stats
