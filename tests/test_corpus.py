"""The textbook corpora: every valid statement is proved from its annotations; no false
statement is proved, and each one fails at an obligation that says why.

Each file is verified once per test process with the default budget (``conftest.verified``),
shared with its pinned status in test_statuses.py (the same worker runs both).  For a false
statement the default budget is the one it always had (a 5 s timeout and the default 10 s
give the same z3 resource limit, ``z3bridge.budget``); for a valid one it is half the 20 s
budget it had, so "proved" here is the stronger claim."""
import re
from pathlib import Path

import pytest

from conftest import shares_proof, verified

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

CORPUS = Path(__file__).resolve().parent / "corpus"
VALID = sorted((CORPUS / "valid").glob("*.kyx"))
FALSE = sorted((CORPUS / "false").glob("*.kyx"))


def test_corpora_are_big_enough():
    assert len(VALID) >= 30 and len(FALSE) >= 30


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=shares_proof(p))
                                  for p in VALID])
def test_valid_statement_is_proved(path):
    result = verified(path)
    assert not result.error, result.error
    assert result.entries
    for e in result.entries:
        assert e.status == "proved", f"{e.name}: {e.message}"
        assert all(o.status == "proved" for o in e.obligations)


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem, marks=shares_proof(p))
                                  for p in FALSE])
def test_false_statement_is_never_proved(path):
    result = verified(path)
    assert not result.error, result.error
    assert result.entries
    for e in result.entries:
        assert e.status in ("open", "refuted"), f"{e.name} must not be proved: {e.status}"
        assert e.message, "an unproved entry says why"
        expected = re.search(r"Expected failure:\s*(.+)", path.read_text())
        if expected:
            failing = [o.label for o in e.obligations if o.status != "proved"]
            want = expected.group(1).strip().rstrip("*/").strip()
            assert any(want in label for label in failing) or want in e.message, \
                f"expected a failure at {want!r}; failing: {failing}; message: {e.message}"
