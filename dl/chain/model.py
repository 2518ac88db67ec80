"""The model of a leader and a chain of N followers, as ``.kyx`` text.

Robot 0 is the intermediate model's leader (``lx, ly, lv, ldx, ldy``, acceleration ``la``,
signed turn radius ``r``); robot k = 1..N is a follower at ``(fxk, fyk)`` with velocity
``(fvxk, fvyk)``.  One time trigger: at the start of every interval (at most T long) the leader
picks its acceleration and arc, and every follower k sets its velocity so that it reaches the
point minfd below where it observed robot k-1, exactly at time T.  All robots then move along
one ODE with one clock t.

Link k is the pair (robot k-1, robot k).  Its invariant is the intermediate model's, with robot
k-1 in the leader's place:

    y(k-1) - yk >= minfd   &   |p(k-1) - fk| <= maxfd - minfd,   p(k-1) = (x(k-1), y(k-1) - minfd)

Safety: every adjacent pair in the band  minfd <= |r(k-1) - rk| <= maxfd  (in squares), and every
other pair at least minfd apart.

For N = 1 the model is ``models/intermediate.kyx`` with the follower's variables numbered 1.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

CONSTANTS = "A>0 & B>0 & T>0 & minr>0 & minfd>0 & maxfd>minfd"
LEADER_FACTS = "ldy>=0 & lv>=0 & ldx^2+ldy^2=1"
D = "(maxfd-minfd)"
SPEED_BOUND = "(maxfd-minfd)/T"
MAX_FOLLOWERS = 200

MUTANTS = ("speed", "chase")
"""Known-bad variants, each in one link: ``speed`` doubles the leader's speed bound (only link 1
has a leader); ``chase`` makes follower k chase robot k-1's position itself instead of the
point minfd below it."""


def x(k: int) -> str:
    """The x-coordinate of robot k (0 is the leader)."""
    return "lx" if k == 0 else f"fx{k}"


def y(k: int) -> str:
    return "ly" if k == 0 else f"fy{k}"


def vx(k: int) -> str:
    return f"fvx{k}"


def vy(k: int) -> str:
    return f"fvy{k}"


# the intermediate chain's followers (fxk, fyk, fvxk, fvyk) and the 2D chain's
# (dl/chain/model2d.py: also fvk, fdxk, fdyk, wk, ahxk, ahyk, hxk, hyk, hvxk, hvyk)
_ROBOT_VAR = re.compile(r"(?:fvx|fvy|fx|fy|fv|fdx|fdy|w|ahx|ahy|hx|hy|hvx|hvy)([0-9]+)"
                        r"(?:_[0-9]+)?\Z")
_LEADER_VARS = frozenset({"lx", "ly", "lv", "ldx", "ldy", "la", "r"})


def robot_of(name: str) -> int | None:
    """Which robot a program variable belongs to (None: the clock or a constant)."""
    m = _ROBOT_VAR.match(name)
    if m:
        return int(m.group(1))
    base = name.split("_")[0]
    return 0 if base in _LEADER_VARS else None


def link_invariant(k: int) -> str:
    """Link k's part of the loop invariant (robot k-1 leads robot k)."""
    p, f = k - 1, k
    return (f"{y(p)}-{y(f)}>=minfd & ({x(p)}-{x(f)})^2+({y(p)}-minfd-{y(f)})^2<={D}^2")


