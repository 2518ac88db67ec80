"""Proof of the held inner loop's drift lemma (``models/complete2d_held_drift.kyx``): with fa and
alpha held, h'' drifts by at most J*t per axis.  Read it next to docs/complete2d.md, section 4.

The argument:
  1. cuts (dI): t >= 0, |fd| = 1; w = w0 + alpha*t, fv = fv0 + fa*t (w0, fv0: discrete ghosts
     of the decision);
  2. cut (dW: it follows from the domain): |w| <= W1 and |fv| <= FV1 over the period, since
     |w0| <= W1 - AW*T and |alpha*t| <= AW*T (the same for fv);
  3. cuts (dI), one per axis and side: h''_axis - p_axis <= J*t and >= -J*t.  The derivative
     condition is h'''_axis <= J, with
        h''' = -P*fd + Q*fd_perp,  P = 3*eps*w*alpha + fv*w^2,  Q = 2*fa*w - eps*w^3 + fv*alpha,
     and |P| <= 3*eps*W1*AW + FV1*W1^2, |Q| <= 2*FA*W1 + eps*W1^3 + FV1*AW (products of the
     bounds, one monomial at a time), |fdx|, |fdy| <= 1;
  4. the postcondition is the cuts (dW).
No step is admitted.
"""
from __future__ import annotations

from dl.syntax import Cmp
from dl.tactics.core import ProofSession
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, formula, ghost,
    lemma, ode_position, term,
)

H2 = {"x": "(fa-eps*w^2)*fdx-(fv*w+eps*alpha)*fdy", "y": "(fa-eps*w^2)*fdy+(fv*w+eps*alpha)*fdx"}
P0 = {"x": "px", "y": "py"}
# h''' = -P*fd + Q*fd_perp, fd_perp = (-fdy, fdx)
JERK = {"x": "-p*fdx-q*fdy", "y": "-p*fdy+q*fdx"}
PM, QM = "3*eps*W1*AW+FV1*W1^2", "2*FA*W1+eps*W1^3+FV1*AW"
BOUNDS = ["-W1<=w", "w<=W1", "-FV1<=fv", "fv<=FV1"]


def _lemma(s: ProofSession, g: int, fact, label: str, using: list) -> int:
    """A lemma from those of the ``using`` facts that are in the context: in a mutated model
    that lacks one, the lemma stays open, right where the mutation bites."""
    ante = frozenset(s.sequent(g).ante)
    return lemma(s, g, fact, label, using=[u for u in map(formula, using) if u in ante])


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    g = ghost(s, g, "w0", "w", "w at the decision")
    g = ghost(s, g, "fv0", "fv", "fv at the decision")
    g = _lemma(s, g, "w0^2<=(W1-AW*T)^2 & fv0^2<=(FV1-FA*T)^2", "the bounds at the decision",
              using=["w0=w", "fv0=fv", "w^2<=(W1-AW*T)^2", "fv^2<=(FV1-FA*T)^2"])
    g = flatten(s, g)
    start = ["t=0", "w0=w", "fv0=fv"]
    g = differential_invariant(s, g, "t>=0 & fdx^2+fdy^2=1",
                               "cut 1: time runs forward, the heading stays a unit vector",
                               using=[], init_using=["t=0", "fdx^2+fdy^2=1"])
    g = differential_invariant(s, g, "w=w0+alpha*t & fv=fv0+fa*t",
                               "cut 2: w and fv change at the held rates", using=[],
                               init_using=start)
    g = cut_from_domain(s, g)
    for axis in ("x", "y"):
        for side in ("above", "below"):
            g = drift_cut(s, g, axis, side)
    g = flatten(s, differential_weaken(s, g))
    close_conjuncts(s, g, "Post")


