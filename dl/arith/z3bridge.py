"""The arithmetic oracle: is a first-order formula of real arithmetic valid?  Asks z3.

Protocol (as KeYmaera X's Z3Solver): assert the *negation*; only ``unsat`` proves validity.
``sat`` is a claimed counterexample, which is shown only after exact rational evaluation
confirms it; ``unknown`` — a budget exhausted, or z3 giving up — proves nothing.

**Budgets.**  What decides that z3 has no answer is z3's *resource limit* (``rlimit``), a count
of its internal steps: the same question with the same budget gets the same answer on a quiet
and on a loaded machine.  A question asked with ``timeout`` seconds gets

    rlimit    = max(DEFAULT_RLIMIT, timeout * RLIMIT_PER_SECOND)      (the budget that decides)
    wall cap  = CAP_FACTOR * timeout seconds                            (an outer safety cap)

``DEFAULT_RLIMIT`` is calibrated so that every proof in the repository uses less than a tenth
of it (``bench/rlimits.py``: the largest, a mutant in ``tests/test_intermediate_variants.py``,
needs 2.9 million units; the paper's models at most 1.1 million); ``RLIMIT_PER_SECOND`` makes
the default timeout give the default budget, so a larger ``--timeout`` buys a larger budget and
a smaller one never shrinks it below the calibrated floor.  The wall cap only stops a solver
that is stuck or a machine overloaded many times over (the 2.9 million units took 19 s on the
2-core machine at load 17, under a 2 s timeout); an answer stopped by it says "wall-clock cap
hit" — the one verdict that depends on the machine's load — one stopped by the budget says
"resource limit reached".

z3 does not count all of its work toward the resource limit: in some nonlinear questions
(nlsat's root isolation with large coefficients) and in questions with quantifiers it counted
about 1 million units in 47 s of CPU time (measured on a barrier premise of KeYmaera X's
nonlinear benchmarks, where ordinary questions count millions of units per second).  Such a
question would run to the wall cap, 250 s at ``--timeout 5``.  So a third limit, a **CPU
cap** (:func:`cpu_cap`, ``CPU_CAP_FACTOR`` times the time the resource limit is calibrated to
take: 20 s at the default limit), is kept on the asking thread's own CPU clock by
:class:`_CpuWatch`, which interrupts z3 past it.  CPU time does not grow with the machine's
load, so this cap gives the same answer on a quiet and on a loaded machine; it depends only
on the speed of the processor, and every question the repository's proofs ask uses less than
a tenth of the resource limit.  An answer stopped by it says "CPU cap hit" and, like the wall
cap's, is never remembered as the question's answer.

**Determinism.**  Every question is translated to SMT-LIB text once (variables declared in
order of first occurrence, never in set or hash order) and parsed by z3 into a context of its
own, with fixed random seeds: z3's heuristics depend on the ids of terms, so a context shared
with earlier questions would make answers depend on what was asked before (and on cache hits
and ``--jobs``).  Measured, not assumed: ``bench/oracle_independence.py`` asks every obligation
of the corpus in one shared context (its ``SharedContext``, in two orders) and in fresh ones;
in a shared context z3's amount of work changes with the order of the questions, so a
question near its budget could change its verdict.  A context costs z3 about 4-6 ms of CPU to
make (two hash tables of 512Ki cells, ``ast_table`` in z3's ``src/ast/ast.h``) and 1-2 ms to
delete; a helper thread does both while z3 solves.

Translation is exact: numbers become z3 rationals, never floats; ``abs``, ``min`` and ``max``
are z3 ``ite`` terms; the library's exp, sin, cos, tanh, arctan, sqrt, pi and powers with a
rational exponent are variables with facts about them (:mod:`dl.arith.transcendental`).  Division by zero has no fixed value in dL, so before asking z3 we
conjoin, to the goal, the requirement that every divisor be nonzero under the hypotheses
(:func:`guard_divisors`).  A divisor that mentions a quantified variable cannot be guarded
this way; such a question is answered ``unknown``.
"""
from __future__ import annotations

import os
import re
import threading
import time
from fractions import Fraction
from functools import lru_cache

import z3

from dl.arith import transcendental
from dl.arith.exact import NotEvaluable, eval_formula
from dl.interpreted import is_library
from dl.records import record
from dl.semantics import free_vars
from dl.syntax import (
    And, Apply, Cmp, Divide, Equiv, Exists, Expr, FalseF, Forall, Formula, Imply, Minus, Neg, Not,
    Number, Or, Plus, Power, PredApply, Term, Times, TrueF, Var, conj,
)

SOLVER_NAME = "z3"
SOLVER_VERSION = z3.get_version_string()
DEFAULT_TIMEOUT = 10.0          # seconds: what --timeout means by default (see budget())
DEFAULT_RLIMIT = 30_000_000     # z3 resource units: >= 10x the most any proof here needs (2.9M)
RLIMIT_PER_SECOND = 3_000_000   # so that the default timeout gives the default rlimit
CAP_FACTOR = 50                 # the wall-clock cap is this many times the timeout
CPU_CAP_FACTOR = 2              # z3's CPU cap: this many times what the rlimit is calibrated to take

