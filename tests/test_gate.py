"""The CI gate: proof cache, sharding, parallel runs, JUnit/JSON, SMT-LIB dumps
(--changed: tests/test_gate_changed.py)."""
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import z3

import dl.cli as cli
from conftest import sharing_answers
from dl import gate
from dl.arith import z3bridge
from dl.arith.cache import ProofCache

ROOT = Path(__file__).resolve().parent.parent


def _statuses(results):
    return [(r.file, e.name, e.status, [(o.label, o.status) for o in e.obligations])
            for r in results for e in r.entries]


def _run(targets, **kw):
    items, errors = gate.plan(targets)
    return gate.run(items, errors, **kw)


def test_warm_run_asks_z3_nothing(tmp_path):
    cache = str(tmp_path / "cache")
    cold = _run(["intermediate", "simple2"], cache_dir=cache)
    before = z3bridge.settings.asked
    warm = _run(["intermediate", "simple2"], cache_dir=cache)
    assert z3bridge.settings.asked == before, "a warm run must not call z3"
    assert _statuses(cold) == _statuses(warm)
    assert all(o.reason == "proof cache" for r in warm for e in r.entries for o in e.obligations)


def test_damaged_or_edited_cache_entries_are_ignored(tmp_path):
    cache_dir = tmp_path / "cache"
    _run(["simple2"], cache_dir=str(cache_dir))
    files = sorted(cache_dir.glob("*/*.json"))
    assert files
    # edit one entry's obligation text (keeping the JSON valid), truncate another
    rec = json.loads(files[0].read_text())
    rec["obligation"] = rec["obligation"] + " & 1 = 2"
    files[0].write_text(json.dumps(rec))
    files[1].write_text(files[1].read_text()[:20])
    before = z3bridge.settings.asked
    results = _run(["simple2"], cache_dir=str(cache_dir))
    assert z3bridge.settings.asked - before == 2, "exactly the two damaged entries are re-proved"
    assert all(e.status == "proved" for r in results for e in r.entries)


def test_cache_never_says_proved_for_a_different_obligation(tmp_path):
    cache = ProofCache(tmp_path)
    cache.store("x >= 0", "z3", z3bridge.SOLVER_VERSION, 10.0, 0.1)
    assert cache.lookup("x >= 0", "z3", z3bridge.SOLVER_VERSION, 10.0)
    assert not cache.lookup("x > 0", "z3", z3bridge.SOLVER_VERSION, 10.0)
    assert not cache.lookup("x >= 0", "z3", "0.0.0", 10.0)         # other solver version
    assert not cache.lookup("x >= 0", "z3", z3bridge.SOLVER_VERSION, 5.0)  # other timeout
    # a forged entry without the right MAC is rejected
    key = ProofCache.key_for("x > 0", "z3", z3bridge.SOLVER_VERSION, 10.0)
    path = cache._path(key)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"format": 1, "key": key, "obligation": "x > 0", "solver": "z3",
                                "version": z3bridge.SOLVER_VERSION, "timeout": 10.0,
                                "status": "valid", "mac": "0" * 64}))
    assert not cache.lookup("x > 0", "z3", z3bridge.SOLVER_VERSION, 10.0)
    assert str(path) in cache.stats.rejected


def test_editing_one_invariant_reproves_only_what_depends_on_it(tmp_path):
    cache = str(tmp_path / "cache")
    source = (ROOT / "models" / "simple1.kyx").read_text()
    model = tmp_path / "simple1.kyx"
    model.write_text(source)
    _run([str(model)], cache_dir=cache)
    total = sum(len(e.obligations) for r in _run([str(model)], cache_dir=cache) for e in r.entries)
    # edit the second differential cut only: cut 1, Init and Post do not depend on it
    old = "(lx-fx)^2 + (ly-fy)^2 <= maxfd^2)\n   }*"
    assert source.count(old) == 1
    model.write_text(source.replace(old, "(lx-fx)^2 + (ly-fy)^2 <= maxfd^2 & T > 0)\n   }*"))
    before = z3bridge.settings.asked
    results = _run([str(model)], cache_dir=cache)
    asked = z3bridge.settings.asked - before
    assert all(e.status == "proved" for r in results for e in r.entries)
    assert 0 < asked < total, (asked, total)


def test_shards_partition_the_plan():
    items, _ = gate.plan(["intermediate", "simple1", "simple2", "bounding_circles"])
    parts = [gate.shard(items, f"{k}/3") for k in (1, 2, 3)]
    indices = sorted(i.index for p in parts for i in p)
    assert indices == [i.index for i in items]
    assert all(p for p in parts)
    with pytest.raises(ValueError):
        gate.shard(items, "4/3")
    with pytest.raises(ValueError):
        gate.shard(items, "x")