def cut_from_domain(s: ProofSession, g: int) -> int:
    """Cut 3, |w| <= W1 and |fv| <= FV1, proved by dW: it follows from cut 2 and t <= T."""
    c = formula(" & ".join(BOUNDS))
    label = "cut 3: |w| <= W1, |fv| <= FV1 over the period"
    show, g = s.apply(g, "dC", ode_position(s, g), c, labels=[label, ""], detail=str(c))
    (h,) = s.apply(show, "dW", ode_position(s, show), labels=[label])
    h = flatten(s, h)
    h = _lemma(s, h, "-AW<=alpha & alpha<=AW & -FA<=fa & fa<=FA", "the held rates",
              using=["alpha^2<=AW^2", "fa^2<=FA^2", "AW>=0", "FA>=0"])
    h = flatten(s, h)
    h = _lemma(s, h, "-AW*T<=alpha*t & alpha*t<=AW*T & -FA*T<=fa*t & fa*t<=FA*T",
              "what they add in t <= T",
              using=["-AW<=alpha", "alpha<=AW", "-FA<=fa", "fa<=FA", "t>=0", "t<=T", "T>0"])
    h = _lemma(s, h, "-(W1-AW*T)<=w0 & w0<=W1-AW*T & -(FV1-FA*T)<=fv0 & fv0<=FV1-FA*T",
              "the bounds at the decision, unsquared",
              using=["w0^2<=(W1-AW*T)^2", "fv0^2<=(FV1-FA*T)^2", "W1>=AW*T", "FV1>=FA*T"])
    h = flatten(s, h)
    # from these facts alone (in a larger model the context holds much else)
    h = _lemma(s, h, c, "the bounds over the period",
               using=["w=w0+alpha*t", "fv=fv0+fa*t", "-AW*T<=alpha*t", "alpha*t<=AW*T",
                      "-FA*T<=fa*t", "fa*t<=FA*T", "-(W1-AW*T)<=w0", "w0<=W1-AW*T",
                      "-(FV1-FA*T)<=fv0", "fv0<=FV1-FA*T"])
    close_conjuncts(s, h, label)
    return g


