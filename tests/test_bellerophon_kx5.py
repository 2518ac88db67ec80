"""KeYmaera X 5's tactic syntax: ``t using "f :: nil"``, the locators ``'L ~= "f"`` and
``'L == "f"`` with blanks, ``tactic NAME as (t)`` definitions, ``t+``, ``?t``, ``partial``, and
KeYmaera X 4's ``t <(..)`` without a separator — read, and run over our kernel."""
import pytest

from dl.parse import ParseError, parse_archive
from dl.tactics.bellerophon import (
    Branch, Call, Optional, PosArg, Repeat, Seq, StrArg, parse_tactic,
)
from dl.tactics.bellerophon.syntax import Using
from dl.verify import verify_entry_with_tactic

pytestmark = pytest.mark.usefixtures("shared_answers")


def _run(problem: str, tactic: str, decls: str = "Real x, y;", defs: str = ""):
    text = (f'ArchiveEntry "t"\n{defs}ProgramVariables {decls} End.\nProblem {problem} End.\n'
            f'Tactic "t" {tactic} End.\nEnd.\n')
    entry = parse_archive(text, "t.kyx").entries[0]
    return verify_entry_with_tactic(entry, fallback=False, filename="t.kyx")


# ───────────────────────────── reading ─────────────────────────────

def test_using_reads_its_formula_list():
    t = parse_tactic('QE using "x>0 :: y>1 :: nil"')
    assert isinstance(t, Using) and t.body == Call("QE")
    assert [f.text for f in t.formulas] == ["x>0", "y>1"]
    t = parse_tactic('andL(-1); dI(1) using "x>0"')      # binds tighter than ;
    assert isinstance(t, Seq) and isinstance(t.items[1], Using)
    assert parse_tactic('QE using "nil"').formulas == ()


def test_using_formula_columns_point_into_the_list():
    t = parse_tactic('QE using "x>0 :: y>1 :: nil"', line=5, col=3)
    # "y>1" starts in column 20; a StrArg's column is where its quote would stand
    assert (t.formulas[1].line, t.formulas[1].col + 1) == (5, 20)


@pytest.mark.parametrize("text, search, exact", [
    ("hideL('L~=\"x>0\")", "L", False), ("hideL('L == \"x>0\")", "L", True),
    ("hideL('L ~= \"x>0\")", "L", False), ("hideR(1 == \"x>0\")", "R", True),
    ("hideL(-2~=\"x>0\")", "L", False)])
def test_locators_with_blanks_and_tilde(text, search, exact):
    (a,) = parse_tactic(text).args
    assert isinstance(a, PosArg) and a.search == search and a.exact is exact
    assert a.formula == StrArg("x>0")


def test_sub_position_with_a_formula_is_a_located_error():
    with pytest.raises(ParseError) as e:
        parse_tactic('hideL(-1.0=="x>0")', line=4, col=1)
    assert (e.value.line, e.value.col) == (4, 7)


def test_tactic_definitions_are_inlined_where_used():
    t = parse_tactic("tactic step as (assignb(1); QE); implyR(1); step")
    assert t.items[-1] == Seq((Call("assignb", (PosArg(1),)), Call("QE")))


@pytest.mark.parametrize("text, message", [
    ("tactic s as (QE); tactic s as (nil); s", "defined twice"),
    ("tactic QE as (nil); QE", "built in")])
def test_tactic_definition_errors(text, message):
    with pytest.raises(ParseError, match=message):
        parse_tactic(text)


def test_plus_optional_partial_and_old_branching():
    assert parse_tactic("andL('L)+") == Seq((Call("andL", (PosArg(search="L"),)),
                                            Repeat(Call("andL", (PosArg(search="L"),)))))
    assert parse_tactic("?QE") == Optional(Call("QE"))
    assert parse_tactic("implyR(1); QE partial") == parse_tactic("implyR(1); QE")
    assert parse_tactic("partial(QE)") == Call("QE")
    t = parse_tactic("loop(\"x>=0\", 1) <(QE, QE, QE)")      # KeYmaera X 4: no ';'
    assert isinstance(t, Seq) and isinstance(t.items[1], Branch)


# ───────────────────────────── running ─────────────────────────────

def test_using_the_needed_formulas_proves():
    r = _run("x > 0 & y > 1 -> x + y > 1",
             'implyR(1); andL(-1); QE using "x > 0 :: y > 1 :: x + y > 1 :: nil"')
    assert r.status == "proved", r.message


