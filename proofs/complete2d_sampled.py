"""Proof of S1, the sampled follower (``models/complete2d_sampled.kyx``): the differential
drive of ``models/complete2d.kyx``, with NO follower state in the ODE domain.  Read it next to
docs/complete2d.md (section 4) and proofs/complete2d.py, whose inner-loop cut and drive-limit
lemmas it reuses.

The argument, per axis (K = Ah; v = h's velocity on the axis, in [vmin, vmax] = [-Vb,V] (y) or
[-V,V] (x); g = l - h on the axis, in [lo, hi]; u = v - vmin, e = vmax - v; u0, e0, G0 their
values when the follower decides):
  Loop invariant   vmin <= v <= vmax,
                   Lo: 2K(g-lo) >= u^2 + 2KT*u,      Hi: 2K(hi-g) >= e^2 + 2KT*e.
  (The T-terms pay for the last step of a sampled approach to vmax: with a = min(K, e0/T) the
  velocity reaches vmax only geometrically, and loses at most T*e of gap on the way.)
  The chosen acceleration, held for the interval (h'' = a by the inner loop, cut 3):
      accelerate  a = min(K, e0/T):   0 <= a <= K,  a*T <= e0,  a = K or a*T = e0
      brake       a = -min(K, u0/T):  the mirror image
  so v = v0 + a*t stays in [vmin, vmax] for every t <= T: the box is a PROVED invariant, not a
  domain constraint, and nothing the follower does can stop time.
  Accelerate:  Lo(t) >= Lo(0) - 4K*u0*t - 2K^2*t^2 - 2K^2*T*t   (a <= K; the leader at vmin)
               >= 0 at t <= T by the look-ahead test (Lo after a whole step at +K);
               Hi(t) >= Hi(0) + t*(2*e0*a + 2KT*a - 2K*e0) + a*t^2*(K-a), and the bracket is
               >= 0 in both cases of a (a = K: 2K^2*T; a*T = e0: 2*e0*a).
  Brake:       Lo the mirror image of Hi above;
               the DESIGN LEMMA: the test failed, so Hi(0) >= 4K*e0*T + 4K^2*T^2 by the window
               condition 2K(hi-lo) >= (D+2KT)(D+4KT), D = vmax - vmin; and
               Hi(t) >= Hi(0) - 4K*e0*t - 2K^2*t^2 - 2K^2*T*t >= 0.
Post: the band as in complete2d.py (|f - h| = eps, the triangle inequality); the box is the
invariant; the drive limits follow from the box (complete2d.py's ``drive_limits``), and so do
|fv| <= sqrt(2)*V and the lateral acceleration |fv*w| <= V^2/eps.
No step is admitted; no differential ghost is needed.
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from dl.semantics import free_vars, substitute
from dl.syntax import Formula, Not, Var, conj
from dl.tactics.core import ProofSession
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, formula, ghost,
    loop_invariant, obtain, run_program_branches, triangle_inequality,
)
from dl.verify import load_proof_module

# the inner loop (cut 3) and the drive-limit lemmas are the continuous follower's
_C = load_proof_module(Path(__file__).with_name("complete2d.py"))
drive_limits, accelerations, _ode = _C.drive_limits, _C.accelerations, _C._ode


def _lemma(s: ProofSession, g: int, fact, label: str, using: list) -> int:
    """complete2d.py's lemma (from those of the ``using`` facts that are in the context), with
    T > 0 always among them: the chosen accelerations divide by T."""
    return _C._lemma(s, g, fact, label, [*using, "T>0"])

PARAMETERS = {"A", "B", "T", "minr", "V", "Vb", "Ah", "eps", "FA", "AW", "Wmax", "Gx", "Gy",
              "minfd", "maxfd"}
LEADER = "0<=lv & lv<=V & lv*ldy>=-Vb & ldx^2+ldy^2=1"
DRIVE = "fdx^2+fdy^2=1 & ahx^2<=Ah^2 & ahy^2<=Ah^2"
OBSERVED = ["hx=fx+eps*fdx", "hy=fy+eps*fdy", "hvx=fv*fdx-eps*w*fdy", "hvy=fv*fdy+eps*w*fdx"]

# The facts of the argument, written once for both axes; each is the model's own text with
# {p} the leader's coordinate, {q} h's, {v} h's velocity (state or observation), {nv} = -vmin,
# {mlo} = -lo, {hi} the top of the gap's window.  vmax = V on both axes.
TEXT = {
    "range_lo": "{vmin}<={v}",
    "range_hi": "{v}<=V",
    "lo_env": "2*Ah*({p}-{q}{mlo})>=({v}+{nv})^2+2*Ah*T*({v}+{nv})",
    "hi_env": "2*Ah*({hi}-({p}-{q}))>=(V-{v})^2+2*Ah*T*(V-{v})",
    "test": "2*Ah*({p}-{q}{mlo}-({v}+{nv})*T-Ah*T^2/2)>=({v}+{nv}+Ah*T)^2+2*Ah*T*({v}+{nv}+Ah*T)",
    # Lo and Hi as numbers (>= 0 is the envelope)
    "lo_val": "(2*Ah*({p}-{q}{mlo})-({v}+{nv})^2-2*Ah*T*({v}+{nv}))",
    "hi_val": "(2*Ah*({hi}-({p}-{q}))-(V-{v})^2-2*Ah*T*(V-{v}))",
}


class Axis(NamedTuple):
    name: str
    p: str          # the leader's coordinate, and its ghost at the decision
    P0: str
    q: str          # h's coordinate, and its observation at the decision
    Q0: str
    v: str          # h's velocity, and its observation
    W0: str
    vmin: str
    nv: str         # -vmin, as the model writes it in sums
    mlo: str        # "-lo", as the model writes it after the gap
    hi: str
    window: str     # the window condition, as written

    def fact(self, kind: str, at_start: bool = False) -> str:
        p, q, v = (self.P0, self.Q0, self.W0) if at_start else (self.p, self.q, self.v)
        return TEXT[kind].format(p=p, q=q, v=v, vmin=self.vmin, nv=self.nv, mlo=self.mlo,
                                 hi=self.hi)

    def invariant(self) -> list[str]:
        return [self.fact(k) for k in ("range_lo", "range_hi", "lo_env", "hi_env")]

    @property
    def leader(self) -> tuple[str, str]:
        """The leader's displacement since the decision lies in [vmin*t, V*t] (cut 2)."""
        return f"{self.p}-{self.P0}>={self.vmin}*t", f"{self.p}-{self.P0}<=V*t"


