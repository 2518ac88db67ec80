"""S1, the sampled 2D follower (issue #23; docs/complete2d.md section 4):
models/complete2d_sampled.kyx, proved by proofs/complete2d_sampled.py.

* both entries are proved, every obligation through the kernel; entry #1 fixes the numbers
  V = 1, A = B = 1, T = 1/10 and a follower no stronger than the leader (FA = A = B);
* no follower state in the evolution domain: only the clock and the leader's own constraints;
* not vacuous: an exact state satisfies each precondition (the follower stopped and facing
  sideways), and simulated runs let time advance, the follower turning and following;
* mutants by exact textual replacement: none is proved, each fails at the obligation its
  change breaks; the two that really leave the velocity box are refuted by certified runs.

Which mutants are really unsafe, and why:
  accel-not-sized       ahy := Ah at hvy = V: h's velocity leaves the box at once (certified).
  period-doubled        the step is sized for T but held up to 2T: it overshoots (certified).
  accel-sized-for-half-the-period   2*(V-hvy)/T: overshoots V by up to (V-hvy) at t = T.
  brake-not-sized       the mirror image of accel-not-sized.
  leader-approach-doubled  the leader may come back at 2Vb: Lo against Vb is too short.
  box-ignores-eps       as in complete2d.kyx: f is eps farther than h.
Mutants that break the argument but are not claimed unsafe: accel-sized-for-twice-the-period
(a gentler step: Hi is no longer kept exactly), test-forgets-the-last-step,
envelope-without-the-last-step and window-of-the-continuous-follower (the T-terms of the sampled
approach dropped), drive-accel-too-weak (the drive bound is sufficient, not claimed tight).
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive
from dl.semantics import free_vars
from dl.sim.certify import certified_falsify
from dl.sim.simulate import simulate
from dl.syntax import Box, Imply, Loop, ODE, Program
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "complete2d_sampled.kyx"
PROOF = ROOT / "proofs" / "complete2d_sampled.py"
TIMEOUT = 10
GENERIC, LEADERS_UNITS = 0, 1


@pytest.fixture(scope="module")
def proof_module():
    return load_proof_module(PROOF)


@pytest.fixture(scope="module")
def source() -> str:
    return MODEL.read_text(encoding="utf-8")


def entries(text: str):
    return parse_archive(text, str(MODEL)).entries


# the proof is computed once and shared with its pinned status (test_statuses.py)
@shares_proof(MODEL)
def test_both_entries_are_proved():
    result = verified(MODEL, PROOF, timeout=TIMEOUT)
    assert [e.status for e in result.entries] == ["proved", "proved"], \
        [e.message for e in result.entries]
    for e in result.entries:
        assert all(o.status == "proved" for o in e.obligations)
        assert len(e.obligations) >= 150


def _odes(p):
    """The ODEs of a program (its statements are Compose, Choice, Loop, atoms)."""
    if isinstance(p, ODE):
        yield p
    for child in ("first", "second", "left", "right", "body"):
        if isinstance(getattr(p, child, None), Program):
            yield from _odes(getattr(p, child))


def _ode(problem) -> ODE:
    loop = problem.right
    assert isinstance(loop, Box) and isinstance(loop.program, Loop)
    (ode,) = _odes(loop.program)
    return ode


@pytest.mark.parametrize("index", [GENERIC, LEADERS_UNITS])
def test_no_follower_state_in_the_domain(source, index):
    """The evolution domain reads the clock and the leader only: the follower cannot end an
    interval, so it is purely time-triggered (and time reaches T whenever the leader's own
    constraints let it: docs/complete2d.md section 4)."""
    ode = _ode(entries(source)[index].expanded_problem())
    assert free_vars(ode.domain) == {"t", "T", "lv", "V", "ldy", "Vb"}
    # ... and the box and the drive limits are in the postcondition, to be proved
    post = str(entries(source)[index].expanded_problem().right.body)
    for fact in ("fv*fdy + eps*w*fdx <= V", "-V <= fv*fdx - eps*w*fdy", "w^2 <= Wmax^2",
                 "^2 <= FA^2", "fv^2 <= 2*V^2"):
        assert fact in post, fact


# entry #0 at T = V = Ah = 1, Vb = 0, eps = 1/2, minfd = 1; the windows as small as the
# conditions allow: 2*(Gy-3/2) = 15, Gx = 6 = 2*3; (maxfd-1/2)^2 = 529/4 >= 117
PIN = {"A": 1, "B": 1, "T": 1, "minr": 1, "V": 1, "Vb": 0, "Ah": 1, "eps": Fraction(1, 2),
       "FA": 6, "AW": 8, "Wmax": 3, "Gx": 6, "Gy": 9, "minfd": 1, "maxfd": 12}
# the leader 4 ahead driving up; the follower stopped, facing sideways
START = {"lx": 0, "ly": 4, "lv": 1, "ldx": 0, "ldy": 1, "fx": 0, "fy": 0, "fv": 0, "w": 0,
         "fdx": 1, "fdy": 0, "ahx": 0, "ahy": 0}
# entry #1's own numbers (its precondition fixes them)
PIN1 = {"A": 1, "B": 1, "T": Fraction(1, 10), "minr": 1, "V": 1, "Vb": 1, "Ah": Fraction(1, 4),
        "eps": 4, "FA": 1, "AW": Fraction(3, 16), "Wmax": Fraction(1, 2), "Gx": Fraction(22, 5),
        "Gy": Fraction(137, 10), "minfd": 1, "maxfd": Fraction(92, 5)}
# the leader at (4,10) driving up; the follower stopped at the origin facing east, h = (4,0)
START1 = {**START, "lx": 4, "ly": 10}
ELSE = {"hx": 0, "hy": 0, "hvx": 0, "hvy": 0, "la": 0, "r": 1, "t": 0}


@pytest.mark.parametrize("index,pin,start", [(GENERIC, PIN, START),
                                             (LEADERS_UNITS, PIN1, START1)])
def test_the_precondition_has_an_exact_witness(source, index, pin, start):
    problem = entries(source)[index].expanded_problem()
    assert isinstance(problem, Imply)
    env = {k: Fraction(v) for k, v in {**pin, **start, **ELSE}.items()}
    assert eval_formula(problem.left, env) is True


def test_the_leaders_units_entry_fixes_its_numbers(source):
    """Entry #1's precondition admits exactly PIN1 as its parameters: its follower has the
    leader's acceleration bound, and the band is [1, 92/5]."""
    problem = entries(source)[LEADERS_UNITS].expanded_problem()
    env = {k: Fraction(v) for k, v in {**PIN1, **START1, **ELSE}.items()}
    for name in PIN1:
        if name == "minr":
            continue
        moved = {**env, name: env[name] + Fraction(1, 1000)}
        assert eval_formula(problem.left, moved) is False, name


