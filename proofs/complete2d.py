"""Proof of the complete 2D model (``models/complete2d.kyx``): a leader on arcs with speed
<= V and approach speed <= Vb, and a differential-drive follower steering its look-ahead point
h = f + eps*fd.  Read it next to docs/complete2d.md and proofs/complete2d_accel.py.

The argument:
  1. the inner loop makes h a double integrator: with |fd| = 1,
        h'  = (fv*fdx - eps*w*fdy, fv*fdy + eps*w*fdx)
        h'' = (ahx, ahy)                                  (cut 3, by dI: the feedback law)
     so on each axis h is exactly the follower of stepping stone A, with the acceleration
     bound Ah; the per-axis argument (Lo, Hi, the design lemma) is proofs/complete2d_accel.py's
     ``prove_axis``, reused word for word, with the leader's velocity box [-V,V] x [-Vb,V];
  2. the observation variables hx, hy, hvx, hvy (set by the controller) are the ghosts of h at
     the start of the interval; Lx, Ly those of the leader;
  3. Post: |f - h| = eps and  minfd+eps <= ly-hy  give  ly-fy >= minfd, so |l-f| >= minfd;
     |l-h| <= sqrt(Gx^2+Gy^2) <= maxfd-eps and the triangle inequality give |l-f| <= maxfd;
  4. the drive's limits: |h'|^2 = fv^2 + eps^2*w^2 <= 2V^2 (the velocity box, Vb <= V), so
        eps^2*w^2 <= 2V^2                       ->  |w| <= Wmax
        |fa| <= eps*w^2 + |ah.fd| <= 2V^2/eps + 2Ah           <= FA
        |alpha|*eps <= |ah.fd_perp| + |fv*w| <= 2Ah + V^2/eps  <= AW*eps
     (|ah.fd| <= |ah| <= sqrt(2)*Ah by Cauchy-Schwarz, and |fv*w| <= (fv^2+eps^2 w^2)/(2 eps)).
No step is admitted; no differential ghost is needed.

The argument is written once, for a :class:`Design`: the names of the model's text it reads
(the follower's variables, the point it tracks, the leader's approach bound, the y-window).
``DESIGN`` is models/complete2d.kyx; ``COROLLARY`` is models/complete2d_vb.kyx, the same model
with Vb replaced by V (proved by proofs/complete2d_vb.py through :func:`prove_with`); the
generated chain of 2D followers (proofs/chain2d.py) makes one design per link, and S2
(proofs/complete2d_heading.py) one for the point behind the leader's heading.
"""
from __future__ import annotations

from pathlib import Path

from dl.semantics import free_vars, substitute
from dl.syntax import Box, Cmp, Formula, ODE, Var, conj
from dl.tactics.core import ProofSession, TacticFailed
from dl.tactics.script import (
    close_conjuncts, differential_invariant, differential_weaken, flatten, formula, ghost,
    loop_invariant, obtain, run_program_branches, triangle_inequality,
)
from dl.verify import load_proof_module

# the per-axis argument is stepping stone A's
_A = load_proof_module(Path(__file__).with_name("complete2d_accel.py"))
Axis, prove_axis, _lemma = _A.Axis, _A.prove_axis, _A._lemma

FOLLOWER = ("fx", "fy", "fv", "fdx", "fdy", "w", "ahx", "ahy", "hx", "hy", "hvx", "hvy")
"""The follower's variables as models/complete2d.kyx names them (a design may rename them)."""


