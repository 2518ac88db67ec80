"""The compositional proof of the chain model (``dl/chain/model.py``), generated for any N.

Read ``proofs/intermediate.py`` first: every link is proved by the same argument, with robot
k-1 in the leader's place and robot k in the follower's.  What is new is only how the links are
put together (``docs/chain.md`` explains it for a student):

  loop invariant J = J1 & J2 & ... & JN, Jk the intermediate invariant of link k ... loop_invariant
  Init: one goal per link, reduced to the robots of its link ........................ prove_init
  Post: the intermediate Post as one lemma about any two robots, instantiated per link . prove_post
  Step: the controls of all robots run once, then the ODE's postcondition J is
    split into one goal per link ([]∧, ∧R), and each link goal keeps only the
    facts about its own robots (weakening) and only the equations its
    postcondition and domain read (dropODE) .................................... prove_step
  link 1: the intermediate proof itself ............................................ prove_link
  link k >= 2: first a lemma that robot k-1 moves like a leader — speed s <= D/T,
    y-velocity >= 0 — from link k-1's invariant and its chase rule ............ predecessor_lemma
    then the intermediate proof with d2' = s in place of d2' = lv
  Post, pairs that are not neighbours: y_i - y_j >= minfd by transitivity along the
    chain, instantiating one lemma proved once (no solver call per pair) ........ prove_apart

No arithmetic obligation mentions robots of two different links: each link goal is weakened to
its link before any arithmetic, and every ODE cut's obligations are weakened to the link's robots
too (the shared ODE domain speaks about the leader).  So z3's work per link is constant.  Nor
does a link's ODE: it keeps the equations of robots k-1 and k, the clock, and the leader's
speed and heading (the domain reads lv and ldy), so every dC, dI, dG, dW of a link costs the
same for every k and every N.
"""
from __future__ import annotations

from dataclasses import dataclass

from dl.chain import model
from dl.chain.model import robot_of, x, y
from dl.semantics import free_vars
from dl.syntax import (
    And, Assign, AssignAny, Box, Cmp, Compose, Forall, Formula, Imply, Minus, ODE, Plus,
    Power, Test, Var, num,
)
from dl.tactics import auto as _auto
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_by_arithmetic, close_conjuncts, differential_cut, differential_ghost,
    differential_weaken, flatten, formula, ghost, lemma, loop_invariant, obtain, ode_position,
    reduce_ode, run_program, split_goal, triangle_inequality,
)

D = "(maxfd-minfd)"


# ───────────────────────────── which robots a formula is about ─────────────────────────────

def robots(f: Formula) -> frozenset[int]:
    """The robots whose variables occur free in ``f`` (the clock and the constants are no robot)."""
    return frozenset(r for r in map(robot_of, free_vars(f)) if r is not None)


def obligation_robots(text: str) -> frozenset[int]:
    """The robots an obligation (as recorded, in .kyx text) mentions; for tests and benchmarks."""
    from dl.parse import parse_formula
    return robots(parse_formula(text))


def followers_in(f: Formula) -> int:
    """N for a chain model: the highest follower number among the problem's variables."""
    return max(robots(f), default=0)


def focus(s: ProofSession, g: int, keep: set[int]) -> int:
    """Weaken the antecedent to the facts about the robots in ``keep`` (and the constants).

    ```
        Γk ⊢ Δ
      ───────── (W, one kernel step)     Γk: the facts that mention only robots in keep
        Γ ⊢ Δ
    ```
    Sound (weakening); it is what keeps every link's obligations as small as the
    intermediate model's, whatever N is."""
    seq = s.sequent(g)
    return keep_ante(s, g, [i for i, f in enumerate(seq.ante) if robots(f) <= keep])


def keep_ante(s: ProofSession, g: int, keep: list[int]) -> int:
    """Weaken the antecedent to its 0-based positions ``keep`` (the succedent stays) in one
    kernel step, ``weaken``; no step when nothing is dropped."""
    seq = s.sequent(g)
    if len(keep) == len(seq.ante):
        return g
    (g,) = s.apply(g, "weaken", tuple(-(i + 1) for i in keep),
                   tuple(range(1, len(seq.succ) + 1)))
    return g


