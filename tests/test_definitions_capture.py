"""Definitions are expanded by uniform substitution: a capture is an error, never a proof.

Each ``CAPTURED`` case is a Problem that is false when its definitions mean what they say (a
defined constant, function or predicate has one value; a body's free variable is the variable
of the state the Problem starts in), while the textual expansion of it is valid.  The test
checks both halves: the textual expansion, written out by hand without definitions, is proved
by ``dl verify`` (so the case would be reported proved if expansion captured), and the entry
with definitions is an ``error`` naming the definition, the variable and the binder, at the
definition's ``file:line:col``.  ``LEGITIMATE`` uses of the same shapes still prove.
"""
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dl.parse import DefinitionError, ParseError, parse_archive
from dl.parse.archive import Definition, Definitions, expand
from dl.syntax import Apply, Cmp, Differential, Forall, Var
from dl.verify import verify_file

ROOT = Path(__file__).resolve().parent.parent


def archive(defs: str, problem: str, variables: str = "Real x, y, z;") -> str:
    head = f"Definitions\n  {defs}\nEnd.\n" if defs else ""
    return (f'ArchiveEntry "t"\n{head}ProgramVariables\n  {variables}\nEnd.\n'
            f"Problem\n  {problem}\nEnd.\nEnd.\n")


def verify_text(tmp_path, text: str, name: str = "m.kyx"):
    p = tmp_path / name
    p.write_text(text)
    return verify_file(p)


def read_error(text: str) -> str:
    """The message an archive's one entry is refused with: a file-level ParseError, or the
    entry's own ``error`` (the reader reports an unreadable entry per entry)."""
    try:
        archive_ = parse_archive(text)
    except ParseError as exc:
        return str(exc)
    [entry] = archive_.entries
    assert entry.error, "the entry was read without an error"
    with pytest.raises((ParseError, DefinitionError)):
        entry.expanded_problem()      # an errored entry can never be proved by accident
    return entry.error


def entry_error(result) -> str:
    """The input error of a one-entry file: a file-level error, or (the reader reports errors
    per entry) the entry's own ``error`` result; "" when the entry is not an error."""
    if result.error:
        return result.error
    [entry] = result.entries
    return entry.message if entry.status == "error" and entry.input_error else ""


