"""Proof of a generated chain of 2D followers (``dl chain N --follower 2d``, the model of
``dl/chain/model2d.py``): a leader and N differential-drive followers, follower k tracking the
look-ahead point h(k-1) of follower k-1.

The argument is compositional, as for the chain of section-5 followers (``dl/chain/proof.py``,
whose splitting and weakening it reuses): the loop invariant is J1 & ... & JN, Jk link k's
part, and every link is proved by the complete-2D argument (``proofs/complete2d.py``: its
``Design`` for link k's names, its per-axis ``prove_axis``, its Post and drive limits):

  Init: every Jk is a conjunct of the precondition ..................................... prove_init
  Post: per link, complete2d's Post with robot k-1 at the tracked point's place (for k >= 2
    the tracked point h(k-1) is eps from robot k-1, so the y-window is minfd+2*eps); the
    pairs that are not neighbours by the ordering y0 > y1 > ... (chain/proof.py) ........ prove_post
  Step: all decisions run once (each a guarded choice: one fact per follower and axis, no
    branching); [ODE]J split into [ODE]Jk, each weakened to its link's robots .......... prove_step
  link k: the PREDECESSOR LEMMA is the domain: follower k-1's limiter keeps h(k-1)'s
    velocity in [-V,V] x [-Vb,V], exactly the box complete2d assumes of the leader, so
    cut 2 (the tracked point's displacement in [-V t, V t] x [-Vb t, V t]) is proved
    from it as it is from the leader's speed cap for link 1.  The cuts (1-4) are made once
    per link, before the follower's choice is split (they hold for every choice: the
    acceleration stays a variable); after dW the 4 x 4 cases of the choice each take
    complete2d's per-axis argument ....................................................... prove_link

No arithmetic obligation mentions robots of two links, and each link asks z3 the same
questions, renamed, whatever N is.
"""
from __future__ import annotations

from pathlib import Path

from dl.chain import model2d
from dl.chain.model import y
from dl.chain.proof import (
    focus, followers_in, keep_ante, link_goals, prove_apart, run_controls, tidy,
)
from dl.semantics import free_vars, substitute
from dl.syntax import Cmp, Formula, Or, Var, conj
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, ghost, loop_invariant,
)
from dl.verify import load_proof_module

_C = load_proof_module(Path(__file__).with_name("complete2d.py"))
_lemma, prove_axis, Design = _C._lemma, _C.prove_axis, _C.Design


def design(k: int, n: int) -> "Design":
    """complete2d's argument for link k: robot k-1 (or the leader) leads follower k."""
    names = model2d.names(k)
    where = "Step" if n == 1 else f"Step › link {k}"
    common = dict(vb="Vb", names=names, ylo=model2d.YLO,
                  window_y="2*Ah*(Gy-minfd-2*eps)>=(V+Vb+2*Ah*T)^2", radius="maxfd-2*eps",
                  radius_fact="maxfd>2*eps", chosen="variable", where=where)
    if k == 1:
        return Design(**common)
    j = k - 1
    prev = model2d.names(j)
    return Design(
        **common, lead=model2d.tracked(k), lead_obs=model2d.observed(k),
        lead_start=(f"hx{j}=fx{j}+eps*fdx{j}", f"hy{j}=fy{j}+eps*fdy{j}"),
        lead_velocity=tuple(model2d.h_velocity_box(j).split(" & ")), leader_facts=None,
        heading=(f"t>=0 & fdx{k}^2+fdy{k}^2=1",
                 "cut 1: time runs forward, the heading stays a unit vector",
                 [], ["t=0", f"fdx{k}^2+fdy{k}^2=1"]),
        robot=(prev["fx"], prev["fy"]),
        lead_offset=(f"eps*fdx{j}", f"eps*fdy{j}", f"fdx{j}^2+fdy{j}^2=1"),
        point=f"h{j}", robot_name=f"f{j}", lead_name=f"h{j}")