class Design:
    """What the argument reads of one model's text.

    ``vb``: the name of the leader's bound on its approach speed -ly' (``Vb``; ``V`` in the
    corollary, where the bound is no assumption).  ``names``: the follower's variables
    (``FOLLOWER`` renamed).  ``lead``: the position of the point the follower tracks, as
    written in the model's formulas; ``lead_obs``: the variables its controller reads for it
    when it decides (both ``lx, ly`` for a leader; an observation variable for a point that is
    not a state variable), and ``lead_start``: facts tying those to ``lead`` at the decision.
    ``vt``: the tracked point's top speed per axis (``V``; ``Vp`` for the point behind the
    leader's heading).  ``lead_velocity``: the facts from which the tracked point's velocity
    lies in the box ``[-vt,vt] x [-vb,vt]`` (cut 2), ``lead_why`` what they say (a label).  ``leader_facts``: what the loop invariant says about the
    leader (None: nothing, it is another link's).  ``heading``: cut 1 and the facts its
    derivative needs.  ``ylo``, ``window_y``, ``window_x``, ``radius``: the y-window
    ``[ylo, Gy]`` for h, the two design conditions, and the radius left for |p - h|.  ``robot``, ``lead_offset``: the
    position of the robot at the tracked point and the tracked point's offset from it (None:
    the robot is the point), for the band in Post.  ``chosen``: how the branch's accelerations
    appear — ``"substituted"`` (``ahx := Ah`` substituted into the ODE) or ``"variable"``
    (chosen by ``ahx := *; ?...``: a variable, with its value a fact)."""

    def __init__(self, vb: str = "Vb", names: dict[str, str] | None = None,
                 lead: tuple[str, str] = ("lx", "ly"), lead_obs: tuple[str, str] = ("lx", "ly"),
                 lead_start: tuple[str, ...] = (), lead_velocity: tuple[str, ...] | None = None,
                 leader_facts: str | None = "default", heading: tuple | None = None,
                 ylo: str = "(minfd+eps)", window_y: str | None = None,
                 radius: str = "maxfd-eps", radius_fact: str = "maxfd>eps",
                 robot: tuple[str, str] = ("lx", "ly"), lead_offset: tuple | None = None,
                 chosen: str = "substituted", parameters: frozenset[str] | None = None,
                 where: str = "Step", point: str = "l", robot_name: str = "l",
                 lead_name: str = "the leader", lead_why: str | None = None, vt: str = "V",
                 window_x: str | None = None):
        self.vb, self.vt = vb, vt
        self.names = n = {v: v for v in FOLLOWER} | dict(names or {})
        self.lead, self.lead_obs, self.robot = lead, lead_obs, robot
        self.lead_offset, self.chosen, self.where = lead_offset, chosen, where
        # in labels: the tracked point, the robot at it, what it is
        self.point, self.robot_name, self.lead_name = point, robot_name, lead_name
        self.lead_why = (("its speed is <= V" + ("" if vb == "V" else
                                                 f", its approach speed <= {vb}"))
                         if lead_velocity is None else lead_why
                         or "its velocity lies in the leader's box")
        self.radius, self.radius_fact, self.ylo = radius, radius_fact, ylo
        self.fmt = dict(n, px=lead[0], py=lead[1], ox=lead_obs[0], oy=lead_obs[1], vb=vb, vt=vt,
                        ylo=ylo, rx=robot[0], ry=robot[1])
        t = self.t
        approach = "" if vb == "V" else f" & lv*ldy>=-{vb}"
        self.leader_facts = (f"0<=lv & lv<=V{approach} & ldx^2+ldy^2=1"
                             if leader_facts == "default" else leader_facts)
        self.lead_velocity = list(lead_velocity if lead_velocity is not None else
                                  ["ldx^2+ldy^2=1", "0<=lv", "lv<=V"]
                                  + ([f"lv*ldy>=-{vb}"] if vb != "V" else []))
        self.unit = t("{fdx}^2+{fdy}^2=1")
        self.heading = heading or (
            t("t>=0 & ldx^2+ldy^2=1 & {fdx}^2+{fdy}^2=1"),
            "cut 1: time runs forward, both headings stay unit vectors",
            ["r>=minr | r<=-minr", "minr>0"], ["t=0", "ldx^2+ldy^2=1", self.unit])
        self.lead_start = [*lead_start]
        self.parameters = parameters if parameters is not None else (
            frozenset({"A", "B", "T", "minr", "V", "Ah", "eps", "FA", "AW", "Wmax", "Gx", "Gy",
                       "minfd", "maxfd"}) | ({vb} if vb != "V" else set()))
        self.drive = t("{fdx}^2+{fdy}^2=1 & {ahx}^2<=Ah^2 & {ahy}^2<=Ah^2")
        self.hx, self.hy = t("({fx}+eps*{fdx})"), t("({fy}+eps*{fdy})")
        self.hvx, self.hvy = t("({fv}*{fdx}-eps*{w}*{fdy})"), t("({fv}*{fdy}+eps*{w}*{fdx})")
        self.observed = [t("{hx}={fx}+eps*{fdx}"), t("{hy}={fy}+eps*{fdy}"),
                         t("{hvx}={fv}*{fdx}-eps*{w}*{fdy}"), t("{hvy}={fv}*{fdy}+eps*{w}*{fdx}")]
        self.Y = Axis(
            "y", lead[1], self.hy, self.hvy, "Ly", n["hy"], n["hvy"], f"-{vb}", vt, ylo, "Gy",
            window_y or f"2*Ah*(Gy-minfd-eps)>=({vt}+{vb}+2*Ah*T)^2",
            (t("-{vb}<={fv}*{fdy}+eps*{w}*{fdx}"), t("{fv}*{fdy}+eps*{w}*{fdx}<={vt}")),
            t("2*Ah*({py}-({fy}+eps*{fdy})-{ylo})>=({fv}*{fdy}+eps*{w}*{fdx}+{vb})^2"),
            t("2*Ah*(Gy-({py}-({fy}+eps*{fdy})))>=({vt}-({fv}*{fdy}+eps*{w}*{fdx}))^2"),
            t("2*Ah*({oy}-{hy}-{ylo}-({hvy}+{vb})*T-Ah*T^2/2)>=({hvy}+{vb}+Ah*T)^2"),
            t("{hvy}<{vt}"), t("{hvy}>-{vb}"), t("{py}-Ly>=-{vb}*t"), t("{py}-Ly<={vt}*t"),
            acc="Ah")
        self.X = Axis(
            "x", lead[0], self.hx, self.hvx, "Lx", n["hx"], n["hvx"], f"-{vt}", vt, "(-Gx)", "Gx",
            window_x or f"Ah*Gx>=({vt}+Ah*T)^2",
            (t("-{vt}<={fv}*{fdx}-eps*{w}*{fdy}"), t("{fv}*{fdx}-eps*{w}*{fdy}<={vt}")),
            t("2*Ah*({px}-({fx}+eps*{fdx})+Gx)>=({fv}*{fdx}-eps*{w}*{fdy}+{vt})^2"),
            t("2*Ah*(Gx-({px}-({fx}+eps*{fdx})))>=({vt}-({fv}*{fdx}-eps*{w}*{fdy}))^2"),
            t("2*Ah*({ox}-{hx}+Gx-({hvx}+{vt})*T-Ah*T^2/2)>=({hvx}+{vt}+Ah*T)^2"),
            t("{hvx}<{vt}"), t("{hvx}>-{vt}"), t("{px}-Lx>=-{vt}*t"), t("{px}-Lx<={vt}*t"),
            acc="Ah")
        self.axes = (self.Y, self.X)
        # the invariant's facts about h, restated about the observations (the ghosts of h)
        Y, X = self.Y, self.X
        self.about_ghosts = {
            Y.range[0]: t("-{vb}<={hvy}"), Y.range[1]: t("{hvy}<={vt}"),
            Y.lo_env: t("2*Ah*(Ly-{hy}-{ylo})>=({hvy}+{vb})^2"),
            Y.hi_env: t("2*Ah*(Gy-(Ly-{hy}))>=({vt}-{hvy})^2"),
            X.range[0]: t("-{vt}<={hvx}"), X.range[1]: t("{hvx}<={vt}"),
            X.lo_env: t("2*Ah*(Lx-{hx}+Gx)>=({hvx}+{vt})^2"),
            X.hi_env: t("2*Ah*(Gx-(Lx-{hx}))>=({vt}-{hvx})^2"),
        }

    def t(self, template: str) -> str:
        """A formula's text with this design's names."""
        return template.format(**self.fmt)

    def at_start(self, f: str) -> Formula:
        """A fact when the follower decides, about the ghosts Lx, Ly and the observations of h."""
        ox, oy = self.lead_obs
        return substitute(formula(self.about_ghosts.get(f, f)), {ox: Var("Lx"), oy: Var("Ly")})

    def invariant(self) -> str:
        """The loop invariant's part about this follower (and the leader, if it has one)."""
        parts = [self.leader_facts] if self.leader_facts else []
        return " & ".join([*parts, self.drive, self.Y.invariant(), self.X.invariant()])


