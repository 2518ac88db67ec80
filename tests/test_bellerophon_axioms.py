"""KeYmaera X's axiom-shaped tactics over our kernel (:mod:`dl.tactics.bellerophon.tactics_axioms`):
``useAt`` of the axioms the corpus names, ``DW``, the dL diamond rules, ``diffUnpackEvolDomain``,
``compatCut`` — what each leaves, that each proves what it should, that the tactics we refuse
say why and where, and false goals attacked through each of them (none is proved)."""
import pytest

from dl.parse import parse_archive, parse_formula
from dl.tactics.bellerophon import UnsupportedTactic, run_tactic
from dl.tactics.core import ProofSession, TacticFailed
from dl.verify import verify_entry_with_tactic, verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")


def _left(problem: str, tactic: str) -> list[str]:
    """The goals the tactic leaves, as text (the session's provable checked too)."""
    s = ProofSession(parse_formula(problem))
    left = run_tactic(s, s.goals()[0], tactic)
    assert s.provable.proved == (not left)
    return [str(s.sequent(h)) for h in left]


def _proves(problem: str, tactic: str, decls: str = "Real x, y, v, b, m;") -> bool:
    text = (f'ArchiveEntry "t"\nProgramVariables {decls} End.\nProblem {problem} End.\n'
            f'Tactic "t" {tactic} End.\nEnd.\n')
    entry = parse_archive(text, "t.kyx").entries[0]
    return verify_entry_with_tactic(entry, fallback=False, filename="t.kyx").status == "proved"


# ───────────────────────────── what each leaves ─────────────────────────────

