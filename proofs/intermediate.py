"""Proof of the intermediate model (``models/intermediate.kyx``), as in section 5.4 of the paper.

Read it next to the paper.  Notation: D = maxfd - minfd; the leader is l = (lx, ly), the
follower f = (fx, fy); at the start of a control step their positions are L = (Lx, Ly) and
F = (Fx, Fy) (discrete ghosts), and P0 = (Lx, Ly - minfd) is the point the follower chases.

The paper's argument, and where each part is below:
  loop invariant J ................................................... INVARIANT
  minimum distance: prove the stronger  ly - fy >= minfd,
    through the differential cut  fy + (T-t)*fvy <= ly - minfd ........ step 4, cut 3
  maximum distance: prove the stronger  |p - f| <= D  for p = (lx, ly-minfd)
    ghosts Lx, Ly (start of step), d0 = |F - P0|, d1' = -d0/T, d2' = lv .. steps 2, 3
    d1 = d0*(1-t/T)  and  d2 <= D*t/T  by dI ........................... step 4, cuts 5-7
    |l - L| <= d2  (the leader moves at speed lv) ...................... step 4, cut 8
    the generalisation  d <= d1 + d2  &  d1 + d2 <= D .................. step 5
  The branch  d <= d1 + d2  is the triangle inequality the authors could not finish in
  KeYmaera (their footnote 2).  Here it is real arithmetic, discharged by z3 after a
  Cauchy-Schwarz cut (the Lagrange identity) — no step is admitted.
"""
from __future__ import annotations

from dl.tactics.core import ProofSession
from dl.tactics.script import (
    close_by_arithmetic, close_conjuncts, differential_cut, differential_ghost,
    differential_weaken, flatten, ghost, lemma, loop_invariant, obtain, run_program, split_goal,
    triangle_inequality,
)

CONSTANTS = "A>0 & B>0 & T>0 & minr>0 & minfd>0 & maxfd>minfd"
INVARIANT = (CONSTANTS + " & ldy>=0 & lv>=0 & ldx^2+ldy^2=1"
             " & ly-fy>=minfd & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2")

# names of the ghost facts, so each lemma says exactly what it uses
AT_START = ["Lx=lx", "Ly=ly", "Fx=fx", "Fy=fy"]
D0 = "d0^2=(Fx-Lx)^2+(Fy-(Ly-minfd))^2"


def prove(s: ProofSession) -> None:
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, INVARIANT)
    close_by_arithmetic(s, init, "Init: the initial state satisfies the loop invariant")
    prove_post(s, post)
    prove_step(s, step)


def prove_post(s: ProofSession, g: int) -> None:
    """The invariant implies safety (section 5.4: both bounds are implied by stronger ones)."""
    g = flatten(s, g)
    minimum, maximum = split_goal(s, g)
    s.relabel(minimum, "Post: ly-fy >= minfd implies the minimum distance")
    s.relabel(maximum, "Post: |p-f| <= D implies the maximum distance (|l-f| <= minfd + |p-f|)")
    close_by_arithmetic(s, minimum)
    close_by_arithmetic(s, maximum)


def prove_step(s: ProofSession, g: int) -> None:
    # 1. The control decisions: the leader picks la and r, the follower heads for P0.
    g = run_program(s, flatten(s, g))

    # 2. Remember where both robots are when the interval starts (discrete ghosts).
    g = remember_the_start(s, g)

    # 3. The distance ghosts of section 5.4, as differential ghosts (linear, so they exist).
    g = differential_ghost(s, g, "d1", "0", "-d0/T", "d0", "d1' = -d0/T: |f-P0| shrinks")
    g = differential_ghost(s, g, "d2", "0", "lv", "0", "d2' = lv: the leader's path length")

    # 4. The chain of differential cuts, each a differential invariant.
    cuts = [
        ("ldx^2+ldy^2=1", "cut 1: the leader's heading stays a unit vector"),
        ("t>=0", "cut 2: time runs forward"),
        ("fy+(T-t)*fvy<=ly-minfd", "cut 3: the paper's cut fy+(T-t)*fvy <= ly-minfd"),
        # the follower moves straight to P0 and arrives at t = T (x and y coordinate)
        ("fx-Lx=(Fx-Lx)*(1-t/T)", "cut 4x: f-P0 = (F-P0)*(1-t/T), x"),
        ("fy-(Ly-minfd)=(Fy-(Ly-minfd))*(1-t/T)", "cut 4y: f-P0 = (F-P0)*(1-t/T), y"),
        ("d1=d0*(1-t/T)", "cut 5: d1 = d0*(1-t/T)"),
        ("d2>=0", "cut 6: d2 >= 0"),
        ("d2<=(maxfd-minfd)/T*t", "cut 7: d2 <= D*t/T (the leader's speed bound)"),
        ("\\forall ex \\forall ey (ex^2+ey^2=1 -> (lx-Lx)*ex+(ly-Ly)*ey<=d2)",
         "cut 8: |l-L| <= d2, in every unit direction e"),
    ]
    for formula, label in cuts:
        g = differential_cut(s, g, formula, label)

    # 5. After the ODE: only the domain, the cuts and constant facts are left (dW).
    g = flatten(s, differential_weaken(s, g))
    s.relabel(g, "Step › after the ODE (dW)")
    arithmetic_after_the_ode(s, g)


