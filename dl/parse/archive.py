"""The archive model: what a .kyx file holds, and the expansion of its definitions.

Source lines (``line`` fields) and the archive's ``filename`` are kept for messages but take
no part in equality, so an archive written out and read back compares equal.
"""
from __future__ import annotations

import re
from typing import Iterator

from dl.parse.errors import DefinitionError, ParseError
from dl.printer import pretty
from dl.records import record
from dl.semantics import (
    SubstitutionClash, UnexpandedProgram, bound_vars, captured, free_vars, prime, substitute,
)
from dl.syntax import (
    And, Apply, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, DiffVar, Differential,
    Divide, Dual, Equiv, Exists, Expr, FalseF, Forall, Formula, Imply, Loop, Minus, Neg, Not,
    Number, ODE, Or, Plus, Power, PredApply, Program, ProgramSymbol, SyntaxInvariantError, Term, Test,
    Times, TrueF, Var,
)

__all__ = ["Archive", "Entry", "Definition", "Definitions", "TacticText", "expand",
           "ENTRY_KINDS", "DEFINITION_KINDS", "INTERPRETED", "INTERPRETED_SPELLINGS"]

ENTRY_KINDS = ("ArchiveEntry", "Lemma", "Theorem", "Exercise")
# KeYmaera X's interpreted functions this tool knows, by arity; read as Apply(name, args)
# (also when spelled Abs, Min, Max) and never definable by an archive
INTERPRETED = {"abs": 1, "min": 2, "max": 2}
INTERPRETED_SPELLINGS = frozenset(n for k in INTERPRETED for n in (k, k.capitalize()))
DEFINITION_KINDS = ("const", "func", "pred", "program")

_set = object.__setattr__        # how the frozen records below fill their fields


@record(frozen=True, uncompared=("line",))
class Definition:
    """One line of a ``Definitions`` block.

    ==========  ===========================  ======================================
    kind        source                       body
    ==========  ===========================  ======================================
    'const'     ``Real c;`` / ``Real c = 10;``  None (a constant: ``Var(c)``) or a Term
    'func'      ``Real f(Real x) = x*x;``    a Term over the parameters, or None
    'pred'      ``Bool p(Real d) <-> (...);``  a Formula, or None
    'program'   ``HP a ::= { ... };``        a Program, or None
    ==========  ===========================  ======================================

    A constant without a body reads as ``Var(c)``; a defined constant as ``Apply(c, ())``.
    """
    kind: str
    name: str
    params: tuple[str, ...]
    body: Term | Formula | Program | None
    line: int                   # not compared

    def __init__(self, kind: str, name: str, params: tuple[str, ...] = (),
                 body: Term | Formula | Program | None = None, line: int = 0) -> None:
        if kind not in DEFINITION_KINDS:
            raise ValueError(f"unknown definition kind {kind!r}")
        params = tuple(params)
        if kind == "func" and not params:     # Real f() = ... is a (defined) constant
            kind = "const"
        _set(self, "kind", kind)
        _set(self, "name", name)
        _set(self, "params", params)
        _set(self, "body", body)
        _set(self, "line", line)


@record(frozen=True)
class Definitions:
    """An ordered collection of definitions, looked up by name."""
    items: tuple[Definition, ...]

    def __init__(self, items: tuple[Definition, ...] = ()) -> None:
        _set(self, "items", tuple(items))

    def __iter__(self) -> Iterator[Definition]:
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def __bool__(self) -> bool:
        return bool(self.items)

    def __contains__(self, name: object) -> bool:
        return any(d.name == name for d in self.items)

    def get(self, name: str, default=None) -> Definition | None:
        for d in self.items:
            if d.name == name:
                return d
        return default

    def __getitem__(self, name: str) -> Definition:
        d = self.get(name)
        if d is None:
            raise KeyError(name)
        return d

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.items)


_NO_DEFINITIONS = Definitions()     # the default of Entry.shared and Archive.shared_definitions


@record(frozen=True, uncompared=("line",))
class TacticText:
    """A ``Tactic "name" ... End.`` block, kept verbatim (surrounding blanks stripped)."""
    name: str
    text: str
    line: int                   # line of the first character of ``text`` (not compared)

    def __init__(self, name: str, text: str, line: int = 0) -> None:
        _set(self, "name", name)
        _set(self, "text", text)
        _set(self, "line", line)


