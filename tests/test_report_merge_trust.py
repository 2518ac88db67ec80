"""`dl report merge` cannot be forged silently: shard reports are signed (dl.report.signing),
the merge refuses unsigned, altered or foreign-key reports, and re-checks what it can without
proving (statuses against obligations, digests against problems, problems against the model
files at hand).  What it still takes on trust is said in the merged report and docs/ci.md.

The reproducer (#21): flipping refuted/open/error entries to "proved" in shard reports gave a
green merged report, exit 0."""
import json

import pytest

import dl.cli as cli
from conftest import validate_report
from dl import gate
from dl.report.signing import ENV, sign

PROVED = 'ArchiveEntry "p"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
REFUTED = 'ArchiveEntry "r"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'
OPEN = ('ArchiveEntry "o"\nProgramVariables Real x; End.\n'
        "Problem x >= 0 -> [{x' = -1}] x >= 0 End.\nEnd.\n")


@pytest.fixture
def shards(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.kyx").write_text(PROVED + REFUTED + OPEN)
    paths = []
    for k in (1, 2):
        out = tmp_path / f"s{k}.json"
        assert cli.main(["verify", "m.kyx", "--shard", f"{k}/2", "--json", str(out), "-q",
                         "--no-cache"]) == 1
        paths.append(out)
    return paths


def _merge(paths, tmp_path) -> int:
    return cli.main(["report", "merge", *map(str, paths), "-o", str(tmp_path / "all.json")])


def _flip_to_proved(path):
    """What the reproducer did: every entry proved, obligations too, by hand."""
    doc = json.loads(path.read_text())
    for f in doc.get("files", [doc]):
        for e in f["entries"]:
            e["status"], e["message"] = "proved", ""
            for o in e["obligations"]:
                o["status"] = "proved"
                o.pop("counterexample", None)
    path.write_text(json.dumps(doc))
    return doc


def test_untouched_shards_merge_with_their_verdicts(shards, tmp_path):
    assert _merge(shards, tmp_path) == 1
    doc = validate_report(json.loads((tmp_path / "all.json").read_text()))
    assert [e["status"] for e in doc["files"][0]["entries"]] == ["proved", "refuted", "open"]
    assert doc["merge"]["signatures"] == "checked" and "proves nothing" in doc["merge"]["trusted"]
    assert doc["merge"]["problems_checked_against_files"] == 3
    assert "signature" in doc


def test_statuses_flipped_to_proved_by_hand_are_refused(shards, tmp_path, capsys):
    for p in shards:
        _flip_to_proved(p)
    assert _merge(shards, tmp_path) == 2
    assert "altered" in capsys.readouterr().err
    assert not (tmp_path / "all.json").exists()


def test_an_unsigned_report_is_refused(shards, tmp_path, capsys):
    doc = json.loads(shards[1].read_text())
    del doc["signature"]
    shards[1].write_text(json.dumps(doc))
    assert _merge(shards, tmp_path) == 2
    assert "not signed" in capsys.readouterr().err


def test_a_report_signed_with_another_key_is_refused(shards, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(ENV, "another secret")
    assert _merge(shards, tmp_path) == 2
    assert "another key" in capsys.readouterr().err


def test_shards_signed_with_a_shared_secret_merge_across_users(tmp_path, monkeypatch):
    # two runners: two user keys, one DL_REPORT_KEY secret
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.kyx").write_text(PROVED + PROVED.replace('"p"', '"q"'))
    monkeypatch.setenv(ENV, "the CI secret")
    paths = []
    for k in (1, 2):
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / f"runner{k}"))
        paths.append(tmp_path / f"s{k}.json")
        assert cli.main(["verify", "m.kyx", "--shard", f"{k}/2", "--json", str(paths[-1]),
                         "-q", "--no-cache"]) == 0
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "merger"))
    assert _merge(paths, tmp_path) == 0
    monkeypatch.delenv(ENV)
    assert _merge(paths, tmp_path) == 2                  # without the secret: refused


def test_a_key_holder_cannot_call_an_entry_with_an_open_obligation_proved(shards):
    # re-signed after the edit (a broken or forged dl that holds the key): the content check
    one, two = (json.loads(p.read_text()) for p in shards)
    for doc in (one, two):
        for f in doc.get("files", [doc]):
            for e in f["entries"]:
                if e["status"] != "proved":
                    e["status"] = "proved"
    with pytest.raises(ValueError, match="obligation .* is not proved"):
        gate.merge([sign(one), sign(two)])


def test_a_digest_that_is_not_its_problems_is_refused(shards):
    one, two = (json.loads(p.read_text()) for p in shards)
    entry = (one.get("files", [one]))[0]["entries"][0]
    entry["problem_sha256"] = "0" * 64
    with pytest.raises(ValueError, match="not the digest of its problem"):
        gate.merge([sign(one), two])


def test_a_problem_that_is_not_the_files_is_refused(shards, tmp_path):
    # fully consistent and signed, but about another statement than the file's entry 0
    one, two = (json.loads(p.read_text()) for p in shards)
    for doc in (one, two):
        for f in doc.get("files", [doc]):
            for e in f["entries"]:
                if e["index"] == 1:       # the refuted entry, made to look like a proved one
                    proved = json.loads(shards[0].read_text())
                    (src,) = [x for g in proved.get("files", [proved]) for x in g["entries"]
                              if x["index"] == 0]
                    e.update({k: src[k] for k in ("status", "message", "problem",
                                                  "problem_sha256", "obligations")})
    one, two = sign(one), sign(two)
    gate.merge([one, two])                                 # the reports alone look fine
    with pytest.raises(ValueError, match="another version of the file"):
        gate.merged_report([one, two], ["s1.json", "s2.json"])


def test_an_entry_moved_past_the_end_of_the_file_is_refused(shards, tmp_path):
    one, two = (json.loads(p.read_text()) for p in shards)
    (tmp_path / "m.kyx").write_text(PROVED + REFUTED)       # entry 2 is gone from the file
    with pytest.raises(ValueError, match="another version of the file"):
        gate.merged_report([one, two], ["s1.json", "s2.json"])


def test_a_merge_without_the_model_files_says_so(shards, tmp_path):
    one, two = (json.loads(p.read_text()) for p in shards)
    (tmp_path / "m.kyx").unlink()                            # a merge job without a checkout
    _, doc = gate.merged_report([one, two], ["s1.json", "s2.json"])
    assert doc["merge"]["files_not_at_hand"] == ["m.kyx"]
    assert doc["merge"]["problems_checked_against_files"] == 0
