"""Proof of the held follower (``models/complete2d_held.kyx``): S1 with the inner loop taken out
of the ODE — the drive's acceleration fa and angular acceleration alpha are computed at the
decision and HELD for the period.  Read it next to docs/complete2d.md (section 4),
proofs/complete2d_held_drift.py (the drift of h'') and models/complete2d_held_axis.kyx (the
per-axis lemmas, proved there on their own and restated here about the model's terms).

The argument, per interval:
  1. at the decision: the held commands make h'' = ah exactly (px = ahx, py = ahy), and the
     drive's limits hold (|fa| <= FA, |alpha| <= AW) because h' lies in its box;
  2. cuts: t, unit headings, the leader's displacement, w and fv linear in t, their bounds
     (dW), the drift of h'' (at most J*t per axis: complete2d_held_drift.py's cuts), then the
     drift of h' (J*t^2/2) and of h (J*t^3/6), each one dI;
  3. after dW, per axis, the held motion and the step lemmas of complete2d_held_axis.kyx: the
     box [vmin-s, V+s] (a margin s >= 2*J*T^2 over the leader's range pays for the drift at the
     box's edge), Lo and Hi with Kp <= Ah - J*T;
  4. Post: the band (S1's prove_band), the box, the held drive limits, |w| <= Wmax.
No step is admitted.
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from dl.semantics import free_vars, substitute
from dl.syntax import Cmp, Formula, Not, Var, conj
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, formula, ghost,
    loop_invariant, ode_position, run_program_branches, term,
)
from dl.verify import load_proof_module

_S1 = load_proof_module(Path(__file__).with_name("complete2d_sampled.py"))
_D = load_proof_module(Path(__file__).with_name("complete2d_held_drift.py"))
prove_band = _S1.prove_band


def _lemma(s: ProofSession, g: int, fact, label: str, using: list) -> int:
    """S1's lemma (T > 0 always among the facts; those missing from the context left out)."""
    return _S1._lemma(s, g, fact, label, using)


PARAMETERS = {"A", "B", "T", "minr", "V", "Vb", "Ah", "Kp", "s", "J", "eps", "FA", "AW", "Wmax",
              "W1", "FV1", "Gx", "Gy", "minfd", "maxfd"}
LEADER = "0<=lv & lv<=V & lv*ldy>=-Vb & ldx^2+ldy^2=1"
DRIVE = "fdx^2+fdy^2=1 & fa^2<=FA^2 & alpha^2<=AW^2"
OBSERVED = ["hx=fx+eps*fdx", "hy=fy+eps*fdy", "hvx=fv*fdx-eps*w*fdy", "hvy=fv*fdy+eps*w*fdx"]
# B(u): what Lo (or Hi) can lose in one held step from velocity room u (the held axis lemmas)
STEP = "(Ah*T+J*T^2/2)"
B = ("2*Kp*({u})*T+Kp*Ah*T^2+Kp*J*T^3/3+2*({u})*" + STEP + "+" + STEP + "^2+2*Kp*T*" + STEP)
TEXT = {
    "range_lo": "-{nv}-s<={v}",
    "range_hi": "{v}<=V+s",
    "lo_env": "2*Kp*({p}-{q}{mlo})>=({v}+{nv}+s)^2+2*Kp*T*({v}+{nv}+s)",
    "hi_env": "2*Kp*({hi}-({p}-{q}))>=(V+s-{v})^2+2*Kp*T*(V+s-{v})",
    "test": "2*Kp*({p}-{q}{mlo})-(({v}+{nv}+s)^2+2*Kp*T*({v}+{nv}+s))>=" + B.format(u="{v}+{nv}+s"),
    "lo_val": "(2*Kp*({p}-{q}{mlo})-(({v}+{nv}+s)^2+2*Kp*T*({v}+{nv}+s)))",
    "hi_val": "(2*Kp*({hi}-({p}-{q}))-((V+s-{v})^2+2*Kp*T*(V+s-{v})))",
    "accelerate": "min(Ah,(V+s-{v})/T-J*T/2)",
    "brake": "-min(Ah,({v}+{nv}+s)/T-J*T/2)",
}
WINDOW_REST = "+2*(Kp*Ah*T^2+Kp*J*T^3/3+" + STEP + "^2+2*Kp*T*" + STEP + ")"