def test_using_hides_the_rest_so_qe_cannot_use_it():
    # the succedent is not listed: hidden as KeYmaera X abbreviates it; nothing to prove then
    r = _run("x > 0 & y > 1 -> x + y > 1", 'implyR(1); andL(-1); QE using "x > 0 :: nil"')
    assert r.status == "error" and "QE" in r.message
    r = _run("x > 0 & y > 1 -> x + y > 1",
             'implyR(1); andL(-1); QE using "x > 0 :: x + y > 1 :: nil"')   # y>1 hidden
    assert r.status == "error" and "counterexample" in r.message


def test_using_a_formula_not_in_the_sequent_is_a_located_failure():
    r = _run("x > 0 -> x > 0", 'implyR(1); id using "y > 5 :: nil"')
    assert r.status == "error" and "line 4:" in r.message and "not in the sequent" in r.message


def test_using_keeps_and_renumbers_the_position_of_its_tactic():
    # dI(2) names [x'=y]x>=0; hiding the first succedent formula makes it position 1
    r = _run("x >= 0 & y >= 0 -> y < 0 | [{x'=y}]x >= 0",
             'implyR(1); orR(1); andL(-1); dI(2) using "y >= 0 :: x >= 0 :: nil"')
    assert r.status == "proved", r.message


def test_tilde_locator_finds_the_formula_with_definitions_expanded():
    r = _run("inv(x) & y > 0 -> [x := x + y;]inv(x)",
             "implyR(1); andL('L~=\"inv(x) & y > 0\"); assignb(1); QE",
             decls="Real x, y;", defs="Definitions Bool inv(Real x) <-> x >= 0; End.\n")
    assert r.status == "proved", r.message


def test_defined_tactic_runs_and_a_wrong_one_fails():
    ok = _run("x >= 0 -> [x := x + 1;]x >= 0", "tactic step as (assignb(1); QE); implyR(1); step")
    assert ok.status == "proved", ok.message
    bad = _run("x >= 0 -> [x := x - 1;]x >= 0", "tactic step as (assignb(1); QE); implyR(1); step")
    assert bad.status == "error"


# ───────────────────────────── KeYmaera X 5's tactics ─────────────────────────────

LEMMAS = '''Lemma "L1"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x + 1;] x >= 1 End.
Tactic "t" implyR(1); assignb(1); QE End.
End.
Lemma "Lbad"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;] x >= 1 End.
Tactic "t" implyR(1); assignb(1); QE End.
End.
Theorem "exact"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x + 1;] x >= 1 End.
Tactic "t" useLemma("L1") End.
End.
Theorem "adapted"
ProgramVariables Real x, y; End.
Problem y > 0 -> (x >= 0 -> [x := x + 1;] x >= 1) End.
Tactic "t" useLemma("L1", "prop") End.
End.
Theorem "false lemma"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;] x >= 1 End.
Tactic "t" useLemma("Lbad") End.
End.
Theorem "self"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;] x >= 1 End.
Tactic "t" useLemma("self") End.
End.
Theorem "missing"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;] x >= 1 End.
Tactic "t" useLemma("nowhere", "prop") End.
End.
'''


def _archive_results(tmp_path, text):
    from dl.verify import verify_file
    p = tmp_path / "lemmas.kyx"
    p.write_text(text)
    return {r.name: r for r in verify_file(p, fallback=False).entries}


def test_use_lemma_proves_with_a_proved_lemma_and_never_with_a_false_one(tmp_path):
    r = _archive_results(tmp_path, LEMMAS)
    assert r["exact"].status == "proved" and r["adapted"].status == "proved"
    # the lemma's Problem is false: its proof fails where useLemma stands, nothing is assumed
    assert r["false lemma"].status == "error"
    assert "useLemma(\"Lbad\") line 24:" in r["false lemma"].message
    assert "uses itself" in r["self"].message and r["self"].status == "error"
    assert "no entry named 'nowhere'" in r["missing"].message


def test_cohide_keeps_one_formula_only():
    r = _run("x > 1 & y > 0 -> x*x > 1 | y < 0",
             "implyR(1); andL(-1); orR(1); cohideR(1); QE")       # x > 1 is gone
    assert r.status == "error" and "counterexample" in r.message
    r = _run("x > 1 & false -> y > 0", "implyR(1); andL(-1); cohideL(-2); closeFalse")
    assert r.status == "proved", r.message


