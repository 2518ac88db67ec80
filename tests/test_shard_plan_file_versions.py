"""Shards run on two versions of a file are not one plan (found by a red-team review).

The plan record's digest named each work item's file and position but not the file's
content.  A CI job re-run after a push (shard 1/2 on the old commit, shard 2/2 on the new one)
merged into one green report: shard 1's ``proved`` for the old, true text of entry 0 stood
for the new, false one, which nobody proved.  The digest now covers the file's content.
"""
import json

import pytest

import dl.cli as cli
from dl import gate

TRUE_ENTRY = 'ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
# false: x = 1/2 satisfies x > 0 but not x > 1
FALSE_ENTRY = 'ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'
OTHER = 'ArchiveEntry "b"\nProgramVariables Real y; End.\nProblem y^2 >= 0 End.\nEnd.\n'


def _shard(path, k, out):
    cli.main(["verify", str(path), "--shard", f"{k}/2", "--json", str(out), "-q", "--no-cache"])
    return json.loads(out.read_text())


def test_shards_of_two_versions_of_a_file_do_not_merge(tmp_path):
    model = tmp_path / "m.kyx"
    model.write_text(TRUE_ENTRY + OTHER)
    one = _shard(model, 1, tmp_path / "s1.json")         # entry 0, the true text: proved
    assert [e["status"] for f in one.get("files", [one]) for e in f["entries"]] == ["proved"]
    model.write_text(FALSE_ENTRY + OTHER)                  # the push: entry 0 is now false
    two = _shard(model, 2, tmp_path / "s2.json")           # entry 1 only
    assert one["plan"]["digest"] != two["plan"]["digest"]
    with pytest.raises(ValueError, match="different plans"):
        gate.merge([one, two])


def test_shards_of_one_version_still_merge(tmp_path):
    model = tmp_path / "m.kyx"
    model.write_text(TRUE_ENTRY + OTHER)
    one = _shard(model, 1, tmp_path / "s1.json")
    two = _shard(model, 2, tmp_path / "s2.json")
    merged = gate.merge([one, two])
    assert [e.status for r in merged for e in r.entries] == ["proved", "proved"]


def test_the_plan_digest_is_of_the_bytes_that_were_parsed(tmp_path, monkeypatch):
    # plan() parsed the file and plan_record() read it again for the digest: a file replaced
    # in between gave a shard the digest of one version and the proofs of another, so it
    # merged with shards run on the other version
    from dl import gate
    from dl.digest import sha256
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "m.kyx"
    old = 'ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
    path.write_text(old, encoding="utf-8")
    archives, contents = {}, {}
    items, errors = gate.plan([str(path)], archives, contents)
    assert not errors and list(contents) == [items[0].model]
    assert contents[items[0].model] == sha256(old.encode()).hexdigest()
    parsed = gate.plan_record(items, None, contents)
    path.write_text(old.replace("x > 1", "x > -1"), encoding="utf-8")
    assert gate.plan_record(items, None, contents) == parsed       # what was parsed
    assert gate.plan_record(items, None)["digest"] != parsed["digest"]  # read again: changed


def test_a_file_read_from_bytes_reads_as_read_text_did(tmp_path):
    # universal newlines and the BOM, as Path.read_text(encoding="utf-8-sig") gave
    from dl.verify import read_archive
    text = ('\ufeffArchiveEntry "a"\r\nProgramVariables Real x; End.\rProblem x > 1\r\n'
            '-> x > 0 End.\nEnd.\r\n')
    crlf, plain = tmp_path / "crlf.kyx", tmp_path / "plain.kyx"
    crlf.write_bytes(text.encode("utf-8"))
    plain.write_text(text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n"),
                     encoding="utf-8", newline="\n")
    (a, err_a), (b, err_b) = read_archive(crlf), read_archive(plain)
    assert err_a is None and err_b is None
    assert a.entries[0].problem == b.entries[0].problem
    bad = tmp_path / "bad.kyx"
    bad.write_bytes(b"ArchiveEntry \"a\" \xff End.")
    _, err = read_archive(bad)
    assert "not UTF-8 text" in err.error