def pinned(source: str, index: int = GENERIC, replacements: dict[str, str] | None = None,
           state: dict | None = None, pin: dict | None = None):
    """Entry ``index`` with the constants (``pin``, default PIN for the generic entry) and the
    initial ``state`` fixed by equations in the antecedent, and ``replacements`` made."""
    pin = PIN if pin is None and index == GENERIC else (pin or {})
    fixed = " & ".join(f"{k}={v}" for k, v in {**pin, **(state or {})}.items())
    text = source
    for a, b in (replacements or {}).items():
        assert text.count(a) == 2, a          # once per entry
        text = text.replace(a, b)
    if fixed:
        old = "Problem\n  A>0" if index == GENERIC else "Problem\n  /*"
        assert text.count(old) == 1
        text = text.replace(old, f"Problem\n  {fixed}\n  & A>0" if index == GENERIC
                            else f"Problem\n  {fixed} &\n  /*")
    return entries(text)[index]


CRUISE = {"la := *; ?-B<=la & la<=A;": "la := 0;", "r := *; ?r>=minr | r<=-minr;": "r := 1000;"}


def test_the_follower_turns_in_place_and_follows(source):
    """Entry #1 (the follower no stronger than the leader), from the sideways standstill behind
    a leader cruising up at V: time advances, the follower turns (its heading gets a positive
    y-component) and drives up, inside the band."""
    entry = pinned(source, LEADERS_UNITS, CRUISE, START1)
    result = simulate(entry, runs=1, steps=150, seed=0, strategy="random")
    (trace,) = result.samples
    assert result.counterexample is None and result.worst_margin >= 0
    assert trace.duration > 5
    assert max(p.state["fdy"] for p in trace.points) > 0.5
    end = trace.end_state
    # with Ah = 1/4 it gains speed slowly: after about 10 s it drives up at more than half V
    # and has covered more than 30% of the leader's way
    assert end["fv"] * end["fdy"] > 0.5
    assert end["fy"] > 0.3 * (end["ly"] - START1["ly"]) > 0
    for p in trace.points:
        d2 = (p.state["lx"] - p.state["fx"]) ** 2 + (p.state["ly"] - p.state["fy"]) ** 2
        assert 1 - 1e-9 <= d2 <= (92 / 5) ** 2 + 1e-9