def prove(s: ProofSession) -> None:
    """The proof of a generated 2D chain model; N is read off the problem."""
    g = s.goals()[0]
    n = followers_in(s.sequent(g).succ[0])
    if n < 1 or not any(v.startswith("fdx") for v in free_vars(s.sequent(g).succ[0])):
        raise TacticFailed("not a 2D chain model: no follower variables fx1, fdx1, ...")
    g = flatten(s, g)
    constants = [f for f in s.sequent(g).ante if free_vars(f) <= model2d.PARAMETERS]
    if not constants:
        raise TacticFailed("the model makes no assumption about its parameters")
    init, step, post = loop_invariant(
        s, g, model2d.loop_invariant(n, " & ".join(f"({f})" for f in constants)))
    prove_init(s, init, n)
    prove_post(s, post, n)
    prove_step(s, step, n)


def prove_init(s: ProofSession, g: int, n: int) -> None:
    """Every link's invariant is part of the precondition: closed by identity."""
    g = flatten(s, g)
    for k, h in link_goals(s, g, n, box=False):
        s.relabel(h, "Init" if n == 1 else f"Init › link {k}")
        close_conjuncts(s, focus(s, h, {k - 1, k}), "Init")


def prove_post(s: ProofSession, g: int, n: int) -> None:
    """Each link's band and drive limits by complete2d's Post; the other pairs by the order."""
    g = flatten(s, g)
    if n == 1:
        _C.prove_post(s, focus(s, g, {0, 1}), design(1, 1), "Post")
        return
    # y(k-1) - yk >= minfd, per link, for the pairs that are not neighbours
    for k in range(1, n + 1):
        d = design(k, n)
        units = [d.unit, *([d.lead_offset[2]] if d.lead_offset else [])]
        g = _lemma(s, g, f"{y(k - 1)}-{y(k)}>=minfd",
                   f"Post › link {k}: the tracked point's Lo and |h-f| = eps give "
                   f"{y(k - 1)}-{y(k)} >= minfd", using=[d.Y.lo_env, *units, "Ah>0", "eps>0"])
    for k in range(1, n + 1):
        this, g = s.apply(g, "andR", 1)
        _C.prove_post(s, focus(s, this, {k - 1, k}), design(k, n), "Post", f"Post › link {k}")
    prove_apart(s, g, n)


def prove_step(s: ProofSession, g: int, n: int) -> None:
    # 1. Forget the previous choices (each decision chooses anew), so that ahxk := * keeps
    #    its name, then run all decisions once: assignments as equations, each choice a fact.
    g = flatten(s, g)
    chosen = {v for k in range(1, n + 1) for v in (f"ahx{k}", f"ahy{k}")}
    seq = s.sequent(g)
    g = keep_ante(s, g, [i for i, f in enumerate(seq.ante) if not free_vars(f) & chosen])
    g = run_controls(s, g)
    # 2. One goal per link: [ode](J1 & ... & JN) is [ode]J1 & ... & [ode]JN.
    for k, h in link_goals(s, g, n, box=True):
        prove_link(s, h, k, n)


def _choices(s: ProofSession, g: int, d: "Design") -> list[Formula]:
    """Follower k's two guarded choices, as facts (the disjunctions that fix ahyk, ahxk)."""
    mine = {d.names["ahy"], d.names["ahx"]}
    found = [f for f in s.sequent(g).ante if isinstance(f, Or) and free_vars(f) & mine]
    if len(found) != 2:
        raise TacticFailed(f"expected the two choices of {sorted(mine)}, found {len(found)}")
    return found


def _cases(s: ProofSession, g: int, f: Formula) -> list[int]:
    """Split the disjunction ``f`` of the antecedent into one goal per disjunct (∨L)."""
    if not isinstance(f, Or):
        return [flatten(s, g)]
    ante = s.sequent(g).ante
    if f not in ante:          # it read a quantity the ODE changes: dW did not keep it
        raise TacticFailed(f"the follower's choice {f} is not a fact after the ODE: it reads "
                           "a quantity that changes along the ODE")
    pos = -(ante.index(f) + 1)
    left, right = s.apply(g, "orL", pos)
    return _cases(s, left, f.left) + _cases(s, right, f.right)


def branch_of(s: ProofSession, g: int, d: "Design", ax) -> str:
    """Which case of its rule the follower chose on one axis, read off the case's tests (as
    restated about the ghosts before the ODE)."""
    ante = set(s.sequent(g).ante)
    if d.at_start(ax.test) in ante:
        return "accelerate" if d.at_start(ax.below_top) in ante else "hold at vmax"
    return "brake" if d.at_start(ax.above_bottom) in ante else "hold at vmin"