def halves(lo: int, hi: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """How the links lo..hi are split in two: the invariant is a balanced tree of links."""
    m = (lo + hi) // 2
    return (lo, m), (m + 1, hi)


def link_group(k: int) -> str:
    """Link k's part of the invariant; link 1's also carries the constants and the leader."""
    if k == 1:
        return f"{CONSTANTS} & {LEADER_FACTS} & {link_invariant(1)}"
    return link_invariant(k)


def invariant_tree(lo: int, hi: int) -> str:
    if lo == hi:
        return f"({link_group(lo)})"
    (a, b), (c, d) = halves(lo, hi)
    return f"({invariant_tree(a, b)} & {invariant_tree(c, d)})"


def loop_invariant(n: int) -> str:
    """J1 & ... & JN, as a balanced tree of the links' parts (J1 carries the leader's facts):
    the proof splits it in halves, and each half keeps only the facts about its own robots,
    so the bookkeeping is N log N, not N squared."""
    return invariant_tree(1, n)


def band(k: int) -> str:
    """Safety of link k: minfd <= |r(k-1) - rk| <= maxfd, in squares."""
    p, f = k - 1, k
    dist = f"({x(p)}-{x(f)})^2+({y(p)}-{y(f)})^2"
    return f"minfd^2<={dist} & {dist}<=maxfd^2"


def apart(i: int, j: int) -> str:
    """Safety of two robots that are not neighbours: at least minfd apart, in squares."""
    return f"minfd^2<=({x(i)}-{x(j)})^2+({y(i)}-{y(j)})^2"


def safety(n: int) -> str:
    """The bands of the links in order (each in parentheses, so the proof can take one link at a
    time), then every pair (i, j) that is not adjacent, i < j-1, row by row."""
    if n == 1:
        return band(1)
    parts = [f"({band(k)})" for k in range(1, n + 1)]
    parts += [apart(i, j) for i in range(n + 1) for j in range(i + 2, n + 1)]
    return " & ".join(parts)


@dataclass(frozen=True)
class Mutant:
    kind: str        # one of MUTANTS
    link: int        # the link it breaks


def check_request(n: int, mutant: Mutant | None, mutants: tuple[str, ...]) -> None:
    """A chain of ``n`` followers with ``mutant`` (one of ``mutants``) can be written, or a
    ValueError says why not (shared by the section-5 chain and the 2D chain)."""
    if not isinstance(n, int) or n < 1 or n > MAX_FOLLOWERS:
        raise ValueError(f"the number of followers must be between 1 and {MAX_FOLLOWERS}, "
                         f"not {n}")
    if mutant is not None:
        if mutant.kind not in mutants:
            raise ValueError(f"unknown mutant {mutant.kind!r} (known: {', '.join(mutants)})")
        if not 1 <= mutant.link <= n or (mutant.kind == "speed" and mutant.link != 1):
            raise ValueError(f"mutant {mutant.kind} cannot be placed at link {mutant.link}")


def chain_text(n: int, mutant: Mutant | None = None) -> str:
    """The ``.kyx`` archive of a leader and ``n`` followers."""
    check_request(n, mutant, MUTANTS)
    speed = SPEED_BOUND if not (mutant and mutant.kind == "speed") else f"2*{SPEED_BOUND}"
    chase_offset = {k: "-minfd" for k in range(1, n + 1)}
    if mutant and mutant.kind == "chase":
        chase_offset[mutant.link] = ""
    followers = "\n".join(f"  Real {x(k)}, {y(k)}, {vx(k)}, {vy(k)};" for k in range(1, n + 1))
    decisions = "\n".join(
        f"     {vx(k)} := ({x(k - 1)}-{x(k)})/T; {vy(k)} := ({y(k - 1)}{chase_offset[k]}-{y(k)})/T;"
        for k in range(1, n + 1))
    motion = ", ".join(f"{x(k)}'={vx(k)}, {y(k)}'={vy(k)}" for k in range(1, n + 1))
    post = safety(n).replace(") & ", ")\n    & ")
    pre = "\n  & ".join([f"{CONSTANTS} & {LEADER_FACTS}"]
                        + [link_invariant(k) for k in range(1, n + 1)])
    title = "1 follower (the intermediate model)" if n == 1 else f"{n} followers"
    what = "mutant " + f"{mutant.kind} at link {mutant.link}; " if mutant else ""
    return f"""/*
 * A leader and a chain of {n} follower(s), generated by `dl chain {n}` (dl/chain/model.py).
 * {what}Robot 0 is the intermediate model's leader; follower k chases the point minfd below
 * where it observed robot k-1, arriving at time T.  One time trigger, one clock t.
 * Safety: each adjacent pair within minfd..maxfd, every other pair at least minfd apart.
 * The proof (dl/chain/proof.py) is compositional: one loop-invariant part per link, each link
 * proved like models/intermediate.kyx with robot k-1 in the leader's place.
 * The ODE annotation lists the cuts that need no ghosts; the others are in the proof.
 */
ArchiveEntry "Follow the leader/Chain of {title}"
Description "A leader and {n} follower(s) in a chain; follower k chases the point minfd below robot k-1's last observed position".
Definitions
  Real A;      /* leader's maximum acceleration */
  Real B;      /* leader's maximum braking */
  Real T;      /* maximum time between control decisions */
  Real minr;   /* leader's minimum turn radius */
  Real minfd;  /* minimum follow distance */
  Real maxfd;  /* maximum follow distance */
End.
ProgramVariables
  Real lx, ly, lv, ldx, ldy, la, r;
{followers}
  Real t;
End.
Problem
  {pre}
  ->
  [{{
     la := *; ?-B<=la & la<=A;
     r := *; ?r>=minr | r<=-minr;
{decisions}
     t := 0;
     {{lx'=lv*ldx, ly'=lv*ldy, lv'=la, ldx'=-lv*ldy/r, ldy'=lv*ldx/r, {motion}, t'=1
       & t<=T & lv>=0 & lv<={speed} & ldy>=0}}
     @invariant(ldx^2+ldy^2=1, t>=0, {y(1)}+(T-t)*{vy(1)}<=ly-minfd)
   }}* @invariant({loop_invariant(n)})
  ] ({post})
End.
End.
"""
