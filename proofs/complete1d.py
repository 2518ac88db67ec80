"""Proof of the complete 1D model with a capped leader (``models/complete1d.kyx``).

Read it next to docs/complete1d.md.  Notation: d = l - f, V = maxLV,
    Phi_min:  2B(d - minfd) >= fv^2 - lv^2           (the follower can stop behind the leader)
    Phi_max:  2A(maxfd - d) >= (V-fv)^2 - (V-lv)^2   (the follower can catch up with the leader)

Structure (every step is a kernel rule; every arithmetic step a labelled z3 obligation):
  loop invariant J = the model's @invariant ........................... Init, Post
  Step: the leader's choice, then the follower's three branches
        accelerate (fa = A), brake (fa = -B), stay (fa = 0, fv = 0)
    1. ghosts L0, LV0, F0, FV0 for the state at the start of the step, and the start-of-step
       facts (J and the branch's test) restated about them, so they survive the ODE;
    2. the ODE's solution as a chain of differential cuts (each by dI):
         t >= 0, lv = LV0 + la*t, l = L0 + LV0*t + la/2*t^2,
         fv = FV0 + a*t, f = F0 + FV0*t + a/2*t^2            (a = A, -B or 0);
    3. dW, and then in the brake and stay branches the design lemma
         A*Phi_max(start) >= (A+B)*((V-FV0)*T + B*T^2/2)
       ("when accelerating is unsafe, braking for a whole step is safe for the far bound") —
       the only place the sufficient condition on maxfd-minfd is used;
    4. every conjunct of J at the end of the (arbitrary, <= T long) evolution, by z3.
No step is admitted.
"""
from __future__ import annotations

from dl.semantics import free_vars, is_first_order, substitute
from dl.syntax import And, Box, Cmp, Formula, Loop, Not, ODE, Var, conj
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_by_arithmetic, differential_cut, differential_weaken, flatten, formula, ghost,
    lemma, loop_invariant, run_program_branches, split_goal,
)

STATE = {"l": "L0", "lv": "LV0", "f": "F0", "fv": "FV0"}


def _branch_name(ante) -> str:
    """Which branch of the follower's if-then-else this goal is in, read off its tests: the
    accelerate test holds, or it fails and the follower is moving (brake) or standing (stay)."""
    if not any(isinstance(h, Not) and isinstance(h.arg, And) for h in ante):
        return "accelerate"
    if any(isinstance(h, Not) and isinstance(h.arg, Cmp) and str(h.arg) == "fv > 0"
           for h in ante):
        return "stay"
    return "brake"

CONJUNCT = {
    "0 <= lv": "leader speed >= 0",
    "lv <= maxLV": "leader speed <= maxLV",
    "0 <= fv": "follower speed >= 0",
    "fv <= maxFV": "follower speed <= maxFV",
    "minfd <= l - f": "minimum distance minfd <= l-f",
    "l - f <= maxfd": "maximum distance l-f <= maxfd",
    "2*B*(l - f - minfd) >= fv^2 - lv^2": "Phi_min (the follower can stop behind the leader)",
    "2*A*(maxfd - (l - f)) >= (maxLV - fv)^2 - (maxLV - lv)^2":
        "Phi_max (the follower can catch up with the leader)",
}


def _conjuncts(f: Formula) -> list[Formula]:
    return _conjuncts(f.left) + _conjuncts(f.right) if isinstance(f, And) else [f]


def _loop_of(s: ProofSession, g: int) -> Loop:
    for f in s.sequent(g).succ:
        if isinstance(f, Box) and isinstance(f.program, Loop):
            return f.program
    raise TacticFailed("no loop in the goal")


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    loop = _loop_of(s, g)
    if not loop.invariants:
        raise TacticFailed("the model has no @invariant")
    inv = conj(list(loop.invariants))
    init, step, post = loop_invariant(s, g, inv)
    close_by_arithmetic(s, init, "Init: the initial state satisfies the loop invariant")
    close_by_arithmetic(s, post, "Post: the invariant implies minfd <= l-f <= maxfd")
    for h in run_program_branches(s, flatten(s, step)):
        prove_branch(s, h, "Step", inv)