@record(frozen=True, uncompared=("line", "index", "saturations"))
class Entry:
    """One ``ArchiveEntry``/``Lemma``/``Theorem``/``Exercise``.

    ``meta`` is a tuple of ``(key, text)`` pairs in file order (``Description``, ``Title``, ...);
    ``shared`` holds the archive's SharedDefinitions, visible to this entry.  ``index`` is the
    entry's 0-based position in its file: the tool identifies entries by it, never by name.

    ``error`` is set (``file:line:col: message``) when the entry could not be read: then
    ``problem`` is only the placeholder ``true``, ``definitions``, ``program_variables`` and
    ``tactics`` are empty, and :meth:`expanded_problem` raises, so nothing can prove it.

    ``saturations`` are the domain atoms marked ``@saturation(...)`` after an ODE of the
    Problem (intended physical saturation: a time-lock at them is expected, see
    :mod:`dl.vacuity`); a hint like ``@invariant``, no part of the meaning (not compared).
    """
    kind: str
    name: str
    meta: tuple[tuple[str, str], ...]
    definitions: Definitions
    program_variables: tuple[str, ...]
    problem: Formula
    tactics: tuple[TacticText, ...]
    line: int                   # not compared
    shared: Definitions
    index: int                  # position, like line: not content (not compared)
    error: str | None
    saturations: tuple[Formula, ...]

    def __init__(self, kind: str, name: str, meta: tuple[tuple[str, str], ...],
                 definitions: Definitions, program_variables: tuple[str, ...], problem: Formula,
                 tactics: tuple[TacticText, ...] = (), line: int = 0,
                 shared: Definitions = _NO_DEFINITIONS, index: int = 0,
                 error: str | None = None, saturations: tuple[Formula, ...] = ()) -> None:
        if error is not None and not isinstance(error, str):
            raise TypeError("Entry.error must be a 'file:line:col: message' string or None")
        _set(self, "kind", kind)
        _set(self, "name", name)
        _set(self, "meta", tuple((k, v) for k, v in meta))
        _set(self, "definitions", definitions if isinstance(definitions, Definitions)
             else Definitions(tuple(definitions)))
        _set(self, "program_variables", tuple(program_variables))
        _set(self, "problem", problem)
        _set(self, "tactics", tuple(tactics))
        _set(self, "line", line)
        _set(self, "shared", shared if isinstance(shared, Definitions)
             else Definitions(tuple(shared)))
        _set(self, "index", index)
        _set(self, "error", error)
        _set(self, "saturations", tuple(saturations))

    def get_meta(self, key: str, default: str | None = None) -> str | None:
        for k, v in self.meta:
            if k == key:
                return v
        return default

    def all_definitions(self) -> Definitions:
        """SharedDefinitions followed by the entry's own."""
        return Definitions(self.shared.items + self.definitions.items)

    def tactic(self, name: str | None = None) -> TacticText | None:
        """The tactic called ``name`` (the first one if no name is given)."""
        for t in self.tactics:
            if name is None or t.name == name:
                return t
        return None

    def expanded_problem(self) -> Formula:
        """The problem with every defined constant, function, predicate and program replaced
        by its body.  Raises DefinitionError on cycles, arity mismatches or variable capture,
        and ParseError for an entry that could not be read (``error`` set)."""
        if self.error is not None:
            raise _entry_error(self.error)
        return expand(self.problem, self.all_definitions())


@record(frozen=True, uncompared=("filename",))
class Archive:
    entries: tuple[Entry, ...]
    shared_definitions: Definitions
    filename: str               # not compared

    def __init__(self, entries: tuple[Entry, ...],
                 shared_definitions: Definitions = _NO_DEFINITIONS,
                 filename: str = "<string>") -> None:
        _set(self, "entries", tuple(entries))
        _set(self, "shared_definitions", shared_definitions)
        _set(self, "filename", filename)

    def __iter__(self) -> Iterator[Entry]:
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def entry(self, name: str) -> Entry:
        for e in self.entries:
            if e.name == name:
                return e
        raise KeyError(name)


