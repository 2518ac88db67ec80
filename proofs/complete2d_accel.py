"""Proof of stepping stone A (``models/complete2d_accel.kyx``): the intermediate leader of
section 5 and a holonomic follower with continuous velocity and per-axis acceleration <= FA.

Read it next to docs/complete2d.md.  The argument is one 1D argument, used once per axis.
On an axis, the leader's velocity lies in [vmin, vmax] (y: [0, V] as ldy >= 0; x: [-V, V]),
the gap g = leader - follower must stay in [lo, hi] (y: [minfd, Gy]; x: [-Gx, Gx]), and the
follower's velocity v in [vmin, vmax].  Loop invariant, per axis:
    Lo:  2FA*(g - lo) >= (v - vmin)^2     braking at FA, it slows to vmin before g = lo
    Hi:  2FA*(hi - g) >= (vmax - v)^2     accelerating at FA, it reaches vmax before g = hi
Each interval starts from the state G0, W0 (the gap and the follower's velocity, discrete
ghosts), with u = W0 - vmin and Delta = vmax - vmin, and a = the acceleration chosen:
  the leader:  vmin*t <= (leader's displacement) <= vmax*t ........ cuts 3, 4 (dI)
  the follower: v = W0 + a*t, position W0*t + a/2*t^2 ............. cuts 5, 6 (dI)
  so  G0 + (vmin-W0)*t - a/2*t^2  <=  g  <=  G0 + (vmax-W0)*t - a/2*t^2   (after dW)
and in the worst case (the leader at vmin for Lo, at vmax for Hi):
  accelerate (a = FA):  Hi is kept exactly;  Lo(t) >= Lo(0) - 4FA*u*t - 2FA^2*t^2, which
                        decreases in t, and at t = T it is the accelerate test.
  hold at vmax (a = 0): Lo from the accelerate test; Hi: g cannot grow.
  brake (a = -FA):      Lo is kept exactly;  Hi(t) >= Hi(0) - 4FA*(Delta-u)*t - 2FA^2*t^2, and
                        the DESIGN LEMMA: the accelerate test failed, so g was small and
                          Hi(0) - 4FA*(Delta-u)*T - 2FA^2*T^2 >= 2FA*(hi-lo) - (Delta+2FA*T)^2
                                                                 + 2u*(Delta-u) >= 0
                        by the window condition 2FA*(hi-lo) >= (Delta+2FA*T)^2.
  hold at vmin (a = 0): Lo: g cannot shrink; Hi by the design lemma with u = 0.
The window condition is used only in the design lemma.  Post: ly-fy >= minfd gives
|l-f| >= minfd; |lx-fx| <= Gx, ly-fy <= Gy and Gx^2+Gy^2 <= maxfd^2 give |l-f| <= maxfd.
No step is admitted; no differential ghost is needed.
"""
from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

from dl.semantics import free_vars, is_first_order, substitute
from dl.syntax import Box, Formula, Not, ODE, Var, conj
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, formula, ghost,
    lemma, loop_invariant, run_program_branches,
)

LEADER = "ldy>=0 & 0<=lv & lv<=V & ldx^2+ldy^2=1"


class Axis(NamedTuple):
    """One axis of the follower's problem, with the model's own text for each fact."""
    name: str
    p: str          # the leader's coordinate
    q: str          # the follower's coordinate
    v: str          # the follower's velocity on the axis
    P0: str         # ghosts: leader, follower, follower velocity at the start of the interval
    Q0: str
    W0: str
    vmin: str       # the leader's velocities on this axis lie in [vmin, vmax]
    vmax: str
    lo: str         # the gap p - q must stay in [lo, hi]
    hi: str
    window: str     # the window condition 2FA*(hi-lo) >= (vmax-vmin+2FA*T)^2, as written
    range: tuple[str, str]
    lo_env: str     # Lo and Hi as written in the model
    hi_env: str
    test: str       # the accelerate test as written
    below_top: str  # "v < vmax" as written
    above_bottom: str
    leader_lo: str  # the leader's displacement bounds (cuts 3, 4)
    leader_hi: str
    acc: str = "FA"  # the follower's acceleration bound on the axis

    def invariant(self) -> str:
        return " & ".join([*self.range, self.lo_env, self.hi_env])


