"""The complete 1D follow-the-leader model (section 6 of the paper; docs/complete1d.md).

* models/complete1d_necessary.kyx — the paper's necessary condition maxfd-minfd >= (A+B)*T^2/2,
  as a first-order theorem and as a dL theorem about one interval; both proved by ``auto``.
* models/complete1d.kyx — a capped leader (speed <= maxLV) and the braking-envelope follower,
  proved by proofs/complete1d.py with no admitted step.
* Mutants of complete1d.kyx by exact textual replacement: none may be proved, and each must
  fail at the obligation the mutation breaks (a substring of the first non-proved
  obligation's label).

Which mutants are really unsafe (the mutated statement is false) and why:
  leader-accel-doubled    lv = fv = 0, l-f = maxfd (allowed: Phi_max = 0): the leader pulls
                          away at 2A while the follower can only answer with A.
  leader-brake-doubled    lv = fv > 0, l-f = minfd: the accelerate test fails, the follower
                          brakes at B, the leader at 2B: the gap drops below minfd.
  follower-accel-doubled  the accelerate test is tight (its inequality an equation) and the
                          follower then uses 2A: its stopping point passes the leader's, and a
                          leader braking to a stop is hit.
  follower-brake-halved   lv = fv > 0, l-f = minfd, both brake, the follower only at B/2.
  stay-accelerates        lv = fv = 0, l-f = minfd: the standing follower now drives into the
                          standing leader.
  no-leader-speed-cap     the leader accelerates at A forever and outruns a follower whose own
                          speed is capped at maxFV (docs: question 2).
  step-longer-than-T      the accelerate test looks one step T ahead but the follower may keep
                          accelerating for 2T: as follower-accel-doubled.
  accel-test-no-AT2-term  the test forgets the A*T^2/2 covered while accelerating: tight case
                          as follower-accel-doubled.
  follower-top-speed-too-low  maxFV = maxLV: the follower brakes whenever fv+A*T > maxLV, so
                          behind a leader cruising at maxLV its average speed stays below
                          maxLV and the gap grows without bound.
  init-phi-min-dropped    fv = 1, lv = 0, l-f just above minfd: the follower cannot stop in time.
Mutants that break the proof but are not claimed to be unsafe (the invariant no longer holds,
which is all the test asserts): accel-test-no-speed-cap (the follower may exceed maxFV),
window-G0/G1-dropped (the sufficient condition is not claimed to be necessary), and
follower-reverses (no-reversing is part of the model's spec).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.syntax import Imply
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete1d.kyx"
NECESSARY = ROOT / "models" / "complete1d_necessary.kyx"
PROOF = ROOT / "proofs" / "complete1d.py"
TIMEOUT = 5

G0 = ("\n  & maxfd-minfd>=A*T^2/2+A^2*T^2/(2*B)+maxLV^2/(2*A)+(A+B)*maxLV*T/A+(A+B)*B*T^2/(2*A)"
      "-maxLV^2/(2*(A+B))")
G1 = ("\n  & maxfd-minfd>=maxLV*T+(A+B)*T^2/2+(maxLV+(A+B/2)*T)^2/(2*B)+B^2*T^2/(8*A)"
      "-maxLV^2/(2*(A+B))")
DOMAIN = "t<=T & 0<=lv & lv<=maxLV & fv>=0}"
ACCEL = "fa := A;"
ACCEL_LOOKAHEAD = "the accelerate test looked a whole step ahead"
PHI_MAX_ACCEL = "accelerate › Phi_max at the end"
SUFFICIENT = "brake › the sufficient condition on maxfd-minfd"

MUTANTS = [
    ("leader-accel-doubled", "?-B<=la & la<=A;", "?-B<=la & la<=2*A;", PHI_MAX_ACCEL),
    ("leader-brake-doubled", "?-B<=la & la<=A;", "?-2*B<=la & la<=A;",
     "accelerate › Phi_min at the end: " + ACCEL_LOOKAHEAD),
    ("follower-accel-doubled", ACCEL, "fa := 2*A;", "accelerate › Phi_min at the end"),
    ("follower-brake-halved", "fa := -B;", "fa := -B/2;", "brake › Phi_min at the end"),
    ("stay-accelerates", "fa := 0;", "fa := A;", "stay › Phi_min at the end"),
    ("no-leader-speed-cap", DOMAIN, "t<=T & 0<=lv & fv>=0}", PHI_MAX_ACCEL),
    ("step-longer-than-T", DOMAIN, "t<=2*T & 0<=lv & lv<=maxLV & fv>=0}", ACCEL_LOOKAHEAD),
    ("accel-test-no-AT2-term", "2*B*(fv*T+A*T^2/2)+(fv+A*T)^2-lv^2<=2*B*(l-f-minfd)) {",
     "2*B*(fv*T)+(fv+A*T)^2-lv^2<=2*B*(l-f-minfd)) {", ACCEL_LOOKAHEAD),
    ("follower-top-speed-too-low", "maxFV>=maxLV+A*T+B*T/2\n", "maxFV>=maxLV\n", SUFFICIENT),
    ("init-phi-min-dropped",
     "  & 2*B*(l-f-minfd)>=fv^2-lv^2 & 2*A*(maxfd-(l-f))>=(maxLV-fv)^2-(maxLV-lv)^2\n  ->",
     "  & 2*A*(maxfd-(l-f))>=(maxLV-fv)^2-(maxLV-lv)^2\n  ->", "Init: the initial state"),
    ("accel-test-no-speed-cap", "if (fv+A*T<=maxFV & ", "if (",
     "accelerate › follower speed <= maxFV"),
    ("window-G1-dropped", G1, "", SUFFICIENT),
    ("window-G0-dropped", G0, "", SUFFICIENT),
    ("follower-reverses", DOMAIN, "t<=T & 0<=lv & lv<=maxLV}", "brake › follower speed >= 0"),
]


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOF)


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


# the proof is computed once and shared with its pinned status (test_statuses.py)
# (with the default budget: a 5 s timeout gives the same z3 resource limit, z3bridge.budget)
@shares_proof(NECESSARY)
def test_necessary_condition_is_proved():
    result = verified(NECESSARY)
    assert [e.status for e in result.entries] == ["proved", "proved"], \
        [(e.name, e.message) for e in result.entries]


TWO_LEADERS = "Complete 1D/Necessary condition (one interval, two leaders)"
# A = B = T = 1, a window of exactly (A+B)*T^2/2 = 1 (minfd = 1, maxfd = 2); both leader copies
# start at 0 with speed 1 = B*T (the braking copy just reaches speed 0 at T); the follower
# stands at -1/2 (fa = 0).  At t = T: l1 = 3/2, l2 = 1/2, so l1 - f = 2 = maxfd and
# l2 - f = 1 = minfd: both bounds are reached at once.
TIGHT_RUN = {"A": 1, "B": 1, "T": 1, "minfd": 1, "maxfd": 2, "fa": 0,
             "l1": 0, "v1": 1, "l2": 0, "v2": 1, "f": -0.5, "fv": 0, "t": 0}


def _two_leaders(text: str):
    (entry,) = [e for e in parse_archive(text, str(NECESSARY)).entries if e.name == TWO_LEADERS]
    return entry


def _tight_trace():
    from dl.sim.simulate import Trace
    return Trace(violation=True, choices=[{"kind": "init", "state": dict(TIGHT_RUN)},
                                          {"kind": "ode", "duration": 1.0}])


def test_necessary_condition_is_tight():
    """The bound itself is attained: with maxfd - minfd exactly (A+B)*T^2/2, one follower
    trajectory keeps both leader copies in the window at t = T, each on one edge of it
    (computed in exact rationals: the ODE's solution is polynomial).  So no larger window
    can be necessary: the theorem with (A+B)/2*T^2 + 1/1000 is false, by a certified run."""
    from dl.sim.certify import certify_trace
    text = NECESSARY.read_text(encoding="utf-8")
    entry = _two_leaders(text)
    cert = certify_trace(entry.expanded_problem(), _tight_trace(), at_end_only=True)
    assert not cert.certified                      # the theorem is true: no violation
    end = {k: v.lo for k, v in cert.end.items() if v.is_point}
    assert len(end) == len(cert.end)               # every value exact
    assert end["t"] == end["T"] == 1
    assert end["l1"] - end["f"] == end["maxfd"] and end["l2"] - end["f"] == end["minfd"]
    assert end["maxfd"] - end["minfd"] == (end["A"] + end["B"]) / 2 * end["T"] ** 2
    assert end["v2"] == 0                          # the braking copy has not reversed
    # a bound slightly larger than the theorem's is false, with the same run as witness
    old = "l2-f<=maxfd -> maxfd-minfd>=(A+B)/2*T^2)"
    assert text.count(old) == 1
    wider = _two_leaders(text.replace(old, "l2-f<=maxfd -> maxfd-minfd>=(A+B)/2*T^2+1/1000)"))
    cert = certify_trace(wider.expanded_problem(), _tight_trace(), at_end_only=True)
    assert cert.certified and cert.exact, cert.reason


def test_twice_the_necessary_window_is_not_provable(tmp_path):
    """Claiming a window of (A+B)*T^2 is not provable (z3 finds a counterexample)."""
    text = NECESSARY.read_text(encoding="utf-8")
    old = "\n    -> maxfd-minfd>=(A+B)/2*T^2)"
    assert text.count(old) == 1
    path = tmp_path / "wider.kyx"
    path.write_text(text.replace(old, "\n    -> maxfd-minfd>=(A+B)*T^2)"), encoding="utf-8")
    result = verify_file(path, entry_names=["Complete 1D/Necessary condition (first-order)"],
                         timeout=TIMEOUT)
    (entry,) = result.entries
    # "open", not "refuted": z3 finds a counterexample, but one for a formula with a
    # quantifier (forall aL), which the exact checker cannot evaluate, so it is not shown.
    assert entry.status == "open"
    assert "counterexample" in entry.obligations[0].reason


# the proof is computed once and shared with its pinned status (test_statuses.py)
@shares_proof(MODEL)
def test_controller_model_is_proved():
    result = verified(MODEL, PROOF)
    (entry,) = result.entries
    assert entry.status == "proved", entry.message
    assert all(o.status == "proved" for o in entry.obligations)
    assert len(entry.obligations) >= 50


def test_assumptions_are_satisfiable(source):
    """The theorem is not vacuous: A = B = T = maxLV = 1, maxFV = 5/2, minfd = 1, maxfd = 6,
    both robots at speed 1, one minfd apart, satisfies every assumption."""
    problem = parse_archive(source, str(MODEL)).entries[0].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in dict(A=1, B=1, T=1, maxLV=1, maxFV="5/2", minfd=1,
                                            maxfd=6, l=1, f=0, lv=1, fv=1).items()}
    assert eval_formula(problem.left, env) is True


@pytest.mark.parametrize("name,old,new,label", MUTANTS, ids=[m[0] for m in MUTANTS])
def test_mutant_is_not_proved(tmp_path, proof_module, source, name, old, new, label):
    assert source.count(old) == 1, f"mutation target {old!r} occurs {source.count(old)} times"
    mutated = source.replace(old, new)
    assert mutated != source
    path = tmp_path / f"{name}.kyx"
    path.write_text(mutated, encoding="utf-8")
    (entry,) = verify_file(path, proof_module=proof_module, timeout=TIMEOUT).entries
    assert entry.status == "open", (entry.status, entry.message)
    failing = [o for o in entry.obligations if o.status != "proved"]
    assert failing, entry.message
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8
