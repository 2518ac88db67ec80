"""Red team, the CI layer: shards run on two versions of a file are not one plan.

The plan record's digest named each work item's file and position but not the file's
content.  A CI job re-run after a push (shard 1/2 on the old commit, shard 2/2 on the new one)
merged into one green report: shard 1's ``proved`` for the old, true text of entry 0 stood
for the new, false one, which nobody proved.  The digest now covers the file's content.
"""
import json

import pytest

import cli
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
