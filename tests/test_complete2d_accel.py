"""Stepping stone A towards the complete 2D model (docs/complete2d.md):
models/complete2d_accel.kyx — the intermediate leader of section 5 and a holonomic follower with
continuous velocity (per-axis acceleration <= FA), proved by proofs/complete2d_accel.py.

* the model is proved, every obligation through the kernel;
* it is not vacuous: a concrete state satisfies the initial condition (exactly, in rationals)
  and simulated runs of the pinned instance let the ODE run for positive time, the follower
  moving after the leader, without leaving the band;
* mutants by exact textual replacement: none is proved, and each fails at the obligation the
  change breaks (a substring of the first obligation that is not proved);
* the claim about the leader is what it says: without the bound on the leader's acceleration
  the proof still goes through (it uses only lv in [0,V] and ldy >= 0).

Which mutants are really unsafe (the mutated statement is false) and why:
  leader-moves-down       the leader may drive towards the follower (ldy < 0) while the
                          follower, at minfd below it, stands: the gap closes.
  leader-speed-doubled    the leader drives up at 2V, a follower at its limit V falls behind
                          and ly-fy exceeds Gy and then maxfd.
  follower-accel-doubled  the accelerate test is tight and the follower accelerates at 2FA:
                          braking at FA afterwards it cannot stop before the gap is minfd.
  follower-brake-halved   Lo is tight (fvy = V, 2FA*(g-minfd) = V^2) behind a standing
                          leader; braking at FA/2 the follower passes ly-minfd.
  test-no-look-ahead      the test checks Lo now instead of after a whole step: with Lo
                          tight the follower accelerates and cannot stop in time.
  step-longer-than-T      the test looks one step T ahead, the follower may accelerate 2T.
  box-outside-band        Gx^2+Gy^2 <= maxfd^2 replaced by Gy <= maxfd: a state in the corner
                          of the box (lx-fx = Gx, ly-fy = Gy, fvx = fvy = V) satisfies the
                          initial condition and is already farther than maxfd.
  init-lo-dropped         fvy = V and ly-fy just above minfd behind a standing leader.
Mutants that break the argument but are not claimed unsafe (the sufficient window condition is
not claimed necessary): window-y-halved, window-x-dropped.
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.sim.simulate import simulate
from dl.syntax import Imply
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete2d_accel.kyx"
PROOF = ROOT / "proofs" / "complete2d_accel.py"
TIMEOUT = 10
DOMAIN = "t<=T & 0<=lv & lv<=V & ldy>=0 & -V<=fvx"

MUTANTS = [
    ("leader-moves-down", DOMAIN, "t<=T & 0<=lv & lv<=V & -V<=fvx",
     "cut 2: the leader's displacement"),
    ("leader-speed-doubled", DOMAIN, "t<=T & 0<=lv & lv<=2*V & ldy>=0 & -V<=fvx",
     "cut 2: the leader's displacement"),
    ("follower-accel-doubled", "fay := FA;", "fay := 2*FA;",
     "y accelerate › Lo falls at most"),
    ("follower-brake-halved", "fay := -FA;", "fay := -FA/2;",
     "y brake › Lo at the end: braking at the bound keeps Lo"),
    # the mutated test is not the one the argument knows: where it holds, the branch is argued
    # as "the test failed", and the design lemma (which needs that) stays open
    ("test-no-look-ahead", "if (2*FA*(ly-fy-minfd-fvy*T-FA*T^2/2)>=(fvy+FA*T)^2) {",
     "if (2*FA*(ly-fy-minfd)>=fvy^2) {", "y hold at vmin › the design lemma"),
    ("step-longer-than-T", DOMAIN, "t<=2*T & 0<=lv & lv<=V & ldy>=0 & -V<=fvx",
     "accelerate › Lo at the end: the accelerate test"),
    ("box-outside-band", "& Gx^2+Gy^2<=maxfd^2\n", "& Gy<=maxfd\n",
     "Post: the maximum distance"),
    ("init-lo-dropped", "& 0<=fvy & fvy<=V & 2*FA*(ly-fy-minfd)>=fvy^2 &",
     "& 0<=fvy & fvy<=V &", "Init 2*FA*(ly - fy - minfd) >= fvy^2"),
    ("window-y-halved", "& 2*FA*(Gy-minfd)>=(V+2*FA*T)^2 &", "& 4*FA*(Gy-minfd)>=(V+2*FA*T)^2 &",
     ("y brake › the design lemma", "y hold at vmin › the design lemma")),
    ("window-x-dropped", " & FA*Gx>=(V+FA*T)^2 &", " & Gx>0 &", "x brake › the design lemma"),
]


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOF)


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


def _verify(path: Path, proof_module):
    (entry,) = verify_file(path, proof_module=proof_module, timeout=TIMEOUT).entries
    return entry


# the proof is computed once and shared with its pinned status (test_statuses.py)
@shares_proof(MODEL)
def test_model_is_proved():
    (entry,) = verified(MODEL, PROOF, timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)
    assert len(entry.obligations) >= 250


# the instance used below: T = V = FA = 1, minfd = 1, the windows as small as the conditions
# allow (2*(Gy-1) = 9, Gx = 4) and maxfd = 7 (49 >= 16 + 121/4)
PIN = {"A": 1, "B": 1, "T": 1, "minr": 1, "V": 1, "FA": 1, "minfd": 1, "Gx": 4,
       "Gy": Fraction(11, 2), "maxfd": 7}


START = {"lx": 0, "ly": 3, "lv": 1, "ldx": 0, "ldy": 1, "fx": 0, "fy": 0, "fvx": 0, "fvy": 1}


def test_initial_condition_is_satisfiable(source):
    """Not vacuous: the leader 3 above the follower, driving up at 1, the follower at 1 too."""
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    state = dict(PIN, **START)
    env = {k: Fraction(v) for k, v in state.items()}
    assert eval_formula(problem.left, env) is True


def _pinned(source: str, replacements: dict[str, str] | None = None, state: dict | None = None):
    pin = " & ".join(f"{k}={v}" for k, v in {**PIN, **(state or {})}.items())
    old = "Problem\n  A>0"
    assert source.count(old) == 1
    text = source.replace(old, f"Problem\n  {pin}\n  & A>0")
    for a, b in (replacements or {}).items():
        assert text.count(a) == 1, a
        text = text.replace(a, b)
    return parse_archive(text, str(MODEL)).entries[0]


def test_random_runs_follow_the_leader_in_the_band(source):
    """Simulated runs of the pinned instance: the ODE runs for positive time, the follower
    moves, and no run leaves the band."""
    result = simulate(_pinned(source), runs=3, steps=12, seed=0, strategy="random")
    assert result.runs == 3 and result.counterexample is None
    assert result.worst_margin >= 0
    moving = [tr for tr in result.samples
              if tr.duration > 1 and abs(tr.end_state["fy"] - tr.points[0].state["fy"]) > 0.5]
    assert moving, [(tr.duration, tr.end_state) for tr in result.samples]


def test_the_adversary_finds_no_violation(source):
    """The adversarial strategy (it picks the choices and stopping times with the smallest
    margin of Post, one iteration ahead) stays in the band."""
    result = simulate(_pinned(source), runs=2, steps=8, seed=0, strategy="adversarial")
    assert result.runs == 2 and result.counterexample is None
    assert result.worst_margin >= 0


def test_follower_keeps_up_with_a_cruising_leader(source):
    """Behind a leader cruising straight up at V the follower's y-velocity reaches V and the
    gap stays in [minfd, Gy]: it follows, it does not just keep still."""
    cruise = {"la := *; ?-B<=la & la<=A;": "la := 0;",
              "r := *; ?r>=minr | r<=-minr;": "r := 1000;"}
    entry = _pinned(source, cruise, START)
    result = simulate(entry, runs=1, steps=25, seed=1, strategy="random")
    (trace,) = result.samples
    assert result.counterexample is None
    start, end = trace.points[0].state, trace.end_state
    assert trace.duration > 5
    assert end["fy"] - start["fy"] > 0.5 * (end["ly"] - start["ly"]) > 0
    for p in trace.points:
        assert 1 - 1e-9 <= p.state["ly"] - p.state["fy"] <= 5.5 + 1e-9


@pytest.mark.slow
def test_the_leader_acceleration_bound_is_not_used(tmp_path, proof_module, source):
    """The theorem holds for every leader acceleration (only lv in [0,V] and ldy >= 0 are
    used): dropping the test on la still proves."""
    old = "la := *; ?-B<=la & la<=A;"
    assert source.count(old) == 1
    path = tmp_path / "any_la.kyx"
    path.write_text(source.replace(old, "la := *;"), encoding="utf-8")
    assert _verify(path, proof_module).status == "proved"


# every mutant re-runs the whole proof (about 8 CPU-seconds each): the suite keeps one, really
# unsafe; `pytest -m slow` runs them all
IN_SUITE = ('leader-moves-down',)


@pytest.mark.parametrize("name,old,new,label", [
    pytest.param(*m, id=m[0], marks=() if m[0] in IN_SUITE else pytest.mark.slow)
    for m in MUTANTS])
# on the model's worker: a mutant's obligations are mostly the model's, answered once
@shares_proof(MODEL)
def test_mutant_is_not_proved(tmp_path, proof_module, source, name, old, new, label):
    assert source.count(old) == 1, f"mutation target {old!r} occurs {source.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(source.replace(old, new), encoding="utf-8")
    entry = _verify(path, proof_module)
    assert entry.status == "open", (entry.status, entry.message)
    failing = [o for o in entry.obligations if o.status != "proved"]
    assert failing, entry.message
    labels = (label,) if isinstance(label, str) else label
    assert any(lab in failing[0].label for lab in labels), failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8
