"""The complete 2D model (section 7; docs/complete2d.md) and the 1D model without a leader
speed cap (models/open/complete1d_uncapped.kyx).

* complete1d_uncapped.kyx: both entries are false; the simulator's adversary finds a run that
  violates the follow band, certified by dl.sim.certify (exact rationals, exact polynomial
  ODE solutions; deterministic seed).
* complete2d.kyx: the lemma entries are proved by auto; the safety entry is FALSE: run (1) of
  issue 10 (A=B=T=maxLV=1, maxFV=5/2, minrL=1, minrF=1/2, minfd=1, maxfd=6, the follower
  brakes, the leader brakes on the tightest left arc) is a certified counterexample
  (dl.sim.certify: exact rational initial state and discrete steps, validated interval
  enclosure of the trigonometric ODE solution, Post false on the whole end enclosure).  The
  safety entry is not proved, and >= 8 mutants of the lemma entries are not proved, each
  failing at the obligation the mutation breaks.
* Random simulation of the pinned instance is reproducible with a seed (and, with this small
  budget, does not find the violation: random leaders rarely brake on the tightest arc from
  the formation state).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import mpmath
import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.sim.certify import certify_trace
from dl.sim.simulate import falsify, replay_trace, simulate
from dl.verify import verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
UNCAPPED = ROOT / "models" / "open" / "complete1d_uncapped.kyx"
MODEL = ROOT / "models" / "open" / "complete2d.kyx"
TIMEOUT = 10

SAFETY = "Complete 2D/Safety"
LEMMAS = [
    "Complete 2D/Headings stay unit vectors",
    "Complete 2D/Lemma: the heading turns by less than 90 degrees",
    "Complete 2D/Lemma: the leader stays ahead of the line through its observed position",
    "Complete 2D/Lemma: the leader moves at most maxLV*T in one interval",
    "Complete 2D/Lemma: the follower heading stays a unit vector",
    "Complete 2D/Lemma: the steering choice respects minrF",
]
TURN, AHEAD, MOVE, FUNIT, STEER, UNITS = LEMMAS[1], LEMMAS[2], LEMMAS[3], LEMMAS[4], \
    LEMMAS[5], LEMMAS[0]
DOT_CUT = "ldx*Ldx + ldy*Ldy >= 1 - t/T › dI step"

# (id, entry, old, new, substring of the first obligation that is not proved)
MUTANTS = [
    ("turn-radius-bound-halved", TURN, "minrL>=T*maxLV\n", "minrL>=T*maxLV/2\n", DOT_CUT),
    ("turn-leader-radius-halved", TURN, "(lr>=minrL | lr<=-minrL)",
     "(lr>=minrL/2 | lr<=-minrL/2)", DOT_CUT),
    ("turn-interval-2T", TURN, "& t<=T &", "& t<=2*T &", "dW"),
    ("turn-claims-cos-0.6", TURN, "(ldx*Ldx+ldy*Ldy>=0)", "(ldx*Ldx+ldy*Ldy>=3/5)", "dW"),
    ("ahead-heading-ode-sign", AHEAD, "ldy'=lv*ldx/lr", "ldy'=-lv*ldx/lr",
     "ldx^2 + ldy^2 = 1 › dI step"),
    ("ahead-no-radius-bound", AHEAD, "minrL>=T*maxLV\n", "minrL>=0\n", DOT_CUT),
    ("move-claims-half", MOVE, "((lx-Lx)^2+(ly-Ly)^2<=(maxLV*T)^2)",
     "((lx-Lx)^2+(ly-Ly)^2<=(maxLV*T/2)^2)", "dW"),
    ("move-no-speed-cap", MOVE, "& 0<=lv & lv<=maxLV & fv>=0}", "& 0<=lv & fv>=0}",
     "cut 3: \\forall ux \\forall uy"),
    ("follower-heading-ode-broken", FUNIT, "fdy'=fv*fdx*fk", "fdy'=fv*fk",
     "fdx^2 + fdy^2 = 1 › dI step"),
    ("loop-follower-heading-ode-broken", UNITS, "fdx'=-fv*fdy*fk", "fdx'=-fv*fdy*fk+fv",
     "fdx^2 + fdy^2 = 1 › dI step"),
    ("steer-clamp-doubled", STEER, "fk := 1/minrF;", "fk := 2/minrF;",
     "choice left"),           # the branch 2c*minrF > e2 (turn left at the clamp)
    ("steer-no-clamp", STEER, "if (e2>0) { fk := 2*c/e2; }", "if (e2>0) { fk := 4*c/e2; }",
     "choice right › choice right › choice left"),   # the unclamped branch
]


def _blocks(text: str) -> dict[str, str]:
    """Each entry's text (from its ArchiveEntry line to its End.\\nEnd.)."""
    out = {}
    for part in text.split("ArchiveEntry ")[1:]:
        name = part.split('"')[1]
        out[name] = "ArchiveEntry " + part[:part.index("End.\nEnd.") + len("End.\nEnd.")] + "\n"
    return out


