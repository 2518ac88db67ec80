"""``--entry-budget N``: at most N proof steps per entry (dl.tactics.budget) — deterministic,
shared by the tactic, the fallback to auto and auto's scratch proofs; over it, an entry is
open with the reason "entry budget", never proved."""
import json

import pytest

import dl.cli as cli
from dl.parse import parse_archive
from dl.tactics.budget import ENTRY_BUDGET, BudgetExhausted, StepBudget
from dl.verify import verify_entry, verify_entry_with_tactic

pytestmark = pytest.mark.usefixtures("shared_answers")

BALL = '''ArchiveEntry "ball"
ProgramVariables Real x, v, g; End.
Problem x >= 0 & g > 0 & v = 0 -> [{{x' = v, v' = -g & x >= 0}; ?x = 0; v := -v/2;}*] x >= 0 End.
Tactic "t" implyR(1); loop("x >= 0 & g > 0", 1); <(QE, QE, auto) End.
End.
'''
WRONG_FIRST = BALL.replace('loop("x >= 0 & g > 0", 1)', 'loop("x >= 1", 1)')


@pytest.fixture
def budget():
    def set_limit(n):
        ENTRY_BUDGET.limit = n
    yield set_limit
    ENTRY_BUDGET.limit = None


def _entry(text=BALL):
    return parse_archive(text, "t.kyx").entries[0]


def test_step_budget_counts_and_refuses_bad_limits():
    b = StepBudget(2)
    b.spend()
    b.spend()
    with pytest.raises(BudgetExhausted, match="2 steps"):
        b.spend()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError):
            StepBudget(bad)


def test_a_tiny_budget_leaves_the_entry_open_never_proved(budget):
    budget(3)
    r = verify_entry_with_tactic(_entry(), filename="t.kyx")
    assert r.status == "open" and "entry budget: 3 steps used up" in r.message
    r = verify_entry(_entry())                                   # auto alone, too
    assert r.status == "open" and "entry budget" in r.message


def test_enough_budget_proves_and_the_steps_are_the_same_every_run(budget):
    budget(100_000)
    spent = []
    for _ in range(2):
        r = verify_entry_with_tactic(_entry(), filename="t.kyx")
        assert r.status == "proved", r.message
        spent.append(r.session.budget.spent)
    assert spent[0] == spent[1] > 0
    # exactly that many steps suffice, one fewer does not
    budget(spent[0])
    assert verify_entry_with_tactic(_entry(), filename="t.kyx").status == "proved"
    budget(spent[0] - 1)
    assert verify_entry_with_tactic(_entry(), filename="t.kyx").status == "open"


def test_the_fallback_to_auto_spends_from_the_same_budget(budget):
    budget(100_000)
    alone = verify_entry(_entry())
    assert alone.status == "proved"
    need = alone.session.budget.spent
    # the wrong invariant fails after some steps; auto then has fewer than it needs
    budget(need)
    r = verify_entry_with_tactic(_entry(WRONG_FIRST), filename="t.kyx")
    assert r.status == "open" and "entry budget" in r.message


def test_cli_entry_budget(tmp_path, capsys):
    p = tmp_path / "ball.kyx"
    p.write_text(BALL)
    assert cli.main(["verify", str(p), "--entry-budget", "0", "--no-cache"]) == 2
    capsys.readouterr()
    assert cli.main(["verify", str(p), "--entry-budget", "2", "--no-cache", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    (entry,) = doc["entries"]
    assert entry["status"] == "open" and "entry budget" in entry["message"]
    assert cli.main(["verify", str(p), "--entry-budget", "100000", "--no-cache", "-q"]) == 0
    assert ENTRY_BUDGET.limit is None              # the run's setting does not leak
