"""The intermediate model without ``ldy>=0``, follower chasing L - minfd*H, with the STRONGER
turn bound minr >= maxfd + minfd, and with the weaker minr^2 >= maxfd^2 - minfd^2
(models/intermediate_turn_bound_strong.kyx, two entries): both proved safe by
proofs/intermediate_turn_bound_strong.py (docs/intermediate_variants.md, "The stronger turn
bound").

* both proofs close, every obligation by z3;
* 12 mutants of the first entry, run through the real proof script: none is proved, each
  fails where the mutation bites (first obligation not proved, or the fact the script misses);
* the same proof with the old bound minr >= maxfd-minfd (the known-unsafe model) fails
  exactly at the one lemma that derives the bound it uses;
* simulation evidence with fixed seeds: adversarial runs, also with constants on the
  boundary minr = maxfd + minfd, find no violation.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from conftest import shares_proof, verified
from dl.parse import parse_archive
from dl.sim.simulate import simulate
from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "intermediate_turn_bound_strong.kyx"
PROOF = ROOT / "proofs" / "intermediate_turn_bound_strong.py"
TIMEOUT = 10   # generous: a loaded CI machine must not turn a proved obligation into a timeout
STRONG = "Follow the leader/Turn bound minr >= maxfd+minfd, chase behind the heading"
WEAK = "Follow the leader/Turn bound minr^2 >= maxfd^2-minfd^2, chase behind the heading"
LAST = "(l-f).h = |r|*|sin| + minfd*cos + (1-s)*((a-minfd)*cos + b*sin) >= minfd"


# the proof is computed once and shared with its pinned status (test_statuses.py)
@shares_proof(MODEL)
def test_both_turn_bounds_are_proved():
    result = verified(MODEL, PROOF, timeout=TIMEOUT)
    assert not result.error, result.error
    by_name = {e.name: e for e in result.entries}
    assert set(by_name) == {STRONG, WEAK}
    for entry in by_name.values():
        assert entry.status == "proved", entry.message
        assert entry.obligations and all(o.status == "proved" for o in entry.obligations)
        labels = " | ".join(o.label for o in entry.obligations)
        for step in ["cut 5: the centre", "cut 6", "cut 7", "cut 8", "cut 9", LAST]:
            assert step in labels, step
    # the second entry really has the weaker bound, and the first implies it
    text = MODEL.read_text(encoding="utf-8")
    assert text[text.index(f'"{WEAK}"'):].count("minr^2>=maxfd^2-minfd^2") == 1
    assert text[text.index(f'"{STRONG}"'):text.index(f'"{WEAK}"')].count("minr>=maxfd+minfd") == 1


# (id, old, new, where).  `where` is in the label of the first obligation not proved, or in
# the message of a proof script that stopped.
MUTANTS = [
    # the known-unsafe model (docs/intermediate_variants.md, counterexample T=1, minfd=10,
    # maxfd=11, minr=1); see also test_old_turn_bound_fails_where_the_bound_is_used
    ("old-turn-bound", "minr>=maxfd+minfd", "minr>=maxfd-minfd", "Init › minr >= maxfd + minfd"),
    # UNSAFE: the leader outruns the follower (maximum distance)
    ("speed-bound-doubled", "lv<=(maxfd-minfd)/T}", "lv<=2*(maxfd-minfd)/T}",
     "Step › cut 4: |l-L| <= D*t/T"),
    # UNSAFE: the leader backs into a follower exactly minfd behind
    ("domain-drops-lv>=0", "& t<=T & lv>=0 & lv<=", "& t<=T & lv<=", "Step › cut 4: |l-L| <= D*t/T"),
    # UNSAFE: chasing the leader itself reaches a stopped leader at t=T
    ("chase-the-leader", "fvx := (lx-minfd*ldx-fx)/T; fvy := (ly-minfd*ldy-fy)/T;",
     "fvx := (lx-fx)/T; fvy := (ly-fy)/T;", "fvx = (lx - minfd*ldx - fx)/T is not in the context"),
    # UNSAFE: chasing the point minfd below the leader (the intermediate model's P0) without
    # ldy>=0: a still leader heading (1,0), follower at L-(minfd,0): |l-f| = minfd/sqrt(2) at s=1/2
    ("chase-below-the-leader", "fvx := (lx-minfd*ldx-fx)/T; fvy := (ly-minfd*ldy-fy)/T;",
     "fvx := (lx-fx)/T; fvy := (ly-minfd-fy)/T;",
     "fvx = (lx - minfd*ldx - fx)/T is not in the context"),
    # UNSAFE: an interval of 2T overshoots P0 onto a still leader
    ("interval-2T", "& t<=T &", "& t<=2*T &", "t <= T is not in the context"),
    # r = 0 allowed: the ODE divides by r
    ("turn-radius-may-be-0", "?r>=minr | r<=-minr", "?r>=0 | r<=0",
     "r >= minr | r <= -minr is not in the context"),
    # UNSAFE at zero iterations (f = l is allowed when maxfd >= 2*minfd)
    ("init-drops-behind", "  & (lx-fx)*ldx+(ly-fy)*ldy>=minfd\n", "",
     "Init › (lx - fx)*ldx + (ly - fy)*ldy >= minfd"),
    # FALSE at zero iterations (follower exactly minfd behind)
    ("post-strengthened", "] (minfd^2<=", "] ((minfd+1)^2<=", "Post › Post (minfd + 1)^2"),
    # UNSAFE: the follower drifts sideways by 1 per unit time
    ("fvx-off-by-1", "fvx := (lx-minfd*ldx-fx)/T;", "fvx := (lx-minfd*ldx-fx)/T+1;",
     "fvx = (lx - minfd*ldx - fx)/T is not in the context"),
    # UNSAFE: heading (0,0) allowed: a still leader, P0 = L, the follower drives onto it
    ("init-heading-not-unit", "& lv>=0 & ldx^2+ldy^2=1\n", "& lv>=0 & ldx^2+ldy^2<=1\n",
     "ldx^2 + ldy^2 = 1 is not in the context"),
    # UNSAFE: with t = -1 initially the first interval lasts 1+T and overshoots P0
    ("clock-never-reset", "     t := 0;\n", "", "Step › cut 2: time runs forward › dI init"),
]


# the mutants whose failure is found only after the whole proof ran (about 4 CPU-seconds each)
# are a long campaign (-m slow); the default run keeps the others, of both kinds (an obligation
# that fails: speed-bound-doubled, domain-drops-lv>=0; a script that stops: the rest)
SLOW_MUTANTS = {"old-turn-bound", "init-drops-behind", "post-strengthened", "clock-never-reset"}


@pytest.mark.parametrize("old, new, where", [
    pytest.param(*m[1:], id=m[0], marks=pytest.mark.slow if m[0] in SLOW_MUTANTS else ())
    for m in MUTANTS])
def test_mutant_is_not_proved(tmp_path, old, new, where):
    text = MODEL.read_text(encoding="utf-8")
    cut = text.index(f'ArchiveEntry "{WEAK}"')
    first = text[:cut]                       # the header and the first entry (STRONG)
    assert first.count(old) == 1, f"mutation target {old!r} occurs {first.count(old)} times"
    path = tmp_path / "mutant.kyx"
    path.write_text(first.replace(old, new), encoding="utf-8")
    result = verify_file(path, None, load_proof_module(PROOF), timeout=TIMEOUT)
    assert not result.error, result.error
    (entry,) = result.entries
    assert entry.status != "proved", "a mutant was proved"
    failing = [o for o in entry.obligations if o.status != "proved"]
    if failing:
        assert where in failing[0].label, failing[0].label
    else:
        assert entry.status == "error" and entry.message.startswith("the proof script stopped")
        assert where in entry.message, entry.message


def test_old_turn_bound_fails_where_the_bound_is_used():
    """The same proof for the known-unsafe model (minr >= maxfd-minfd): everything closes but
    the one lemma deriving minr^2 >= maxfd^2 - minfd^2 from the turn bound."""
    from dl.parse import parse_archive as parse
    from dl.verify import verify_entry
    old = "minr>=maxfd-minfd"
    module = load_proof_module(PROOF)
    text = MODEL.read_text(encoding="utf-8")
    first = text[:text.index(f'ArchiveEntry "{WEAK}"')].replace("minr>=maxfd+minfd", old)
    (entry,) = parse(first)
    result = verify_entry(entry, module.make_proof(old), "script", timeout=TIMEOUT)
    assert result.status != "proved", result.message
    failing = [o for o in result.obligations if o.status != "proved"]
    assert [o.label for o in failing] == ["Step › the turn bound: minr^2 >= maxfd^2 - minfd^2"]


# Simulation evidence (not a proof): adversarial runs with fixed seeds.  The second problem
# pins the constants to the boundary of the turn bound, minr = maxfd + minfd, with a large
# minfd (the regime of the old model's counterexample, minfd = 10, maxfd = 11).
# The third pins the WEAK entry to its boundary minr = sqrt(maxfd^2-minfd^2) = 4.
PINS = [(STRONG, ""), (STRONG, "T=1 & minfd=10 & maxfd=11 & minr=21 & "),
        (WEAK, "T=1 & minfd=3 & maxfd=5 & minr=4 & ")]


# about 6-9 CPU-seconds each: the default run keeps the boundary of the strong bound (the
# regime of the old model's counterexample), -m slow runs the other two
@pytest.mark.parametrize("name, pin", [
    pytest.param(*p, id=i, marks=() if i == "boundary-strong" else pytest.mark.slow)
    for p, i in zip(PINS, ["random-constants", "boundary-strong", "boundary-weak"])])
def test_adversarial_simulation_finds_no_violation(name, pin):
    text = MODEL.read_text(encoding="utf-8")
    text = text[text.index(f'ArchiveEntry "{name}"'):]
    text = text.replace("  A>0 & B>0 & T>0", "  " + pin + "A>0 & B>0 & T>0", 1)
    entry = parse_archive(text).entries[0]
    assert entry.name == name
    res = simulate(entry, runs=8, steps=4, seed=3, strategy="adversarial")
    assert res.runs == 8 and res.abandoned == 0
    assert res.counterexample is None
    assert res.worst_margin >= -1e-9, res.worst_margin