# (id, definitions, problem, textual expansion (valid), definition named, variable captured,
#  words of the binder)
CAPTURED = [
    # ── quantifiers ──
    ("forall-const", "Real c() = y;", r"\forall y (c() = y)", r"\forall y (y = y)",
     "c", "y", r"\forall y"),
    ("forall-le", "Real c() = y;", r"\forall y (c() <= y)", r"\forall y (y <= y)",
     "c", "y", r"\forall y"),
    ("exists-square", "Real c() = y*y;", r"\exists y (c() = 0)", r"\exists y (y*y = 0)",
     "c", "y", r"\exists y"),
    ("forall-pred", "Bool pos() <-> y > 0;", r"\forall y (y > 0 -> pos())",
     r"\forall y (y > 0 -> y > 0)", "pos", "y", r"\forall y"),
    ("forall-func-param", "Real f(Real x) = x + y;", r"\forall y (f(0) = y)",
     r"\forall y (0 + y = y)", "f", "y", r"\forall y"),
    # ── assignments ──
    ("assign", "Real c() = y;", "[y := y + 1;] c() = y", "[y := y + 1;] y = y",
     "c", "y", "y := y + 1"),
    ("assign-pred", "Bool pos() <-> y > 0;", "[y := 1;] pos()", "[y := 1;] y > 0",
     "pos", "y", "y := 1"),
    ("assign-any", "Real c() = y;", "[y := *;] c() = y", "[y := *;] y = y",
     "c", "y", "y := *"),
    ("assign-sequence", "Real c() = y;", "[y := 0; x := c();] x = 0", "[y := 0; x := y;] x = 0",
     "c", "y", "y := 0; before it"),
    ("diamond", "Real c() = y;", "<y := 3;> c() = 3", None,      # auto does not prove <a>P
     "c", "y", "<y := 3;>"),
    # ── ODEs ──
    ("ode-post", "Real c() = y;", "[{y' = -1}] c() <= y", "[{y' = -1}] y <= y",
     "c", "y", "the program [{y'="),
    ("ode-domain", "Bool p() <-> y >= 0;", "y = 0 -> [{y' = -1 & p()}] y >= 0",
     "y = 0 -> [{y' = -1 & y >= 0}] y >= 0", "p", "y", "the ODE"),
    ("ode-rhs-own-var", "Real c() = x;", "x = 1 -> [{x' = c() - 1}] x = 1",
     "x = 1 -> [{x' = x - 1}] x = 1", "c", "x", "the ODE"),
    # ── loops (a use before the assignment in the body is bound: the loop comes back) ──
    ("loop", "Real c() = y;", "x = y -> [{x := c(); y := y - 1;}*@invariant(x <= y + 1)] x <= y + 1",
     "x = y -> [{x := y; y := y - 1;}*@invariant(x <= y + 1)] x <= y + 1", "c", "y", "the loop"),
    # ── nested definitions ──
    ("nested-const", "Real c() = y; Real d() = c() + 1;", r"\forall y (d() = y + 1)",
     r"\forall y (y + 1 = y + 1)", "d", "y (through c)", r"\forall y"),
    ("nested-pred", "Real c() = y; Bool q() <-> c() > 0;", "[y := 1;] q()", "[y := 1;] y > 0",
     "q", "y (through c)", "y := 1"),
    ("nested-func", "Real c() = y; Real f(Real z) = z + c();", "[y := 0;] f(0) = 0",
     "[y := 0;] 0 + y = 0", "f", "y (through c)", "y := 0"),
    # ── programs: the definitions in a program's body are checked where the program is used ──
    ("program-under-assign", "Real c() = y; HP a ::= { x := c(); };", "[y := 0;][a;] x = 0",
     "[y := 0;][x := y;] x = 0", "c", "y", "y := 0"),
    ("program-under-forall", "Real c() = y; HP a ::= { ?c() > 0; };",
     r"y = 1 -> \forall y (y = 0 -> [a;] false)",
     r"y = 1 -> \forall y (y = 0 -> [?y > 0;] false)", "c", "y", r"\forall y"),
    ("program-body-sequence", "Real c() = y; HP a ::= { y := 0; x := c(); };", "[a;] x = 0",
     "[y := 0; x := y;] x = 0", "c", "y", "y := 0; before it"),
    ("program-in-loop", "Real c() = y; HP a ::= { x := c(); y := y - 1; };",
     "x = y -> [{a;}*@invariant(x <= y + 1)] x <= y + 1",
     "x = y -> [{x := y; y := y - 1;}*@invariant(x <= y + 1)] x <= y + 1", "c", "y", "the loop"),
    ("program-nested", "Real c() = y; HP b ::= { x := c(); }; HP a ::= { y := 5; b; };",
     "[a;] x = 5", "[y := 5; x := y;] x = 5", "c", "y", "y := 5; before it"),
]


def _ids(cases):
    return [c[0] for c in cases]


@pytest.mark.parametrize("case", CAPTURED, ids=_ids(CAPTURED))
def test_capture_is_an_error_not_a_proof(tmp_path, case):
    _, defs, problem, textual, name, var, binder = case
    text = archive(defs, problem)
    result = verify_text(tmp_path, text)
    error = entry_error(result)
    assert error
    assert not any(e.status == "proved" for e in result.entries)
    # which definition, which variable, which binder, and where: the definition's line
    defs_line = text.splitlines().index(f"  {defs}") + 1
    m = re.match(r"(.*):(\d+):(\d+): (.*)", error)
    assert m, error
    assert m.group(1).endswith("m.kyx") and int(m.group(2)) == defs_line
    message = m.group(4)
    assert f"definition {name.split()[0]} " in message
    assert f"free variable {var} " in message or f"free variable {var}" in message
    assert binder in message
    # the textual expansion is valid: without the clash check this entry would be "proved"
    if textual is None:
        return
    plain = verify_text(tmp_path, archive("", textual), "plain.kyx")
    assert plain.status == "proved", (textual, plain.error,
                                      [(e.status, e.message) for e in plain.entries])


