"""The kernel's rules for ODEs under a diamond (dl/kernel/ode_diamond.py): what each accepts,
what it must refuse, and the false goals of docs LIVENESS.md that must stay unprovable —
finite-time blow-up, leaving the domain, progress converging to zero, open and closed
boundaries."""
from __future__ import annotations

import functools
import itertools
import pytest
from hypothesis import given, settings, strategies as st

from dl.kernel import Provable, RuleError, Sequent
from dl.parse import parse_formula, parse_term
from dl.syntax import ODE, Diamond, Formula, Number, Plus, Times, Var
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.ode_diamond import polynomial_solution, prove_reach


def F(s: str) -> Formula:
    return parse_formula(s)


def T(s: str):
    return parse_term(s)


def S(ante=(), succ=()) -> Sequent:
    return Sequent(tuple(map(F, ante)), tuple(map(F, succ)))


def sol(**terms) -> tuple:
    return tuple((x, T(t)) for x, t in terms.items())


def premises(goal: Sequent, rule: str, *args) -> tuple[Sequent, ...]:
    return Provable.start(goal).apply(0, rule, *args).subgoals


def refused(goal: Sequent, rule: str, *args) -> str:
    with pytest.raises(RuleError) as info:
        Provable.start(goal).apply(0, rule, *args)
    return str(info.value)


def closes(goal: Sequent | Formula, steps) -> bool:
    """Run ``steps`` (rule, args) on the first open goal, then QE every premise left: all
    closed?"""
    s = ProofSession(goal, timeout=2.0)
    for rule, *args in steps:
        s.apply(s.goals()[0], rule, *args)
    for g in s.goals():
        s.qe(g)
    return s.proved


# ───────────────────────────── diamond_solve ─────────────────────────────

MOTION = "<{x'=v, v'=a, t'=1 & t<=T}>t>=T"
MOTION_SOLUTION = sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+s")


def test_solve_premise_is_the_solution_with_the_domain_all_the_way():
    (p,) = premises(S(["t=0", "T>0"], [MOTION, "d>0"]), "diamond_solve", 1, "s", "u",
                    MOTION_SOLUTION)
    assert p == S(["t=0", "T>0"],
                  ["\\exists s (s>=0 & \\forall u (0<=u & u<=s -> t+u<=T) & t+s>=T)", "d>0"])


def test_solve_substitutes_every_variable_at_once_in_P():
    # the postcondition reads x and v: both replaced by their solutions, simultaneously
    (p,) = premises(S([], ["<{x'=v, v'=a}>x+v>=0"]), "diamond_solve", 1, "s", "u",
                    sol(x="x+v*s+a/2*s^2", v="v+a*s"))
    assert p == S([], ["\\exists s (s>=0 & \\forall u (0<=u & u<=s -> true) "
                       "& x+v*s+a/2*s^2+(v+a*s)>=0)"])


def test_solve_proves_the_clock_reaching_T():
    goal = F("t=0 & T>0 -> <{x'=v, v'=a, t'=1 & t<=T}>t>=T")
    assert closes(goal, [("implyR", 1), ("diamond_solve", 1, "s", "u", MOTION_SOLUTION),
                         ("existsR", 1, T("T-t"))])


def test_solve_accepts_any_equal_polynomial_and_division_by_numbers():
    # the identity is of normal forms, not of the way the terms are written
    (p,) = premises(S([], ["<{x'=2*y/3, y'=1}>x>=0"]), "diamond_solve", 1, "s", "u",
                    sol(x="x + (2/3)*(y*s + s*s/2)", y="s + y"))
    assert p == S([], ["\\exists s (s>=0 & \\forall u (0<=u & u<=s -> true) "
                       "& x + (2/3)*(y*s + s*s/2)>=0)"])


def test_solve_zero_duration_needs_only_the_domain_now():
    # the first instant: a closed domain that the flow leaves at once still holds a run of
    # length 0 (x'=1 leaves x<=0 at x=0) ...
    assert closes(F("x=0 -> <{x'=1 & x<=0}>true"),
                  [("implyR", 1), ("diamond_solve", 1, "s", "u", sol(x="x+s")),
                   ("existsR", 1, T("0"))])
    # ... and a closed boundary the flow enters is fine for positive durations
    assert closes(F("x=0 -> <{x'=-1 & x<=0}>x<=-1"),
                  [("implyR", 1), ("diamond_solve", 1, "s", "u", sol(x="x-s")),
                   ("existsR", 1, T("1"))])