def test_simplify_is_a_sound_no_op_or_makes_a_proved_formula_true():
    assert _run("x > 1 -> x > 0", "fullSimplify; implyR(1); QE").status == "proved"
    assert _run("x > 0 -> x > 1", "fullSimplify; implyR(1); QE").status == "error"
    # at a position: what arithmetic proves from the facts becomes true (KeYmaera X's closeT)
    r = _run("x > 1 -> x > 0", "implyR(1); simplify(1); closeT")
    assert r.status == "proved", r.message
    # what it does not prove stays: closeT then fails, nothing is proved
    r = _run("x > 0 -> x > 1", "implyR(1); simplify(1); closeT")
    assert r.status == "error" and "closeT" in r.message
    r = _run("x > 0 -> x > 1", "implyR(1); simplify(1); QE")
    assert r.status == "error" and "counterexample" in r.message


def test_edit_needs_arithmetic_to_agree():
    assert _run("x > 1 -> x*x > 1", "implyR(1); edit(\"x > 1\", 1); id").status == "proved"
    bad = _run("y > 1 -> x*x > 1", "implyR(1); edit(\"x > 0\", 1); QE")   # x > 0 is too weak
    assert bad.status == "error" and "edit(" in bad.message
    r = _run("x > 1 -> x > 0", "implyR(1); transform(\"x - 1 > 0\", -1); QE")
    assert r.status == "proved", r.message


def test_all_l2r_rewrites_first_order_formulas_with_the_equation():
    r = _run("x = y + 1 & y > 0 -> x > 1", "implyR(1); andL(-1); allL2R(-1); hideL(-1); QE")
    assert r.status == "proved", r.message
    r = _run("y + 1 = x & y > 0 -> x > 1", "implyR(1); andL(-1); allR2L(-1); hideL(-1); QE")
    assert r.status == "proved", r.message
    r = _run("x = y + 1 & y > 0 -> x > 5", "implyR(1); andL(-1); allL2R(-1); hideL(-1); QE")
    assert r.status == "error"


def test_prop_auto_close_t_dwplus_odeinv_boxd():
    assert _run("x > 0 -> x > 0 | y > 0", "propAuto").status == "proved"
    assert _run("x > 0 -> y > 0", "propAuto").status == "error"
    assert _run("true", "closeT").status == "proved"
    assert _run("x >= 0 -> [{x'=1 & x >= 0}]x >= 0", "implyR(1); dWplus(1); id").status == "proved"
    assert _run("x >= 0 -> [{x'=2}]x >= 0", "implyR(1); ODEinv(1)").status == "proved"
    r = _run("x >= 0 -> <x := x + 1;>x >= 1", "implyR(1); boxd(1); notR(1); assignb(-2); QE")
    assert r.status == "proved", r.message


def test_strict_barrier_proves_and_refuses_a_false_one():
    r = _run("x > 1 -> [{x' = x^2 + 1}]x > 1", "implyR(1); barrier(1)")
    assert r.status == "proved", r.message
    # x reaches 0 inside the domain: the boundary premise 0 = x -> -1 > 0 fails
    r = _run("x > 0 -> [{x' = -1 & x >= -1}]x > 0", "implyR(1); barrier(1)")
    assert r.status == "error" and "barrier" in r.message


def test_dbx_inequality_with_the_quotient_of_a_division_with_remainder():
    # p = x, p' = x^2 + 1 = x*x + 1: not a multiple of p; p' >= x*p holds (remainder 1 >= 0)
    r = _run("x > 0 -> [{x' = x^2 + 1}]x > 0", "implyR(1); dbx(1)")
    assert r.status == "proved", r.message
    # false: x' = -x^2 - 1 reaches 0; no cofactor can make the premise true
    r = _run("x > 0 -> [{x' = -x^2 - 1}]x > 0", "implyR(1); dbx(1)")
    assert r.status == "error" and "cofactor" in r.message


