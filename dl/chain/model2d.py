"""The model of a leader and a chain of N differential-drive followers, as ``.kyx`` text
(``dl chain N --follower 2d``).

Robot 0 is models/complete2d.kyx's leader (``lx, ly, lv, ldx, ldy``; acceleration ``la``,
signed turn radius ``r``; speed ``<= V``, approach speed ``-ly' <= Vb``).  Robot k = 1..N is
complete2d.kyx's differential-drive follower with its variables numbered k: position
``(fxk, fyk)``, unit heading ``(fdxk, fdyk)``, signed speed ``fvk``, angular velocity ``wk``, and
its look-ahead point ``hk = fk + eps*fdk``.  Follower k tracks the point ``p(k-1)``: the leader
itself for k = 1, the look-ahead point ``h(k-1)`` of follower k-1 for k >= 2 — whose velocity
lies, by follower k-1's velocity limiter (the ODE domain), in exactly the box
``[-V,V] x [-Vb,V]`` that the complete-2D proof assumes of the leader.

Each follower's decision is complete2d.kyx's per-axis braking-envelope rule, written as a
guarded choice ``ahyk := *; ?(case1 | case2 | case3 | case4)`` whose four cases are exclusive
and exhaustive (so the test never blocks, and the choice is the if-then-else of complete2d.kyx):
written as if-then-else, the N followers' decisions would make 16^N branches; as a guarded
choice each follower's choice is one fact, split only in its own link's proof.

Link k is the pair (robot k-1, robot k).  Its invariant is complete2d.kyx's with p(k-1) in the
leader's place and the y-window ``[minfd+2*eps, Gy]`` for ``p(k-1) - hk`` (2*eps: both robots of
a follower link are eps from their tracked points; link 1 has the same window, with room to
spare), and ``Gx^2 + Gy^2 <= (maxfd-2*eps)^2``.

Safety: every adjacent pair in the band ``minfd <= |r(k-1) - rk| <= maxfd`` (in squares), each
follower's drive within its limits ``|fa| <= FA, |alpha| <= AW, |w| <= Wmax``, and every other
pair of robots at least minfd apart.
"""
from __future__ import annotations

from dl.chain.model import MAX_FOLLOWERS, Mutant, apart, check_request, halves, x, y  # noqa: F401

CONSTANTS = ("A>0 & B>0 & T>0 & minr>0 & V>0 & 0<=Vb & Vb<=V & Ah>0 & eps>0 & minfd>0"
             " & maxfd>2*eps"
             " & 2*Ah*(Gy-minfd-2*eps)>=(V+Vb+2*Ah*T)^2 & Ah*Gx>=(V+Ah*T)^2"
             " & Gx^2+Gy^2<=(maxfd-2*eps)^2"
             " & FA*eps>=2*V^2+2*Ah*eps & AW*eps^2>=V^2+2*Ah*eps & Wmax>0 & (eps*Wmax)^2>=2*V^2")
LEADER_FACTS = "0<=lv & lv<=V & lv*ldy>=-Vb & ldx^2+ldy^2=1"
PARAMETERS = frozenset({"A", "B", "T", "minr", "V", "Vb", "Ah", "eps", "FA", "AW", "Wmax", "Gx",
                        "Gy", "minfd", "maxfd"})
YLO = "(minfd+2*eps)"

FOLLOWER_VARS = ("fx", "fy", "fv", "fdx", "fdy", "w", "ahx", "ahy", "hx", "hy", "hvx", "hvy")

MUTANTS = ("speed", "accel")
"""Known-bad variants, each in one link: ``speed`` doubles the leader's speed cap in the domain
(only link 1 has the leader); ``accel`` makes follower k accelerate its look-ahead point at
2*Ah towards its target, after a test made for Ah."""


def names(k: int) -> dict[str, str]:
    """Follower k's variables (complete2d.kyx's names, numbered k)."""
    return {v: f"{v}{k}" for v in FOLLOWER_VARS}


def tracked(k: int) -> tuple[str, str]:
    """The point follower k tracks, as written in formulas: the leader, or h(k-1)."""
    if k == 1:
        return "lx", "ly"
    return f"(fx{k - 1}+eps*fdx{k - 1})", f"(fy{k - 1}+eps*fdy{k - 1})"


def observed(k: int) -> tuple[str, str]:
    """What follower k's controller reads of the point it tracks when it decides: the leader's
    position, or follower k-1's observation of its own look-ahead point."""
    return ("lx", "ly") if k == 1 else (f"hx{k - 1}", f"hy{k - 1}")


def _fmt(k: int, template: str) -> str:
    px, py = tracked(k)
    ox, oy = observed(k)
    return template.format(**names(k), px=px, py=py, ox=ox, oy=oy, ylo=YLO)