class Axis(NamedTuple):
    name: str
    p: str
    P0: str
    q: str
    Q0: str
    v: str
    W0: str
    nv: str         # -vmin of the leader, as written in sums
    mlo: str
    hi: str
    window: str
    h2: str         # h'' on the axis, as the held drive makes it
    p2: str         # its ghost at the decision

    def fact(self, kind: str, at: str = "state") -> str:
        p, q, v = {"state": (self.p, self.q, self.v), "ghost": (self.P0, self.Q0, self.W0),
                   "observed": (self.p, self.Q0, self.W0)}[at]
        return TEXT[kind].format(p=p, q=q, v=v, nv=self.nv, mlo=self.mlo, hi=self.hi)

    def invariant(self) -> list[str]:
        return [self.fact(k) for k in ("range_lo", "range_hi", "lo_env", "hi_env")]


def _window(width: str, room: str) -> str:
    return f"{room}>=({width})^2+(4*Kp*T+2*Ah*T+J*T^2)*({width})" + WINDOW_REST


Y = Axis("y", "ly", "Ly", "(fy+eps*fdy)", "hy", "(fv*fdy+eps*w*fdx)", "hvy", "Vb",
         "-(minfd+eps)", "Gy", _window("V+Vb+2*s", "2*Kp*(Gy-minfd-eps)"), _D.H2["y"], "py")
X = Axis("x", "lx", "Lx", "(fx+eps*fdx)", "hx", "(fv*fdx-eps*w*fdy)", "hvx", "V",
         "+Gx", "Gx", _window("2*V+2*s", "4*Kp*Gx"), _D.H2["x"], "px")
AXES = (Y, X)
CONDITIONS = ["Kp>0", "Kp<=Ah-J*T", "2*Kp>=Ah", "s>=2*J*T^2", "J>=0", "Ah>0", "T>0"]


def invariant_of(s: ProofSession, g: int) -> Formula:
    constants = [h for h in s.sequent(g).ante if free_vars(h) <= PARAMETERS]
    return conj([*constants, *map(formula, [LEADER, DRIVE, *Y.invariant(), *X.invariant()])])


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, invariant_of(s, g))
    s.relabel(init, "Init")
    close_conjuncts(s, flatten(s, init), "Init")
    prove_post(s, post)
    for h in run_program_branches(s, flatten(s, step)):
        prove_branch(s, h)


# ── Post ──────────────────────────────────────────────────────────────────────────────────

def box_to_turn_rate(s: ProofSession, g: int, where: str) -> int:
    """|h'| in its box gives fv^2 + eps^2*w^2 <= 2(V+s)^2, so |w| <= Wmax and the bounds the
    drift lemma starts from."""
    box = [ax.fact(k) for ax in AXES for k in ("range_lo", "range_hi")]
    g = _lemma(s, g, "(fv*fdx-eps*w*fdy)^2+(fv*fdy+eps*w*fdx)^2<=2*(V+s)^2",
               f"{where}: |h'|^2 <= 2(V+s)^2", using=[*box, "0<=Vb", "Vb<=V", "s>=0", "V>0"])
    g = _lemma(s, g, "fv^2+eps^2*w^2<=2*(V+s)^2", f"{where}: fv^2 + eps^2 w^2 = |h'|^2",
               using=["(fv*fdx-eps*w*fdy)^2+(fv*fdy+eps*w*fdx)^2<=2*(V+s)^2",
                      "fdx^2+fdy^2=1"])
    g = _lemma(s, g, "w^2<=Wmax^2 & fv^2<=2*(V+s)^2", f"{where}: |w| <= Wmax, |fv| <= sqrt(2)(V+s)",
               using=["fv^2+eps^2*w^2<=2*(V+s)^2", "(eps*Wmax)^2>=2*(V+s)^2", "eps>0",
                      "Wmax>0"])
    return flatten(s, g)