def remember_the_start(s: ProofSession, g: int) -> int:
    """Discrete ghosts L = (Lx, Ly), F = (Fx, Fy) for the positions when the follower decides,
    its velocity restated about them (so it survives the ODE), and d0 = |F - P0| <= D."""
    for name, value in zip(["Lx", "Ly", "Fx", "Fy"], ["lx", "ly", "fx", "fy"]):
        g = ghost(s, g, name, value, "position at the start of the interval")
    g = lemma(s, g, "fvx=(Lx-Fx)/T", "the follower's velocity points at P0 (x)",
              using=["fvx=(lx-fx)/T", "T>0", *AT_START])
    g = lemma(s, g, "fvy=(Ly-minfd-Fy)/T", "the follower's velocity points at P0 (y)",
              using=["fvy=(ly-minfd-fy)/T", "T>0", *AT_START])
    g = lemma(s, g, "fvy>=0", "the follower never moves down (Ly-Fy >= minfd)",
              using=["fvy=(Ly-minfd-Fy)/T", "ly-fy>=minfd", "T>0", *AT_START])
    g = obtain(s, g, "d0", f"d0>=0 & {D0}", "d0 = |F-P0| exists (a square root)",
               using=[])
    g = flatten(s, g)
    return lemma(s, g, "d0<=maxfd-minfd", "the follower starts within D of P0",
                 using=["d0>=0", D0, "(lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2",
                        "maxfd>minfd", *AT_START])


def arithmetic_after_the_ode(s: ProofSession, g: int) -> None:
    """The real arithmetic of section 5.4, in small named lemmas."""
    g = lemma(s, g, "ly-fy>=minfd", "ly-fy >= minfd (from cut 3, fvy >= 0, t <= T)",
              using=["fy+(T-t)*fvy<=ly-minfd", "fvy>=0", "t<=T"])
    g = lemma(s, g, "d1>=0", "d1 >= 0",
              using=["d1=d0*(1-t/T)", "d0>=0", "t<=T", "T>0"])
    g = lemma(s, g, "(fx-Lx)^2+(fy-(Ly-minfd))^2=d1^2", "|f-P0| = d1",
              using=["fx-Lx=(Fx-Lx)*(1-t/T)", "fy-(Ly-minfd)=(Fy-(Ly-minfd))*(1-t/T)",
                     "d1=d0*(1-t/T)", D0, "T>0"])
    g = lemma(s, g, "(lx-Lx)^2+(ly-Ly)^2<=d2^2", "|l-L| <= d2 (from cut 8)",
              using=["\\forall ex \\forall ey (ex^2+ey^2=1 -> (lx-Lx)*ex+(ly-Ly)*ey<=d2)",
                     "d2>=0"])
    g = maximum_distance(s, g, "d2<=(maxfd-minfd)/T*t")

    # The loop invariant again: every conjunct is now a fact in the context.
    close_conjuncts(s, g, "invariant conjunct")


def maximum_distance(s: ProofSession, g: int, d2_bound: str) -> int:
    """From |f - P0| = d1 and |l - L| <= d2 to |p - f| <= D (section 5.4's generalisation
    d <= d1 + d2 & d1 + d2 <= maxfd - minfd); ``d2_bound`` is the known bound on d2."""
    g = obtain(s, g, "d", "d>=0 & d^2=(lx-fx)^2+(ly-minfd-fy)^2",
               "d = |p-f| exists (a square root)", using=[])
    g = flatten(s, g)

    # Name the two legs of the triangle p - f = (l - L) + (P0 - f) =: u + w.
    for name, value in [("ux", "lx-Lx"), ("uy", "ly-Ly"), ("wx", "Lx-fx"), ("wy", "Ly-minfd-fy")]:
        g = ghost(s, g, name, value, "a leg of the triangle p, P0, f")
    legs = ["ux=lx-Lx", "uy=ly-Ly", "wx=Lx-fx", "wy=Ly-minfd-fy"]
    g = lemma(s, g, "wx^2+wy^2=d1^2", "|w| = d1",
              using=["(fx-Lx)^2+(fy-(Ly-minfd))^2=d1^2", *legs])
    g = lemma(s, g, "ux^2+uy^2<=d2^2", "|u| <= d2",
              using=["(lx-Lx)^2+(ly-Ly)^2<=d2^2", *legs])
    g = lemma(s, g, "d^2=(wx+ux)^2+(wy+uy)^2", "d = |w+u|",
              using=["d^2=(lx-fx)^2+(ly-minfd-fy)^2", *legs])
    # The branch the paper left open: the triangle inequality, via Cauchy-Schwarz.
    g = triangle_inequality(s, g, ("wx", "wy"), ("ux", "uy"), "d1", "d2", "d",
                            "d <= d1 + d2 (the branch the paper left open)")
    g = lemma(s, g, "d1+d2<=maxfd-minfd", "d1 + d2 <= maxfd - minfd",
              using=["d1=d0*(1-t/T)", d2_bound, "d0<=maxfd-minfd", "t<=T", "T>0"])
    g = lemma(s, g, "(lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2",
              "|p-f| <= D, in squares",
              using=["d^2=(lx-fx)^2+(ly-minfd-fy)^2", "d>=0", "d<=d1+d2",
                     "d1+d2<=maxfd-minfd"])
    return g
