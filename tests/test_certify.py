"""Certified refutations (dl/sim/certify.py, issue 10 class 4: `refuted` from floating-point runs).

A float run that violates Post is only a hint.  ``refuted`` needs a certificate: an exact
rational initial state satisfying Pre exactly, discrete steps in exact rationals, ODE segments
solved exactly (polynomial solutions) or enclosed by validated interval Taylor steps with the
domain holding on the whole segment, and Post false on the whole end enclosure.

Each case below says what the statement really is (true or false) and why; the true ones
*must not* be certified, whatever the float run says.
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import mpmath
import pytest

from dl.parse import parse_archive
from dl.sim.certify import (
    NOT_CERTIFIED, certified_falsify, certify_trace, exact_initial_state,
)
from dl.sim.interval import FixedInterval, Interval, holds
from dl.sim.ode_enclosure import integrate
from dl.sim.simulate import Trace, split_problem
from dl.verify import verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")


def entry(problem: str, variables: str = "x, y, t, v"):
    text = f'ArchiveEntry "e" ProgramVariables Real {variables}; End.\n' \
           f'Problem {problem} End. End.'
    return parse_archive(text, "<test>").entries[0]


def trace(init: dict, *choices: dict) -> Trace:
    return Trace(choices=[{"kind": "init", "state": dict(init)}, *choices], violation=True,
                 exact=True)


def write(tmp_path: Path, problem: str, name: str = "e") -> Path:
    path = tmp_path / f"{name}.kyx"
    path.write_text(f'ArchiveEntry "{name}" ProgramVariables Real x, y, t, v; End.\n'
                    f'Problem {problem} End. End.', encoding="utf-8")
    return path


# ── the two examples of the issue: true statements, float runs that violate them ──

LOOP = "x = 0.1 & y = 0 -> [{y := 1000*y + x*x - 0.01;}*] y < 1"
LOOP_ODE = "x = 0.1 & y = 0 -> [{t := 0; {y' = 20*y + x*x - 0.01, t' = 1 & t <= 1}}*] y < 1"


@pytest.mark.parametrize("problem, runs, steps", [(LOOP, 10, 8), (LOOP_ODE, 4, 3)],
                         ids=["discrete-loop", "ode-loop"])
def test_float_violation_of_a_true_statement_is_not_certified(problem, runs, steps):
    # 0.1 is 1/10, x*x - 0.01 is exactly 0, so y stays 0 forever: the statement is true.
    outcome = certified_falsify(entry(problem), runs=runs, steps=steps, seed=0)
    assert outcome.trace is not None, "the float simulation should see a (spurious) violation"
    assert outcome.trace.violation and outcome.trace.exact  # what used to be called refuted
    assert not outcome.certified and not outcome.trace.certified
    assert outcome.message.startswith(NOT_CERTIFIED)


@pytest.mark.parametrize("problem", [LOOP, LOOP_ODE], ids=["discrete-loop", "ode-loop"])
def test_verify_falsify_leaves_a_float_only_violation_open(tmp_path, problem):
    (res,) = verify_file(write(tmp_path, problem), falsify_dir=str(tmp_path / "tr")).entries
    # the statement is true: auto may now prove it (a generated loop invariant); it must
    # never be refuted, and when it stays open the float-only violation says so
    assert res.status in ("open", "proved"), res.message
    if res.status == "open":
        assert NOT_CERTIFIED in res.message
        saved = list((tmp_path / "tr").glob("*.trace.json"))
        assert len(saved) == 1 and not Trace.load(saved[0]).certified


def test_verify_falsify_refutes_with_a_certified_run(tmp_path):
    (res,) = verify_file(write(tmp_path, "x >= 0 -> [{x' = -1}] x >= 0"),
                         falsify_dir=str(tmp_path / "tr")).entries
    assert res.status == "refuted", res.message
    assert "certified" in res.message and NOT_CERTIFIED not in res.message
    (saved,) = (tmp_path / "tr").glob("*.trace.json")
    tr = Trace.load(saved)
    assert tr.certified and tr.meta["certificate"]["certified"] is True


# ── rounding at a test ──

@pytest.mark.parametrize("problem", [
    "x = 1 & y = 0 -> [{?x = 1/3*3; y := 0;} ++ {?x != 1/3*3; y := 1;}] y = 0",
    "x = 1/3 & y = 0 -> [{?3*x = 1; y := 0;} ++ {?3*x != 1; y := 1;}] y = 0",
], ids=["x=1/3*3", "3x=1"])
def test_branch_taken_only_by_rounding_is_not_certified(problem):
    e = entry(problem)
    # the float run takes the second branch (its test passes within float slack) ...
    cert = certify_trace(e, trace({"x": 1.0 if "x = 1 " in problem else 1 / 3, "y": 0.0,
                                   "t": 0.0, "v": 0.0}, {"kind": "choice", "branch": 1}))
    assert not cert.certified
    assert "is false in the exact run" in cert.reason
    # ... and the first branch, which is the real one, does not violate Post
    cert = certify_trace(e, trace({"x": 1.0 if "x = 1 " in problem else 1 / 3, "y": 0.0,
                                   "t": 0.0, "v": 0.0}, {"kind": "choice", "branch": 0}))
    assert not cert.certified
    outcome = certified_falsify(e, runs=10, steps=2, seed=0)
    assert not outcome.certified


def test_initial_state_must_satisfy_pre_exactly():
    # 0.1 as a float is not 1/10; the certifier uses 1/10 (a short rational near the float)
    pre = split_problem(entry(LOOP)).pre
    init = exact_initial_state(pre, {"x": 0.1, "y": 0.0, "t": 0.0, "v": 0.0})
    assert init["x"] == Fraction(1, 10)
    # a unit vector read from floats misses x^2+y^2 = 1; a rational point on the circle does not
    pre = split_problem(entry("x^2 + y^2 = 1 & y >= 0 -> [t := 0;] x < 2")).pre
    init = exact_initial_state(pre, {"x": -0.6465374692023002, "y": 0.7628822326660156,
                                     "t": 0.0, "v": 0.0})
    assert init["x"] ** 2 + init["y"] ** 2 == 1
    assert abs(init["x"] - Fraction(-0.6465374692023002)) < Fraction(1, 10 ** 5)
    # nothing rational satisfies x^2 = 2: no initial state, nothing certified
    pre = split_problem(entry("x^2 = 2 -> [t := 0;] x < 1")).pre
    assert exact_initial_state(pre, {"x": 2 ** 0.5, "y": 0.0, "t": 0.0, "v": 0.0}) is None
    cert = certify_trace(entry("x^2 = 2 -> [t := 0;] x < 1"),
                         trace({"x": 2 ** 0.5, "y": 0.0, "t": 0.0, "v": 0.0}))
    assert not cert.certified and "precondition" in cert.reason


# ── ODEs: the domain on the whole segment, exact polynomial solutions, enclosures ──

BRAKE = "x = 0 & v = 1 -> [{x' = v, v' = -1 & v >= 0}] x {post}"


def test_leaving_the_domain_by_float_error_is_not_certified():
    # true: the largest x is 1/2, at v = 0 (t = 1); a float run a hair past t = 1 (outside the
    # domain v >= 0) would show x > 1/2 - the certifier must not follow it out of the domain
    e = entry(BRAKE.replace("{post}", "<= 1/2"))
    past = 1.0 + 2 ** -40
    cert = certify_trace(e, trace({"x": 0.0, "v": 1.0, "y": 0.0, "t": 0.0},
                                  {"kind": "ode", "duration": past}))
    assert not cert.certified
    far = certify_trace(e, trace({"x": 0.0, "v": 1.0, "y": 0.0, "t": 0.0},
                                 {"kind": "ode", "duration": 1.5}))
    assert not far.certified and "evolution domain" in far.reason


def test_exact_polynomial_solution_certifies_a_touching_violation():
    # false: at t = 1 (allowed: v = 0 >= 0) x = 1/2 exactly, so x < 1/2 fails - by a margin of
    # 0, which no float check can see and the exact solution can
    e = entry(BRAKE.replace("{post}", "< 1/2"))
    cert = certify_trace(e, trace({"x": 0.0, "v": 1.0, "y": 0.0, "t": 0.0},
                                  {"kind": "ode", "duration": 1.0}))
    assert cert.certified, cert.reason
    assert cert.exact and cert.end["x"] == Interval(Fraction(1, 2))
    assert cert.end["v"] == Interval(0)


def test_textbook_violation_is_certified_exactly():
    outcome = certified_falsify(entry("x >= 0 -> [{x' = -1}] x >= 0"), runs=5, steps=2)
    assert outcome.certified, outcome.message
    assert outcome.certificate.exact          # x(t) = x0 - t in exact rationals
    assert all(v.hi < 0 for k, v in outcome.certificate.end.items() if k == "x")


def test_exponential_decay_is_certified_by_interval_enclosure():
    # false: x(t) = e^-t < 1/3 for t > ln 3 ~ 1.0986
    outcome = certified_falsify(entry("x = 1 -> [{x' = -x}] x > 1/3"), runs=5, steps=2)
    assert outcome.certified, outcome.message
    cert = outcome.certificate
    assert not cert.exact and cert.end["x"].hi <= Fraction(1, 3)
    assert cert.time > Fraction(10986, 10000)


def _e_inverse_plus(delta_digits: int) -> str:
    mpmath.mp.dps = 80
    q = mpmath.e ** -1 + mpmath.mpf(10) ** (-delta_digits)
    return mpmath.nstr(q, 70, strip_zeros=False)


@pytest.mark.parametrize("digits, certified", [(12, True), (40, False)],
                         ids=["margin-1e-12-certified", "margin-1e-40-too-narrow"])
def test_enclosure_width_decides(digits, certified):
    # both statements are false: x(1) = e^-1 < q.  With q - e^-1 = 1e-12 the enclosure (width
    # ~1e-19) proves it; with 1e-40 it is too wide, and the run stays uncertified
    q = _e_inverse_plus(digits)
    e = entry(f"x = 1 & t = 0 -> [{{x' = -x, t' = 1 & t <= 1}}] x >= {q}")
    cert = certify_trace(e, trace({"x": 1.0, "t": 0.0, "y": 0.0, "v": 0.0},
                                  {"kind": "ode", "duration": 1.0}))
    assert cert.certified is certified, cert.reason
    if not certified:
        assert "not certainly false" in cert.reason


def test_rotation_enclosure_contains_the_true_solution():
    ode = entry("true -> [{x' = -y, y' = x}] x < 2").expanded_problem().right.program
    end, t, exact = integrate(ode, {"x": Interval(1), "y": Interval(0), "t": Interval(0),
                                    "v": Interval(0)}, Fraction(3))
    mpmath.mp.dps = 50
    cos3, sin3 = mpmath.cos(3), mpmath.sin(3)
    assert end["x"].lo <= Fraction(str(cos3)) + Fraction(1, 10 ** 40) and \
        Fraction(str(cos3)) - Fraction(1, 10 ** 40) <= end["x"].hi
    assert end["y"].lo <= Fraction(str(sin3)) + Fraction(1, 10 ** 40) and \
        Fraction(str(sin3)) - Fraction(1, 10 ** 40) <= end["y"].hi
    assert end["x"].width < Fraction(1, 10 ** 15) and not exact


def test_interval_truth_is_three_valued():
    env = {"x": Interval(Fraction(1, 3), Fraction(1, 2))}
    f = entry("x > 0 & x < 1 -> [t := 0;] x >= 2/5").expanded_problem()
    assert holds(f.left, env) is True
    assert holds(split_problem(f).post, env) is None          # 2/5 is inside the box
    assert holds(split_problem(f).post, {"x": Interval(Fraction(1, 3))}) is False
    # fixed-point intervals round outwards
    third = FixedInterval.of(Fraction(1, 3))
    assert third.to_interval().lo < Fraction(1, 3) < third.to_interval().hi
    assert (third * 3).to_interval().lo <= 1 <= (third * 3).to_interval().hi


# ── the repository's counterexamples are certified, not only replayed in floats ──

ROOT = Path(__file__).resolve().parent.parent


def test_turn_bound_chase_counterexample_is_certified():
    """models/open/intermediate_turn_bound_chase.kyx (docs/intermediate_variants.md): the
    hand-made run of tests/test_intermediate_variants.py breaks the minimum distance."""
    path = ROOT / "models" / "open" / "intermediate_turn_bound_chase.kyx"
    (e,) = [x for x in parse_archive(path.read_text(encoding="utf-8"), str(path)).entries
            if x.name == "Follow the leader/Turn bound, chase behind the heading"]
    init = {"A": 1, "B": 1, "T": 1, "minr": 1, "minfd": 10, "maxfd": 11, "lx": 0, "ly": 0,
            "lv": 1, "ldx": 0, "ldy": 1, "la": 0, "r": -1, "fx": 0, "fy": -10, "fvx": 0,
            "fvy": 0, "t": 0}

    def interval(duration):
        return [{"kind": "loop", "continue": True}, {"kind": "assign", "values": {"la": 0}},
                {"kind": "assign", "values": {"r": -1}}, {"kind": "ode", "duration": duration}]
    cert = certify_trace(e, trace(init, *interval(1.0), *interval(0.5)))
    assert cert.certified, cert.reason
    assert 1 < cert.time <= Fraction(3, 2)
    end = cert.end
    d2 = (end["lx"] - end["fx"]).power(2) + (end["ly"] - end["fy"]).power(2)
    assert d2.hi < 100


@pytest.mark.parametrize("choices", [
    [{"kind": "init", "state": {"x": float("inf"), "y": 0.0, "t": 0.0, "v": 0.0}}],
    [{"kind": "init", "state": {"x": 1.0, "y": 0.0, "t": 0.0, "v": 0.0}},
     {"kind": "ode", "duration": float("nan")}],
    [{"kind": "init", "state": {"x": 1.0, "y": 0.0, "t": 0.0, "v": 0.0}}, {"kind": "ode"}],
    [{"kind": "init", "state": {"x": 1.0, "y": 0.0, "t": 0.0, "v": 0.0}},
     {"kind": "choice", "branch": 0}],
    [],
], ids=["inf-state", "nan-duration", "no-duration", "wrong-kind", "empty"])
def test_malformed_traces_certify_nothing(choices):
    cert = certify_trace(entry("x >= 0 -> [{x' = -1}] x >= 0"),
                         Trace(choices=choices, violation=True, exact=True))
    assert not cert.certified and cert.reason


def test_enclosure_has_a_step_budget():
    # a very fast ODE is not certified, rather than integrated for ever (a deterministic
    # budget in steps, not in seconds)
    from dl.sim.ode_enclosure import StepFailed
    ode = entry("true -> [{x' = -10000*y, y' = 10000*x}] x < 2").expanded_problem().right.program
    with pytest.raises(StepFailed, match="more than 50 steps"):
        integrate(ode, {"x": Interval(1), "y": Interval(0), "t": Interval(0),
                        "v": Interval(0)}, Fraction(1), max_steps=50)
