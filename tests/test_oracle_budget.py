"""Deterministic budgets: z3's resource limit decides, the wall clock only guards (issue 10).

Nothing here measures time: every verdict below is decided by counts (z3's ``rlimit``), so the
tests give the same answers on a quiet and on a loaded machine.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dl.arith import z3bridge
from dl.arith.cache import ProofCache
from dl.kernel import ArithmeticNotProved, Provable, RuleError
from dl.parse import parse_formula as F

ROOT = Path(__file__).resolve().parent.parent

# hard for z3 (nonlinear, three quantified variables): never answered within small budgets
HARD = "\\forall x \\forall y \\forall z (x^2+y^2+z^2<=1 -> x^3*y + y^3*z + z^3*x <= 1)"


def test_budget_is_a_function_of_the_timeout_only():
    rl, cap = z3bridge.budget(z3bridge.DEFAULT_TIMEOUT)
    assert rl == z3bridge.DEFAULT_RLIMIT
    assert cap == z3bridge.CAP_FACTOR * z3bridge.DEFAULT_TIMEOUT
    # a short timeout never lowers the calibrated budget; a long one raises it
    assert z3bridge.budget(0.5)[0] == z3bridge.DEFAULT_RLIMIT
    assert z3bridge.budget(100)[0] == 100 * z3bridge.RLIMIT_PER_SECOND > z3bridge.DEFAULT_RLIMIT
    assert z3bridge.budget(1e12)[0] == 2**32 - 1           # z3 takes an unsigned 32-bit limit
    for bad in (0, -1, float("nan"), float("inf"), "10", True, None):
        with pytest.raises(ValueError):
            z3bridge.budget(bad)


def test_calibration_leaves_a_wide_margin():
    # the most any obligation of the test suite used when this was calibrated (bench/rlimits.py:
    # a two-triggers mutant in test_intermediate_variants, 2.92 million; the paper's models at
    # most 1.1 million, bounding_circles "follower disc away from obstacle")
    assert z3bridge.DEFAULT_RLIMIT >= 10 * 2_923_963


def test_resource_limit_reached_is_reported_as_such_and_is_deterministic():
    f = F(HARD)
    a = z3bridge.decide(f, timeout=1000, rlimit=20_000)
    b = z3bridge.decide(f, timeout=1000, rlimit=20_000)
    assert a.status == b.status == "unknown"
    assert "resource limit reached" in a.reason and "wall-clock" not in a.reason
    # the same question with the same budget: the same amount of work, to the step
    assert a.resources == b.resources and a.resources >= 20_000


def test_wall_clock_cap_is_reported_as_such():
    # a tiny timeout keeps the calibrated resource limit, so only the cap (10x) can stop z3
    a = z3bridge.decide(F(HARD), timeout=0.01)
    assert a.status == "unknown"
    assert "wall-clock cap hit" in a.reason and "resource limit reached" not in a.reason


def test_an_exhausted_budget_proves_nothing():
    with pytest.raises(ArithmeticNotProved) as e:
        Provable.start(F(HARD)).apply(0, "qe", 0.01)
    assert not e.value.answer.valid
    for bad in (0, -1, float("nan")):
        with pytest.raises(RuleError):
            Provable.start(F("x^2 >= 0")).apply(0, "qe", bad)


def test_small_questions_use_a_tiny_part_of_the_budget():
    a = z3bridge.decide(F("x^2 + y^2 >= 2*x*y"))
    assert a.valid and 0 < a.resources < z3bridge.DEFAULT_RLIMIT // 1000


def test_answers_do_not_depend_on_earlier_questions():
    """Each question gets its own fresh context: asking in another order, or twice, gives the
    same verdicts, the same counterexamples and the same amount of work."""
    texts = ["x^2 + y^2 >= 2*x*y", "x*y > 0 -> x > 0", "x^3 > x", "a > 0 & b > a -> b^2 > a^2",
             "x != 0 -> x/x = 1", "x^2 = 2 -> x > 1", "\\forall y (y > x -> y^2 > x^2)"]
    fs = [F(t) for t in texts]

    def run(order):
        return {texts[i]: (a.status, a.counterexample, a.resources)
                for i in order for a in [z3bridge.decide(fs[i])]}

    forward = run(range(len(fs)))
    backward = run(reversed(range(len(fs))))
    assert forward == backward
    assert forward["x*y > 0 -> x > 0"][0] == "invalid"


_HASHSEED_PROBE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
from dl.arith import z3bridge
from dl.verify import verify_file
asked = []
real = z3bridge.decide
def decide(f, timeout=z3bridge.DEFAULT_TIMEOUT, rlimit=None):
    a = real(f, timeout, rlimit)
    asked.append([z3bridge.to_smtlib(f), a.status, a.resources, a.counterexample])
    return a
z3bridge.decide = decide
for name in sys.argv[2:]:
    r = verify_file(name)
    asked.append([e.status for e in r.entries])
print(json.dumps(asked))
"""


