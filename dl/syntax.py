"""The syntax of differential dynamic logic (dL): terms, formulas, hybrid programs.

Every node is an immutable (frozen, slotted) dataclass.  Constructors check their own
invariants with real exceptions, so an ill-formed tree cannot exist: an ODE has no duplicate
variables and no primes on its right-hand sides, a number is an exact rational, a name is a
well-formed identifier.

Grammar (Platzer, *Logical Foundations of Cyber-Physical Systems*, ch. 2-5)::

    terms     e ::= x | c | f(e,...) | -e | e+e | e-e | e*e | e/e | e^e | x' | (e)'
    formulas  P ::= true | false | e~e | p(e,...) | !P | P&P | P|P | P->P | P<->P
                  | \\forall x P | \\exists x P | [a]P | <a>P          (~ one of = != < <= > >=)
    programs  a ::= x:=e | x:=* | ?P | a;a | a++a | {a}* | {x'=e,... & P}

Annotations (``@invariant`` on loops and ODEs) are hints for tactics.  They are kept on the
nodes for printing but take no part in equality or hashing: ``{a}* @invariant(J)`` *means*
the same program as ``{a}*``, and the kernel never reads them.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction

__all__ = [
    "Expr", "Term", "Formula", "Program",
    "Number", "Var", "DiffVar", "Differential", "Apply", "Neg", "Plus", "Minus", "Times",
    "Divide", "Power",
    "TrueF", "FalseF", "TRUE", "FALSE", "Cmp", "PredApply", "Not", "And", "Or", "Imply",
    "Equiv", "Forall", "Exists", "Box", "Diamond", "COMPARISONS",
    "Assign", "AssignAny", "Test", "Compose", "Choice", "Loop", "ODE", "ProgramSymbol",
    "SyntaxInvariantError", "check_name", "conj", "disj", "num",
]


class SyntaxInvariantError(ValueError):
    """Raised when a syntax node would violate its own well-formedness invariant."""


# KeYmaera X's identifiers: x, lv, x_0, x1_post, T_ (letters and digits in groups joined by
# single underscores, optionally one trailing underscore).  Every translation to z3 prefixes
# a name by its kind (v_, b<N>_, f<N>_, p<N>_), so underscores cannot make names collide there.
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*_?\Z")


def check_name(name: object) -> str:
    """Return ``name`` if it is a dL identifier (``x``, ``lv``, ``x_0``, ``x_post``, ``T_``),
    else raise."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise SyntaxInvariantError(f"not a valid identifier: {name!r}")
    return name


def _check(kind: type, value: object, what: str) -> None:
    if not isinstance(value, kind):
        raise SyntaxInvariantError(f"{what} must be a {kind.__name__}, got {value!r}")
    if type(value).__module__ != __name__:
        # a subclass from elsewhere could redefine equality (e.g. make `close` match anything)
        raise SyntaxInvariantError(f"{what} must be a node of dl.syntax, not {type(value).__name__}")


def memoised(e: "Expr", slot: str, compute):
    """``compute(e)``, kept in the node's cache slot ``slot`` (one of ``Expr.__slots__``);
    nodes are immutable, so it never goes stale.  ``dl.semantics`` and ``dl.printer`` keep
    their per-node results this way."""
    known = getattr(e, slot, None)
    if known is None:
        known = compute(e)
        object.__setattr__(e, slot, known)
    return known


def is_node(value: object) -> bool:
    """Is ``value`` one of this module's own syntax nodes (not a subclass from elsewhere)?"""
    return isinstance(value, Expr) and type(value).__module__ == __name__


class Expr:
    """Any dL expression.  ``str(e)`` prints it in KeYmaera X (.kyx) syntax.

    Equality and hashing are structural over the fields that take part in comparison (not the
    ``@invariant`` hints), and *iterative*: a formula nested 10^4 deep compares and hashes
    without reaching Python's recursion limit.  A node's hash is computed once and kept in a
    slot; so are the results of the static-semantics traversals (``dl.semantics`` fills the
    ``_fv``/``_av``/``_bv``/``_mbv``/``_fo``/``_md`` slots, ``dl.printer`` the ``_pp`` slot with the node's
    printed text).  These caches are invisible: they are no dataclass
    fields, take no part in equality, printing or pickling, and a node stays immutable.
    """
    __slots__ = ("_hash", "_fv", "_av", "_bv", "_mbv", "_fo", "_md", "_pp")

    def __hash__(self) -> int:
        h = getattr(self, "_hash", None)
        return h if h is not None else _hash_node(self)

    def __eq__(self, other) -> bool:
        if self is other:
            return True
        if type(other) is not type(self):
            return NotImplemented
        if hash(self) != hash(other):    # hashes are kept: unequal trees differ in O(1) later
            return False
        return _equal_nodes(self, other)

    def __ne__(self, other) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    def __str__(self) -> str:  # the printer lives outside the syntax module
        try:
            from dl.printer import pretty
        except ImportError:  # pragma: no cover - only while bootstrapping
            return repr(self)
        return pretty(self)

    def _repr_latex_(self) -> str:  # Jupyter: formulas, terms and programs display as math
        from dl.report.latex import repr_latex
        return repr_latex(self)