# interpreted function symbols and their arities: exact z3 terms, never uninterpreted
INTERPRETED = {"abs": 1, "min": 2, "max": 2}


def budget(timeout: float) -> tuple[int, float]:
    """``(rlimit, wall-clock cap in seconds)`` of a question asked with ``timeout`` seconds.

    The rlimit decides; the cap is a safety net ``CAP_FACTOR`` times wider than the timeout.
    A timeout that is not a positive number is refused (it would prove nothing anyway)."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
            or not timeout > 0 or timeout != timeout or timeout == float("inf"):
        raise ValueError(f"a timeout must be a positive number of seconds, not {timeout!r}")
    # both go to z3 as unsigned 32-bit numbers (the cap in milliseconds)
    rlimit = min(max(DEFAULT_RLIMIT, int(timeout * RLIMIT_PER_SECOND)), _UINT_MAX)
    return rlimit, min(CAP_FACTOR * float(timeout), _UINT_MAX / 1000)


_UINT_MAX = 2**32 - 1


def cpu_cap(rlimit: int) -> float:
    """The CPU seconds z3 may spend on a question with resource limit ``rlimit``:
    ``CPU_CAP_FACTOR`` times what the limit is calibrated to take (``RLIMIT_PER_SECOND``), so
    20 s at the default limit.  It stops a question in which z3 does not count its work toward
    the limit (see the module docstring)."""
    return CPU_CAP_FACTOR * rlimit / RLIMIT_PER_SECOND


def _source_digest() -> str:
    """A digest of this bridge's own code (translation, guards, checks): part of every proof
    cache key, so a cached answer from an earlier — possibly buggy — translation is never
    reused after the bridge changes."""
    from pathlib import Path

    from dl.digest import sha256       # not hashlib: see dl/digest.py
    h = sha256()
    here = Path(__file__)
    for f in (here, here.with_name("exact.py"), here.with_name("transcendental.py"),
              here.parent.parent / "interpreted.py"):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


ORACLE_VERSION = f"{SOLVER_VERSION}/bridge-{_source_digest()}"


class Unsupported(ValueError):
    """The formula is outside what the bridge translates (it is then left open)."""


@record(frozen=True)
class OracleAnswer:
    """The oracle's verdict on one formula.

    status: ``"valid"`` (z3 said unsat for the negation), ``"invalid"`` (a counterexample,
    exactly checked, is in ``counterexample``), or ``"unknown"`` (timeout, z3 unknown,
    unsupported input, or a model that could not be checked exactly — see ``reason``).
    """
    status: str
    seconds: float
    reason: str
    counterexample: dict[str, str]
    resources: int              # z3's "rlimit count" for this question (0: z3 was not asked)

    def __init__(self, status: str, seconds: float, reason: str = "",
                 counterexample: dict[str, str] | None = None, resources: int = 0) -> None:
        _set = object.__setattr__       # frozen
        _set(self, "status", status)
        _set(self, "seconds", seconds)
        _set(self, "reason", reason)
        _set(self, "counterexample", {} if counterexample is None else counterexample)
        _set(self, "resources", resources)

    @property
    def valid(self) -> bool:
        return self.status == "valid"


# ───────────────────────────── division guards ─────────────────────────────

def divisors(f: Formula | Term, bound: frozenset[str] = frozenset()) -> list[Term]:
    """The divisors of ``f`` in order of appearance; raise if one depends on a bound variable.

    Iterative (an explicit stack, children pushed right to left), so deeply nested formulas do
    not reach Python's recursion limit; a divisor is listed after the divisors inside it."""
    out: list[Term] = []
    seen: set[Term] = set()
    stack: list = [(f, frozenset(bound), False)]
    while stack:
        e, bnd, done = stack.pop()
        if done:                                  # both operands of e = a/b were walked
            if e.right not in seen:
                seen.add(e.right)
                out.append(e.right)
            continue
        match e:
            case Divide(a, b):
                if free_vars(b) & bnd:
                    raise Unsupported(f"the divisor {b} depends on a quantified variable")
                stack += [(e, bnd, True), (b, bnd, False), (a, bnd, False)]
            case Number() | Var() | TrueF() | FalseF():
                pass
            case Neg(a) | Not(a):
                stack.append((a, bnd, False))
            case Plus(a, b) | Minus(a, b) | Times(a, b) | Power(a, b) | Cmp(_, a, b):
                stack += [(b, bnd, False), (a, bnd, False)]
            case And(a, b) | Or(a, b) | Imply(a, b) | Equiv(a, b):
                stack += [(b, bnd, False), (a, bnd, False)]
            case Forall(names, body) | Exists(names, body):
                stack.append((body, bnd | set(names), False))
            case Apply(_, args) | PredApply(_, args):
                stack += [(x, bnd, False) for x in reversed(args)]
            case _:
                raise Unsupported(f"not first-order real arithmetic: {type(e).__name__}")
    return out


