"""dl.vacuity.nonblocking's environment form ``J -> [ctrl](<env & Qe> t>=T -> <plant & Q> t>=T)``:
Qe is the domain's conjuncts about the environment's own variables (and the clock bound).  A
conjunct about the clock alone or about constants alone stops every run, the robot's as much
as the environment's: put into Qe it made the premise false, so a model with no run at all
came out "proved"."""
from __future__ import annotations

import pytest

from dl.parse import parse_archive
from dl.vacuity.nonblocking import NOT_SHOWN, PROVED, nonblocking

LEADER = "la := *; ?-B<=la & la<=A; "


def _result(problem: str):
    text = f'ArchiveEntry "planted"\nProblem\n{problem}\nEnd.\nEnd.\n'
    (entry,) = parse_archive(text, filename="t.kyx").entries
    return nonblocking(entry.expanded_problem(), 10.0)


def _leader_model(extra_domain: str) -> str:
    return ("A>0 & B>0 & T>0 & 0<=lv -> [{" + LEADER + "fv := lv; t := 0;"
            " {l'=lv, lv'=la, f'=fv, t'=1 & t<=T & 0<=lv" + extra_domain + "}}*"
            "@invariant(0<=lv)]true")


@pytest.mark.parametrize("extra", [
    " & t>=1",          # the clock alone: false when the period starts, for everyone
    " & T>=2*T",        # constants alone: false for every T > 0
])
def test_a_conjunct_that_stops_everyone_is_not_the_environments(extra):
    r = _result(_leader_model(extra))
    assert r.status == NOT_SHOWN, r.detail


def test_the_leader_that_may_stop_itself_is_still_excused():
    r = _result(_leader_model(""))
    assert r.status == PROVED and "(<{" in r.detail, r.detail


def test_an_environment_that_can_never_start_excuses_nothing():
    # the leader's own domain 0 <= lv & lv <= -1 never holds: no run of the plant at all, and
    # the environment form's premise is false in every state
    r = _result(_leader_model(" & lv<=-1"))
    assert r.status == NOT_SHOWN, r.detail
    assert "environment" in r.detail