def test_the_adversary_finds_no_violation(source):
    result = simulate(pinned(source), runs=2, steps=6, seed=0, strategy="adversarial")
    # the worst margin is a floating-point figure: at the band's edge it carries rounding
    # (-1.4e-10 once the simulator's min/max changed); a real violation is far larger
    assert result.runs == 2 and result.counterexample is None and result.worst_margin >= -1e-6
    assert any(tr.duration > 0 for tr in result.samples)


MUTANTS = [
    ("accel-not-sized", "ahy := min(Ah,(V-hvy)/T);", "ahy := Ah;",
     "y accelerate › the step's size"),
    ("brake-not-sized", "ahx := -min(Ah,(hvx+V)/T);", "ahx := -Ah;", "x brake › the step's size"),
    ("accel-sized-for-half-the-period", "ahy := min(Ah,(V-hvy)/T);",
     "ahy := min(Ah,2*(V-hvy)/T);", "y accelerate › the step's size"),
    ("accel-sized-for-twice-the-period", "ahy := min(Ah,(V-hvy)/T);",
     "ahy := min(Ah,(V-hvy)/(2*T));", "y accelerate › the step's size"),
    ("period-doubled", "       & t<=T & 0<=lv", "       & t<=2*T & 0<=lv",
     "y accelerate › h's velocity stays in the box"),
    ("leader-approach-doubled", "& t<=T & 0<=lv & lv<=V & lv*ldy>=-Vb}",
     "& t<=T & 0<=lv & lv<=V & lv*ldy>=-2*Vb}", "cut 2: the leader's displacement"),
    # the mutated test is not the one the argument knows: where it holds, the branch is argued
    # by its step (accelerate), and Lo at the end, which needs the model's test, stays open
    ("test-forgets-the-last-step", ">=(hvy+Vb+Ah*T)^2+2*Ah*T*(hvy+Vb+Ah*T)) {",
     ">=(hvy+Vb+Ah*T)^2) {", "y accelerate › Lo at the end"),
    ("window-of-the-continuous-follower", "2*Ah*(Gy-minfd-eps)>=(V+Vb+2*Ah*T)*(V+Vb+4*Ah*T)",
     "2*Ah*(Gy-minfd-eps)>=(V+Vb+2*Ah*T)^2", "y brake › the design lemma"),
    ("envelope-without-the-last-step",
     "  & 2*Ah*(Gx-(lx-(fx+eps*fdx)))>=(V-(fv*fdx-eps*w*fdy))^2+2*Ah*T*(V-(fv*fdx-eps*w*fdy))\n",
     "  & 2*Ah*(Gx-(lx-(fx+eps*fdx)))>=(V-(fv*fdx-eps*w*fdy))^2\n", "Init"),
    ("box-ignores-eps", "& Gx^2+Gy^2<=(maxfd-eps)^2\n", "& Gx^2+Gy^2<=maxfd^2\n",
     "Post: |l-h| <= maxfd-eps"),
    ("drive-accel-too-weak", "& FA*eps>=2*V^2+2*Ah*eps", "& FA*eps>=V^2+2*Ah*eps",
     "drive: |fa| <= FA"),
]
# a mutant re-runs the whole proof of entry #0 (about 3 CPU-seconds): the suite keeps the ones
# that are really unsafe; `pytest -m slow` runs them all
IN_SUITE = ("accel-not-sized", "period-doubled", "leader-approach-doubled", "box-ignores-eps")