@pytest.mark.parametrize("problem, tactic, left", [
    ("x>0 -> [{x'=-x & x>=0}]x>=0", "implyR(1); DW(1)",
     ["x > 0  ⊢  [{x'=-x & x >= 0}](x >= 0 -> x >= 0)"]),
    ("x>0 -> [{x'=-x & x>=0}]x>=0", 'implyR(1); useAt("DW differential weakening", "0", 1)',
     ["x > 0  ⊢  [{x'=-x & x >= 0}](x >= 0 -> x >= 0)"]),
    ("x>0 -> [x:=x+1;][{x'=-x & x>=0}]x>=0", "implyR(1); DW(1.1)",
     ["x > 0  ⊢  [x := x + 1;][{x'=-x & x >= 0}](x >= 0 -> x >= 0)"]),
    ("x>0 -> [{x'=-x}](x>=1 -> x<=2)", 'implyR(1); useAt("DCC", "1", 1)',
     ["x > 0  ⊢  [{x'=-x & true & x >= 1}]x <= 2 & [{x'=-x}](!x >= 1 -> [{x'=-x}]!x >= 1)"]),
    ("y>0 & [{x'=-x}](x>=1 -> x<=2)", 'useAt("DCC", "1", 1.1)',
     ["  ⊢  y > 0 & [{x'=-x & true & x >= 1}]x <= 2 & [{x'=-x}](!x >= 1 -> [{x'=-x}]!x >= 1)"]),
    ("x>0 -> !!x>0", 'implyR(1); useAt("!! double negation", "0", 1)', ["x > 0  ⊢  x > 0"]),
    ("x>0 -> x>0", 'implyR(1); useAt("!! double negation", "1", 1)', ["x > 0  ⊢  !!x > 0"]),
    ("x>0 -> [x:=x+1;]x>=0", 'implyR(1); useAt("[] box", "1", 1)',
     ["x > 0  ⊢  !<x := x + 1;>!x >= 0"]),
    ("<x:=x+1;>x>=0 -> y>0", 'implyR(1); useAt("<> diamond", "1", -1)',
     ["![x := x + 1;]!x >= 0  ⊢  y > 0"]),
    ("x>0 -> [x:=x+1;]<x:=x+1;>x>=0", "implyR(1); assignd(1.1)",
     ["x > 0  ⊢  [x := x + 1;]x + 1 >= 0"]),
    ("x>0 -> <x:=x+1;?x>1;>x>1", "implyR(1); composed(1)", ["x > 0  ⊢  <x := x + 1;><?x > 1;>x > 1"]),
    ("x>0 -> <?x>1;>x>1", "implyR(1); testd(1)", ["x > 0  ⊢  x > 1 & x > 1"]),
    ("x>0 -> <x:=1; ++ x:=2;>x>1", "implyR(1); choiced(1)",
     ["x > 0  ⊢  <x := 1;>x > 1 | <x := 2;>x > 1"]),
    ("x>0 -> <x:=*;>x>1", "implyR(1); randomd(1)", ["x > 0  ⊢  \\exists x x > 1"]),
    ("x>0 -> [{x'=-x & x<5}]x>0", "implyR(1); diffUnpackEvolDomain(1)",
     ["x > 0, x < 5  ⊢  [{x'=-x & x < 5}]x > 0"]),
    ("x>0 -> [{x'=-x}]x>0", 'implyR(1); compatCut("x>=0", 1)',
     ["x > 0, [{x'=-x}]x >= 0  ⊢  [{x'=-x}]x > 0", "x > 0  ⊢  [{x'=-x}]x > 0, [{x'=-x}]x >= 0"]),
    # solve where KeYmaera X also solves: a diamond, and a box in the antecedent
    ("x=0 & v=1 -> <{x'=v}>x>=5", "implyR(1); solve(1)",
     ["x = 0 & v = 1  ⊢  \\exists t_ (t_ >= 0 & t_*v + x >= 5)"]),
    ("v=1 -> <{x'=v & v>0}>x>=5", "implyR(1); solve(1)",
     ["v = 1  ⊢  \\exists t_ (t_ >= 0 & \\forall s_ (0 <= s_ & s_ <= t_ -> v > 0) & t_*v + x >= 5)"]),
    ("[{x'=v}]x<=m -> x<=m", "implyR(1); solve(-1)",
     ["\\forall t_ (t_ >= 0 -> t_*v + x <= m)  ⊢  x <= m"]),
    ("[{x'=v & v>=0}]x<=m -> x<=m", "implyR(1); solve(-1)",
     ["\\forall t_ (t_ >= 0 -> \\forall s_ (0 <= s_ & s_ <= t_ -> v >= 0) -> t_*v + x <= m)  ⊢  x <= m"]),
    ("[x:=1;]x>0 -> y>0", "implyR(1); boxd(-1)", ["!<x := 1;>!x > 0  ⊢  y > 0"]),
    # abbrv: the formulas rewritten in place, the equation last; inside a program too where
    # it changes no variable of the term (x:=1 leaves max(c,d) alone), not where it does
    ("a+b <= max(c,d)+e -> [x:=1;]max(c,d)>0", 'implyR(1); abbrv("max(c,d)", "m")',
     ["a + b <= m + e, m = max(c, d)  ⊢  [x := 1;]m > 0"]),
    ("a+b <= max(c,d)+e -> [c:=1;]max(c,d)>0", 'implyR(1); abbrv("max(c,d)", "m")',
     ["a + b <= m + e, m = max(c, d)  ⊢  [c := 1;]max(c, d) > 0"]),
    ("x>0 -> x*y > 0", 'implyR(1); abbrv("x*y")', ["x > 0, x_0 = x*y  ⊢  x_0 > 0"]),
    ("!(x>=1) -> y>0", "implyR(1); notGreaterEqual(-1)", ["x < 1  ⊢  y > 0"]),
    ("y=2 & x*y>1 -> x>0", 'implyR(1); andL(-1); transformEquality("y=2", -2)',
     ["y = 2, x*2 > 1  ⊢  x > 0"]),
    ("y>0 -> [x:=1;]!(x<1)", "implyR(1); notLess(1.1)", ["y > 0  ⊢  [x := 1;]x >= 1"]),
    ("y>0 -> <x:=1;>x>0", "implyR(1); diamondd(1)", ["y > 0  ⊢  ![x := 1;]!x > 0"]),
    ("x>0 & y>0 -> z>0", "implyR(1); andL(-1); implyRi(-1, 1)", ["y > 0  ⊢  x > 0 -> z > 0"]),
    ("x>=0 & y>0 -> [{x:=x+y;}*]x>=0", 'implyR(1); loopRule("x>=0", 1)',
     ["x >= 0 & y > 0  ⊢  x >= 0", "x >= 0  ⊢  [x := x + y;]x >= 0", "x >= 0  ⊢  x >= 0"]),
    ("y>0 -> !<x:=1;>!x>0", "implyR(1); boxd(1)", ["y > 0  ⊢  [x := 1;]x > 0"]),
])
def test_each_tactic_leaves_what_keymaera_x_leaves(problem, tactic, left):
    assert _left(problem, tactic) == left


def test_a_rewrite_stays_where_the_formula_was():
    # KeYmaera X rewrites in place: the next position still names the rewritten formula
    assert _left("x>0 -> y>0 | [{x'=1 & x>=0}]x>=0", "implyR(1); orR(1); DW(2); dW(2)") == \
        ["x >= 0  ⊢  x >= 0 -> x >= 0, y > 0"]
    assert _proves("x>0 -> [{x'=1 & x>=0}]x>=0 | y>0", "implyR(1); orR(1); DW(1); dW(1); QE")


