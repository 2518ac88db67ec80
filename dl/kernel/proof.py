"""Sequents and proofs: the one place a :class:`Provable` is made, and the registry of rules.

A rule is a pure function from a goal sequent (and arguments) to its premises; ``@rule``
registers it under its name in :data:`RULES`, and :meth:`Provable.apply` is the only way to use
one.  The rules themselves live beside this module, one file per kind of formula they take
apart (``propositional``, ``quantifiers``, ``programs``, ``ode``, ``arithmetic``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import compress, repeat
from operator import is_
from typing import Callable

from dl import syntax as _syntax
from dl.arith import z3bridge
from dl.semantics import SubstitutionClash, all_vars, free_vars
from dl.syntax import Box, Formula, is_node

# The formula classes of dl.syntax: a sequent checks its formulas' types against this set in
# one C-level pass (``issuperset(map(type, ...))``) and only on a miss walks them one by one
# with the full check, which then raises — so a step costs the same however large the
# antecedent has grown (a loop body of n assignments leaves n equations in it).
_FORMULA_TYPES = frozenset(
    c for c in vars(_syntax).values()
    if isinstance(c, type) and issubclass(c, Formula) and c.__module__ == _syntax.__name__)


class RuleError(ValueError):
    """A rule does not apply: wrong shape, or a side condition fails.  Nothing changes."""


class ArithmeticNotProved(RuleError):
    """QE did not close the goal; ``answer`` says why (invalid with a checked counterexample,
    or unknown)."""

    def __init__(self, message: str, obligation: Formula, answer: z3bridge.OracleAnswer):
        super().__init__(message)
        self.obligation = obligation
        self.answer = answer


@dataclass(frozen=True, slots=True)
class Sequent:
    """``ante ⊢ succ``: the conjunction of the antecedent implies the disjunction of the succedent."""
    ante: tuple[Formula, ...]
    succ: tuple[Formula, ...]
    # every variable name in the sequent, once computed (:meth:`names`); no constructor
    # argument, so only the kernel can fill it in ahead (``assignb_eq``, from its goal's)
    _names: frozenset[str] | None = field(default=None, init=False, compare=False, repr=False)
    # for some stems s, the least i with s_i not in the names (what fresh_name counts up to);
    # kept by assignb_eq and carried where the names stay the same
    _free: dict[str, int] | None = field(default=None, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "ante", tuple(self.ante))
        object.__setattr__(self, "succ", tuple(self.succ))
        if _FORMULA_TYPES.issuperset(map(type, self.ante)) and \
                _FORMULA_TYPES.issuperset(map(type, self.succ)):
            return
        for f in (*self.ante, *self.succ):
            if not isinstance(f, Formula) or not is_node(f):
                raise TypeError(f"a sequent holds dl.syntax formulas, not {f!r}")

    def __str__(self) -> str:
        return f"{', '.join(map(str, self.ante))}  ⊢  {', '.join(map(str, self.succ))}"

    def _repr_latex_(self) -> str:  # Jupyter display
        from dl.report.latex import sequent_latex
        return sequent_latex(self)

    def at(self, pos: int) -> Formula:
        if pos > 0 and pos <= len(self.succ):
            return self.succ[pos - 1]
        if pos < 0 and -pos <= len(self.ante):
            return self.ante[-pos - 1]
        raise RuleError(f"no formula at position {pos} in a sequent with "
                        f"{len(self.ante)} antecedent and {len(self.succ)} succedent formulas")

    def replace(self, pos: int, *new: Formula) -> "Sequent":
        """The sequent with the formula at ``pos`` replaced by ``new`` (on the same side)."""
        old = self.at(pos)
        if pos > 0:
            i = pos - 1
            out = Sequent(self.ante, self.succ[:i] + new + self.succ[i + 1:])
        else:
            i = -pos - 1
            out = Sequent(self.ante[:i] + new + self.ante[i + 1:], self.succ)
        # names carried over exactly when the new formulas name everything the old one did
        # (``[a;b]P`` by ``[a][b]P``, ``P→Q`` by ``Q``…: most steps), else computed when asked
        if self._names is not None:
            added = frozenset().union(*_all_vars_each(new))
            if all_vars(old) <= added:
                object.__setattr__(out, "_names", self._names | added)
                if self._free is not None and added <= self._names:     # the same names
                    object.__setattr__(out, "_free", self._free)
        return out

    def add_ante(self, *fs: Formula) -> "Sequent":
        return self._carry(Sequent(self.ante + fs, self.succ), fs)

    def add_succ(self, *fs: Formula) -> "Sequent":
        return self._carry(Sequent(self.ante, self.succ + fs), fs)

    def _carry(self, out: "Sequent", added: tuple[Formula, ...]) -> "Sequent":
        """``out`` (this sequent plus ``added``) with its names, if this one's are known."""
        if self._names is not None:
            object.__setattr__(out, "_names", self._names.union(*_all_vars_each(added)))
        return out

    def names(self) -> frozenset[str]:
        """Every variable name in the sequent (free or bound)."""
        if self._names is None:
            object.__setattr__(self, "_names", frozenset().union(
                *_all_vars_each(self.ante), *_all_vars_each(self.succ)))
        return self._names


