"""The two variants of the intermediate model (docs/intermediate_variants.md).

(b) models/intermediate_two_triggers.kyx — the leader re-decides any number of times during
    the follower's interval: proved by proofs/intermediate_two_triggers.py.
(a) models/intermediate_turn_bound.kyx — no ldy>=0, turn bound minr >= maxfd-minfd, follower
    chasing L - minfd*H: the full model is UNSAFE (a concrete two-interval counterexample,
    checked in closed form and replayed through the simulator), its maximum-distance half is
    proved by proofs/intermediate_turn_bound.py.

Mutants are exact text replacements run through the real proof script; none may be proved and
each must fail at the obligation the mutation breaks (the label of the first obligation not
proved, or for a stopped script the fact it could not find).
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.parse import parse_archive
from dl.sim.simulate import Trace, replay_trace, simulate
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
TWO = ROOT / "models" / "intermediate_two_triggers.kyx"
TWO_PROOF = ROOT / "proofs" / "intermediate_two_triggers.py"
TURN = ROOT / "models" / "intermediate_turn_bound.kyx"
TURN_CHASE = ROOT / "models" / "open" / "intermediate_turn_bound_chase.kyx"   # unsafe
TURN_PROOF = ROOT / "proofs" / "intermediate_turn_bound.py"
FULL = "Follow the leader/Turn bound, chase behind the heading"
MAXONLY = "Follow the leader/Turn bound, maximum distance only"
MAX_SECTION = f'ArchiveEntry "{MAXONLY}"'
TIMEOUT = 2


def _mutate(text: str, old: str, new: str, section: str | None = None) -> str:
    assert old != new
    head, tail = ("", text) if section is None else (text[:text.index(section)],
                                                     text[text.index(section):])
    assert tail.count(old) == 1, f"mutation target {old!r} occurs {tail.count(old)} times"
    return head + tail.replace(old, new)


def _check(result, status, where):
    assert not result.error, result.error
    (entry,) = result.entries
    assert entry.status != "proved", "a mutant was proved"
    assert entry.status == status, (entry.status, entry.message)
    if status == "error":
        assert entry.message.startswith("the proof script stopped"), entry.message
        assert where in entry.message, entry.message
        assert all(o.status == "proved" for o in entry.obligations)
    else:
        failing = [o for o in entry.obligations if o.status != "proved"]
        assert failing and where in failing[0].label, (failing[0].label if failing else None)


# ───────────────────────── (b) separate time triggers ─────────────────────────

# The mutant campaigns below are long (2-5 CPU-seconds a mutant, each re-runs the proof): the
# mutants marked SLOW run with -m slow; the default run keeps, in each family, mutants of both
# kinds (an obligation that fails, a script that stops).  The two SLOW mutants of family (b) have
# twins in tests/test_mutants_intermediate.py (turn-radius-may-be-0, init-drops-ly-fy>=minfd)
# that stay in the default run.
SLOW = pytest.mark.slow

# the proved models are computed once and shared with their pinned statuses
# (test_statuses.py), with the default budget: TIMEOUT = 2 gives the same z3 resource limit
# (z3bridge.budget), only a shorter wall-clock safety cap
@shares_proof(TWO)
def test_two_triggers_is_proved():
    result = verified(TWO, TWO_PROOF)
    (entry,) = result.entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)


# (old, new, status, where).  Scenarios as in tests/test_mutants_intermediate.py.
TWO_MUTANTS = [
    # UNSAFE: leader twice as fast as the follower can make up (lv=2, D=1, runs away).
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=2*(maxfd-minfd)/T & ldy>=0}",
                 "open", "Inner step › cut 8", id="b-speed-bound-doubled"),
    # UNSAFE: the leader may turn back onto the follower (half circle of radius 1/2).
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=(maxfd-minfd)/T}",
                 "open", "Inner step › cut 3", id="b-domain-drops-ldy>=0"),
    # UNSAFE: chasing the leader itself; a still leader is reached at t=T.
    pytest.param("fvy := (ly-minfd-fy)/T", "fvy := (ly-fy)/T",
                 "error", "fvy = (ly - minfd - fy)/T is not in the context",
                 id="b-follower-chases-leader"),
    # UNSAFE: the follower's interval may last 2T, it overshoots P0 onto a still leader.
    pytest.param("& t<=T &", "& t<=2*T &",
                 "open", "Inner step › after the ODE (dW) › t <= T", id="b-trigger-bound-2T"),
    # UNSAFE: follower drifts sideways by 1 per unit time.
    pytest.param("fvx := (lx-fx)/T;", "fvx := (lx-fx)/T+1;",
                 "error", "fvx = (lx - fx)/T is not in the context", id="b-fvx-off-by-1"),
    # r = 0 allowed: the ODE divides by r (see test_mutants_intermediate.py).
    pytest.param("?r>=minr | r<=-minr", "?r>=0 | r<=0",
                 "open", "Inner step › cut 1", id="b-turn-radius-may-be-0", marks=SLOW),
    # UNSAFE at zero iterations (lx=fx=ly=fy=0).
    pytest.param("  & ly-fy>=minfd & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 "  & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 "open", "Init", id="b-init-drops-ly-fy>=minfd", marks=SLOW),
    # FALSE at zero iterations (follower maxfd-minfd.. maxfd behind).
    pytest.param("(lx-fx)^2+(ly-fy)^2<=maxfd^2)", "(lx-fx)^2+(ly-fy)^2<=(maxfd-minfd)^2)",
                 "open", "Post: |p-f| <= D implies the maximum distance", id="b-post-strengthened"),
    # UNSAFE: each leader decision restarts the follower's clock, so the follower's interval
    # is unbounded and it overshoots P0.  The follower's own reset `t := 0` becomes dead code
    # (t is written before it is read), so nothing is known about t when the leader's loop
    # starts: the inner loop invariant's t >= 0 fails at its Init.
    pytest.param("       la := *; ?-B<=la & la<=A;", "       t := 0; la := *; ?-B<=la & la<=A;",
                 "open", "Inner init (t = 0) › t >= 0", id="b-leader-resets-follower-clock"),
    # UNSAFE: the follower never resets its clock; with t=-1 initially its interval is 1+T.
    pytest.param("     t := 0;\n", "", "open", "Inner init (t = 0) › t >= 0",
                 id="b-follower-clock-never-reset"),
]


@pytest.mark.parametrize("old, new, status, where", TWO_MUTANTS)
def test_two_triggers_mutant_fails_where_broken(tmp_path, old, new, status, where):
    path = tmp_path / "mutant.kyx"
    path.write_text(_mutate(TWO.read_text(encoding="utf-8"), old, new), encoding="utf-8")
    _check(verify_file(path, None, load_proof_module(TWO_PROOF), timeout=TIMEOUT), status, where)


# ───────────────────────── (a) turn bound, chase behind the heading ─────────────────────────

@shares_proof(TURN)
def test_turn_bound_maximum_distance_is_proved():
    result = verified(TURN, TURN_PROOF)
    by_name = {e.name: e for e in result.entries}
    assert by_name[MAXONLY].status == "proved", by_name[MAXONLY].message


# the full model has no proof script: auto explores it for minutes before it gives up, so this
# is a long campaign (-m slow), like its pinned status (models/open/ in test_statuses.py);
# that it is really unsafe is certified (test_certify.py::test_turn_bound_chase_counterexample_
# is_certified).  TURN_PROOF has no script for this entry, so it is proved as without one: the
# run is shared with the pinned status.
@pytest.mark.slow
@shares_proof(TURN_CHASE)
def test_turn_bound_full_model_is_not_proved():
    from dl.verify import proof_for
    assert proof_for(load_proof_module(TURN_PROOF), parse_archive(
        TURN_CHASE.read_text(encoding="utf-8")).entries[0]) is None
    (full,) = verified(TURN_CHASE).entries
    assert full.name == FULL and full.status != "proved"


# The counterexample: T=1, minfd=10, maxfd=11 (D=1), minr=1 (= D: the turn bound holds),
# A=B=1.  Leader at (0,0), heading (0,1), lv=1; follower at P0 = (0,-10), exactly minfd
# behind.  In both intervals the leader keeps la=0, r=-1: it drives clockwise on the unit
# circle around (1,0), l(u) = (1-cos u, sin u), heading (sin u, cos u) (u = total time), and
# turns 1 rad (57 degrees) per interval.  Interval 1: the follower stays at (0,-10) (fv = 0).
# Interval 2: it heads for P1 = l(1) - 10*(sin 1, cos 1) and cuts the disc of radius 10
# around the leader: min |l-f| ~ 9.62 at s ~ 0.5.
def _counterexample_distance(s: float) -> float:
    lx, ly = 1 - math.cos(1 + s), math.sin(1 + s)
    p1x, p1y = 1 - math.cos(1) - 10 * math.sin(1), math.sin(1) - 10 * math.cos(1)
    fx, fy = s * p1x, -10 + s * (p1y + 10)
    return math.hypot(lx - fx, ly - fy)


def test_turn_bound_counterexample_in_closed_form():
    # the initial state satisfies the precondition: behind by exactly minfd, |P0 - f| = 0
    lx, ly, ldx, ldy, fx, fy, minfd = 0, 0, 0, 1, 0, -10, 10
    assert (lx - fx) * ldx + (ly - fy) * ldy >= minfd
    assert (lx - minfd * ldx - fx) ** 2 + (ly - minfd * ldy - fy) ** 2 <= 1
    # the closed form solves the leader's ODE: l' = lv*h, h' = lv*(-ldy, ldx)/r, lv=1, r=-1
    u, eps = 1.3, 1e-6
    l = lambda u: (1 - math.cos(u), math.sin(u))  # noqa: E731
    h = (math.sin(u), math.cos(u))
    assert abs((l(u + eps)[0] - l(u - eps)[0]) / (2 * eps) - h[0]) < 1e-6
    assert abs((l(u + eps)[1] - l(u - eps)[1]) / (2 * eps) - h[1]) < 1e-6
    lv, r = 1, -1
    assert abs(-lv * h[1] / r - math.cos(u)) < 1e-12     # ldx' = -lv*ldy/r = d/du sin u
    assert abs(lv * h[0] / r - -math.sin(u)) < 1e-12     # ldy' = lv*ldx/r = d/du cos u
    worst = min(_counterexample_distance(i / 1000) for i in range(1001))
    assert worst < 9.63 < minfd, worst
    # interval 1 itself is safe: the distance only drops below minfd in interval 2
    assert _counterexample_distance(0) >= minfd - 1e-9


def test_turn_bound_counterexample_replays_in_the_simulator():
    entry = next(e for e in parse_archive(TURN_CHASE.read_text(encoding="utf-8")).entries
                 if e.name == FULL)
    init = {"A": 1, "B": 1, "T": 1, "minr": 1, "minfd": 10, "maxfd": 11, "lx": 0, "ly": 0,
            "lv": 1, "ldx": 0, "ldy": 1, "la": 0, "r": -1, "fx": 0, "fy": -10, "fvx": 0,
            "fvy": 0, "t": 0}

    def interval(duration):
        return [{"kind": "loop", "continue": True}, {"kind": "assign", "values": {"la": 0}},
                {"kind": "assign", "values": {"r": -1}}, {"kind": "ode", "duration": duration}]

    trace = Trace(violation=True, exact=True,
                  choices=[{"kind": "init", "state": init}, *interval(1.0), *interval(0.5)],
                  meta={"seed": 0, "run": 0, "strategy": "adversarial", "steps": 10,
                        "horizon": 10.0, "max_step": 0.05, "rtol": 1e-9, "atol": 1e-12})
    replay = replay_trace(entry.expanded_problem(), trace, refine=2)
    assert replay.reproduced, replay.message
    end = replay.trace.end_state
    assert 0 < end["t"] < 1          # inside the second interval
    assert (end["lx"] - end["fx"]) ** 2 + (end["ly"] - end["fy"]) ** 2 < 100


# about 2 CPU-seconds a run: the default run keeps 3 adversarial runs, -m slow the campaign of 6
@pytest.mark.parametrize("runs", [pytest.param(3, id="3-runs"),
                                  pytest.param(6, id="6-runs", marks=SLOW)])
def test_turn_bound_maximum_distance_survives_the_adversary(runs):
    entry = next(e for e in parse_archive(TURN.read_text(encoding="utf-8")).entries
                 if e.name == MAXONLY)
    res = simulate(entry, runs=runs, steps=4, seed=1, strategy="adversarial")
    assert res.runs > 0 and not res.violation


# Mutants of the proved maximum-distance entry (the replacement is made inside that entry).
MAX_MUTANTS = [
    # UNSAFE: leader at 2D/T straight ahead, follower at best D/T behind.
    pytest.param("lv<=(maxfd-minfd)/T}", "lv<=2*(maxfd-minfd)/T}",
                 "open", "Step › cut 8", id="a-speed-bound-doubled"),
    # UNSAFE: chasing 3*minfd behind: a still leader ends up 3*minfd > maxfd away (minfd=1,
    # maxfd=2, follower at P0).
    pytest.param("fvx := (lx-minfd*ldx-fx)/T; fvy := (ly-minfd*ldy-fy)/T;",
                 "fvx := (lx-3*minfd*ldx-fx)/T; fvy := (ly-3*minfd*ldy-fy)/T;",
                 "error", "fvx = (lx - minfd*ldx - fx)/T is not in the context",
                 id="a-chase-3minfd-behind"),
    # UNSAFE: interval up to 2T, the follower overshoots P0 away from the leader.
    pytest.param("& t<=T &", "& t<=2*T &", "error", "t <= T is not in the context",
                 id="a-trigger-bound-2T"),
    # UNSAFE: clock never reset (t=-5 initially: the follower walks 6T along its line).
    pytest.param("     t := 0;\n", "", "open", "Step › cut 2", id="a-clock-never-reset", marks=SLOW),
    # UNSAFE at zero iterations: only "behind by minfd" is left, |l-f| may exceed maxfd.
    pytest.param("\n  & (lx-minfd*ldx-fx)^2+(ly-minfd*ldy-fy)^2<=(maxfd-minfd)^2\n", "\n",
                 "error", "is not in the context", id="a-init-drops-distance"),
    # FALSE at zero iterations.
    pytest.param("(lx-fx)^2+(ly-fy)^2<=maxfd^2)", "(lx-fx)^2+(ly-fy)^2<=(maxfd-minfd)^2)",
                 "open", "Post", id="a-post-strengthened", marks=SLOW),
    # UNSAFE: heading (ldx,ldy) not a unit vector: the leader's real speed lv*|h| is unbounded.
    pytest.param("& lv>=0 & ldx^2+ldy^2=1\n", "& lv>=0\n",
                 "error", "ldx^2 + ldy^2 = 1 is not in the context", id="a-heading-not-unit"),
    # UNSAFE: the follower moves at half the speed it needs and falls behind.
    pytest.param("fvx := (lx-minfd*ldx-fx)/T;", "fvx := (lx-minfd*ldx-fx)/(2*T);",
                 "error", "fvx = (lx - minfd*ldx - fx)/T is not in the context",
                 id="a-follower-half-speed"),
    # UNSAFE: lv may be negative without bound: the leader backs away arbitrarily fast.
    # (about 100 s in CI, the other mutants a few seconds: a long campaign, -m slow;
    # "Step › cut 8" is also where a-speed-bound-doubled fails, in the default run)
    pytest.param("& t<=T & lv>=0 & lv<=", "& t<=T & lv<=", "open", "Step › cut 8",
                 id="a-domain-drops-lv>=0", marks=pytest.mark.slow),
    # UNSAFE: the heading's ODE is wrong, (ldx,ldy) leaves the unit circle and grows.
    pytest.param("ldx'=-lv*ldy/r", "ldx'=-2*lv*ldy/r", "open", "Step › cut 1",
                 id="a-heading-ode-wrong", marks=SLOW),
]


@pytest.mark.parametrize("old, new, status, where", MAX_MUTANTS)
def test_turn_bound_max_mutant_fails_where_broken(tmp_path, old, new, status, where):
    path = tmp_path / "mutant.kyx"
    path.write_text(_mutate(TURN.read_text(encoding="utf-8"), old, new, MAX_SECTION),
                    encoding="utf-8")
    _check(verify_file(path, [MAXONLY], load_proof_module(TURN_PROOF), timeout=TIMEOUT),
           status, where)