def prove_link(s: ProofSession, g: int, k: int, n: int) -> None:
    """Link k's step: complete2d's, with the cuts made once for every choice."""
    d = design(k, n)
    g = tidy(s, focus(s, g, {k - 1, k}))
    ox, oy = d.lead_obs
    to_ghosts = {ox: Var("Lx"), oy: Var("Ly")}

    # 1. ghosts of the tracked point; the invariant and the choices restated about them
    g = ghost(s, g, "Lx", ox, "the tracked point's position when the follower decides")
    g = ghost(s, g, "Ly", oy, "the tracked point's position when the follower decides")
    lead_start = [f"Lx={ox}", f"Ly={oy}", *d.lead_start]
    facts = [f for ax in d.axes for f in (*ax.range, ax.lo_env, ax.hi_env)]
    g = _lemma(s, g, conj([d.at_start(f) for f in facts]),
               "the invariant about h, about the observations",
               [*facts, *d.observed, *lead_start])
    choices = _choices(s, g, d)
    frozen = [substitute(f, to_ghosts) for f in choices]
    for f, c in zip(frozen, choices):
        g = _lemma(s, g, f, "the controller's choice, about the ghosts",
                   [c, f"Lx={ox}", f"Ly={oy}"])
    g = flatten(s, g)

    # 2. differential cuts, for every choice (the accelerations stay variables)
    start = ["t=0", *lead_start, *d.observed]
    accel = {"x": d.names["ahx"], "y": d.names["ahy"]}
    cut1, label1, using1, init1 = d.heading
    g = differential_invariant(s, g, cut1, label1, using=using1,
                               init_using=init1)
    g = differential_invariant(
        s, g, " & ".join(f"{ax.leader_lo} & {ax.leader_hi}" for ax in d.axes),
        f"cut 2: {d.lead_name}'s displacement lies in [-Vb*t,V*t] (y) and "
        f"[-V*t,V*t] (x): {d.lead_why}", using=d.lead_velocity, init_using=start)
    vel = {ax.name: f"{ax.v}={ax.W0}+({accel[ax.name]})*t" for ax in d.axes}
    pos = {ax.name: f"{ax.q}={ax.Q0}+{ax.W0}*t+({accel[ax.name]})/2*t^2" for ax in d.axes}
    g = differential_invariant(s, g, " & ".join(vel.values()),
                               "cut 3: h'' = (ahx,ahy): the inner loop "
                               "linearises the drive", using=[d.unit, "eps>0"], init_using=start)
    g = differential_invariant(s, g, " & ".join(pos.values()), "cut 4: h's position",
                               using=list(vel.values()), init_using=start)

    # 3. after the ODE: the other followers' limiters (from the domain) play no part
    g = flatten(s, differential_weaken(s, g))
    g = tidy(s, focus(s, g, {k - 1, k}), frozenset({"la", "r"}))
    for hy in _cases(s, g, frozen[0]):
        for h in _cases(s, hy, frozen[1]):
            prove_case(s, h, d, accel)


def prove_case(s: ProofSession, g: int, d: "Design", accel: dict[str, str]) -> None:
    """One case of the follower's choice: complete2d's per-axis argument on each axis."""
    branches = {ax.name: branch_of(s, g, d, ax) for ax in d.axes}
    where = f"{d.where} › y {branches['y']}, x {branches['x']}"
    s.relabel(g, where)
    ante = s.sequent(g).ante
    about = {ax: tuple(f for f in ante if isinstance(f, Cmp) and f.op == "="
                       and f.left == Var(v)) for ax, v in accel.items()}
    for ax in d.axes:
        g = prove_axis(s, g, ax, branches[ax.name], accel[ax.name],
                       f"{ax.name} {branches[ax.name]}", start=d.at_start,
                       about_a=about[ax.name])
        g = _lemma(s, g, f"{accel[ax.name]}^2<=Ah^2",
                   f"{ax.name} {branches[ax.name]} › the choice is in [-Ah,Ah]",
                   using=[*about[ax.name], "Ah>0"])
    close_conjuncts(s, g, "invariant conjunct")
