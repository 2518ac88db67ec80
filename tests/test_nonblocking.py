"""dl.vacuity.nonblocking: the kernel proof that a loop's ODE can run until the next decision
(issue #22, 1e) — on our models (statuses pinned) and on planted models that time-lock."""
from __future__ import annotations

from pathlib import Path

import pytest

from dl.chain.model import chain_text
from dl.kernel import Sequent, replay
from dl.parse import parse_archive, parse_formula
from dl.vacuity.nonblocking import NOT_SHOWN, PROVED, NonBlocking, nonblocking

ROOT = Path(__file__).resolve().parent.parent


def _problems(text: str) -> list:
    return [e.expanded_problem() for e in parse_archive(text, filename="t.kyx").entries]


def _check(result: NonBlocking) -> None:
    """A "proved" is a kernel proof, with no open premise, of exactly the formula in detail."""
    if result.status == PROVED:
        p = result.provable
        assert p.proved and len(p.conclusion.succ) == 1 and not p.conclusion.ante
        assert str(p.conclusion.succ[0]) == result.detail
        assert replay(p.conclusion, p.steps).proved
    else:
        assert result.provable is None and result.detail


# what each model's entries come out as, in file order, and the form of the formula proved
MODELS = {
    "simple1": ["direct"],
    "simple2": ["direct"],
    # a braking follower stops (fv = 0, the domain's fv >= 0) before T: the model ends the
    # period there by design, so "t >= T" is false, not merely unproved
    "complete1d": [NOT_SHOWN],
    "complete1d_necessary": [NOT_SHOWN, NOT_SHOWN],      # no loop
    # the leader on arcs has no polynomial solution; its own domain may stop it, and what is
    # proved is that the follower never stops time before the leader does
    "intermediate": ["environment"],
    "intermediate_turn_bound": ["environment"],
    "intermediate_turn_bound_strong": ["environment", "environment"],
    "intermediate_two_triggers": [NOT_SHOWN],            # the ODE is inside an inner loop
    # accelerating below the velocity limit, which is in the domain: the limit is not kept
    # all period, so the period can end before T (the time-lock issue #22 reports)
    "complete2d_accel": [NOT_SHOWN],
    "bounding_circles": [NOT_SHOWN] * 4,                  # lemmas, no loop
}


def _form(result: NonBlocking) -> str:
    if result.status != PROVED:
        return result.status
    return "environment" if "(<{" in result.detail else "direct"


@pytest.mark.parametrize("name", MODELS)
def test_our_models(name):
    results = [nonblocking(p, 10.0) for p in _problems((ROOT / "models" / f"{name}.kyx").read_text())]
    for r in results:
        _check(r)
    assert [_form(r) for r in results] == MODELS[name], [r.detail for r in results]
    if name == "complete1d":             # the reason names the atom and a counterexample
        assert "fv >= 0" in results[0].detail and "counterexample" in results[0].detail


@pytest.mark.parametrize("n", [1, 2, 3])
def test_chain(n):
    (r,) = [nonblocking(p, 10.0) for p in _problems(chain_text(n))]
    _check(r)
    assert _form(r) == "environment", r.detail


def test_chain_of_differential_drive_followers_is_not_shown():
    # a follower's heading rotates (fx' = fv*fdx): not affine, so its existence for the
    # whole period is not shown by these rules
    from dl.chain.model2d import chain_text as chain2d_text
    (r,) = [nonblocking(p, 10.0) for p in _problems(chain2d_text(1))]
    _check(r)
    assert r.status == NOT_SHOWN and "not affine" in r.detail


# ───────────────────────────── planted models ─────────────────────────────

def _entry(problem: str) -> str:
    return f'ArchiveEntry "planted"\nProblem\n{problem}\nEnd.\nEnd.\n'