class Term(Expr):
    __slots__ = ()


class Formula(Expr):
    __slots__ = ()


class Program(Expr):
    __slots__ = ()


# ───────────────────────────── terms ─────────────────────────────

@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Number(Term):
    """An exact rational constant.  Floats are refused: ``0.1`` is not a binary fraction."""
    value: Fraction

    def __post_init__(self) -> None:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, Fraction)):
            raise SyntaxInvariantError(f"a Number needs an int or Fraction, got {v!r}")
        object.__setattr__(self, "value", Fraction(v))

    def __repr__(self) -> str:
        return f"Number({self.value})"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Var(Term):
    """A (program) variable."""
    name: str

    def __post_init__(self) -> None:
        check_name(self.name)

    def __repr__(self) -> str:
        return f"Var({self.name})"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class DiffVar(Term):
    """The differential symbol ``x'`` of a variable ``x``."""
    name: str

    def __post_init__(self) -> None:
        check_name(self.name)

    def __repr__(self) -> str:
        return f"DiffVar({self.name})"


@dataclass(frozen=True, slots=True, eq=False)
class Differential(Term):
    """The differential ``(e)'`` of a term."""
    term: Term

    def __post_init__(self) -> None:
        _check(Term, self.term, "the argument of (.)'")


@dataclass(frozen=True, slots=True, eq=False)
class Apply(Term):
    """A function symbol applied to arguments; ``c()`` is a constant symbol."""
    name: str
    args: tuple[Term, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name)
        object.__setattr__(self, "args", tuple(self.args))
        for a in self.args:
            _check(Term, a, f"an argument of {self.name}")


@dataclass(frozen=True, slots=True, eq=False)
class Neg(Term):
    arg: Term

    def __post_init__(self) -> None:
        _check(Term, self.arg, "the argument of -")


@dataclass(frozen=True, slots=True, eq=False)
class _BinaryTerm(Term):
    left: Term
    right: Term

    def __post_init__(self) -> None:
        _check(Term, self.left, f"the left operand of {type(self).__name__}")
        _check(Term, self.right, f"the right operand of {type(self).__name__}")


@dataclass(frozen=True, slots=True, eq=False)
class Plus(_BinaryTerm):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Minus(_BinaryTerm):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Times(_BinaryTerm):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Divide(_BinaryTerm):
    """``left / right``.  Its value where ``right = 0`` is unspecified; no proof may rely on it."""


@dataclass(frozen=True, slots=True, eq=False)
class Power(_BinaryTerm):
    """``left ^ right``."""


def num(value: int | Fraction | str) -> Number:
    """``num(3)``, ``num("1/2")``, ``num("0.25")`` — exact rationals only."""
    return Number(Fraction(value))


# ───────────────────────────── formulas ─────────────────────────────

COMPARISONS = ("=", "!=", "<", "<=", ">", ">=")


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class TrueF(Formula):
    def __repr__(self) -> str:
        return "TRUE"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class FalseF(Formula):
    def __repr__(self) -> str:
        return "FALSE"


TRUE = TrueF()
FALSE = FalseF()


@dataclass(frozen=True, slots=True, eq=False)
class Cmp(Formula):
    """A comparison ``left op right`` with ``op`` one of ``= != < <= > >=``."""
    op: str
    left: Term
    right: Term

    def __post_init__(self) -> None:
        if self.op not in COMPARISONS:
            raise SyntaxInvariantError(f"unknown comparison {self.op!r}")
        _check(Term, self.left, "the left side of a comparison")
        _check(Term, self.right, "the right side of a comparison")


@dataclass(frozen=True, slots=True, eq=False)
class PredApply(Formula):
    """A predicate symbol applied to arguments (``safe(d)``); ``p()`` is a propositional constant."""
    name: str
    args: tuple[Term, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name)
        object.__setattr__(self, "args", tuple(self.args))
        for a in self.args:
            _check(Term, a, f"an argument of {self.name}")