Y = Axis("y", "ly", "Ly", "(fy+eps*fdy)", "hy", "(fv*fdy+eps*w*fdx)", "hvy", "-Vb", "Vb",
         "-(minfd+eps)", "Gy", "2*Ah*(Gy-minfd-eps)>=(V+Vb+2*Ah*T)*(V+Vb+4*Ah*T)")
X = Axis("x", "lx", "Lx", "(fx+eps*fdx)", "hx", "(fv*fdx-eps*w*fdy)", "hvx", "-V", "V",
         "+Gx", "Gx", "Ah*Gx>=(V+Ah*T)*(V+2*Ah*T)")
AXES = (Y, X)
TIME = ["t>=0", "t<=T", "T>0", "Ah>0"]


def invariant_of(s: ProofSession, g: int) -> Formula:
    """The model's assumptions about the parameters (whatever they are, so that a mutated
    model is checked where its change bites), the leader's facts, the drive's (unit heading,
    |ah| in the box) and, per axis, h's velocity range and the envelopes Lo, Hi."""
    constants = [h for h in s.sequent(g).ante if free_vars(h) <= PARAMETERS]
    facts = [LEADER, DRIVE, *Y.invariant(), *X.invariant()]
    return conj([*constants, *map(formula, facts)])


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, invariant_of(s, g))
    s.relabel(init, "Init")
    close_conjuncts(s, flatten(s, init), "Init")
    prove_post(s, post)
    for h in run_program_branches(s, flatten(s, step)):
        prove_branch(s, h)


# ── Post ──────────────────────────────────────────────────────────────────────────────────

def prove_post(s: ProofSession, g: int) -> None:
    g = flatten(s, g)
    s.relabel(g, "Post")
    constants = ["Ah>0", "T>0"]
    # the envelopes bound the gaps: u, e >= 0, so the T-terms only help
    g = prove_band(s, g, [[ax.fact(env), ax.fact(rng), *constants]
                          for ax in AXES for env, rng in (("lo_env", "range_lo"),
                                                          ("hi_env", "range_hi"))])
    # the drive limits, from the box that the invariant PROVES (not from a domain constraint)
    g = drive_limits(s, g)
    g = _lemma(s, g, "fv^2<=2*V^2", "drive: |fv| <= sqrt(2)*V",
               using=["fv^2+eps^2*w^2<=2*V^2", "eps>0"])
    g = _lemma(s, g, "-V^2<=eps*fv*w & eps*fv*w<=V^2", "drive: |fv*w| <= V^2/eps",
               using=["2*eps*fv*w<=2*V^2", "-2*eps*fv*w<=2*V^2"])
    close_conjuncts(s, flatten(s, g), "Post")


