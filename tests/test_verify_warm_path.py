"""The warm ``dl verify`` path (issue 14): what it no longer repeats, and that nothing it
skips weakens a check.  Speed itself is measured in ``bench/speed.py warm``, never here.

* The plan's parsed archive is handed to the run: ``dl verify`` reads and parses each file
  once, and the run proves exactly the entries the plan listed (not whatever the file holds
  by the time the run gets to it).
"""
import json
from pathlib import Path

import pytest

import dl.cli as cli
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


# ───────────────────────────── the proof cache's lookup ─────────────────────────────
# The lookup reads the entry with a plain open() and a string path and builds the HMAC body
# without a sorted copy: the same checks as before, each shown here to still refuse a tampered
# or mismatched entry.

import hashlib
import hmac

from dl.arith import z3bridge
from dl.arith.cache import ProofCache, key_fields

ASK = ("x^2 >= 0", "z3", "4.x/bridge-test", 10.0)


@pytest.fixture
def stored(tmp_path):
    """A cache with one valid answer (for ASK, rlimit 7) and its file."""
    cache = ProofCache(tmp_path / "answers", key=b"k" * 32)
    cache.store(*ASK, 0.5, "valid", rlimit=7)
    (path,) = (tmp_path / "answers").glob("*/*.json")
    assert cache.lookup(*ASK, rlimit=7) == {"status": "valid", "counterexample": {}}
    return cache, path


def test_the_mac_is_the_hmac_sha256_of_the_sorted_record(stored):
    """The faster MAC is the same HMAC-SHA256 (entries written before still check)."""
    cache, path = stored
    rec = json.loads(path.read_text())
    body = json.dumps({k: rec[k] for k in sorted(rec) if k != "mac"}, sort_keys=True)
    assert rec["mac"] == hmac.new(b"k" * 32, body.encode(), hashlib.sha256).hexdigest()
    assert cache._mac(rec) == rec["mac"]
    assert cache._file(rec["key"]) == str(cache._path(rec["key"]))


def _rewrite(path, **changes):
    rec = json.loads(path.read_text())
    rec.update(changes)
    path.write_text(json.dumps(rec))            # the MAC is not recomputed


@pytest.mark.parametrize("edit", [
    {"status": "invalid"}, {"counterexample": {"x": "1"}}, {"obligation": "x^2 >= 1"},
    {"version": "0"}, {"solver": "cvc5"}, {"timeout": 20.0}, {"rlimit": 8}, {"format": 1},
    {"key": "0" * 64}, {"mac": "0" * 64}, {"seconds": 0.25},
])
def test_an_edited_entry_is_refused(stored, edit):
    cache, path = stored
    _rewrite(path, **edit)
    assert cache.lookup(*ASK, rlimit=7) is None
    assert cache.stats.rejected == [str(path)]


@pytest.mark.parametrize("garbage", [b"", b"{", b"[]", b"\xff\xfe\x00", b'"valid"'])
def test_a_damaged_entry_is_refused(stored, garbage):
    cache, path = stored
    path.write_bytes(garbage)
    assert cache.lookup(*ASK, rlimit=7) is None
    assert cache.stats.rejected == [str(path)]


def test_an_entry_signed_with_another_key_is_refused(stored, tmp_path):
    cache, path = stored
    other = ProofCache(tmp_path / "answers", key=b"o" * 32)
    assert other.lookup(*ASK, rlimit=7) is None and other.stats.rejected == [str(path)]


@pytest.mark.parametrize("ask", [
    dict(text="x^2 >= 1"), dict(version="other"), dict(timeout=5.0), dict(rlimit=8),
    dict(solver="cvc5"),
])
def test_another_question_is_a_miss(stored, ask):
    """A valid answer stands only for exactly its question: any other field is a miss."""
    cache, _ = stored
    args = dict(zip(("text", "solver", "version", "timeout"), ASK), rlimit=7)
    args.update(ask)
    assert cache.lookup(**args) is None
    assert cache.stats.rejected == [] and cache.stats.misses == 1