# (id, definitions, problem): the same shapes, nothing captured — they expand and prove
LEGITIMATE = [
    ("closed-const", "Real c() = 5;", r"\forall y (y > c() -> y > 4)"),
    ("other-binder", "Real c() = y;", r"\forall x (x = c() -> x = y)"),
    ("param-under-assign", "Real f(Real x) = x + y;", "[x := 1;] f(x) = 1 + y"),
    ("param-pred", "Bool pos(Real z) <-> z > 0;", "pos(y) -> [y := y + 1;] pos(y)"),
    ("param-forall", "Bool f(Real x) <-> \\forall y (y > x -> y + 1 > x);", "f(z)"),
    ("binder-inside-body", "Bool p() <-> \\forall y (y*y >= 0);", "[y := 1;] p()"),
    ("nested-free", "Real c() = y; Real d() = c() + 1;", "d() = y + 1"),
    ("ode-not-binding", "Real c() = y;", "x = c() -> [{x' = 1}] x >= y"),
    ("program-reads-bound", "HP a ::= { x := y; };", r"\forall y [a;] x = y"),
    ("program-writes", "HP inc ::= { y := y + 1; };", "y = 0 -> [inc; inc;] y = 2"),
    ("program-uses-closed", "Real c() = 2; HP a ::= { y := 0; x := c(); };", "[a;] x = 2"),
    ("program-before-binder", "Real c() = y; HP a ::= { x := c(); y := 0; };",
     "y = 1 -> [a;] x = 1"),
]


@pytest.mark.parametrize("case", LEGITIMATE, ids=_ids(LEGITIMATE))
def test_uses_without_capture_expand_and_prove(tmp_path, case):
    _, defs, problem = case
    result = verify_text(tmp_path, archive(defs, problem))
    assert result.status == "proved", (result.error, [(e.status, e.message) for e in result.entries])


# ── parameters are replaced without capture ──

PARAMETERS = [
    # id, definitions, problem, textual (valid) expansion, words of the message
    ("forall", r"Bool f(Real x) <-> \forall y (x < y + 1);", "f(y)", r"\forall y (y < y + 1)",
     "argument y for parameter x would be captured by the quantifier of y"),
    ("assign", "Bool g(Real x) <-> [y := 0;] x = y;", "g(y)", "[y := 0;] y = y",
     "argument y for parameter x would be captured by a program that changes y"),
    ("ode", "Bool h(Real x) <-> [{y' = -1}] x <= y;", "h(y)", "[{y' = -1}] y <= y",
     "argument y for parameter x would be captured by a program that changes y"),
    ("expression", r"Bool f(Real x) <-> \forall y (x < y + 1);", "f(2*y + z)",
     r"\forall y (2*y + z < y + 1 | y > z)",
     "argument 2*y + z for parameter x would be captured by the quantifier of y"),
]


@pytest.mark.parametrize("case", PARAMETERS, ids=_ids(PARAMETERS))
def test_parameter_capture_is_an_error(tmp_path, case):
    _, defs, problem, textual, words = case
    result = verify_text(tmp_path, archive(defs, problem))
    error = entry_error(result)
    assert error and words in error, error
    if "|" not in textual:      # the last one's textual form is not valid; it is about the message
        assert verify_text(tmp_path, archive("", textual), "p.kyx").status == "proved"


def test_parameter_changed_inside_body_is_an_error(tmp_path):
    result = verify_text(tmp_path, archive("Bool k(Real x) <-> [x := x + 1;] x > 0;", "k(1)"))
    assert "parameter x is changed by a program inside its body" in entry_error(result)


# ── expansion alone (no prover): the rule, case by case ──

c_is_y = Definitions((Definition("const", "c", (), Var("y"), line=7),))
c = Apply("c", ())


def test_expand_reports_the_definition_line():
    with pytest.raises(DefinitionError) as info:
        expand(Forall(("y",), Cmp("=", c, Var("y"))), c_is_y)
    assert info.value.line == 7
    assert "definition c" in info.value.message and "free variable y" in info.value.message


