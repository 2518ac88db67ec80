"""z3 proposes, the exact evaluator decides: witnesses for the vacuity checks.

A discrete program (assignments, tests, ``;``, ``++``, ``x := *``) is encoded for z3 in
single-assignment form: each ``++`` gets a Boolean selector, each ``x := *`` a fresh real, so
one query ``Pre(s0) ∧ run(s0 -> s1) ∧ Goal(s1)`` asks for an initial state, the controller's
choices and a final state at once — linear in the size of the program, not in its number of
paths.  A ``sat`` answer is only a proposal: :meth:`Query.witness` reads the model as exact
rationals (pinning an irrational value to a nearby rational and asking again), then re-runs
the program *exactly* (:func:`run_exact`: :mod:`dl.arith.exact` evaluates every assignment,
test and the precondition on rationals) following the model's choices, and only then is there
a witness.  Nothing z3 says is believed otherwise, and an ``unsat`` here proves nothing (a
vacuity theorem needs a kernel proof: :mod:`dl.vacuity.checks`).

Every query runs under a deterministic z3 resource limit (no wall-clock budget), with z3's
default seed, so a check gives the same answer on a quiet and on a loaded machine.
"""
from __future__ import annotations

from fractions import Fraction

import z3

from dl.arith.exact import NotEvaluable, eval_formula, eval_term
from dl.sim.evaluate import Unsupported, fraction_to_z3, to_z3, to_z3_term
from dl.syntax import Assign, AssignAny, Choice, Compose, Formula, Program, Term, Test

RLIMIT = 300_000            # z3 resource units per query (a witness here needs < 60k)


class NoWitness(Exception):
    """The proposal does not survive the exact re-run (the message says where)."""


class _Plan:
    """The encoded program, mirrored: what :func:`run_exact` follows with a model."""
    __slots__ = ("kind", "a", "b", "c")

    def __init__(self, kind, a=None, b=None, c=None):
        self.kind, self.a, self.b, self.c = kind, a, b, c


class Encoder:
    """Encodes discrete programs over a shared environment of z3 terms."""

    def __init__(self, names):
        self.names = sorted(names)
        self.initial = {n: z3.Real(n) for n in self.names}
        self.fresh = 0

    def _new(self, stem: str, sort=z3.Real):
        self.fresh += 1
        return sort(f"{stem}!{self.fresh}")

    def program(self, a: Program, env: dict) -> tuple[dict, object, _Plan]:
        """(env after, constraint, plan)."""
        match a:
            case Assign(x, e):
                return {**env, x: to_z3_term(e, env)}, z3.BoolVal(True), _Plan("assign", x, e)
            case AssignAny(x):
                v = self._new(x)
                return {**env, x: v}, z3.BoolVal(True), _Plan("any", x, v)
            case Test(c):
                return env, to_z3(c, env), _Plan("test", c)
            case Compose(p, q):
                e1, c1, p1 = self.program(p, env)
                e2, c2, p2 = self.program(q, e1)
                return e2, z3.And(c1, c2), _Plan("seq", p1, p2)
            case Choice(p, q):
                sel = self._new("choice", z3.Bool)
                e1, c1, p1 = self.program(p, env)
                e2, c2, p2 = self.program(q, env)
                out = dict(env)
                for x in set(e1) | set(e2):
                    l, r = e1.get(x, env.get(x)), e2.get(x, env.get(x))
                    if l is None or r is None:
                        raise Unsupported(f"{x} has no value on one branch")
                    out[x] = l if l is r else z3.If(sel, l, r)
                return out, z3.If(sel, c1, c2), _Plan("choice", sel, p1, p2)
        raise Unsupported(f"not a discrete program: {type(a).__name__}")

    def steps(self, progs, env: dict) -> tuple[dict, object, list[_Plan]]:
        cons, plans = [], []
        for a in progs:
            env, c, p = self.program(a, env)
            cons.append(c)
            plans.append(p)
        return env, z3.And(*cons) if cons else z3.BoolVal(True), plans


def _value(model, e) -> Fraction | None:
    v = model.eval(e, model_completion=True)
    if z3.is_rational_value(v):
        f = v.as_fraction()
        return Fraction(f.numerator, f.denominator)
    return None


def _approx(model, e) -> Fraction:
    v = model.eval(e, model_completion=True)
    if z3.is_algebraic_value(v):
        f = v.approx(20).as_fraction()
        return Fraction(f.numerator, f.denominator).limit_denominator(10 ** 6)
    raise NoWitness(f"z3 gave no number for {e}")