def guard_divisors(hypotheses: list[Formula], goals: list[Formula]) -> Formula:
    """``hyps -> (divisors != 0) & (goal_1 | ... | goal_n)`` as one formula.

    The guard makes validity independent of the value of ``x/0``: every divisor must be
    provably nonzero wherever the hypotheses hold.
    """
    from dl.syntax import disj
    divs: dict[Term, None] = {}                 # ordered: guards in order of appearance
    for f in [*hypotheses, *goals]:
        for d in divisors_of(f):
            divs.setdefault(d, None)
    guards = [Cmp("!=", d, Number(0)) for d in divs if not _nonzero_literal(d)]
    body = conj([*guards, disj(goals)]) if guards else disj(goals)
    return Imply(conj(hypotheses), body) if hypotheses else body


# A proof asks about the same context formulas again and again (a warm ``--all``: 13,427
# divisor walks of 1,749 formula objects), so each formula object's divisors are kept.
# ``divisors`` is a function of the formula's structure alone and nodes are immutable, so a
# kept list is the list the walk would give.  Kept by identity, not by equality: a dict keyed
# by formulas would compare an equal but distinct formula node by node, as dear as the walk.
# The entry holds the formula, so its id is not reused while kept; a formula whose walk raises
# is not kept (it raises again).  Cleared when large: memory stays bounded.
_DIVISORS: dict[int, tuple[Formula, tuple[Term, ...]]] = {}
_DIVISORS_MAX = 4096


def divisors_of(f: Formula) -> tuple[Term, ...]:
    """:func:`divisors` of ``f``, kept per formula object (see above); raises as it does."""
    kept = _DIVISORS.get(id(f))
    if kept is not None and kept[0] is f:
        return kept[1]
    found = tuple(divisors(f))
    if len(_DIVISORS) >= _DIVISORS_MAX:
        _DIVISORS.clear()
    _DIVISORS[id(f)] = (f, found)
    return found


def _nonzero_literal(d: Term) -> bool:
    return isinstance(d, Number) and d.value != 0


# ───────────────────────────── translation to SMT-LIB ─────────────────────────────

_SMT_CMP = {"=": "=", "!=": "distinct", "<": "<", "<=": "<=", ">": ">", ">=": ">="}
_SMT_BIN = {Plus: "(+ ", Minus: "(- ", Times: "(* ", Divide: "(/ ",
            And: "(and ", Or: "(or ", Imply: "(=> ", Equiv: "(= "}


@lru_cache(maxsize=4096)
def _smt_number(v: Fraction) -> str:
    """An exact SMT-LIB real: ``3.0``, ``(/ 1.0 3.0)``, ``(- 2.0)``.  (Memoised: the same few
    constants recur in every obligation; equal Fractions print the same, so the key is safe.)"""
    n, d = abs(v.numerator), v.denominator
    text = f"{n}.0" if d == 1 else f"(/ {n}.0 {d}.0)"
    return f"(- {text})" if v < 0 else text