def test_branches_labelled_by_the_formula_each_one_gained():
    r = _run("x = 1 | x = -1 -> x^2 = 1",
             'implyR(1); orL(-1); <("x = -1": QE, "x = 1": QE)')
    assert r.status == "proved", r.message
    r = _run("x > 0 -> x > -1 & x >= 0",
             'implyR(1); andR(1); <("x >= 0": QE, "x > -1": QE)')
    assert r.status == "proved", r.message
    # formula labels no goal holds take the goals left in order (a wrong pairing fails)
    r = _run("x = 1 | x = -1 -> x^2 = 1",
             'implyR(1); orL(-1); <("[y:=1;]x = 1": QE, "[y:=2;]x = -1": QE)')
    assert r.status == "proved", r.message
    r = _run("x = 1 | x = -1 -> x > 0", 'implyR(1); orL(-1); <("x = 2": QE, "x = 3": QE)')
    assert r.status == "error" and "counterexample" in r.message
    # a word label no goal has is an error that says which labels there were
    r = _run("x = 1 | x = -1 -> x^2 = 1", 'implyR(1); orL(-1); <("Left": QE, "x = 1": QE)')
    assert r.status == "error" and 'no goal labelled "Left"' in r.message


def test_equiv_r_branches_labelled_a_and_b_and_not_a_and_not_b():
    r = _run("x > 0 -> (x > 1 <-> x - 1 > 0)",
             'implyR(1); equivR(1); <("!x > 1 & !x - 1 > 0": QE, "x > 1 & x - 1 > 0": QE)')
    assert r.status == "proved", r.message


def test_hide_facts_about_hides_what_mentions_the_names():
    r = _run("x > 0 & y > 0 -> x > 0", 'implyR(1); andL(-1); hideFactsAbout("y::nil"); id')
    assert r.status == "proved", r.message
    r = _run("x > 0 & y > 0 -> x > 0", 'implyR(1); andL(-1); hideFactsAbout("x"); QE')
    assert r.status == "error"


def test_propositional_identities_at_positions_and_sub_positions():
    r = _run("x > 0 -> true & x > 0", "implyR(1); trueAnd(1); id")
    assert r.status == "proved", r.message
    r = _run("x > 0 -> [x := x + 1;](true & x > 1)", "implyR(1); trueAnd(1.1); assignb(1); QE")
    assert r.status == "proved", r.message
    r = _run("!(x > 0 & y > 0) -> x <= 0 | y <= 0", "implyR(1); notAnd(-1); QE")
    assert r.status == "proved", r.message
    r = _run("!!(x > 0) -> x > 0", "implyR(1); doubleNegation(-1); id")
    assert r.status == "proved", r.message
    # the identity must fit: trueAnd on x > 0 & true is refused, nothing is rewritten
    r = _run("x > 0 -> x > 0 & true", "implyR(1); trueAnd(1); id")
    assert r.status == "error" and "trueAnd does not apply" in r.message


def test_simplify_without_a_position_uses_the_antecedent_facts():
    # x>1 -> [y:=1]y>0 with x>1 known becomes [y:=1]y>0 (KeYmaera X's simplifier, modus ponens)
    r = _run("x > 1 & (x > 1 -> [y:=1]y>0) -> [y:=1]y>0",
             "implyR(1); andL(-1); fullSimplify; hideL('L==\"x>1\"); closeId")
    assert r.status == "proved", r.message
    # without the fact, the implication stays and closeId has nothing to close
    r = _run("x > 1 & (x > 2 -> [y:=1]y>0) -> [y:=1]y>0",
             "implyR(1); andL(-1); fullSimplify; hideL('L==\"x>1\"); closeId")
    assert r.status == "error"
    # a succedent formula arithmetic proves from the facts closes the goal: the next steps
    # (written for KeYmaera X's weaker simplifier) find no goal
    r = _run("x > 1 -> y > 0 | x > 0", "implyR(1); fullSimplify; hideR(1); QE")
    assert r.status == "proved", r.message
    r = _run("x > 1 -> y > 0 | x > 2", "implyR(1); fullSimplify; hideR(1); QE")
    assert r.status == "error"


def test_loop_step_and_post_hold_the_invariant_at_minus_one():
    # KeYmaera X cuts [a*](J & consts) and splits it: J first, the constant facts after it
    tactic = ('implyR(1); andL(-1); loop("x>=0 & x>=-1", 1); <(QE, andL(-1); QE, '
              'andL(-1); assignb(1); QE)')
    r = _run("a > 0 & x >= 0 -> [{x:=x+a;}*]x >= 0", tactic, decls="Real x, a;")
    assert r.status == "proved", r.message


