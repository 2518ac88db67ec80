"""The held follower (models/complete2d_held.kyx, proved by proofs/complete2d_held.py;
docs/complete2d.md section 4): S1 with the inner loop out of the ODE — fa and alpha computed at
the decision and held for the period.

* the model is proved; no follower state in the ODE domain, and the ODE's right-hand sides for
  fv and w are the held variables fa and alpha (nothing of the inner loop is left in the ODE);
* not vacuous: an exact state satisfies the precondition (T = 1/100 s: the drift bound J*T
  must be small against Ah), and simulated runs advance time inside the band;
* mutants: none is proved, each fails where its change breaks the argument.  None is claimed
  unsafe: each removes a margin, a term or a condition the argument needs (held-alpha-sign
  breaks h'' = ah at the decision; the drive and box mutants are S1's).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.semantics import free_vars
from dl.sim.simulate import simulate
from dl.syntax import Box, Imply, Loop, ODE, Program, Var
from dl.verify import load_proof_module, verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete2d_held.kyx"
PROOF = ROOT / "proofs" / "complete2d_held.py"
TIMEOUT = 10


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOF)


@shares_proof(MODEL)
def test_the_model_is_proved():
    (entry,) = verified(MODEL, PROOF, timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)
    assert len(entry.obligations) >= 300


def _odes(p):
    if isinstance(p, ODE):
        yield p
    for child in ("first", "second", "left", "right", "body"):
        if isinstance(getattr(p, child, None), Program):
            yield from _odes(getattr(p, child))


def test_nothing_of_the_follower_in_the_domain_or_the_inner_loop_in_the_ode(source):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem.right, Box) and isinstance(problem.right.program, Loop)
    (ode,) = _odes(problem.right.program)
    assert free_vars(ode.domain) == {"t", "T", "lv", "V", "ldy", "Vb"}
    assert ode.rhs("fv") == Var("fa") and ode.rhs("w") == Var("alpha")


# V = Vb = 1 (every leader with speed <= 1), T = 1/100, Ah = 1/4, eps = 4 (S1 entry #1's drive,
# with FA = 11/10 for the margin s); J = 7/2 >= 3.475; Kp = 1/5 <= Ah - J*T = 0.215;
# s = 1/1000 >= 2*J*T^2 = 0.0007; the windows: 2*Kp*(Gy-5) >= 4.035, 4*Kp*Gx >= 4.035
PIN = {"A": 1, "B": 1, "T": Fraction(1, 100), "minr": 1, "V": 1, "Vb": 1, "Ah": Fraction(1, 4),
       "Kp": Fraction(1, 5), "s": Fraction(1, 1000), "J": Fraction(7, 2), "eps": 4,
       "FA": Fraction(11, 10), "AW": Fraction(1, 5), "Wmax": Fraction(2, 5),
       "W1": Fraction(1, 2), "FV1": Fraction(3, 2), "Gx": Fraction(51, 10),
       "Gy": Fraction(151, 10), "minfd": 1, "maxfd": 20}
# the leader at (4,10) driving up; the follower stopped at the origin facing east, h = (4,0)
START = {"lx": 4, "ly": 10, "lv": 1, "ldx": 0, "ldy": 1, "fx": 0, "fy": 0, "fv": 0, "w": 0,
         "fdx": 1, "fdy": 0, "ahx": 0, "ahy": 0, "fa": 0, "alpha": 0}


def test_the_precondition_has_an_exact_witness(source):
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in {**PIN, **START, "hx": 0, "hy": 0, "hvx": 0, "hvy": 0,
                                       "la": 0, "r": 1, "t": 0}.items()}
    assert eval_formula(problem.left, env) is True


def pinned(source: str, replacements: dict[str, str] | None = None) -> object:
    fixed = " & ".join(f"{k}={v}" for k, v in {**PIN, **START}.items())
    text = source.replace("Problem\n  A>0", f"Problem\n  {fixed}\n  & A>0")
    for a, b in (replacements or {}).items():
        assert text.count(a) == 1, a
        text = text.replace(a, b)
    return parse_archive(text, str(MODEL)).entries[0]


def test_random_leaders_stay_in_the_band(source):
    result = simulate(pinned(source), runs=2, steps=30, seed=0, strategy="random")
    assert result.counterexample is None and result.worst_margin >= 0
    assert any(tr.duration > 0 for tr in result.samples)


MUTANTS = [
    # the margin is what keeps the drifting velocity in the box at its edges
    ("no-margin", "& s>=0 & s>=2*J*T^2\n", "& s>=0\n", "h's velocity stays in its box"),
    # with Kp = Ah nothing says J*T < Ah: the drift-sized step may exceed Ah
    ("envelopes-count-on-full-acceleration", "& Kp<=Ah-J*T &", "& Kp<=Ah &", "|a| <= Ah"),
    # the model's step is not the drift-sized one the argument is about
    ("accelerate-ignores-the-drift", "ahy := min(Ah,(V+s-hvy)/T-J*T/2);",
     "ahy := min(Ah,(V+s-hvy)/T);", "y accelerate › the step, about atoms"),
    ("drift-bound-too-small", "& J>=3*eps*W1*AW+FV1*W1^2+2*FA*W1+eps*W1^3+FV1*AW\n",
     "& J>=3*eps*W1*AW+FV1*W1^2+2*FA*W1+FV1*AW\n", "... <= J"),
    ("turn-rate-bound-without-the-period", "& W1>=Wmax+AW*T &", "& W1>=Wmax &",
     "the bounds at the decision"),
    ("held-alpha-sign", "alpha := (ahy*fdx-ahx*fdy-fv*w)/eps;",
     "alpha := (ahy*fdx-ahx*fdy+fv*w)/eps;", "h''_y = ah_y at the decision"),
    ("drive-accel-too-weak", "& FA*eps>=2*(V+s)^2+2*Ah*eps", "& FA*eps>=(V+s)^2+2*Ah*eps",
     "drive: the held |fa| <= FA"),
    ("box-ignores-eps", "& Gx^2+Gy^2<=(maxfd-eps)^2\n", "& Gx^2+Gy^2<=maxfd^2\n",
     "Post: |l-h| <= maxfd-eps"),
]


# a mutant re-runs the whole proof (a few CPU-seconds): the suite keeps three, `-m slow` runs all
IN_SUITE = ("no-margin", "accelerate-ignores-the-drift", "held-alpha-sign")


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
    assert len(MUTANTS) >= 8 and len({m[0] for m in MUTANTS}) == len(MUTANTS)