DESIGN = Design()
COROLLARY = Design(vb="V")

# the names of models/complete2d.kyx's design, as before the argument took a design
PARAMETERS, LEADER, DRIVE = DESIGN.parameters, DESIGN.leader_facts, DESIGN.drive
HX, HY, HVX, HVY, OBSERVED = DESIGN.hx, DESIGN.hy, DESIGN.hvx, DESIGN.hvy, DESIGN.observed
Y, X, AXES, ABOUT_GHOSTS = DESIGN.Y, DESIGN.X, DESIGN.axes, DESIGN.about_ghosts
at_start = DESIGN.at_start


def invariant_of(s: ProofSession, g: int, d: Design = DESIGN) -> Formula:
    """The model's assumptions about the parameters, the leader's facts, the drive's (unit
    heading, |ah| in the box) and, per axis, h's velocity range and the envelopes Lo, Hi."""
    constants = [h for h in s.sequent(g).ante if free_vars(h) <= d.parameters]
    return conj([*constants, formula(d.invariant())])


def prove(s: ProofSession) -> None:
    prove_with(s, DESIGN)


def prove_with(s: ProofSession, d: Design, post=None) -> None:
    """The proof for design ``d``; ``post(s, goal, d)`` proves Post (default: the band)."""
    g = flatten(s, s.goals()[0])
    init, step, post_goal = loop_invariant(s, g, invariant_of(s, g, d))
    s.relabel(init, "Init")
    close_conjuncts(s, flatten(s, init), "Init")
    (post or prove_post)(s, post_goal, d)
    for h in run_program_branches(s, flatten(s, step)):
        prove_branch(s, h, d)


