"""The corollary Vb = V of the complete 2D model (docs/complete2d.md, section 3):
models/complete2d_vb.kyx, proved by proofs/complete2d_vb.py — complete2d.kyx with the approach
bound Vb replaced by V and the assumption lv*ldy >= -Vb dropped from the precondition and the
domain, so the leader is any leader on arcs with speed at most V.

* the model is exactly that substitution of models/complete2d.kyx (checked on the parsed
  problems, not on the text), and it is proved by the argument of proofs/complete2d.py run
  with the bound V (the script names no Vb);
* not vacuous: a concrete state satisfies the initial condition exactly, and simulated runs
  move for positive time inside the band;
* mutants by exact textual replacement: none is proved, each fails at the obligation its
  change breaks.

Which mutants are really unsafe and why:
  leader-speed-doubled   the leader may drive at 2V: it outruns h's velocity box, and the
                         leader's displacement bound of cut 2 is false.
  y-accel-doubled        h accelerates at 2Ah towards the leader after a test made for Ah.
  box-ignores-eps        as in complete2d: h in the corner, the follower facing away.
  test-forgets-eps       as in complete2d: the follower facing down is minfd-eps below.
  y-window-for-vb-zero   the y-window sized for a leader that never comes back (V+2Ah*T
                         instead of V+V+2Ah*T): a leader driving straight at the follower
                         at V closes the window before h can match it.
Mutants that break the argument but are not claimed unsafe: the inner-loop mutants
(centripetal-term-halved, angular-feedback-sign) and the drive-limit mutants, whose bounds
are sufficient, not claimed tight.
"""
from __future__ import annotations

import re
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
MODEL = ROOT / "models" / "complete2d_vb.kyx"
PROOF = ROOT / "proofs" / "complete2d_vb.py"
BASE = ROOT / "models" / "complete2d.kyx"
TIMEOUT = 10
DOMAIN = "t<=T & 0<=lv & lv<=V\n"

MUTANTS = [
    ("leader-speed-doubled", DOMAIN, "t<=T & 0<=lv & lv<=2*V\n",
     "cut 2: the leader's displacement"),
    ("y-accel-doubled", "ahy := Ah;", "ahy := 2*Ah;", "y accelerate › Lo falls at most"),
    ("box-ignores-eps", "& Gx^2+Gy^2<=(maxfd-eps)^2\n", "& Gx^2+Gy^2<=maxfd^2\n",
     "Post: |l-h| <= maxfd-eps"),
    ("test-forgets-eps", "if (2*Ah*(ly-hy-(minfd+eps)-", "if (2*Ah*(ly-hy-minfd-",
     "y hold at vmin › the design lemma"),
    ("y-window-for-vb-zero", "2*Ah*(Gy-minfd-eps)>=(V+V+2*Ah*T)^2",
     "2*Ah*(Gy-minfd-eps)>=(V+2*Ah*T)^2", "the design lemma"),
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


@shares_proof(MODEL)
def test_model_is_proved():
    (entry,) = verified(MODEL, PROOF, timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)
    assert len(entry.obligations) >= 300


def _as_corollary(text: str) -> str:
    """complete2d.kyx made into the corollary: the approach conjunct dropped from the
    precondition and the domain, the declaration of Vb dropped, then every Vb replaced by V."""
    for old, new in [(" & lv*ldy>=-Vb & ldx^2+ldy^2=1", " & ldx^2+ldy^2=1"),
                     (" & lv*ldy>=-Vb\n", "\n"), ("0<=Vb & Vb<=V & ", "")]:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    text = re.sub(r"\n  Real Vb;[^\n]*", "", text)
    return re.sub(r"\bVb\b", "V", text)


def test_the_model_is_complete2d_with_vb_replaced_by_v():
    """The corollary states what it says: the parsed Problem is complete2d.kyx's with the
    approach conjunct removed from both places and Vb := V, and it names no Vb at all."""
    ours = parse_archive(MODEL.read_text(encoding="utf-8"), str(MODEL)).entries[0]
    base = parse_archive(_as_corollary(BASE.read_text(encoding="utf-8")), str(BASE)).entries[0]
    assert str(ours.expanded_problem()) == str(base.expanded_problem())
    assert "Vb" not in str(ours.expanded_problem())
    assert "lv*ldy>=" not in str(ours.expanded_problem()).replace(" ", "")


def test_the_script_runs_the_complete2d_argument_without_naming_vb():
    text = PROOF.read_text(encoding="utf-8")
    code = "\n".join(ln for ln in text.splitlines() if not ln.lstrip().startswith(("#", '"')))
    assert "prove_with" in code and "COROLLARY" in code
    assert not re.search(r"\bVb\b", text.split('"""', 2)[2])   # outside the docstring


# T = V = Ah = 1, eps = 1/2, minfd = 1; the y-window 2*(Gy-3/2) >= (2+2)^2, Gx = 4,
# (maxfd-1/2)^2 >= 16 + 9.5^2; the drive as in complete2d's pinned instance
PIN = {"A": 1, "B": 1, "T": 1, "minr": 1, "V": 1, "Ah": 1, "eps": Fraction(1, 2),
       "FA": 6, "AW": 8, "Wmax": 3, "Gx": 4, "Gy": Fraction(19, 2), "minfd": 1, "maxfd": 11}
# the leader 4 ahead driving up at 1; the follower stopped, facing sideways
START = {"lx": 0, "ly": 4, "lv": 1, "ldx": 0, "ldy": 1, "fx": 0, "fy": 0, "fv": 0, "w": 0,
         "fdx": 1, "fdy": 0, "ahx": 0, "ahy": 0}


def test_initial_condition_is_satisfiable(source):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in {**PIN, **START, "hx": 0, "hy": 0, "hvx": 0, "hvy": 0,
                                       "la": 0, "r": 1, "t": 0}.items()}
    assert eval_formula(problem.left, env) is True


def pinned(source: str):
    pin = " & ".join(f"{k}={v}" for k, v in PIN.items())
    old = "Problem\n  A>0"
    assert source.count(old) == 1
    return parse_archive(source.replace(old, f"Problem\n  {pin}\n  & A>0"), str(MODEL)).entries[0]


def test_leaders_that_turn_back_stay_in_the_band(source):
    """Random leaders (which may turn and drive at the follower: no approach bound) and the
    adversary: no violation, and runs move for positive time."""
    result = simulate(pinned(source), runs=3, steps=8, seed=0, strategy="random")
    assert result.counterexample is None and result.worst_margin >= 0
    assert any(tr.duration > 0 for tr in result.samples)
    result = simulate(pinned(source), runs=2, steps=5, seed=1, strategy="adversarial")
    assert result.counterexample is None and result.worst_margin >= 0


# every mutant re-runs the whole proof: the suite keeps one (really unsafe, in the leader's
# part of the argument); `pytest -m slow` runs them all
IN_SUITE = ("leader-speed-doubled",)


@pytest.mark.parametrize("name,old,new,label", [
    pytest.param(*m, id=m[0], marks=() if m[0] in IN_SUITE else pytest.mark.slow)
    for m in MUTANTS])
@shares_proof(MODEL)
def test_mutant_is_not_proved(tmp_path, proof_module, source, name, old, new, label):
    assert source.count(old) == 1, f"mutation target {old!r} occurs {source.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(source.replace(old, new), encoding="utf-8")
    (entry,) = verify_file(path, proof_module=proof_module, timeout=TIMEOUT).entries
    assert entry.status == "open", (entry.status, entry.message)
    failing = [o for o in entry.obligations if o.status != "proved"]
    assert failing, entry.message
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8