@dataclass(frozen=True, slots=True, eq=False)
class Not(Formula):
    arg: Formula

    def __post_init__(self) -> None:
        _check(Formula, self.arg, "the argument of !")


@dataclass(frozen=True, slots=True, eq=False)
class _BinaryFormula(Formula):
    left: Formula
    right: Formula

    def __post_init__(self) -> None:
        _check(Formula, self.left, f"the left operand of {type(self).__name__}")
        _check(Formula, self.right, f"the right operand of {type(self).__name__}")


@dataclass(frozen=True, slots=True, eq=False)
class And(_BinaryFormula):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Or(_BinaryFormula):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Imply(_BinaryFormula):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Equiv(_BinaryFormula):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class _Quantifier(Formula):
    names: tuple[str, ...]
    body: Formula

    def __post_init__(self) -> None:
        names = (self.names,) if isinstance(self.names, str) else tuple(self.names)
        if not names:
            raise SyntaxInvariantError("a quantifier binds at least one variable")
        for n in names:
            check_name(n)
        if len(set(names)) != len(names):
            raise SyntaxInvariantError(f"a quantifier binds {names} twice")
        object.__setattr__(self, "names", names)
        _check(Formula, self.body, "the body of a quantifier")


@dataclass(frozen=True, slots=True, eq=False)
class Forall(_Quantifier):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class Exists(_Quantifier):
    pass


@dataclass(frozen=True, slots=True, eq=False)
class _Modality(Formula):
    program: Program
    body: Formula

    def __post_init__(self) -> None:
        _check(Program, self.program, "the program of a modality")
        _check(Formula, self.body, "the postcondition of a modality")


@dataclass(frozen=True, slots=True, eq=False)
class Box(_Modality):
    """``[a]P``: after every run of ``a``, ``P`` holds."""


@dataclass(frozen=True, slots=True, eq=False)
class Diamond(_Modality):
    """``<a>P``: after some run of ``a``, ``P`` holds."""


def conj(formulas) -> Formula:
    """Right-nested conjunction of a sequence of formulas; ``true`` for none."""
    fs = list(formulas)
    if not fs:
        return TRUE
    out = fs[-1]
    for f in reversed(fs[:-1]):
        out = And(f, out)
    return out


def disj(formulas) -> Formula:
    """Right-nested disjunction of a sequence of formulas; ``false`` for none."""
    fs = list(formulas)
    if not fs:
        return FALSE
    out = fs[-1]
    for f in reversed(fs[:-1]):
        out = Or(f, out)
    return out


# ───────────────────────────── programs ─────────────────────────────

def _no_differentials(e: Expr, where: str) -> None:
    from dl.semantics import mentions_differential
    if mentions_differential(e):
        raise SyntaxInvariantError(f"{where} may not contain differentials (primes)")


@dataclass(frozen=True, slots=True, eq=False)
class Assign(Program):
    """``x := e``."""
    name: str
    term: Term

    def __post_init__(self) -> None:
        check_name(self.name)
        _check(Term, self.term, "the right side of :=")


@dataclass(frozen=True, slots=True, eq=False)
class AssignAny(Program):
    """``x := *`` — nondeterministic assignment of any real."""
    name: str

    def __post_init__(self) -> None:
        check_name(self.name)


@dataclass(frozen=True, slots=True, eq=False)
class Test(Program):
    """``?P``."""
    cond: Formula

    def __post_init__(self) -> None:
        _check(Formula, self.cond, "the condition of ?")


@dataclass(frozen=True, slots=True, eq=False)
class Compose(Program):
    """``a; b``."""
    first: Program
    second: Program

    def __post_init__(self) -> None:
        _check(Program, self.first, "the first part of ;")
        _check(Program, self.second, "the second part of ;")


@dataclass(frozen=True, slots=True, eq=False)
class Choice(Program):
    """``a ++ b``."""
    left: Program
    right: Program

    def __post_init__(self) -> None:
        _check(Program, self.left, "the left branch of ++")
        _check(Program, self.right, "the right branch of ++")