def tidy(s: ProofSession, g: int, drop_vars: frozenset[str] = frozenset()) -> int:
    """Weaken away facts stated twice (the loop keeps the constants both in J and in its
    constant context) and facts about ``drop_vars``: every later lemma hides what it does not
    use, so a shorter context is a smaller question for z3."""
    seq = s.sequent(g)
    seen: set[Formula] = set()
    kept = []
    for i, f in enumerate(seq.ante):
        if not (f in seen or free_vars(f) & drop_vars):
            kept.append(i)
        seen.add(f)
    return keep_ante(s, g, kept)


# ───────────────────────────── the names of one link ─────────────────────────────

@dataclass(frozen=True)
class Link:
    """Link k: robot k-1 (the link's leader, at (px, py)) and robot k (its follower)."""
    k: int
    n: int

    @property
    def px(self) -> str:
        return x(self.k - 1)

    @property
    def py(self) -> str:
        return y(self.k - 1)

    @property
    def fx(self) -> str:
        return x(self.k)

    @property
    def fy(self) -> str:
        return y(self.k)

    @property
    def fvx(self) -> str:
        return model.vx(self.k)

    @property
    def fvy(self) -> str:
        return model.vy(self.k)

    @property
    def speed(self) -> str:
        """The link leader's speed: the leader's lv, or the ghost s for a follower ahead."""
        return "lv" if self.k == 1 else "s"

    @property
    def lead(self) -> str:
        return "the leader" if self.k == 1 else f"f{self.k - 1}"

    @property
    def follower(self) -> str:
        return "the follower" if self.k == 1 else f"f{self.k}"

    @property
    def keep(self) -> set[int]:
        return {self.k - 1, self.k}

    def at_start(self) -> list[str]:
        return [f"Lx={self.px}", f"Ly={self.py}", f"Fx={self.fx}", f"Fy={self.fy}"]

    @property
    def d0(self) -> str:
        return "d0^2=(Fx-Lx)^2+(Fy-(Ly-minfd))^2"

    def label(self, text: str) -> str:
        """Link k's labels name their robots; with one follower they read as the intermediate's."""
        return text.format(lead=self.lead, follower=self.follower, k=self.k)


# ───────────────────────────── the proof ─────────────────────────────

def prove(s: ProofSession) -> None:
    """The proof of a generated chain model; N is read off the problem."""
    g = s.goals()[0]
    prove_chain(s, followers_in(s.sequent(g).succ[0]), g)


def prove_chain(s: ProofSession, n: int, g: int | None = None) -> None:
    if n < 1:
        raise TacticFailed("not a chain model: no follower variables fx1, fy1, ...")
    g = flatten(s, s.goals()[0] if g is None else g)
    init, step, post = loop_invariant(s, g, model.loop_invariant(n))
    prove_init(s, init, n)
    prove_post(s, post, n)
    prove_step(s, step, n)


def link_goals(s: ProofSession, g: int, n: int, box: bool) -> list[tuple[int, int]]:
    """Split the invariant J — in the succedent, or under the ODE box there — into one goal per
    link: ``∧R`` (after ``[]∧`` under a box) along the balanced tree of ``model.loop_invariant``.
    Each half keeps only the facts about its robots (link k needs robots k-2, k-1, k), so every
    fact is hidden O(log N) times instead of once per link; under the box, each half's ODE
    also keeps only the equations its postcondition reads (``dropODE``), so a link's ODE
    steps see the motion of its own robots (and of the leader's speed and heading, which the
    domain reads), whatever N is.  Returns (k, goal) pairs."""
    out: list[tuple[int, int]] = []

    def split(h: int, lo: int, hi: int) -> None:
        if lo == hi:
            if n > 1:
                s.sublabel(h, f"link {lo}")
            out.append((lo, h))
            return
        if box:
            (h,) = s.apply(h, "box_and", ode_position(s, h))
            pos = ode_position_and(s, h)
        else:
            pos = 1
        left, right = s.apply(h, "andR", pos)
        for (a, b), part in zip(model.halves(lo, hi), (left, right)):
            if box:                      # the half's ODE: only its robots' equations
                part = reduce_ode(s, part)
            split(focus(s, part, set(range(max(a - 2, 0), b + 1))), a, b)

    split(g, 1, n)
    return out


def ode_position_and(s: ProofSession, g: int) -> int:
    for i, f in enumerate(s.sequent(g).succ):
        if isinstance(f, And) and isinstance(f.left, Box):
            return i + 1
    raise TacticFailed("no [ode]A & [ode]B in the succedent")