LEADER = "la := *; ?-B<=la & la<=A; "
PLANTED = {
    # accelerates at its velocity limit: the domain fv <= V stops time (issue #22's trap)
    "keeps accelerating": (
        "A>0 & T>0 & V>0 & fv<=V -> [{fa := A; t := 0; {f'=fv, fv'=fa, t'=1 & t<=T & fv<=V}}*"
        "@invariant(fv<=V)]true", NOT_SHOWN),
    # holds the limit when a full step would pass it: never blocks
    "saturates": (
        "A>0 & T>0 & V>0 & fv<=V -> [{{?fv+A*T<=V; fa := A; ++ ?fv+A*T>V; fa := 0;} t := 0;"
        " {f'=fv, fv'=fa, t'=1 & t<=T & fv<=V}}*@invariant(fv<=V)]true", "direct"),
    # the leader's own domain 0 <= lv may stop it; the follower's motion never does
    "leader may stop": (
        "A>0 & B>0 & T>0 & 0<=lv -> [{" + LEADER + "fv := lv; t := 0;"
        " {l'=lv, lv'=la, f'=fv, t'=1 & t<=T & 0<=lv}}*@invariant(0<=lv)]true", "environment"),
    # the follower always brakes: its domain fv >= 0 stops time before the leader's does
    "follower brakes to a stop": (
        "A>0 & B>0 & T>0 & 0<=lv & 0<=fv -> [{" + LEADER + "fa := -B; t := 0;"
        " {l'=lv, lv'=la, f'=fv, fv'=fa, t'=1 & t<=T & 0<=lv & 0<=fv}}*@invariant(0<=lv & 0<=fv)]true",
        NOT_SHOWN),
    # the follower's choice written nondeterministically: its motion counts as the
    # environment's, and with the leader's that is every equation — no environment form, so
    # its time-lock at fv = V is not excused
    "nondeterministic controller": (
        "A>0 & B>0 & T>0 & V>0 & 0<=lv & fv<=V -> [{" + LEADER + "fa := *; ?(fv<V -> fa=A) & (fv>=V -> fa=A);"
        " t := 0; {l'=lv, lv'=la, f'=fv, fv'=fa, t'=1 & t<=T & 0<=lv & fv<=V}}*"
        "@invariant(0<=lv & fv<=V)]true", NOT_SHOWN),
    # a choice whose test reads a state it does not drive (the leader's choice reads the
    # follower's speed) is the controller's: no environment form
    "choice reads the plant": (
        "A>0 & B>0 & T>0 & 0<=fv -> [{la := *; ?(fv>0 -> la=0); fa := -B; t := 0;"
        " {l'=lv, lv'=la, f'=fv, fv'=fa, t'=1 & t<=T & 0<=fv}}*@invariant(0<=fv)]true", NOT_SHOWN),
    # a leader choice overwritten by an assignment is no choice
    "overwritten choice": (
        "A>0 & T>0 & V>0 & fv<=V -> [{fa := *; fa := A; t := 0; {f'=fv, fv'=fa, t'=1 & t<=T & fv<=V}}*"
        "@invariant(fv<=V)]true", NOT_SHOWN),
    # a domain false at the start: not even a run of length zero
    "domain false at the start": (
        "T>0 -> [{t := 0; {t'=1 & t<=T & t>=1}}*]true", NOT_SHOWN),
    # a strict clock bound t < T is not the clock bound t <= T: no formula to prove
    "no clock bound": ("T>0 -> [{t := 0; {t'=1 & t<T}}*]true", NOT_SHOWN),
    # a choice whose tests contradict each other is no path; the other one runs
    "impossible branch": (
        "T>0 & x>0 -> [{{?x<0; t := T+1; ++ ?x>0; t := 0;} {t'=1 & t<=T}}*]true", "direct"),
    # x'=x^2 blows up before T when x > 1/T: the clock alone says nothing (and x's equation
    # may not be dropped: it is not affine)
    "blow-up": ("T>0 & x>0 -> [{t := 0; {x'=x^2, t'=1 & t<=T}}*]true", NOT_SHOWN),
    "blow-up in the domain": (
        "T>0 & x>0 -> [{t := 0; {x'=x^2, t'=1 & t<=T & x<=2*x}}*]true", NOT_SHOWN),
}


@pytest.mark.parametrize("name", PLANTED)
def test_planted(name):
    text, expected = PLANTED[name]
    (r,) = [nonblocking(p, 10.0) for p in _problems(_entry(text))]
    _check(r)
    assert _form(r) == expected, r.detail


def test_not_a_loop():
    r = nonblocking(parse_formula("x>0 -> [x:=1;]x>0"), 10.0)
    assert r.status == NOT_SHOWN and "P -> [{body}*]S" in r.detail


def test_the_record_refuses_a_proved_without_a_proof():
    with pytest.raises(ValueError):
        NonBlocking(PROVED, "x>0")
    with pytest.raises(ValueError):
        NonBlocking("maybe", "x>0")
    from dl.kernel import Provable
    with pytest.raises(ValueError):
        NonBlocking(PROVED, "x>0", Provable.start(Sequent((), (parse_formula("x>0"),))))


def test_the_weakest_J_that_proves_is_used():
    # intermediate: the loop's constants alone (true at every iteration) prove it
    (r,) = [nonblocking(p, 10.0) for p in _problems((ROOT / "models/intermediate.kyx").read_text())]
    j = r.provable.conclusion.succ[0].left
    assert str(j) == "A > 0 & B > 0 & T > 0 & minr > 0 & minfd > 0 & maxfd > minfd"
    # the saturating controller needs the annotation fv <= V
    (r,) = [nonblocking(p, 10.0) for p in _problems(_entry(PLANTED["saturates"][0]))]
    assert "fv <= V" in str(r.provable.conclusion.succ[0].left)
