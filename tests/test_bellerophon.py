"""Bellerophon tactics: parsing (with file positions), running through the kernel, falling
back to auto, and replaying what `dl export` writes."""
from pathlib import Path

import pytest

from dl.parse import ParseError, parse_archive
from dl.tactics.bellerophon import (
    Branch, Call, DoAll, Either, Nil, Optional, PosArg, Repeat, Seq, StrArg, UnsupportedTactic,
    parse_tactic, run_tactic,
)
from dl.tactics.core import ProofSession, TacticFailed
from dl.verify import verify_entry_with_tactic

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent


# ───────────────────────────── parser ─────────────────────────────

def test_parse_sequence_branches_and_labels():
    t = parse_tactic('implyR(1) ; loop("x>=0", 1) ; <("Init": QE, "Post": QE, "Step": dI(1))')
    assert isinstance(t, Seq) and len(t.items) == 3
    assert t.items[0] == Call("implyR", (PosArg(1),))
    assert t.items[1] == Call("loop", (StrArg("x>=0"), PosArg(1)))
    br = t.items[2]
    assert isinstance(br, Branch)
    assert [lab for lab, _ in br.cases] == ["Init", "Post", "Step"]
    assert br.cases[2][1] == Call("dI", (PosArg(1),))


def test_parse_positions_and_combinators():
    t = parse_tactic("andL('L) & hideL('L==\"x>0\") ; (andR(1))* ; ?(QE) ; doall(QE) | nil ; "
                     "hideR(-2.0.1) ; allL('Llast) ; skip")
    assert isinstance(t, Either)
    first = t.alternatives[0]
    assert first.items[0] == Call("andL", (PosArg(search="L"),))
    assert first.items[1] == Call("hideL", (PosArg(search="L", formula=StrArg("x>0")),))
    assert first.items[2] == Repeat(Call("andR", (PosArg(1),)))
    assert first.items[3] == Optional(Call("QE"))
    assert first.items[4] == DoAll(Call("QE"))
    second = t.alternatives[1]
    assert second.items[0] == Nil()
    assert second.items[1] == Call("hideR", (PosArg(-2, (0, 1)),))
    assert second.items[2] == Call("allL", (PosArg(search="Llast"),))
    assert parse_tactic("  ") == Nil()
    # strings keep backslashes (\forall) and unescape \"
    assert parse_tactic(r'cut("\forall x x^2>=0")').args[0].text == r"\forall x x^2>=0"
    # KeYmaera X 5 {`...`} arguments
    assert parse_tactic("loop({`x>=0`}, 1)").args[0].text == "x>=0"


@pytest.mark.parametrize("text, where, words", [
    ("implyR(1) ;", "f.kyx:12:12", "expected a tactic"),
    ("implyR(1) ; <(QE,", "f.kyx:12:18", "expected a tactic"),
    ('loop("J" 1)', "f.kyx:12:10", "expected ')'"),
    ("implyR(1)\n  ; andL(-1) )", "f.kyx:13:14", "unexpected ')'"),
    ('andR(1) ; <("a": QE, QE)', "f.kyx:12:11", "every branch"),
    ("implyR('X)", "f.kyx:12:8", "unknown position"),
    ('cut("x>0)', "f.kyx:12:5", "unterminated string"),
    ("implyR(1) ; $", "f.kyx:12:13", "unexpected character"),
])
def test_parse_errors_point_into_the_file(text, where, words):
    with pytest.raises(ParseError) as info:
        parse_tactic(text, line=12, filename="f.kyx")
    assert str(info.value).startswith(where + ":"), str(info.value)
    assert words in str(info.value)


def test_tactic_block_line_offset_from_archive():
    text = ('ArchiveEntry "e"\nProgramVariables Real x; End.\nProblem x>0 -> x>=0 End.\n'
            'Tactic "t"\n  implyR(1) ;\n  QE )\nEnd.\nEnd.\n')
    entry = parse_archive(text, "a.kyx").entries[0]
    with pytest.raises(ParseError) as info:
        parse_tactic(entry.tactic(), filename="a.kyx")
    assert str(info.value).startswith("a.kyx:6:6:")


# ───────────────────────────── interpreter on textbook archives ─────────────────────────────