def prove_post(s: ProofSession, g: int, d: Design = DESIGN, label: str = "Post",
               where: str | None = None) -> None:
    """The band and the drive limits from the invariant: |r - f| >= minfd from the y-envelope
    Lo; |r - f| <= maxfd from the box, by the triangle inequality with the offsets of f from h
    (and of the tracked point from its robot r)."""
    g = flatten(s, g)
    s.relabel(g, where or label)
    t, Y, X, rn = d.t, d.Y, d.X, d.robot_name
    units = [d.unit, *([d.lead_offset[2]] if d.lead_offset else [])]
    g = _lemma(s, g, t("{ry}-{fy}>=minfd"),
               f"{label}: {d.point}y-hy >= {d.ylo.strip('()')} and |h-f| = eps",
               using=[Y.lo_env, *units, "Ah>0", "eps>0"])
    g = _lemma(s, g, t("minfd^2<=({rx}-{fx})^2+({ry}-{fy})^2"),
               f"{label}: the minimum distance (|{rn}-f| >= {rn}y-fy >= minfd)",
               using=[t("{ry}-{fy}>=minfd"), "minfd>0"])
    # |p - h| <= radius: the box [-Gx,Gx] x [ylo,Gy] fits in the disc
    box = [t("{py}-({fy}+eps*{fdy})<=Gy"), t("{py}-({fy}+eps*{fdy})>={ylo}"),
           t("{px}-({fx}+eps*{fdx})<=Gx"), t("{px}-({fx}+eps*{fdx})>=-Gx")]
    for fact, env, what in zip(box, [Y.hi_env, Y.lo_env, X.hi_env, X.lo_env],
                               ["Hi (y)", "Lo (y)", "Hi (x)", "Lo (x)"]):
        g = _lemma(s, g, fact, f"{label}: {what}", using=[env, "Ah>0"])
    off = d.lead_offset
    wx, wy = t("eps*{fdx}"), t("eps*{fdy}")
    if off:                      # r - f = (p - h) + (h - f) - (p - r)
        wx, wy = f"{wx}-{off[0]}", f"{wy}-{off[1]}"
    for name, value in [("ux", t("{px}-({fx}+eps*{fdx})")), ("uy", t("{py}-({fy}+eps*{fdy})")),
                        ("wx", wx), ("wy", wy)]:
        g = ghost(s, g, name, value, f"the legs {d.point}-h and h-f")
    legs = [t("ux={px}-({fx}+eps*{fdx})"), t("uy={py}-({fy}+eps*{fdy})"), f"wx={wx}", f"wy={wy}"]
    g = ghost(s, g, "m", d.radius, f"the radius left for |{d.point}-h|")
    g = _lemma(s, g, "ux^2+uy^2<=m^2", f"{label}: |{d.point}-h| <= {d.radius}",
               using=[*legs, f"m={d.radius}", *box, "minfd>0", "eps>0",
                      f"Gx^2+Gy^2<=({d.radius})^2"])
    if off:
        g = ghost(s, g, "e", "2*eps", "the bound on the two offsets")
        g = _lemma(s, g, "wx^2+wy^2<=e^2", f"{label}: |(h-f) - ({d.point}-{rn})| <= 2*eps",
                   using=[*legs[2:], "e=2*eps", *units, "eps>0"])
        g = _lemma(s, g, "e>=0", f"{label}: e >= 0", using=["e=2*eps", "eps>0"])
        dw = "e"
    else:
        g = _lemma(s, g, "wx^2+wy^2=eps^2", f"{label}: |h-f| = eps", using=[*legs[2:], d.unit])
        g = _lemma(s, g, "eps>=0", f"{label}: eps > 0", using=["eps>0"])
        dw = "eps"
    dist = t("({rx}-{fx})^2+({ry}-{fy})^2")
    g = obtain(s, g, "d", f"d>=0 & d^2={dist}", f"d = |{rn}-f| exists", using=[])
    g = flatten(s, g)
    g = _lemma(s, g, "d^2=(ux+wx)^2+(uy+wy)^2",
               f"{label}: {rn}-f = ({d.point}-h) + (h-f)" + (f" - ({d.point}-{rn})" if off else ""),
               using=[*legs, f"d^2={dist}"])
    g = _lemma(s, g, "m>=0", f"{label}: {d.radius_fact.replace('>', ' > ')}",
               using=[f"m={d.radius}", d.radius_fact])
    g = triangle_inequality(s, g, ("ux", "uy"), ("wx", "wy"), "m", dw, "d",
                            f"{label}: |{rn}-f| <= |{d.point}-h| + |h-f"
                            + (f" - ({d.point}-{rn})|" if off else "|"))
    g = _lemma(s, g, f"{dist}<=maxfd^2", f"{label}: the maximum distance",
               using=[f"d<=m+{dw}", f"m={d.radius}", "d>=0", f"d^2={dist}", "e=2*eps", "eps>0"])
    g = drive_limits(s, g, d)
    close_conjuncts(s, g, label)


