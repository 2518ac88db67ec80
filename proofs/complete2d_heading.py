"""Proof of S2, following behind the leader's heading (``models/complete2d_heading.kyx``): a
leader on arcs with speed <= V and turn radius >= minr, and complete2d's differential-drive
follower tracking the point q = l - D*ld, D behind the leader along its heading.

The argument is proofs/complete2d.py's, for a design in which the tracked point is q and the
window is symmetric on both axes:
  1. the tracked point's velocity: q' = lv*ld - D*ld' with ld' = (lv/r)*ld_perp, so each
     component of q' is at most lv*(1 + D/|r|) <= V*(minr+D)/minr <= Vp in size (cut 2, dI:
     the turn-rate bound is used here, and only here);
  2. h is complete2d's double integrator; on each axis the per-axis argument of stepping
     stone A keeps q - h in [-G, G] against a tracked point whose velocity lies in [-Vp, Vp]
     (``prove_axis``, the x-axis argument of complete2d on both axes);
  3. Post: with u = q - h, |u| <= g = sqrt(Gx^2+Gy^2), and l - f = D*ld + u + eps*fd:
        (l - f).ld = D + u.ld + eps*fd.ld >= D - g - eps >= minfd      (Cauchy-Schwarz twice)
        |l - f| <= |u| + |D*ld + eps*fd| <= g + D + eps <= maxfd       (triangle inequality)
     and the drive limits as in complete2d, with Vp for V.
No step is admitted.
"""
from __future__ import annotations

from pathlib import Path

from dl.tactics.core import ProofSession
from dl.tactics.script import close_conjuncts, flatten, ghost, obtain, triangle_inequality
from dl.verify import load_proof_module

_C = load_proof_module(Path(__file__).with_name("complete2d.py"))
_lemma = _C._lemma

LEADER = "0<=lv & lv<=V & ldx^2+ldy^2=1"
Q_SPEED = "Vp*minr>=V*(minr+D)"
DESIGN = _C.Design(
    vb="Vp", lead=("(lx-D*ldx)", "(ly-D*ldy)"), lead_obs=("qx", "qy"),
    lead_start=("qx=lx-D*ldx", "qy=ly-D*ldy"),
    lead_velocity=("ldx^2+ldy^2=1", "0<=lv", "lv<=V", "r>=minr | r<=-minr", "minr>0", "D>0",
                   Q_SPEED),
    leader_facts=LEADER, ylo="(-Gy)", window_y="Ah*Gy>=(Vp+Ah*T)^2",
    window_x="Ah*Gx>=(Vp+Ah*T)^2", point="q", lead_name="q", vt="Vp",
    lead_why="its velocity lies in [-Vp,Vp]^2 (speed <= V, turn radius >= minr)",
    parameters=frozenset({"A", "B", "T", "minr", "V", "D", "Vp", "Ah", "eps", "FA", "AW",
                          "Wmax", "Gx", "Gy", "minfd", "maxfd"}))


def prove(s: ProofSession) -> None:
    _C.prove_with(s, DESIGN, post=prove_post)