Y = Axis("y", "ly", "fy", "fvy", "Ly", "Fy", "FVy", "0", "V", "minfd", "Gy",
         "2*FA*(Gy-minfd)>=(V+2*FA*T)^2", ("0<=fvy", "fvy<=V"),
         "2*FA*(ly-fy-minfd)>=fvy^2", "2*FA*(Gy-(ly-fy))>=(V-fvy)^2",
         "2*FA*(ly-fy-minfd-fvy*T-FA*T^2/2)>=(fvy+FA*T)^2", "fvy<V", "fvy>0",
         "ly-Ly>=0", "ly-Ly<=V*t")
X = Axis("x", "lx", "fx", "fvx", "Lx", "Fx", "FVx", "-V", "V", "-Gx", "Gx",
         "FA*Gx>=(V+FA*T)^2", ("-V<=fvx", "fvx<=V"),
         "2*FA*(lx-fx+Gx)>=(fvx+V)^2", "2*FA*(Gx-(lx-fx))>=(V-fvx)^2",
         "2*FA*(lx-fx+Gx-(fvx+V)*T-FA*T^2/2)>=(fvx+V+FA*T)^2", "fvx<V", "fvx>-V",
         "lx-Lx>=-V*t", "lx-Lx<=V*t")
AXES = (Y, X)
STATE = {"lx": "Lx", "ly": "Ly", "fx": "Fx", "fy": "Fy", "fvx": "FVx", "fvy": "FVy"}


def at_start(f: str) -> Formula:
    """A fact about the state when the follower decides, restated about the ghosts."""
    return substitute(formula(f), {x: Var(x0) for x, x0 in STATE.items()})


PARAMETERS = {"A", "B", "T", "minr", "V", "FA", "Gx", "Gy", "minfd", "maxfd"}


def invariant_of(s: ProofSession, g: int) -> Formula:
    """The loop invariant: the model's assumptions about the parameters (whatever they are:
    a mutated model is then checked where its change bites, not at Init), the leader's
    facts, and Lo, Hi and the velocity range per axis."""
    constants = [h for h in s.sequent(g).ante if free_vars(h) <= PARAMETERS]
    return conj([*constants, *map(formula, [LEADER, Y.invariant(), X.invariant()])])


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, invariant_of(s, g))
    s.relabel(init, "Init")
    close_conjuncts(s, flatten(s, init), "Init")
    prove_post(s, post)
    for h in run_program_branches(s, flatten(s, step)):
        prove_branch(s, h)


def prove_post(s: ProofSession, g: int) -> None:
    """The invariant implies safety: the gaps lie in the box [-Gx,Gx] x [minfd,Gy]."""
    g = flatten(s, g)
    s.relabel(g, "Post")
    g = _lemma(s, g, "ly-fy>=minfd", "Post: Lo (y) implies ly-fy >= minfd",
              using=[Y.lo_env, "FA>0"])
    g = _lemma(s, g, "ly-fy<=Gy", "Post: Hi (y) implies ly-fy <= Gy", using=[Y.hi_env, "FA>0"])
    g = _lemma(s, g, "lx-fx>=-Gx", "Post: Lo (x) implies lx-fx >= -Gx", using=[X.lo_env, "FA>0"])
    g = _lemma(s, g, "lx-fx<=Gx", "Post: Hi (x) implies lx-fx <= Gx", using=[X.hi_env, "FA>0"])
    g = _lemma(s, g, "minfd^2<=(lx-fx)^2+(ly-fy)^2",
              "Post: the minimum distance (|l-f| >= ly-fy >= minfd)",
              using=["ly-fy>=minfd", "minfd>0"])
    g = _lemma(s, g, "(lx-fx)^2+(ly-fy)^2<=maxfd^2",
          "Post: the maximum distance (the box fits in the disc of radius maxfd)",
          using=["ly-fy>=minfd", "ly-fy<=Gy", "lx-fx>=-Gx", "lx-fx<=Gx", "minfd>0",
                 "Gx^2+Gy^2<=maxfd^2"])
    # the lemmas above leave the conclusion itself in the context: close by identity
    close_conjuncts(s, g, "Post")


def _ode(s: ProofSession, g: int) -> ODE:
    for f in s.sequent(g).succ:
        if isinstance(f, Box) and isinstance(f.program, ODE):
            return f.program
    raise TacticFailed("no ODE")


def branch_of(s: ProofSession, g: int, ax: Axis) -> str:
    """Which of the four choices the axis controller made, read off the tests that hold in
    this branch (not off the acceleration, so a mutated acceleration is still checked by the
    argument of its branch)."""
    ante = s.sequent(g).ante
    if formula(ax.test) in ante:
        return "accelerate" if formula(ax.below_top) in ante else "hold at vmax"
    return "brake" if formula(ax.above_bottom) in ante else "hold at vmin"