@dataclass(frozen=True, slots=True, eq=False)
class Loop(Program):
    """``{a}*``, optionally annotated ``@invariant(J1, ...)`` (a hint, not part of the meaning)."""
    body: Program
    invariants: tuple[Formula, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        _check(Program, self.body, "the body of *")
        object.__setattr__(self, "invariants", tuple(self.invariants))
        for j in self.invariants:
            _check(Formula, j, "a loop invariant")


@dataclass(frozen=True, slots=True, eq=False)
class ODE(Program):
    """``{x1'=e1, ..., xn'=en & Q}`` in explicit form, optionally annotated with differential cuts.

    Invariants checked here: at least one equation, no variable twice, no primes on the
    right-hand sides or in the domain.
    """
    equations: tuple[tuple[str, Term], ...]
    domain: Formula = TRUE
    invariants: tuple[Formula, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        eqs = tuple((check_name(x), rhs) for x, rhs in self.equations)
        if not eqs:
            raise SyntaxInvariantError("an ODE needs at least one equation")
        names = [x for x, _ in eqs]
        dups = sorted({x for x in names if names.count(x) > 1})
        if dups:
            raise SyntaxInvariantError(f"ODE variable(s) {', '.join(dups)} appear twice")
        for x, rhs in eqs:
            _check(Term, rhs, f"the right side of {x}'")
            _no_differentials(rhs, f"the right side of {x}'")
        _check(Formula, self.domain, "the evolution domain")
        _no_differentials(self.domain, "the evolution domain")
        object.__setattr__(self, "equations", eqs)
        object.__setattr__(self, "invariants", tuple(self.invariants))
        for c in self.invariants:
            _check(Formula, c, "an ODE invariant")

    @property
    def variables(self) -> tuple[str, ...]:
        return tuple(x for x, _ in self.equations)

    def rhs(self, name: str) -> Term:
        for x, e in self.equations:
            if x == name:
                return e
        raise KeyError(name)


@dataclass(frozen=True, slots=True, eq=False)
class ProgramSymbol(Program):
    """A reference to a program defined in an archive's ``Definitions`` (``ctrl``).

    It has no meaning of its own: definitions are expanded before proving, and the static
    semantics refuses an unexpanded symbol.
    """
    name: str

    def __post_init__(self) -> None:
        check_name(self.name)


# ───────────────────────────── equality and hashing ─────────────────────────────

_COMPARED: dict[type, tuple[str, ...]] = {}


def _compared_fields(cls: type) -> tuple[str, ...]:
    """The fields of a node class that take part in equality (annotations do not)."""
    names = _COMPARED.get(cls)
    if names is None:
        import dataclasses
        names = tuple(f.name for f in dataclasses.fields(cls) if f.compare)
        _COMPARED[cls] = names
    return names


def _child_nodes(value, out: list) -> None:
    """Append the nodes inside a field value (a node, or tuples of nodes and names)."""
    if isinstance(value, Expr):
        out.append(value)
    elif type(value) is tuple:
        for v in value:
            if isinstance(v, (Expr, tuple)):
                _child_nodes(v, out)


def _key(value):
    if isinstance(value, Expr):
        return value._hash               # children are hashed first (see _hash_node)
    if type(value) is tuple:
        return tuple(_key(v) for v in value)
    return value


def _hash_node(root: Expr) -> int:
    """Hash ``root`` bottom-up with an explicit stack; every node's hash is kept in its slot."""
    stack = [root]
    while stack:
        e = stack[-1]
        if getattr(e, "_hash", None) is not None:
            stack.pop()
            continue
        values = [getattr(e, f) for f in _compared_fields(type(e))]
        kids: list = []
        for v in values:
            _child_nodes(v, kids)
        pending = [k for k in kids if getattr(k, "_hash", None) is None]
        if pending:
            stack += pending
            continue
        stack.pop()
        object.__setattr__(e, "_hash", hash((type(e).__name__, *map(_key, values))))
    return root._hash


def _equal_nodes(a: Expr, b: Expr) -> bool:
    """Structural equality of two nodes of the same class, with an explicit stack."""
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        if x is y:
            continue
        if type(x) is not type(y):
            return False
        hx, hy = getattr(x, "_hash", None), getattr(y, "_hash", None)
        if hx is not None and hy is not None and hx != hy:   # a cheap inequality
            return False
        for f in _compared_fields(type(x)):
            if not _push_pairs(getattr(x, f), getattr(y, f), stack):
                return False
    return True


def _push_pairs(u, v, stack: list) -> bool:
    """Compare two field values, leaving the node pairs inside them on ``stack``."""
    if isinstance(u, Expr):
        if not isinstance(v, Expr):
            return False
        stack.append((u, v))
        return True
    if type(u) is tuple:
        if type(v) is not tuple or len(u) != len(v):
            return False
        return all(_push_pairs(p, q, stack) for p, q in zip(u, v))
    return type(u) is type(v) and u == v