def test_the_same_entry_under_another_question_is_refused(stored):
    """An honest entry copied to the file name of another question fails the key check."""
    cache, path = stored
    other = ProofCache.key_for("x^2 >= 1", *ASK[1:], rlimit=7)
    target = cache._path(other)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(path.read_bytes())
    assert cache.lookup("x^2 >= 1", *ASK[1:], rlimit=7) is None
    assert cache.stats.rejected == [str(target)]
    assert key_fields(*ASK, rlimit=7)["obligation"] == "x^2 >= 0"


# ───────────────────────────── divisor guards ─────────────────────────────
# guard_divisors keeps each formula's divisors (a warm run walks the same context formulas
# thousands of times); the guards must be exactly those of a fresh walk.

from dl.parse import parse_formula


def _fresh(text):
    return parse_formula(text)          # a new object each time (equal, not identical)


def _reference_guard(hyps, goals):
    """guard_divisors as written before the divisors were kept: a fresh walk of each formula."""
    from dl.syntax import Cmp, Imply, Number, conj, disj
    divs = {}
    for f in [*hyps, *goals]:
        for d in z3bridge.divisors(f):
            divs.setdefault(d, None)
    guards = [Cmp("!=", d, Number(0)) for d in divs
              if not (isinstance(d, Number) and d.value != 0)]
    body = conj([*guards, disj(goals)]) if guards else disj(goals)
    return Imply(conj(hyps), body) if hyps else body


@pytest.mark.parametrize("hyps, goal", [
    (["y != 0", "x/y > 1/(x - 1) + 1/y", "z = 1/(x - 1) + 1/y + 2/3"], "x > 0 | 1/z > w/(z*y)"),
    ([], "a/b + c/d + e/(b*d) > 0"),
    (["x > 0"], "x + 1 > 0"),
])
def test_kept_divisors_give_the_guards_of_a_fresh_walk(hyps, goal):
    same = [_fresh(h) for h in hyps], [_fresh(goal)]
    for _ in range(3):          # the first ask fills the table, the others read it
        assert z3bridge.guard_divisors(*same) == _reference_guard(*same)
        fresh = [_fresh(h) for h in hyps], [_fresh(goal)]      # equal, not the same objects
        assert z3bridge.guard_divisors(*fresh) == _reference_guard(*same)


def test_a_kept_entry_is_never_read_for_another_formula_at_the_same_address(monkeypatch):
    """Kept by id: an entry whose formula is not the very object asked about is not used."""
    f = _fresh("x/y > 0")
    g = _fresh("a/b + c/d > 0")
    monkeypatch.setitem(z3bridge._DIVISORS, id(g), (f, tuple(z3bridge.divisors(f))))
    assert [str(d) for d in z3bridge.divisors_of(g)] == ["b", "d"]


def test_a_formula_with_a_bound_divisor_is_refused_every_time():
    f = "\\forall y (y > 0 -> x/y > 0)"
    for _ in range(2):
        with pytest.raises(z3bridge.Unsupported):
            z3bridge.guard_divisors([], [_fresh(f)])


def test_a_formula_without_divisions_adds_no_guard_on_the_second_ask():
    f = _fresh("x > 0 -> x + 1 > 0")
    assert z3bridge.guard_divisors([], [f]) == f == z3bridge.guard_divisors([], [_fresh(
        "x > 0 -> x + 1 > 0")])


def test_an_entry_larger_than_one_read_is_read_whole(stored):
    """Entries are read in 64 KiB pieces: a long obligation's entry still checks (and a
    truncated one does not)."""
    cache, _ = stored
    long_text = " & ".join(f"x{i}^2 >= 0" for i in range(20_000))
    cache.store(long_text, *ASK[1:], 0.5, "valid", rlimit=7)
    path = cache._path(ProofCache.key_for(long_text, *ASK[1:], rlimit=7))
    assert path.stat().st_size > 3 * (1 << 16)
    assert cache.lookup(long_text, *ASK[1:], rlimit=7) == {"status": "valid",
                                                          "counterexample": {}}
    path.write_bytes(path.read_bytes()[: 1 << 16])
    assert cache.lookup(long_text, *ASK[1:], rlimit=7) is None
    assert cache.stats.rejected == [str(path)]