BOUNCING_BALL = '''ArchiveEntry "Bouncing ball"
Definitions Real g; Real H; Real c; End.
ProgramVariables Real h, v; End.
Problem
  0 <= h & h <= H & v = 0 & g > 0 & 0 <= c & c <= 1
  -> [{ {?h = 0; v := -c*v; ++ ?h != 0;} {h' = v, v' = -g & h >= 0} }*] (0 <= h & h <= H)
End.
Tactic "by hand"
  implyR(1) ; loop("2*g*h <= 2*g*H - v^2 & h >= 0 & g > 0 & 0 <= c & c <= 1", 1) ; <(
    "Init": QE,
    "Post": QE,
    "Step": andL('L)* ; composeb(1) ; choiceb(1) ; andR(1) ; <(
        composeb(1) ; testb(1) ; implyR(1) ; assignb(1) ;
          dC("2*g*h <= 2*g*H - v^2", 1) ; <("Use": dW(1) ; QE, "Show": dI(1)),
        testb(1) ; implyR(1) ;
          dC("2*g*h <= 2*g*H - v^2", 1) ; <("Use": dW(1) ; QE, "Show": dI(1))
    )
  )
End.
End.
'''

# time-triggered car: brake or accelerate, drive for at most T; unlabelled branches in
# KeYmaera X's order (loop: Init, Post, Step; dC: Use, Show)
CAR = '''ArchiveEntry "Time-triggered car"
Definitions Real A; Real B; Real T; Real S; End.
ProgramVariables Real x, v, a, t; End.
Problem
  A > 0 & B > 0 & T > 0 & v >= 0 & x + v^2/(2*B) <= S
  -> [{ {?x + v^2/(2*B) + (A/B+1)*(A/2*T^2 + T*v) <= S; a := A; ++ a := -B;}
        t := 0;
        {x' = v, v' = a, t' = 1 & v >= 0 & t <= T} }*] x <= S
End.
Tactic "unlabelled"
  implyR(1) ; loop("v >= 0 & x + v^2/(2*B) <= S & A > 0 & B > 0 & T > 0", 1) ; <(
    QE,
    QE,
    unfold ; doall(solve(1))
  )
End.
End.
'''

DC_DI = '''ArchiveEntry "dC then dI"
ProgramVariables Real x, y; End.
Problem x >= 1 & y >= 1 -> [{x' = y, y' = 2 & x >= 0}] x >= 1
End.
Tactic "cuts"
  implyR(1) ; andL(-1) ; dC("y >= 1", 1) ; <("Show": dI(1), "Use": dC("x >= 1", 1) ; <(dW(1) ; QE, dI(1)))
End.
End.
'''

CHOICE = '''ArchiveEntry "A choice"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x + 1; ++ x := 2*x;] x >= 0
End.
Tactic "choice"
  implyR('R) ; choiceb('R) ; andR(1) ; <(assignb(1) ; QE, assignb('R=="[x:=2*x;]x>=0") ; QE)
End.
End.
'''


def _entry(text, i=0):
    return parse_archive(text, "t.kyx").entries[i]


@pytest.mark.parametrize("text", [BOUNCING_BALL, CAR, DC_DI, CHOICE],
                         ids=["bouncing-ball", "car", "dC-dI", "choice"])
def test_textbook_tactics_replay(text):
    r = verify_entry_with_tactic(_entry(text), fallback=False, filename="t.kyx")
    assert r.status == "proved", r.message
    assert r.method.startswith("Bellerophon tactic")
    assert r.session.proved


def test_run_tactic_returns_open_goals_and_maps_labels():
    e = _entry(BOUNCING_BALL)
    s = ProofSession(e.expanded_problem())
    left = run_tactic(s, 0, 'implyR(1) ; loop("h>=0", 1) ; <("Step": nil, "Init": QE, "Post": nil)',
                      entry=e)
    assert len(left) == 2 and not s.proved
    labels = [s.label(g) for g in left]
    assert labels == ["Post", "Step"]     # loop's goals in KeYmaera X's order, matched by label


