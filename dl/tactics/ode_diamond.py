"""Proof search for ODEs under a diamond: ``<x'=f&Q> t >= T`` ("the ODE can run until T").

Everything here only *asks* the kernel (:mod:`dl.kernel.ode_diamond`'s rules, the box rules,
QE); a guess that is wrong leaves a goal open, never a wrong proof.  Two routes:

* :func:`prove_reach` — the ODE's polynomial solution: drop the equations that neither the
  domain nor the postcondition needs (``diamond_ghost``, when they are affine), solve the rest
  (``diamond_solve``; the solution is found here by exact polynomial integration and checked
  by the kernel), take the duration ``T - t`` as the witness, and ask z3 that the domain holds
  all the way and the postcondition at the end.
* :func:`prove_follows` — ``<env&Qe> P -> <full&Q> P``: refine the domain to the
  environment's part (``diamond_refine``, the box premise proved by ``auto``), drop the
  controlled robot's equations (``diamond_ghost``), and the rest is the assumption.
"""
from __future__ import annotations

from dl.semantics import free_vars, fresh_name
from dl.syntax import (
    ODE, Assign, AssignAny, Box, Choice, Cmp, Compose, Diamond, Formula, Imply, Minus, Term,
    Test, Var,
)
from dl.tactics.core import ProofSession, TacticFailed


# ───────────────────────────── the discrete part ─────────────────────────────

def run_discrete(session: ProofSession, g: int) -> list[int]:
    """Symbolically execute ``[a]X`` at succedent position 1 of goal ``g`` while ``a`` is a
    discrete program (assignments, tests, choices, sequences); returns the goals with ``X``
    left at position 1, one per path."""
    done, work = [], [g]
    while work:
        g = work.pop()
        f = session.sequent(g).at(1)
        if not isinstance(f, Box):
            done.append(g)
            continue
        match f.program:
            case Compose():
                work += session.apply(g, "composeb", 1)
            case Assign():
                work += session.apply(g, "assignb_eq", 1)
            case AssignAny():
                (h,) = session.apply(g, "randomb", 1)
                work += session.apply(h, "allR", 1)
            case Test():
                (h,) = session.apply(g, "testb", 1)
                work += session.apply(h, "implyR", 1)
            case Choice():
                (h,) = session.apply(g, "choiceb", 1)
                work += reversed(session.apply(h, "andR", 1, labels=["choice left", "choice right"]))
            case _:
                raise TacticFailed(f"not a discrete program: {f.program}")
    return done


# ───────────────────────────── polynomial solutions ─────────────────────────────

def polynomial_solution(ode: ODE, tau: str) -> tuple[tuple[str, Term], ...] | None:
    """``x ↦ y_x(τ)`` written in the initial values (the ODE's own variables), when every
    right-hand side is a polynomial in variables already solved (``x'=v, v'=a, t'=1``); else
    None.  Untrusted: ``diamond_solve`` checks the answer."""
    from dl.arith import poly
    try:
        rhs = {x: poly.from_term(e) for x, e in ode.equations}
    except (poly.NotPolynomial, RecursionError):
        return None
    if not all(poly.is_polynomial(p) for p in rhs.values()):
        return None
    odevars = set(ode.variables)
    solved: dict = {}
    while len(solved) < len(rhs):
        ready = [x for x in rhs if x not in solved
                 and (set(poly.variables(rhs[x])) & odevars) <= set(solved)]
        if not ready:
            return None                   # coupled (x'=y, y'=-x) or self-referent (x'=x)
        for x in ready:
            g = poly.substitute(rhs[x], {v: solved[v] for v in poly.variables(rhs[x]) if v in solved})
            solved[x] = poly.add(poly.variable(x), poly.integrate_from_zero(g, tau))
    return tuple((x, poly.to_term(solved[x])) for x in ode.variables)


def needed_variables(ode: ODE, post: Formula) -> frozenset[str]:
    """The ODE variables that the domain or ``post`` reads, and those their equations read."""
    odevars = set(ode.variables)
    need = (free_vars(ode.domain) | free_vars(post)) & odevars
    while True:
        more = set().union(*(free_vars(ode.rhs(x)) for x in need)) & odevars
        if more <= need:
            return frozenset(need)
        need |= more