def prove_band(s: ProofSession, g: int, envelopes) -> int:
    """minfd <= |l-f| <= maxfd from the box h lies in: ``envelopes`` lists, for
    ly-hy >= minfd+eps, ly-hy <= Gy, lx-hx >= -Gx, lx-hx <= Gx in this order, the facts each
    follows from; then |f - h| = eps and the triangle inequality (S1's and the held
    follower's, whose envelopes differ)."""
    unit = "fdx^2+fdy^2=1"
    box = ["ly-(fy+eps*fdy)>=minfd+eps", "ly-(fy+eps*fdy)<=Gy", "lx-(fx+eps*fdx)>=-Gx",
           "lx-(fx+eps*fdx)<=Gx"]
    names = ["Post: Lo (y)", "Post: Hi (y)", "Post: Lo (x)", "Post: Hi (x)"]
    for fact, name, using in zip(box, names, envelopes):
        g = _lemma(s, g, fact, name, using=using)
    g = _lemma(s, g, "ly-fy>=minfd", "Post: ly-hy >= minfd+eps and |h-f| = eps",
               using=["ly-(fy+eps*fdy)>=minfd+eps", unit, "eps>0"])
    g = _lemma(s, g, "minfd^2<=(lx-fx)^2+(ly-fy)^2",
               "Post: the minimum distance (|l-f| >= ly-fy >= minfd)",
               using=["ly-fy>=minfd", "minfd>0"])
    for name, value in [("ux", "lx-(fx+eps*fdx)"), ("uy", "ly-(fy+eps*fdy)"),
                        ("wx", "eps*fdx"), ("wy", "eps*fdy")]:
        g = ghost(s, g, name, value, "the legs l-h and h-f")
    legs = ["ux=lx-(fx+eps*fdx)", "uy=ly-(fy+eps*fdy)", "wx=eps*fdx", "wy=eps*fdy"]
    g = ghost(s, g, "m", "maxfd-eps", "the radius left for |l-h|")
    g = _lemma(s, g, "ux^2+uy^2<=m^2", "Post: |l-h| <= maxfd-eps",
               using=[*legs, "m=maxfd-eps", "ly-(fy+eps*fdy)<=Gy", "ly-(fy+eps*fdy)>=minfd+eps",
                      "lx-(fx+eps*fdx)<=Gx", "lx-(fx+eps*fdx)>=-Gx", "minfd>0", "eps>0",
                      "Gx^2+Gy^2<=(maxfd-eps)^2"])
    g = _lemma(s, g, "wx^2+wy^2=eps^2", "Post: |h-f| = eps", using=[*legs[2:], unit])
    g = obtain(s, g, "d", "d>=0 & d^2=(lx-fx)^2+(ly-fy)^2", "d = |l-f| exists", using=[])
    g = flatten(s, g)
    g = _lemma(s, g, "d^2=(ux+wx)^2+(uy+wy)^2", "Post: l-f = (l-h) + (h-f)",
               using=[*legs, "d^2=(lx-fx)^2+(ly-fy)^2"])
    g = _lemma(s, g, "m>=0", "Post: maxfd > eps", using=["m=maxfd-eps", "maxfd>eps"])
    g = _lemma(s, g, "eps>=0", "Post: eps > 0", using=["eps>0"])
    g = triangle_inequality(s, g, ("ux", "uy"), ("wx", "wy"), "m", "eps", "d",
                            "Post: |l-f| <= |l-h| + |h-f|")
    g = _lemma(s, g, "(lx-fx)^2+(ly-fy)^2<=maxfd^2", "Post: the maximum distance",
               using=["d<=m+eps", "m=maxfd-eps", "d>=0", "d^2=(lx-fx)^2+(ly-fy)^2"])
    return g


# ── Step ──────────────────────────────────────────────────────────────────────────────────

def branch_of(s: ProofSession, g: int, ax: Axis, a: str) -> str:
    """Which way the axis controller went, read off its test in this branch (not off the
    acceleration, so that a mutated acceleration is checked by the argument of its branch).
    A branch that holds neither the model's test nor its negation (a mutated test) is argued
    by the direction of its step ``a``, and stays open where that argument needs the test."""
    ante = s.sequent(g).ante
    test = formula(ax.fact("test", at_start=True).replace(ax.P0, ax.p))   # before the ghost
    if test in ante:
        return "accelerate"
    if Not(test) in ante:
        return "brake"
    return "brake" if a.startswith("-") else "accelerate"