def prove_init(s: ProofSession, g: int, n: int) -> None:
    """The initial state satisfies every link's invariant (one question per link)."""
    for k, h in link_goals(s, g, n, box=False):
        h = focus(s, h, {k - 1, k})
        if n == 1:
            close_by_arithmetic(s, h, "Init: the initial state satisfies the loop invariant")
        else:
            close_by_arithmetic(s, h, f"Init › link {k}: the initial state satisfies "
                                      f"link {k}'s invariant")


def prove_post(s: ProofSession, g: int, n: int) -> None:
    """Safety from the invariant: each link's band as in the intermediate model, then the pairs
    that are not neighbours by the ordering y0 > y1 > ... > yN."""
    g = flatten(s, g)
    if n == 1:
        minimum, maximum = split_goal(s, g)
        s.relabel(minimum, "Post: ly-fy1 >= minfd implies the minimum distance")
        s.relabel(maximum, "Post: |p-f| <= D implies the maximum distance (|l-f| <= minfd + |p-f|)")
        close_by_arithmetic(s, minimum)
        close_by_arithmetic(s, maximum)
        return
    # The intermediate model's Post, once for all links: a lemma about any two robots.
    g = lemma(s, g, BAND, "Post › every link: Jk implies link k's band (the intermediate "
                          "model's Post, as one lemma for all links)",
              using=["minfd>0", "maxfd>minfd"])
    band = formula(BAND)
    for k in range(1, n + 1):
        this, g = s.apply(g, "andR", 1)
        link = Link(k, n)
        this = _instantiate_and_use(
            s, this, band, [link.px, link.py, link.fx, link.fy],
            [formula(f"{link.py}-{link.fy}>=minfd"),
             formula(f"({link.px}-{link.fx})^2+({link.py}-minfd-{link.fy})^2<={D}^2")])
        _close_by_identity(s, this, formula(model.band(k)))
    prove_apart(s, g, n)


BAND = ("\\forall px \\forall py \\forall fx \\forall fy (py-fy>=minfd & "
        "(px-fx)^2+(py-minfd-fy)^2<=(maxfd-minfd)^2 -> "
        "minfd^2<=(px-fx)^2+(py-fy)^2 & (px-fx)^2+(py-fy)^2<=maxfd^2)")
ORDER = "\\forall ya \\forall yb \\forall yc (ya-yb>=minfd & yb-yc>=minfd -> ya-yc>=minfd)"
APART = ("\\forall ax \\forall ay \\forall bx \\forall by "
         "(ay-by>=minfd -> minfd^2<=(ax-bx)^2+(ay-by)^2)")


def prove_apart(s: ProofSession, g: int, n: int) -> None:
    """Robots i and j >= i+2 are at least minfd apart: y_i - y_j >= minfd.

    The invariant gives y(k-1) - yk >= minfd for every link, so along the chain
    y_i - y_j = (y_i - y(j-1)) + (y(j-1) - y_j) >= minfd + minfd.  Two lemmas, proved once:
    ORDER (a step of this transitivity) and APART (a vertical gap is a distance).  Each pair
    then takes only kernel steps — instantiating (∀L), →L, identity — and no solver call, so
    the N² pairs cost no arithmetic."""
    s.relabel(g, "Post › pairs that are not neighbours")
    g = _keep_only(s, g, lambda f: _is_gap(f) or f == formula("minfd>0"))
    g = lemma(s, g, ORDER, "Post › ordering: a gap of minfd twice is a gap of minfd",
              using=["minfd>0"])
    g = lemma(s, g, APART, "Post › a vertical gap of minfd means a distance of minfd",
              using=["minfd>0"])
    order, apart = formula(ORDER), formula(APART)
    pairs = [(i, j) for i in range(n + 1) for j in range(i + 2, n + 1)]
    for m, (i, j) in enumerate(pairs):
        gap = _gap(i, j - 1)
        # y_i - y_j >= minfd from y_i - y(j-1) >= minfd and y(j-1) - y_j >= minfd
        g = _instantiate_and_use(s, g, order, [y(i), y(j - 1), y(j)],
                                 [gap, _gap(j - 1, j)])
        if j - 1 > i + 1:                  # a derived gap, no longer needed: keep Γ small
            g = _hide_fact(s, g, gap)
        if m < len(pairs) - 1:
            this, g = s.apply(g, "andR", 1)
        else:
            this = g
        this = _instantiate_and_use(s, this, apart, [x(i), y(i), x(j), y(j)], [_gap(i, j)])
        _close_by_identity(s, this, _apart(i, j))