def run_exact(plans: list[_Plan], state: dict[str, Fraction], model,
              values: dict) -> dict[str, Fraction]:
    """Re-run the encoded steps on exact rationals, following the model's choices; raises
    :class:`NoWitness` at the first test that is false (or cannot be evaluated) exactly."""
    state = dict(state)
    work = list(reversed(plans))
    while work:
        p = work.pop()
        try:
            if p.kind == "assign":
                state[p.a] = eval_term(p.b, state)
            elif p.kind == "any":
                state[p.a] = values[p.b]
            elif p.kind == "test":
                if eval_formula(p.a, state) is not True:
                    raise NoWitness(f"the test ?{p.a} is false in the exact re-run")
            elif p.kind == "seq":
                work += [p.b, p.a]
            elif p.kind == "choice":
                taken = model.eval(p.a, model_completion=True)
                work.append(p.b if z3.is_true(taken) else p.c)
        except NotEvaluable as exc:
            raise NoWitness(f"cannot evaluate exactly: {exc}") from None
    return state


def _any_vars(plans) -> list:
    out, work = [], list(plans)
    while work:
        p = work.pop()
        if p.kind == "any":
            out.append(p.b)
        elif p.kind == "seq":
            work += [p.a, p.b]
        elif p.kind == "choice":
            work += [p.b, p.c]
    return out


class Query:
    """Questions ``Pre ∧ steps ∧ goal`` to z3 about one sequence of steps: ``Pre`` and the
    steps are translated once, each goal is asked in its own scope, each check under the
    resource limit."""

    def __init__(self, encoder: Encoder, pre: Formula, progs, rlimit: int = RLIMIT):
        self.encoder = encoder
        self.pre = pre
        self.answer = "unknown"
        self.encoded = False          # the precondition and the steps could be put to z3
        try:
            self.env, cons, self.plans = encoder.steps(progs, dict(encoder.initial))
            base = [to_z3(pre, encoder.initial), cons]
        except (Unsupported, KeyError) as exc:
            self.answer = f"cannot encode: {exc}"
            return
        # a fresh solver per question: pushing a scope turns z3 to its incremental core,
        # which is far slower on nonlinear goals than a fresh solver's nlsat
        self.base = base
        self.rlimit = rlimit
        self.encoded = True
        self.keys = [encoder.initial[n] for n in encoder.names] + _any_vars(self.plans)

    def solve(self, goal: Formula | None = None, extra=None):
        """A witness ``(initial state, final state)`` of ``Pre ∧ steps ∧ goal(final)`` that
        survives the exact re-run, or None (``self.answer`` says what z3 said)."""
        if not self.encoded:
            return None
        s = z3.Solver()
        s.set("rlimit", self.rlimit)
        s.add(*self.base)
        try:
            if goal is not None:
                s.add(to_z3(goal, self.env))
            if extra is not None:
                s.add(extra)
        except (Unsupported, KeyError) as exc:
            self.answer = f"cannot encode: {exc}"
            return None
        r = s.check()
        self.answer = str(r)
        if r != z3.sat:
            return None
        return self._exact(s, goal)

    def _exact(self, s, goal):
        keys = self.keys
        # pin irrational values to nearby rationals, one at a time (z3 decides if it fits);
        # the values read before stay pinned too, so a new model cannot move them
        model = s.model()
        for i, k in enumerate(keys):
            if _value(model, k) is not None:
                continue
            try:
                q = _approx(model, k)
            except NoWitness:
                return None
            s.add(*[j == fraction_to_z3(_value(model, j)) for j in keys[:i]], k == fraction_to_z3(q))
            if s.check() != z3.sat:
                return None
            model = s.model()
        init = {n: _value(model, self.encoder.initial[n]) for n in self.encoder.names}
        values = {v: _value(model, v) for v in _any_vars(self.plans)}
        if any(v is None for v in init.values()) or any(v is None for v in values.values()):
            return None
        try:
            if eval_formula(self.pre, init) is not True:
                return None
            final = run_exact(self.plans, init, model, values)
            if goal is not None and eval_formula(goal, final) is not True:
                return None
        except (NoWitness, NotEvaluable):
            return None
        return init, final


def shown_state(state: dict[str, Fraction], names=None) -> dict[str, str]:
    keys = sorted(state) if names is None else [n for n in names if n in state]
    return {k: str(state[k]) for k in keys}


__all__ = ["Encoder", "Query", "NoWitness", "run_exact", "shown_state", "RLIMIT"]