def _generic_only(text: str) -> str:
    """The archive with entry #0 alone (a mutant's target occurs once per entry)."""
    second = text.index('ArchiveEntry "Complete 2D/Sampled follower with the leader')
    return text[:second]


@pytest.mark.parametrize("name,old,new,label", [
    pytest.param(*m, id=m[0], marks=() if m[0] in IN_SUITE else pytest.mark.slow)
    for m in MUTANTS])
@shares_proof(MODEL)
def test_mutant_is_not_proved(tmp_path, proof_module, source, name, old, new, label):
    text = _generic_only(source)
    assert text.count(old) == 1, f"mutation target {old!r} occurs {text.count(old)} times"
    path = tmp_path / f"{name}.kyx"
    path.write_text(text.replace(old, new), encoding="utf-8")
    (entry,) = verify_file(path, proof_module=proof_module, timeout=TIMEOUT).entries
    assert entry.status == "open", (entry.status, entry.message)
    failing = [o for o in entry.obligations if o.status != "proved"]
    assert failing, entry.message
    assert label in failing[0].label, failing[0].label


def test_enough_mutants():
    assert len(MUTANTS) >= 8 and len({m[0] for m in MUTANTS}) == len(MUTANTS)


# h moving up at V (or just below), the leader far ahead: the accelerate test holds
AT_THE_EDGE = {**START1, "lx": 0, "ly": Fraction(353, 20), "fdx": 0, "fdy": 1}


@pytest.mark.parametrize("name,speed,runs", [("accel-not-sized", 1, 3),
                                             ("period-doubled", Fraction(99, 100), 10)])
def test_unsafe_mutant_is_refuted_by_a_certified_run(source, name, speed, runs):
    """Entry #1 with the mutation, from h moving up at ``speed``: a run leaves the velocity box
    of the postcondition, certified (exact discrete steps, validated ODE enclosures, the
    precondition exact)."""
    (old, new) = next((m[1], m[2]) for m in MUTANTS if m[0] == name)
    entry = pinned(source, LEADERS_UNITS, {old: new}, {**AT_THE_EDGE, "fv": speed})
    out = certified_falsify(entry.expanded_problem(), runs=runs, steps=4, seed=0,
                            strategies=("random",))
    assert out.certified, out.message
    # ... and the same start is safe for the model itself
    safe = pinned(source, LEADERS_UNITS, None, {**AT_THE_EDGE, "fv": speed})
    result = simulate(safe, runs=runs, steps=4, seed=0, strategy="random")
    # h's velocity runs along the box's edge (hvy = V): the margin is 0 up to rounding
    assert result.counterexample is None and result.worst_margin > -1e-9


@pytest.mark.slow
def test_the_domain_box_masks_a_broken_controller(tmp_path):
    """Why S1 exists: in models/complete2d.kyx, whose velocity box is in the ODE domain, the
    controller that accelerates at the box's edge (ahy := Ah even at hvy = V) is still PROVED —
    time simply stops there.  In S1 the same change (accel-not-sized) is open and refuted."""
    model = ROOT / "models" / "complete2d.kyx"
    text = model.read_text(encoding="utf-8")
    old = "if (hvy<V) { ahy := Ah; } else { ahy := 0; }"
    assert text.count(old) == 1
    path = tmp_path / "keeps-accelerating.kyx"
    path.write_text(text.replace(old, "ahy := Ah;"), encoding="utf-8")
    (entry,) = verify_file(path, proof_module=load_proof_module(ROOT / "proofs" / "complete2d.py"),
                           timeout=TIMEOUT).entries
    assert entry.status == "proved", entry.message