def prove_post(s: ProofSession, g: int) -> None:
    g = flatten(s, g)
    s.relabel(g, "Post")
    constants = ["Kp>0", "T>0", "s>=0"]
    g = prove_band(s, g, [[ax.fact(env), ax.fact(rng), *constants]
                          for ax in AXES for env, rng in (("lo_env", "range_lo"),
                                                          ("hi_env", "range_hi"))])
    g = box_to_turn_rate(s, g, "drive")
    close_conjuncts(s, g, "Post")


# ── Step ──────────────────────────────────────────────────────────────────────────────────

def _held(s: ProofSession, g: int, name: str) -> Formula:
    """The right-hand side of the held command ``name = ...`` (fa or alpha) in this branch."""
    for f in s.sequent(g).ante:
        if isinstance(f, Cmp) and f.op == "=" and f.left == Var(name):
            return f.right
    raise TacticFailed(f"no held command {name}")


def commands(s: ProofSession, g: int) -> dict[str, str]:
    """(ahx, ahy) as the branch chose them, read off fa = eps*w^2 + ahx*fdx + ahy*fdy."""
    rhs = _held(s, g, "fa")
    try:
        return {"x": str(rhs.left.right.left), "y": str(rhs.right.left)}
    except AttributeError:
        raise TacticFailed(f"fa is not eps*w^2 + ahx*fdx + ahy*fdy: {rhs}") from None


def branch_of(s: ProofSession, g: int, ax: Axis, a: str) -> str:
    ante = s.sequent(g).ante
    test = formula(ax.fact("test", "observed"))
    if test in ante:
        return "accelerate"
    if Not(test) in ante:
        return "brake"
    return "brake" if a.startswith("-") else "accelerate"


def prove_branch(s: ProofSession, g: int) -> None:
    accel = commands(s, g)
    branches = {ax.name: branch_of(s, g, ax, accel[ax.name]) for ax in AXES}
    where = f"Step › y {branches['y']}, x {branches['x']}"
    s.relabel(g, where)
    fa, alpha = f"fa={_held(s, g, 'fa')}", f"alpha={_held(s, g, 'alpha')}"

    # 1. at the decision: ghosts, the invariant about the observations, the step sizes, h'' = ah
    for name, value in [("Lx", "lx"), ("Ly", "ly"), ("w0", "w"), ("fv0", "fv")]:
        g = ghost(s, g, name, value, "the state when the follower decides")
    facts = [f for ax in AXES for f in ax.invariant()]
    ghost_form = {ax.fact(k): ax.fact(k, "ghost") for ax in AXES
                  for k in ("range_lo", "range_hi", "lo_env", "hi_env")}
    g = _lemma(s, g, conj([formula(ghost_form[f]) for f in facts]),
               "the invariant about h, about the observations",
               [*facts, *OBSERVED, "Lx=lx", "Ly=ly"])
    for ax in AXES:
        test = formula(ax.fact("test", "observed"))
        fact = test if test in s.sequent(g).ante else Not(test)
        g = _lemma(s, g, substitute(fact, {ax.p: Var(ax.P0)}),
                   f"the controller's test ({ax.name}), about the ghost", [fact, f"{ax.P0}={ax.p}"])
    g = flatten(s, g)
    for ax in AXES:
        g = step_size(s, g, ax, branches[ax.name], accel[ax.name], f"{ax.name} {branches[ax.name]}")
    for ax in AXES:
        g = ghost(s, g, ax.p2, ax.h2, f"h''_{ax.name} at the decision")
        g = _lemma(s, g, f"{ax.p2}=({accel[ax.name]})",
                   f"the held commands make h''_{ax.name} = ah_{ax.name} at the decision",
                   using=[f"{ax.p2}={ax.h2}", fa, alpha, "fdx^2+fdy^2=1", "eps>0"])
    g = box_to_turn_rate(s, g, "at the decision")
    g = drive_at_decision(s, g, accel, fa, alpha)

    # 2. differential cuts
    start = ["t=0", "Lx=lx", "Ly=ly", "w0=w", "fv0=fv", *OBSERVED]
    g = differential_invariant(s, g, "t>=0 & ldx^2+ldy^2=1 & fdx^2+fdy^2=1",
                               "cut 1: time runs forward, both headings stay unit vectors",
                               using=["r>=minr | r<=-minr", "minr>0"],
                               init_using=["t=0", "ldx^2+ldy^2=1", "fdx^2+fdy^2=1"])
    leader = [f"ly-Ly>=-Vb*t", "ly-Ly<=V*t", "lx-Lx>=-V*t", "lx-Lx<=V*t"]
    g = differential_invariant(s, g, " & ".join(leader),
                               "cut 2: the leader's displacement lies in [-Vb*t,V*t] (y) and "
                               "[-V*t,V*t] (x)",
                               using=["ldx^2+ldy^2=1", "0<=lv", "lv<=V", "lv*ldy>=-Vb"],
                               init_using=start)
    g = differential_invariant(s, g, "w=w0+alpha*t & fv=fv0+fa*t",
                               "cut 3: w and fv change at the held rates", using=[],
                               init_using=start)
    g = _D.cut_from_domain(s, g)
    for ax in AXES:
        for side in ("above", "below"):
            g = _D.drift_cut(s, g, ax.name, side)
    for ax in AXES:
        a = accel[ax.name]
        dv = f"{ax.v}-{ax.W0}-({a})*t"
        g = differential_invariant(s, g, f"{dv}<=J*t^2/2 & -J*t^2/2<={dv}",
                                   f"cut 5{ax.name}: h'_{ax.name} drifts by at most J*t^2/2",
                                   using=[f"{ax.h2}-{ax.p2}<=J*t", f"-J*t<={ax.h2}-{ax.p2}",
                                          f"{ax.p2}=({a})", "T>0"],
                                   init_using=[*start, "T>0"])
        dq = f"{ax.q}-{ax.Q0}-{ax.W0}*t-({a})/2*t^2"
        g = differential_invariant(s, g, f"{dq}<=J*t^3/6 & -J*t^3/6<={dq}",
                                   f"cut 6{ax.name}: h_{ax.name} drifts by at most J*t^3/6",
                                   using=[f"{dv}<=J*t^2/2", f"-J*t^2/2<={dv}", "T>0"],
                                   init_using=[*start, "T>0"])

    # 3. after the ODE
    g = flatten(s, differential_weaken(s, g))
    s.relabel(g, where)
    for ax in AXES:
        g = prove_axis(s, g, ax, branches[ax.name], accel[ax.name],
                       f"{ax.name} {branches[ax.name]}")
    close_conjuncts(s, g, "invariant conjunct")


