"""The warm ``dl verify`` path (issue 14): what it no longer repeats, and that nothing it
skips weakens a check.  Speed itself is measured in ``bench/speed.py warm``, never here.

* The plan's parsed archive is handed to the run: ``dl verify`` reads and parses each file
  once, and the run proves exactly the entries the plan listed (not whatever the file holds
  by the time the run gets to it).
"""
import json
from pathlib import Path

import pytest

import cli
import dl.verify
from dl import gate

TWO = """ArchiveEntry "one"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.

ArchiveEntry "two"
ProgramVariables Real x; End.
Problem x = 2 -> x > 1 End.
End.
"""


@pytest.fixture
def parses(monkeypatch):
    """Every call of the archive reader's parser, as (filename, text)."""
    calls = []
    real = dl.verify.parse_archive

    def counted(text, filename="<string>"):
        calls.append((filename, text))
        return real(text, filename)
    monkeypatch.setattr(dl.verify, "parse_archive", counted)
    return calls


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_dl_verify_parses_each_file_once(tmp_path, parses, jobs):
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    assert cli.main(["verify", str(path), "-q", "--no-cache", "--jobs", jobs]) == 0
    # the plan's read, and no other
    assert [Path(f).resolve() for f, _ in parses] == [path.resolve()]


def test_the_run_proves_the_entries_the_plan_read(tmp_path):
    """The file is replaced by a false one between plan and run: the run still proves the
    planned text (and says so in its problem), never a mix of the two versions."""
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    archives: dict = {}
    items, errors = gate.plan([str(path)], archives)
    planned = [e.expanded_problem() for e in archives[items[0].model].entries]
    path.write_text(TWO.replace("x > 0", "x > 5").replace("x > 1", "x > 7"))
    results = gate.run(items, errors, archives=archives)
    entries = results[0].entries
    assert [e.status for e in entries] == ["proved", "proved"]
    assert [e.problem for e in entries] == [dl.verify.problem_text(p) for p in planned]
    # without the plan's archives the run reads the file again: the new, false text
    again = gate.run(items, errors)
    assert [e.status for e in again[0].entries] != ["proved", "proved"]


def test_the_plan_archives_reach_the_workers(tmp_path, parses):
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    archives: dict = {}
    items, errors = gate.plan([str(path)], archives)
    one = gate.run(items, errors, archives=archives)
    two = gate.run(items, errors, jobs=2, archives=archives)
    assert len(parses) == 1
    assert [(e.index, e.status, e.problem_sha256) for e in one[0].entries] == \
        [(e.index, e.status, e.problem_sha256) for e in two[0].entries]


def test_json_report_of_a_run_with_the_plan_archive(tmp_path, parses):
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    out = tmp_path / "r.json"
    assert cli.main(["verify", str(path), "-q", "--no-cache", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [(e["index"], e["status"]) for e in doc["entries"]] == [(0, "proved"), (1, "proved")]
    assert len(parses) == 1
