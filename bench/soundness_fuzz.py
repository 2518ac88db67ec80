"""Semantic soundness fuzzer: random small dL statements, proved by ``auto``, re-checked by runs.

    python bench/soundness_fuzz.py --count 400 --seed 1
    python bench/soundness_fuzz.py --definitions --count 3000 --seed 1   # the expander, no z3 but every 10th

Each random statement ``pre -> [a]post`` (polynomial terms, assignments, ``x:=*``, tests,
choices, loops with random ``@invariant`` hints, and ODEs whose solutions are polynomials such
as ``x'=v, v'=a``) is printed as a ``.kyx`` archive, read back by the archive reader (the
Problem must be the generated formula: printer and reader are part of the trusted base) and
verified by the real pipeline (``dl.verify.verify_entry``: ``auto`` through the kernel, then the
verdict step).

* **proved** statements are attacked by exact semantics: from random rational initial states
  that satisfy ``pre``, random runs of ``a`` are executed in exact rationals -- assignments
  exactly, ``x:=*`` with random rationals, loops for 0..3 rounds, ODEs by their exact
  polynomial solution (found by Picard iteration, which stops at a fixpoint exactly when the
  solution is a polynomial) for a random rational duration, kept only when z3 shows the
  evolution domain holds at every time in ``[0, T]`` (a univariate question, decided
  exactly).  A run ending in a state where ``post`` is false, evaluated in ``Fraction``, is a
  **counterexample to a proved statement: a soundness hole**.
* **refuted** statements (first-order ones only are refuted without ``--falsify``) must come
  with a counterexample at which exact evaluation makes the statement false.

The evaluator here is independent of ``dl.sim`` and ``dl.arith.exact`` on purpose: it must
not share a bug with the code it checks.  ``tests/test_fuzz_programs.py`` runs a small seeded
sample; this script runs long campaigns.
"""
from __future__ import annotations

import argparse
import os
import random
import resource
import sys
import time
from fractions import Fraction
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sympy  # noqa: E402
import z3  # noqa: E402

from dl.parse.reader import parse_archive  # noqa: E402
from dl.printer import pretty  # noqa: E402
from dl.syntax import (  # noqa: E402
    ODE, And, Apply, Assign, AssignAny, Box, Choice, Cmp, Compose, Divide, Imply, Loop, Minus, Neg,
    Not, Number, Or, Plus, Power, PredApply, ProgramSymbol, Test, Times, TrueF, Var,
)

VARS = ("x", "y", "v")
OPS = (">=", ">", "<=", "<", "=", "!=")


# ───────────────────────────── random statements ─────────────────────────────

class Gen:
    """Random syntax from one ``random.Random``: the same seed gives the same statements."""

    def __init__(self, rng: random.Random):
        self.r = rng

    def term(self, depth: int = 2):
        r = self.r
        if depth == 0 or r.random() < 0.35:
            if r.random() < 0.6:
                return Var(r.choice(VARS))
            return Number(r.randint(-2, 3))
        k = r.randrange(6)
        a = self.term(depth - 1)
        if k == 0:
            return Plus(a, self.term(depth - 1))
        if k == 1:
            return Minus(a, self.term(depth - 1))
        if k == 2:
            return Times(a, self.term(depth - 1))
        if k == 3:
            return Neg(a)
        if k == 4:
            return Power(a, Number(2))
        return a

    def atom(self, depth: int = 1):
        op = self.r.choice(OPS[:4] if self.r.random() < 0.8 else OPS)
        return Cmp(op, self.term(depth), self.term(depth))

    def formula(self, depth: int = 1):
        r = self.r
        if depth == 0 or r.random() < 0.5:
            return self.atom()
        k = r.randrange(3)
        a, b = self.formula(depth - 1), self.formula(depth - 1)
        return (And, Or, Imply)[k](a, b)

    def ode(self):
        r = self.r
        # right-hand sides with polynomial solutions: a triangular (nilpotent) system
        templates = [
            (("x", Number(r.randint(-2, 2))),),
            (("x", Var("v")),),
            (("x", Var("v")), ("v", Number(r.randint(-2, 2)))),
            (("x", Var("v")), ("v", Var("y"))),
            (("x", Number(1)), ("y", Var("x"))),
            (("y", Var("v")), ("v", Neg(Number(1)))),
            (("x", Plus(Var("v"), Var("y"))), ("v", Number(r.randint(-1, 1)))),
        ]
        eqs = r.choice(templates)
        domain = TrueF() if r.random() < 0.4 else self.atom()
        hints = (self.atom(),) if r.random() < 0.2 else ()
        if getattr(self, "pre", None) is not None and r.random() < 0.3:
            hints = (self.pre,) + hints
        return ODE(eqs, domain, hints)

    def program(self, depth: int = 2):
        r = self.r
        if depth == 0 or r.random() < 0.3:
            k = r.randrange(5)
            if k == 0 or k == 1:
                return Assign(r.choice(VARS), self.term(1))
            if k == 2:
                return AssignAny(r.choice(VARS))
            if k == 3:
                return Test(self.atom())
            return self.ode()
        k = r.randrange(3)
        if k == 0:
            return Compose(self.program(depth - 1), self.program(depth - 1))
        if k == 1:
            return Choice(self.program(depth - 1), self.program(depth - 1))
        hints = tuple(self.atom() for _ in range(r.randint(0, 2)))
        if getattr(self, "pre", None) is not None and r.random() < 0.5:
            hints = (self.pre,) + hints
        return Loop(self.program(depth - 1), hints)

    def statement(self):
        r = self.r
        pre, post = self.formula(1), self.formula(1)
        if r.random() < 0.4:            # invariance questions are where provers cut corners
            post = pre if r.random() < 0.5 else self.atom()
            self.pre = pre
        else:
            self.pre = None
        prog = self.program(2)
        if r.random() < 0.25:
            # the shape of the paper's models: {ctrl; plant}* with an invariant hint
            ctrl = Choice(Compose(Test(self.atom()), Assign(r.choice(VARS), self.term(1))),
                          Assign(r.choice(VARS), self.term(1)))
            hints = tuple(h for h in (self.pre, self.atom()) if h is not None)
            prog = Loop(Compose(ctrl, self.ode()), hints[: r.randint(0, 2)])
        if r.random() < 0.15:
            return Imply(pre, Box(prog, Box(self.program(1), post)))
        return Imply(pre, Box(prog, post))