THREE = ["simple1", "simple2", "bounding_circles"]


# The tests that read ``three_in_one_process`` run on one xdist worker (it is made once), and
# the shard runs below take z3's answers from it (conftest.sharing_answers: the same questions,
# the same answers, the kernel still runs every step).  The jobs=2 run asks z3 itself, in its
# own processes.
_THREE = pytest.mark.xdist_group("gate-three-models")


@pytest.fixture(scope="module")
def three_in_one_process():
    """One run of THREE with jobs=1 (no cache), read by the tests below (they only read it)."""
    with sharing_answers():
        return _run(THREE, jobs=1)


@_THREE
def test_jobs_2_gives_the_same_results_as_jobs_1(three_in_one_process):
    two = _run(THREE, jobs=2)
    assert _statuses(three_in_one_process) == _statuses(two)


def test_junit_is_well_formed_and_counts_failures(tmp_path):
    bad = tmp_path / "bad.kyx"
    bad.write_text('ArchiveEntry "b"\nProgramVariables Real x; End.\n'
                   "Problem x>=0 -> [{x'=-1}]x>=0 End.\nEnd.\n")
    results = _run(["simple1", str(bad)])
    root = ET.fromstring(gate.junit(results))
    assert root.tag == "testsuites" and root.get("tests") == "2" and root.get("failures") == "1"
    cases = root.findall(".//testcase")
    assert len(cases) == 2
    failure = cases[1].find("failure")
    assert failure is not None and "dI step" in failure.text


@_THREE
def test_shard_reports_merge_into_the_full_report(tmp_path, three_in_one_process):
    outs = []
    for k in (1, 2):
        out = tmp_path / f"s{k}.json"
        with sharing_answers():
            code = cli.main(["verify", "simple1", "simple2", "bounding_circles", "--shard",
                             f"{k}/2", "--json", str(out), "-q", "--no-cache"])
        assert code == 0
        outs.append(str(out))
    merged = tmp_path / "m.json"
    junit = tmp_path / "m.xml"
    assert cli.main(["report", "merge", *outs, "-o", str(merged), "--junit", str(junit)]) == 0
    doc = json.loads(merged.read_text())
    names = sorted(e["name"] for f in doc["files"] for e in f["entries"])
    assert names == sorted(e.name for r in three_in_one_process for e in r.entries)
    ET.parse(junit)


def test_dump_smt_writes_problems_z3_can_read(tmp_path):
    out = tmp_path / "smt"
    code = cli.main(["verify", "simple2", "--dump-smt", str(out), "-q", "--no-cache"])
    assert code == 0
    files = sorted(out.glob("*.smt2"))
    assert len(files) == 7
    for f in files:
        s = z3.Solver()
        s.add(z3.parse_smt2_file(str(f)))
        assert s.check() == z3.unsat      # each obligation is valid: its negation is unsat


def test_cache_keys_change_when_the_bridge_changes(tmp_path):
    # the oracle's version names the solver AND a digest of the bridge's own source
    assert z3bridge.ORACLE_VERSION.startswith(z3bridge.SOLVER_VERSION + "/bridge-")
    cache = ProofCache(tmp_path)
    cache.store("x >= 0", "z3", z3bridge.ORACLE_VERSION, 10.0, 0.1)
    other_bridge = z3bridge.SOLVER_VERSION + "/bridge-0000000000000000"
    assert not cache.lookup("x >= 0", "z3", other_bridge, 10.0)


def test_a_file_edited_between_plan_and_run_is_not_reported_as_the_planned_entry(tmp_path):
    path = tmp_path / "m.kyx"
    text = ('ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem x>=0 -> x>=0 End.\nEnd.\n'
            'ArchiveEntry "b"\nProgramVariables Real x; End.\nProblem x>=1 -> x>=0 End.\nEnd.\n')
    path.write_text(text)
    items, errors = gate.plan([str(path)])
    path.write_text(text.replace('"a"', '"c"'))
    results = gate.run(items, errors)
    got = [(e.index, e.name, e.status) for r in results for e in r.entries]
    assert got[0][:2] == (0, "a") and got[0][2] == "error"
    assert got[1] == (1, "b", "proved")
    assert "changed during the run" in results[0].entries[0].message


def test_a_file_named_twice_is_planned_once():
    items, _ = gate.plan(["simple1", str(ROOT / "models" / "simple1.kyx"), "simple1"])
    assert [(it.entry, it.position) for it in items] == [(items[0].entry, 0)]
