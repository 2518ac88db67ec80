"""The records on ``dl verify``'s path are written by hand (``dl.records``, no ``@dataclass``
code generation at start-up); they must behave exactly as the dataclasses they replaced.
``Sequent`` and ``ArithmeticCertificate`` are the kernel's: an ``__eq__`` that compares too
little would let a proof close the wrong goal.

Everything is checked against ``SPEC``, the dataclass declarations the classes had, written
out below (field, annotation, compared, shown in ``repr``, ``__init__`` default), not against
the classes' own field lists: equality by every compared field (a pair of instances that
differ in that one field), indifference to every uncompared one, hash, immutability,
pickling and copying of every field, ``repr``, and ``dataclasses.fields``/``replace``/
``asdict``.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import pickle
from pathlib import Path

import pytest

from dl.arith.cache import CacheStats
from dl.arith.z3bridge import OracleAnswer
from dl.digest import sha256
from dl.gate import WorkItem
from dl.kernel.proof import ArithmeticCertificate, Sequent, Step
from dl.parse.archive import Archive, Definition, Definitions, Entry, TacticText
from dl.parse.lexer import Token
from dl.pipeline.locate import Place
from dl.pipeline.results import EntryResult, FileResult
from dl.syntax import Cmp, Number, Var
from dl.tactics.core import Obligation, OpenGoal, RuleApplication
from dl.vacuity.record import VacuityReport

NO = dataclasses.MISSING            # no default: a required argument
NOT_INIT = object()                 # not an argument of __init__ (the kernel fills it)

A, B = Cmp(">", Var("x"), Number(0)), Cmp("<", Var("y"), Number(1))
S1, S2 = Sequent((A,), (B,)), Sequent((), (A,))
D1, D2 = Definition("const", "c"), Definition("pred", "p", ("x",), A, 3)
E1 = Entry("ArchiveEntry", "e", (), Definitions(), ("x",), A)
E2 = Entry("Lemma", "f", (("Title", "t"),), Definitions((D1,)), (), B)
O1, O2 = Obligation("a", "proved", 0.1), Obligation("b", "open", 0.2, "why")
R1 = EntryResult("e", "proved", 0.1, "ok")
R2 = EntryResult("f", "open", 0.2, "no", [O1])

# class -> (frozen, slotted, [(field, annotation, compared, shown, default, (value, other))])
SPEC: dict[type, tuple[bool, bool, list]] = {
    Sequent: (True, True, [
        ("ante", "tuple[Formula, ...]", True, True, NO, ((A,), (B,))),
        ("succ", "tuple[Formula, ...]", True, True, NO, ((B,), (A, B))),
        ("_names", "frozenset[str] | None", False, False, NOT_INIT, (None, frozenset({"q"}))),
        ("_free", "dict[str, int] | None", False, False, NOT_INIT, (None, {"q": 1})),
        ("_ia", "'_Index | None'", False, False, NOT_INIT, (None, "ia")),
        ("_is", "'_Index | None'", False, False, NOT_INIT, (None, "is")),
        ("_ta", "'_Index | None'", False, False, NOT_INIT, (None, "ta"))]),
    Step: (True, True, [
        ("goal", "int", True, True, NO, (0, 1)),
        ("rule", "str", True, True, NO, ("andL", "andR")),
        ("args", "tuple", True, True, NO, ((), (-1,)))]),
    ArithmeticCertificate: (True, True, [
        ("obligation", "Formula", True, True, NO, (A, B)),
        ("solver", "str", True, True, NO, ("z3", "z4")),
        ("version", "str", True, True, NO, ("4.13", "4.14")),
        ("seconds", "float", True, True, NO, (0.5, 0.25)),
        ("source", "str", True, True, "solver", ("solver", "proof cache"))]),
    Token: (True, True, [
        ("kind", "str", True, True, NO, ("identifier", "number")),
        ("value", "str", True, True, NO, ("x", "y")),
        ("offset", "int", True, True, NO, (0, 1)),
        ("end", "int", True, True, NO, (1, 2)),
        ("line", "int", True, True, NO, (1, 2)),
        ("col", "int", True, True, NO, (1, 2))]),
    OracleAnswer: (True, False, [
        ("status", "str", True, True, NO, ("valid", "invalid")),
        ("seconds", "float", True, True, NO, (0.5, 0.25)),
        ("reason", "str", True, True, "", ("", "why")),
        ("counterexample", "dict[str, str]", True, True, {}, ({}, {"x": "1/2"})),
        ("resources", "int", True, True, 0, (0, 7))]),
    RuleApplication: (True, False, [
        ("label", "str", True, True, NO, ("a", "b")),
        ("rule", "str", True, True, NO, ("andL", "andR")),
        ("args", "tuple", True, True, NO, ((), (1,))),
        ("detail", "str", True, True, NO, ("", "d")),
        ("goal", "Sequent", True, True, NO, (S1, S2)),
        ("premises", "tuple[Sequent, ...]", True, True, NO, ((), (S1,)))]),
    Definition: (True, False, [
        ("kind", "str", True, True, NO, ("const", "pred")),
        ("name", "str", True, True, NO, ("c", "d")),
        ("params", "tuple[str, ...]", True, True, (), ((), ("x",))),
        ("body", "Term | Formula | Program | None", True, True, None, (None, A)),
        ("line", "int", False, True, 0, (0, 9))]),
    Definitions: (True, False, [
        ("items", "tuple[Definition, ...]", True, True, (), ((D1,), (D1, D2)))]),
    TacticText: (True, False, [
        ("name", "str", True, True, NO, ("t", "u")),
        ("text", "str", True, True, NO, ("auto", "master")),
        ("line", "int", False, True, 0, (0, 9))]),
    Entry: (True, False, [
        ("kind", "str", True, True, NO, ("ArchiveEntry", "Lemma")),
        ("name", "str", True, True, NO, ("e", "f")),
        ("meta", "tuple[tuple[str, str], ...]", True, True, NO, ((), (("Title", "t"),))),
        ("definitions", "Definitions", True, True, NO, (Definitions(), Definitions((D1,)))),
        ("program_variables", "tuple[str, ...]", True, True, NO, (("x",), ())),
        ("problem", "Formula", True, True, NO, (A, B)),
        ("tactics", "tuple[TacticText, ...]", True, True, (), ((), (TacticText("t", "auto"),))),
        ("line", "int", False, True, 0, (0, 9)),
        ("shared", "Definitions", True, True, Definitions(), (Definitions(), Definitions((D2,)))),
        ("index", "int", False, True, 0, (0, 3)),
        ("error", "str | None", True, True, None, (None, "f.kyx:1:1: no")),
        ("saturations", "tuple[Formula, ...]", False, True, (), ((), (A,)))]),
    Archive: (True, False, [
        ("entries", "tuple[Entry, ...]", True, True, NO, ((E1,), (E1, E2))),
        ("shared_definitions", "Definitions", True, True, Definitions(),
         (Definitions(), Definitions((D1,)))),
        ("filename", "str", False, True, "<string>", ("<string>", "a.kyx"))]),
    WorkItem: (True, False, [
        ("index", "int", True, True, NO, (0, 1)),
        ("model", "str", True, True, NO, ("a.kyx", "b.kyx")),
        ("proof", "str | None", True, True, NO, (None, "a.py")),
        ("entry", "str", True, True, NO, ("e", "f")),
        ("position", "int", True, True, 0, (0, 2))]),
    Place: (True, False, [
        ("kind", "str", True, True, NO, ("project", "bundled")),
        ("models", "Path", True, True, NO, (Path("m"), Path("n"))),
        ("proofs", "Path", True, True, NO, (Path("p"), Path("q")))]),
    Obligation: (False, False, [
        ("label", "str", True, True, NO, ("a", "b")),
        ("status", "str", True, True, NO, ("proved", "open")),
        ("seconds", "float", True, True, NO, (0.5, 0.25)),
        ("reason", "str", True, True, "", ("", "why")),
        ("counterexample", "dict[str, str]", True, True, {}, ({}, {"x": "1"})),
        ("formula", "str", True, True, "", ("", "x > 0"))]),
    OpenGoal: (False, False, [
        ("label", "str", True, True, NO, ("a", "b")),
        ("reason", "str", True, True, NO, ("", "why"))]),
    EntryResult: (False, False, [
        ("name", "str", True, True, NO, ("e", "f")),
        ("status", "str", True, True, NO, ("proved", "open")),
        ("seconds", "float", True, True, NO, (0.5, 0.25)),
        ("message", "str", True, True, NO, ("ok", "no")),
        ("obligations", "list[Obligation]", True, True, [], ([], [O1])),
        ("method", "str", True, True, "auto", ("auto", "script")),
        ("session", "ProofSession | None", True, True, None, (None, "session")),
        ("input_error", "bool", True, True, False, (False, True)),
        ("index", "int", True, True, -1, (-1, 0)),
        ("problem", "str", True, True, "", ("", "x > 0")),
        ("vacuity", "VacuityReport | None", True, True, None, (None, VacuityReport("quick")))]),
    FileResult: (False, False, [
        ("file", "str", True, True, NO, ("a.kyx", "b.kyx")),
        ("entries", "list[EntryResult]", True, True, NO, ([R1], [R1, R2])),
        ("error", "str", True, True, "", ("", "a.kyx:1:1: no"))]),
    CacheStats: (False, False, [
        ("hits", "int", True, True, 0, (0, 1)),
        ("misses", "int", True, True, 0, (0, 1)),
        ("stored", "int", True, True, 0, (0, 1)),
        ("rejected", "list[str]", True, True, [], ([], ["f"])),
        ("failed", "list[str]", True, True, [], ([], ["f"]))]),
}
CLASSES = list(SPEC)


def fields(cls):
    return SPEC[cls][2]


def make(cls, changed: str | None = None):
    """An instance with every field's first value, except ``changed`` (its second value);
    fields the kernel fills (not ``__init__`` arguments) are set as the kernel sets them."""
    args, later = {}, {}
    for name, _, _, _, default, (value, other) in fields(cls):
        v = other if name == changed else value
        (later if default is NOT_INIT else args)[name] = v
    made = cls(**args)
    for name, v in later.items():
        object.__setattr__(made, name, v)
    return made


def values_of(x, cls) -> list:
    return [getattr(x, name) for name, *_ in fields(cls)]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_equality_is_by_every_compared_field_and_no_other(cls):
    base = make(cls)
    assert base == make(cls) and not base != make(cls)
    assert base != "not a record" and base != object()
    for name, _, compared, *_ in fields(cls):
        other = make(cls, changed=name)
        assert getattr(other, name) != getattr(base, name), name        # the field did change
        if compared:
            assert base != other and other != base, name
        else:
            assert base == other, name
            if SPEC[cls][0]:
                assert hash(base) == hash(other), name


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_hash_and_immutability(cls):
    frozen, slotted, spec = SPEC[cls]
    x = make(cls)
    if not frozen:
        with pytest.raises(TypeError):
            hash(x)                                  # a mutable dataclass is unhashable
        setattr(x, spec[0][0], spec[0][5][1])        # and can be changed
        assert getattr(x, spec[0][0]) == spec[0][5][1]
        return
    compared = tuple(getattr(x, n) for n, _, c, *_ in spec if c)
    if all(isinstance(v, (str, int, float, tuple, type(None), Path)) or hasattr(v, "__hash__")
           and v.__hash__ is not None for v in compared):
        assert hash(x) == hash(compared)             # what a frozen dataclass hashes
    for name, *_ in spec:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(x, name, spec[0][5][1])
        with pytest.raises(dataclasses.FrozenInstanceError):
            delattr(x, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        x.not_a_field = 1
    assert values_of(x, cls) == values_of(make(cls), cls)     # nothing changed
    assert hasattr(x, "__dict__") != slotted


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_pickle_and_copy_keep_every_field(cls):
    for changed in [None] + [name for name, *_ in fields(cls)]:
        x = make(cls, changed)
        for y in (pickle.loads(pickle.dumps(x)), copy.copy(x), copy.deepcopy(x)):
            assert type(y) is cls and y == x
            assert values_of(y, cls) == values_of(x, cls)       # uncompared fields too


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_repr_as_the_dataclass_printed_it(cls):
    x = make(cls)
    shown = ", ".join(f"{name}={getattr(x, name)!r}" for name, _, _, s, *_ in fields(cls) if s)
    assert repr(x) == f"{cls.__qualname__}({shown})"


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_dataclasses_functions_see_the_declared_fields(cls):
    frozen, _, spec = SPEC[cls]
    assert dataclasses.is_dataclass(cls) and dataclasses.is_dataclass(make(cls))
    got = [(f.name, f.type, f.compare, f.repr, f.init) for f in dataclasses.fields(cls)]
    assert got == [(n, a, c, s, d is not NOT_INIT) for n, a, c, s, d, _ in spec]
    assert cls.__dataclass_params__.frozen == frozen
    init = [n for n, *_, d, _ in spec if d is not NOT_INIT]
    assert cls.__match_args__ == tuple(init)
    x = make(cls)
    last = init[-1]
    other = next(v[1] for n, *_, v in spec if n == last)
    changed = dataclasses.replace(x, **{last: other})
    assert type(changed) is cls and getattr(changed, last) == other
    assert values_of(changed, cls) == values_of(make(cls, last), cls)
    if cls in (Obligation, OpenGoal, CacheStats, OracleAnswer, WorkItem):
        assert dataclasses.asdict(x) == {n: v[0] for n, *_, v in spec}


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_defaults_are_the_declared_ones(cls):
    spec = fields(cls)
    required = {n: v[0] for n, *_, d, v in spec if d is NO}
    x, y = cls(**required), cls(**required)
    for name, _, _, _, default, _ in spec:
        if default is NO:
            continue
        if default is NOT_INIT:
            assert getattr(x, name) is None, name
            continue
        assert getattr(x, name) == default, name
        if isinstance(default, (list, dict)):       # a default_factory: a fresh one each time
            assert getattr(x, name) is not getattr(y, name), name


def test_positional_construction_follows_the_declared_order():
    for cls in CLASSES:
        spec = [f for f in fields(cls) if f[4] is not NOT_INIT]
        x = cls(*(v[1] for *_, v in spec))
        assert [getattr(x, n) for n, *_ in spec] == [v[1] for *_, v in spec], cls.__name__


def test_the_converted_classes_keep_what_their_post_init_did():
    # Sequent: tuples, and every formula checked
    s = Sequent([A], [B])
    assert type(s.ante) is tuple and type(s.succ) is tuple
    with pytest.raises(Exception):
        Sequent(("not a formula",), ())
    # Definition: kinds checked, a function without parameters is a constant
    assert Definition("func", "f", []).kind == "const" and Definition("func", "f", []).params == ()
    with pytest.raises(ValueError):
        Definition("macro", "m")
    # Entry: a bad error refused, sequences normalised
    with pytest.raises(TypeError):
        Entry("ArchiveEntry", "e", (), Definitions(), (), A, error=3)
    e = Entry("ArchiveEntry", "e", [["k", "v"]], [D1], ["x"], A, [TacticText("t", "auto")],
              shared=[D2])
    assert e.meta == (("k", "v"),) and e.definitions == Definitions((D1,))
    assert e.shared == Definitions((D2,)) and e.program_variables == ("x",)
    assert type(e.tactics) is tuple
    assert Archive([E1]).entries == (E1,) and Definitions([D1]).items == (D1,)


def test_the_records_import_no_dataclasses():
    import subprocess
    import sys
    code = ("import sys, dl.kernel, dl.tactics.core, dl.pipeline.results, dl.gate, dl.parse, "
            "dl.arith.cache, dl.pipeline.locate; print('dataclasses' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parent.parent)
    assert out.stdout.strip() == "False", out.stderr


@pytest.mark.parametrize("data", [b"", b"abc", "problem ∀x".encode(), bytes(range(256)) * 99])
def test_digest_is_hashlibs_sha256(data):
    assert sha256(data).hexdigest() == hashlib.sha256(data).hexdigest()
    h, g = sha256(), hashlib.sha256()
    for i in range(0, len(data), 7):
        h.update(data[i:i + 7])
        g.update(data[i:i + 7])
    assert h.hexdigest() == g.hexdigest() and h.digest() == g.digest()