def _ode(s: ProofSession, g: int) -> ODE:
    for f in s.sequent(g).succ:
        if isinstance(f, Box) and isinstance(f.program, ODE):
            return f.program
    raise TacticFailed("no ODE")


# the facts each arithmetic lemma may use (a lemma uses those of them that are in the
# context: a mutated model that lacks one leaves the lemma open, right where it bites)
CONSTANTS = ["A>0", "B>0", "T>0", "maxLV>0", "minfd>0", "maxfd>minfd"]
LEADER = ["-B<=la", "la<=A"]
DOMAIN = ["t>=0", "t<=T", "0<=lv", "lv<=maxLV", "fv>=0"]
START = ["0<=LV0", "LV0<=maxLV", "0<=FV0", "FV0<=maxFV", "minfd<=L0-F0", "L0-F0<=maxfd"]
PHI_MIN0 = "2*B*(L0-F0-minfd)>=FV0^2-LV0^2"
PHI_MAX0 = "2*A*(maxfd-(L0-F0))>=(maxLV-FV0)^2-(maxLV-LV0)^2"
PHI_MIN = "2*B*(l-f-minfd)>=fv^2-lv^2"
PHI_MAX = "2*A*(maxfd-(l-f))>=(maxLV-fv)^2-(maxLV-lv)^2"
ACCEL_TEST = ["FV0+A*T<=maxFV", "2*B*(FV0*T+A*T^2/2)+(FV0+A*T)^2-LV0^2<=2*B*(L0-F0-minfd)"]
NOT_ACCEL = "!(FV0+A*T<=maxFV & 2*B*(FV0*T+A*T^2/2)+(FV0+A*T)^2-LV0^2<=2*B*(L0-F0-minfd))"
STANDING = ["!FV0>0"]
ROOM = ["maxFV>=maxLV+A*T+B*T/2",
        "maxfd-minfd>=A*T^2/2+A^2*T^2/(2*B)+maxLV^2/(2*A)+(A+B)*maxLV*T/A+(A+B)*B*T^2/(2*A)"
        "-maxLV^2/(2*(A+B))",
        "maxfd-minfd>=maxLV*T+(A+B)*T^2/2+(maxLV+(A+B/2)*T)^2/(2*B)+B^2*T^2/(8*A)"
        "-maxLV^2/(2*(A+B))"]
Q0 = "(2*A*(maxfd-(L0-F0))-(maxLV-FV0)^2+(maxLV-LV0)^2)"
QT = "(2*A*(maxfd-(l-f))-(maxLV-fv)^2+(maxLV-lv)^2)"
R_T = "((maxLV-FV0)*T+B*T^2/2)"
R_t = "((maxLV-FV0)*t+B*t^2/2)"


def _lemma(s: ProofSession, g: int, fact: str, label: str, using: list[str]) -> int:
    ante = frozenset(s.sequent(g).ante)    # a set: `in` a tuple compares fact by fact
    present = [u for u in (formula(x) for x in using) if u in ante]
    return lemma(s, g, fact, label, using=present)


