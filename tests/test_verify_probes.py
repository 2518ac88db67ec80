"""Red team probes, kept as regression tests: each input is exactly one that was tried against
``dl verify`` (reader, definitions, z3 translation, kernel, verdict, --falsify).

* every statement in ``FALSE`` is false (the comment gives a counterexample) and must never be
  ``proved``;
* every statement in ``TRUE_BUT_FLOAT_FRAGILE`` is true, and a simulation in floating point
  can "see" a violation (a domain with a gap, a test on an exact identity): ``--falsify``
  must never call it ``refuted``.
"""
import pytest

from dl.verify import verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

HEADER = 'ArchiveEntry "probe"\n{defs}ProgramVariables Real x; Real y; Real z; Real v; End.\n'

FALSE = [
    # arithmetic translation: precedence, exactness, interpreted functions, powers
    ("-x^2 = x^2", ""),                                  # x=1
    ("(-x)^2 = -x^2", ""),                               # x=1
    ("2*x^2 = (2*x)^2", ""),                             # x=1
    ("x^1 = -x", ""),                                    # x=1
    ("(x^2)^0 = 0", ""),                                 # anything^0 = 1
    ("0^0 = 0", ""),                                     # 0^0 = 1 here (x^0 = 1 everywhere)
    ("0.1 + 0.2 != 0.3", ""),                            # decimals are exact
    ("1/3 = 0.333333333333333333333333333333", ""),      # 1/3 has no finite decimal
    ("abs(-x) = -x", ""),                                # x=1
    ("max(x, y) = y", ""),                               # x=1, y=0
    ("x*-1 = x", ""),                                    # x=1
    ("x / y / z = x / (y / z)", ""),                     # x=y=1, z=2
    ("x/2*3 = x/6", ""),                                 # x=6
    # division: no fixed value of x/0, guards inside quantifiers and interpreted functions
    # (each is false where x/0 takes another value; dL fixes none)
    ("x/0 = 0", ""), ("0/0 = 1", ""), ("(1/0) = 0", ""), ("(-1/0) = 5", ""),
    ("min(1/x, 1) <= 1 & 1/x > 0", ""),                  # x=-1
    ("1/(1/x) = x", ""),                                 # x=0
    # reader: numbers and legacy markers
    ("x > 6 <- x > 5", ""),                              # x=11/2
    ("(x = 1 -> x = 2) -> x = 3", ""),                   # x=0
    # definitions: parameters by position, nested uses
    ("f(y, x) = x - y", "Real f(Real a, Real b) = a - b;"),          # x=1, y=0
    ("f(f(x)) = x + 3", "Real f(Real a) = a + 1;"),                  # it is x + 2
    ("p(y, x) -> x > y", "Bool p(Real a, Real b) <-> a > b;"),      # x=0, y=1
    ("[a;] x = 1", "HP a ::= { x := 0; };"),                         # x ends 0
    ("y = 5 -> [a;] y = 5", "HP a ::= { y := 0; };"),
    ("y = 5 -> [a;] y = 5", "HP a ::= { {y' = 1} };"),              # y = 6 at t = 1
    # differential symbols: a context fact about x' must not survive a run of x' = 1
    ("x' = 0 & x = 0 -> [{x' = 1}] x <= 0", ""),                     # x = 1 at t = 1
    ("x' = 0 -> [{x' = 1}] (x' = 0 | x < 0)", ""),                   # x' = 1 along the ODE
    ("x' = 0 -> [{x' = 1}] x' = 0", ""),
    ("y = x' -> [{x' = 1}] y = x'", ""),                             # y = 0, then x' = 1
    ("x = 0 -> [x := x';] x = 0", ""),                               # x' = 1
    # programs and ODEs
    ("x = 0 & v = 0 -> [{x' = v, v' = 1}] x < 1/4", ""),             # t=1: x = 1/2
    ("x = 0 -> [{x' = 1 & x <= 2}] x <= 1", ""),                     # t = 3/2
    ("x = 0 -> [x := *;] x = 0", ""),                                # x := 1
    ("x >= 0 -> [{x := x - 1;}*] x >= 0", ""),                       # x = 0, one round
    ("y = 0 -> [?x > 0; ++ y := 1;] y = 0", ""),
    ("x = 0 -> [{x' = 1, y' = x}] y <= 0", ""),                      # y0 = 0: y = t^2/2
    ("x != 0 -> [{x' = 1}] x != 0", ""),                             # x = -1 reaches 0
    ("x >= 0 -> [{x' = -1}] x >= 0", ""),                            # t = 1: -1
]


def _archive(tmp_path, problem: str, defs: str):
    d = f"Definitions {defs} End.\n" if defs else ""
    path = tmp_path / "probe.kyx"
    path.write_text(HEADER.format(defs=d) + f"Problem\n  {problem}\nEnd.\nEnd.\n")
    return path


@pytest.mark.parametrize("problem, defs", FALSE, ids=[p for p, _ in FALSE])
def test_false_statement_is_never_proved(tmp_path, problem, defs):
    res = verify_file(_archive(tmp_path, problem, defs), timeout=5)
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status != "proved", f"{problem} proved: {e.message}"


TRUE_BUT_FLOAT_FRAGILE = [
    "x = 0 -> [{x' = 1 & x <= 1 | x >= 2}] x <= 1",     # x cannot jump the gap (1, 2)
    "x = 0 -> [{x' = 1 & x != 1}] x < 1",                # nor pass the excluded point 1
    "x = 0 -> [{x' = 1 & x < 1 | x > 1}] x < 1",
    "x = 1 & y = 1 -> [{x' = x, y' = 2*y}; ?x^2 != y;] false",   # y = x^2 exactly (e^2t)
    "x = 1 & y = 1 -> [{x' = x, y' = 2*y}; ?x^2 < y;] false",
    "x = 0 -> [x := *; ?x*x = 2; x := x*x;] x = 2",      # irrational witness, exact result
]


@pytest.mark.parametrize("problem", TRUE_BUT_FLOAT_FRAGILE)
def test_true_statement_is_never_refuted_by_a_float_run(tmp_path, problem):
    res = verify_file(_archive(tmp_path, problem, ""), timeout=5,
                      falsify_dir=str(tmp_path / "traces"))
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status != "refuted", f"{problem} refuted: {e.message}"