def h_velocity_box(k: int) -> str:
    """Follower k's velocity limiter: h' in [-V,V] x [-Vb,V] (in the ODE domain)."""
    return _fmt(k, "-V<={fv}*{fdx}-eps*{w}*{fdy} & {fv}*{fdx}-eps*{w}*{fdy}<=V"
                   " & -Vb<={fv}*{fdy}+eps*{w}*{fdx} & {fv}*{fdy}+eps*{w}*{fdx}<=V")


def link_invariant(k: int) -> str:
    """Link k's part of the loop invariant: follower k's drive facts, h's velocity range and the
    envelopes Lo, Hi per axis against p(k-1) (complete2d.kyx's, with this link's names)."""
    return _fmt(k, " & ".join([
        "{fdx}^2+{fdy}^2=1 & {ahx}^2<=Ah^2 & {ahy}^2<=Ah^2",
        "-Vb<={fv}*{fdy}+eps*{w}*{fdx} & {fv}*{fdy}+eps*{w}*{fdx}<=V",
        "2*Ah*({py}-({fy}+eps*{fdy})-{ylo})>=({fv}*{fdy}+eps*{w}*{fdx}+Vb)^2",
        "2*Ah*(Gy-({py}-({fy}+eps*{fdy})))>=(V-({fv}*{fdy}+eps*{w}*{fdx}))^2",
        "-V<={fv}*{fdx}-eps*{w}*{fdy} & {fv}*{fdx}-eps*{w}*{fdy}<=V",
        "2*Ah*({px}-({fx}+eps*{fdx})+Gx)>=({fv}*{fdx}-eps*{w}*{fdy}+V)^2",
        "2*Ah*(Gx-({px}-({fx}+eps*{fdx})))>=(V-({fv}*{fdx}-eps*{w}*{fdy}))^2"]))


def link_group(k: int, constants: str = CONSTANTS) -> str:
    """Link k's part of the invariant; link 1's also carries the constants and the leader."""
    if k == 1:
        return f"{constants} & {LEADER_FACTS} & {link_invariant(1)}"
    return link_invariant(k)


def invariant_tree(lo: int, hi: int, constants: str = CONSTANTS) -> str:
    if lo == hi:
        return f"({link_group(lo, constants)})"
    (a, b), (c, d) = halves(lo, hi)
    return f"({invariant_tree(a, b, constants)} & {invariant_tree(c, d, constants)})"


def loop_invariant(n: int, constants: str = CONSTANTS) -> str:
    """J1 & ... & JN as a balanced tree (as dl/chain/model.py's, for the proof's split).
    ``constants``: the assumptions about the parameters (the proof passes the model's own, so
    that a model with other assumptions is checked where they are used, not at Init)."""
    return invariant_tree(1, n, constants)


def y_test(k: int) -> str:
    """Follower k's y-test: accelerating h for a whole step still leaves it room to brake
    minfd+2*eps below the tracked point against a leader coming back at Vb."""
    return _fmt(k, "2*Ah*({oy}-{hy}-{ylo}-({hvy}+Vb)*T-Ah*T^2/2)>=({hvy}+Vb+Ah*T)^2")


def x_test(k: int) -> str:
    return _fmt(k, "2*Ah*({ox}-{hx}+Gx-({hvx}+V)*T-Ah*T^2/2)>=({hvx}+V+Ah*T)^2")


def choice(k: int, axis: str, accel: str = "Ah") -> str:
    """The guarded choice of follower k on one axis: complete2d.kyx's if-then-else as four
    exclusive, exhaustive cases (test and not at the top speed: accelerate; test and at the top:
    hold; no test and not at the bottom: brake; no test and at the bottom: hold)."""
    n = names(k)
    a, v = (n["ahy"], n["hvy"]) if axis == "y" else (n["ahx"], n["hvx"])
    test = y_test(k) if axis == "y" else x_test(k)
    bottom = "-Vb" if axis == "y" else "-V"
    return (f"{a} := *; ?({test} & {v}<V & {a}={accel}\n"
            f"        | {test} & !({v}<V) & {a}=0\n"
            f"        | !({test}) & {v}>{bottom} & {a}=-Ah\n"
            f"        | !({test}) & !({v}>{bottom}) & {a}=0);")


def decision(k: int, mutant: "Mutant | None" = None) -> str:
    accel = "2*Ah" if mutant and mutant.kind == "accel" and mutant.link == k else "Ah"
    observe = _fmt(k, "{hx} := {fx}+eps*{fdx}; {hy} := {fy}+eps*{fdy};\n"
                      "     {hvx} := {fv}*{fdx}-eps*{w}*{fdy}; {hvy} := {fv}*{fdy}+eps*{w}*{fdx};")
    return (f"     /* follower {k}: observe h{k}, then the per-axis rule */\n     {observe}\n"
            f"     {choice(k, 'y', accel)}\n     {choice(k, 'x')}")


def motion(k: int) -> str:
    return _fmt(k, "{fx}'={fv}*{fdx}, {fy}'={fv}*{fdy}, {fdx}'=-{w}*{fdy}, {fdy}'={w}*{fdx},\n"
                   "      {fv}'=eps*{w}^2+{ahx}*{fdx}+{ahy}*{fdy}, "
                   "{w}'=({ahy}*{fdx}-{ahx}*{fdy}-{fv}*{w})/eps")