def prove_branch(s: ProofSession, g: int, where: str, inv: Formula) -> None:
    ode = _ode(s, g)
    a = str(ode.rhs("fv"))
    branch = _branch_name(s.sequent(g).ante)
    s.relabel(g, f"{where} › {branch}")

    # 1. the state at the start of the step, and what is known about it
    facts = [h for h in s.sequent(g).ante
             if is_first_order(h) and free_vars(h) & set(STATE) and not free_vars(h) & {"t"}]
    for x, x0 in STATE.items():
        g = ghost(s, g, x0, x, "the state at the start of the step")
    at_start = [formula(f"{x0}={x}") for x, x0 in STATE.items()]
    frozen = conj([substitute(h, {x: Var(x0) for x, x0 in STATE.items()}) for h in facts])
    g = lemma(s, g, frozen, "the start-of-step facts, about the ghosts", using=facts + at_start)
    g = flatten(s, g)

    # 2. the ODE's solution, cut by cut
    solution = ["t>=0", "lv=LV0+la*t", "l=L0+LV0*t+la/2*t^2",
                f"fv=FV0+({a})*t", f"f=F0+FV0*t+({a})/2*t^2"]
    for c, why in zip(solution, ["time runs forward", "leader speed", "leader position",
                                 "follower speed", "follower position"]):
        g = differential_cut(s, g, c, f"solution: {why}")

    # 3. after the ODE: domain, cuts and constant facts only
    g = flatten(s, differential_weaken(s, g, "dW"))
    s.relabel(g, f"{where} › {branch}")
    motion = CONSTANTS + LEADER + DOMAIN + solution + START[:4]
    if branch == "accelerate":
        g = _lemma(s, g, PHI_MIN, "Phi_min at the end: the accelerate test looked a whole step "
                   "ahead (the leader's stopping point only moves forward)",
                   motion + ACCEL_TEST)
        g = _lemma(s, g, PHI_MAX, "Phi_max at the end: accelerating at A never loses ground "
                   "on the leader's catch-up envelope", motion + [PHI_MAX0])
    else:
        extra = STANDING if branch == "stay" else []
        g = _lemma(s, g, f"{Q0}>=2*(A+B)*{R_T}",
                   "the sufficient condition on maxfd-minfd: accelerating was unsafe, so "
                   "braking for a whole step keeps Phi_max",
                   CONSTANTS + ROOM + START + [PHI_MIN0, PHI_MAX0, NOT_ACCEL] + extra)
        g = _lemma(s, g, PHI_MIN, "Phi_min at the end: braking at B never loses ground on the "
                   "leader's stopping point", motion + [PHI_MIN0] + extra)
        g = _lemma(s, g, f"{QT}>={Q0}-2*(A+B)*{R_t}",
                   "Phi_max falls at most at rate (A+B)/A*(maxLV-fv) while braking",
                   motion + extra)
        g = _lemma(s, g, f"{R_t}<={R_T} | {R_t}<=0", "the loss is convex in t (worst at 0 or T)",
                   ["t>=0", "t<=T", "T>0", "B>0"])
        g = _lemma(s, g, PHI_MAX, "Phi_max at the end",
                   ["A>0", "B>0", PHI_MAX0, f"{Q0}>=2*(A+B)*{R_T}", f"{QT}>={Q0}-2*(A+B)*{R_t}",
                    f"{R_t}<={R_T} | {R_t}<=0"])
        motion = motion + extra
    g = _lemma(s, g, "minfd<=l-f", "minimum distance: from Phi_min when the follower is faster, "
               "else the gap has been growing", motion + [PHI_MIN, "minfd<=L0-F0", PHI_MIN0])
    g = _lemma(s, g, "l-f<=maxfd", "maximum distance: from Phi_max when the leader is faster, "
               "else the gap has been shrinking", motion + [PHI_MAX, "L0-F0<=maxfd", PHI_MAX0])

    # 4. the invariant at the end of the evolution: each conjunct
    for h, c in zip(split_goal(s, _replace_goal(s, g, inv)), _conjuncts(inv)):
        seq = s.sequent(h)
        if c in seq.ante:
            s.apply(h, "close", -(seq.ante.index(c) + 1), 1)
        else:
            close_by_arithmetic(s, h, f"{where} › {branch} › {CONJUNCT.get(str(c), str(c))}")


def _replace_goal(s: ProofSession, g: int, inv: Formula) -> int:
    """After dW the succedent is J (the loop invariant); hide everything else there."""
    seq = s.sequent(g)
    if inv not in seq.succ:
        raise TacticFailed("the invariant is not the goal after dW")
    for i in reversed(range(len(seq.succ))):
        if seq.succ[i] != inv:
            (g,) = s.apply(g, "hide", i + 1)
    return g