# Built as syntax, not parsed: there are N² of them.
MINFD = Var("minfd")


def _gap(i: int, j: int) -> Formula:
    """``y_i - y_j >= minfd``"""
    return Cmp(">=", Minus(Var(y(i)), Var(y(j))), MINFD)


def _apart(i: int, j: int) -> Formula:
    """``minfd^2 <= (x_i-x_j)^2 + (y_i-y_j)^2``, as ``model.apart`` writes it."""
    two = num(2)
    return Cmp("<=", Power(MINFD, two),
               Plus(Power(Minus(Var(x(i)), Var(x(j))), two),
                    Power(Minus(Var(y(i)), Var(y(j))), two)))


def _is_gap(f: Formula) -> bool:
    return (isinstance(f, Cmp) and f.op == ">=" and f.right == Var("minfd")
            and len(robots(f)) == 2)


def _keep_only(s: ProofSession, g: int, pred) -> int:
    seq = s.sequent(g)
    return keep_ante(s, g, [i for i, f in enumerate(seq.ante) if pred(f)])


def _hide_fact(s: ProofSession, g: int, f: Formula) -> int:
    (g,) = s.apply(g, "hide", -(s.sequent(g).ante.index(f) + 1))
    return g


def _close_by_identity(s: ProofSession, g: int, f: Formula) -> None:
    seq = s.sequent(g)
    s.apply(g, "close", -(seq.ante.index(f) + 1), seq.succ.index(f) + 1)


def _instantiate_and_use(s: ProofSession, g: int, lemma_f: Formula, variables: list[str],
                         premises: list[Formula]) -> int:
    """From a proved ``∀v (P1 & ... -> C)`` in the context: a copy (cut, closed by identity),
    instantiated (∀L), its premises closed by identity (→L, ∧R), leaving ``C`` as a fact."""
    show, g = s.apply(g, "cut", lemma_f)
    _close_by_identity(s, show, lemma_f)
    pos = -len(s.sequent(g).ante)
    for v in variables:
        (g,) = s.apply(g, "allL", pos, Var(v))
    need, g = s.apply(g, "implyL", pos)
    goals = [need]
    while len(goals) < len(premises):      # P1 & (P2 & ...), last in the succedent
        goals[-1:] = s.apply(goals[-1], "andR", len(s.sequent(goals[-1]).succ))
    for h, p in zip(goals, premises):
        _close_by_identity(s, h, p)
    return g


def prove_step(s: ProofSession, g: int, n: int) -> None:
    # 1. All control decisions at once: the leader picks la and r, follower k heads for the
    #    point minfd below robot k-1.
    g = run_controls(s, flatten(s, g))
    # 2. One goal per link: [ode](J1 & ... & JN) is [ode]J1 & ... & [ode]JN.
    for k, h in link_goals(s, g, n, box=True):
        prove_link(s, h, Link(k, n))


def run_controls(s: ProofSession, g: int) -> int:
    """``run_program`` for the chain's controller, with each assignment as an equation
    (``[:=]=``) straight away: every assigned variable (the velocities, t) occurs in the ODE, so
    substitution never applies, and trying it first walks the whole program — 2N times, for a
    program of size N.  The sequent that results is the one run_program gives."""
    while True:
        g = flatten(s, g)
        pos = ode_position_or_box(s, g)
        a = s.sequent(g).at(pos).program
        match a:
            case Compose():
                (g,) = s.apply(g, "composeb", pos)
            case Assign():
                (g,) = s.apply(g, "assignb_eq", pos)
            case AssignAny():
                (g,) = s.apply(g, "randomb", pos)
                (g,) = s.apply(g, "allR", pos)
            case Test():
                (g,) = s.apply(g, "testb", pos)
            case ODE():
                return g
            case _:
                return run_program(s, g)      # anything else: the general executor


def ode_position_or_box(s: ProofSession, g: int) -> int:
    for i, f in enumerate(s.sequent(g).succ):
        if isinstance(f, Box):
            return i + 1
    raise TacticFailed("no box in the succedent")