def drive_limits(s: ProofSession, g: int, d: Design = DESIGN) -> int:
    """|w| <= Wmax, |fa| <= FA, |alpha| <= AW from |h'|^2 <= 2V^2 (item 4 of the module doc)."""
    t, vb, V = d.t, d.vb, d.vt
    unit = d.unit
    bound = [f"0<={vb}", f"{vb}<={V}"] if vb != V else []
    box = [*d.Y.range, *d.X.range, *bound, f"{V}>0"]
    g = ghost(s, g, "px", t("{fv}*{fdx}-eps*{w}*{fdy}"), "h' (x)")
    g = ghost(s, g, "py", t("{fv}*{fdy}+eps*{w}*{fdx}"), "h' (y)")
    hv = [t("px={fv}*{fdx}-eps*{w}*{fdy}"), t("py={fv}*{fdy}+eps*{w}*{fdx}")]
    g = _lemma(s, g, f"-{V}<=px & px<={V} & -{vb}<=py & py<={V}",
               "drive: h' lies in the velocity box", using=[*hv, *box])
    g = flatten(s, g)
    g = _lemma(s, g, f"px^2+py^2<=2*{V}^2",
               f"drive: |h'|^2 <= 2{V}^2" + (f" ({vb} <= {V})" if vb != V else ""),
               using=[f"-{V}<=px", f"px<={V}", f"-{vb}<=py", f"py<={V}", *bound, f"{V}>0"])
    g = _lemma(s, g, t("px^2+py^2=({fv}^2+eps^2*{w}^2)*({fdx}^2+{fdy}^2)"),
               "drive: |h'|^2 = (fv^2 + eps^2 w^2)*|fd|^2", using=hv)
    g = _lemma(s, g, t("{fv}^2+eps^2*{w}^2<=2*{vt}^2"), f"drive: fv^2 + eps^2 w^2 <= 2{V}^2",
               using=[f"px^2+py^2<=2*{V}^2",
                      t("px^2+py^2=({fv}^2+eps^2*{w}^2)*({fdx}^2+{fdy}^2)"), unit])
    speed = t("{fv}^2+eps^2*{w}^2<=2*{vt}^2")
    g = _lemma(s, g, t("{w}^2<=Wmax^2"), "drive: |w| <= Wmax",
               using=[speed, f"(eps*Wmax)^2>=2*{V}^2", "eps>0", "Wmax>0"])
    along, across = t("{ahx}*{fdx}+{ahy}*{fdy}"), t("{ahy}*{fdx}-{ahx}*{fdy}")
    g = _lemma(s, g, f"({along})^2<=2*Ah^2 & ({across})^2<=2*Ah^2",
               "drive: |ah.fd|, |ah.fd_perp| <= |ah| <= sqrt(2)*Ah (Cauchy-Schwarz)",
               using=[unit, t("{ahx}^2<=Ah^2"), t("{ahy}^2<=Ah^2")])
    g = flatten(s, g)
    g = _lemma(s, g, f"({along})^2<=(2*Ah)^2 & ({across})^2<=(2*Ah)^2",
               "drive: ... <= 2Ah", using=[f"({along})^2<=2*Ah^2", f"({across})^2<=2*Ah^2", "Ah>0"])
    g = flatten(s, g)
    g = _lemma(s, g, f"-2*Ah<={along} & {along}<=2*Ah", "drive: |ah.fd| <= 2Ah",
               using=[f"({along})^2<=(2*Ah)^2", "Ah>0"])
    g = _lemma(s, g, f"-2*Ah<={across} & {across}<=2*Ah",
               "drive: |ah.fd_perp| <= 2Ah", using=[f"({across})^2<=(2*Ah)^2", "Ah>0"])
    g = flatten(s, g)
    g = _lemma(s, g, t("eps*{w}^2<=2*{vt}^2/eps"), f"drive: eps*w^2 <= 2{V}^2/eps",
               using=[speed, "eps>0"])
    g = _lemma(s, g, t("(eps*{w}^2+{ahx}*{fdx}+{ahy}*{fdy})^2<=FA^2"), "drive: |fa| <= FA",
               using=[t("eps*{w}^2<=2*{vt}^2/eps"), f"-2*Ah<={along}", f"{along}<=2*Ah",
                      f"FA*eps>=2*{V}^2+2*Ah*eps", "eps>0", "Ah>0"])
    g = _lemma(s, g, t("2*eps*{fv}*{w}<=2*{vt}^2 & -2*eps*{fv}*{w}<=2*{vt}^2"),
               f"drive: |fv*w| <= {V}^2/eps (2|ab| <= a^2+b^2)", using=[speed, "eps>0"])
    g = flatten(s, g)
    return _lemma(s, g, t("({ahy}*{fdx}-{ahx}*{fdy}-{fv}*{w})^2<=(AW*eps)^2"),
                  "drive: |alpha| <= AW",
                  using=[t("2*eps*{fv}*{w}<=2*{vt}^2"), t("-2*eps*{fv}*{w}<=2*{vt}^2"),
                         f"-2*Ah<={across}", f"{across}<=2*Ah", f"AW*eps^2>={V}^2+2*Ah*eps",
                         "eps>0", "Ah>0"])