def _entry_error(text: str) -> ParseError:
    """The ParseError an errored entry's ``error`` text stands for."""
    m = re.match(r"(.*?):(\d+):(\d+): (.*)\Z", text, re.S)
    if m is None:
        return ParseError("<entry>", 1, 1, text)
    return ParseError(m.group(1), int(m.group(2)), int(m.group(3)), m.group(4))


# ───────────────────────────── expansion ─────────────────────────────
#
# Expanding a definition is a uniform substitution (Platzer, "A Complete Uniform Substitution
# Calculus for Differential Dynamic Logic", JAR 59(2), 2017, section 3; the one-pass form in
# "Uniform Substitution at One Fell Swoop", CADE 2019).  A use f(θ) under the binders U around
# it becomes {·↦θ}(σf(·)) only if FV(σf(·)) ∩ U = ∅ (σ is U-admissible): a defined constant,
# function or predicate denotes one value, so a free variable of its body has to be the same
# variable at every use.  A quantifier, assignment or ODE around the use that binds it is a
# clash, and the entry is an error: replacing textually would prove `\forall y c() = y` from
# `Real c() = y;`, false for any constant c().  The binders U of a position:
#
#     ∀x φ, ∃x φ          φ under U ∪ {x}
#     [a]φ, <a>φ          φ under U ∪ BV(σa)
#     a; b                b under U ∪ BV(σa)
#     a*                  a (and its @invariant hints) under U ∪ BV(σa): the loop comes back
#     {x'=θ & Q}          θ, Q (and the hints) under U ∪ {x, x'}
#     (θ)'                θ under every variable: a differential depends on all of them
#     x := θ, ?Q, a ++ b  no binder of their own
#
# A program symbol is different.  σ(a) = σa has NO admissibility condition: FV(σ) collects
# only the replacements of function and predicate symbols, FV(σf(·)) and FV(σp(·)); a program
# denotes a transition relation, which reads the state it runs in, so there is no value for
# the binders around its use to change.  `HP a ::= {y := x};` under `\forall x` is fine.  The
# constants, functions and predicates used in a program's body are, however, checked against
# the binders around the program's use as well as those inside its body: a definition is a
# symbol of the whole Problem, and expanding c() inside a's body first would otherwise hide
# the clash that expanding a first (then c() under \forall x) shows.
#
# Parameters are the argument places ·: an argument replaces its parameter by the
# capture-refusing substitution of dl.semantics (so `Bool f(Real x) <-> \forall y x < y;`
# applied to y is a clash, not `\forall y y < y`).  The clash check itself is
# dl.semantics.captured, the one the kernel's substitution uses; the bound variables are
# dl.semantics.bound_vars.


def _error(d: Definition | None, message: str) -> DefinitionError:
    return DefinitionError("<definitions>", d.line if d is not None and d.line else 1, 1, message)


def _short(e: Expr, limit: int = 48) -> str:
    text = " ".join(pretty(e).split())
    return text if len(text) <= limit else text[:limit - 1] + "…"


class _Binder:
    """One binder around a position: what it is (for messages) and the variables it binds,
    ``None`` for every variable.  A loop's variables are known only once its body has been
    expanded, so they are filled in afterwards (the checks run at the end)."""
    __slots__ = ("what", "names")

    def __init__(self, what: str, names: frozenset[str] | None) -> None:
        self.what = what
        self.names = names


class _Use:
    """A use of a definition: its expanded body, the binders around the use (innermost
    last), and where it is.  (A plain record: a dataclass costs ~1 ms at every start.)"""
    __slots__ = ("d", "body", "binders", "site")

    def __init__(self, d: Definition, body: Expr, binders: tuple[_Binder, ...], site: str):
        self.d = d
        self.body = body
        self.binders = binders
        self.site = site

    def captured_by(self, b: _Binder) -> list[str]:
        """The variables of the body (parameters excepted) that binder ``b`` captures."""
        try:
            names = b.names if b.names is not None else free_vars(self.body)
            return sorted(captured(self.body, names, self.d.params))
        except UnexpandedProgram:      # FV of a program constant is every variable
            return sorted(b.names) if b.names is not None else ["every variable"]