def prove_link(s: ProofSession, g: int, link: Link) -> None:
    """One link's step, as in proofs/intermediate.py (robot k-1 leads robot k)."""
    if link.k == 1:
        g = focus(s, g, link.keep)
    else:
        g = focus(s, g, {link.k - 2, link.k - 1, link.k})
        g = predecessor_lemma(s, g, link)
        g = focus(s, g, link.keep)
    g = tidy(s, g)
    g = remember_the_start(s, g, link)
    g = differential_ghost(s, g, "d1", "0", "-d0/T", "d0", "d1' = -d0/T: |f-P0| shrinks")
    g = differential_ghost(s, g, "d2", "0", link.speed, "0",
                           link.label("d2' = {lead}'s speed: {lead}'s path length"))
    cuts = [
        ("t>=0", "cut 2: time runs forward"),
        (f"{link.fy}+(T-t)*{link.fvy}<={link.py}-minfd",
         f"cut 3: the paper's cut {link.fy}+(T-t)*{link.fvy} <= {link.py}-minfd"),
        (f"{link.fx}-Lx=(Fx-Lx)*(1-t/T)", "cut 4x: f-P0 = (F-P0)*(1-t/T), x"),
        (f"{link.fy}-(Ly-minfd)=(Fy-(Ly-minfd))*(1-t/T)", "cut 4y: f-P0 = (F-P0)*(1-t/T), y"),
        ("d1=d0*(1-t/T)", "cut 5: d1 = d0*(1-t/T)"),
        ("d2>=0", "cut 6: d2 >= 0"),
        (f"d2<={D}/T*t", link.label("cut 7: d2 <= D*t/T ({lead}'s speed bound)")),
        (f"\\forall ex \\forall ey (ex^2+ey^2=1 -> ({link.px}-Lx)*ex+({link.py}-Ly)*ey<=d2)",
         link.label("cut 8: |l-L| <= d2, in every unit direction e")),
    ]
    if link.k == 1:
        # only the leader turns: its heading stays a unit vector
        cuts.insert(0, ("ldx^2+ldy^2=1", "cut 1: the leader's heading stays a unit vector"))
        for c, label in cuts:
            g = differential_cut(s, g, c, label)
    else:
        for c, label in cuts:
            g = link_cut(s, g, c, label, link.keep)
    g = flatten(s, differential_weaken(s, g))
    # after the ODE the leader's choices (la, r) play no part any more
    g = tidy(s, focus(s, g, link.keep), frozenset({"la", "r"}))
    if link.k > 1:
        g = keep_for_the_arithmetic(s, g, link)
    s.relabel(g, f"Step › after the ODE (dW)" if link.n == 1 else
              f"Step › link {link.k} › after the ODE (dW)")
    arithmetic_after_the_ode(s, g, link)


def keep_for_the_arithmetic(s: ProofSession, g: int, link: Link) -> int:
    """Weaken to the facts the arithmetic after the ODE uses (the lemmas name them in their
    ``using`` lists).  Each of those ~20 lemmas weakens to its own facts, so dropping the
    unused ones once makes each of those steps smaller.  (Link 1 keeps
    everything: its invariant also restates the constants and the leader's facts.)"""
    px, py, fx, fy, fvy = link.px, link.py, link.fx, link.fy, link.fvy
    needed = {formula(f) for f in [
        f"{fy}+(T-t)*{fvy}<={py}-minfd", f"{fvy}>=0", "t<=T", "T>0", "maxfd>minfd",
        "d1=d0*(1-t/T)", "d0>=0", link.d0, "d0<=maxfd-minfd", "d2>=0", f"d2<={D}/T*t",
        f"{fx}-Lx=(Fx-Lx)*(1-t/T)", f"{fy}-(Ly-minfd)=(Fy-(Ly-minfd))*(1-t/T)",
        f"\\forall ex \\forall ey (ex^2+ey^2=1 -> ({px}-Lx)*ex+({py}-Ly)*ey<=d2)"]}
    missing = needed - set(s.sequent(g).ante)
    if missing:                    # a cut that failed still adds its formula: this is a bug
        raise TacticFailed(f"after the ODE, facts are missing: {sorted(map(str, missing))}")
    return _keep_only(s, g, lambda f: f in needed)