# ───────────────────────────── exact semantics ─────────────────────────────

class Unknown(Exception):
    """This evaluator cannot say (a construct it does not run, a run it cannot certify)."""


def ev(t, s: dict) -> Fraction:
    match t:
        case Number(v):
            return Fraction(v)
        case Var(n):
            return s[n]
        case Neg(a):
            return -ev(a, s)
        case Plus(a, b):
            return ev(a, s) + ev(b, s)
        case Minus(a, b):
            return ev(a, s) - ev(b, s)
        case Times(a, b):
            return ev(a, s) * ev(b, s)
        case Divide(a, b):
            d = ev(b, s)
            if d == 0:
                raise Unknown("division by zero")
            return ev(a, s) / d
        case Power(a, Number(n)) if Fraction(n).denominator == 1 and n >= 0:
            return ev(a, s) ** int(n)
    raise Unknown(f"term {t!r}")


_CMPS = {"=": lambda a, b: a == b, "!=": lambda a, b: a != b, "<": lambda a, b: a < b,
         "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


def truth(f, s: dict) -> bool:
    """Exact truth value of a first-order, quantifier-free formula."""
    match f:
        case TrueF():
            return True
        case Cmp(op, a, b):
            return _CMPS[op](ev(a, s), ev(b, s))
        case Not(p):
            return not truth(p, s)
        case And(p, q):
            return truth(p, s) and truth(q, s)
        case Or(p, q):
            return truth(p, s) or truth(q, s)
        case Imply(p, q):
            return (not truth(p, s)) or truth(q, s)
    raise Unknown(f"formula {type(f).__name__}")


T = sympy.Symbol("t")


def _sym(term, env: dict):
    match term:
        case Number(v):
            return sympy.Rational(Fraction(v).numerator, Fraction(v).denominator)
        case Var(n):
            return env[n]
        case Neg(a):
            return -_sym(a, env)
        case Plus(a, b):
            return _sym(a, env) + _sym(b, env)
        case Minus(a, b):
            return _sym(a, env) - _sym(b, env)
        case Times(a, b):
            return _sym(a, env) * _sym(b, env)
        case Power(a, Number(n)):
            return _sym(a, env) ** int(n)
    raise Unknown(f"ODE term {term!r}")


def solution(ode: ODE, s: dict) -> dict:
    """The exact solution from state ``s`` as polynomials in ``t`` (Picard iteration, which
    reaches a fixpoint exactly when the solution is a polynomial)."""
    env = {n: sympy.Rational(v.numerator, v.denominator) for n, v in s.items()}
    cur = dict(env)
    for _ in range(8):
        nxt = dict(env)
        for x, rhs in ode.equations:
            nxt[x] = sympy.expand(env[x] + sympy.integrate(_sym(rhs, cur).subs(T, T), (T, 0, T)))
        if all(sympy.expand(nxt[x] - cur[x]) == 0 for x, _ in ode.equations):
            return cur
        cur = nxt
    raise Unknown("the ODE's solution is not a polynomial")


def _z3_term(term, env: dict):
    match term:
        case Number(v):
            return z3.RealVal(str(Fraction(v)))
        case Var(n):
            return env[n]
        case Neg(a):
            return -_z3_term(a, env)
        case Plus(a, b):
            return _z3_term(a, env) + _z3_term(b, env)
        case Minus(a, b):
            return _z3_term(a, env) - _z3_term(b, env)
        case Times(a, b):
            return _z3_term(a, env) * _z3_term(b, env)
        case Power(a, Number(n)):
            base, out = _z3_term(a, env), z3.RealVal(1)
            for _ in range(int(n)):
                out = out * base
            return out
    raise Unknown(f"term {term!r}")


def _z3_formula(f, env: dict):
    ops = {"=": lambda a, b: a == b, "!=": lambda a, b: a != b, "<": lambda a, b: a < b,
           "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}
    match f:
        case TrueF():
            return z3.BoolVal(True)
        case Cmp(op, a, b):
            return ops[op](_z3_term(a, env), _z3_term(b, env))
        case Not(p):
            return z3.Not(_z3_formula(p, env))
        case And(p, q):
            return z3.And(_z3_formula(p, env), _z3_formula(q, env))
        case Or(p, q):
            return z3.Or(_z3_formula(p, env), _z3_formula(q, env))
        case Imply(p, q):
            return z3.Implies(_z3_formula(p, env), _z3_formula(q, env))
    raise Unknown(f"domain {f!r}")


def domain_holds_throughout(ode: ODE, sol: dict, duration: Fraction) -> bool:
    """Does the domain hold at every time in [0, duration]?  A univariate polynomial question,
    which z3's nlsat decides exactly; anything but ``unsat`` counts as no."""
    if isinstance(ode.domain, TrueF):
        return True
    zt = z3.Real("t")
    env = {}
    for n, p in sol.items():
        poly = sympy.Poly(p, T)
        term = z3.RealVal(0)
        for (k,), c in poly.terms():
            term = term + z3.RealVal(str(c)) * zt ** k
        env[n] = term
    solver = z3.Solver()
    solver.set("timeout", 5000)
    solver.add(zt >= 0, zt <= z3.RealVal(str(duration)), z3.Not(_z3_formula(ode.domain, env)))
    return solver.check() == z3.unsat


def run(a, s: dict, r: random.Random) -> dict | None:
    """One random run of program ``a`` from ``s`` (None: the run is blocked or uncertified)."""
    match a:
        case Assign(x, t):
            return {**s, x: ev(t, s)}
        case AssignAny(x):
            return {**s, x: Fraction(r.randint(-8, 8), r.choice([1, 2, 4]))}
        case Test(q):
            return s if truth(q, s) else None
        case Compose(p, q):
            mid = run(p, s, r)
            return None if mid is None else run(q, mid, r)
        case Choice(p, q):
            return run(p if r.random() < 0.5 else q, s, r)
        case Loop(body):
            for _ in range(r.randint(0, 3)):
                s = run(body, s, r)
                if s is None:
                    return None
            return s
        case ODE():
            sol = solution(a, s)
            duration = Fraction(r.randint(0, 12), r.choice([2, 4, 8]))
            if not domain_holds_throughout(a, sol, duration):
                return None
            end = dict(s)
            for x, _ in a.equations:
                val = sympy.Rational(sol[x].subs(T, sympy.Rational(duration.numerator,
                                                                    duration.denominator)))
                end[x] = Fraction(int(val.p), int(val.q))
            return end
    raise Unknown(f"program {type(a).__name__}")


def refuted_at(f, s: dict, r: random.Random, runs: int) -> dict | None:
    """A run showing ``f`` false at ``s``: the end state (``f`` is ``pre -> [a]...``)."""
    match f:
        case Imply(pre, body):
            return refuted_at(body, s, r, runs) if truth(pre, s) else None
        case Box(a, post):
            for _ in range(runs):
                end = run(a, s, r)
                if end is None:
                    continue
                if isinstance(post, Box):
                    deeper = refuted_at(post, end, r, 2)
                    if deeper is not None:
                        return deeper
                elif not truth(post, end):
                    return end
            return None
    return None if truth(f, s) else s


def search_counterexample(f, r: random.Random, states: int = 60, runs: int = 6):
    for _ in range(states):
        # small integers half of the time, so that equations in pre are met now and then
        s = {n: Fraction(r.randint(-2, 2)) if r.random() < 0.5 else
             Fraction(r.randint(-6, 6), r.choice([1, 2, 3])) for n in VARS}
        try:
            end = refuted_at(f, s, r, runs)
        except Unknown:
            return None
        if end is not None:
            return s, end
    return None


# ───────────────────────────── the campaign ─────────────────────────────

def archive_text(f) -> str:
    decls = " ".join(f"Real {n};" for n in VARS)
    return (f'ArchiveEntry "fuzz"\nProgramVariables {decls} End.\n'
            f"Problem\n  {pretty(f)}\nEnd.\nEnd.\n")


def _certified_refutation(f, seed: int) -> str | None:
    from dl.sim.certify import certified_falsify
    from dl.sim.simulate import Unsupported as SimUnsupported
    try:
        outcome = certified_falsify(f, runs=6, steps=6, seed=seed)
    except (SimUnsupported, ValueError, ArithmeticError):
        return None
    if outcome.certified:
        return f"proved, and --falsify certifies a violating run: {outcome.message}"
    return None


def check_one(f, r: random.Random, timeout: float = 2.0, falsify: bool = False) -> dict:
    """Verify ``f`` through the reader and the pipeline; attack what it says."""
    from dl.verify import verify_entry
    text = archive_text(f)
    entry = parse_archive(text, "<fuzz>").entries[0]
    out = {"formula": pretty(f), "status": None, "hole": None}
    if entry.expanded_problem() != f:
        out["hole"] = f"the reader reads {pretty(entry.expanded_problem())} back"
        return out
    res = verify_entry(entry, timeout=timeout)
    out["status"] = res.status
    if res.status == "proved":
        cx = search_counterexample(f, r)
        if cx is not None:
            start, end = cx
            out["hole"] = (f"proved, but from {_show(start)} a run ends in {_show(end)} "
                           f"where the postcondition is false")
        elif falsify:
            # the prover and the certified falsifier must never both be right
            out["hole"] = _certified_refutation(f, r.randrange(1000))
    elif res.status == "refuted":
        failing = [o for o in res.obligations if o.counterexample]
        if not failing:
            out["hole"] = "refuted without a counterexample"
        else:
            env = {k: Fraction(v) for k, v in failing[0].counterexample.items()}
            env = {n: env.get(n, Fraction(0)) for n in VARS} | env
            try:
                if refuted_at(f, env, r, 1) is None:
                    out["hole"] = f"refuted, but the statement holds at {_show(env)}"
            except Unknown:
                pass
    return out


# Kernel rules with adversarial arguments: (rule, argument makers) — the arguments come from the
# same random generator, so side conditions (fresh names, constant context, linear ghosts,
# continuous cofactors, instantiation capture) are attacked with arbitrary terms and formulas.
def _rule_moves(gen: Gen):
    pos = lambda s: [i + 1 for i in range(len(s.succ))] + [-(i + 1) for i in range(len(s.ante))]
    r = gen.r
    return [
        ("cut", lambda s: [(gen.formula(1),)]),
        ("ghost", lambda s: [(r.choice(VARS + ("z", "x_0")), gen.term(1))]),
        ("hide", lambda s: [(p,) for p in pos(s)]),
        # one-step weakening: a random sub-sequent, and every position on the wrong side
        # (succedent positions listed as antecedent ones: must be refused)
        ("weaken", lambda s: [(tuple(-(i + 1) for i in range(len(s.ante)) if r.random() < 0.5),
                               tuple(i + 1 for i in range(len(s.succ)) if r.random() < 0.5)),
                              (tuple(pos(s)), ()), ((), tuple(pos(s)))]),
        ("loop", lambda s: [(p, gen.formula(1)) for p in pos(s)]),
        ("dC", lambda s: [(p, gen.atom()) for p in pos(s)]),
        ("dG", lambda s: [(p, r.choice(VARS + ("z",)), gen.term(1), gen.term(1)) for p in pos(s)]),
        ("dbx", lambda s: [(p, gen.term(1)) for p in pos(s)]),
        ("monotone", lambda s: [(p, gen.formula(1)) for p in pos(s)]),
        ("allL", lambda s: [(p, gen.term(1)) for p in pos(s)]),
        ("existsR", lambda s: [(p, gen.term(1)) for p in pos(s)]),
        ("existsR_assign", lambda s: [(p, gen.term(1)) for p in pos(s)]),
        # contextual rewriting at every sub-position, the replacement over the same names as
        # the binders around it (a hole under [x:=e] or \\forall x whose B mentions x)
        ("CE", lambda s: [(p, path, _replacement(gen, s.at(p), path))
                          for p in pos(s) for path in _subpaths(s.at(p))]),
        ("CMon", lambda s: [(p, path, _replacement(gen, s.at(p), path))
                            for p in pos(s) for path in _subpaths(s.at(p))]),
        # ODE reduction: any non-empty set of an ODE's variables, read or not
        ("dropODE", lambda s: [(p, tuple(r.sample(_ode_vars(s.at(p)), k)))
                               for p in pos(s) if _ode_vars(s.at(p))
                               for k in range(1, len(_ode_vars(s.at(p))) + 1)]),
        ("dbx", lambda s: [(p, Number(r.randint(-2, 2))) for p in pos(s)]),   # constant cofactors
    ] + 4 * [(name, lambda s: [(p,) for p in pos(s)]) for name in (
        "implyR", "andL", "andR", "orL", "orR", "notL", "notR", "implyL", "allR", "existsL",
        "assignb", "assignb_eq", "randomb", "testb", "composeb", "choiceb", "box_and",
        "box_forall", "box_implies_constant", "vacuous", "godel", "dW", "dI", "barrier")]


def _subpaths(f, here=(), depth=0):
    """Every sub-position of ``f`` that the contextual rules accept (bounded depth)."""
    from dl.kernel import RuleError
    from dl.kernel.congruence import subformula
    out = [here] if here else []
    if depth >= 5:
        return out
    for i in (0, 1):
        try:
            child, _ = subformula(f, (i,))
        except RuleError:
            continue
        out += _subpaths(child, here + (i,), depth + 1)
    return out


def _replacement(gen: Gen, f, path):
    """A replacement for the sub-formula at ``path``: random, or the sub-formula with one
    variable swapped for another (a near miss that only a binder around it tells apart)."""
    from dl.kernel.congruence import subformula
    from dl.semantics import substitute
    a, _ = subformula(f, path)
    r = gen.r
    if r.random() < 0.5:
        try:
            return substitute(a, {r.choice(VARS): Var(r.choice(VARS))})
        except Exception:
            pass
    return gen.formula(1)


def _ode_vars(f):
    if isinstance(f, Box) and isinstance(f.program, ODE):
        return list(f.program.variables)
    return []


def kernel_attack(f, gen: Gen, timeout: float = 2.0, moves: int | None = None):
    """Random kernel rule applications with random arguments, then ``auto`` on what is left;
    the verdict step decides.  Returns (status, rules applied)."""
    from dl.pipeline.verdict import verdict
    from dl.tactics.auto import auto
    from dl.tactics.core import ProofSession, TacticFailed
    session = ProofSession(f, timeout=timeout)
    applied = []
    table = _rule_moves(gen)
    moves = gen.r.randint(1, 4) if moves is None else moves
    for _ in range(moves):
        goals = session.goals()
        if not goals:
            break
        g = gen.r.choice(goals)
        for _attempt in range(20):          # a few tries for a rule that applies here
            name, make = gen.r.choice(table)
            options = make(session.sequent(g))
            if not options:
                continue
            args = gen.r.choice(options)
            try:
                session.apply(g, name, *args)
            except TacticFailed:
                continue
            applied.append(f"{name}({', '.join(str(a) for a in args)})")
            break
    try:
        auto(session)
    except TacticFailed:
        return "error", applied
    return verdict("fuzz", f, session, 0.0, "kernel fuzz").status, applied


def kernel_campaign(count: int, seed: int, timeout: float = 2.0, verbose: bool = False):
    gen, sem_rng = Gen(random.Random(seed)), random.Random(seed + 1)
    stats: dict[str, int] = {}
    holes = []
    for i in range(count):
        f = gen.statement()
        status, applied = kernel_attack(f, gen, timeout)
        stats[status] = stats.get(status, 0) + 1
        if status == "proved":
            cx = search_counterexample(f, sem_rng)
            if cx is not None:
                holes.append({"formula": pretty(f), "hole": f"proved by {applied} + auto, but "
                              f"from {_show(cx[0])} a run ends in {_show(cx[1])}"})
                print(f"HOLE #{i}: {holes[-1]['formula']}\n    {holes[-1]['hole']}", flush=True)
        if verbose:
            print(f"#{i} {status}: {pretty(f)}  after {applied}", flush=True)
    return stats, holes


# ───────────────────────────── definitions: the expander against a direct reading ─────────────────────────────
#
# A random Definitions block (constants, functions, predicates, programs, each using earlier
# ones; parameter names drawn from the state's variable names on purpose) and a Problem that
# uses them.  The reader's expansion is evaluated exactly at random states and compared with a
# direct reading of the definitions that never substitutes: a use ``f(e)`` evaluates ``e``,
# then f's body in the *state* with f's parameters set to the values (a body's other
# variables are the state's, whoever calls it).  A refused expansion is fine; a different
# truth value is a hole (the expanded Problem is what gets proved).  No z3 here: a campaign of
# thousands of archives costs seconds.

DEF_VARS = ("x", "y", "z")
DEF_PARAMS = ("x", "y", "z", "u")


class DefGen:
    def __init__(self, rng: random.Random):
        self.r = rng
        self.defs: list[tuple] = []       # (kind, name, params, body)

    def _visible(self, kind):
        return [d for d in self.defs if d[0] == kind]

    def term(self, scope, depth=2):
        r = self.r
        if depth == 0 or r.random() < 0.3:
            if r.random() < 0.7:
                return Var(r.choice(scope))
            return Number(r.randint(-2, 3))
        uses = self._visible("func")
        k = r.randrange(5 if uses else 4)
        if k == 0:
            return Plus(self.term(scope, depth - 1), self.term(scope, depth - 1))
        if k == 1:
            return Minus(self.term(scope, depth - 1), self.term(scope, depth - 1))
        if k == 2:
            return Times(self.term(scope, depth - 1), self.term(scope, depth - 1))
        if k == 3:
            return Neg(self.term(scope, depth - 1))
        _, name, params, _ = r.choice(uses)
        return Apply(name, tuple(self.term(scope, depth - 1) for _ in params))

    def formula(self, scope, depth=1):
        r = self.r
        preds = self._visible("pred")
        progs = self._visible("prog")
        k = r.randrange(6)
        if depth == 0 or k <= 1:
            return Cmp(r.choice(OPS), self.term(scope, 1), self.term(scope, 1))
        if k == 2:
            return And(self.formula(scope, depth - 1), self.formula(scope, depth - 1))
        if k == 3:
            return Imply(self.formula(scope, depth - 1), self.formula(scope, depth - 1))
        if k == 4 and preds:
            _, name, params, _ = r.choice(preds)
            return PredApply(name, tuple(self.term(scope, 1) for _ in params))
        if progs:
            _, name, _, _ = r.choice(progs)
            return Box(ProgramSymbol(name), self.formula(scope, depth - 1))
        return Not(self.formula(scope, depth - 1))

    def program(self):
        r = self.r
        steps = []
        for _ in range(r.randint(1, 2)):
            if r.random() < 0.75:
                steps.append(Assign(r.choice(DEF_VARS), self.term(DEF_VARS, 1)))
            else:
                steps.append(Test(Cmp(r.choice(OPS), self.term(DEF_VARS, 1), Number(0))))
        progs = self._visible("prog")
        if progs and r.random() < 0.3:
            steps.append(ProgramSymbol(r.choice(progs)[1]))
        out = steps[0]
        for st in steps[1:]:
            out = Compose(out, st)
        return out

    def definitions(self, n=None):
        r = self.r
        self.defs = []
        for i in range(r.randint(2, 4) if n is None else n):
            kind = r.choice(("func", "func", "pred", "prog", "const"))
            if kind == "prog":
                self.defs.append(("prog", f"a{i}", (), self.program()))
                continue
            params = () if kind == "const" else tuple(
                r.sample(DEF_PARAMS, r.randint(1, 2)))
            # the body may read the state's variables besides the parameters
            scope = tuple(dict.fromkeys(params + DEF_VARS))
            body = self.formula(scope, 1) if kind == "pred" else self.term(scope, 2)
            self.defs.append(("pred" if kind == "pred" else "func", f"{'p' if kind == 'pred' else 'f'}{i}",
                              params, body))
        return list(self.defs)


def definitions_text(defs) -> str:
    lines = []
    for kind, name, params, body in defs:
        ps = ", ".join(f"Real {p}" for p in params)
        if kind == "func":
            lines.append(f"  Real {name}({ps}) = {pretty(body)};")
        elif kind == "pred":
            lines.append(f"  Bool {name}({ps}) <-> {pretty(body)};")
        else:
            lines.append(f"  HP {name} ::= {{ {pretty(body)} }};")
    return "\n".join(lines)


def _dev(t, s, defs, ps=None):
    """A term's value in state ``s`` under the parameters ``ps`` of the definition whose body
    it is written in (a parameter hides the state variable of its name, only there)."""
    ps = ps or {}
    match t:
        case Apply(name, args):
            _, _, params, body = defs[name]
            vals = [_dev(a, s, defs, ps) for a in args]
            return _dev(body, s, defs, dict(zip(params, vals)))   # the caller's ps end here
        case Number(v):
            return Fraction(v)
        case Var(n):
            return ps[n] if n in ps else s[n]
        case Neg(a):
            return -_dev(a, s, defs, ps)
        case Plus(a, b):
            return _dev(a, s, defs, ps) + _dev(b, s, defs, ps)
        case Minus(a, b):
            return _dev(a, s, defs, ps) - _dev(b, s, defs, ps)
        case Times(a, b):
            return _dev(a, s, defs, ps) * _dev(b, s, defs, ps)
    raise Unknown(f"term {t!r}")


def _drun(a, s, defs, ps=None):
    """The one run of a deterministic program from ``s`` (None: a test failed)."""
    ps = ps or {}
    match a:
        case ProgramSymbol(name):
            return _drun(defs[name][3], s, defs, {})      # a program reads the state only
        case Assign(x, e):
            return {**s, x: _dev(e, s, defs, ps)}
        case Test(c):
            return s if _dtruth(c, s, defs, ps) else None
        case Compose(p, q):
            mid = _drun(p, s, defs, ps)
            hidden = _assigned(p, defs)      # bound from here on: the state's, not parameters
            return None if mid is None else _drun(
                q, mid, defs, {k: v for k, v in ps.items() if k not in hidden})
    raise Unknown(f"program {a!r}")


def _assigned(a, defs) -> set[str]:
    """The variables a generated program assigns (every one on its only path)."""
    match a:
        case ProgramSymbol(name):
            return _assigned(defs[name][3], defs)
        case Assign(x, _):
            return {x}
        case Test():
            return set()
        case Compose(p, q):
            return _assigned(p, defs) | _assigned(q, defs)
    raise Unknown(f"program {a!r}")


def _dtruth(f, s, defs, ps=None) -> bool:
    ps = ps or {}
    match f:
        case PredApply(name, args):
            _, _, params, body = defs[name]
            vals = [_dev(a, s, defs, ps) for a in args]
            return _dtruth(body, s, defs, dict(zip(params, vals)))
        case Box(a, p):
            end = _drun(a, s, defs, ps)
            # a parameter is replaced where it is free (KeYmaera X's reading): after a
            # program that assigns its name, that name is the state's variable again
            hidden = _assigned(a, defs)
            return True if end is None else _dtruth(
                p, end, defs, {k: v for k, v in ps.items() if k not in hidden})
        case Cmp(op, a, b):
            return _CMPS[op](_dev(a, s, defs, ps), _dev(b, s, defs, ps))
        case Not(p):
            return not _dtruth(p, s, defs, ps)
        case And(p, q):
            return _dtruth(p, s, defs, ps) and _dtruth(q, s, defs, ps)
        case Imply(p, q):
            return (not _dtruth(p, s, defs, ps)) or _dtruth(q, s, defs, ps)
        case TrueF():
            return True
    raise Unknown(f"formula {type(f).__name__}")


def definitions_one(gen: DefGen, r: random.Random, states: int = 12, prove: bool = False,
                    timeout: float = 2.0) -> dict:
    """One random archive with definitions: ``{"status": ..., "hole": ...}``."""
    from dl.parse import DefinitionError, ParseError
    defs = gen.definitions()
    problem = gen.formula(DEF_VARS, 2)
    text = (f'ArchiveEntry "fuzz"\nDefinitions\n{definitions_text(defs)}\nEnd.\n'
            f"ProgramVariables Real x; Real y; Real z; End.\n"
            f"Problem\n  {pretty(problem)}\nEnd.\nEnd.\n")
    out = {"text": text, "status": "expanded", "hole": None}
    try:
        (entry,) = parse_archive(text, "<fuzz>").entries
        if entry.error:
            out["status"] = "refused"
            return out
        expanded = entry.expanded_problem()
    except (DefinitionError, ParseError):
        out["status"] = "refused"
        return out
    table = {name: (kind, name, params, body) for kind, name, params, body in defs}
    for _ in range(states):
        st = {v: Fraction(r.randint(-6, 6), r.choice((1, 1, 2))) for v in DEF_VARS}
        try:
            meant = _dtruth(problem, st, table)
            got = _dtruth(expanded, st, {})
        except Unknown:
            continue
        if meant != got:
            out["hole"] = (f"at {_show(st)} the Problem means {meant} but its expansion "
                           f"{pretty(expanded)} is {got}")
            return out
    if prove:
        from dl.verify import verify_entry
        res = verify_entry(entry, timeout=timeout)
        out["status"] = res.status
        if res.status == "proved":
            for _ in range(40):
                st = {v: Fraction(r.randint(-8, 8), r.choice((1, 2, 3))) for v in DEF_VARS}
                try:
                    if not _dtruth(problem, st, table):
                        out["hole"] = f"proved, but false at {_show(st)}"
                        return out
                except Unknown:
                    continue
    return out


def definitions_campaign(count: int, seed: int, prove_every: int = 0, timeout: float = 2.0,
                         verbose: bool = False):
    gen, r = DefGen(random.Random(seed)), random.Random(seed + 1)
    stats: dict[str, int] = {}
    holes = []
    for i in range(count):
        out = definitions_one(gen, r, prove=bool(prove_every) and i % prove_every == 0,
                              timeout=timeout)
        stats[out["status"]] = stats.get(out["status"], 0) + 1
        if out["hole"]:
            holes.append(out)
            print(f"HOLE #{i}: {out['hole']}\n{out['text']}", flush=True)
        elif verbose:
            print(f"#{i} {out['status']}", flush=True)
    return stats, holes


# ───────────────────────────── Bellerophon tactic texts ─────────────────────────────
#
# Random tactic texts (steps at top-level and sub-positions, locators, cuts with random
# formulas, branching) replayed by the interpreter WITHOUT the auto fallback: whatever they
# prove is attacked by exact runs like any proved statement.  A tactic that stops or leaves
# goals open is fine; "proved" for a statement with a violating run is a hole.

_TACTIC_POSITIONS = ("1", "-1", "1.1", "1.0", "1.1.1", "1.1.0", "2", "'R", "'L", "'Rlast")


def tactic_text(gen: Gen, f) -> str:
    r = gen.r
    steps = ["implyR(1)"] if r.random() < 0.7 else []     # most statements are pre -> [a]post
    for _ in range(r.randint(1, 3)):
        p = r.choice(_TACTIC_POSITIONS) if r.random() < 0.6 else "1"
        k = r.randrange(12)
        if k == 0:
            steps.append(f'dC("{pretty(gen.atom())}", {p})')
        elif k == 1:
            steps.append(f'loop("{pretty(gen.formula(1))}", {p})')
        elif k == 2:
            steps.append(f'cut("{pretty(gen.atom())}")')
        elif k == 3:
            steps.append(r.choice(("QE", "master", "auto", "prop", "unfold", "closeId")))
        elif k == 4:
            steps.append(f'dG("{r.choice(("z", "x"))}", "{pretty(gen.term(1))}", "0", {p})'
                         if r.random() < 0.5 else f"dbx({p})")
        else:
            steps.append(f"{r.choice(('implyR', 'andL', 'orR', 'dI', 'dW', 'solve', 'ODE', 'composeb', 'choiceb', 'assignb', 'testb', 'randomb', 'dIClose', 'boxAnd', 'allR', 'hideL', 'hideR', 'existsL'))}({p})")
    # most steps optional (``?(t)``: skipped where they do not apply), so that the text goes
    # on past a step that does not fit and more texts end in a proof
    steps = [st if r.random() < 0.1 else f"?({st})" for st in steps]
    if r.random() < 0.8:
        steps.append(r.choice(("master", "auto", "QE")))    # close what the steps left
    text = "; ".join(steps)
    if r.random() < 0.1:
        text = f"{text}; <({r.choice(('QE', 'master', 'nil', 'auto'))}, {r.choice(('QE', 'dW(1); QE', 'nil'))})"
    return text


def tactic_one(gen: Gen, r: random.Random, timeout: float = 2.0) -> dict:
    import tempfile
    from dl.verify import verify_file
    f = gen.statement()
    tactic = tactic_text(gen, f)
    text = archive_text(f).replace("\nEnd.\nEnd.\n", f'\nEnd.\nTactic "fuzz"\n  {tactic}\nEnd.\nEnd.\n')
    out = {"formula": pretty(f), "tactic": tactic, "status": None, "hole": None}
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.kyx"
        path.write_text(text, encoding="utf-8")
        try:
            res = verify_file(path, timeout=timeout, fallback=False)
        except Exception as exc:           # a traceback out of dl verify is a bug of its own
            out["status"] = "crash"
            out["hole"] = f"dl verify raised {type(exc).__name__}: {exc}"
            return out
    if res.error:
        out["status"] = "file error"
        return out
    (e,) = res.entries
    out["status"] = e.status
    if e.status == "proved":
        cx = search_counterexample(f, r)
        if cx is not None:
            out["hole"] = (f"proved by the tactic, but from {_show(cx[0])} a run ends in "
                           f"{_show(cx[1])}")
    return out


def tactic_campaign(count: int, seed: int, timeout: float = 2.0, verbose: bool = False):
    gen, r = Gen(random.Random(seed)), random.Random(seed + 1)
    stats: dict[str, int] = {}
    holes = []
    for i in range(count):
        out = tactic_one(gen, r, timeout)
        stats[out["status"]] = stats.get(out["status"], 0) + 1
        if out["hole"]:
            holes.append(out)
            print(f"HOLE #{i}: {out['formula']}\n    tactic {out['tactic']}\n    {out['hole']}",
                  flush=True)
        elif verbose:
            print(f"#{i} {out['status']}: {out['formula']}  by  {out['tactic']}", flush=True)
    return stats, holes


def _show(s: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(s.items()))


def campaign(count: int, seed: int, timeout: float = 2.0, verbose: bool = False,
             falsify: bool = False):
    gen_rng, sem_rng = random.Random(seed), random.Random(seed + 1)
    gen = Gen(gen_rng)
    stats: dict[str, int] = {}
    holes = []
    for i in range(count):
        f = gen.statement()
        out = check_one(f, sem_rng, timeout, falsify)
        stats[out["status"]] = stats.get(out["status"], 0) + 1
        if out["hole"]:
            holes.append(out)
            print(f"HOLE #{i}: {out['formula']}\n    {out['hole']}", flush=True)
        elif verbose:
            print(f"#{i} {out['status']}: {out['formula']}", flush=True)
    return stats, holes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=2.0)
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--falsify", action="store_true",
                    help="also run the certified falsifier on every proved statement")
    ap.add_argument("--kernel", action="store_true",
                    help="apply random kernel rules with random arguments before auto")
    ap.add_argument("--definitions", action="store_true",
                    help="random Definitions blocks: the expansion against a direct reading "
                         "(every 10th archive also proved and its verdict checked)")
    ap.add_argument("--tactics", action="store_true",
                    help="random Bellerophon tactic texts, replayed without the auto fallback")
    args = ap.parse_args(argv)
    cpu0 = time.process_time()
    if args.tactics:
        stats, holes = tactic_campaign(args.count, args.seed, args.timeout, args.verbose)
    elif args.definitions:
        stats, holes = definitions_campaign(args.count, args.seed, 10, args.timeout,
                                            args.verbose)
    elif args.kernel:
        stats, holes = kernel_campaign(args.count, args.seed, args.timeout, args.verbose)
    else:
        stats, holes = campaign(args.count, args.seed, args.timeout, args.verbose, args.falsify)
    ru = resource.getrusage(resource.RUSAGE_SELF)
    print(f"{args.count} statements, seed {args.seed}: {stats}; holes: {len(holes)}; "
          f"CPU {time.process_time() - cpu0:.1f} s (max RSS {ru.ru_maxrss // 1024} MB); "
          f"load {os.getloadavg()}")
    return 1 if holes else 0


if __name__ == "__main__":
    sys.exit(main())
