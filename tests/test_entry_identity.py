"""Entries are identified by their position in the file, everywhere: plan, work items, jobs,
--recheck, JSON, JUnit, shards and `report merge`.  Also per-entry input errors.

The archives with two entries of one name are built directly (the reader is patched to hand
them over), so these tests catch a name lookup even when the reader rejects duplicate names.
"""
import dataclasses
import json
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import pytest

import dl.cli as cli
import dl.verify
from conftest import validate_report
from dl import gate
from dl.parse import parse_archive

TRUE_THEN_FALSE = """ArchiveEntry "one"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.

ArchiveEntry "two"
ProgramVariables Real x; End.
Problem x = 1 -> x > 5 End.
End.
"""

FALSE_THEN_TRUE = TRUE_THEN_FALSE.replace("x > 0", "x > 9").replace("x > 5", "x > -1")


def _same_name_archive(text: str, name: str = "A"):
    """The entries of ``text``, all renamed ``name`` — as an archive object the reader would
    return if it accepted duplicate names."""
    entries = tuple(dataclasses.replace(e, name=name) for e in parse_archive(text).entries)
    return SimpleNamespace(entries=entries, shared_definitions=(), filename="dup.kyx")


@pytest.fixture
def duplicate_file(tmp_path, monkeypatch):
    """A file whose two entries are both named A: the first true, the second false."""
    path = tmp_path / "dup.kyx"
    path.write_text(TRUE_THEN_FALSE)
    archives = {str(path): _same_name_archive(TRUE_THEN_FALSE)}
    real = dl.verify.parse_archive

    def patched(text, filename="<string>"):
        for p, arch in archives.items():
            if filename.endswith("dup.kyx") or filename == p:
                return arch
        return real(text, filename)
    monkeypatch.setattr(dl.verify, "parse_archive", patched)
    return path


def _entries(results):
    return [(e.index, e.name, e.status) for r in results for e in r.entries]


def test_the_patched_reader_really_hands_over_two_entries_named_A(duplicate_file):
    items, errors = gate.plan([str(duplicate_file)])
    assert not errors
    assert [(it.entry, it.position) for it in items] == [("A", 0), ("A", 1)]


@pytest.mark.parametrize("jobs, recheck", [(1, False), (2, False), (1, True)])
def test_two_entries_of_one_name_keep_their_own_verdicts(duplicate_file, jobs, recheck):
    items, errors = gate.plan([str(duplicate_file)])
    results = gate.run(items, errors, jobs=jobs, recheck=recheck)
    got = _entries(results)
    assert got[0] == (0, "A", "proved")
    assert got[1][:2] == (1, "A") and got[1][2] in ("refuted", "open"), got


def test_order_does_not_matter_false_first(tmp_path, monkeypatch):
    path = tmp_path / "dup.kyx"
    path.write_text(FALSE_THEN_TRUE)
    arch = _same_name_archive(FALSE_THEN_TRUE)
    monkeypatch.setattr(dl.verify, "parse_archive", lambda text, filename="": arch)
    results = gate.run(*gate.plan([str(path)]))
    got = _entries(results)
    assert got[0][2] in ("refuted", "open") and got[1][2] == "proved", got


def test_json_and_text_report_carry_positions(duplicate_file, tmp_path, capsys):
    out = tmp_path / "r.json"
    code = cli.main(["verify", str(duplicate_file), "--json", str(out), "--no-cache"])
    assert code == 1
    doc = validate_report(json.loads(out.read_text()))
    assert [(e["index"], e["name"]) for e in doc["entries"]] == [(0, "A"), (1, "A")]
    assert doc["entries"][0]["status"] == "proved"
    assert doc["entries"][1]["status"] != "proved"
    assert doc["entries"][0]["problem"] != doc["entries"][1]["problem"]
    text = capsys.readouterr().out
    assert "#0 A" in text and "#1 A" in text


def test_entry_option_selects_every_entry_of_that_name(duplicate_file, tmp_path):
    out = tmp_path / "r.json"
    code = cli.main(["verify", str(duplicate_file), "--entry", "A", "--json", str(out),
                     "--no-cache", "-q"])
    assert code == 1
    doc = validate_report(json.loads(out.read_text()))
    assert [e["index"] for e in doc["entries"]] == [0, 1]
    assert [e["status"] == "proved" for e in doc["entries"]] == [True, False]


def test_shards_then_merge_keep_both_entries(duplicate_file, tmp_path):
    outs = []
    for k in (1, 2):
        out = tmp_path / f"s{k}.json"
        cli.main(["verify", str(duplicate_file), "--shard", f"{k}/2", "--json", str(out),
                  "-q", "--no-cache"])
        outs.append(str(out))
    merged = tmp_path / "m.json"
    junit = tmp_path / "m.xml"
    assert cli.main(["report", "merge", outs[1], outs[0], "-o", str(merged),
                     "--junit", str(junit)]) == 1
    doc = validate_report(json.loads(merged.read_text()))
    entries = doc["files"][0]["entries"]
    assert [(e["index"], e["name"]) for e in entries] == [(0, "A"), (1, "A")]
    assert [e["status"] == "proved" for e in entries] == [True, False]
    cases = ET.parse(junit).getroot().findall(".//testcase")
    assert len(cases) == 2 and len({c.get("name") for c in cases}) == 2
    assert [c.find("properties/property[@name='index']").get("value") for c in cases] == ["0", "1"]
    assert cases[0].find("failure") is None and cases[1].find("failure") is not None