class _Query:
    """One question as SMT-LIB text: ``validity of formula`` = ``unsat of (not formula)``.

    Symbols are prefixed so that no dL name can be an SMT-LIB keyword or collide with another
    kind of symbol: variable ``x`` is ``v_x``, a function symbol ``g`` of arity n is ``fn_g``, a
    predicate ``p`` is ``pn_p``, a quantified variable ``bk_x``, a shared subterm ``lk``.  A
    function symbol with no arguments (``c()``) is a rigid constant, never the variable ``c``.

    The walk is iterative (an explicit stack of pieces still to print, in reverse), so no
    formula is too deeply nested to translate, and its order — hence the order in which
    variables are declared — is the formula's own left-to-right order.
    """

    def __init__(self, formula: Formula):
        self.vars: dict[str, None] = {}                 # free variables, first occurrence first
        self.funcs: dict[str, str] = {}                 # symbol -> declaration
        self._fresh = 0
        goal = self._emit(formula)
        decls = [f"(declare-fun v_{x} () Real)" for x in self.vars] + list(self.funcs.values())
        self.text = "\n".join([*decls, f"(assert (not {goal}))", ""])

    def _name(self, stem: str) -> str:
        self._fresh += 1
        return f"{stem}{self._fresh}_"

    def _emit(self, root: Expr) -> str:
        out: list[str] = []
        stack: list = [(root, None)]
        while stack:
            item = stack.pop()
            if type(item) is str:
                out.append(item)
                continue
            e, scope = item
            t = type(e)
            if t is Var:
                if scope is not None and e.name in scope:
                    out.append(scope[e.name])
                else:
                    self.vars.setdefault(e.name, None)
                    out.append(f"v_{e.name}")
            elif t is Number:
                out.append(_smt_number(e.value))
            elif t in _SMT_BIN:
                stack += [")", (e.right, scope), " ", (e.left, scope), _SMT_BIN[t]]
            elif t is Cmp:
                stack += [")", (e.right, scope), " ", (e.left, scope), f"({_SMT_CMP[e.op]} "]
            elif t is Neg:
                stack += [")", (e.arg, scope), "(- "]
            elif t is Not:
                stack += [")", (e.arg, scope), "(not "]
            elif t is Power:
                stack += self._power(e, scope)
            elif t is Apply:
                stack += self._apply(e, scope)
            elif t is PredApply:
                stack += self._symbol(e, "p", "Bool", scope)
            elif t is TrueF:
                out.append("true")
            elif t is FalseF:
                out.append("false")
            elif t is Forall or t is Exists:
                inner = dict(scope or {})
                binders = []
                for n in e.names:
                    # a bound variable gets its own symbol, distinct from any free one
                    inner[n] = self._name("b") + n
                    binders.append(f"({inner[n]} Real)")
                q = "forall" if t is Forall else "exists"
                stack += [")", (e.body, inner), f"({q} ({' '.join(binders)}) "]
            else:
                what = "term" if isinstance(e, Term) else "first-order real arithmetic"
                raise Unsupported(f"cannot translate ({what}): {type(e).__name__}")
        return "".join(out)

    def _power(self, e: Power, scope) -> list:
        n = e.right.value if isinstance(e.right, Number) else None
        if n is None or n.denominator != 1 or not 0 <= n <= 64:
            raise Unsupported(f"exponent {e.right} is not a small natural number")
        n = int(n)
        if n == 0:
            return ["1.0"]
        if n == 1:
            return [(e.left, scope)]
        # base*base*...*base, nested to the left; a compound base is shared through a let
        if type(e.left) in (Var, Number):
            atom = (e.left, scope)
            return (["(* " * (n - 1), atom] + [" ", atom, ")"] * (n - 1))[::-1]
        shared = self._name("l")
        pieces = [f"(let (({shared} ", (e.left, scope), ")) ", "(* " * (n - 1), shared]
        pieces += [f" {shared})"] * (n - 1) + [")"]
        return pieces[::-1]

    def _apply(self, e: Apply, scope) -> list:
        if e.name in INTERPRETED:
            if len(e.args) != INTERPRETED[e.name]:
                raise Unsupported(f"{e.name} takes {INTERPRETED[e.name]} argument(s), "
                                  f"not {len(e.args)}")
            # each argument is bound once by a let, then used in an exact ite
            names = [self._name("l") for _ in e.args]
            lets = []
            for nm, a in zip(names, e.args):
                lets += [f"({nm} ", (a, scope), ") "]
            if e.name == "abs":
                (x,) = names
                body = f"(ite (>= {x} 0.0) {x} (- {x}))"
            else:
                x, y = names
                body = f"(ite ({'<=' if e.name == 'min' else '>='} {x} {y}) {x} {y})"
            return ["(let (", *lets, ") ", body, ")"][::-1]
        if is_library(e.name):
            # never an uninterpreted z3 function: transcendental(), before, names each
            # application by a variable with its facts; one left here is a bug, so refuse
            raise Unsupported(f"the library function {e.name} reached z3")
        return self._symbol(e, "f", "Real", scope)

    def _symbol(self, e, kind: str, sort: str, scope) -> list:
        sym = f"{kind}{len(e.args)}_{e.name}"
        self.funcs.setdefault(sym, f"(declare-fun {sym} ({' '.join(['Real'] * len(e.args))}) "
                                   f"{sort})")
        if not e.args:
            return [sym]
        pieces = [f"({sym}"]
        for a in e.args:
            pieces += [" ", (a, scope)]
        return (pieces + [")"])[::-1]


def to_smtlib(formula: Formula) -> str:
    """The SMT-LIB problem whose unsatisfiability is the validity of ``formula``."""
    return _Query(formula).text


# ───────────────────────────── the one entry point ─────────────────────────────

class _Settings:
    """Process-wide options of the oracle, set by the command line before proving."""
    cache = None            # a dl.arith.cache.ProofCache, or None
    dump_dir = None         # a directory to write each question to as SMT-LIB, or None
    asked = 0               # questions sent to z3 in this process (for tests and benchmarks)
    dump_failed = ""        # why writing the SMT-LIB dump failed (then it is off)
    beat = None             # called before and after each question: a sign of progress for
    #                         the watchdog of a contained run (dl.pipeline.isolate)
    step_beat = None        # called at each proof step (dl.tactics.core.ProofSession.apply):
    #                         the same sign, rate-limited by the callee, so a long stretch of
    #                         pure-Python proving is progress too, however loaded the machine


settings = _Settings()


def configure(cache=None, dump_dir=None) -> None:
    settings.cache = cache
    settings.dump_dir = dump_dir


def decide(formula: Formula, timeout: float = DEFAULT_TIMEOUT,
           rlimit: int | None = None) -> OracleAnswer:
    """Is ``formula`` (first-order real arithmetic, divisions already guarded) valid?

    The budget is :func:`budget` ``(timeout)``: a resource limit that decides, and a
    wall-clock cap that only guards (``rlimit`` overrides the resource limit, for tests and
    calibration).  With a proof cache configured, an obligation proved before (same text,
    solver, version, timeout and resource limit, integrity-checked entry) is answered from
    the cache."""
    beat = settings.beat
    if beat is not None:
        beat()
        try:
            return _decide(formula, timeout, rlimit)
        finally:
            beat()
    return _decide(formula, timeout, rlimit)