@dataclass(frozen=True, slots=True)
class Step:
    """One recorded rule application: ``rule`` on subgoal ``goal`` with ``args``."""
    goal: int
    rule: str
    args: tuple


@dataclass(frozen=True, slots=True)
class ArithmeticCertificate:
    """What QE asked the oracle, and its answer — the trusted arithmetic of a proof."""
    obligation: Formula
    solver: str
    version: str
    seconds: float
    source: str = "solver"       # "solver", or "proof cache" when the oracle answered from it


_TOKEN = object()


class Provable:
    """A conclusion and the subgoals that remain; proved when none remain.

    Create one with :meth:`start`; change it only with :meth:`apply`.  Immutable.

    The record of rule applications (``steps``) and of arithmetic answers (``certificates``)
    is kept as a chain from each Provable to its predecessor, so a rule application costs the
    same at step 10 as at step 40,000; the tuples are built once, when first asked for.
    """
    __slots__ = ("conclusion", "subgoals", "_chain", "_certs", "_steps_tuple", "_certs_tuple")

    def __init__(self, token, conclusion: Sequent, subgoals: tuple[Sequent, ...],
                 chain, certs):
        if token is not _TOKEN:
            raise RuleError("only the kernel constructs a Provable; use Provable.start")
        object.__setattr__(self, "conclusion", conclusion)
        object.__setattr__(self, "subgoals", subgoals)
        object.__setattr__(self, "_chain", chain)      # None or (previous chain, Step)
        object.__setattr__(self, "_certs", certs)      # None or (previous certs, certificate)
        object.__setattr__(self, "_steps_tuple", None)
        object.__setattr__(self, "_certs_tuple", None)

    def __setattr__(self, name, value):
        raise AttributeError("a Provable is immutable")

    def __delattr__(self, name):
        raise AttributeError("a Provable is immutable")

    @staticmethod
    def _unchain(chain) -> tuple:
        items = []
        while chain is not None:
            chain, item = chain
            items.append(item)
        items.reverse()
        return tuple(items)

    @property
    def steps(self) -> tuple[Step, ...]:
        """Every rule application, in order (what :func:`replay` re-checks)."""
        if self._steps_tuple is None:
            object.__setattr__(self, "_steps_tuple", self._unchain(self._chain))
        return self._steps_tuple

    @property
    def certificates(self) -> tuple[ArithmeticCertificate, ...]:
        """The oracle's answer for every arithmetic step, in order."""
        if self._certs_tuple is None:
            object.__setattr__(self, "_certs_tuple", self._unchain(self._certs))
        return self._certs_tuple

    @staticmethod
    def start(goal: Sequent | Formula) -> "Provable":
        if isinstance(goal, Formula):
            goal = Sequent((), (goal,))
        if not isinstance(goal, Sequent):
            raise TypeError("start from a Sequent or a Formula")
        return Provable(_TOKEN, goal, (goal,), None, None)

    @property
    def proved(self) -> bool:
        return not self.subgoals

    def apply(self, goal: int, rule: str, *args) -> "Provable":
        """Apply kernel rule ``rule`` to subgoal number ``goal``; its premises take its place."""
        if not 0 <= goal < len(self.subgoals):
            raise RuleError(f"no subgoal {goal}; there are {len(self.subgoals)}")
        if rule not in RULES:
            raise RuleError(f"unknown rule {rule!r}")
        premises, certificate = _run_rule(rule, self.subgoals[goal], args)
        subgoals = self.subgoals[:goal] + premises + self.subgoals[goal + 1:]
        certs = (self._certs, certificate) if certificate else self._certs
        return Provable(_TOKEN, self.conclusion, subgoals,
                        (self._chain, Step(goal, rule, tuple(args))), certs)

    def __repr__(self) -> str:
        state = "proved" if self.proved else f"{len(self.subgoals)} open subgoal(s)"
        return f"<Provable {self.conclusion} — {state}>"