def step_size(s: ProofSession, g: int, ax: Axis, branch: str, a: str, where: str) -> int:
    """|a| <= Ah: the held command is a bounded step."""
    range0 = [ax.fact("range_lo", "ghost"), ax.fact("range_hi", "ghost")]
    return _lemma(s, g, f"-Ah<=({a}) & ({a})<=Ah & ({a})^2<=Ah^2",
                  f"{where} › |a| <= Ah", using=[*range0, *CONDITIONS])


def drive_at_decision(s: ProofSession, g: int, accel: dict, fa: str, alpha: str) -> int:
    """|fa| <= FA and |alpha| <= AW for the held commands, from the box at the decision; and
    the bounds on w, fv the drift lemma starts from."""
    ax_, ay = f"({accel['x']})", f"({accel['y']})"
    bounds = [f"-Ah<={ax_}", f"{ax_}<=Ah", f"-Ah<={ay}", f"{ay}<=Ah"]
    along, across = f"{ax_}*fdx+{ay}*fdy", f"{ay}*fdx-{ax_}*fdy"
    g = _lemma(s, g, f"({along})^2<=2*Ah^2 & ({across})^2<=2*Ah^2",
               "drive: |ah.fd|, |ah.fd_perp| <= |ah| (Cauchy-Schwarz)",
               using=[*bounds, f"{ax_}^2<=Ah^2", f"{ay}^2<=Ah^2", "fdx^2+fdy^2=1"])
    g = flatten(s, g)
    g = _lemma(s, g, f"-2*Ah<={along} & {along}<=2*Ah & -2*Ah<={across} & {across}<=2*Ah",
               "drive: ... <= 2Ah", using=[f"({along})^2<=2*Ah^2", f"({across})^2<=2*Ah^2",
                                           "Ah>0"])
    g = flatten(s, g)
    g = _lemma(s, g, "eps*w^2<=2*(V+s)^2/eps & 2*eps*fv*w<=2*(V+s)^2 & -2*eps*fv*w<=2*(V+s)^2",
               "drive: eps*w^2 and |eps*fv*w| from fv^2 + eps^2 w^2 <= 2(V+s)^2",
               using=["fv^2+eps^2*w^2<=2*(V+s)^2", "eps>0"])
    g = flatten(s, g)
    g = _lemma(s, g, "fa^2<=FA^2", "drive: the held |fa| <= FA",
               using=[fa, "eps*w^2<=2*(V+s)^2/eps", f"-2*Ah<={along}", f"{along}<=2*Ah",
                      "FA*eps>=2*(V+s)^2+2*Ah*eps", "eps>0", "Ah>0"])
    g = _lemma(s, g, "alpha^2<=AW^2", "drive: the held |alpha| <= AW",
               using=[alpha, "2*eps*fv*w<=2*(V+s)^2", "-2*eps*fv*w<=2*(V+s)^2",
                      f"-2*Ah<={across}", f"{across}<=2*Ah", "AW*eps^2>=(V+s)^2+2*Ah*eps",
                      "eps>0", "Ah>0"])
    g = _lemma(s, g, "w0^2<=(W1-AW*T)^2 & fv0^2<=(FV1-FA*T)^2",
               "the bounds at the decision (the drift lemma's start)",
               using=["w0=w", "fv0=fv", "w^2<=Wmax^2", "fv^2<=2*(V+s)^2", "W1>=Wmax+AW*T",
                      "Wmax>0", "(FV1-FA*T)^2>=2*(V+s)^2", "FV1>=FA*T"])
    return flatten(s, g)