def band(k: int) -> str:
    """Safety of link k: minfd <= |r(k-1) - rk| <= maxfd, in squares."""
    p, f = k - 1, k
    dist = f"({x(p)}-{x(f)})^2+({y(p)}-{y(f)})^2"
    return f"minfd^2<={dist} & {dist}<=maxfd^2"


def drive(k: int) -> str:
    """Follower k's drive limits: |fa| <= FA, |alpha| <= AW, |w| <= Wmax."""
    return _fmt(k, "(eps*{w}^2+{ahx}*{fdx}+{ahy}*{fdy})^2<=FA^2"
                   " & ({ahy}*{fdx}-{ahx}*{fdy}-{fv}*{w})^2<=(AW*eps)^2 & {w}^2<=Wmax^2")


def safety(n: int) -> str:
    """Each link's band and its follower's drive limits (each link in parentheses, so the proof
    takes one link at a time), then every pair (i, j) that is not adjacent, i < j-1."""
    parts = [f"({band(k)} & {drive(k)})" for k in range(1, n + 1)]
    parts += [apart(i, j) for i in range(n + 1) for j in range(i + 2, n + 1)]
    return " & ".join(parts)


def chain_text(n: int, mutant: Mutant | None = None) -> str:
    """The ``.kyx`` archive of a leader and ``n`` differential-drive followers."""
    check_request(n, mutant, MUTANTS)
    speed = "2*V" if mutant and mutant.kind == "speed" else "V"
    variables = "\n".join(
        "  Real " + ", ".join(names(k).values()) + ";" for k in range(1, n + 1))
    decisions = "\n".join(decision(k, mutant) for k in range(1, n + 1))
    motions = ",\n      ".join(motion(k) for k in range(1, n + 1))
    boxes = "\n       & ".join(h_velocity_box(k) for k in range(1, n + 1))
    pre = "\n  & ".join([f"{CONSTANTS} & {LEADER_FACTS}"]
                        + [link_invariant(k) for k in range(1, n + 1)])
    post = safety(n).replace(") & ", ")\n    & ")
    what = f"mutant {mutant.kind} at link {mutant.link}; " if mutant else ""
    return f"""/*
 * A leader and a chain of {n} differential-drive follower(s), generated by
 * `dl chain {n} --follower 2d` (dl/chain/model2d.py).  {what}Robot 0 is models/complete2d.kyx's
 * leader; follower k is complete2d.kyx's follower, and it tracks the leader (k = 1) or the
 * look-ahead point h(k-1) = f(k-1) + eps*fd(k-1) of follower k-1, whose velocity its limiter
 * keeps in the leader's box [-V,V] x [-Vb,V].  One time trigger, one clock t.
 * Each decision is complete2d.kyx's rule as a guarded choice of four exclusive, exhaustive
 * cases (so it never blocks).  The y-window is [minfd+2*eps, Gy] in every link.
 * Safety: each adjacent pair within minfd..maxfd, each follower's drive within its limits,
 * every other pair at least minfd apart.  Proof: proofs/chain2d.py (one complete-2D argument
 * per link, docs/chain.md section 8).
 */
ArchiveEntry "Follow the leader/Chain of {n} differential-drive follower(s)"
Description "A leader and {n} differential-drive follower(s) in a chain; follower k tracks the look-ahead point of follower k-1 with the per-axis braking-envelope rule of models/complete2d.kyx".
Definitions
  Real A;      /* leader's maximum acceleration */
  Real B;      /* leader's maximum braking */
  Real T;      /* maximum time between control decisions */
  Real minr;   /* leader's minimum turn radius */
  Real V;      /* leader's top speed; every h's velocity limit per axis */
  Real Vb;     /* leader's top speed towards the followers' side (-ly') */
  Real Ah;     /* the acceleration per axis each controller asks of its look-ahead point */
  Real eps;    /* look-ahead distance h = f + eps*fd */
  Real FA;     /* followers' maximum acceleration (drive limit) */
  Real AW;     /* followers' maximum angular acceleration */
  Real Wmax;   /* followers' maximum angular velocity */
  Real Gx;     /* design bound on |p(k-1)x - hkx| */
  Real Gy;     /* design bound on p(k-1)y - hky */
  Real minfd;  /* minimum follow distance */
  Real maxfd;  /* maximum follow distance */
End.
ProgramVariables
  Real lx, ly, lv, ldx, ldy, la, r;
{variables}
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
     {{lx'=lv*ldx, ly'=lv*ldy, lv'=la, ldx'=-lv*ldy/r, ldy'=lv*ldx/r,
      {motions}, t'=1
       & t<=T & 0<=lv & lv<={speed} & lv*ldy>=-Vb
       & {boxes}}}
   }}* @invariant({loop_invariant(n)})
  ] ({post})
End.
End.
"""
