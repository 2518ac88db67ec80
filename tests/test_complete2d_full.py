"""The complete 2D model (section 7; docs/complete2d.md): models/complete2d.kyx, proved by
proofs/complete2d.py — a differential-drive follower steering its look-ahead point behind a
leader on arcs with speed <= V and approach speed <= Vb.

* the model is proved, every obligation through the kernel;
* not vacuous: a concrete state satisfies the initial condition exactly — the follower stopped
  and facing sideways, the trap of the refuted model — and simulated runs let the ODE run for
  positive time, the follower turning and driving after the leader inside the band;
* mutants by exact textual replacement: none is proved, each fails at the obligation its
  change breaks.

Which mutants are really unsafe and why:
  leader-approach-doubled  the leader may come back at 2Vb: with Lo tight the follower's
                           braking envelope against Vb is too short.
  y-accel-doubled          as follower-accel-doubled in stepping stone A, for h.
  box-ignores-eps          the box for h fits in the disc of radius maxfd but f is eps farther:
                           h in the corner and the follower facing away from the leader
                           satisfies the initial condition and is farther than maxfd.
  test-forgets-eps         the y test keeps h minfd (not minfd+eps) below the leader: a
                           follower facing down (fdy = -1) is then only minfd-eps below it.
Mutants that break the argument but are not claimed unsafe: the inner-loop mutants
(centripetal-term-halved, angular-feedback-sign: h'' is then no longer (ahx,ahy)), and the
drive-limit mutants (drive-accel-too-weak, angular-accel-too-weak, turn-rate-too-low), whose
bounds are sufficient, not claimed tight.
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
MODEL = ROOT / "models" / "complete2d.kyx"
PROOF = ROOT / "proofs" / "complete2d.py"
TIMEOUT = 10
DOMAIN = "t<=T & 0<=lv & lv<=V & lv*ldy>=-Vb\n"

MUTANTS = [
    ("leader-approach-doubled", DOMAIN, "t<=T & 0<=lv & lv<=V & lv*ldy>=-2*Vb\n",
     "cut 2: the leader's displacement"),
    ("y-accel-doubled", "ahy := Ah;", "ahy := 2*Ah;", "y accelerate › Lo falls at most"),
    ("box-ignores-eps", "& Gx^2+Gy^2<=(maxfd-eps)^2\n", "& Gx^2+Gy^2<=maxfd^2\n",
     "Post: |l-h| <= maxfd-eps"),
    # the mutated test is not the one the argument knows: where it holds, the branch is argued
    # as "the test failed", and the design lemma (which needs that) stays open
    ("test-forgets-eps", "if (2*Ah*(ly-hy-(minfd+eps)-", "if (2*Ah*(ly-hy-minfd-",
     "y hold at vmin › the design lemma"),
    ("centripetal-term-halved", "fv'=eps*w^2+ahx*fdx+ahy*fdy", "fv'=eps*w^2/2+ahx*fdx+ahy*fdy",
     "cut 3: h'' = (ahx,ahy)"),
    ("angular-feedback-sign", "w'=(ahy*fdx-ahx*fdy-fv*w)/eps", "w'=(ahy*fdx-ahx*fdy+fv*w)/eps",
     "cut 3: h'' = (ahx,ahy)"),
    ("drive-accel-too-weak", "& FA*eps>=2*V^2+2*Ah*eps", "& FA*eps>=V^2+2*Ah*eps",
     "drive: |fa| <= FA"),
    ("angular-accel-too-weak", "& AW*eps^2>=V^2+2*Ah*eps", "& AW*eps^2>=2*Ah*eps",
     "drive: |alpha| <= AW"),
    ("turn-rate-too-low", "& (eps*Wmax)^2>=2*V^2\n", "& (eps*Wmax)^2>=V^2\n",
     "drive: |w| <= Wmax"),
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
    assert len(entry.obligations) >= 300


# T = V = Ah = 1, Vb = 0 (the paper's ldy >= 0), eps = 1/2, minfd = 1; the windows as small as
# the conditions allow: 2*(Gy-3/2) = 9, Gx = 4; (maxfd-1/2)^2 = 225/4 >= 52; the drive:
# FA*eps >= 3, AW*eps^2 >= 2, (eps*Wmax)^2 = 9/4 >= 2
PIN = {"A": 1, "B": 1, "T": 1, "minr": 1, "V": 1, "Vb": 0, "Ah": 1, "eps": Fraction(1, 2),
       "FA": 6, "AW": 8, "Wmax": 3, "Gx": 4, "Gy": 6, "minfd": 1, "maxfd": 8}
# the leader 4 ahead driving up at 1; the follower stopped, facing sideways (the trap of the
# refuted model: its follower could not turn in place)
START = {"lx": 0, "ly": 4, "lv": 1, "ldx": 0, "ldy": 1, "fx": 0, "fy": 0, "fv": 0, "w": 0,
         "fdx": 1, "fdy": 0, "ahx": 0, "ahy": 0}


def test_initial_condition_is_satisfiable(source):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in {**PIN, **START, "hx": 0, "hy": 0, "hvx": 0, "hvy": 0,
                                       "la": 0, "r": 1, "t": 0}.items()}
    assert eval_formula(problem.left, env) is True


def pinned(source: str, replacements: dict[str, str] | None = None, state: dict | None = None,
           pin: dict | None = None):
    """The model with the constants (PIN, overridden by ``pin``) and optionally the initial
    ``state`` fixed by equations in the antecedent, and ``replacements`` made."""
    pin = " & ".join(f"{k}={v}" for k, v in {**PIN, **(pin or {}), **(state or {})}.items())
    old = "Problem\n  A>0"
    assert source.count(old) == 1
    text = source.replace(old, f"Problem\n  {pin}\n  & A>0")
    for a, b in (replacements or {}).items():
        assert text.count(a) == 1, a
        text = text.replace(a, b)
    return parse_archive(text, str(MODEL)).entries[0]


CRUISE = {"la := *; ?-B<=la & la<=A;": "la := 0;", "r := *; ?r>=minr | r<=-minr;": "r := 1000;"}


def test_the_follower_turns_in_place_and_follows(source):
    """From the sideways standstill behind a leader cruising up at V: the follower turns (its
    heading gets a positive y-component), drives up, and stays in the band."""
    result = simulate(pinned(source, CRUISE, START), runs=1, steps=20, seed=0, strategy="random")
    (trace,) = result.samples
    assert result.counterexample is None and result.worst_margin >= 0
    end = trace.end_state
    assert trace.duration > 5
    assert max(p.state["fdy"] for p in trace.points) > 0.5
    assert end["fy"] > 0.5 * (end["ly"] - START["ly"]) > 0
    for p in trace.points:
        d2 = (p.state["lx"] - p.state["fx"]) ** 2 + (p.state["ly"] - p.state["fy"]) ** 2
        assert 1 - 1e-9 <= d2 <= 64 + 1e-9


def test_random_leaders_stay_in_the_band(source):
    result = simulate(pinned(source), runs=3, steps=10, seed=0, strategy="random")
    assert result.runs == 3 and result.counterexample is None and result.worst_margin >= 0
    # runs move for positive time (non-vacuity); how long a random run lasts is the sampler's
    assert any(tr.duration > 0 for tr in result.samples)


def test_the_adversary_finds_no_violation(source):
    result = simulate(pinned(source), runs=2, steps=6, seed=0, strategy="adversarial")
    assert result.runs == 2 and result.counterexample is None and result.worst_margin >= 0


# every mutant re-runs the whole proof (about 15 CPU-seconds each): the suite keeps one, really
# unsafe, whose failure is in the leader's part of the argument; `pytest -m slow` runs them all
IN_SUITE = ('leader-approach-doubled',)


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
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8


def test_vb_equal_to_v_is_no_assumption(tmp_path):
    """With Vb = V the approach-speed bound lv*ldy >= -Vb follows from the speed cap and the
    unit heading: the theorem then covers every leader with speed <= V."""
    path = tmp_path / "vb.kyx"
    path.write_text('ArchiveEntry "Vb = V"\nProgramVariables\n  Real lv, ldx, ldy, V;\nEnd.\n'
                    "Problem\n  0<=lv & lv<=V & ldx^2+ldy^2=1 -> lv*ldy>=-V\nEnd.\nEnd.\n",
                    encoding="utf-8")
    (entry,) = verify_file(path, timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message


def test_any_capped_leader_simulated(source):
    """Vb = V (every leader with speed <= V; y-window 2*(Gy-3/2) >= 16, (maxfd-1/2)^2 >= 106.25):
    the adversary finds no violation."""
    entry = pinned(source, pin={"Vb": 1, "Gy": Fraction(19, 2), "maxfd": 11})
    result = simulate(entry, runs=2, steps=6, seed=0, strategy="adversarial")
    assert result.runs == 2 and result.counterexample is None and result.worst_margin >= 0