@pytest.fixture(scope="module")
def blocks() -> dict[str, str]:
    return _blocks(MODEL.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def result():
    """The lemma entries only: auto proves them in seconds.  The safety entry (false) is
    explored by auto for minutes before it gives up: see test_safety_is_not_proved."""
    return verify_file(MODEL, entry_names=LEMMAS, timeout=TIMEOUT)


# ── 1D without a speed cap ──

@pytest.mark.parametrize("name", ["Complete 1D uncapped/Capped follower",
                                  "Complete 1D uncapped/Unbounded follower"])
def test_uncapped_1d_is_falsified_by_the_adversary(name):
    (entry,) = [e for e in parse_archive(UNCAPPED.read_text(encoding="utf-8"),
                                         str(UNCAPPED)).entries if e.name == name]
    trace = falsify(entry, runs=5, steps=30, seed=0, strategies=("adversarial",))
    assert trace is not None and trace.violation and trace.exact
    assert trace.meta["refined_replay"] is True
    end = {k: Fraction(v) for k, v in trace.end_state.items()}
    assert eval_formula(entry.expanded_problem().right.body, end) is False
    assert end["l"] - end["f"] > end["maxfd"]              # the leader got away
    assert end["lv"] > 1                                    # faster than maxLV = 1
    rep = replay_trace(entry, trace)
    assert rep.reproduced and rep.max_deviation == 0.0
    cert = certify_trace(entry, trace)
    assert cert.certified, cert.reason
    assert cert.exact            # polynomial ODE: solved exactly, every value a rational


# ── complete 2D: what is proved, what is not ──

def test_lemmas_are_proved(result):
    status = {e.name: e.status for e in result.entries}
    assert sorted(status) == sorted(LEMMAS)
    for name in LEMMAS:
        assert status[name] == "proved", (name, status[name])


# a long campaign (-m slow: auto explores the false entry for 4 CPU-minutes before it gives up),
# like the file's pinned statuses (models/open/ in test_statuses.py); the default run certifies
# that the entry is false (test_safety_is_refuted_by_a_certified_run)
@pytest.mark.slow
@shares_proof(MODEL)             # the same run as its pinned status
def test_safety_is_not_proved():
    (entry,) = [e for e in verified(MODEL, timeout=TIMEOUT).entries if e.name == SAFETY]
    assert entry.status != "proved"
    assert any(o.status != "proved" for o in entry.obligations)


@pytest.mark.parametrize("name,entry,old,new,label", MUTANTS, ids=[m[0] for m in MUTANTS])
def test_mutant_is_not_proved(tmp_path, blocks, name, entry, old, new, label):
    block = blocks[entry]
    assert block.count(old) == 1, f"mutation target {old!r} occurs {block.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(block.replace(old, new), encoding="utf-8")
    (res,) = verify_file(path, timeout=TIMEOUT).entries
    assert res.status in ("open", "refuted"), (res.status, res.message)
    failing = [o for o in res.obligations if o.status != "proved"]
    assert failing, res.message
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8


# ── complete 2D: simulation evidence on a fixed instance ──

PIN = "A=1 & B=1 & T=1 & maxLV=1 & maxFV=5/2 & minrL=1 & minrF=1/2 & minfd=1 & maxfd=6\n  & "


def _pinned_safety():
    text = MODEL.read_text(encoding="utf-8")
    old = "Problem\n  A>0 & B>0 & T>0 & maxLV>0 & minrL>0"
    assert text.index(old) < text.index('ArchiveEntry "Complete 2D/Headings')   # Safety first
    text = text.replace(old, "Problem\n  " + PIN + old[len("Problem\n  "):], 1)
    (entry,) = [e for e in parse_archive(text, str(MODEL)).entries if e.name == SAFETY]
    return entry


def test_safety_simulation_is_reproducible():
    entry = _pinned_safety()
    a = simulate(entry, runs=4, steps=6, seed=0, strategy="random")
    b = simulate(entry, runs=4, steps=6, seed=0, strategy="random")
    assert a.runs == b.runs == 4
    assert a.worst_margin == b.worst_margin
    assert a.counterexample is None and a.worst_margin > 0


# ── complete 2D: the safety entry is false (issue 10, run (1)) ──

RUN1_INIT = {
    "A": 1, "B": 1, "T": 1, "maxLV": 1, "maxFV": 2.5, "minrL": 1, "minrF": 0.5, "minfd": 1,
    "maxfd": 6,
    # leader at (0,0) heading (0,1) with lv = 1; follower at (0,-1), same heading, fv = 1
    "lx": 0, "ly": 0, "ldx": 0, "ldy": 1, "lv": 1, "la": 0, "lr": 1,
    "fx": 0, "fy": -1, "fdx": 0, "fdy": 1, "fv": 1, "fa": 0, "fk": 0, "d0": 1,
    "px": 0, "py": 0, "ex": 0, "ey": 0, "c": 0, "e2": 0, "s": 0, "t": 0,
}
RUN1_CHOICES = [
    {"kind": "loop", "continue": True},
    {"kind": "assign", "values": {"la": -1.0}},     # the leader brakes ...
    {"kind": "assign", "values": {"lr": 1.0}},      # ... on the tightest left arc
    # steering: the target P = (0,-1) is the follower itself (e2 = 0), so fk := 0
    {"kind": "choice", "branch": 1}, {"kind": "choice", "branch": 1},
    {"kind": "choice", "branch": 1},
    # speed: the accelerate test fails (s = 0), fv > 0: the follower brakes, fa := -B
    {"kind": "choice", "branch": 1}, {"kind": "choice", "branch": 0},
    {"kind": "ode", "duration": 1.0},
]


def test_safety_is_refuted_by_a_certified_run():
    """Run (1): a leader braking on an arc advances only by the chord.  At t = 1,
    |l-f|^2 = 9/4 - 2cos(1/2) + sin(1/2) ~ 0.974 < minfd^2 = 1."""
    from dl.sim.interval import Interval, holds
    from dl.sim.simulate import Trace, split_problem
    (entry,) = [e for e in parse_archive(MODEL.read_text(encoding="utf-8"),
                                         str(MODEL)).entries if e.name == SAFETY]
    problem = entry.expanded_problem()
    run = Trace(choices=[{"kind": "init", "state": {k: float(v) for k, v in RUN1_INIT.items()}},
                         *RUN1_CHOICES])
    # the first certain violation comes early: the distance drops below minfd at once
    early = certify_trace(problem, run)
    assert early.certified, early.reason
    assert 0 < early.time < Fraction(1, 100)
    # and the state of the issue, at t = 1 (the leader has just stopped), violates Post too
    cert = certify_trace(problem, run, at_end_only=True)
    assert cert.certified, cert.reason
    assert cert.time == 1 and cert.end["t"] == Interval(1) and cert.end["lv"].hi <= 0
    # the initial state is exactly the one of the issue, and satisfies Pre exactly
    sp = split_problem(problem)
    assert cert.initial_state == {k: Fraction(v) for k, v in RUN1_INIT.items()}
    assert eval_formula(sp.pre, cert.initial_state) is True
    # Post (minfd^2 <= |l-f|^2 <= maxfd^2) is false on the whole enclosure of the end state
    assert holds(sp.post, cert.end) is False
    e = cert.end
    d2 = (e["lx"] - e["fx"]).power(2) + (e["ly"] - e["fy"]).power(2)
    assert d2.hi < 1 and d2.width < Fraction(1, 10 ** 12)
    # |l-f|^2 = 9/4 - 2cos(1/2) + sin(1/2), enclosed
    mpmath.mp.dps = 40
    value = Fraction(str(mpmath.mpf(9) / 4 - 2 * mpmath.cos(0.5) + mpmath.sin(0.5)))
    assert d2.lo - Fraction(1, 10 ** 30) <= value <= d2.hi + Fraction(1, 10 ** 30)
    # the follower went straight and stopped at (0,-1/2)
    assert e["fx"] == Interval(0) and e["fy"] == Interval(Fraction(-1, 2))
