"""Names KeYmaera X archives use without declaring them: ``t_``, its ODE solver's duration
(dl.parse.parser.IMPLICIT_VARIABLES); any other undeclared name stays an error."""
import pytest

from dl.parse import parse_archive
from dl.verify import verify_entry

pytestmark = pytest.mark.usefixtures("shared_answers")


def _entry(problem: str, decls: str = "Real x;", defs: str = ""):
    text = (f'ArchiveEntry "t"\n{defs}ProgramVariables {decls} End.\n'
            f"Problem {problem} End.\nEnd.\n")
    return parse_archive(text, "t.kyx").entries[0]


def test_t_underscore_is_declared_implicitly_and_proves_as_a_variable():
    e = _entry("x >= 0 -> [t_ := 0; {x' = 1, t_' = 1 & t_ <= 1}] x >= 0")
    assert e.error is None
    assert verify_entry(e).status == "proved"


def test_t_underscore_is_a_variable_so_a_false_claim_about_it_is_not_proved():
    e = _entry("x >= 0 -> [t_ := 0; {x' = -1, t_' = 1}] x >= 0")
    assert e.error is None
    assert verify_entry(e).status != "proved"
    assert verify_entry(_entry("t_ > 0")).status != "proved"      # any value: not valid


def test_other_undeclared_names_stay_errors():
    for name in ("s_", "t", "y_"):
        e = _entry(f"x >= 0 -> [{name} := 0;] x >= 0")
        assert e.error and f"undeclared variable {name}" in e.error


def test_a_definition_named_t_underscore_still_wins():
    e = _entry("t_ > 0", defs="Definitions Real t_ = 1; End.\n")
    assert e.error is None
    assert verify_entry(e).status == "proved"