@pytest.mark.parametrize("problem, tactic", [
    ("x>0 -> [{x'=-x & x>=0}]x>=0", "implyR(1); DW(1); dW(1); QE"),
    ("x>0 -> <x:=x+1;?x>1;>x>1", "implyR(1); composed(1); assignd(1); testd(1); QE"),
    ("x>0 -> <x:=x+1; ++ x:=x-1;>x>1", "implyR(1); choiced(1); orR(1); assignd(1); assignd(2); QE"),
    ("x>0 -> <x:=*;>x>1", 'implyR(1); randomd(1); existsR("x+1", 1); QE'),
    ("x>7 -> [{x'=-x & x<5}]x>100", "implyR(1); diffUnpackEvolDomain(1); QE"),
    ("[{x'=v,v'=-b}]x<=m -> x<=m",
     'implyR(1); boxd(-1); notL(-1); solve(2); existsR("0", 2); andR(2); <(QE, notR(2); QE)'),
    ("[{x'=v,v'=-b}]x<=m -> x<=m", 'implyR(1); solve(-1); allL("0", -1); QE'),
    ("y>0 -> [x:=1;]true", "implyR(1); boxTrue(1)"),
    ("x>=0 & y>0 -> [{x:=x+y;}*]x>=0", 'implyR(1); loopRule("x>=0&y>0", 1); <(QE, unfold; QE, QE)'),
    ("x=1 -> [{x'=-1}](x>=0 -> x<=1)",
     'implyR(1); useAt("DCC", "1", 1); andR(1); <(ODE(1), dW(1); implyR(1); ODE(1))'),
])
def test_each_tactic_proves_its_example(problem, tactic):
    assert _proves(problem, tactic)


# ───────────────────────────── refused, with the reason and the place ─────────────────────────────

@pytest.mark.parametrize("tactic, says", [
    # (con and iterated are run since the game rules: tests/test_tactics_games.py)
    ("implyR(1); cutTM(1)", "Taylor"),
    ("implyR(1); dCClosure(1)", "closure"),
    ("implyR(1); gEx(1)", "existence"),
    ('implyR(1); useAt(", commute", "0", 1)', "reordering"),
    ('implyR(1); useAt("no such axiom", "0", 1)', "no derivation"),
])
def test_refused_tactics_say_why_and_where(tactic, says):
    s = ProofSession(parse_formula("x>0 -> [{x'=-x}]x>0"))
    with pytest.raises(UnsupportedTactic) as info:
        run_tactic(s, s.goals()[0], tactic)
    assert says in str(info.value) and "line 1:12" in str(info.value)
    assert not s.provable.proved


def test_dcc_is_refused_where_it_would_weaken():
    # DCC is B -> A only: in the antecedent it would turn a weaker assumption into a stronger one
    s = ProofSession(parse_formula("[{x'=1}](x>=1 -> x>=5) -> x>0"))
    with pytest.raises(TacticFailed):
        run_tactic(s, s.goals()[0], 'implyR(1); useAt("DCC", "1", -1)')
    s = ProofSession(parse_formula("!([{x'=1}](x>=1 -> x>=5)) | x>0"))
    with pytest.raises(TacticFailed):
        run_tactic(s, s.goals()[0], 'useAt("DCC", "1", 1.0.0)')


# ───────────────────────────── no false proof through them ─────────────────────────────

