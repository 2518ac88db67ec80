"""The command line: exit codes a CI script can rely on, the JSON shape, errors without tracebacks."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

import dl.cli as cli
from conftest import validate_report

ROOT = Path(__file__).resolve().parent.parent


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def write(tmp_path, text, name="m.kyx"):
    p = tmp_path / name
    p.write_text(text)
    return p


VALID = """ArchiveEntry "ok"
ProgramVariables Real x; End.
Problem x>=0 -> [{x'=2}]x>=0 End.
End.
"""

FALSE_ODE = """ArchiveEntry "falls"
ProgramVariables Real x; End.
Problem x>=0 -> [{x'=-1}]x>=0 End.
End.
"""

FALSE_FO = """ArchiveEntry "arith"
ProgramVariables Real x, y; End.
Problem x>y -> x^2>y^2 End.
End.
"""


def test_verify_intermediate_proves_and_prints_outline():
    r = run("verify", "intermediate")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "PROVED" in r.stdout
    assert "triangle inequality" in r.stdout
    assert "Traceback" not in r.stderr


def test_exit_0_for_proved_file(tmp_path):
    assert cli.main(["verify", str(write(tmp_path, VALID)), "-q"]) == 0


def test_exit_1_and_reason_for_open_entry(tmp_path, capsys):
    code = cli.main(["verify", str(write(tmp_path, FALSE_ODE))])
    out = capsys.readouterr().out
    assert code == 1
    assert "OPEN" in out and "dI step" in out
    assert "Lie derivative" in out


def test_first_order_counterexample_is_refuted(tmp_path, capsys):
    code = cli.main(["verify", str(write(tmp_path, FALSE_FO)), "--json"])
    data = validate_report(json.loads(capsys.readouterr().out))
    assert code == 1
    entry = data["entries"][0]
    assert entry["status"] == "refuted"
    cx = entry["obligations"][0]["counterexample"]
    from fractions import Fraction
    x, y = Fraction(cx["x"]), Fraction(cx["y"])
    assert x > y and not x * x > y * y          # the counterexample really is one


def test_json_shape(tmp_path):
    out = tmp_path / "r.json"
    code = cli.main(["verify", str(write(tmp_path, VALID + "\n" + FALSE_ODE.replace('"falls"', '"b"'))),
                     "--json", str(out), "-q"])
    assert code == 1
    data = validate_report(json.loads(out.read_text()))
    assert set(data) == {"schema_version", "plan", "file", "entries", "signature"}
    assert data["plan"]["shard"] == [1, 1] and data["plan"]["entries"] == 2
    assert data["schema_version"] == 1
    for i, e in enumerate(data["entries"]):
        # "vacuity" (an optional property) only for a proved entry: the checks ran on it
        assert set(e) - {"vacuity"} == {"index", "name", "status", "seconds", "message",
                                        "method", "input_error", "problem", "problem_sha256",
                                        "obligations"}
        assert ("vacuity" in e) == (e["status"] == "proved")
        assert e["index"] == i
        assert e["status"] in {"proved", "open", "refuted", "error"}
        for o in e["obligations"]:
            assert {"label", "status", "reason", "seconds"} <= set(o) <= {
                "label", "status", "reason", "seconds", "counterexample"}
            assert o["status"] in {"proved", "open", "refuted"}
    assert [e["status"] for e in data["entries"]] == ["proved", "open"]


def test_all_json_has_files_key(tmp_path):
    out = tmp_path / "all.json"
    code = cli.main(["verify", "intermediate", "--json", str(out), "-q"])
    assert code == 0
    assert validate_report(json.loads(out.read_text()))["entries"][0]["status"] == "proved"


@pytest.mark.parametrize("text, where", [
    ('ArchiveEntry "x"\nProgramVariables Real x; End.\nProblem x>= -> x>0 End.\nEnd.\n', ":3:"),
    ('ArchiveEntry "x"\nProblem [{x\'=1}]x>0\n', ":"),
    ('ArchiveEntry "x"\nProgramVariables Real x; End.\nProblem x>0 -> [{x\'=1, x\'=2}]x>0 End.\nEnd.\n', ":3:"),
])
def test_parse_errors_exit_2_with_line_and_column(tmp_path, text, where):
    r = run("verify", str(write(tmp_path, text)))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr + r.stdout
    assert f"m.kyx{where}" in r.stderr + r.stdout


def test_missing_file_and_usage_errors_exit_2(tmp_path):
    assert cli.main(["verify", str(tmp_path / "nope.kyx")]) == 2
    assert cli.main(["verify"]) == 2
    assert cli.main(["verify", "--timeout", "0", "intermediate"]) == 2
    assert cli.main(["frobnicate"]) == 2


def test_help_explains_exit_codes():
    r = run("verify", "--help")
    assert r.returncode == 0
    assert "exit status" in r.stdout and "open" in r.stdout


def test_export_parses_back_and_still_proves(tmp_path):
    out = tmp_path / "intermediate.kyx"
    assert cli.main(["export", "intermediate", "-o", str(out)]) == 0
    from dl.parse import parse_archive
    archive = parse_archive(out.read_text(), str(out))
    entry = archive.entries[0]
    assert entry.tactics and "loop(" in entry.tactics[-1].text
    original = parse_archive((ROOT / "models" / "intermediate.kyx").read_text())
    assert entry.problem == original.entries[0].problem


def test_an_empty_shard_still_writes_a_valid_report(tmp_path, capsys):
    model = write(tmp_path, VALID)
    assert cli.main(["verify", str(model), "--shard", "2/2", "--json", "--no-cache"]) == 0
    doc = validate_report(json.loads(capsys.readouterr().out))
    # no entry of its own, but the plan it is a shard of: merging it alone is refused
    assert {k: v for k, v in doc.items() if k not in ("plan", "signature")} == \
        {"schema_version": 1, "files": []}
    assert doc["plan"]["shard"] == [2, 2] and doc["plan"]["entries"] == 1