def test_wrong_label_and_branch_count_fail_with_position():
    s = ProofSession(_entry(BOUNCING_BALL).expanded_problem())
    with pytest.raises(TacticFailed, match=r'line 1:31: no goal labelled "Use"'):
        run_tactic(s, 0, 'implyR(1) ; loop("x>=0", 1) ; <("Init": QE, "Use": QE, "Step": QE)',
                   entry=_entry(BOUNCING_BALL))
    e = _entry(CHOICE)
    with pytest.raises(TacticFailed, match="2 branch"):
        run_tactic(ProofSession(e.expanded_problem()), 0, "implyR(1) ; choiceb(1) ; <(QE, QE)",
                   entry=e)


def test_failing_tactic_names_itself_and_its_position():
    e = _entry(DC_DI)
    s = ProofSession(e.expanded_problem())
    with pytest.raises(TacticFailed, match=r"^dI\(1\) line 1:24: QE"):
        run_tactic(s, 0, "implyR(1) ; andL(-1) ; dI(1)", entry=e)    # x'=y needs y >= 0 first
    with pytest.raises(TacticFailed, match=r"andR\(1\) line 1:1: position 1 holds"):
        run_tactic(ProofSession(e.expanded_problem()), 0, "andR(1)", entry=e)


def test_unsupported_tactic_is_reported_before_running():
    e = _entry(DC_DI)
    s = ProofSession(e.expanded_problem())
    with pytest.raises(UnsupportedTactic) as info:
        run_tactic(s, 0, "implyR(1) ;\n  fancyTactic(1)", entry=e)
    assert (info.value.name, info.value.line, info.value.col) == ("fancyTactic", 2, 3)
    assert len(s.provable.steps) == 0


def test_unsupported_tactic_falls_back_to_auto_and_says_so():
    text = CAR.replace("unfold ; doall(solve(1))", "unfold ; doall(mysteryTactic(1))") \
              .replace("}*]", "}*@invariant(v >= 0 & x + v^2/(2*B) <= S)]")
    e = _entry(text)
    r = verify_entry_with_tactic(e, fallback=True, filename="car.kyx")
    assert r.status == "proved"
    assert "mysteryTactic line 14:20" in r.message and "proved by auto instead" in r.message
    assert "could not be replayed" in r.method
    r2 = verify_entry_with_tactic(e, fallback=False, filename="car.kyx")
    assert r2.status == "error" and "mysteryTactic" in r2.message and "not supported" in r2.message


def test_failing_tactic_falls_back_to_auto(tmp_path):
    text = DC_DI.replace('dC("y >= 1", 1) ; <("Show": dI(1), "Use": dC("x >= 1", 1) ; '
                         '<(dW(1) ; QE, dI(1)))', "dI(1)")
    e = _entry(text)
    r = verify_entry_with_tactic(e, fallback=True)
    assert r.status == "proved"
    # without the file, columns on the tactic's first line count from its first character
    assert r.message.startswith('tactic "cuts" replay stopped at dI(1) line 6:24:'), r.message
    path = tmp_path / "dc.kyx"
    path.write_text(text)
    r = verify_entry_with_tactic(parse_archive(text, str(path)).entries[0], filename=str(path))
    assert r.message.startswith('tactic "cuts" replay stopped at dI(1) line 6:26:'), r.message
    assert r.message.endswith("proved by auto instead")


FALSE = '''ArchiveEntry "false: bounce with c > 1"
Definitions Real g; Real H; Real c; End.
ProgramVariables Real h, v; End.
Problem
  0 <= h & h <= H & v = 0 & g > 0 & c >= 0
  -> [{ {?h = 0; v := -c*v; ++ ?h != 0;} {h' = v, v' = -g & h >= 0} }*] (0 <= h & h <= H)
End.
Tactic "wrong"
  implyR(1) ; loop("h <= H", 1) ; <("Init": QE, "Post": QE, "Step": auto)
End.
Tactic "worse"
  implyR(1) ; loop("true", 1) ; <(closeTrue(1), QE, prop)
End.
End.
'''


def test_wrong_tactic_never_proves_a_false_statement():
    e = _entry(FALSE)
    r = verify_entry_with_tactic(e, fallback=False)
    assert r.status != "proved"
    assert "left" in r.message or "stopped" in r.message
    s = ProofSession(e.expanded_problem())
    for tactic in e.tactics:
        s = ProofSession(e.expanded_problem())
        try:
            run_tactic(s, 0, tactic, entry=e)
        except TacticFailed:
            pass
        assert not s.proved
    r = verify_entry_with_tactic(e, fallback=True)
    assert r.status != "proved"


