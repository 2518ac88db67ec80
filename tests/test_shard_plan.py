"""`dl report merge` must not turn an incomplete set of shard reports into a green report.

Found by the red team: the JSON recorded neither the shard nor the size of the plan, so a CI
job whose shard 2/2 crashed merged shard 1/2 alone and exited 0.  Every report now carries its
plan record (shard, number of planned entries, digest of their (file, position) list)."""
import json

import pytest

import dl.cli as cli
from dl import gate
from dl.report.signing import sign
from tests.conftest import validate_report

# z3 is asked each distinct question once per test process (conftest.shared_answers); every
# test reads the ``shards`` runs, so they run on one xdist worker and the runs are made once
pytestmark = [pytest.mark.usefixtures("shared_answers"), pytest.mark.xdist_group("shard-plan")]

TARGETS = ["simple1", "simple2", "bounding_circles"]      # small models: 3+ entries


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    d = tmp_path_factory.mktemp("shards")
    outs = []
    for k in (1, 2):
        out = d / f"s{k}.json"
        assert cli.main(["verify", *TARGETS, "--shard", f"{k}/2", "--json", str(out), "-q",
                         "--no-cache"]) == 0
        outs.append(out)
    return [json.loads(o.read_text()) for o in outs], outs


def test_each_shard_report_names_its_plan(shards):
    (one, two), _ = shards
    assert one["plan"]["shard"] == [1, 2] and two["plan"]["shard"] == [2, 2]
    assert one["plan"]["digest"] == two["plan"]["digest"]
    found = sum(len(f["entries"]) for d in (one, two) for f in d["files"])
    assert one["plan"]["entries"] == found >= 3
    validate_report(one)


def test_a_missing_shard_is_an_error_not_a_green_report(shards, tmp_path, capsys):
    (one, _), (path_one, _) = shards
    with pytest.raises(ValueError, match="shard 2/2 missing"):
        gate.merge([one])
    assert cli.main(["report", "merge", str(path_one), "-o", str(tmp_path / "m.json")]) == 2
    assert "shard 2/2 missing" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists()


def test_a_report_with_an_entry_cut_out_is_refused(shards):
    (one, two), _ = shards
    cut = json.loads(json.dumps(two))
    for f in cut["files"]:
        if f["entries"]:
            f["entries"].pop()
            break
    with pytest.raises(ValueError, match="altered"):        # the signature sees it first
        gate.merge([one, cut])
    with pytest.raises(ValueError, match="entries but their plan has"):     # and the plan
        gate.merge([one, sign(cut)])


def test_reports_of_different_plans_are_not_shards_of_one_run(shards, tmp_path):
    (one, _), _ = shards
    other = tmp_path / "other.json"
    assert cli.main(["verify", "simple1", "--shard", "2/2", "--json", str(other), "-q",
                     "--no-cache"]) == 0
    with pytest.raises(ValueError, match="different plans"):
        gate.merge([one, json.loads(other.read_text())])


def test_a_report_without_a_plan_record_is_refused(shards):
    (one, two), _ = shards
    bare = {k: v for k, v in two.items() if k != "plan"}
    with pytest.raises(ValueError, match="no plan record"):
        gate.merge([one, sign(bare)])


def test_complete_shards_merge_and_the_merge_is_itself_a_complete_plan(shards, tmp_path):
    _, (a, b) = shards
    merged = tmp_path / "m.json"
    assert cli.main(["report", "merge", str(b), str(a), "-o", str(merged)]) == 0
    doc = validate_report(json.loads(merged.read_text()))
    assert doc["plan"]["shard"] == [1, 1]
    assert len(gate.merge([doc])) == len(doc["files"])