def _decide(formula: Formula, timeout: float, rlimit: int | None) -> OracleAnswer:
    start = time.perf_counter()
    limit, cap = budget(timeout)
    if rlimit is not None:
        if isinstance(rlimit, bool) or not isinstance(rlimit, int) or not 0 < rlimit <= _UINT_MAX:
            raise ValueError(f"a resource limit must be a positive integer, not {rlimit!r}")
        limit = rlimit
    rlimit = limit
    text = None
    if settings.cache is not None or settings.dump_dir is not None:
        from dl.printer import pretty
        try:
            text = pretty(formula)
        except RecursionError:          # too deep to print: neither cached nor dumped
            text = None
    if settings.cache is not None and text is not None:
        hit = settings.cache.lookup(text, SOLVER_NAME, ORACLE_VERSION, timeout, rlimit=rlimit)
        if hit is not None:
            cached = _from_cache(formula, hit, time.perf_counter() - start)
            if cached is not None:
                return cached
    try:
        # library functions and rational powers become variables with their facts: z3 sees
        # polynomial arithmetic only (dl.arith.transcendental)
        query = _Query(_abstracted(formula))
    except Unsupported as exc:
        return OracleAnswer("unknown", time.perf_counter() - start, f"unsupported: {exc}")
    if settings.dump_dir is not None and text is not None:
        _dump(query, text, rlimit, cap)
    answer = _ask(formula, query, rlimit, cap, start)
    if settings.cache is not None and text is not None:
        settings.cache.store(text, SOLVER_NAME, ORACLE_VERSION, timeout, answer.seconds,
                             answer.status, answer.counterexample, rlimit=rlimit)
    return answer


def _abstracted(formula: Formula) -> Formula:
    try:
        return transcendental.abstract(formula)
    except transcendental.Unabstractable as exc:
        raise Unsupported(str(exc)) from None


def _from_cache(formula: Formula, hit: dict, seconds: float) -> OracleAnswer | None:
    """A cached answer; a cached counterexample is evaluated exactly again before use."""
    if hit["status"] == "valid":
        return OracleAnswer("valid", seconds, "proof cache")
    try:
        env = {k: Fraction(v) for k, v in hit["counterexample"].items()}
        if env and eval_formula(formula, env) is False:
            return OracleAnswer("invalid", seconds, "counterexample (checked exactly; cached)",
                                dict(hit["counterexample"]))
    except (NotEvaluable, ValueError, ZeroDivisionError, RecursionError):
        pass
    return None


def _dump(query: _Query, text: str, rlimit: int, cap: float) -> None:
    import hashlib
    from pathlib import Path
    d = Path(settings.dump_dir)
    name = hashlib.sha256(text.encode()).hexdigest()[:16]
    header = (f"; dl obligation (validity of the formula below = unsat of this problem)\n"
              f"; {text}\n(set-option :rlimit {rlimit})\n"
              f"(set-option :timeout {max(1, int(cap * 1000))})\n")
    target = d / f"{name}.smt2"
    try:
        d.mkdir(parents=True, exist_ok=True)
        target.write_text(header + query.text + "(check-sat)\n")
    except OSError as exc:
        # the dump is a copy for the user, not part of the proof: said once, then off
        settings.dump_failed = f"{exc.strerror or exc}: {exc.filename or target}"
        settings.dump_dir = None
        try:
            target.unlink()
        except OSError:
            pass


_RLIMIT_COUNT = re.compile(r"[(\s]:rlimit-count\s+(\d+)[\s)]")


def _resources(solver) -> int:
    """z3's "rlimit count" for the last check: read from the statistics' text (one z3 call;
    walking the keys through the Python API costs two calls per statistic), else by key."""
    stats = solver.statistics()
    found = _RLIMIT_COUNT.findall(z3.Z3_stats_to_string(stats.ctx.ref(), stats.stats))
    if len(found) == 1:
        return int(found[0])
    for key in stats.keys():
        if key == "rlimit count":
            return int(stats.get_key_value(key))
    return 0


class _Prepared:
    """What one question needs from z3, made before the question is known: a context of its
    own, a solver in it (parameters set, already set up) and a parser context.  ``budget`` is
    the ``(rlimit, timeout in ms)`` the solver was given; a question with another budget sets
    its own (see :func:`_ask`)."""
    __slots__ = ("ctx", "solver", "parser", "budget", "shared")

    def __init__(self, ctx, solver, parser, budget, shared=False):
        self.ctx, self.solver, self.parser, self.budget = ctx, solver, parser, budget
        self.shared = shared            # a context used before (z3's step count goes on)


def _budget_params(rlimit: int, cap: float) -> tuple[int, int]:
    return rlimit, max(1, int(cap * 1000))


#: the budget of a question asked with the default timeout: what the helper sets ahead
_DEFAULT_BUDGET = _budget_params(*budget(DEFAULT_TIMEOUT))