def test_a_differential_binds_every_variable():
    with pytest.raises(DefinitionError, match=r"the differential \(c\(\)\)'"):
        expand(Cmp("=", Differential(c), Var("z")), c_is_y)
    closed = Definitions((Definition("const", "k", (), Apply("two", ())),))
    assert expand(Differential(Apply("k", ())), closed) == Differential(Apply("two", ()))


def test_a_program_without_definition_binds_every_variable():
    text = archive("Real c() = y; HP a;", "[a;] c() = y")
    assert re.search("the program a has no definition", read_error(text))
    # a closed body is fine under it
    e = parse_archive(archive("Real c() = 3; HP a;", "[a;] c() = 3")).entries[0]
    assert "3" in str(e.expanded_problem())


def test_body_with_undefined_program_is_checked_too():
    # FV([a]P) for a program constant a is every variable: no binder may be around it
    assert re.search("definition p", read_error(archive("HP a; Bool p() <-> [a;] true;", "[x := 1;] p()")))
    assert parse_archive(archive("HP a; Bool p() <-> [a;] true;", "p()")).entries[0]


def test_hints_speak_of_the_states_they_annotate(tmp_path):
    """An @invariant hint means nothing (the kernel proves every use of it), so a definition
    used there is expanded as written, in the loop's or ODE's states, as KeYmaera X's own
    examples use it (``@invariant(loopinv())``); the same use outside a hint still clashes."""
    from dl.syntax import Box, Imply, Loop, Number
    loop_hint = archive("Bool J() <-> y >= 0;", "y >= 0 -> [{y := y + 1;}*@invariant(J())] y >= 0")
    [e] = parse_archive(loop_hint).entries
    problem = e.expanded_problem()
    assert isinstance(problem, Imply) and isinstance(problem.right, Box)
    assert isinstance(problem.right.program, Loop)
    assert problem.right.program.invariants == (Cmp(">=", Var("y"), Number(0)),)
    assert verify_text(tmp_path, loop_hint).entries[0].status == "proved"
    ode_hint = archive("Bool J() <-> x + y = 1;",
                       "x + y = 1 -> [{x' = y, y' = -y}@invariant(J())] x + y = 1")
    assert verify_text(tmp_path, ode_hint, "ode.kyx").entries[0].status == "proved"
    # a hint on a false Problem proves nothing: it is only tried
    false = archive("Bool J() <-> y >= 0;", "y >= 0 -> [{y := y - 1;}*@invariant(J())] y >= 0")
    assert verify_text(tmp_path, false, "false.kyx").entries[0].status != "proved"
    # outside the hint the same definition is a rigid predicate, and its capture an error
    assert re.search(r"definition J .* the program \[\{y := y \+ 1;\}\*", read_error(archive(
        "Bool J() <-> y >= 0;", "y >= 0 -> [{y := y + 1;}*@invariant(J())] J()")))
    # a definition's body is checked even when it is used only in a hint
    assert re.search(r"definition c .* definition of J: .* \[y := 1;\]", read_error(archive(
        "Real c() = y; Bool J() <-> [y := 1;] c() = 1;",
        "y >= 0 -> [{y := y + 1;}*@invariant(J())] y >= 0")))


def test_cycles_through_programs_are_reported():
    assert re.search("cyclic definition: a -> b -> a", read_error(archive("HP a ::= { b; }; HP b ::= { a; };", "[a;] true")))


def test_first_clash_in_text_order_is_reported():
    text = archive("Real c() = y; Real d() = x;", r"\forall x (d() = x) & \forall y (c() = y)")
    assert re.search("definition d .* variable x", read_error(text))


# ── through the command line: an error, exit code 2 at most, never PROVED ──

def test_cli_reports_a_capture_as_an_error(tmp_path):
    p = tmp_path / "capture.kyx"
    p.write_text(archive("Real c() = y;", r"\forall y (c() = y)"))
    out = subprocess.run([sys.executable, str(ROOT / "cli.py"), "verify", str(p)],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode != 0
    text = out.stdout + out.stderr
    assert "PROVED" not in text.upper().replace("NOT PROVED", "")
    assert "capture.kyx:3:" in text and "definition c" in text and "Traceback" not in text