def test_questions_and_answers_do_not_depend_on_python_hash_order():
    """The same models verified under two hash seeds (set iteration order differs) ask z3
    exactly the same SMT-LIB text and get the same answers with the same amount of work."""
    files = [str(ROOT / "tests" / "corpus" / "valid" / "loop_ode_accel.kyx"),
             str(ROOT / "tests" / "corpus" / "false" / "choice_unsafe_branch.kyx"),
             str(ROOT / "models" / "simple1.kyx")]
    runs = []
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = subprocess.run([sys.executable, "-c", _HASHSEED_PROBE, str(ROOT), *files],
                             capture_output=True, text=True, env=env, cwd=ROOT)
        assert out.returncode == 0, out.stderr
        runs.append(json.loads(out.stdout))
    assert runs[0] == runs[1]
    assert len(runs[0]) > 5


def test_cache_key_includes_the_resource_limit(tmp_path):
    cache = ProofCache(tmp_path, key=b"k" * 32)
    v = z3bridge.SOLVER_VERSION
    cache.store("x >= 0", "z3", v, 10.0, 0.1, "valid", None, rlimit=12_000_000)
    assert cache.lookup("x >= 0", "z3", v, 10.0, rlimit=12_000_000)
    assert not cache.lookup("x >= 0", "z3", v, 10.0, rlimit=24_000_000)
    assert ProofCache.key_for("x >= 0", "z3", v, 10.0, rlimit=1) != \
        ProofCache.key_for("x >= 0", "z3", v, 10.0, rlimit=2)


def test_decide_stores_and_finds_its_own_budget(tmp_path):
    cache = ProofCache(tmp_path)
    z3bridge.configure(cache=cache)
    try:
        asked = z3bridge.settings.asked
        assert z3bridge.decide(F("x^2 >= 0")).valid
        assert z3bridge.decide(F("x^2 >= 0")).reason == "proof cache"
        # another budget is another question
        assert z3bridge.decide(F("x^2 >= 0"), rlimit=1_000_000).reason != "proof cache"
        assert z3bridge.settings.asked - asked == 2
        record = json.loads(next(Path(tmp_path).rglob("*.json")).read_text())
        assert record["rlimit"] in (z3bridge.DEFAULT_RLIMIT, 1_000_000)
    finally:
        z3bridge.configure(cache=None)


def test_dumped_smtlib_carries_the_budget(tmp_path):
    import z3
    z3bridge.configure(dump_dir=str(tmp_path))
    try:
        z3bridge.decide(F("x > 0 -> x^2 > 0"))
    finally:
        z3bridge.configure()
    (dump,) = Path(tmp_path).glob("*.smt2")
    text = dump.read_text()
    assert f"(set-option :rlimit {z3bridge.DEFAULT_RLIMIT})" in text
    s = z3.Solver()
    s.add(z3.parse_smt2_string(text))
    assert s.check() == z3.unsat


def test_prefetched_solvers_answer_as_solvers_made_on_the_spot():
    """The helper thread that makes the next fresh solver ahead of time changes nothing: the
    same verdicts, counterexamples and amounts of work as a solver made when asked."""
    fs = [F(t) for t in ["x^2 + y^2 >= 2*x*y", "x*y > 0 -> x > 0", "x^3 > x",
                         "a > 0 & b > a -> b^2 > a^2", "x > 0 & y > 0 -> x*y > 0 & x+y > 0",
                         "x^2 < 1 -> x < 1"]]

    def run():
        return [(a.status, a.counterexample, a.resources) for a in map(z3bridge.decide, fs)]

    prefetched = run()
    z3bridge._solvers.enabled = False
    try:
        on_the_spot = run()
    finally:
        z3bridge._solvers.enabled = True
    assert prefetched == on_the_spot


def test_forked_children_still_answer():
    """--jobs forks: the child makes its own helper and answers as the parent does."""
    import multiprocessing
    f = F("x^2 + y^2 >= 2*x*y")
    here = z3bridge.decide(f)
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        there = pool.apply(_decide_text, ("x^2 + y^2 >= 2*x*y",))
    assert there == (here.status, here.resources)


def _decide_text(text):
    a = z3bridge.decide(F(text))
    return a.status, a.resources


def test_cpu_cap_stops_a_question_whose_work_z3_does_not_count(monkeypatch):
    """z3 counts little of its work on HARD (about 0.8 million units in 20 s of CPU): without
    the CPU cap it would run to the wall cap.  A cap far below what HARD needs stops it at the
    watch's first look, on any machine; the answer says which limit stopped it."""
    monkeypatch.setattr(z3bridge, "CPU_CAP_FACTOR", 1e-9)
    a = z3bridge.decide(F(HARD), timeout=1000)
    assert a.status == "unknown"
    assert "CPU cap hit" in a.reason and "resource limit reached" not in a.reason
    assert "wall-clock" not in a.reason
    assert not z3bridge._cpu_watch._watched          # nothing is left watched
    monkeypatch.setattr(z3bridge, "CPU_CAP_FACTOR", 2)
    assert z3bridge.decide(F("x^2 + y^2 >= 2*x*y")).valid    # the next question as ever


def test_cpu_cap_is_calibrated_on_the_resource_limit():
    assert z3bridge.cpu_cap(z3bridge.DEFAULT_RLIMIT) == \
        z3bridge.CPU_CAP_FACTOR * z3bridge.DEFAULT_RLIMIT / z3bridge.RLIMIT_PER_SECOND == 20
