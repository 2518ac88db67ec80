"""The held inner loop's error term (models/complete2d_held_drift.kyx, proved by
proofs/complete2d_held_drift.py; docs/complete2d.md section 4): with fa and alpha held from the
decision, h'' drifts by at most J*t per axis.

* the lemma is proved; an exact state satisfies its precondition (S1 entry #1's drive);
* the drift is real: integrated numerically, h'' moves away from its value at the decision
  (so a held inner loop does need the error term), and stays within J*t;
* mutants: none is proved, each fails where its change breaks the argument.  None is claimed
  false: J is a sufficient bound, not a tight one; they show that each hypothesis is used.
"""
from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.syntax import Imply
from dl.verify import load_proof_module, verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete2d_held_drift.kyx"
PROOF = ROOT / "proofs" / "complete2d_held_drift.py"
TIMEOUT = 10


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


@shares_proof(MODEL)
def test_the_lemma_is_proved():
    (entry,) = verified(MODEL, PROOF, timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)
    assert len(entry.obligations) >= 60


# S1 entry #1's drive (eps = 4, T = 1/10, FA = 1, AW = 3/16); |w| <= 1/2 and |fv| <= 3/2 over
# the period; J >= 3*4*(1/2)*(3/16) + (3/2)/4 + 1 + 4/8 + (3/2)*(3/16) = 105/32
PIN = {"T": Fraction(1, 10), "eps": 4, "FA": 1, "AW": Fraction(3, 16), "W1": Fraction(1, 2),
       "FV1": Fraction(3, 2), "J": Fraction(7, 2)}


def _h2(fv, w, fdx, fdy, fa, alpha, eps):
    c1, c2 = fa - eps * w * w, fv * w + eps * alpha
    return c1 * fdx - c2 * fdy, c1 * fdy + c2 * fdx


def _start():
    """Turning at 0.3 rad/s, driving at 1 m/s, heading (3/5, 4/5); the held controls are those
    the continuous loop would set for ah = (1/4, -1/4)."""
    fv, w, fdx, fdy, eps = Fraction(1), Fraction(3, 10), Fraction(3, 5), Fraction(4, 5), 4
    ahx, ahy = Fraction(1, 4), Fraction(-1, 4)
    fa = eps * w * w + ahx * fdx + ahy * fdy
    alpha = (ahy * fdx - ahx * fdy - fv * w) / eps
    px, py = _h2(fv, w, fdx, fdy, fa, alpha, eps)
    return {"fv": fv, "w": w, "fdx": fdx, "fdy": fdy, "fa": fa, "alpha": alpha, "px": px,
            "py": py, "t": 0}


def test_the_precondition_has_an_exact_witness(source):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    state = _start()
    assert (state["px"], state["py"]) == (Fraction(1, 4), Fraction(-1, 4))    # h'' = ah at 0
    env = {k: Fraction(v) for k, v in {**PIN, **state}.items()}
    assert eval_formula(problem.left, env) is True


def test_the_drift_is_real_and_within_the_bound():
    """Integrate the held dynamics (exactly: fv, w are linear in t and the heading's angle is
    quadratic) over one period: h'' leaves ah, by at most J*t."""
    s = _start()
    fv0, w0, fa, alpha = (float(s[k]) for k in ("fv", "w", "fa", "alpha"))
    theta0 = math.atan2(float(s["fdy"]), float(s["fdx"]))
    J, T, eps = float(PIN["J"]), float(PIN["T"]), 4.0
    worst = 0.0
    for i in range(1, 101):
        t = T * i / 100
        theta = theta0 + w0 * t + alpha * t * t / 2
        fv, w = fv0 + fa * t, w0 + alpha * t
        hx, hy = _h2(fv, w, math.cos(theta), math.sin(theta), fa, alpha, eps)
        drift = max(abs(hx - float(s["px"])), abs(hy - float(s["py"])))
        assert drift <= J * t + 1e-12
        worst = max(worst, drift)
    assert worst > 1e-3        # the held loop's h'' is not ah: the error term is needed


MUTANTS = [
    ("jerk-bound-without-the-cubic-term", "+2*FA*W1+eps*W1^3+FV1*AW\n", "+2*FA*W1+FV1*AW\n",
     "... <= J"),
    ("jerk-bound-without-fv-w-squared", "J>=3*eps*W1*AW+FV1*W1^2+", "J>=3*eps*W1*AW+",
     "... <= J"),
    ("turn-rate-bounded-at-the-decision-only", "w^2<=(W1-AW*T)^2", "w^2<=W1^2",
     "the bounds at the decision"),
    ("speed-bounded-at-the-decision-only", "fv^2<=(FV1-FA*T)^2", "fv^2<=FV1^2",
     "the bounds at the decision"),
    ("period-doubled", "t'=1 & t<=T}", "t'=1 & t<=2*T}", "cut 3"),
    ("angular-rate-doubled", "w'=alpha,", "w'=2*alpha,", "cut 2"),
    ("heading-not-a-unit-vector", "& fdx^2+fdy^2=1 &", "& fdx^2+fdy^2<=1 &", "cut 1"),
    ("held-acceleration-unbounded", "& fa^2<=FA^2 &", "&", "cut 3"),
    ("reference-not-h2-at-the-decision", "px=(fa-eps*w^2)*fdx-(fv*w+eps*alpha)*fdy",
     "px=(fa-eps*w^2)*fdx+(fv*w+eps*alpha)*fdy", "cut 4x above"),
]


@pytest.mark.parametrize("name,old,new,label", MUTANTS, ids=[m[0] for m in MUTANTS])
@shares_proof(MODEL)
def test_mutant_is_not_proved(tmp_path, source, name, old, new, label):
    assert source.count(old) == 1, f"mutation target {old!r} occurs {source.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(source.replace(old, new), encoding="utf-8")
    (entry,) = verify_file(path, proof_module=load_proof_module(PROOF), timeout=TIMEOUT).entries
    assert entry.status == "open", (entry.status, entry.message)
    failing = [o for o in entry.obligations if o.status != "proved"]
    assert failing, entry.message
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8 and len({m[0] for m in MUTANTS}) == len(MUTANTS)
