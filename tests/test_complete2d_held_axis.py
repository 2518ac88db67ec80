"""The held follower, one axis (models/complete2d_held_axis.kyx; docs/complete2d.md section 4):
the per-axis step lemmas of a follower whose held inner loop makes its acceleration drift.

* every entry is proved (first-order, by real arithmetic);
* not vacuous: one exact parameter set satisfies the conditions and the window, and each
  entry's hypothesis has an exact witness (at t = 0, and inside the period);
* mutants of the shared definitions: the entry whose argument the change breaks is not proved.
  None is claimed false in a model: each removes a margin or a term the argument needs (the
  entry is open, or refuted when z3 finds a rational counterexample that checks exactly).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.syntax import Imply
from dl.verify import verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete2d_held_axis.kyx"
TIMEOUT = 10


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


def test_every_entry_is_proved():
    result = verify_file(MODEL, timeout=TIMEOUT)
    assert len(result.entries) == 7
    assert [e.status for e in result.entries] == ["proved"] * 7, \
        [(e.name, e.message) for e in result.entries if e.status != "proved"]


# K = 1, Kp = 1/2, T = 1/10, J = 1 (J*T = 1/10 <= Kp), s = 2*J*T^2 = 1/50: the leader's
# velocities in [-1, 1], the follower's box [-51/50, 51/50]; the window needs hi - lo >= 5.06
PARAMS = {"K": 1, "Kp": Fraction(1, 2), "T": Fraction(1, 10), "J": 1, "s": Fraction(1, 50),
          "Vlo": Fraction(-51, 50), "Vhi": Fraction(51, 50), "lo": 0, "hi": 6}


def _command(index: int, W0: Fraction) -> Fraction:
    p = {k: Fraction(v) for k, v in PARAMS.items()}
    if index in (0, 1, 2):
        return min(p["K"], (p["Vhi"] - W0) / p["T"] - p["J"] * p["T"] / 2)
    return -min(p["K"], (W0 - p["Vlo"]) / p["T"] - p["J"] * p["T"] / 2)


@pytest.mark.parametrize("index", range(7))
@pytest.mark.parametrize("t", [Fraction(0), Fraction(1, 20)])
def test_each_hypothesis_has_an_exact_witness(source, index, t):
    """A state at the decision (G0 = 3, or 6/5 where the test must fail), the command the entry
    names, and the motion without drift (inside the drift's bounds)."""
    entry = parse_archive(source, str(MODEL)).entries[index]
    problem = entry.expanded_problem()
    assert isinstance(problem, Imply)
    W0 = Fraction(0)
    G0 = Fraction(6, 5) if index == 5 else Fraction(3)
    a = _command(index, W0)
    v = W0 + a * t
    g = G0 - W0 * t - a / 2 * t * t          # a leader standing still (inside [Vlo+s, Vhi-s])
    env = {**{k: Fraction(x) for k, x in PARAMS.items()}, "G0": G0, "W0": W0, "a": a, "t": t,
           "g": g, "v": v}
    assert eval_formula(problem.left, env) is True


MUTANTS = [
    # the follower's velocity margin over the leader's halved, or none: at the box's edge the
    # gain no longer pays for the drift's loss
    ("margin-halved", "s>=2*J*T^2", "s>=J*T^2", 2),
    ("no-margin", "s>=2*J*T^2", "s>=0", 2),
    # the commanded step not sized for the drift: the velocity may leave the box
    ("accelerate-ignores-the-drift", "(Vhi-W0)/T-J*T/2)", "(Vhi-W0)/T)", 0),
    ("brake-ignores-the-drift", "(W0-Vlo)/T-J*T/2)", "(W0-Vlo)/T)", 3),
    # the envelopes count on more acceleration than the drift leaves, or on too little
    ("envelopes-count-on-full-acceleration", "Kp<=K-J*T", "Kp<=K", 2),
    ("envelopes-count-on-too-little", "& 2*Kp>=K &", "&", 2),
    ("test-forgets-the-drift", "+ Kp*J*T^3/3 + 2*u*(K*T+J*T^2/2)", "+ 2*u*(K*T)", 1),
    ("window-of-S1", "2*Kp*(hi-lo) >= (Vhi-Vlo)^2 + (2*Kp*T + 2*Kp*T + 2*K*T + J*T^2)*(Vhi-Vlo)",
     "2*Kp*(hi-lo) >= (Vhi-Vlo)^2 + (2*Kp*T + 2*Kp*T)*(Vhi-Vlo)", 5),
    ("drift-doubled", "v<=W0+a*t+J*t^2/2", "v<=W0+a*t+J*t^2", 0),
]


@pytest.mark.parametrize("name,old,new,index", MUTANTS, ids=[m[0] for m in MUTANTS])
def test_mutant_is_not_proved(tmp_path, source, name, old, new, index):
    assert source.count(old) == 1, f"mutation target {old!r} occurs {source.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(source.replace(old, new), encoding="utf-8")
    entries = verify_file(path, timeout=TIMEOUT).entries
    assert entries[index].status in ("open", "refuted"), (entries[index].name, entries[index].status)


def test_enough_mutants():
    assert len(MUTANTS) >= 8 and len({m[0] for m in MUTANTS}) == len(MUTANTS)