def at_start(f: str) -> Formula:
    """A fact of the invariant restated about the state when the follower decides."""
    for ax in AXES:
        for kind in ("range_lo", "range_hi", "lo_env", "hi_env"):
            if formula(f) == formula(ax.fact(kind)):
                return formula(ax.fact(kind, at_start=True))
    return formula(f)


def prove_branch(s: ProofSession, g: int) -> None:
    accel = accelerations(_ode(s, g))
    branches = {ax.name: branch_of(s, g, ax, accel[ax.name]) for ax in AXES}
    where = f"Step › y {branches['y']}, x {branches['x']}"
    s.relabel(g, where)

    # 1. ghosts: the leader's position when the follower decides (h's are the observations)
    g = ghost(s, g, "Lx", "lx", "the leader's position when the follower decides")
    g = ghost(s, g, "Ly", "ly", "the leader's position when the follower decides")
    facts = [f for ax in AXES for f in ax.invariant()]
    g = _lemma(s, g, conj([at_start(f) for f in facts]),
               "the invariant about h, about the observations",
               [*facts, *OBSERVED, "Lx=lx", "Ly=ly"])
    tests = [f for f in s.sequent(g).ante if "hvx" in str(f) or "hvy" in str(f)]
    g = _lemma(s, g, conj([substitute(f, {"lx": Var("Lx"), "ly": Var("Ly")}) for f in tests]),
               "the controller's tests, about the ghosts", [*tests, "Lx=lx", "Ly=ly"])
    g = flatten(s, g)

    # 2. differential cuts (each one dI; the facts its derivative condition needs are named)
    start = ["t=0", "Lx=lx", "Ly=ly", *OBSERVED]
    g = differential_invariant(s, g, "t>=0 & ldx^2+ldy^2=1 & fdx^2+fdy^2=1",
                               "cut 1: time runs forward, both headings stay unit vectors",
                               using=["r>=minr | r<=-minr", "minr>0"],
                               init_using=["t=0", "ldx^2+ldy^2=1", "fdx^2+fdy^2=1"])
    g = differential_invariant(s, g, " & ".join(f for ax in AXES for f in ax.leader),
                               "cut 2: the leader's displacement lies in [-Vb*t,V*t] (y) and "
                               "[-V*t,V*t] (x): its speed is <= V, its approach speed <= Vb",
                               using=["ldx^2+ldy^2=1", "0<=lv", "lv<=V", "lv*ldy>=-Vb"],
                               init_using=start)
    vel = {ax.name: f"{ax.v}={ax.W0}+({accel[ax.name]})*t" for ax in AXES}
    pos = {ax.name: f"{ax.q}={ax.Q0}+{ax.W0}*t+({accel[ax.name]})/2*t^2" for ax in AXES}
    g = differential_invariant(s, g, " & ".join(vel.values()),
                               "cut 3: h'' = (ahx,ahy): the inner loop linearises the drive",
                               using=["fdx^2+fdy^2=1", "eps>0", "T>0"],
                               init_using=[*start, "T>0"])
    g = differential_invariant(s, g, " & ".join(pos.values()), "cut 4: h's position",
                               using=[*vel.values(), "T>0"], init_using=[*start, "T>0"])

    # 3. after the ODE: only the clock and the leader's domain are known, and the cuts
    g = flatten(s, differential_weaken(s, g))
    s.relabel(g, where)
    for ax in AXES:
        g = prove_axis(s, g, ax, branches[ax.name], accel[ax.name],
                       f"{ax.name} {branches[ax.name]}")
    close_conjuncts(s, g, "invariant conjunct")