def test_mr_joins_the_constant_facts_at_minus_one_and_q_at_minus_two():
    # KeYmaera X's MR cuts [a](c1 & c2 & Q): its Q ⊢ P premise holds c1&c2 at -1, Q at -2
    tactic = ('implyR(1); andL(-1); andL(-2); MR("x>=1 & x>=0", 1); <('
              'assignb(1); QE, andL(-2); hideL(-1); QE)')
    r = _run("a > 0 & b > 0 & x >= 0 -> [x:=x+a+b+1;]x >= 0", tactic, decls="Real x, a, b;")
    assert r.status == "proved", r.message
    bad = tactic.replace("andL(-2); hideL(-1)", "andL(-3)")      # -3 is no formula there
    assert _run("a > 0 & b > 0 & x >= 0 -> [x:=x+a+b+1;]x >= 0", bad, decls="Real x, a, b;").status == "error"


def test_old_reuses_the_ghost_of_an_earlier_old():
    # KeYmaera X (findSubst): the second old(v) names the same v_0 = v, so a later locator
    # written with v_0 finds the second cut too
    tactic = ('implyR(1); dC("v>=old(v)", 1); <(dC("x>=old(x)-old(v)", 1); <('
              'hideL(\'L=="v_0=v"), skip), skip)')
    r = _run("v>=0 & x>=0 -> [{x'=v}]x>=0", tactic, decls="Real x, v;")
    assert r.status != "error" or "no formula" not in r.message, r.message


def test_gv_at_a_sub_position_drops_a_box_that_changes_nothing_of_its_postcondition():
    tactic = "implyR(1); GV(1.1); assignb(1); QE"
    r = _run("y>0 -> [x:=y;][{z'=1}]y>0", tactic, decls="Real x, y, z;")
    assert r.status == "proved", r.message
    # the ODE changes z: the box stays, and GV at 1.1 cannot drop it
    r = _run("z>0 -> [x:=z;][{z'=1}]z>0", "implyR(1); GV(1.1); assignb(1); QE",
             decls="Real x, y, z;")
    assert r.status != "proved"


def test_unfold_takes_a_test_and_a_bound_assignment_apart_under_a_diamond():
    # <?Q>P is Q & P, split; <t:=0;><{t'=1}>P with t bound in P: t = 0 in the antecedent
    r = _run("x>1 -> <?x>0;><t:=0;><{t'=1}>t>=1", "unfold; <(QE, solve(1); QE)",
             decls="Real x, t;")
    assert r.status == "proved", r.message


def test_expand_marks_in_a_tactic_formula_are_read_as_their_term():
    r = _run("x>0 & y>0 -> min(x,y)>0",
             'implyR(1); cut("expand(min(x,y))>0"); <(closeId, hideR(1); QE)')
    assert r.status == "proved", r.message


def test_abbrv_names_a_term_inside_a_box_whose_program_does_not_change_it():
    tactic = ('implyR(1); abbrv("b^2+1", "m"); cut("m>0"); <(hideL(\'L=="m=b^2+1"); '
              'dI(1), hideR(1); QE)')
    r = _run("x>b^2+1 -> [{x'=b^2+1}]x>b^2+1", tactic, decls="Real x, b;")
    assert r.status == "proved", r.message


def test_loop_lists_the_constant_conjuncts_one_by_one_after_the_invariant():
    # KeYmaera X's loop keeps every constant conjunct of the context, each on its own
    tactic = 'implyR(1); andL(-1); loop("x>=0", 1); <(closeId, hideL(-3); hideL(-2); closeId, assignb(1); QE)'
    r = _run("(a > 0 & b > 0) & x >= 0 -> [{x:=x+a;}*]x >= 0", tactic, decls="Real x, a, b;")
    assert r.status == "proved", r.message


def test_simplify_drops_succedent_conjuncts_that_are_antecedent_facts():
    # x>0 & (z>0 -> y>0) with x>0 known (not valid as a whole): the fact goes
    r = _run("x > 0 -> x > 0 & (z > 0 -> y > 0)", "implyR(1); fullSimplify; implyR(1); hideL(-2)",
             decls="Real x, y, z;")
    assert r.status == "open", r.message      # implyR(1) and hideL(-2) ran; y>0 stays open
    r = _run("x > 0 -> x > 0 & (z > 0 -> y > 0)", "implyR(1); implyR(1)",   # without: no →
             decls="Real x, y, z;")
    assert r.status == "error" and "not an implication" in r.message, r.message
