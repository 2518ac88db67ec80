"""No false proof through KeYmaera X 5's tactics: small self-written analogues of KeYmaera X's
counterexample archives (``benchmarks/counterexample.kyx``: false ODE and loop inductions,
"Unsound G, V", a false constant), each with an own tactic that attacks it through the new
tactics — ``using``, ``simplify``/``closeT``, ``edit``/``transform``, ``allL2R``, ``cohideR``,
the strict barrier, ``dbx`` with a division cofactor, ``useLemma`` of a false lemma, and
formula-labelled branches.  Every entry is verified as ``dl verify`` does (its tactic, then
auto): none may be proved."""
import pytest

from dl.verify import verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")

FALSE = '''
ArchiveEntry "False differential induction, strict barrier"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = -1}]x > 0 End.
Tactic "t" implyR(1); barrier(1) End.
End.
ArchiveEntry "False differential induction, dbx"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = -1}]x > 0 End.
Tactic "t" implyR(1); dbx(1) End.
End.
ArchiveEntry "False differential induction, dbx with a cofactor"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = -x^2 - 1}]x > 0 End.
Tactic "t" implyR(1); dbx("x", 1) End.
End.
ArchiveEntry "Unsound G, V, by simplify"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;]x >= 0 End.
Tactic "t" implyR(1); assignb(1); simplify(1); closeT End.
End.
ArchiveEntry "Unsound G, V, by edit"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;]x >= 0 End.
Tactic "t" implyR(1); assignb(1); edit("x >= 0", 1); id End.
End.
ArchiveEntry "Unsound G, V, by transform in the antecedent"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;]x >= 0 End.
Tactic "t" implyR(1); assignb(1); transform("x >= 1", -1); QE End.
End.
ArchiveEntry "False constant, by allL2R"
ProgramVariables Real x, y; End.
Problem x = y -> [{x' = 1}]x = y End.
Tactic "t" implyR(1); allL2R(-1); ODEinv(1) End.
End.
ArchiveEntry "False loop induction, by using"
ProgramVariables Real x; End.
Problem x = 0 -> [{x := x + 1;}*]x <= 1 End.
Tactic "t" implyR(1); loop("x <= 1", 1); <(QE, QE, assignb(1); QE using "x <= 1 :: x + 1 <= 1 :: nil") End.
End.
ArchiveEntry "False loop induction, by cohide"
ProgramVariables Real x; End.
Problem x = 0 -> [{x := x + 1;}*]x <= 1 End.
Tactic "t" implyR(1); loop("x <= 1", 1); <(QE, QE, assignb(1); cohideR(1); QE) End.
End.
Lemma "A false lemma"
ProgramVariables Real x; End.
Problem x >= 0 -> x >= 1 End.
Tactic "t" propAuto End.
End.
Theorem "Uses the false lemma"
ProgramVariables Real x; End.
Problem x >= 0 -> x >= 1 End.
Tactic "t" useLemma("A false lemma") End.
End.
Theorem "Uses the false lemma, adapted"
ProgramVariables Real x; End.
Problem x >= 0 -> x >= 1 End.
Tactic "t" useLemma("A false lemma", "prop") End.
End.
ArchiveEntry "Branches by label cannot be swapped into a proof"
ProgramVariables Real x; End.
Problem x = 1 | x = -1 -> x > 0 End.
Tactic "t" implyR(1); orL(-1); <("x = -1": id, "x = 1": QE) End.
End.
'''


def test_no_false_proof_through_kx5_tactics(tmp_path):
    p = tmp_path / "false.kyx"
    p.write_text(FALSE)
    results = verify_file(p, timeout=5).entries
    assert len(results) == 13
    proved = [r.name for r in results if r.status == "proved"]
    assert proved == [], f"SOUNDNESS: false entries proved: {proved}"
    # the lemma's own tactic fails, so no entry that uses it gets it for free
    uses = [r for r in results if r.name.startswith("Uses the false lemma")]
    assert all("not proved" in r.message or "lemma" in r.message for r in uses)