def prove_axis(s: ProofSession, g: int, ax: Axis, branch: str, a: str, where: str) -> int:
    """The axis's range, Lo and Hi at the end of the interval (the module doc's argument);
    ``a`` is the acceleration the branch chose, as the ODE holds it."""
    W0, nv = ax.W0, ax.nv
    u0, e0 = f"({W0}+{nv})", f"(V-{W0})"
    G0, gap = f"({ax.P0}-{ax.Q0})", f"({ax.p}-{ax.q})"
    vel = f"{ax.v}={W0}+({a})*t"
    pos = f"{ax.q}={ax.Q0}+{W0}*t+({a})/2*t^2"
    range0 = [ax.fact("range_lo", True), ax.fact("range_hi", True)]
    lo0, hi0 = ax.fact("lo_val", True), ax.fact("hi_val", True)
    test0 = formula(ax.fact("test", True))
    lo_t, hi_t = ax.fact("lo_val"), ax.fact("hi_val")
    leader_lo, leader_hi = ax.leader

    # the size of the step: the box cannot be left within T
    b = f"({a})" if branch == "accelerate" else f"(-({a}))"
    room = e0 if branch == "accelerate" else u0
    size = [f"0<={b}", f"{b}<=Ah", f"{b}*T<={room}", f"{b}=Ah | {b}*T={room}"]
    g = _lemma(s, g, " & ".join(size[:3]) + f" & ({size[3]})",
               f"{where} › the step's size: |a| <= Ah, and |a|*T is at most the room left in "
               "the box", using=[*range0, "Ah>0", "T>0"])
    g = flatten(s, g)
    g = _lemma(s, g, f"({a})^2<=Ah^2", f"{where} › |a| <= Ah", using=size[:2])
    g = _lemma(s, g, f"{ax.fact('range_lo')} & {ax.fact('range_hi')}",
               f"{where} › h's velocity stays in the box for the whole period (a PROVED "
               "invariant: no domain constraint)",
               using=[vel, *size[:3], *range0, "t>=0", "t<=T", "T>0"])
    g = flatten(s, g)

    gap_lo = f"{gap}>={G0}+({ax.vmin}-{W0})*t-({a})/2*t^2"
    gap_hi = f"{gap}<={G0}+({e0})*t-({a})/2*t^2"
    g = _lemma(s, g, gap_lo, f"{where} › the gap, against the slowest leader",
               using=[leader_lo, pos])
    g = _lemma(s, g, gap_hi, f"{where} › the gap, against the fastest leader",
               using=[leader_hi, pos])

    # the envelope on the side the step moves towards is kept exactly, by the step's size
    kept, kept0, kept_room, kept_gap = (hi_t, hi0, e0, gap_hi) if branch == "accelerate" \
        else (lo_t, lo0, u0, gap_lo)
    kept_env = ax.fact("hi_env" if branch == "accelerate" else "lo_env")
    drift = f"t*(2*{kept_room}*{b}+2*Ah*T*{b}-2*Ah*{kept_room})+{b}*t^2*(Ah-{b})"
    g = _lemma(s, g, f"{kept}>={kept0}+{drift}",
               f"{where} › {'Hi' if branch == 'accelerate' else 'Lo'} along the step, exactly",
               using=[kept_gap, vel, "Ah>0"])
    g = _lemma(s, g, f"t*(2*{kept_room}*{b}+2*Ah*T*{b}-2*Ah*{kept_room})>=0",
               f"{where} › ... grows: a full step, or one that ends at the box's edge at T",
               using=[*size, *range0, "t>=0", "T>0", "Ah>0"])
    g = _lemma(s, g, f"{b}*t^2*(Ah-{b})>=0", f"{where} › ... and |a| <= Ah",
               using=size[:2])
    g = _lemma(s, g, kept_env, f"{where} › {'Hi' if branch == 'accelerate' else 'Lo'} at the end",
               using=[f"{kept}>={kept0}+{drift}", f"t*(2*{kept_room}*{b}+2*Ah*T*{b}-2*Ah*{kept_room})>=0",
                      f"{b}*t^2*(Ah-{b})>=0", ax.fact("lo_env" if branch == "brake" else "hi_env", True)])

    # the other envelope may fall, by at most 4K*r0*t + 2K^2*t^2 + 2K^2*T*t (|a| <= K)
    other, other0, other_room, other_gap = (lo_t, lo0, u0, gap_lo) if branch == "accelerate" \
        else (hi_t, hi0, e0, gap_hi)
    other_env = ax.fact("lo_env" if branch == "accelerate" else "hi_env")
    fall = f"4*Ah*{other_room}*t+2*Ah^2*t^2+2*Ah^2*T*t"
    g = _lemma(s, g, f"{other}>={other0}-({fall})",
               f"{where} › {'Lo' if branch == 'accelerate' else 'Hi'} falls at most by "
               "4Ah*r*t+2Ah^2*t^2+2Ah^2*T*t",
               using=[other_gap, vel, *size[:2], *range0, "t>=0", "Ah>0"])
    if branch == "accelerate":
        g = _lemma(s, g, other_env,
                   f"{where} › Lo at the end: the accelerate test looked a whole step ahead",
                   using=[f"{other}>={other0}-({fall})", test0, *range0, *TIME])
    else:
        design = f"{hi0}>=4*Ah*{e0}*T+4*Ah^2*T^2"
        g = _lemma(s, g, design,
                   f"{where} › the design lemma: accelerating was unsafe, so there is room to "
                   "brake for a whole step (the window condition)",
                   using=[Not(test0), ax.window, *range0, "Ah>0", "T>0"])
        g = _lemma(s, g, other_env, f"{where} › Hi at the end: the design lemma's room",
                   using=[f"{other}>={other0}-({fall})", design, *range0, *TIME])
    return g