def prove_axis(s: ProofSession, g: int, ax: Axis, branch: str, a: str, where: str) -> int:
    """The held axis lemmas (models/complete2d_held_axis.kyx) about this axis.  Ghosts name
    the gap g, h's velocity v, the gap at the decision G0, the held step c, the box's edges
    VL, VH and the gap's floor LO, so that each step lemma is the held axis entry's own
    question, about atoms; then the invariant in the model's text."""
    W0, nv, n = ax.W0, ax.nv, ax.name
    gap, vel, G0, c, VL, VH, LO = (f"g{n}", f"v{n}", f"G{n}0", f"c{n}", f"VL{n}", f"VH{n}",
                                   f"LO{n}")
    lo_text = "minfd+eps" if n == "y" else "-Gx"
    for name, value, why in [(gap, f"{ax.p}-{ax.q}", "the gap"), (vel, ax.v, "h's velocity"),
                             (G0, f"{ax.P0}-{ax.Q0}", "the gap at the decision"),
                             (c, a, "the held step"), (VL, f"-{nv}-s", "the box's floor"),
                             (VH, "V+s", "the box's top"), (LO, lo_text, "the gap's floor")]:
        g = ghost(s, g, name, value, f"{why} on {n}")
    ghosts = [f"{gap}={ax.p}-{ax.q}", f"{vel}={ax.v}", f"{G0}={ax.P0}-{ax.Q0}", f"{c}={a}",
              f"{VL}=-{nv}-s", f"{VH}=V+s", f"{LO}={lo_text}"]
    P = lambda x: f"({x})^2+2*Kp*T*({x})"
    lo_of = lambda G, W: f"2*Kp*({G}-{LO})-({P(f'{W}-{VL}')})"
    hi_of = lambda G, W: f"2*Kp*({ax.hi}-{G})-({P(f'{VH}-{W}')})"
    # the decision's facts about the atoms
    lo0, hi0 = f"{lo_of(G0, W0)}>=0", f"{hi_of(G0, W0)}>=0"
    test0 = f"{lo_of(G0, W0)}>=" + B.format(u=f"{W0}-{VL}")
    range0 = [f"{VL}<={W0}", f"{W0}<={VH}"]
    g = _lemma(s, g, " & ".join([*range0, lo0, hi0]), f"{where} › the decision, about atoms",
               using=[ax.fact("range_lo", "ghost"), ax.fact("range_hi", "ghost"),
                      ax.fact("lo_env", "ghost"), ax.fact("hi_env", "ghost"), *ghosts[2:]])
    told = formula(ax.fact("test", "ghost"))
    holds = told in s.sequent(g).ante
    g = _lemma(s, g, test0 if holds else Not(formula(test0)),
               f"{where} › the test, about atoms",
               using=[told if holds else Not(told), *ghosts[2:]])
    g = flatten(s, g)
    dv = f"{ax.v}-{W0}-({a})*t"
    dq = f"{ax.q}-{ax.Q0}-{W0}*t-({a})/2*t^2"
    leader_lo, leader_hi = ("ly-Ly>=-Vb*t", "ly-Ly<=V*t") if n == "y" \
        else ("lx-Lx>=-V*t", "lx-Lx<=V*t")
    held = [f"{W0}+{c}*t-J*t^2/2<={vel}", f"{vel}<={W0}+{c}*t+J*t^2/2",
            f"{gap}>={G0}+({VL}+s-{W0})*t-{c}/2*t^2-J*t^3/6",
            f"{gap}<={G0}+({VH}-s-{W0})*t-{c}/2*t^2+J*t^3/6"]
    g = _lemma(s, g, " & ".join(held[:2]), f"{where} › h's velocity, held, with the drift",
               using=[ghosts[1], ghosts[3], f"{dv}<=J*t^2/2", f"-J*t^2/2<={dv}"])
    g = _lemma(s, g, " & ".join(held[2:]), f"{where} › the gap, held, with the drift",
               using=[*ghosts, f"{dq}<=J*t^3/6", f"-J*t^3/6<={dq}", leader_lo, leader_hi])
    g = flatten(s, g)
    command = f"{c}=min(Ah,({VH}-{W0})/T-J*T/2)" if branch == "accelerate" \
        else f"{c}=-min(Ah,({W0}-{VL})/T-J*T/2)"
    g = _lemma(s, g, f"{command} & {VH}-{VL}>=2*s", f"{where} › the step, about atoms",
               using=[ghosts[3], ghosts[4], ghosts[5], "0<=Vb", "V>0"])
    g = flatten(s, g)
    conditions = [*CONDITIONS, f"{VH}-{VL}>=2*s"]
    start = [*range0, lo0, hi0, "t>=0", "t<=T"]
    base = [*conditions, *start, command, *held]
    box_facts = [f"{VL}<={vel}", f"{vel}<={VH}"]
    g = flatten(s, _lemma(s, g, " & ".join(box_facts),
                          f"{where} › h's velocity stays in its box (a PROVED invariant)",
                          using=base))
    lo_goal, hi_goal = f"{lo_of(gap, vel)}>=0", f"{hi_of(gap, vel)}>=0"
    if branch == "accelerate":
        g = _lemma(s, g, lo_goal, f"{where} › Lo at the end: the test looked a whole held "
                   "step ahead", using=[*base, test0])
        g = _lemma(s, g, hi_goal, f"{where} › Hi at the end: a full step, or one sized for "
                   "the edge, gains more than the drift loses", using=[*base, *box_facts])
    else:
        window = (f"2*Kp*({ax.hi}-{LO})>=({VH}-{VL})^2+(4*Kp*T+2*Ah*T+J*T^2)*({VH}-{VL})"
                  + WINDOW_REST)
        g = _lemma(s, g, window, f"{where} › the window, about atoms",
                   using=[ax.window, *ghosts[4:]])
        design = f"{hi_of(G0, W0)}>=" + B.format(u=f"{VH}-{W0}")
        g = _lemma(s, g, lo_goal, f"{where} › Lo at the end", using=[*base, *box_facts])
        g = _lemma(s, g, design, f"{where} › the design lemma: the test failed, so Hi has "
                   "room for a whole held step (the window condition)",
                   using=[*conditions, *start, Not(formula(test0)), window])
        g = _lemma(s, g, hi_goal, f"{where} › Hi at the end",
                   using=[*base, *box_facts, design])
    # the invariant, in the model's text
    return flatten(s, _lemma(
        s, g, " & ".join(ax.invariant()), f"{where} › the invariant on {n}",
        using=[ghosts[0], ghosts[1], *ghosts[4:], *box_facts, lo_goal, hi_goal]))
