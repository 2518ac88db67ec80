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
