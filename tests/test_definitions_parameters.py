"""Red team: a definition's parameters are bound in its body.

A definition used inside another definition's body is expanded there, before the outer one's
arguments are put in for its parameters.  A free variable of the inner body (a state variable)
with the name of an outer parameter was then captured by it: with ``h(y) = f(y)`` and
``f(x) = x + y``, ``h(x)`` became ``x + x`` instead of ``x + y``.  The same for a predicate or
constant used inside a predicate, and for a program symbol expanded in place inside a
predicate's body.  Each statement below is false (the comment gives a counterexample) and was
``proved`` before the fix; now the expansion is refused with the definition's line.
"""
import pytest

from dl.verify import verify_file

FALSE = [
    # h(x) = f(x) = x + y = 5 at x=0, y=5; the captured h(x) = x + x = 0
    ("x = 0 & y = 5 -> h(x) = 0", "Real h(Real y) = f(y); Real f(Real x) = x + y;"),
    # the same, the inner definition written first
    ("x = 0 & y = 5 -> h(x) = 0", "Real f(Real x) = x + y; Real h(Real y) = f(y);"),
    # a constant c() whose body reads the state's y: h(x) = x*(y-5) = -25 at x=5, y=0
    ("x = 5 & y = 0 -> h(x) = 0", "Real h(Real y) = y * c(); Real c() = y - 5;"),
    # a predicate: p(x) is y = 5 & x = 5, false at x=5, y=0; captured: x = 5 & x = 5
    ("x = 5 & y = 0 -> p(x)", "Bool p(Real y) <-> q() & y = 5; Bool q() <-> y = 5;"),
    # a predicate through a predicate with an argument: p(x) is x + y = 0, false at x=0, y=5
    ("x = 0 & y = 5 -> p(x)", "Bool p(Real y) <-> q(y); Bool q(Real x) <-> x + y = 0;"),
    # a program symbol in a predicate: p(x) is [z:=y]z=5, false at y=0; captured: [z:=x]z=5
    ("x = 5 & y = 0 -> p(x)", "Bool p(Real y) <-> [a;] z = 5; HP a ::= { z := y; };"),
]


def _archive(tmp_path, problem: str, defs: str):
    path = tmp_path / "probe.kyx"
    path.write_text(f'ArchiveEntry "probe"\nDefinitions\n  {defs}\nEnd.\n'
                    f"ProgramVariables Real x; Real y; Real z; End.\n"
                    f"Problem\n  {problem}\nEnd.\nEnd.\n")
    return path


@pytest.mark.parametrize("problem, defs", FALSE, ids=[d for _, d in FALSE])
def test_a_parameter_does_not_capture_a_nested_definitions_variable(tmp_path, problem, defs):
    res = verify_file(_archive(tmp_path, problem, defs), timeout=5)
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status != "proved", f"{problem} with {defs} proved: {e.message}"
    # refused as bad input, at the definitions (line 3), with a reason
    assert e.status == "error" and e.input_error, e.message
    assert ".kyx:3:" in e.message and "captur" in e.message, e.message


TRUE = [
    # the inner definition takes the state variable as an argument: nothing to capture
    ("x = 0 & y = 5 -> h(x, y) = 5", "Real h(Real a, Real b) = f(a, b); Real f(Real u, Real v) = u + v;"),
    # the outer parameter's name differs from every free variable of the inner body
    ("x = 0 & y = 5 -> h(x) = 5", "Real h(Real u) = f(u); Real f(Real x) = x + y;"),
    # a program symbol that reads no parameter
    ("x = 5 & y = 5 -> p(x)", "Bool p(Real u) <-> [a;] z = u; HP a ::= { z := y; };"),
]


@pytest.mark.parametrize("problem, defs", TRUE, ids=[d for _, d in TRUE])
def test_uses_that_capture_nothing_still_prove(tmp_path, problem, defs):
    res = verify_file(_archive(tmp_path, problem, defs), timeout=5)
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status == "proved", e.message