def _ode(s: ProofSession, g: int) -> ODE:
    for f in s.sequent(g).succ:
        if isinstance(f, Box) and isinstance(f.program, ODE):
            return f.program
    raise TacticFailed("no ODE")


def accelerations(ode: ODE, d: Design = DESIGN) -> dict[str, str]:
    """(ahx, ahy) as the branch chose them, read off fv' = eps*w^2 + ahx*fdx + ahy*fdy."""
    rhs = ode.rhs(d.names["fv"])
    try:
        return {"x": str(rhs.left.right.left), "y": str(rhs.right.left)}
    except AttributeError:
        raise TacticFailed(f"fv' is not eps*w^2 + ahx*fdx + ahy*fdy: {rhs}") from None


def chosen(s: ProofSession, g: int, d: Design) -> tuple[dict[str, str], dict[str, tuple]]:
    """The branch's accelerations, and the facts that fix them when they are variables."""
    if d.chosen == "substituted":
        return accelerations(_ode(s, g), d), {"x": (), "y": ()}
    names = {"x": d.names["ahx"], "y": d.names["ahy"]}
    about = {ax: tuple(f for f in s.sequent(g).ante if isinstance(f, Cmp) and f.op == "="
                       and f.left == Var(v)) for ax, v in names.items()}
    return names, about