def prove_branch(s: ProofSession, g: int) -> None:
    branches = {ax.name: branch_of(s, g, ax) for ax in AXES}
    where = f"Step › y {branches['y']}, x {branches['x']}"
    s.relabel(g, where)

    # 1. the state when the follower decides (discrete ghosts), and the facts about it
    facts = [h for h in s.sequent(g).ante
             if is_first_order(h) and free_vars(h) & set(STATE) and "t" not in free_vars(h)]
    for x, x0 in STATE.items():
        g = ghost(s, g, x0, x, "the state when the follower decides")
    frozen = conj([substitute(h, {x: Var(x0) for x, x0 in STATE.items()}) for h in facts])
    g = lemma(s, g, frozen, "the start-of-step facts, about the ghosts",
              using=facts + [f"{x0}={x}" for x, x0 in STATE.items()])
    g = flatten(s, g)

    # 2. differential cuts: the leader's heading and displacement, the follower's motion
    # (each cut one dI; the facts its derivative condition needs are named)
    start = ["t=0", *(f"{x0}={x}" for x, x0 in STATE.items())]
    g = differential_invariant(s, g, "t>=0 & ldx^2+ldy^2=1",
                               "cut 1: time runs forward, the leader's heading stays a unit vector",
                               using=["r>=minr | r<=-minr", "minr>0"],
                               init_using=["t=0", "ldx^2+ldy^2=1"])
    heading = ["ldx^2+ldy^2=1", "0<=lv", "lv<=V", "ldy>=0"]
    g = differential_invariant(s, g, " & ".join(f"{ax.leader_lo} & {ax.leader_hi}" for ax in AXES),
                               "cut 2: the leader's displacement lies in [0,V*t] (y) and "
                               "[-V*t,V*t] (x): its speed is <= V and ldy >= 0",
                               using=heading, init_using=start)
    accel = {ax.name: str(_ode(s, g).rhs(ax.v)) for ax in AXES}
    vel = {ax.name: f"{ax.v}={ax.W0}+({accel[ax.name]})*t" for ax in AXES}
    pos = {ax.name: f"{ax.q}={ax.Q0}+{ax.W0}*t+({accel[ax.name]})/2*t^2" for ax in AXES}
    g = differential_invariant(s, g, " & ".join(vel.values()),
                               "cut 3: the follower's velocity (constant acceleration)",
                               using=[], init_using=start)
    g = differential_invariant(s, g, " & ".join(pos.values()), "cut 4: the follower's position",
                               using=list(vel.values()), init_using=start)

    # 3. after the ODE: the domain, the cuts and the facts that do not change
    g = flatten(s, differential_weaken(s, g))
    s.relabel(g, where)
    for ax in AXES:
        g = prove_axis(s, g, ax, branches[ax.name], accel[ax.name],
                       f"{ax.name} {branches[ax.name]}")
    close_conjuncts(s, g, "invariant conjunct")


@lru_cache(maxsize=None)
def _parsed(f: str) -> Formula:
    return formula(f)


def _f(f: Formula | str) -> Formula:
    return _parsed(f) if isinstance(f, str) else f


def _lemma(s: ProofSession, g: int, fact: Formula | str, label: str, using: list) -> int:
    """A lemma from those of the ``using`` facts that are in the context: in a mutated model
    that lacks one, the lemma stays open, right where the mutation bites."""
    ante = frozenset(s.sequent(g).ante)    # a set: `in` a tuple compares fact by fact
    return lemma(s, g, _f(fact), label, using=[u for u in map(_f, using) if u in ante])


def _lemma_about(about_a: tuple):
    """:func:`_lemma`, with the facts ``about_a`` appended to every ``using`` list."""
    if not about_a:
        return _lemma
    return lambda s, g, fact, label, using: _lemma(s, g, fact, label, [*using, *about_a])