def _argument_clash(d: Definition, args: dict[str, Term], e: SubstitutionClash) -> str:
    """The message for an argument that cannot take its parameter's place in ``d``'s body."""
    where = f"cannot expand {d.name}"
    if e.var is None or e.var not in args:
        return f"{where}: {e}"
    if not e.caught:
        return (f"{where}: its parameter {e.var} is changed by a program inside its body"
                if e.binder == "program" else f"{where}: {e}")
    names = ", ".join(sorted(e.caught))
    by = f"the quantifier of {names}" if e.binder == "quantifier" \
        else f"a program that changes {names}"
    return f"{where}: argument {pretty(args[e.var])} for parameter {e.var} would be captured by {by}"


def _with_program_symbol(e: Expr) -> str | None:
    """The name of a program symbol in ``e`` (which then has no definition), if any."""
    stack: list = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, ProgramSymbol):
            return x.name
        if isinstance(x, tuple):
            stack.extend(x)
        elif isinstance(x, Expr):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__)
    return None


class _Expander:
    def __init__(self, defs: Definitions) -> None:
        self.defs = {d.name: d for d in defs}
        self.done: dict[str, Expr | None] = {}
        self.active: list[str] = []
        self.binders: list[_Binder] = []
        self.sites: list[str] = ["the Problem"]
        self.uses: list[_Use] = []
        self.params: frozenset[str] = frozenset()   # of the definition whose body is expanded
        self.in_hint = False                        # expanding an @invariant annotation

    # -- bookkeeping --
    def enter(self, d: Definition) -> None:
        if d.name in self.active:
            cycle = self.active[self.active.index(d.name):] + [d.name]
            raise _error(d, "cyclic definition: " + " -> ".join(cycle))
        self.active.append(d.name)

    def body(self, d: Definition):
        """The body of a constant, function or predicate with its own uses of definitions
        expanded.  Its binders are its own: the body is checked where it is written."""
        if d.name in self.done:
            return self.done[d.name]
        self.enter(d)
        # d's parameters are bound in its body: a definition used inside it whose own free
        # variable has a parameter's name would be captured by it when d is used
        # (h(y) = f(y), f(x) = x + y would make h(x) = x + x; found by the red team)
        saved, self.binders = self.binders, (
            [_Binder(f"the parameter(s) {', '.join(d.params)} of {d.name}", frozenset(d.params))]
            if d.params else [])
        saved_params, self.params = self.params, frozenset(d.params)
        saved_hint, self.in_hint = self.in_hint, False     # a body is checked as written
        self.sites.append(f"the definition of {d.name}")
        try:
            b = None if d.body is None else self.expr(d.body)
        finally:
            self.binders = saved
            self.params = saved_params
            self.in_hint = saved_hint
            self.sites.pop()
            self.active.pop()
        self.done[d.name] = b
        return b

    def lookup(self, name: str, kind: tuple[str, ...], nargs: int) -> Definition | None:
        d = self.defs.get(name)
        if d is None or d.kind not in kind or d.body is None:
            return None
        if len(d.params) != nargs:
            raise _error(d, f"{name} expects {len(d.params)} argument(s), got {nargs}")
        return d

    def under(self, what: str, names) -> _Binder:
        b = _Binder(what, None if names is None else frozenset(names))
        self.binders.append(b)
        return b

    def program_binder(self, a: Program, what: str) -> _Binder:
        try:
            return self.under(what, bound_vars(a))
        except UnexpandedProgram:      # BV of a program constant is every variable
            return self.under(f"{what} (the program {_with_program_symbol(a)} has no "
                              f"definition and may change any variable)", None)

    def use(self, d: Definition, body: Expr, args: tuple[Term, ...]) -> Expr:
        """Record the use for the clash check, then put the arguments in for the parameters."""
        if not self.in_hint:
            self.uses.append(_Use(d, body, tuple(self.binders), self.sites[-1]))
        if not d.params:
            return body
        try:
            return substitute(body, dict(zip(d.params, args)))
        except SubstitutionClash as e:
            raise _error(d, _argument_clash(d, dict(zip(d.params, args)), e)) from None
        except UnexpandedProgram:
            raise _error(d, f"cannot expand {d.name}: its parameters occur next to the program "
                            f"{_with_program_symbol(body)}, which has no definition and may "
                            f"change any variable") from None
        except SyntaxInvariantError as e:
            raise _error(d, f"cannot expand {d.name}: {e}") from None

    def check(self) -> None:
        """The admissibility of every recorded use, in the order of the text."""
        for u in self.uses:
            for b in reversed(u.binders):
                hit = u.captured_by(b)
                if not hit:
                    continue
                x = hit[0]
                origin = self.origin(u.d, x)
                via = f" (through {origin})" if origin else ""
                if _with_program_symbol(u.body) is not None:
                    via += (f" (its body has the program {_with_program_symbol(u.body)} without "
                            f"definition, which may read any variable)")
                raise _error(u.d, f"definition {u.d.name} cannot be expanded in {u.site}: "
                                  f"its free variable {x}{via} is bound by {b.what} around "
                                  f"the use, which would capture it; give {u.d.name} a "
                                  f"parameter for {x} instead")

    def origin(self, d: Definition, x: str) -> str | None:
        """The nested definition that brings ``x`` into ``d``'s body, if ``d`` does not
        mention it itself."""
        if d.body is None or x in _names(d.body):
            return None
        for name in sorted(_symbols(d.body)):
            inner = self.defs.get(name)
            b = self.done.get(name)
            if inner is not None and b is not None and x in _names(b):
                deeper = self.origin(inner, x)
                return f"{name} -> {deeper}" if deeper else name
        return None

    def _check_params_not_read(self, n: str, body: Program) -> None:
        """A program symbol expanded in place inside a definition's body reads the state's
        variables, never the definition's parameters: one of the same name would be
        captured (``p(y) <-> [a;]z=5``, ``a ::= z:=y`` would make ``p(x)`` read x)."""
        if not self.params:
            return
        try:
            hit = sorted(free_vars(body) & self.params)
        except UnexpandedProgram:
            hit = sorted(self.params)
        if hit:
            raise _error(self.defs[n], f"the program {n} cannot be expanded in "
                                       f"{self.sites[-1]}: it reads the variable {hit[0]}, "
                                       f"which is a parameter there and would be captured; "
                                       f"rename the parameter")

    # -- the traversal --
    def expr(self, e):
        if isinstance(e, Term):
            return self.term(e)
        if isinstance(e, Formula):
            return self.formula(e)
        return self.program(e)

    def term(self, t: Term) -> Term:
        match t:
            case Number() | Var() | DiffVar():
                return t
            case Apply(name=n, args=args):
                args = tuple(self.term(a) for a in args)
                d = self.lookup(n, ("const", "func"), len(args))
                if d is None:
                    return Apply(n, args)
                return self.use(d, self.body(d), args)
            case Differential(term=a):
                self.under(f"the differential ({_short(a)})'", None)
                try:
                    return Differential(self.term(a))
                finally:
                    self.binders.pop()
            case Neg(arg=a):
                return Neg(self.term(a))
            case Plus() | Minus() | Times() | Divide() | Power():
                return type(t)(self.term(t.left), self.term(t.right))
            case _:
                raise TypeError(f"not a term: {t!r}")

    def formula(self, f: Formula) -> Formula:
        match f:
            case TrueF() | FalseF():
                return f
            case Cmp(op=op, left=l, right=r):
                return Cmp(op, self.term(l), self.term(r))
            case PredApply(name=n, args=args):
                args = tuple(self.term(a) for a in args)
                d = self.lookup(n, ("pred",), len(args))
                if d is None:
                    return PredApply(n, args)
                return self.use(d, self.body(d), args)
            case Not(arg=a):
                return Not(self.formula(a))
            case And() | Or() | Imply() | Equiv():
                return type(f)(self.formula(f.left), self.formula(f.right))
            case Forall(names=ns) | Exists(names=ns):
                q = "\\forall" if isinstance(f, Forall) else "\\exists"
                self.under(f"the quantifier {q} {' '.join(ns)}", ns)
                try:
                    return type(f)(ns, self.formula(f.body))
                finally:
                    self.binders.pop()
            case Box(program=a, body=b) | Diamond(program=a, body=b):
                a = self.program(a)
                opened, closed = ("[", "]") if isinstance(f, Box) else ("<", ">")
                self.program_binder(a, f"the program {opened}{_short(a)}{closed}")
                try:
                    return type(f)(a, self.formula(b))
                finally:
                    self.binders.pop()
            case _:
                raise TypeError(f"not a formula: {f!r}")

    def hint(self, j: Formula) -> Formula:
        """An ``@invariant`` annotation, expanded as written: a definition used there speaks
        of the states of the loop or ODE it annotates (KeYmaera X's examples write
        ``@invariant(loopinv())`` with ``loopinv()`` over the program's variables), so it is
        not checked for capture.  That is safe because a hint means nothing: it is a candidate
        the tactics try, and every use of it is proved by the kernel like any other cut.  A
        definition's own body is still checked (:meth:`body`), and a use outside the hint is
        checked as ever."""
        saved, self.in_hint = self.in_hint, True
        try:
            return self.formula(j)
        finally:
            self.in_hint = saved

    def program(self, p: Program) -> Program:
        match p:
            case Assign(name=x, term=e):
                return Assign(x, self.term(e))
            case AssignAny():
                return p
            case Test(cond=c):
                return Test(self.formula(c))
            case Compose(first=a, second=b):
                a = self.program(a)
                self.program_binder(a, f"{_short(a)} before it")
                try:
                    return Compose(a, self.program(b))
                finally:
                    self.binders.pop()
            case Choice(left=a, right=b):
                return Choice(self.program(a), self.program(b))
            case Dual(body=b):
                return Dual(self.program(b))
            case Loop(body=b, invariants=invs):
                loop = self.under(f"the loop {{{_short(b)}}}*", frozenset())
                try:
                    b = self.program(b)
                    try:
                        loop.names = bound_vars(b)
                    except UnexpandedProgram:
                        loop.what += (f" (the program {_with_program_symbol(b)} has no "
                                      f"definition and may change any variable)")
                        loop.names = None
                    return Loop(b, tuple(self.hint(j) for j in invs))
                finally:
                    self.binders.pop()
            case ODE(equations=eqs, domain=dom, invariants=invs):
                self.under(f"the ODE {_short(p)}",
                           {v for x, _ in eqs for v in (x, prime(x))})
                try:
                    return ODE(tuple((x, self.term(e)) for x, e in eqs), self.formula(dom),
                               tuple(self.hint(j) for j in invs))
                except SyntaxInvariantError as e:
                    raise _error(None, f"cannot expand the ODE {_short(p)}: {e}") from None
                finally:
                    self.binders.pop()
            case ProgramSymbol(name=n):
                d = self.lookup(n, ("program",), 0)
                if d is None:
                    return p
                # σ(a) = σa: no admissibility condition for the program itself (see above);
                # its body is expanded in place, under the binders around this use.
                self.enter(d)
                self.sites.append(f"the program {n} (used in {self.sites[-1]})")
                try:
                    body = self.program(d.body)
                finally:
                    self.sites.pop()
                    self.active.pop()
                self._check_params_not_read(n, body)
                return body
            case _:
                raise TypeError(f"not a program: {p!r}")


