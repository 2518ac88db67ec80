"""Mutation tests for the intermediate follow-the-leader model (models/intermediate.kyx).

Each mutant is made by an exact textual replacement in the model, written to tmp_path and
run through the real proof script (proofs/intermediate.py) with ``verify_file``.  No mutant
may be proved, and each must fail where the mutation bites: we assert on the label of the
first obligation that is not proved or, when the script itself stops (status "error", e.g. a
``lemma`` names a fact the mutant no longer has), on the entry's message.

Most mutants are really unsafe (the mutated statement is false); each of those carries a
concrete run that violates the postcondition
    minfd^2 <= (lx-fx)^2+(ly-fy)^2 <= maxfd^2.
In every scenario below the leader's constants are A=B=1 and la=0 (constant speed), and
"the follower is at P0" means (fx,fy) = (lx,ly-minfd), so fvx = fvy = 0 in the original.

Two mutants are NOT bugs of the model, and are included to document that:
  * ``t := 1`` (t1) leaves the statement TRUE — the interval just gets shorter (T-1, or
    no ODE run at all when T<1), the follower stops part-way along the segment F->P0 and
    |p-f| <= d0*(1-s/T) + D*s/T <= D still holds.  This proof script cannot prove it (its
    cut 4 assumes the interval starts at t=0), which is fine: unprovable != unsafe.
  * the turn-radius test weakened to ``?r>=0 | r<=0`` (r0): every r != 0, including
    0 < |r| < minr, is still safe (the safety argument never uses minr: only the unit
    heading, lv <= D/T and ldy >= 0).  Only r=0 is a problem: the ODE divides by r, and in dL
    x/0 has no fixed value.  With x/0 read as 0 the leader just drives straight (safe);
    with x/0 read as some constant c != 0, ldx'=ldy'=c so the heading stops being a unit
    vector, the leader's real speed lv*|(ldx,ldy)| grows without bound and it escapes
    beyond maxfd (unsafe).  Either way the proof must stop at cut 1, whose dI step needs
    r != 0.

Deliberately NOT a mutant: removing the acceleration test (``la := *; ?-B<=la & la<=A;``
-> ``la := *;``).  That is harmless: the leader's speed is already confined by the ODE
domain 0 <= lv <= (maxfd-minfd)/T, and nothing in the safety argument uses A or B; any
acceleration outside [-B,A] just makes the ODE stop earlier at the domain boundary.  The
mutant is a true statement and this very proof still proves it, so a "must not be proved"
test for it would be wrong.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "intermediate.kyx"
PROOF = ROOT / "proofs" / "intermediate.py"
TIMEOUT = 5


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOF)


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


def mutate(text: str, old: str, new: str) -> str:
    assert old != new
    assert text.count(old) == 1, f"mutation target {old!r} occurs {text.count(old)} times"
    mutated = text.replace(old, new)
    assert mutated != text, "the mutation did not change the model"
    return mutated


# (id, old text, new text, expected status, substring of the first non-proved obligation's
#  label (status "open") or of the entry message (status "error"))
MUTANTS = [
    # UNSAFE.  T=1, minfd=1, maxfd=2 (D=1), minr=1000; leader at (0,1) heading (0,1) with
    # lv=2 (allowed by the doubled bound), r=1000; follower at P0=(0,0).  The leader turns by
    # only 0.002 rad, so at t=1 ly = 1+1000*sin(0.002) ~ 2.999999 and |l-f| > 2 = maxfd.
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=2*(maxfd-minfd)/T & ldy>=0}",
                 "open", "cut 7", id="leader-speed-bound-doubled"),
    # UNSAFE.  T=1, minfd=1, maxfd=10 (D=9), minr=1/2; leader at (0,1) heading (1,0), lv=9,
    # r=-1/2 (turning right, now allowed to head down); follower at P0=(0,0), fvx=fvy=0.
    # The leader runs a clockwise half circle of radius 1/2 and at t=pi/18 < T is at (0,0),
    # on top of the follower: |l-f| = 0 < minfd.
    # (about 3 minutes in CI, where the rest of this file takes seconds: a long campaign, -m slow)
    pytest.param("lv<=(maxfd-minfd)/T & ldy>=0}", "lv<=(maxfd-minfd)/T}",
                 "open", "cut 3", id="domain-drops-ldy>=0", marks=pytest.mark.slow),
    # UNSAFE.  T=1, minfd=1, maxfd=2; leader stands still (lv=0) at (0,1), follower at
    # (0,0).  fvy = (1-0)/1 = 1, so at t=1 the follower is at (0,1): |l-f| = 0 < minfd.
    pytest.param("fvy := (ly-minfd-fy)/T", "fvy := (ly-fy)/T",
                 "error", "fvy = (ly - minfd - fy)/T is not in the context",
                 id="follower-chases-leader-not-P0"),
    # UNSAFE.  T=1, minfd=1, maxfd=3; leader still at (0,2), follower at (0,0), P0=(0,1),
    # fvy=1.  The trigger now allows t=2: the follower overshoots P0 and is at (0,2) = l.
    pytest.param("& t<=T &", "& t<=2*T &",
                 "error", "t <= T is not in the context", id="trigger-bound-2T"),
    # UNSAFE.  T=10, minfd=1, maxfd=2; leader still at (0,1), follower at P0=(0,0).
    # fvx = 0/10+1 = 1, so at t=10 the follower is at (10,0): |l-f| = sqrt(101) > maxfd.
    pytest.param("fvx := (lx-fx)/T;", "fvx := (lx-fx)/T+1;",
                 "error", "fvx = (lx - fx)/T is not in the context",
                 id="follower-x-velocity-off-by-1"),
    # NOT A BUG FOR r != 0 (see the module docstring); only r = 0, where the ODE divides by
    # zero, can be unsafe.  Cut 1's dI step must show r != 0 and cannot.
    pytest.param("?r>=minr | r<=-minr", "?r>=0 | r<=0",
                 "open", "cut 1", id="turn-radius-may-be-0"),
    # UNSAFE at zero iterations.  minfd=1, maxfd=3; lx=fx=0, ly=fy=0 satisfies the remaining
    # initial condition ((0-1-0)^2 = 1 <= 4), but |l-f| = 0 < minfd.
    pytest.param("  & ly-fy>=minfd & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 "  & (lx-fx)^2+(ly-minfd-fy)^2<=(maxfd-minfd)^2\n  ->",
                 "open", "Init", id="init-drops-ly-fy>=minfd"),
    # FALSE at zero iterations.  minfd=1, maxfd=3; lx=fx=0, ly=3, fy=0 satisfies the initial
    # condition ((3-1)^2 = 4 <= 4) but |l-f|^2 = 9 > (maxfd-minfd)^2 = 4.
    pytest.param("(lx-fx)^2+(ly-fy)^2<=maxfd^2)", "(lx-fx)^2+(ly-fy)^2<=(maxfd-minfd)^2)",
                 "open", "Post: |p-f| <= D implies the maximum distance",
                 id="post-max-distance-strengthened"),
    # UNSAFE at zero iterations.  minfd=2, maxfd=0; lx=fx=0, ly=2, fy=0 satisfies the initial
    # condition (ly-fy = 2 >= minfd, (2-2-0)^2 = 0 <= 4) but |l-f|^2 = 4 > maxfd^2 = 0.
    pytest.param("minfd>0 & maxfd>minfd\n", "minfd>0 & maxfd>=0\n",
                 "open", "Init", id="maxfd>minfd-becomes-maxfd>=0"),
    # UNSAFE at zero iterations.  minfd=-1, maxfd=0; lx=fx=ly=fy=0 satisfies the initial
    # condition (0 >= -1, (0+1-0)^2 = 1 <= (0+1)^2) but minfd^2 = 1 > |l-f|^2 = 0.
    pytest.param("minfd>0 & maxfd>minfd\n", "maxfd>minfd\n",
                 "open", "Init", id="minfd>0-dropped"),
    # TRUE but not provable by this script (see the module docstring): cut 4 says the
    # follower is at F when t=0, which is no longer the start of the interval.
    pytest.param("t := 0;", "t := 1;",
                 "open", "cut 4", id="clock-starts-at-1-still-safe"),
    # UNSAFE.  T=1, minfd=1, maxfd=2 (D=1), minr=1/10; leader at (0,1) heading (1,0), lv=1,
    # r=-1/10; follower at P0=(0,0).  Now ldx'=10*ldy, ldy'=10*ldx: (ldx,ldy) =
    # (cosh 10t, sinh 10t) (ldy >= 0 holds) is not a unit vector, and at t=1
    # lx = sinh(10)/10 ~ 1101 > maxfd.
    pytest.param("ldy'=lv*ldx/r", "ldy'=-lv*ldx/r",
                 "open", "cut 1", id="heading-ode-sign-flipped"),
    # UNSAFE.  T=1, minfd=1, maxfd=3 (D=2); leader still at (0,1), follower at (-2,0)
    # ((-2)^2 + 0 = 4 <= 4), fvx = 2 but fx' = -2: at t=1 fx = -4, |l-f| = sqrt(17) > 3.
    pytest.param("fx'=fvx,", "fx'=-fvx,",
                 "open", "cut 4", id="follower-x-ode-sign-flipped"),
]


@pytest.mark.parametrize("old, new, status, where", MUTANTS)
def test_mutant_is_not_proved_and_fails_where_broken(tmp_path, source, proof_module,
                                                     old, new, status, where):
    path = tmp_path / "mutant.kyx"
    path.write_text(mutate(source, old, new), encoding="utf-8")
    result = verify_file(path, None, proof_module, timeout=TIMEOUT)
    assert not result.error, result.error
    assert len(result.entries) == 1
    entry = result.entries[0]
    assert entry.status != "proved", "a mutant was proved"
    assert entry.status == status, (entry.status, entry.message)
    if status == "error":
        assert entry.message.startswith("the proof script stopped"), entry.message
        assert where in entry.message, entry.message
        # everything the script discharged before it stopped is still sound work
        assert all(o.status == "proved" for o in entry.obligations), \
            [(o.label, o.status) for o in entry.obligations if o.status != "proved"]
    else:
        failing = [o for o in entry.obligations if o.status != "proved"]
        assert failing, "status open but every obligation proved"
        assert where in failing[0].label, (failing[0].label, failing[0].reason)


# the proof is computed once and shared with its pinned status (test_statuses.py)
# (with the default budget: a 5 s timeout gives the same z3 resource limit, z3bridge.budget)
@shares_proof(MODEL)
def test_unmutated_model_is_proved():
    result = verified(MODEL, PROOF)
    assert not result.error, result.error
    assert result.status == "proved"
    (entry,) = result.entries
    assert entry.status == "proved", entry.message
    assert entry.obligations
    assert all(o.status == "proved" for o in entry.obligations), \
        [(o.label, o.status, o.reason) for o in entry.obligations if o.status != "proved"]
    labels = [o.label for o in entry.obligations]
    assert any("triangle inequality" in label for label in labels), labels