# ───────────────────────────── the routes ─────────────────────────────

def prove_reach(session: ProofSession, g: int, witness: Term) -> None:
    """Prove ``<x'=f&Q>P`` at succedent position 1 of ``g`` by the polynomial solution, with
    ``witness`` the duration.  Raises TacticFailed when a rule does not apply; leaves an
    arithmetic goal open (recorded in the session) when z3 does not prove it."""
    f = session.sequent(g).at(1)
    if not isinstance(f, Diamond) or not isinstance(f.program, ODE):
        raise TacticFailed(f"not an ODE diamond: {f}")
    ode = f.program
    unneeded = tuple(x for x in ode.variables if x not in needed_variables(ode, f.body))
    if unneeded:
        try:
            (g,) = session.apply(g, "diamond_ghost", 1, unneeded,
                                 labels=["drop " + ", ".join(unneeded)])
            ode = session.sequent(g).at(1).program
        except TacticFailed:
            pass                          # not affine: solve them too
    names = set(session.sequent(g).names())
    tau = fresh_name("tau", names)
    sigma = fresh_name("sigma", names | {tau})
    solution = polynomial_solution(ode, tau)
    if solution is None:
        raise TacticFailed(f"no polynomial solution of {ode}")
    (g,) = session.apply(g, "diamond_solve", 1, tau, sigma, solution,
                         labels=["solution"], detail=", ".join(f"{x}={y}" for x, y in solution))
    (g,) = session.apply(g, "existsR", 1, witness, detail=f"duration {witness}")
    nonneg, rest = session.apply(g, "andR", 1)
    inside, post = session.apply(rest, "andR", 1)
    (h,) = session.apply(inside, "allR", 1)
    (h,) = session.apply(h, "implyR", 1)
    for goal, what in ((nonneg, f"the duration {witness} >= 0"), (h, "the domain all the way"),
                       (post, "the postcondition at the end")):
        session.sublabel(goal, what)
        session.qe(goal)


def prove_follows(session: ProofSession, g: int) -> None:
    """Prove ``<env&Qe>P -> <full&Q>P`` at succedent position 1 of ``g``, where ``env`` is
    ``full`` without some equations (in the same order) and ``Qe`` is part of ``Q``: refine
    ``Q`` to ``Qe``, drop the other equations, close.  The refinement's box premise
    ``[full & Qe]Q`` is tried conjunct by conjunct with auto's ODE invariant methods (dI,
    Darboux, barrier, the solution), not auto's whole search of candidate cuts: a domain atom
    the controller keeps true is inductive on its own, and a time-locked model's atom is not
    invariant at all, which the whole search would spend long to find out."""
    from dl.tactics.auto import prove_ode_invariant
    f = session.sequent(g).at(1)
    if not (isinstance(f, Imply) and isinstance(f.left, Diamond) and isinstance(f.right, Diamond)
            and isinstance(f.left.program, ODE) and isinstance(f.right.program, ODE)):
        raise TacticFailed(f"not of the form <env>P -> <full>P: {f}")
    env, full = f.left.program, f.right.program
    (g,) = session.apply(g, "implyR", 1)
    if full.domain != env.domain:
        g, box = session.apply(g, "diamond_refine", 1, env.domain,
                               labels=["environment's domain", "the rest of the domain stays true"])
        session.in_auto += 1            # auto's way of asking questions (dl.tactics.questions)
        try:
            prove_ode_invariant(session, box, 1)
        finally:
            session.in_auto -= 1
    drop = tuple(x for x in full.variables if x not in env.variables)
    (g,) = session.apply(g, "diamond_ghost", 1, drop, labels=["drop " + ", ".join(drop)])
    seq = session.sequent(g)
    for i, a in enumerate(seq.ante):
        if a == seq.succ[0]:
            session.apply(g, "close", -(i + 1), 1)
            return
    raise TacticFailed("the environment's diamond is not what is left")


def clock_witness(post: Formula) -> Term | None:
    """For ``t >= T`` the duration ``T - t``."""
    if isinstance(post, Cmp) and post.op == ">=" and isinstance(post.left, Var):
        return Minus(post.right, post.left)
    return None


__all__ = ["run_discrete", "polynomial_solution", "needed_variables", "prove_reach",
           "prove_follows", "clock_witness"]