def test_merge_refuses_reports_that_disagree_about_one_position(duplicate_file, tmp_path):
    out = tmp_path / "r.json"
    cli.main(["verify", str(duplicate_file), "--json", str(out), "-q", "--no-cache"])
    doc = json.loads(out.read_text())
    forged = json.loads(out.read_text())
    forged["entries"][1]["status"] = "proved"
    with pytest.raises(ValueError, match="altered"):      # the signature sees the edit
        gate.merge([doc, forged])
    from dl.report.signing import sign
    with pytest.raises(ValueError, match="obligation .* is not proved"):
        gate.merge([doc, sign(forged)])       # a dl holding the key: the content check
    for o in forged["entries"][1]["obligations"]:
        o["status"] = "proved"
    forged = sign(forged)                     # consistent in itself: the reports disagree
    with pytest.raises(ValueError, match="disagree about entry 1"):
        gate.merge([doc, forged])
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(doc))
    b.write_text(json.dumps(forged))
    assert cli.main(["report", "merge", str(a), str(b)]) == 2


def test_merge_refuses_reports_without_positions(tmp_path):
    old = {"file": "m.kyx", "entries": [{"name": "A", "status": "proved", "seconds": 0,
                                         "message": "", "obligations": []}]}
    with pytest.raises(ValueError, match="schema_version"):
        gate.merge([old])


def test_real_file_with_a_duplicate_name_is_never_two_proofs(tmp_path):
    """Through the real reader: either it rejects the file with file:line:col, or both
    entries come out, each with its own verdict."""
    path = tmp_path / "dup.kyx"
    path.write_text(TRUE_THEN_FALSE.replace('"two"', '"one"'))
    results = gate.run(*gate.plan([str(path)]))
    if results[0].error:
        assert "dup.kyx:" in results[0].error
    else:
        assert [(e.index, e.status == "proved") for e in results[0].entries] == \
            [(0, True), (1, False)]


# ───────────────────────────── per-entry input errors ─────────────────────────────

def _with_error(entry, message):
    """An entry as the reader marks a malformed one (``Entry.error``)."""
    entry = dataclasses.replace(entry)
    object.__setattr__(entry, "error", message)
    return entry


@pytest.mark.parametrize("bad", [0, 1])
def test_an_entry_with_an_input_error_is_an_error_and_the_others_are_verified(
        tmp_path, monkeypatch, bad):
    path = tmp_path / "mixed.kyx"
    path.write_text(TRUE_THEN_FALSE)
    entries = list(parse_archive(TRUE_THEN_FALSE).entries)
    entries[bad] = _with_error(entries[bad], f"{path}:{3 + 5 * bad}:9: unexpected token")
    arch = SimpleNamespace(entries=tuple(entries), shared_definitions=(), filename=str(path))
    monkeypatch.setattr(dl.verify, "parse_archive", lambda text, filename="": arch)
    # each entry is proved in a child process of its own (dl.pipeline.isolate): attempts
    # are counted in a file, which the children share with this process
    attempts = tmp_path / "attempts"
    real_auto = dl.verify.auto

    def counted(s):
        with open(attempts, "a") as fh:
            fh.write("attempt\n")
        return real_auto(s)
    monkeypatch.setattr(dl.verify, "auto", counted)
    results = gate.run(*gate.plan([str(path)]))
    attempted = attempts.read_text().splitlines() if attempts.exists() else []
    got = results[0].entries
    assert got[bad].status == "error" and got[bad].input_error
    assert f"{3 + 5 * bad}:9: unexpected token" in got[bad].message
    assert got[bad].obligations == [] and got[bad].index == bad
    other = got[1 - bad]
    assert other.status == ("refuted" if bad == 0 else "proved")
    assert len(attempted) == 1          # no proof attempted for the malformed entry
    assert cli.exit_code(results) == 2  # an input error decides the exit code


def test_exit_code_rule_for_a_file_that_mixes_good_and_bad_entries(tmp_path, monkeypatch,
                                                                    capsys):
    path = tmp_path / "mixed.kyx"
    text = TRUE_THEN_FALSE.replace("x > 5", "x > -3")      # both entries true
    path.write_text(text)
    entries = list(parse_archive(text).entries)
    arch_ok = SimpleNamespace(entries=tuple(entries))
    arch_bad = SimpleNamespace(entries=(entries[0], _with_error(entries[1], "m.kyx:8:1: bad")))
    monkeypatch.setattr(dl.verify, "parse_archive", lambda t, f="": arch_ok)
    assert cli.main(["verify", str(path), "-q", "--no-cache"]) == 0
    monkeypatch.setattr(dl.verify, "parse_archive", lambda t, f="": arch_bad)
    out = tmp_path / "r.json"
    assert cli.main(["verify", str(path), "-q", "--no-cache", "--json", str(out)]) == 2
    doc = validate_report(json.loads(out.read_text()))
    assert [(e["status"], e["input_error"]) for e in doc["entries"]] == \
        [("proved", False), ("error", True)]
    assert doc["entries"][1]["problem"] is None
