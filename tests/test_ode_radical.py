"""dl.tactics.ode_radical and the tactics on it: ranks and cofactors (Gröbner ideal
membership), ``dRI``, ``ODEinv``/``ODE`` by real induction, ``dbx`` on normalised and
compound postconditions and with a rational cofactor, ``barrier`` with the constant
conjuncts kept, and ``auto`` — true statements proved, false ones never (each written here,
none copied from KeYmaera X's archives)."""
import pytest

from dl.parse import parse_archive, parse_formula, parse_term
from dl.tactics import ode_radical as R
from dl.tactics.auto import auto
from dl.tactics.core import ProofSession
from dl.verify import verify_entry_with_tactic

pytestmark = pytest.mark.usefixtures("shared_answers")


def _run(problem: str, tactic: str, decls: str = "Real x, y, z, a, b;"):
    text = (f'ArchiveEntry "t"\nProgramVariables {decls} End.\nProblem {problem} End.\n'
            f'Tactic "t" {tactic} End.\nEnd.\n')
    entry = parse_archive(text, "t.kyx").entries[0]
    return verify_entry_with_tactic(entry, fallback=False, filename="t.kyx")


def _ode(text: str):
    return parse_formula(f"[{{{text}}}]true").program


def _auto(goal: str) -> tuple[bool, set[str]]:
    """Whether auto proves ``goal``, and the kernel rules its proof used."""
    s = ProofSession(parse_formula(goal))
    auto(s, s.goals()[0])
    return s.proved, {step.rule for step in s.provable.steps}


# ───────────────────────────── ranks and cofactors ─────────────────────────────

def test_rank_and_cofactors():
    # x'' = -x: rank 2, x'' = -1·x + 0·x'
    assert R.radical_cofactors(parse_term("x"), _ode("x'=y, y'=-x")) == (
        parse_term("-1"), parse_term("0"))
    # a first integral: rank 1 with cofactor 0
    assert R.radical_cofactors(parse_term("x^2+y^2-1"), _ode("x'=-y, y'=x")) == (parse_term("0"),)
    # x' = 1: x'' = 0 is in the ideal of x and 1 (rank 2, everything vanishes)
    assert len(R.radical_cofactors(parse_term("x"), _ode("x'=1"))) == 2
    # constants c() are ring parameters, given back as c()
    assert R.radical_cofactors(parse_term("x"), _ode("x'=y, y'=-c()*x")) == (
        parse_term("-c()"), parse_term("0"))


def test_rank_modulo_known_equations():
    # p' = -2·s·p only where b = 2·s
    p, ode = parse_term("x^2-2*s*z"), _ode("x'=s*(y-x), y'=x-y-x*z, z'=-b*z+x*y")
    assert R.radical_cofactors(p, ode, max_rank=1) is None
    assert R.radical_cofactors(p, ode, max_rank=1, equations=(parse_term("b-2*s"),)) is not None


def test_no_rank_for_what_is_not_a_polynomial():
    assert R.radical_cofactors(parse_term("f(x)"), _ode("x'=1")) is None
    assert R.radical_cofactors(parse_term("x"), _ode("x'=1/y, y'=1")) is None


def test_quotient_divides_every_term_it_can():
    # sympy's div would stop at x^2 (not a multiple of z+5) and give 0
    assert R.quotient_modulo(parse_term("z+5"), _ode("x'=y, z'=x^2-z"), ()) == parse_term("-1")


def test_quotient_of_a_constant_derivative():
    # p' = 0: sympy's reduced gives no quotients at all (once an IndexError in dbx)
    assert R.quotient_modulo(parse_term("x+y"), _ode("x'=1, y'=-1"), ()) == parse_term("0")


def test_push_negations():
    assert R.push_negations(parse_formula("!(x>1 & !y<=2)")) == parse_formula("x<=1 | y<=2")
    assert R.push_negations(parse_formula("x>1 -> y=2")) == parse_formula("x<=1 | y=2")
    assert R.push_negations(parse_formula("\\forall x x>1")) is None


# ───────────────────────────── the tactics ─────────────────────────────

@pytest.mark.parametrize("problem,tactic", [
    # neither conjunct alone is invariant (x >= 0 needs y >= 0); at x = y = 0 every
    # derivative vanishes: the rank's identity carries the proof
    ("x>=0 & y>=0 -> [{x'=y, y'=x^2}](x>=0 & y>=0)", "implyR(1); ODEinv(1)"),
    ("x>=0 & y>=0 -> [{x'=y, y'=x}](x>=0 & y>=0)", "implyR(1); ODEinv(1)"),
    # an open set, left only through a tangency the backward chain excludes
    ("x>0 -> [{x'=-x^3}]x>0", "implyR(1); ODEinv(1)"),
    # rank 2 with the constant b = 1 from the context
    ("x=0 & y=0 & b=1 -> [{x'=y, y'=-b*x}]x=0", "implyR(1); dRI(1)"),
    # a negated postcondition, normalised as KeYmaera X's dbx does
    ("x>1 -> [{x'=x^2}]!x<=1", "implyR(1); dbx(1)"),
    # a conjunction: y > 0 is a Darboux invariant only where x > 0 (triangular)
    ("x>0 & y>0 -> [{x'=-x, y'=x-y}](x>0 & y>0)", "implyR(1); dbx(1)"),
    # a rational cofactor whose denominator changes along the ODE and stays positive
    ("x>0 -> [{x'=-x/(1+y^2), y'=1}]x>0", 'implyR(1); dbx("-1/(1+y^2)", 1)'),
    # the constant a = 2 sits in a conjunction with facts about x: kept for the barrier
    ("x<=1 & a=2 -> [{x'=-a*x^3 & x>=0}]x<=1", "implyR(1); barrier(1)"),
])
def test_tactics_prove(problem, tactic):
    r = _run(problem, tactic)
    assert r.status == "proved", r.message