def link_cut(s: ProofSession, g: int, c: str, label: str, keep: set[int]) -> int:
    """``dC`` with ``c`` proved by dI — after ``∀R`` for a cut ``∀e (A(e) → B(e))`` — and both
    dI obligations weakened to the link's robots (the shared domain also speaks about the
    leader).  Where dI does not apply, the ODE methods of ``auto`` are tried."""
    pos = ode_position(s, g)
    cut_goal, g = s.apply(g, "dC", pos, formula(c), labels=[label, ""], detail=c)
    h = cut_goal
    while isinstance(s.sequent(h).at(pos).body, Forall):      # [ode]∀e P  to  ∀e [ode]P
        (h,) = s.apply(h, "box_forall", pos)
        (h,) = s.apply(h, "allR", pos)
    if isinstance(s.sequent(h).at(pos).body, Imply):          # |e| = 1 is constant
        (h,) = s.apply(h, "box_implies_constant", pos)
    try:
        init, step = s.apply(h, "dI", pos, labels=["dI init", "dI step"], detail=c)
    except TacticFailed:
        _auto.prove_ode_invariant(s, h, pos)
        return g
    for premise in (init, step):
        s.qe(focus(s, flatten(s, premise), keep))
    return g


def predecessor_lemma(s: ProofSession, g: int, link: Link) -> int:
    """Robot k-1 satisfies the leader assumptions of the intermediate model, as constants:
    it never moves down (fvy >= 0), and its speed s = |(fvx, fvy)| is at most D/T.

    Both follow from link k-1's invariant and robot k-1's chase rule: its velocity is
    (p(k-2) - f(k-1))/T, and |p(k-2) - f(k-1)| <= D with y(k-2) - y(k-1) >= minfd."""
    j = link.k - 1
    pvx, pvy = model.vx(j), model.vy(j)
    eq_x, eq_y = _equation(s, g, pvx), _equation(s, g, pvy)
    pre = f"f{j} moves like a leader: "
    g = lemma(s, g, f"{pvy}>=0", pre + f"it never moves down ({pvy} >= 0)",
              using=[eq_y, f"{y(j - 1)}-{y(j)}>=minfd", "minfd>0", "T>0"])
    g = lemma(s, g, f"{pvx}^2+{pvy}^2<=({D}/T)^2", pre + "its speed^2 <= (D/T)^2",
              using=[eq_x, eq_y, f"({x(j - 1)}-{x(j)})^2+({y(j - 1)}-minfd-{y(j)})^2<={D}^2",
                     "T>0"])
    g = obtain(s, g, "s", f"s>=0 & s^2={pvx}^2+{pvy}^2", pre + "its speed s exists (a square root)",
               using=[])
    g = flatten(s, g)
    return lemma(s, g, f"s<={D}/T", pre + "s <= D/T, the leader's speed bound",
                 using=["s>=0", f"s^2={pvx}^2+{pvy}^2", f"{pvx}^2+{pvy}^2<=({D}/T)^2", "T>0",
                        "maxfd>minfd"])


def _equation(s: ProofSession, g: int, v: str) -> Formula:
    """The control decision ``v = e`` that run_program left in the context (whatever the
    model says: a wrong chase rule then shows up as a failing lemma of its link)."""
    for f in s.sequent(g).ante:
        if isinstance(f, Cmp) and f.op == "=" and f.left == Var(v):
            return f
    raise TacticFailed(f"no control decision for {v} in the context")


def remember_the_start(s: ProofSession, g: int, link: Link) -> int:
    """Discrete ghosts L = (Lx, Ly), F = (Fx, Fy) for the positions when the follower decides,
    its velocity restated about them (so it survives the ODE), and d0 = |F - P0| <= D."""
    for name, value in zip(["Lx", "Ly", "Fx", "Fy"], [link.px, link.py, link.fx, link.fy]):
        g = ghost(s, g, name, value, "position at the start of the interval")
    eq_x, eq_y = _equation(s, g, link.fvx), _equation(s, g, link.fvy)
    start = link.at_start()
    g = lemma(s, g, f"{link.fvx}=(Lx-Fx)/T", link.label("{follower}'s velocity points at P0 (x)"),
              using=[eq_x, "T>0", *start])
    g = lemma(s, g, f"{link.fvy}=(Ly-minfd-Fy)/T",
              link.label("{follower}'s velocity points at P0 (y)"), using=[eq_y, "T>0", *start])
    g = lemma(s, g, f"{link.fvy}>=0", link.label("{follower} never moves down (Ly-Fy >= minfd)"),
              using=[f"{link.fvy}=(Ly-minfd-Fy)/T", f"{link.py}-{link.fy}>=minfd", "T>0", *start])
    g = obtain(s, g, "d0", f"d0>=0 & {link.d0}", "d0 = |F-P0| exists (a square root)",
               using=[])
    g = flatten(s, g)
    return lemma(s, g, "d0<=maxfd-minfd", link.label("{follower} starts within D of P0"),
                 using=["d0>=0", link.d0,
                        f"({link.px}-{link.fx})^2+({link.py}-minfd-{link.fy})^2<={D}^2",
                        "maxfd>minfd", *start])


