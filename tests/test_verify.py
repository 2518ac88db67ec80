"""The verifier believes only the kernel, about the entry's own problem."""
from dl.kernel import Provable
from dl.parse import parse_archive, parse_formula
from dl.verify import RECHECK, verify_entry

ENTRY = parse_archive('ArchiveEntry "e"\nProgramVariables Real x; End.\n'
                      "Problem x>=0 -> [{x'=-1}]x>=0 End.\nEnd.\n").entries[0]


def test_a_script_that_swaps_in_another_proof_is_not_believed():
    def cheat(s):
        # prove something else (trivially true) and put it in the session's place
        other = Provable.start(parse_formula("x>=0 -> x>=0")).apply(0, "implyR", 1) \
            .apply(0, "close", -1, 1)
        s.provable = other
    result = verify_entry(ENTRY, cheat)
    assert result.status == "error"
    assert "not the entry's problem" in result.message


def test_recheck_replays_the_recorded_proof():
    entry = parse_archive('ArchiveEntry "ok"\nProgramVariables Real x; End.\n'
                          "Problem x>=0 -> [{x'=2}]x>=0 End.\nEnd.\n").entries[0]
    RECHECK.enabled = True
    try:
        result = verify_entry(entry)
    finally:
        RECHECK.enabled = False
    assert result.status == "proved" and "re-checked" in result.method


# ───────────────────────────── say what was proved ─────────────────────────────

import hashlib  # noqa: E402
import json  # noqa: E402

import dl.cli as cli  # noqa: E402
from conftest import validate_report  # noqa: E402
from dl.kernel import Sequent  # noqa: E402
from dl.verify import verify_file  # noqa: E402

WITH_DEFS = """ArchiveEntry "defs"
Definitions
  Real lo() = 2;
  Bool safe(Real v) <-> v >= lo();
End.
ProgramVariables Real x; End.
Problem x >= 3 -> [{x' = 1}]safe(x) End.
End.

ArchiveEntry "plain"
ProgramVariables Real y; End.
Problem y > 0 -> y >= 0 End.
End.
"""


def test_json_says_which_expanded_problem_was_proved(tmp_path):
    path = tmp_path / "d.kyx"
    path.write_text(WITH_DEFS)
    out = tmp_path / "r.json"
    assert cli.main(["verify", str(path), "--json", str(out), "-q", "--no-cache"]) == 0
    doc = validate_report(json.loads(out.read_text()))
    archive = parse_archive(WITH_DEFS)
    for i, (e, entry) in enumerate(zip(doc["entries"], archive.entries)):
        assert e["index"] == i and e["status"] == "proved"
        assert parse_formula(e["problem"]) == entry.expanded_problem()
        assert e["problem_sha256"] == hashlib.sha256(e["problem"].encode()).hexdigest()
    assert "lo()" not in doc["entries"][0]["problem"] and "safe(" not in doc["entries"][0]["problem"]
    assert doc["entries"][0]["problem_sha256"] != doc["entries"][1]["problem_sha256"]


def test_the_problem_reported_is_the_kernels_conclusion(tmp_path):
    path = tmp_path / "d.kyx"
    path.write_text(WITH_DEFS)
    result = verify_file(path)
    for e in result.entries:
        assert e.status == "proved"
        assert e.session.provable.conclusion == Sequent((), (parse_formula(e.problem),))


def test_text_report_prints_the_digest(tmp_path, capsys):
    path = tmp_path / "d.kyx"
    path.write_text(WITH_DEFS)
    cli.main(["verify", str(path), "--no-cache"])
    out = capsys.readouterr().out
    digests = [e.problem_sha256 for e in verify_file(path).entries]
    assert all(f"sha256:{d[:16]}" in out for d in digests)


def test_proving_the_unexpanded_problem_is_not_proving_the_entry():
    entry = parse_archive('ArchiveEntry "u"\nDefinitions Bool p() <-> 1 > 2; End.\n'
                          "ProgramVariables Real x; End.\nProblem p() -> p() End.\nEnd.\n"
                          ).entries[0]
    assert entry.problem != entry.expanded_problem()

    def unexpanded(s):
        # a closed kernel proof, of the problem as written (definitions not expanded)
        s.provable = Provable.start(entry.problem).apply(0, "implyR", 1).apply(0, "close", -1, 1)
        assert s.provable.proved
    result = verify_entry(entry, unexpanded)
    assert result.status == "error" and "not the entry's problem" in result.message
    assert parse_formula(result.problem) == entry.expanded_problem()


def test_open_and_refuted_entries_also_say_what_they_are_about():
    entry = parse_archive('ArchiveEntry "f"\nProgramVariables Real x; End.\n'
                          "Problem x = 1 -> x > 5 End.\nEnd.\n").entries[0]
    result = verify_entry(entry)
    assert result.status == "refuted"
    assert parse_formula(result.problem) == entry.expanded_problem()