def _fields(x) -> list:
    if isinstance(x, tuple):
        return list(x)
    if isinstance(x, Expr):
        return [getattr(x, f) for f in x.__dataclass_fields__]
    return []


def _names(e: Expr) -> set[str]:
    """Every variable name written in ``e`` (for messages only)."""
    out: set[str] = set()
    stack: list = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, (Var, DiffVar)):
            out.add(x.name)
        stack.extend(_fields(x))
    return out


def _symbols(e: Expr) -> set[str]:
    """Every function, predicate and program symbol applied in ``e`` (for messages only)."""
    out: set[str] = set()
    stack: list = [e]
    while stack:
        x = stack.pop()
        if isinstance(x, (Apply, PredApply, ProgramSymbol)):
            out.add(x.name)
        stack.extend(_fields(x))
    return out


def expand(e: Expr, definitions) -> Expr:
    """``e`` with every use of a definition that has a body replaced by that body.

    Expansion is uniform substitution: a use whose body has a free variable bound around the
    use, or whose argument a binder inside the body would capture, raises DefinitionError
    (on the definition's line).  Uses of symbols without a body (``Real f(Real x);``,
    ``HP a;``) and ``old(...)`` stay.
    """
    if not isinstance(definitions, Definitions):
        definitions = Definitions(tuple(definitions))
    ex = _Expander(definitions)
    try:
        out = ex.expr(e)
        ex.check()
    except RecursionError:
        raise _error(None, "definitions nested too deeply to expand") from None
    return out