def test_formula_errors_point_into_the_file():
    e = _entry(CHOICE)
    s = ProofSession(e.expanded_problem())
    with pytest.raises(ParseError) as info:
        run_tactic(s, 0, 'implyR(1) ;\n cut("x >= ")', entry=e, filename="c.kyx")
    assert str(info.value).startswith("c.kyx:2:")


def test_dG_with_initial_value_and_ghost_tactics():
    text = '''ArchiveEntry "ghost"
ProgramVariables Real x, t; End.
Problem x >= 0 -> [{x' = 2, t' = 1}] x >= 0
End.
Tactic "ghost"
  implyR(1) ; discreteGhost("x", "x0", 1) ; dG("{z'=0*z+1}", 1) ; existsR("0", 1) ;
  dC("x >= x0 & x0 >= 0", 1) ; <("Use": dW(1) ; QE, "Show": dI(1))
End.
End.
'''
    # existsR of a variable the ODE binds executes the witness's assignment, as KeYmaera X's
    # does (z = 0 goes to the antecedent), so dC finds the ODE at position 1; a script that
    # then asks for the assignment again stops there, as it would in KeYmaera X
    r = verify_entry_with_tactic(_entry(text), fallback=False)
    assert r.status == "proved", r.message
    again = text.replace('existsR("0", 1) ;', 'existsR("0", 1) ; assignEquality(1) ;')
    r = verify_entry_with_tactic(_entry(again), fallback=False)
    assert r.status != "proved" and "assignEquality(1)" in r.message


# ───────────────────────────── round trip through dl export ─────────────────────────────

@pytest.mark.parametrize("model", ["intermediate", "simple1", "simple2"])
def test_export_then_replay(model):
    if not (ROOT / "models" / f"{model}.kyx").exists():
        pytest.skip(f"models/{model}.kyx not present")
    from dl.export import export_model
    text = export_model(model)
    archive = parse_archive(text, f"{model}.kyx")
    for entry in archive.entries:
        exported = entry.tactics[-1]
        assert exported.name.startswith("dl export (proved")
        s = ProofSession(entry.expanded_problem())
        left = run_tactic(s, 0, exported, entry=entry, filename=f"{model}.kyx")
        assert left == [] and s.proved, f"{entry.name}: {s.open_goals()[:2]}"
    if model == "intermediate":
        assert '"Init": QE, "Post":' in text         # KeYmaera X's loop branch order
        assert 'discreteGhost("lx", "Lx", 1)' in text


# ───────────────────────────── KeYmaera X's sequent order and more tactics ─────────────────

def _run(formula: str, tactic: str) -> ProofSession:
    from dl.parse import parse_formula
    s = ProofSession(parse_formula(formula))
    run_tactic(s, 0, tactic)
    return s


def test_andL_appends_at_the_end_as_in_keymaera_x():
    # after implyR and andL, KeYmaera X has  b>0, a>0, c>0  in that order: andL removed
    # a>0&c>0 from -1 and appended both; -1 is b>0 and -3 is c>0
    s = _run("(a>0 & c>0) & b>0 -> a>0", "implyR(1) ; andL(-1) ; andL(-1) ; hideL(-3) ; hideL(-1) ; id")
    assert s.proved
    # in our order -1 would be a>0: hiding it must break the proof
    with pytest.raises(TacticFailed):
        _run("(a>0 & c>0) & b>0 -> a>0", "implyR(1) ; andL(-1) ; andL(-1) ; hideL(-2) ; id")


def test_orR_appends_at_the_end_as_in_keymaera_x():
    # KeYmaera X: orR(1) twice gives  z>0, x>0, x<=0  ; hiding position 1 hides z>0
    s = _run("(x>0 | x<=0) | z>0", "orR(1) ; orR(1) ; hideR(1) ; QE")
    assert s.proved
    # hiding x>0 instead (our in-place order's position 1) leaves an invalid goal
    with pytest.raises(TacticFailed):
        _run("(x>0 | x<=0) | z>0", "orR(1) ; orR(1) ; hideR('R==\"x>0\") ; hideR('R==\"z>0\") ; QE")