def prove_axis(s: ProofSession, g: int, ax: Axis, branch: str, a: str, where: str,
               start=None, about_a: tuple = ()) -> int:
    """Lo and Hi at the end of the interval on one axis (the argument of the module doc);
    ``a`` is the acceleration the branch chose, ``start`` restates a fact of the model about
    the ghosts of the start of the interval (default: :func:`at_start`).  ``about_a``: facts
    that fix ``a`` when it is a variable (a controller that chooses by ``a := *; ?...``, as
    the generated 2D chain's does), added to every lemma whose truth depends on its value."""
    start = start or at_start
    _lemma = _lemma_about(about_a)
    K = ax.acc
    G0, W0, vmin, vmax = f"({ax.P0}-{ax.Q0})", ax.W0, f"({ax.vmin})", f"({ax.vmax})"
    gap = f"({ax.p}-{ax.q})"
    vel = f"{ax.v}={ax.W0}+({a})*t"
    pos = f"{ax.q}={ax.Q0}+{ax.W0}*t+({a})/2*t^2"
    time = ["t>=0", "t<=T", "T>0", f"{K}>0"]
    range0 = [start(r) for r in ax.range]
    lo0, hi0, test0 = start(ax.lo_env), start(ax.hi_env), start(ax.test)
    gap_lo = f"{gap}>={G0}+({vmin}-{W0})*t-({a})/2*t^2"
    gap_hi = f"{gap}<={G0}+({vmax}-{W0})*t-({a})/2*t^2"
    g = _lemma(s, g, gap_lo, f"{where} › the gap, against the slowest leader",
              using=[ax.leader_lo, pos])
    g = _lemma(s, g, gap_hi, f"{where} › the gap, against the fastest leader",
              using=[ax.leader_hi, pos])
    hi0_expr = f"(2*{K}*({ax.hi}-{G0})-({vmax}-{W0})^2)"
    design = f"{hi0_expr}>=4*{K}*({vmax}-{W0})*T+2*{K}^2*T^2"
    if branch in ("brake", "hold at vmin"):
        g = _lemma(s, g, design,
                  f"{where} › the design lemma: accelerating was unsafe, so there is room to "
                  "brake for a whole step (the window condition)",
                  using=[Not(test0), ax.window,
                         *range0, f"{K}>0", "T>0"])
    if branch == "accelerate":
        lo_w = f"2*{K}*({gap}-({ax.lo}))-({ax.v}-{vmin})^2"
        worst = f"(2*{K}*({G0}-({ax.lo}))-({W0}-{vmin})^2)"
        g = _lemma(s, g, f"{lo_w}>={worst}-4*{K}*({W0}-{vmin})*t-2*{K}^2*t^2",
                  f"{where} › Lo falls at most by 4{K}*u*t+2{K}^2*t^2 while accelerating",
                  using=[gap_lo, vel, f"{K}>0"])
        g = _lemma(s, g, ax.lo_env,
                  f"{where} › Lo at the end: the accelerate test looked a whole step ahead",
                  using=[f"{lo_w}>={worst}-4*{K}*({W0}-{vmin})*t-2*{K}^2*t^2", test0, *range0,
                         *time])
        g = _lemma(s, g, ax.hi_env, f"{where} › Hi at the end: accelerating at the bound keeps Hi",
                  using=[gap_hi, vel, hi0, f"{K}>0"])
    elif branch == "hold at vmax":
        g = _lemma(s, g, ax.lo_env,
                  f"{where} › Lo at the end: at vmax the follower does not gain more than "
                  "the accelerate test allowed",
                  using=[gap_lo, vel, test0, Not(start(ax.below_top)), *range0, *time])
        g = _lemma(s, g, ax.hi_env, f"{where} › Hi at the end: at vmax the gap cannot grow",
                  using=[gap_hi, vel, hi0, Not(start(ax.below_top)), *range0, *time])
    elif branch == "brake":
        g = _lemma(s, g, ax.lo_env, f"{where} › Lo at the end: braking at the bound keeps Lo",
                  using=[gap_lo, vel, lo0, f"{K}>0"])
        g = _lemma(s, g, ax.hi_env,
                  f"{where} › Hi at the end: Hi falls at most by 4{K}*(Delta-u)*t+2{K}^2*t^2",
                  using=[gap_hi, vel, design, *range0, *time])
    else:  # hold at vmin
        g = _lemma(s, g, ax.lo_env, f"{where} › Lo at the end: at vmin the gap cannot shrink",
                  using=[gap_lo, vel, lo0, Not(start(ax.above_bottom)), *range0,
                         f"{K}>0", "t>=0"])
        g = _lemma(s, g, ax.hi_env,
                  f"{where} › Hi at the end: Hi falls at most by 2{K}*Delta*t (design lemma)",
                  using=[gap_hi, vel, design, Not(start(ax.above_bottom)), *range0,
                         *time])
    return g