def _run_rule(rule: str, goal: Sequent, args: tuple):
    try:
        result = RULES[rule](goal, *args)
    except (SubstitutionClash, TypeError, KeyError, ValueError) as exc:
        if isinstance(exc, RuleError):
            raise
        raise RuleError(f"{rule}: {exc}") from exc
    if isinstance(result, tuple) and len(result) == 2 and isinstance(result[1], ArithmeticCertificate):
        return result[0], result[1]
    return tuple(result), None


def replay(conclusion: Sequent, steps, qe_timeout: float | None = None) -> Provable:
    """Re-check a recorded proof by running every step through the kernel again."""
    p = Provable.start(conclusion)
    for s in steps:
        args = s.args
        if s.rule == "qe" and qe_timeout is not None:
            args = (qe_timeout,)
        p = p.apply(s.goal, s.rule, *args)
    return p


RULES: dict[str, Callable] = {}


def rule(fn: Callable) -> Callable:
    RULES[fn.__name__] = fn
    return fn


# ───────────────────────────── helpers ─────────────────────────────

def _all_vars_each(fs: tuple[Formula, ...]) -> list[frozenset[str]]:
    """``[all_vars(f) for f in fs]``, read from the nodes' memo in C-level passes, with a call
    only for the formulas not seen before (a step changes one or two formulas of a sequent)."""
    avs = list(map(getattr, fs, repeat("_av"), repeat(None)))
    for i in compress(range(len(avs)), map(is_, avs, repeat(None))):
        avs[i] = all_vars(fs[i])          # a formula new in this step: computed and memoised
    return avs


def _mentioning(fs: tuple[Formula, ...], x: str) -> list[int]:
    """The positions in ``fs`` of the formulas in which the name ``x`` occurs."""
    return list(compress(range(len(fs)), map(frozenset.__contains__, _all_vars_each(fs), repeat(x))))

def _expect(f: Formula, kind, pos: int, what: str):
    if not isinstance(f, kind):
        raise RuleError(f"position {pos} holds {f}, not {what}")
    return f


def _constant(fs, changed: frozenset[str]) -> tuple[Formula, ...]:
    """The formulas that mention no variable in ``changed`` (free variables only)."""
    return tuple(f for f in fs if not (free_vars(f) & changed))


def _constant_context(goal: Sequent, pos: int, changed: frozenset[str]):
    """Γc and Δc: the context without the formula at ``pos``, restricted to constant formulas."""
    ante = [f for i, f in enumerate(goal.ante) if -(i + 1) != pos]
    succ = [f for i, f in enumerate(goal.succ) if i + 1 != pos]
    return _constant(ante, changed), _constant(succ, changed)


def _box(goal: Sequent, pos: int, kind, what: str) -> Box:
    f = _expect(goal.at(pos), Box, pos, f"a box [{what}]P")
    if not isinstance(f.program, kind):
        raise RuleError(f"position {pos} holds [{f.program}]…, not [{what}]…")
    return f


def _is_succ(pos: int) -> bool:
    return pos > 0