@pytest.mark.parametrize("problem,tactic", [
    ("x=0 -> [{x'=1}]-x^2>=0", "implyR(1); ODEinv(1)"),           # p'=0, p''<0 tangency
    ("x=1 -> [{x'=-1}]x>0", "implyR(1); ODEinv(1)"),               # leaves an open set
    ("x=0 -> [{x'=1}](x<=0 | x>=1)", "implyR(1); ODEinv(1)"),      # leaves and comes back
    ("x=1 -> [{x'=x^2}]x<=5", "implyR(1); ODEinv(1)"),             # blows up through 5
    ("x>=0 & y>=0 -> [{x'=y, y'=-1}](x>=0 & y>=0)", "implyR(1); ODEinv(1)"),
    ("x=0 & y=1 -> [{x'=y, y'=-x}]x=0", "implyR(1); dRI(1)"),
    ("x=1 -> [{x'=-1}]x>0", 'implyR(1); dbx("-1/x", 1)'),          # -1/x blows up at x = 0
    ("x>0 & y>0 -> [{x'=-x, y'=-x-y}](x>0 & y>0)", "implyR(1); dbx(1)"),
    ("x<=1 & a=-2 -> [{x'=-a*x^3 & x>=0}]x<=1", "implyR(1); barrier(1)"),
])
def test_tactics_refuse_false_goals(problem, tactic):
    r = _run(problem, tactic)
    assert r.status != "proved"


@pytest.mark.parametrize("tactic", ["dbx(1)", "barrier(1)", "dRI(1)", "ODEinv(1)"])
def test_tactics_at_a_position_without_an_ode_fail_cleanly(tactic):
    # found by the tactic fuzzer: dbx(1) on an implication raised AttributeError
    r = _run("y>0 -> [{x'=1, y'=x}]y>0", tactic)
    assert r.status == "error" and "not" in r.message


def test_auto_uses_real_induction_and_dRI():
    # each conjunct needs the other: no cut order works, the conjunction as a whole does
    proved, rules = _auto("x>=0 & y>=0 -> [{x'=y, y'=x}](x>=0 & y>=0)")
    assert proved and "real_induction" in rules
    proved, rules = _auto("x=0 & y=0 -> [{x'=y, y'=-x^3}]x=0")
    assert proved and "dRI" in rules
    assert not _auto("x>=0 & y>=0 -> [{x'=y, y'=-1}](x>=0 & y>=0)")[0]
    assert not _auto("x=0 -> [{x'=1}]-x^2>=0")[0]
    assert not _auto("x>=0 & y>=0 -> [{x'=y, y'=-x}](x>=0 & y>=0)")[0]


def test_auto_adds_candidate_cuts_to_annotations_that_dW_cannot_finish():
    ode = "x'=x-x*y, y'=-x^2+y+y^2"
    # x < 0 is annotated; y < 0 (a Darboux inequality: -y' = x^2 + (1+y)·(-y)) comes from
    # the context, and the two give the postcondition by dW
    proved, rules = _auto(f"x<0 & y<0 -> [{{{ode}}} @invariant(x<0)]x+y<1")
    assert proved and "dbx" in rules
    # false (x = y = -1/10 satisfies the precondition): not proved however cut
    assert not _auto(f"x<0 & y<0 -> [{{{ode}}} @invariant(x<0)]x+y< -1")[0]
    assert not _auto("x>0 -> [{x'=-1} @invariant(x>-100)]x>0")[0]


def test_real_induction_declines_a_postcondition_with_other_parts():
    """A postcondition built with ∧ ∨ from comparisons *and* something else (here two
    modalities) is not real induction's shape: declined, never a crash (it was a TypeError
    inside auto, seen on an ACAS X games entry whose ODE postcondition held two boxes)."""
    assert R._atoms(parse_formula("x >= 0 & (y <= 1 | x >= y)")) is not None
    for text in ("[x:=1;]x>0 & [y:=1;]y>0", "x >= 0 & [y:=1;]y>0", "!(x >= 0) | x <= 1",
                 "true & x >= 0"):
        assert R._atoms(parse_formula(text)) is None
    s = ProofSession(parse_formula("[{x'=1}]([x:=x;]x>=0 & [y:=1;]y>0)"))
    assert R.by_real_induction(s, s.goals()[0], 1) is False