def test_position_search_by_formula_and_last():
    s = _run("x>0 & y>0 -> y>0", "implyR(1) ; andL('L) ; hideL('L==\"x>0\") ; id")
    assert s.proved
    with pytest.raises(TacticFailed):     # 'Llast is y>0 in KeYmaera X's order
        _run("x>0 & y>0 -> y>0", "implyR(1) ; andL('L) ; hideL('Llast) ; id")


def test_MR_then_solveEnd_as_in_the_beginner_tutorial():
    s = _run("x>=0 & v>=0 -> [{x'=v}; ?x>=0;]x>=0",
             'implyR(1) ; composeb(1) ; MR("x>=0", 1) ; <(solveEnd(1), testb(1) ; prop)')
    assert s.proved


def test_MR_with_a_wrong_intermediate_stays_open():
    with pytest.raises(TacticFailed):
        _run("x>=0 & v>=0 -> [{x'=v}; ?x>=0;]x>=0",
             'implyR(1) ; composeb(1) ; MR("x>=1", 1) ; <(solveEnd(1), testb(1) ; prop)')


def test_chase_executes_the_program_without_splitting():
    # as KeYmaera X's chase, it goes on inside the implication a test leaves
    # (tests/test_bellerophon_chase_at.py has the rest)
    s = _run("x=1 -> [x:=x+1; ?x>1; y:=x;]y>1", "implyR(1) ; chase(1) ; implyR(1) ; QE")
    assert s.proved


def test_noop_tactics_and_derive_after_dIRule():
    s = _run("x>=0 -> [{x'=2}]x>=0",
             'useSolver("z3") ; expand("f") ; expandAllDefs ; implyR(1) ; dIRule(1) ; <(QE, derive(1) ; Dassignb(1) ; QE)')
    assert s.proved


def test_a_failing_sub_position_step_falls_back_and_says_where():
    # (sub-positions themselves run: tests/test_bellerophon_subpositions.py)
    entry = parse_archive('''ArchiveEntry "sub"
ProgramVariables Real x; End.
Problem x>=0 -> [x:=x+1;][x:=x+1;]x>=0 End.
Tactic "t" implyR(1) ; hideR(1.1) ; assignb(1) ; QE End.
End.''', "sub.kyx").entries[0]
    res = verify_entry_with_tactic(entry, filename="sub.kyx")
    assert res.status == "proved" and res.method.startswith("auto")
    assert "hideR(1.1) line 4" in res.message and "sub-position" in res.message


def test_a_quoted_argument_without_parentheses_as_in_keymaera_x_4():
    t = parse_tactic('unfold ; expand "Q" ; <("Use": QE, "Show": id)')
    assert t.items[1] == Call("expand", (StrArg("Q"),))
    assert isinstance(t.items[2], Branch) and t.items[2].cases[0][0] == "Use"


def test_ODE_at_a_position_our_order_moved_finds_the_one_ODE():
    # after unfold, !(x=0) sits on the right: KeYmaera X's position 1 is the ODE
    s = _run("x>0 & !x=0 -> [x:=x+1;][{x'=1}]x>0", "unfold ; ODE(1)")
    assert s.proved
    with pytest.raises(TacticFailed):   # still no ODE there to prove: fails, says so
        _run("x>0 -> [x:=x+1;]x>5", "unfold ; ODE(1)")


def test_repetition_counts_position_checks_and_partial():
    t = parse_tactic("implyR(1) ; (andL('L)*2) ; hideL(-2==\"x>0\") partial")
    assert t.items[1] == Seq((Call("andL", (PosArg(search="L"),)),) * 2)
    (pos,) = t.items[2].args
    assert pos.search == "L" and pos.formula.text == "x>0" and pos.base == -2
    s = _run("x>0 & y>0 & z>0 -> y>0", "implyR(1) ; (andL('L)*2) ; hideL(-1==\"x>0\") ; id")
    assert s.proved
    with pytest.raises(TacticFailed):    # the formula is not there
        _run("x>0 & y>0 -> y>0", "implyR(1) ; andL('L) ; hideL(-1==\"z>0\") ; id")
