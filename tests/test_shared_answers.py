"""conftest.sharing_answers, which the proof campaigns use: it saves only repeated z3 calls.
A valid or invalid answer is given again without asking z3; an unknown one never is (a
wall-clock cap may have caused it); a configured proof cache sees every question."""
from dl.arith import z3bridge
from dl.parse import parse_formula

from conftest import sharing_answers


def _asked(formula, timeout=5):
    before = z3bridge.settings.asked
    answer = z3bridge.decide(parse_formula(formula), timeout)
    return answer, z3bridge.settings.asked - before


def test_a_valid_answer_is_given_again_without_asking_z3():
    with sharing_answers():
        first, n1 = _asked("x^2 >= 0 & y = y")
        again, n2 = _asked("x^2 >= 0 & y = y")
        # the same resource limit (5 s and 10 s share it, z3bridge.budget): the same question
        other_timeout, n3 = _asked("x^2 >= 0 & y = y", timeout=10)
    assert first.status == again.status == other_timeout.status == "valid"
    assert (n1, n2, n3) == (1, 0, 0)
    # outside, z3 is asked again
    assert _asked("x^2 >= 0 & y = y")[1] == 1


def test_a_counterexample_is_given_again_as_a_copy():
    with sharing_answers():
        first, _ = _asked("x > y -> x^2 > y^2")
        first.counterexample.clear()
        again, n = _asked("x > y -> x^2 > y^2")
    assert again.status == "invalid" and again.counterexample and n == 0


def test_unknown_is_never_kept():
    # x^2 = 2 has only irrational solutions: no exactly checked counterexample, unknown
    with sharing_answers():
        first, n1 = _asked("x^2 = 2 -> x > 2")
        again, n2 = _asked("x^2 = 2 -> x > 2")
    assert first.status == again.status == "unknown"
    assert (n1, n2) == (1, 1)


def test_it_stands_aside_while_a_proof_cache_is_configured(tmp_path):
    from dl.arith.cache import ProofCache
    with sharing_answers():
        _asked("x^2 + 1 > 0")
        saved = z3bridge.settings.cache, z3bridge.settings.dump_dir
        z3bridge.configure(cache=ProofCache(tmp_path / "answers"))
        try:
            answer, n = _asked("x^2 + 1 > 0")
        finally:
            z3bridge.configure(*saved)
    assert answer.valid and n == 1          # the cache was empty: z3 was asked, not the memo
