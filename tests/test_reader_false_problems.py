"""Red team, the reader: inputs whose written Problem is false must never become `proved`.

HOLE (fixed): ``Problem .5 = 5 End.`` read the ``.`` as the legacy block marker
``Problem.`` and then proved ``5 = 5``; the Problem as written (0.5 = 5) is false.  A leading
``.5`` is not a number anywhere else in the grammar either, so it is an error at its position.
"""
import pytest

from dl.verify import verify_file


def _verify(tmp_path, text: str):
    path = tmp_path / "t.kyx"
    path.write_text(text)
    return verify_file(path, timeout=5)


@pytest.mark.parametrize("problem", [
    ".5 = 5",                  # would read as 5 = 5
    ".5 >= 1",                 # would read as 5 >= 1
    ".0 = 0 -> false",         # would read as 0 = 0 -> false: refuted, not proved; still wrong
])
def test_a_leading_point_is_not_the_legacy_block_marker(tmp_path, problem):
    res = _verify(tmp_path, f'ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                            f"Problem {problem} End.\nEnd.\n")
    (e,) = res.entries
    assert e.status == "error", (e.status, e.message)
    assert "t.kyx:3:9:" in e.message and "0." in e.message, e.message


@pytest.mark.parametrize("header", ["Problem.", "Problem .", "Problem. "])
def test_the_legacy_block_marker_still_reads(tmp_path, header):
    res = _verify(tmp_path, f'ArchiveEntry "a".\nProgramVariables. Real x. End.\n'
                            f"{header}5 = 5 End.\nEnd.\n" if header.endswith(" ") else
                  f'ArchiveEntry "a".\nProgramVariables. Real x. End.\n{header} 5 = 5 End.\nEnd.\n')
    (e,) = res.entries
    assert e.status == "proved", (e.status, e.message)


@pytest.mark.parametrize("problem", [
    "x = .5 -> 2*x = 1", "5. = 5", "1e1 = 10", "x = 1E1 -> x = 10",
])
def test_other_odd_numbers_are_errors_not_guesses(tmp_path, problem):
    res = _verify(tmp_path, f'ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                            f"Problem\n  {problem}\nEnd.\nEnd.\n")
    (e,) = res.entries
    assert e.status == "error" and "t.kyx:" in e.message, (e.status, e.message)


@pytest.mark.parametrize("problem, status", [
    ("0.1 + 0.2 = 0.3", "proved"),             # decimals are exact rationals
    ("0.1 + 0.2 != 0.3", "refuted"),
    ("x = 0.50 -> x = 1/2", "proved"),
    ("x = 00.5 -> 2*x = 1", "proved"),
    ("0.0000000000000000000000001 = 0", "refuted"),
    ("123456789012345678901234567890 = 123456789012345678901234567891", "refuted"),
    ("(1/3) = 0.3333", "refuted"),
])
def test_numbers_are_exact(tmp_path, problem, status):
    res = _verify(tmp_path, f'ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                            f"Problem\n  {problem}\nEnd.\nEnd.\n")
    (e,) = res.entries
    assert e.status == status, (e.status, e.message)


# ── a // comment and the characters editors treat as line breaks ──
# Found by the red team: a // comment runs to the next \n, but editors (and Python's
# splitlines) also break lines at U+2028, U+2029, U+0085, \v, \f, \x1c-\x1e: the text after one
# looks like the next line of the Problem and was read as comment.  "x >= 0 -> x >= 0" was
# proved where the file shows "x >= 0 -> x >= 0 & x > 5" (false at x = 0).
ODD_BREAKS = ["\u2028", "\u2029", "\u0085", "\x0b", "\x0c", "\x1c", "\x1d", "\x1e"]


@pytest.mark.parametrize("brk", ODD_BREAKS, ids=[f"U+{ord(c):04X}" for c in ODD_BREAKS])
def test_a_line_break_only_editors_see_does_not_hide_part_of_the_problem(tmp_path, brk):
    path = tmp_path / "odd.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem\n'
                    f'  x >= 0 -> x >= 0 // note{brk} & x > 5\nEnd.\nEnd.\n', encoding="utf-8")
    res = verify_file(path, timeout=5)
    assert not res.error, res.error
    (e,) = res.entries
    assert e.status == "error" and e.input_error, (e.status, e.message)
    assert f".kyx:4:27: a // comment holds the line break U+{ord(brk):04X}" in e.message, e.message


def test_a_crlf_file_with_line_comments_still_reads(tmp_path):
    path = tmp_path / "crlf.kyx"
    path.write_bytes(b'ArchiveEntry "a"\r\nProgramVariables Real x; End. // vars\r\n'
                     b'Problem\r\n  x > 1 // the premise\r\n  -> x > 0\r\nEnd.\r\nEnd.\r\n')
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "proved", e.message
    from dl.parse import parse_archive
    (raw,) = parse_archive(path.read_bytes().decode()).entries      # \r\n kept, not translated
    assert raw.error is None and str(raw.problem) == "x > 1 -> x > 0"


def test_a_bidirectional_control_in_a_comment_is_refused(tmp_path):
    # U+202E (right-to-left override) in a comment makes an editor show the rest of the line
    # reversed: the Problem read is not the one shown ("Trojan Source")
    path = tmp_path / "bidi.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem\n'
                    '  x > 5 /* \u202e */ -> x > 4\nEnd.\nEnd.\n', encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "error" and e.input_error, (e.status, e.message)
    assert ".kyx:4:12: a comment holds the bidirectional control U+202E" in e.message, e.message
