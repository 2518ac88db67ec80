"""Mutants of the simple models and of the section 3.1 lemmas: none may be proved, and each
fails where the mutation bites.  Every replacement must occur exactly once in the model text,
so a test cannot silently stop mutating anything."""
from pathlib import Path

import pytest

from dl.verify import load_proof_module, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent

# (model, id, old text, new text, expected substring of the first failing label/message)
MUTANTS = [
    # simple1: the follower copies the leader's velocity at every step
    ("simple1", "velocity-off-by-constant", "fvx := lvx;", "fvx := lvx+1;", "dI step"),
    # a follower that does not copy the leader's y velocity drifts away
    ("simple1", "copies-wrong-component", "fvy := lvy;", "fvy := lvx;", "dI step"),
    ("simple1", "no-copy-at-all", "fvx := lvx; fvy := lvy; ", "", "dI step"),
    ("simple1", "band-not-initially", "& minfd^2 <= (lx-fx)^2 + (ly-fy)^2 & (lx-fx)^2",
     "& (lx-fx)^2", "Init"),
    ("simple1", "post-too-strong", "] (minfd^2 <= (lx-fx)^2", "] (maxfd^2 <= (lx-fx)^2", "Post"),
    ("simple1", "follower-moves-twice-as-fast", "fx' = fvx", "fx' = 2*fvx", "dI step"),
    ("simple1", "leader-ode-uses-other-velocity", "ly' = lvy", "ly' = lvx", "dI step"),
    ("simple1", "band-upper-bound-dropped", "& (lx-fx)^2 + (ly-fy)^2 <= maxfd^2\n  ->",
     "\n  ->", "Init"),
    # simple2: equal initial velocities, no control
    ("simple2", "velocities-not-equal-initially", "& fvx = lvx & fvy = lvy", "& fvx = lvx",
     "Init"),
    ("simple2", "follower-x-velocity-off", "& fvx = lvx & fvy", "& fvx = lvx+1 & fvy", "Init"),
    ("simple2", "band-lower-bound-not-initially", "& minfd^2 <= (lx-fx)^2 + (ly-fy)^2 & (lx-fx)^2",
     "& (lx-fx)^2", "Init"),
    ("simple2", "follower-y-ode-flipped", "fy' = fvy", "fy' = -fvy", "cut 1"),
    ("simple2", "leader-accelerates", "lx' = lvx,", "lx' = lvx + t,", "cut 1"),
    ("simple2", "post-too-strong", "] (minfd^2 <= (lx-fx)^2", "] (maxfd^2 <= (lx-fx)^2", "Post"),
    ("simple2", "upper-bound-not-initially", "& (lx-fx)^2 + (ly-fy)^2 <= maxfd^2\n  ->",
     "\n  ->", "Init"),
    ("simple2", "minfd-may-be-negative", "0 < minfd & minfd <= maxfd & T > 0\n  & fvx",
     "minfd <= maxfd & T > 0\n  & fvx", "Init"),
]


def _run(tmp_path, model, old, new, timeout=5):
    source = (ROOT / "models" / f"{model}.kyx").read_text()
    assert source.count(old) == 1, f"mutation text {old!r} must occur exactly once"
    mutated = source.replace(old, new)
    assert mutated != source
    path = tmp_path / f"{model}.kyx"
    path.write_text(mutated)
    proof = ROOT / "proofs" / f"{model}.py"
    module = load_proof_module(proof) if proof.exists() else None
    return verify_file(path, proof_module=module, timeout=timeout)


@pytest.mark.parametrize("model, name, old, new, where", MUTANTS,
                         ids=[f"{m[0]}-{m[1]}" for m in MUTANTS])
def test_mutant_is_not_proved(tmp_path, model, name, old, new, where):
    result = _run(tmp_path, model, old, new)
    assert not result.error, result.error
    for entry in result.entries:
        assert entry.status != "proved", f"mutant {name} must not be proved"
        failing = [o.label for o in entry.obligations if o.status != "proved"]
        assert failing or entry.message
        first = failing[0] if failing else entry.message
        assert where in first or where in entry.message, (first, entry.message)


LEMMA_MUTANTS = [
    ("circles-too-close", "minfd > radF + radL\n", "minfd >= radF\n"),
    ("distance-not-assumed", "& (lx-fx)^2 + (ly-fy)^2 >= minfd^2\n", "\n"),
    ("obstacle-buffer-too-small", "& bufferL > maxfd + radF\n", "& bufferL > maxfd\n"),
    ("follower-not-near-leader", "& (lx-fx)^2 + (ly-fy)^2 <= maxfd^2\n  ->\n  \\forall px \\forall py \\forall dfo",
     "\n  ->\n  \\forall px \\forall py \\forall dfo"),
    ("centre-lemma-strict-bound-too-strong", "(fx-ox)^2 + (fy-oy)^2 > (bufferL - maxfd)^2",
     "(fx-ox)^2 + (fy-oy)^2 > bufferL^2"),
    ("disc-lemma-radius-ignored", "> (dF - radF)^2 )", "> dF^2 )"),
    ("obstacle-not-far", "& (lx-ox)^2 + (ly-oy)^2 > bufferL^2\n  & (lx-fx)^2 + (ly-fy)^2 <= maxfd^2\n  ->\n  (fx",
     "& (lx-fx)^2 + (ly-fy)^2 <= maxfd^2\n  ->\n  (fx"),
    ("disc-radius-negative-allowed", "radF >= 0 & dF > radF", "dF > radF"),
]


@pytest.mark.parametrize("name, old, new", LEMMA_MUTANTS, ids=[m[0] for m in LEMMA_MUTANTS])
def test_bounding_circle_mutant_is_not_proved(tmp_path, name, old, new):
    # the unmutated entries must still be proved: give z3 room on a loaded machine
    result = _run(tmp_path, "bounding_circles", old, new, timeout=20)
    assert not result.error, result.error
    statuses = [e.status for e in result.entries]
    assert statuses.count("proved") == len(statuses) - 1, \
        f"exactly the mutated entry must fail: {statuses}"