def _new_solver(ctx: "z3.Context", params: tuple[int, int]) -> "z3.Solver":
    """A solver in ``ctx`` with the fixed seed and the budget ``params``, already set up.

    The parameters go in one call *before* the solver is set up: z3 then only records them
    (``Z3_solver_set_params`` validates and re-configures only a solver that exists) and
    builds the solver with them — the same parameters in the same place at ``check`` as the
    seed set before set-up and the budget after it (``tests/test_oracle_setup.py``).
    z3 sets its solver up lazily on first use; that costs as much as a small question."""
    solver = z3.Solver(ctx=ctx)
    solver.set("random_seed", 0, "rlimit", params[0], "timeout", params[1])
    solver.num_scopes()                 # makes z3 set the solver up now
    return solver


def _new_parser(ctx: "z3.Context"):
    """A parser context (a z3 ``cmd_context`` on ``ctx``'s terms): the part of
    ``parse_smt2_string`` that does not depend on the text, made ahead of time.  It is freed
    right after its one use (:func:`_parse`), so the terms z3 makes and frees happen in the
    same order as with ``parse_smt2_string``, which makes and frees its own."""
    parser = z3.Z3_mk_parser_context(ctx.ref())
    z3.Z3_parser_context_inc_ref(ctx.ref(), parser)
    return parser


def _fresh_solver(params: tuple[int, int] = _DEFAULT_BUDGET) -> _Prepared:
    """A new context with a solver and a parser context in it (see :class:`_Prepared`)."""
    ctx = z3.Context()
    solver = _new_solver(ctx, params)
    return _Prepared(ctx, solver, _new_parser(ctx), params)


def _parse(prepared: _Prepared, text: str) -> None:
    """Parse ``text`` with the prepared parser context, free the parser, and assert what it
    read (``solver.add`` of the parsed vector, without wrapping each term in Python)."""
    ref = prepared.ctx.ref()
    parser, prepared.parser = prepared.parser, None
    try:
        vec = z3.Z3_parser_context_from_string(ref, parser, text)
    finally:
        z3.Z3_parser_context_dec_ref(ref, parser)
    z3.Z3_ast_vector_inc_ref(ref, vec)
    try:
        for i in range(z3.Z3_ast_vector_size(ref, vec)):
            z3.Z3_solver_assert(ref, prepared.solver.solver, z3.Z3_ast_vector_get(ref, vec, i))
    finally:
        z3.Z3_ast_vector_dec_ref(ref, vec)


def _discard(prepared: _Prepared) -> None:
    """Free a used context (deleting one costs about a millisecond: its terms, two tables)."""
    if prepared.parser is not None:
        z3.Z3_parser_context_dec_ref(prepared.ctx.ref(), prepared.parser)
        prepared.parser = None
    prepared.solver = None
    prepared.ctx = None


class _FreshSolvers:
    """Fresh solvers, each in a fresh context, made ahead of time by a helper thread while z3
    works on the current question (ctypes releases the GIL during both); the same thread
    deletes the contexts that were used.

    The first question of a process gets its solver made on the spot, and the helper starts
    with the second: the asker would wait for the first one anyway, and a one-question run
    (``dl verify`` of a trivial file) would pay for a spare context it never uses (≈ 5 ms of
    CPU, and the thread).  From the second question on, the next solver is made ahead as
    before, so a run of many questions waits only once for a context being made.

    Every solver is made by :func:`_fresh_solver` and used for one question only, so answers
    do not depend on this (``tests/test_oracle_budget.py`` compares with solvers made on the
    spot).  Before a fork (``--jobs``) the helper is made to finish what it is doing, so a
    child never inherits a z3 lock held halfway through; the child starts its own helper."""

    def __init__(self) -> None:
        self.enabled = True
        self._reset()

    def _reset(self) -> None:
        self._cv = threading.Condition()
        self._slot: _Prepared | Exception | None = None   # the next solver, made ahead
        self._used: list[_Prepared] = []          # contexts to delete
        self._busy = threading.Lock()             # held while the helper is inside z3
        self._thread: threading.Thread | None = None
        self._starting = threading.Lock()         # two first askers start one helper
        self._first_taken = False                 # the first solver, made on the spot, is out

    def _start(self) -> None:
        thread = threading.Thread(target=self._run, name="z3-solvers", daemon=True)
        thread.start()
        self._thread = thread

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._slot is not None and not self._used:
                    self._cv.wait()
                used, self._used = self._used, []
                make = self._slot is None
            with self._busy:             # the last references go here, so z3 frees here
                while used:
                    _discard(used.pop())
                try:
                    made = _fresh_solver() if make else None
                except Exception as exc:  # noqa: BLE001 - handed to the asking thread
                    made = exc            # (raised there by take(), never swallowed)
            if made is not None:
                with self._cv:
                    self._slot = made
                    self._cv.notify_all()
                del made

    def take(self) -> _Prepared:
        if not self.enabled:
            return _fresh_solver()
        if self._thread is None:
            with self._starting:
                first = not self._first_taken
                self._first_taken = True
                if not first and self._thread is None:
                    self._start()
            if first:                    # a second question may never come: nothing ahead
                return _fresh_solver()
        with self._cv:
            while self._slot is None:
                self._cv.wait()
            made, self._slot = self._slot, None
            self._cv.notify_all()
        if isinstance(made, Exception):
            raise made
        return made

    def release(self, used: _Prepared) -> None:
        """Hand a used context to the helper to delete (or delete it now, helper off)."""
        if not self.enabled or self._thread is None:
            _discard(used)
            return
        with self._cv:
            self._used.append(used)
            self._cv.notify_all()

    def before_fork(self) -> None:
        self._busy.acquire()

    def after_fork_in_parent(self) -> None:
        self._busy.release()

    def after_fork_in_child(self) -> None:
        self._reset()                    # the helper thread does not exist in the child