def prove_post(s: ProofSession, g: int, d=DESIGN) -> None:
    """Behind the heading and within maxfd, from |q - h| <= sqrt(Gx^2+Gy^2) (item 3)."""
    g = flatten(s, g)
    s.relabel(g, "Post")
    Y, X = d.Y, d.X
    box = ["(ly-D*ldy)-(fy+eps*fdy)<=Gy", "(ly-D*ldy)-(fy+eps*fdy)>=-Gy",
           "(lx-D*ldx)-(fx+eps*fdx)<=Gx", "(lx-D*ldx)-(fx+eps*fdx)>=-Gx"]
    for fact, env, what in zip(box, [Y.hi_env, Y.lo_env, X.hi_env, X.lo_env],
                               ["Hi (y)", "Lo (y)", "Hi (x)", "Lo (x)"]):
        g = _lemma(s, g, fact, f"Post: {what}", using=[env, "Ah>0"])
    g = ghost(s, g, "ux", "(lx-D*ldx)-(fx+eps*fdx)", "u = q - h")
    g = ghost(s, g, "uy", "(ly-D*ldy)-(fy+eps*fdy)", "u = q - h")
    legs = ["ux=(lx-D*ldx)-(fx+eps*fdx)", "uy=(ly-D*ldy)-(fy+eps*fdy)"]
    g = obtain(s, g, "m", "m>=0 & m^2=Gx^2+Gy^2", "m = sqrt(Gx^2+Gy^2) exists", using=[])
    g = flatten(s, g)
    g = _lemma(s, g, "ux^2+uy^2<=m^2", "Post: |q-h| <= sqrt(Gx^2+Gy^2)",
               using=[*legs, *box, "m^2=Gx^2+Gy^2"])
    units = ["ldx^2+ldy^2=1", "fdx^2+fdy^2=1"]
    # behind the heading: (l-f).ld = D + u.ld + eps*fd.ld
    g = _lemma(s, g, "(lx-fx)*ldx+(ly-fy)*ldy=D+(ux*ldx+uy*ldy)+eps*(fdx*ldx+fdy*ldy)",
               "Post: (l-f).ld = D + (q-h).ld + eps*fd.ld", using=[*legs, units[0]])
    lagrange = "(ux^2+uy^2)*(ldx^2+ldy^2)-(ux*ldx+uy*ldy)^2=(ux*ldy-uy*ldx)^2"
    g = _lemma(s, g, lagrange, "Post: Lagrange's identity", using=[])
    g = _lemma(s, g, "(ux*ldx+uy*ldy)^2<=m^2", "Post: ((q-h).ld)^2 <= |q-h|^2 (Cauchy-Schwarz)",
               using=[lagrange, "ux^2+uy^2<=m^2", units[0]])
    g = _lemma(s, g, "ux*ldx+uy*ldy>=-m", "Post: (q-h).ld >= -sqrt(Gx^2+Gy^2)",
               using=["(ux*ldx+uy*ldy)^2<=m^2", "m>=0"])
    g = _lemma(s, g, "fdx*ldx+fdy*ldy>=-1", "Post: fd.ld >= -1 (unit vectors)", using=units)
    g = _lemma(s, g, "D-eps-minfd>=m", "Post: D - eps - minfd >= sqrt(Gx^2+Gy^2)",
               using=["D-eps-minfd>=0", "(D-eps-minfd)^2>=Gx^2+Gy^2", "m>=0", "m^2=Gx^2+Gy^2"])
    g = _lemma(s, g, "(lx-fx)*ldx+(ly-fy)*ldy>=minfd",
               "Post: behind the heading, (l-f).ld >= D - |q-h| - eps >= minfd",
               using=["(lx-fx)*ldx+(ly-fy)*ldy=D+(ux*ldx+uy*ldy)+eps*(fdx*ldx+fdy*ldy)",
                      "ux*ldx+uy*ldy>=-m", "fdx*ldx+fdy*ldy>=-1", "D-eps-minfd>=m", "eps>0"])
    # within maxfd: l - f = u + (D*ld + eps*fd)
    g = ghost(s, g, "wx", "D*ldx+eps*fdx", "w = l-q + h-f")
    g = ghost(s, g, "wy", "D*ldy+eps*fdy", "w = l-q + h-f")
    g = ghost(s, g, "e", "D+eps", "the bound on |w|")
    ws = ["wx=D*ldx+eps*fdx", "wy=D*ldy+eps*fdy"]
    g = _lemma(s, g, "fdx*ldx+fdy*ldy<=1", "Post: fd.ld <= 1 (unit vectors)", using=units)
    g = _lemma(s, g, "wx^2+wy^2<=e^2", "Post: |D*ld + eps*fd| <= D + eps",
               using=[*ws, "e=D+eps", *units, "fdx*ldx+fdy*ldy<=1", "D>0", "eps>0"])
    g = _lemma(s, g, "e>=0", "Post: D + eps >= 0", using=["e=D+eps", "D>0", "eps>0"])
    dist = "(lx-fx)^2+(ly-fy)^2"
    g = obtain(s, g, "d", f"d>=0 & d^2={dist}", "d = |l-f| exists", using=[])
    g = flatten(s, g)
    g = _lemma(s, g, "d^2=(ux+wx)^2+(uy+wy)^2", "Post: l-f = (q-h) + (l-q) + (h-f)",
               using=[*legs, *ws, f"d^2={dist}"])
    g = triangle_inequality(s, g, ("ux", "uy"), ("wx", "wy"), "m", "e", "d",
                            "Post: |l-f| <= |q-h| + |D*ld + eps*fd|")
    g = _lemma(s, g, f"{dist}<=maxfd^2", "Post: the maximum distance",
               using=["d<=m+e", "e=D+eps", "d>=0", f"d^2={dist}", "maxfd-D-eps>=0",
                      "(maxfd-D-eps)^2>=Gx^2+Gy^2", "m>=0", "m^2=Gx^2+Gy^2"])
    g = _C.drive_limits(s, g, d)
    close_conjuncts(s, g, "Post")