def prove_branch(s: ProofSession, g: int, d: Design = DESIGN) -> None:
    branches = {ax.name: _A.branch_of(s, g, ax) for ax in d.axes}
    where = f"{d.where} › y {branches['y']}, x {branches['x']}"
    s.relabel(g, where)
    accel, about = chosen(s, g, d)
    ox, oy = d.lead_obs

    # 1. ghosts: the tracked point's position when the follower decides (h's are the
    #    observations)
    g = ghost(s, g, "Lx", ox, "the tracked point's position when the follower decides")
    g = ghost(s, g, "Ly", oy, "the tracked point's position when the follower decides")
    lead_start = [f"Lx={ox}", f"Ly={oy}", *d.lead_start]
    facts = [f for ax in d.axes for f in (*ax.range, ax.lo_env, ax.hi_env)]
    own = {Var(d.names["hvx"]).name, Var(d.names["hvy"]).name}
    observed = set(map(formula, d.observed))
    tests = [f for f in s.sequent(g).ante if free_vars(f) & own and f not in observed
             and f not in {x for v in about.values() for x in v}]
    g = _lemma(s, g, conj([d.at_start(f) for f in facts]),
               "the invariant about h, about the observations",
               [*facts, *d.observed, *lead_start])
    g = _lemma(s, g, conj([substitute(f, {ox: Var("Lx"), oy: Var("Ly")}) for f in tests]),
               "the controller's tests, about the ghosts", [*tests, f"Lx={ox}", f"Ly={oy}"])
    g = flatten(s, g)

    # 2. differential cuts
    start = ["t=0", *lead_start, *d.observed]
    cut1, label1, using1, init1 = d.heading
    g = differential_invariant(s, g, cut1, label1, using=using1, init_using=init1)
    g = differential_invariant(s, g, " & ".join(f"{ax.leader_lo} & {ax.leader_hi}" for ax in d.axes),
                               f"cut 2: {d.lead_name}'s displacement lies in [-{d.vb}*t,{d.vt}*t] "
                               f"(y) and [-{d.vt}*t,{d.vt}*t] (x): {d.lead_why}",
                               using=d.lead_velocity, init_using=start)
    vel = {ax.name: f"{ax.v}={ax.W0}+({accel[ax.name]})*t" for ax in d.axes}
    pos = {ax.name: f"{ax.q}={ax.Q0}+{ax.W0}*t+({accel[ax.name]})/2*t^2" for ax in d.axes}
    g = differential_invariant(s, g, " & ".join(vel.values()),
                               "cut 3: h'' = (ahx,ahy): the inner loop linearises the drive",
                               using=[d.unit, "eps>0"], init_using=start)
    g = differential_invariant(s, g, " & ".join(pos.values()), "cut 4: h's position",
                               using=list(vel.values()), init_using=start)

    # 3. after the ODE
    g = flatten(s, differential_weaken(s, g))
    s.relabel(g, where)
    for ax in d.axes:
        g = prove_axis(s, g, ax, branches[ax.name], accel[ax.name],
                       f"{ax.name} {branches[ax.name]}", start=d.at_start,
                       about_a=about[ax.name])
    close_conjuncts(s, g, "invariant conjunct")