class _CpuWatch:
    """Interrupts a z3 question once the thread asking it has used its CPU cap.

    One daemon thread, started with the first question, looks every ``PERIOD`` seconds at the
    CPU clocks of the threads inside ``solver.check()`` (``time.pthread_getcpuclockid``; where
    there is none the CPU cap is not kept and the wall cap stays) and calls z3's
    ``interrupt`` on the context of any past its cap.  z3 then answers ``unknown``
    ("canceled"), and the question's answer says "CPU cap hit".  After a fork the child starts
    a watch of its own (the thread does not exist there)."""

    PERIOD = 0.1

    def __init__(self) -> None:
        self._reset()

    def _reset(self) -> None:
        self._lock = threading.Lock()
        self._busy = threading.Condition(self._lock)   # notified when a question is watched
        self._watched: dict[int, list] = {}      # token -> [clock id, CPU limit, ctx, fired]
        self._thread: threading.Thread | None = None
        self._next = 0

    def start(self, ctx, cap: float) -> int | None:
        """Watch the calling thread's question in ``ctx``; a token for :meth:`stop`."""
        try:
            clock = time.pthread_getcpuclockid(threading.get_ident())
            limit = time.clock_gettime(clock) + cap
        except (AttributeError, OSError):
            return None
        with self._lock:
            self._next += 1
            token = self._next
            self._watched[token] = [clock, limit, ctx, False]
            self._busy.notify()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="z3-cpu-cap", daemon=True)
                self._thread.start()
        return token

    def stop(self, token: int | None) -> bool:
        """Stop watching; was the question interrupted for its CPU cap?"""
        if token is None:
            return False
        with self._lock:
            return self._watched.pop(token)[3]

    def _run(self) -> None:
        while True:
            with self._lock:
                while not self._watched:         # nothing asked: sleep until something is
                    self._busy.wait()
            time.sleep(self.PERIOD)
            with self._lock:
                for w in self._watched.values():
                    clock, limit, ctx, fired = w
                    if not fired and time.clock_gettime(clock) > limit:
                        w[3] = True
                        ctx.interrupt()

    def before_fork(self) -> None:
        self._lock.acquire()

    def after_fork_in_parent(self) -> None:
        self._lock.release()

    def after_fork_in_child(self) -> None:
        self._reset()


_cpu_watch = _CpuWatch()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_cpu_watch.before_fork,
                        after_in_parent=_cpu_watch.after_fork_in_parent,
                        after_in_child=_cpu_watch.after_fork_in_child)

_solvers = _FreshSolvers()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(before=_solvers.before_fork, after_in_parent=_solvers.after_fork_in_parent,
                        after_in_child=_solvers.after_fork_in_child)


def _ask(formula: Formula, query: _Query, rlimit: int, cap: float, start: float,
         solvers=None) -> OracleAnswer:
    """Ask z3 about ``query`` in a fresh context (``solvers``: where solvers come from; only
    ``bench/oracle_independence.py`` passes another source, its ``SharedContext``)."""
    settings.asked += 1
    source = _solvers if solvers is None else solvers
    prepared = source.take()            # fresh for this question: see the module docstring
    try:
        return _ask_in(formula, query, rlimit, cap, start, prepared)
    finally:
        source.release(prepared)


def _cpu_capped(rlimit: int, used: int | None = None) -> str:
    counted = "" if used is None else f" with {used:,} of the {rlimit:,} resource units counted"
    return (f"CPU cap hit ({cpu_cap(rlimit):g} s of z3's CPU time){counted}: z3 does not count "
            f"all of its work in this question; a faster processor or a larger --timeout may "
            f"answer it")