def arithmetic_after_the_ode(s: ProofSession, g: int, link: Link) -> None:
    """The real arithmetic of section 5.4, in small named lemmas."""
    px, py, fx, fy, fvy = link.px, link.py, link.fx, link.fy, link.fvy
    g = lemma(s, g, f"{py}-{fy}>=minfd",
              f"{py}-{fy} >= minfd (from cut 3, {fvy} >= 0, t <= T)",
              using=[f"{fy}+(T-t)*{fvy}<={py}-minfd", f"{fvy}>=0", "t<=T"])
    g = lemma(s, g, "d1>=0", "d1 >= 0", using=["d1=d0*(1-t/T)", "d0>=0", "t<=T", "T>0"])
    g = lemma(s, g, f"({fx}-Lx)^2+({fy}-(Ly-minfd))^2=d1^2", "|f-P0| = d1",
              using=[f"{fx}-Lx=(Fx-Lx)*(1-t/T)", f"{fy}-(Ly-minfd)=(Fy-(Ly-minfd))*(1-t/T)",
                     "d1=d0*(1-t/T)", link.d0, "T>0"])
    g = lemma(s, g, f"({px}-Lx)^2+({py}-Ly)^2<=d2^2", "|l-L| <= d2 (from cut 8)",
              using=[f"\\forall ex \\forall ey (ex^2+ey^2=1 -> ({px}-Lx)*ex+({py}-Ly)*ey<=d2)",
                     "d2>=0"])
    g = maximum_distance(s, g, link, f"d2<={D}/T*t")
    # the link's invariant again: every conjunct is now a fact in the context
    close_conjuncts(s, g, "invariant conjunct")


def maximum_distance(s: ProofSession, g: int, link: Link, d2_bound: str) -> int:
    """From |f - P0| = d1 and |l - L| <= d2 to |p - f| <= D (section 5.4's generalisation)."""
    px, py, fx, fy = link.px, link.py, link.fx, link.fy
    g = obtain(s, g, "d", f"d>=0 & d^2=({px}-{fx})^2+({py}-minfd-{fy})^2",
               "d = |p-f| exists (a square root)", using=[])
    g = flatten(s, g)
    for name, value in [("ux", f"{px}-Lx"), ("uy", f"{py}-Ly"), ("wx", f"Lx-{fx}"),
                        ("wy", f"Ly-minfd-{fy}")]:
        g = ghost(s, g, name, value, "a leg of the triangle p, P0, f")
    legs = [f"ux={px}-Lx", f"uy={py}-Ly", f"wx=Lx-{fx}", f"wy=Ly-minfd-{fy}"]
    g = lemma(s, g, "wx^2+wy^2=d1^2", "|w| = d1",
              using=[f"({fx}-Lx)^2+({fy}-(Ly-minfd))^2=d1^2", *legs])
    g = lemma(s, g, "ux^2+uy^2<=d2^2", "|u| <= d2",
              using=[f"({px}-Lx)^2+({py}-Ly)^2<=d2^2", *legs])
    g = lemma(s, g, "d^2=(wx+ux)^2+(wy+uy)^2", "d = |w+u|",
              using=[f"d^2=({px}-{fx})^2+({py}-minfd-{fy})^2", *legs])
    g = triangle_inequality(s, g, ("wx", "wy"), ("ux", "uy"), "d1", "d2", "d",
                            "d <= d1 + d2 (the branch the paper left open)")
    g = lemma(s, g, "d1+d2<=maxfd-minfd", "d1 + d2 <= maxfd - minfd",
              using=["d1=d0*(1-t/T)", d2_bound, "d0<=maxfd-minfd", "t<=T", "T>0"])
    return lemma(s, g, f"({px}-{fx})^2+({py}-minfd-{fy})^2<={D}^2", "|p-f| <= D, in squares",
                 using=[f"d^2=({px}-{fx})^2+({py}-minfd-{fy})^2", "d>=0", "d<=d1+d2",
                        "d1+d2<=maxfd-minfd"])