def test_a_missing_entry_is_a_miss_and_an_unreadable_one_is_refused(stored):
    cache, path = stored
    path.unlink()
    assert cache.lookup(*ASK, rlimit=7) is None
    assert cache.stats.rejected == [] and cache.stats.misses == 1
    path.mkdir()                                   # a directory where the entry was
    assert cache.lookup(*ASK, rlimit=7) is None
    assert cache.stats.rejected == [str(path)]


# ───────────────────────────── the collector's schedule ─────────────────────────────

import gc


@pytest.fixture
def default_gc():
    """Python's default schedule, whatever an earlier test left (then put back)."""
    saved = gc.get_threshold()
    gc.set_threshold(700, 10, 10)
    yield
    gc.set_threshold(*saved)


def test_the_run_collects_less_often_and_restores_the_schedule(tmp_path, default_gc):
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    before = gc.get_threshold()
    seen = []
    results = gate.run(*gate.plan([str(path)]),
                       on_entry=lambda n, total, item: seen.append(gc.get_threshold()))
    assert [e.status for e in results[0].entries] == ["proved", "proved"]
    assert seen == [gate._RUN_GC_THRESHOLD] * 2
    assert gc.get_threshold() == before


def test_the_schedule_is_restored_when_the_run_fails(tmp_path, monkeypatch, default_gc):
    path = tmp_path / "two.kyx"
    path.write_text(TWO)
    before = gc.get_threshold()

    def boom(*args, **kwargs):
        # (a proof script's failure ends only its entry: tests/test_gate_user_code.py)
        raise RuntimeError("the run itself fails")
    monkeypatch.setattr(gate, "_run_contained", boom)
    with pytest.raises(RuntimeError):
        gate.run(*gate.plan([str(path)]))
    assert gc.get_threshold() == before


# ───────────────────────────── hashing syntax nodes ─────────────────────────────
# _hash_node reads each node's hash slot once per edge (an unset slot costs an AttributeError
# message); the hashes must be exactly those of the definition, shared subtrees included.

from dl import syntax as _syntax
from dl.syntax import And as _And, Cmp as _Cmp, Not as _Not, Number as _Num, Plus as _Plus
from dl.syntax import Var as _Var


def _reference_hash(e):
    """The definition: hash((class name, *fields)), children by their own hash, recursively."""
    def key(v):
        if isinstance(v, _syntax.Expr):
            return _reference_hash(v)
        if type(v) is tuple:
            return tuple(key(x) for x in v)
        return v
    return hash((type(e).__name__, *[key(getattr(e, f)) for f in type(e)._compared]))


def _fresh_nodes():
    c = _Cmp("<", _Var("x"), _Num(1))
    shared = _Plus(_Var("y"), _Var("y"))
    dag = _Var("z")
    for _ in range(12):
        dag = _Plus(dag, dag)                  # 12 levels, each node shared by both fields
    return [
        _And(c, _Not(c)),                      # c reached again below a sibling parent
        _And(_Not(c), c),
        _And(_Cmp("=", shared, _Num(0)), _Not(_Cmp("=", _Num(0), shared))),
        _Cmp(">=", dag, _Num(0)),
        parse_formula("\\forall x (x > 0 -> [{x' = -x & x >= 0}] x >= 0) & f(a, g(b)) <= 1/3"),
    ]


@pytest.mark.parametrize("n", range(5))
def test_node_hashes_are_those_of_the_definition(n):
    reference = _reference_hash(_fresh_nodes()[n])     # on separate, unhashed nodes
    node = _fresh_nodes()[n]
    assert hash(node) == reference
    assert hash(node) == reference                       # the kept hash, read back
    assert node == _fresh_nodes()[n]