def _ask_in(formula: Formula, query: _Query, rlimit: int, cap: float, start: float,
            prepared: _Prepared) -> OracleAnswer:
    solver = prepared.solver
    capped = False
    try:
        params = _budget_params(rlimit, cap)
        if params != prepared.budget:   # not the default budget the helper set
            solver.set("rlimit", params[0], "timeout", params[1])
        _parse(prepared, query.text)
        # z3 counts steps per context; the budget is counted from the check's start
        before = _resources(solver) if prepared.shared else 0
        token = _cpu_watch.start(prepared.ctx, cpu_cap(rlimit))
        try:
            verdict = solver.check()
        finally:
            capped = _cpu_watch.stop(token)
    except z3.Z3Exception as exc:  # e.g. interrupted, or a parser limit
        if capped:                  # the watch interrupted it: the same answer as below
            return OracleAnswer("unknown", time.perf_counter() - start,
                                f"z3 gave no answer (unknown): {_cpu_capped(rlimit)}")
        return OracleAnswer("unknown", time.perf_counter() - start, f"z3 error: {exc}")
    seconds = time.perf_counter() - start
    used = _resources(solver) - before
    if verdict == z3.unsat:
        return OracleAnswer("valid", seconds, resources=used)
    if verdict == z3.unknown:
        why = solver.reason_unknown()
        if "resource" in why or used >= rlimit:
            why = f"resource limit reached (rlimit {rlimit:,} z3 steps; a larger --timeout raises it)"
        elif capped:
            why = _cpu_capped(rlimit, used)
        elif "timeout" in why or "canceled" in why:
            why = (f"wall-clock cap hit ({cap:g} s) before the resource limit "
                   f"(rlimit {rlimit:,}): the machine is slow or overloaded; this answer "
                   f"depends on the machine's load")
        return OracleAnswer("unknown", seconds, f"z3 gave no answer (unknown): {why}",
                            resources=used)
    try:
        model = solver.model()
    except z3.Z3Exception as exc:       # "sat" and no model: nothing to check, no answer
        return OracleAnswer("unknown", seconds, f"z3 answered sat without a model ({exc})",
                            resources=used)
    return _checked_counterexample(formula, model, prepared.ctx, query, seconds, used)


def _model_values(model, ctx, names) -> dict[str, "z3.ExprRef | str"]:
    """The model's value of each variable ``names``: z3's exact numeral text where the model
    gives the variable a rational number (read from the model's constants, four z3 calls
    each), else the value of ``model.eval(x, model_completion=True)`` (an algebraic number, a
    variable the model leaves free) — the same values ``eval`` gives the rational ones."""
    ref, m = ctx.ref(), model.model
    wanted = {f"v_{n}": n for n in names}
    found: dict[str, "z3.ExprRef | str"] = {}
    for i in range(z3.Z3_model_get_num_consts(ref, m)):
        decl = z3.Z3_model_get_const_decl(ref, m, i)
        name = wanted.get(z3.Z3_get_symbol_string(ref, z3.Z3_get_decl_name(ref, decl)))
        if name is None or z3.Z3_get_domain_size(ref, decl) != 0:
            continue
        value = z3.Z3_model_get_const_interp(ref, m, decl)
        if value is not None and z3.Z3_is_numeral_ast(ref, value) \
                and z3.Z3_get_sort_kind(ref, z3.Z3_get_sort(ref, value)) == z3.Z3_REAL_SORT:
            found[name] = z3.Z3_get_numeral_string(ref, value)
    for n in names:
        if n not in found:
            found[n] = model.eval(z3.Real(f"v_{n}", ctx), model_completion=True)
    return found


def _checked_counterexample(formula, model, ctx, query: _Query, seconds: float,
                            used: int) -> OracleAnswer:
    env: dict[str, Fraction] = {}
    irrational = []
    values = _model_values(model, ctx, list(query.vars))
    for name in query.vars:
        val = values[name]
        if type(val) is str:
            env[name] = Fraction(val)              # z3's own exact text ("-22/7")
        elif z3.is_rational_value(val):
            # z3's own exact text ("-22/7"): as_fraction builds four z3 terms to say the same
            env[name] = Fraction(z3.Z3_get_numeral_string(val.ctx_ref(), val.as_ast()))
        elif z3.is_algebraic_value(val):
            # an irrational value: try a rational point next to it (strict counterexamples
            # fill an open set); the exact check below decides whether it really is one
            env[name] = Fraction(val.approx(20).as_fraction())
            irrational.append(name)
        else:
            irrational.append(name)
            env[name] = Fraction(0)
    try:
        holds = eval_formula(formula, env)
    except NotEvaluable as exc:
        return OracleAnswer("unknown", seconds,
                            f"z3 claims a counterexample that could not be checked exactly ({exc})",
                            resources=used)
    except RecursionError:
        return OracleAnswer("unknown", seconds, "z3 claims a counterexample; the formula is too "
                            "deeply nested to check it exactly", resources=used)
    if holds and irrational:
        return OracleAnswer("unknown", seconds,
                            "z3 claims a counterexample with irrational values for "
                            f"{', '.join(sorted(irrational))}; no rational point next to it "
                            "is one, so nothing could be checked exactly", resources=used)
    if holds:
        return OracleAnswer("unknown", seconds,
                            "z3 claimed a counterexample, but exact evaluation shows the formula "
                            "holds there; treated as no answer", resources=used)
    # the query declared the formula's free variables and the abstraction's (named library
    # applications, dl.arith.transcendental): only the formula's are its counterexample
    mine = free_vars(formula)
    shown = {n: _show(v) for n, v in sorted(env.items()) if n in mine}
    return OracleAnswer("invalid", seconds, "counterexample (checked exactly)", shown, used)


def _show(v: Fraction) -> str:
    return str(v.numerator) if v.denominator == 1 else f"{v.numerator}/{v.denominator}"