FALSE = '''
ArchiveEntry "False weakening, by DW"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = -x & x >= 0}]x > 1 End.
Tactic "t" implyR(1); DW(1); dW(1); QE End.
End.
ArchiveEntry "False weakening, by useAt DW at a sub-position"
ProgramVariables Real x; End.
Problem x > 0 -> [x := x - 1;][{x' = -x & x >= 0}]x > 0 End.
Tactic "t" implyR(1); useAt("DW differential weakening", "0", 1.1); assignb(1); dW(1); QE End.
End.
ArchiveEntry "False conditional cut: P becomes true later"
ProgramVariables Real x; End.
Problem x = 0 -> [{x' = 1}](x >= 1 -> x >= 5) End.
Tactic "t" implyR(1); useAt("DCC", "1", 1); andR(1); <(dW(1); QE, auto) End.
End.
ArchiveEntry "False conditional cut: Q fails inside P"
ProgramVariables Real x; End.
Problem x = 2 -> [{x' = 1}](x >= 1 -> x <= 3) End.
Tactic "t" implyR(1); useAt("DCC", "1", 1); andR(1); <(ODE(1), dW(1); implyR(1); ODE(1)) End.
End.
ArchiveEntry "False unpacking of the domain"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = 1 & x >= 0}]x > 5 End.
Tactic "t" implyR(1); diffUnpackEvolDomain(1); QE End.
End.
ArchiveEntry "False unpacking of the domain, then dW"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = 1 & x >= 0}]x <= 1 End.
Tactic "t" implyR(1); diffUnpackEvolDomain(1); dW(1); QE End.
End.
ArchiveEntry "False diamond assignment"
ProgramVariables Real x; End.
Problem x > 0 -> <x := x - 1;>x > 0 End.
Tactic "t" implyR(1); assignd(1); QE End.
End.
ArchiveEntry "False diamond choice"
ProgramVariables Real x; End.
Problem x > 0 -> <x := -x; ++ ?x < 0;>x > 0 End.
Tactic "t" implyR(1); choiced(1); orR(1); assignd(1); testd(2); QE End.
End.
ArchiveEntry "False diamond test and sequence"
ProgramVariables Real x; End.
Problem x > 0 -> <x := x + 1; ?x < 1;>true End.
Tactic "t" implyR(1); composed(1); assignd(1); testd(1); QE End.
End.
ArchiveEntry "False nondeterministic diamond"
ProgramVariables Real x; End.
Problem <x := *;>(x > 0 & x < 0) End.
Tactic "t" randomd(1); existsR("0", 1); QE End.
End.
ArchiveEntry "False duality"
ProgramVariables Real x; End.
Problem [x := x - 1;]x > 0 -> x > 2 End.
Tactic "t" implyR(1); useAt("[] box", "1", -1); notL(-1); useAt("<> diamond", "1", 2); notR(2); QE End.
End.
ArchiveEntry "False double negation"
ProgramVariables Real x; End.
Problem !!(x > 0) -> x > 1 End.
Tactic "t" implyR(1); useAt("!! double negation", "0", -1); QE End.
End.
ArchiveEntry "False solution of a diamond"
ProgramVariables Real x, v; End.
Problem x = 0 & v = -1 -> <{x' = v}>x >= 5 End.
Tactic "t" implyR(1); solve(1); existsR("5", 1); QE End.
End.
ArchiveEntry "False solution of a diamond, the domain left on the way"
ProgramVariables Real x, v; End.
Problem x = 0 & v = 1 -> <{x' = v & x <= 1}>x >= 5 End.
Tactic "t" implyR(1); solve(1); existsR("5", 1); QE End.
End.
ArchiveEntry "False solution in the antecedent"
ProgramVariables Real x, v; End.
Problem [{x' = v}]x <= 1 -> x <= 0 End.
Tactic "t" implyR(1); solve(-1); allL("0", -1); QE End.
End.
ArchiveEntry "False solution in the antecedent, a domain that stops the run"
ProgramVariables Real x, v; End.
Problem v = 1 & x = 0 -> [{x' = v & x <= 1}]x <= 1 -> x >= 1 End.
Tactic "t" implyR(1); implyR(1); solve(-2); allL("1", -2); QE End.
End.
ArchiveEntry "False box duality"
ProgramVariables Real x; End.
Problem [x := x - 1;]x > 0 -> x > 2 End.
Tactic "t" implyR(1); boxd(-1); notL(-1); assignd(2); QE End.
End.
ArchiveEntry "False abbreviation"
ProgramVariables Real x, y, m; End.
Problem x > 0 -> x * y > 0 End.
Tactic "t" implyR(1); abbrv("x*y", "m"); QE End.
End.
ArchiveEntry "False negated comparison"
ProgramVariables Real x; End.
Problem !(x >= 1) -> x < 0 End.
Tactic "t" implyR(1); notGreaterEqual(-1); QE End.
End.
ArchiveEntry "False box of true"
ProgramVariables Real x; End.
Problem [x := 1;]x > 2 End.
Tactic "t" boxTrue(1) End.
End.
ArchiveEntry "False diamond by diamondd"
ProgramVariables Real x; End.
Problem x > 0 -> <x := x - 1;>x > 0 End.
Tactic "t" implyR(1); diamondd(1); notR(1); assignb(-2); QE End.
End.
ArchiveEntry "False implication by implyRi"
ProgramVariables Real x; End.
Problem x > 0 -> x > 1 End.
Tactic "t" implyR(1); implyRi; QE End.
End.
ArchiveEntry "False loop by loopRule"
ProgramVariables Real x; End.
Problem x >= 0 -> [{x := x - 1;}*]x >= 0 End.
Tactic "t" implyR(1); loopRule("x >= 0", 1); <(QE, unfold; QE, QE) End.
End.
ArchiveEntry "False equality transformation"
ProgramVariables Real x, y; End.
Problem y >= 2 & x*y > 1 -> x > 1 End.
Tactic "t" implyR(1); andL(-1); transformEquality("y=2", -2); QE End.
End.
ArchiveEntry "False compatible cut"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = 1}]x < 0 End.
Tactic "t" implyR(1); compatCut("x < 0", 1); <(id, ODE(1)) End.
End.
'''


def test_no_false_proof_through_the_axiom_tactics(tmp_path):
    p = tmp_path / "false.kyx"
    p.write_text(FALSE)
    results = verify_file(p, timeout=5).entries
    assert len(results) == 25
    proved = [r.name for r in results if r.status == "proved"]
    assert proved == [], f"SOUNDNESS: false entries proved: {proved}"