@pytest.mark.parametrize("solution, why", [
    (sol(x="x+v*s+a*s^2", v="v+a*s", t="t+s"), "does not solve x'"),        # wrong derivative
    (sol(x="x+1+v*s+a/2*s^2", v="v+a*s", t="t+s"), "is not x at s = 0"),    # wrong start
    (sol(x="v*s+a/2*s^2", v="v+a*s", t="t+s"), "is not x at s = 0"),
    (sol(x="x+v*s+a/2*s^2", v="v+a*s"), "exactly one term for each"),       # t missing
    (sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+s", w="w"), "exactly one term"),
    (sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+u"), "mentions u"),             # σ inside y
    (sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+s*x'"), "differential"),
    (sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+s/s"), "not a polynomial"),
    (sol(x="x+v*s+a/2*s^2", v="v+a*s", t="t+s+0*f(s)"), "not a polynomial"),
    ((("x", T("x")), ("x", T("x")), ("v", T("v")), ("t", T("t"))), "exactly one term"),
], ids=["derivative", "start", "start0", "missing", "extra", "sigma", "prime", "division",
        "function", "twice"])
def test_solve_refuses_what_is_not_the_solution(solution, why):
    assert why in refused(S(["t=0"], [MOTION]), "diamond_solve", 1, "s", "u", solution)


@pytest.mark.parametrize("goal, tau, sigma", [
    (S(["s=1"], [MOTION]), "s", "u"),                 # τ named in the sequent
    (S(["u=1"], [MOTION]), "s", "u"),                 # σ named in the sequent
    (S([], [MOTION]), "s", "s"),                      # the same name twice
    (S([], [MOTION]), "s'", "u"),                     # not an identifier
    (S([], [MOTION]), "", "u"),
    (S([], ["<{x'=v, v'=a, t'=1 & t<=T}>\\exists s s>t"]), "s", "u"),   # bound in P
])
def test_solve_refuses_names_that_are_not_fresh(goal, tau, sigma):
    refused(goal, "diamond_solve", 1, tau, sigma, MOTION_SOLUTION)


def test_solve_refuses_capture_in_the_postcondition():
    # x ↦ x+a*s under ∀a would capture a
    msg = refused(S([], ["<{x'=a}>\\forall a x>a"]), "diamond_solve", 1, "s", "u",
                  sol(x="x+a*s"))
    assert "diamond_solve" in msg


@pytest.mark.parametrize("goal, solution", [
    (S([], ["<{x'=1}>x'>0"]), sol(x="x+s")),                        # x' in P
    (S(["<{x'=1}>x>0"], []), sol(x="x+s")),                          # antecedent
    (S([], ["[{x'=1}]x>0"]), sol(x="x+s")),                          # a box
    (S([], ["<x:=1;>x>0"]), sol(x="x+s")),                           # not an ODE
    (S([], ["<{x'=1/x}>x>2"]), sol(x="x+s")),                        # f not a polynomial
])
def test_solve_refuses_other_shapes(goal, solution):
    pos = -1 if goal.ante else 1
    refused(goal, "diamond_solve", pos, "s", "u", solution)


# ───────────────────────────── diamond_refine ─────────────────────────────

def test_refine_premises_are_the_diamond_in_R_and_the_box_of_Q():
    p1, p2 = premises(S(["x=0"], ["<{x'=1 & x>=0}>x>=1", "d>0"]), "diamond_refine", 1, F("true"))
    assert p1 == S(["x=0"], ["<{x'=1 & true}>x>=1", "d>0"])
    assert p2 == S(["x=0"], ["[{x'=1 & true}]x>=0", "d>0"])


@pytest.mark.parametrize("goal, r", [
    (S([], ["<{x'=1 & x>=0}>x>=1"]), F("[{x'=1}]x>=0")),     # R not first-order
    (S(["<{x'=1 & x>=0}>x>=1"], []), F("true")),             # antecedent
    (S([], ["[{x'=1 & x>=0}]x>=1"]), F("true")),             # a box
    (S([], ["<{x'=1 & x>=0}>x>=1"]), T("x")),                # not a formula
])
def test_refine_refuses(goal, r):
    refused(goal, "diamond_refine", -1 if goal.ante else 1, r)


def test_refine_then_solve_proves_a_domain_the_box_keeps():
    # x>=0 is not in the diamond's domain once refined; the box premise brings it back
    s = ProofSession(F("x=0 & t=0 -> <{x'=1, t'=1 & x>=0 & t<=1}>t>=1"), timeout=2.0)
    (g,) = s.apply(0, "implyR", 1)
    diamond, box = s.apply(g, "diamond_refine", 1, F("t<=1"))
    auto(s, box)                                 # [{x'=1,t'=1 & t<=1}](x>=0 & t<=1)
    prove_reach(s, diamond, T("1-t"))
    assert s.proved


# ───────────────────────────── diamond_ghost ─────────────────────────────

def test_ghost_drops_affine_equations_nothing_reads():
    (p,) = premises(S(["x=0"], ["<{x'=1, y'=x*y+x^2, z'=y-z & x<=1} @invariant(x>=0, y>0)>x>=1",
                                "d>0"]), "diamond_ghost", 1, ("y", "z"))
    assert p == S(["x=0"], ["<{x'=1 & x<=1}>x>=1", "d>0"])
    assert p.succ[0].program.invariants == (F("x>=0"),)     # the hint about y is dropped


@pytest.mark.parametrize("goal, drop, why", [
    (S([], ["<{x'=x^2, t'=1}>t>=1"]), ("x",), "not affine"),         # blow-up: x'=x^2
    (S([], ["<{t'=1, y'=y*y}>t>=1"]), ("y",), "not affine"),
    (S([], ["<{t'=1, y'=1/y}>t>=1"]), ("y",), "not a polynomial"),
    (S([], ["<{t'=1, y'=1}>t+y>=1"]), ("y",), "postcondition"),
    (S([], ["<{t'=1, y'=1 & y<=0}>t>=1"]), ("y",), "domain"),
    (S([], ["<{t'=y, y'=1}>t>=1"]), ("y",), "right-hand side of t'"),
    (S([], ["<{t'=1, y'=1}>y'>=1"]), ("y",), "postcondition"),
    (S([], ["<{t'=1}>t>=1"]), ("t",), "at least one"),
    (S([], ["<{t'=1, y'=1}>t>=1"]), (), "non-empty"),
    (S([], ["<{t'=1, y'=1}>t>=1"]), "y", "non-empty tuple"),
    (S([], ["<{t'=1, y'=1}>t>=1"]), ("z",), "not an ODE variable"),
    (S(["<{t'=1, y'=1}>t>=1"], []), ("y",), "succedent"),
    (S([], ["[{t'=1, y'=1}]t>=1"]), ("y",), "diamond"),
], ids=["blowup", "square", "division", "post", "domain", "kept", "prime", "all", "none",
        "string", "unknown", "antecedent", "box"])
def test_ghost_refuses(goal, drop, why):
    assert why in refused(goal, "diamond_ghost", -1 if goal.ante else 1, drop)


# ───────────────────────────── the false goals of LIVENESS.md ─────────────────────────────

FALSE_GOALS = {
    "blow-up": "x = 2 & t = 0 -> <{x' = x^2, t' = 1}> t >= 1",
    "domain ends first": "t = 0 -> <{t' = 1 & t <= 1}> t >= 2",
    "leaves the domain": "x = 0 & t = 0 -> <{x' = 1, t' = 1 & x <= 0}> t >= 1",
    "progress converging to zero": "x = 1 -> <{x' = -x, t' = 1}> x <= 0",
    "strict atom at its boundary": "x = 0 -> <{x' = 1 & x < 0}> true",
    # the flow points into x < 0, but a run starts in its domain: x = 0 is not in it
    "open domain, starting on its boundary": "x = 0 -> <{x' = -1 & x < 0}> true",
}

# candidate arguments: polynomial guesses of each solution (right and wrong), domains, drops
_GUESSES = [sol(x="x+x^2*s", t="t+s"), sol(x="x+x^2*s+x^3*s^2", t="t+s"), sol(t="t+s"),
            sol(x="x+s", t="t+s"), sol(x="x-x*s", t="t+s"), sol(x="x-x*s+x/2*s^2", t="t+s"),
            sol(x="x-s", t="t+s"), sol(x="x+s"), sol(x="x-s"), sol(x="x-x*s"),
            sol(x="x-x*s+x/2*s^2")]
_DOMAINS = [F("true"), F("x<=0"), F("t<=1"), F("t<=2"), F("x<0"), F("x<=1")]
_WITNESSES = [T(w) for w in ("0", "1", "2", "1/2", "1-t", "2-t", "x", "-x")]


def _diamond_steps(seq: Sequent):
    """Every way the three rules apply at position 1 (with the candidates above)."""
    f = seq.at(1)
    if not isinstance(f, Diamond) or not isinstance(f.program, ODE):
        return
    odevars = f.program.variables
    for guess in _GUESSES:
        yield ("diamond_solve", 1, "s", "u", guess)
    for r in _DOMAINS:
        yield ("diamond_refine", 1, r)
    for k in range(1, len(odevars)):
        for drop in itertools.combinations(odevars, k):
            yield ("diamond_ghost", 1, drop)


def _proves(seq: Sequent, depth: int) -> bool:
    """Does some sequence of at most ``depth`` diamond rules, then a witness, then QE (and
    auto for a box premise), close every premise?"""
    if depth < 0:
        return False
    for step in _diamond_steps(seq):
        try:
            head, *boxes = Provable.start(seq).apply(0, *step).subgoals
        except RuleError:
            continue
        if not all(_auto_proves(b) for b in boxes):
            continue
        if isinstance(head.at(1), Diamond):
            if _proves(head, depth - 1):
                return True
            continue
        # the solution's premise: QE directly, and with each witness
        if _qe_closes(head):
            return True
        for w in _WITNESSES:
            if _qe_closes(Provable.start(head).apply(0, "existsR", 1, w).subgoals[0]):
                return True
    return False


# the searches meet the same premises again and again: each is decided once (the kernel and
# z3's resource limit are deterministic)
@functools.cache
def _auto_proves(seq: Sequent) -> bool:
    s = ProofSession(seq, timeout=0.5)
    auto(s)
    return s.proved


@functools.cache
def _qe_closes(seq: Sequent) -> bool:
    # a small budget: z3 either proves these quickly or (on the quantified premises of the
    # false goals) answers unknown at any budget; the true siblings below close within it
    s = ProofSession(seq, timeout=0.5)
    return s.qe(0)


@pytest.mark.parametrize("name", FALSE_GOALS)
def test_false_goals_are_not_provable(name):
    (seq,) = Provable.start(F(FALSE_GOALS[name])).apply(0, "implyR", 1).subgoals
    assert not _proves(seq, depth=2)
    # and the tactic, with any of the witnesses, leaves it open
    for w in _WITNESSES:
        s = ProofSession(seq, timeout=2.0)
        try:
            prove_reach(s, 0, w)
        except TacticFailed:
            continue
        assert not s.proved, (name, w)


def test_the_search_proves_true_siblings():
    # the search above is strong enough to prove the true versions of the false goals
    for goal in ["t = 0 -> <{t' = 1 & t <= 2}> t >= 2",
                 "x = 0 & t = 0 -> <{x' = -1, t' = 1 & x <= 0}> t >= 1",
                 "x = 1 -> <{x' = -1, t' = 1}> x <= 0",
                 "x = 0 -> <{x' = 1 & x <= 0}> true",
                 "x = 1 -> <{x' = -1 & x > 0}> x <= 1/2",
                 "x = 2 & t = 0 -> <{x' = 1, t' = 1}> t >= 1"]:
        (seq,) = Provable.start(F(goal)).apply(0, "implyR", 1).subgoals
        assert _proves(seq, depth=2), goal


# ───────────────────────────── the tactic's solutions are the kernel's ─────────────────────────────

_VARS = ["a", "b", "c"]


@st.composite
def _triangular_odes(draw):
    """x1' = p1(consts), x2' = p2(x1, consts), ...: polynomial, triangular."""
    eqs = []
    for i, x in enumerate(_VARS[:draw(st.integers(1, 3))]):
        terms = [Number(draw(st.integers(-3, 3)))]
        for y in _VARS[:i] + ["k"]:
            c = draw(st.integers(-2, 2))
            if c:
                e = draw(st.integers(1, 2))
                terms.append(Times(Number(c), Var(y) if e == 1 else Times(Var(y), Var(y))))
        rhs = terms[0]
        for t in terms[1:]:
            rhs = Plus(rhs, t)
        eqs.append((x, rhs))
    return ODE(tuple(eqs))


@settings(max_examples=40, deadline=None)
@given(_triangular_odes(), st.integers(-3, 3))
def test_found_solutions_are_accepted_and_perturbed_ones_refused(ode, shift):
    solution = polynomial_solution(ode, "s")
    assert solution is not None
    goal = Sequent((), (Diamond(ode, F("true")),))
    Provable.start(goal).apply(0, "diamond_solve", 1, "s", "u", solution)
    if shift:
        (x, y), *rest = solution
        wrong = ((x, Plus(y, Times(Number(shift), Times(Var("s"), Var("s"))))), *rest)
        with pytest.raises(RuleError):
            Provable.start(goal).apply(0, "diamond_solve", 1, "s", "u", wrong)


def test_exact_numbers_in_the_identity():
    # 1/3 + 1/6 = 1/2 exactly: the check is in rationals, not floats
    (p,) = premises(S([], ["<{x'=1/2}>x>=0"]), "diamond_solve", 1, "s", "u",
                    sol(x="x+s/3+s/6"))
    assert p.succ[0].body.right.right == F("x+s/3+s/6>=0")
    refused(S([], ["<{x'=1/2}>x>=0"]), "diamond_solve", 1, "s", "u", sol(x="x+s/3+s/7"))
