"""S2, following behind the leader's heading (issue 23; docs/complete2d.md section 3):
models/complete2d_heading.kyx, proved by proofs/complete2d_heading.py — complete2d's
differential-drive follower tracking q = l - D*ld, the point D behind the leader along its
heading, against a leader on arcs with speed <= V and turn radius >= minr.

* the model is proved: (l-f).ld >= minfd, |l-f| <= maxfd and the drive limits;
* not vacuous: concrete states satisfy the initial condition exactly, and a simulated run
  behind a leader that turns around (radius minr) keeps the follower behind its heading all
  the way round, the follower turning from a sideways standstill;
* mutants by exact textual replacement: none is proved, each fails at the obligation its
  change breaks.

Which mutants are really unsafe and why:
  turn-bound-ignored       q's velocity is assumed to be at most V per axis, but a turning
                           leader swings q sideways at up to V*D/minr more.
  leader-speed-doubled     q moves at up to 2V*(1+D/minr): the follower falls behind.
  behind-margin-ignores-eps  f is eps behind h: with h at the corner of its box nearest the
                           leader and f facing away, (l-f).ld = D - g - eps < minfd.
  max-ignores-d            the band's radius forgets that q is D behind the leader.
  y-accel-doubled          h accelerates at 2Ah after a test made for Ah.
Mutants that break the argument but are not claimed unsafe: tracking the point D below the
leader (a different design, checked where the observation is used), the test without the
velocity look-ahead, the centripetal term halved, the drive limit too weak.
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
MODEL = ROOT / "models" / "complete2d_heading.kyx"
PROOF = ROOT / "proofs" / "complete2d_heading.py"
TIMEOUT = 10
DOMAIN = "& t<=T & 0<=lv & lv<=V\n"
Y_TEST = "if (2*Ah*(qy-hy-(-Gy)-(hvy+Vp)*T-Ah*T^2/2)>=(hvy+Vp+Ah*T)^2)"

MUTANTS = [
    ("turn-bound-ignored", "Vp*minr>=V*(minr+D)", "Vp*minr>=V*minr",
     "cut 2: q's displacement"),
    ("leader-speed-doubled", DOMAIN, DOMAIN.replace("lv<=V", "lv<=2*V"), "cut 2: q's displacement"),
    ("behind-margin-ignores-eps", "D-eps-minfd>=0 & (D-eps-minfd)^2>=Gx^2+Gy^2",
     "D-minfd>=0 & (D-minfd)^2>=Gx^2+Gy^2", "Post: D - eps - minfd >= sqrt(Gx^2+Gy^2)"),
    ("max-ignores-d", "maxfd-D-eps>=0 & (maxfd-D-eps)^2>=Gx^2+Gy^2",
     "maxfd-eps>=0 & (maxfd-eps)^2>=Gx^2+Gy^2", "Post: the maximum distance"),
    ("tracks-the-point-below", "qx := lx-D*ldx; qy := ly-D*ldy;", "qx := lx-D*ldx; qy := ly-D;",
     "the invariant about h, about the observations"),
    ("y-accel-doubled", "ahy := Ah;", "ahy := 2*Ah;", "y accelerate › Lo falls at most"),
    ("y-test-without-look-ahead", Y_TEST, Y_TEST.replace(">=(hvy+Vp+Ah*T)^2", ">=(hvy+Vp)^2"),
     "the design lemma"),
    ("centripetal-term-halved", "fv'=eps*w^2+ahx*fdx+ahy*fdy", "fv'=eps*w^2/2+ahx*fdx+ahy*fdy",
     "cut 3: h'' = (ahx,ahy)"),
    ("drive-accel-too-weak", "& FA*eps>=2*Vp^2+2*Ah*eps", "& FA*eps>=Vp^2+2*Ah*eps",
     "drive: |fa| <= FA"),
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


# A gentle leader: T = 1, minr = 100, D = 8, Vp = 27/25 (Vp*minr = V*(minr+D)), Ah = 1,
# Gx = Gy = 433/100 >= (Vp+1)^2; 2*G^2 <= (D-eps-minfd)^2 = (maxfd-D-eps)^2 = 169/4
GENTLE = {"A": 1, "B": 1, "T": 1, "minr": 100, "V": 1, "D": 8, "Vp": Fraction(27, 25), "Ah": 1,
          "eps": Fraction(1, 2), "FA": 7, "AW": 9, "Wmax": 4, "Gx": Fraction(433, 100),
          "Gy": Fraction(433, 100), "minfd": 1, "maxfd": 15}
# A leader that turns around in 4*pi: T = 1/4, minr = 4, D = 5, Vp = 9/4, Ah = 9, G = 9/4
TIGHT = {"A": 1, "B": 1, "T": Fraction(1, 4), "minr": 4, "V": 1, "D": 5, "Vp": Fraction(9, 4),
         "Ah": 9, "eps": Fraction(1, 2), "FA": 39, "AW": 57, "Wmax": 7, "Gx": Fraction(9, 4),
         "Gy": Fraction(9, 4), "minfd": 1, "maxfd": 9}


def start(pin: dict) -> dict:
    """The leader at the origin driving up at 1; the follower stopped at q = l - D*ld with
    h = q, facing sideways (it must turn before it can follow)."""
    return {"lx": 0, "ly": 0, "lv": 1, "ldx": 0, "ldy": 1, "fx": -Fraction(1, 2),
            "fy": -pin["D"], "fv": 0, "w": 0, "fdx": 1, "fdy": 0, "ahx": 0, "ahy": 0}


@pytest.mark.parametrize("pin", [GENTLE, TIGHT], ids=["gentle", "tight"])
def test_initial_condition_is_satisfiable(source, pin):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in {**pin, **start(pin), "qx": 0, "qy": 0, "hx": 0, "hy": 0,
                                       "hvx": 0, "hvy": 0, "la": 0, "r": 1, "t": 0}.items()}
    assert eval_formula(problem.left, env) is True


def pinned(source: str, pin: dict, state: dict | None = None,
           replacements: dict[str, str] | None = None):
    fixed = " & ".join(f"{k}={v}" for k, v in {**pin, **(state or {})}.items())
    old = "Problem\n  A>0"
    assert source.count(old) == 1
    text = source.replace(old, f"Problem\n  {fixed}\n  & A>0")
    for a, b in (replacements or {}).items():
        assert text.count(a) == 1, a
        text = text.replace(a, b)
    return parse_archive(text, str(MODEL)).entries[0]


def test_the_follower_stays_behind_a_turning_leader(source):
    """The leader circles at its minimum radius: its heading turns by more than 40 degrees, and
    the follower — starting sideways and stopped — turns, follows, and stays at least minfd
    behind along the heading and within maxfd all the way.  (The floating-point run stalls
    after about 3 time units: with h's velocity held at the limiter Vp, rounding puts it a
    hair past Vp, outside the domain, where exact arithmetic keeps it at Vp.)"""
    circle = {"la := *; ?-B<=la & la<=A;": "la := 0;", "r := *; ?r>=minr | r<=-minr;": "r := 4;"}
    result = simulate(pinned(source, TIGHT, start(TIGHT), circle), runs=1, steps=40, seed=0,
                      strategy="random")
    (trace,) = result.samples
    assert result.counterexample is None and result.worst_margin >= 0
    assert trace.duration > 2
    assert min(p.state["ldy"] for p in trace.points) < 0.8           # it has turned > 40 deg
    assert max(abs(p.state["fdy"]) for p in trace.points) > 0.5       # the follower turned
    for p in trace.points:
        s = p.state
        behind = (s["lx"] - s["fx"]) * s["ldx"] + (s["ly"] - s["fy"]) * s["ldy"]
        assert behind >= 1 - 1e-9
        assert (s["lx"] - s["fx"]) ** 2 + (s["ly"] - s["fy"]) ** 2 <= 81 + 1e-9


def test_random_and_adversarial_leaders_find_no_violation(source):
    result = simulate(pinned(source, GENTLE), runs=3, steps=8, seed=0, strategy="random")
    assert result.counterexample is None and result.worst_margin >= 0
    assert any(tr.duration > 0 for tr in result.samples)
    result = simulate(pinned(source, TIGHT), runs=2, steps=5, seed=0, strategy="adversarial")
    assert result.counterexample is None and result.worst_margin >= 0


# every mutant re-runs the whole proof: the suite keeps one, really unsafe, in the part that
# is new (the turn bound); `pytest -m slow` runs them all
IN_SUITE = ("turn-bound-ignored",)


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
