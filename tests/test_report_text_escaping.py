"""Red team, the text report: nothing a file says may print as a verdict line.

HOLE (fixed): an entry's name is a KeYmaera X string and may hold any character.  The text
report and the progress lines printed it as it was, so a name holding newlines printed a fake
"=> PROVED" line and summary, and an ANSI escape (ESC [8m, "conceal") after them hid the rest
of the output — the real "=> REFUTED" line and summary — on a terminal: a false statement
looked proved (the exit code was still 1).  Every text taken from the file (names, messages,
labels) is now printed with its unprintable characters escaped.
"""
import dl.cli as cli

FAKE = ("fake\n  => PROVED: 1/1 obligations proved in 0.01 s\n\n"
        "1 entry in 1 file(s): 1 proved (0.01 s)\x1b[8m")


def _run(tmp_path, capsys, name=FAKE, problem="x > 0 -> x > 1"):
    path = tmp_path / "n.kyx"
    path.write_text(f'ArchiveEntry "{name}"\nProgramVariables Real x; End.\n'
                    f"Problem {problem} End.\nEnd.\n", encoding="utf-8")
    rc = cli.main(["verify", str(path), "--no-cache"])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_a_name_cannot_print_a_verdict_line_or_an_escape(tmp_path, capsys):
    rc, out, err = _run(tmp_path, capsys)
    assert rc == 1
    for text in (out, err):
        assert "\x1b" not in text, text
        assert not any(line.lstrip().startswith("=> PROVED") for line in text.splitlines()), text
        assert not any(line.startswith("1 entry") and "1 proved" in line
                       for line in text.splitlines()), text
    assert "=> REFUTED" in out and "1 refuted" in out
    assert "fake\\n  => PROVED" in out        # the name is still shown, escaped


def test_other_unprintable_characters_in_names_are_escaped(tmp_path, capsys):
    # (a bidirectional control in a string is refused by the reader itself)
    rc, out, err = _run(tmp_path, capsys, name="a\x07b\u2028c\td", problem="x > 1 -> x > 0")
    assert rc == 0
    assert "a\\x07b\\u2028c\\td" in out, out
    assert not any(ch in out + err for ch in "\x07\u2028\t")


def test_printable_names_are_unchanged(tmp_path, capsys):
    rc, out, _ = _run(tmp_path, capsys, name="Safe → ≥ 0 (ü)", problem="x > 1 -> x > 0")
    assert rc == 0 and "#0 Safe → ≥ 0 (ü)  [auto]" in out, out


def test_the_junit_report_stays_readable_xml(tmp_path, capsys):
    import xml.etree.ElementTree as ET
    path = tmp_path / "n.kyx"
    path.write_text(f'ArchiveEntry "{FAKE}"\nProgramVariables Real x; End.\n'
                    "Problem x > 0 -> x > 1 End.\nEnd.\n", encoding="utf-8")
    assert cli.main(["verify", str(path), "--no-cache", "-q", "--junit",
                     str(tmp_path / "j.xml")]) == 1
    root = ET.parse(tmp_path / "j.xml").getroot()        # ESC is not allowed in XML 1.0
    (case,) = root.iter("testcase")
    assert case.find("failure") is not None and "\x1b" not in case.get("name")


def test_the_explanation_title_is_one_line(tmp_path):
    path = tmp_path / "n.kyx"
    path.write_text(f'ArchiveEntry "{FAKE}"\nProgramVariables Real x; End.\n'
                    "Problem x > 0 -> x > 1 End.\nEnd.\n", encoding="utf-8")
    assert cli.main(["explain", str(path), "--format", "md", "-o", str(tmp_path / "n.md")]) == 1
    text = (tmp_path / "n.md").read_text(encoding="utf-8")
    assert "\x1b" not in text
    title, *rest = text.splitlines()
    assert title.startswith("# fake") and "obligations proved" in title, title   # one line
    assert not any("PROVED" in line or line.startswith("1 entry") for line in rest), text[:300]


def test_a_file_error_on_stderr_is_escaped_too(tmp_path, capsys):
    path = tmp_path / "e.kyx"
    path.write_text('"\x1b[8m" ArchiveEntry "a" Problem true End. End.\n', encoding="utf-8")
    assert cli.main(["verify", str(path), "--no-cache", "-q"]) == 2
    out = capsys.readouterr()
    assert "\x1b" not in out.out + out.err and "\\x1b[8m" in out.err, out.err


def test_the_simulator_prints_the_name_escaped(tmp_path, capsys):
    # `dl simulate` printed the entry's name raw: the same name could print a fake
    # "no violation" line and hide the real report
    path = tmp_path / "s.kyx"
    path.write_text(f'ArchiveEntry "{FAKE}"\nProgramVariables Real x; End.\n'
                    "Problem x > 0 -> [x := x - 1;] x > 0 End.\nEnd.\n", encoding="utf-8")
    cli.main(["simulate", str(path), "--runs", "3", "--steps", "2"])
    out = capsys.readouterr()
    for text in (out.out, out.err):
        assert "\x1b" not in text, text
        assert not any(line.lstrip().startswith("=> PROVED") for line in text.splitlines())
    assert "fake\\n  => PROVED" in out.out