def drift_cut(s: ProofSession, g: int, axis: str, side: str) -> int:
    """``h''_axis - p_axis <= J*t`` (or ``>= -J*t``) by dI; the derivative condition by the
    monomial bounds of the module doc."""
    drift = f"{H2[axis]}-{P0[axis]}"
    c = formula(f"{drift}<=J*t" if side == "above" else f"-J*t<={drift}")
    label = f"cut 4{axis} {side}: h''_{axis} drifts by at most J*t"
    show, g = s.apply(g, "dC", ode_position(s, g), c, labels=[label, ""], detail=str(c))
    init, step = s.apply(show, "dI", ode_position(s, show), labels=["dI init", "dI step"],
                         detail=str(c))
    # at t = 0 the drift is 0: from the ghost of h'' and the clock alone
    init = _lemma(s, init, s.sequent(init).succ[0], "at the decision",
                  using=[f"{P0[axis]}={H2[axis]}", "t=0"])
    close_conjuncts(s, init, label)
    h = flatten(s, step)
    h = _lemma(s, h, "-AW<=alpha & alpha<=AW & -FA<=fa & fa<=FA & -1<=fdx & fdx<=1 & -1<=fdy "
              "& fdy<=1", "the rates and the heading's components",
              using=["alpha^2<=AW^2", "fa^2<=FA^2", "AW>=0", "FA>=0", "fdx^2+fdy^2=1"])
    h = flatten(s, h)
    rates = ["-AW<=alpha", "alpha<=AW", "-FA<=fa", "fa<=FA"]
    products = [
        ("-W1*AW<=w*alpha & w*alpha<=W1*AW", ["-W1<=w", "w<=W1", *rates[:2]]),
        ("0<=w^2 & w^2<=W1^2", ["-W1<=w", "w<=W1"]),
        ("-FV1*W1^2<=fv*w^2 & fv*w^2<=FV1*W1^2", ["-FV1<=fv", "fv<=FV1", "0<=w^2", "w^2<=W1^2"]),
        ("-FA*W1<=fa*w & fa*w<=FA*W1", ["-W1<=w", "w<=W1", *rates[2:]]),
        ("-W1^3<=w^3 & w^3<=W1^3", ["-W1<=w", "w<=W1", "0<=w^2", "w^2<=W1^2"]),
        ("-FV1*AW<=fv*alpha & fv*alpha<=FV1*AW", ["-FV1<=fv", "fv<=FV1", *rates[:2]]),
    ]
    for fact, using in products:
        h = flatten(s, _lemma(s, h, fact, f"{fact.split(' & ')[1]}", using=using))
    h = ghost(s, h, "p", "3*eps*w*alpha+fv*w^2", "P")
    h = ghost(s, h, "q", "2*fa*w-eps*w^3+fv*alpha", "Q")
    h = _lemma(s, h, f"-({PM})<=p & p<=({PM})", "|P| <= 3eps*W1*AW + FV1*W1^2",
              using=["p=3*eps*w*alpha+fv*w^2", "eps>0", "-W1*AW<=w*alpha", "w*alpha<=W1*AW",
                     "-FV1*W1^2<=fv*w^2", "fv*w^2<=FV1*W1^2"])
    h = _lemma(s, h, f"-({QM})<=q & q<=({QM})", "|Q| <= 2FA*W1 + eps*W1^3 + FV1*AW",
              using=["q=2*fa*w-eps*w^3+fv*alpha", "eps>0", "-FA*W1<=fa*w", "fa*w<=FA*W1",
                     "-W1^3<=w^3", "w^3<=W1^3", "-FV1*AW<=fv*alpha", "fv*alpha<=FV1*AW"])
    h = flatten(s, h)
    # |P*fd_i| <= |P|, |Q*fd_j| <= |Q|: one product of two intervals at a time
    along, across = ("fdx", "fdy") if axis == "x" else ("fdy", "fdx")
    for v, bound, c in (("p", PM, along), ("q", QM, across)):
        h = flatten(s, _lemma(s, h, f"-({bound})<={v}*{c} & {v}*{c}<=({bound})",
                             f"|{v.upper()}*{c}| <= |{v.upper()}|",
                             using=[f"-({bound})<={v}", f"{v}<=({bound})", f"-1<={c}", f"{c}<=1"]))
    h = _lemma(s, h, f"-({PM})-({QM})<={JERK[axis]} & {JERK[axis]}<=({PM})+({QM})",
              f"|h'''_{axis}| <= |P| + |Q|",
              using=[f"-({PM})<=p*{along}", f"p*{along}<=({PM})", f"-({QM})<=q*{across}",
                     f"q*{across}<=({QM})"])
    h = flatten(s, h)
    h = _lemma(s, h, f"{JERK[axis]}<=J & -J<={JERK[axis]}", "... <= J",
              using=[f"-({PM})-({QM})<={JERK[axis]}", f"{JERK[axis]}<=({PM})+({QM})",
                     f"J>={PM}+{QM}"])
    h = flatten(s, h)
    # the derivative condition d(lhs) <= d(rhs): each side named by an identity, then linear
    cond = s.sequent(h).succ[0]
    jerk, rate = (cond.left, cond.right) if side == "above" else (cond.right, cond.left)
    is_jerk = Cmp("=", jerk, term(JERK[axis]))
    is_rate = Cmp("=", rate, term("J" if side == "above" else "-J"))
    h = _lemma(s, h, is_jerk, f"h'''_{axis} = {JERK[axis]} (a polynomial identity)",
              using=["p=3*eps*w*alpha+fv*w^2", "q=2*fa*w-eps*w^3+fv*alpha"])
    h = _lemma(s, h, is_rate, "the bound's rate", using=[])
    g_cond = _lemma(s, h, cond, "the derivative condition",
                   using=[is_jerk, is_rate, f"{JERK[axis]}<=J", f"-J<={JERK[axis]}"])
    close_conjuncts(s, g_cond, label)
    return g
