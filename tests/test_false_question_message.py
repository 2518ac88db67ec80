"""QE asks z3 only the first-order formulas of a goal.  When it left some out, a false
answer is about the question, not the goal: ``(x)' = x'`` is true, QE asked ``false``, and the
report said "the obligation is false" (noticed by the red team)."""
import dl.cli as cli


def _verify(tmp_path, capsys, problem):
    path = tmp_path / "q.kyx"
    path.write_text(f'ArchiveEntry "q"\nProgramVariables Real x; End.\nProblem {problem} End.\n'
                    "End.\n", encoding="utf-8")
    rc = cli.main(["verify", str(path), "--no-cache"])
    return rc, capsys.readouterr().out


def test_a_question_that_left_formulas_out_says_so(tmp_path, capsys):
    rc, out = _verify(tmp_path, capsys, "(x)' = x'")
    assert rc == 1 and "=> OPEN" in out
    assert "false as asked" in out and "1 formula that is not first-order" in out, out
    assert "the obligation is false\n" not in out


def test_its_counterexample_is_to_the_question_asked(tmp_path, capsys):
    rc, out = _verify(tmp_path, capsys, "x > 0 -> (x)' = x' & x > 1")
    assert rc == 1
    assert "counterexample to the question asked: x=1" in out, out
    assert "counterexample to this obligation: x=1" in out      # x > 1: nothing left out


def test_a_first_order_obligation_keeps_its_message(tmp_path, capsys):
    rc, out = _verify(tmp_path, capsys, "x > 0 & (x > 1 | x < 1)")
    assert rc == 1
    assert "as asked" not in out
