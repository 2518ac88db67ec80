"""Exit codes that mean one thing (issue 21, item 5): an internal error of dl has its own code
(4) in every command, never 1 (the code for "not proved") or a traceback; ``dl simulate``
exits 1 only for a certified violation; a sub-command's usage error prints that
sub-command's usage; an option with an optional value does not swallow a model name.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import dl.cli as cli
import dl.verify

ROOT = Path(__file__).resolve().parent.parent
BIG = "1" + "0" * 400            # no float holds it; exact arithmetic does

TRUE = """ArchiveEntry "t"
ProgramVariables Real x; End.
Problem {problem} End.
End.
"""


def _dl(cwd, *args, env=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    return subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_documented_codes():
    assert (cli.EXIT_PROVED, cli.EXIT_NOT_PROVED, cli.EXIT_USAGE, cli.EXIT_INTERNAL) == \
        (0, 1, 2, 4)
    assert "4 if dl itself failed" in cli.VERIFY_HELP
    readme = (ROOT / "README.md").read_text()
    for code in ("`0`", "`1`", "`2`", "`3`", "`4`", "`130`", "`143`"):
        assert code in readme


def test_an_internal_error_before_the_run_exits_4_without_a_traceback(monkeypatch, capsys):
    def broken(*args, **kwargs):
        return {}["a bug"]
    monkeypatch.setattr("dl.gate.plan", broken)
    assert cli.main(["verify", "simple1"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "internal error" in err and "KeyError" in err
    assert "Traceback" not in err


def test_an_internal_error_inside_a_proof_exits_4(tmp_path, monkeypatch, capsys):
    """``auto`` (dl's own code) raising: the entry is an error marked internal, the other
    entries are verified, the exit code is 4."""
    path = tmp_path / "m.kyx"
    path.write_text(TRUE.format(problem="x = 1 -> x > 0"))
    # a dl function that raises when handed a session: every frame is dl's own
    from dl.pipeline.results import problem_digest
    monkeypatch.setattr(dl.verify, "auto", problem_digest)
    assert cli.main(["verify", str(path), "-q", "--no-cache", "--json",
                     str(tmp_path / "r.json")]) == cli.EXIT_INTERNAL
    entry = json.loads((tmp_path / "r.json").read_text())["entries"][0]
    assert entry["status"] == "error" and "internal error" in entry["message"]
    assert "AttributeError" in entry["message"]


@pytest.mark.parametrize("command", [["export", "simple1"], ["report", "merge", "x.json"],
                                     ["explain", "simple1"], ["simulate", "simple1"]])
def test_every_command_turns_a_bug_into_exit_4(monkeypatch, capsys, command):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")
    monkeypatch.setattr("dl.export.export_model", broken)
    monkeypatch.setattr("dl.gate.merge", broken)
    monkeypatch.setattr("builtins.open", broken)
    import dl.report.explain_command as ec
    import dl.sim.command as sc
    monkeypatch.setattr(ec, "run", broken)
    monkeypatch.setattr(sc, "run", broken)
    assert cli.main(command) == cli.EXIT_INTERNAL
    assert "internal error" in capsys.readouterr().err


def test_keyboard_interrupt_outside_a_run_exits_130(monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "cmd_export", interrupted)
    assert cli.main(["export", "simple1"]) == 130


# ───────────────────────────── dl simulate ─────────────────────────────

@pytest.mark.parametrize("problem", [f"x = 0 -> [x := x + {BIG};] x >= 0",
                                     f"x >= 0 -> [{{x' = 1 & x <= {BIG}}}] x >= 0"])
def test_simulate_a_number_too_large_for_a_float_is_a_usage_error(tmp_path, capsys, problem):
    path = tmp_path / "big.kyx"
    path.write_text(TRUE.format(problem=problem))
    assert cli.main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "too large for floating point" in err
    # and it is true: dl verify proves it
    assert cli.main(["verify", str(path), "-q", "--no-cache"]) == 0


@pytest.mark.parametrize("trace", ['{"bad": 1', '{"points": 5}',
                                   '{"format": "dl-sim-trace/1", "points": [["a", "b"]], '
                                   '"choices": "zz"}', '[]', '"text"'])
def test_simulate_a_malformed_replay_trace_is_a_usage_error(tmp_path, capsys, trace):
    path = tmp_path / "m.kyx"
    path.write_text(TRUE.format(problem="x = 0 -> [x := x + 1;] x >= 0"))
    (tmp_path / "t.json").write_text(trace)
    assert cli.main(["simulate", str(path), "--replay", str(tmp_path / "t.json")]) == 2
    assert "t.json:1:1:" in capsys.readouterr().err


def test_a_terminal_that_is_not_utf8_gets_escapes_not_a_traceback(tmp_path):
    path = tmp_path / "m.kyx"
    path.write_text(TRUE.replace('"t"', '"naïve → ok"').format(
        problem="x = 0 -> [x := x + 1;] x >= 0"))
    for command in (["simulate", str(path), "--runs", "2"], ["verify", str(path), "--no-cache"]):
        proc = _dl(tmp_path, *command, env={"PYTHONIOENCODING": "ascii"})
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr and "UnicodeEncodeError" not in proc.stderr


# ───────────────────────────── the command line ─────────────────────────────

def test_an_unknown_verify_option_prints_the_verify_usage(capsys):
    assert cli.main(["verify", "--frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: dl verify")
    assert "unrecognized arguments: --frobnicate" in err


@pytest.mark.parametrize("option", ["--json", "--falsify"])
def test_an_optional_value_does_not_swallow_a_model_name(tmp_path, monkeypatch, capsys, option):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "car_brake.kyx").write_text(
        TRUE.format(problem="x = 1 -> x > 0"))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["verify", option, "car_brake", "--no-cache"]) == 0
    out = capsys.readouterr().out
    if option == "--json":
        assert json.loads(out)["entries"][0]["status"] == "proved"
    else:
        assert "models/car_brake.kyx" in out
    assert not (tmp_path / "car_brake").exists()


def test_an_explicit_value_is_still_a_file(tmp_path, monkeypatch, capsys):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "car_brake.kyx").write_text(
        TRUE.format(problem="x = 1 -> x > 0"))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["verify", "--json=car_brake", "car_brake", "--no-cache", "-q"]) == 0
    assert json.loads((tmp_path / "car_brake").read_text())["entries"][0]["status"] == "proved"


def test_an_existing_file_after_json_is_still_the_output(tmp_path, monkeypatch, capsys):
    """``--json report`` where ``report`` is an earlier report (no model of that name): it is
    the output file, as before."""
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "car_brake.kyx").write_text(
        TRUE.format(problem="x = 1 -> x > 0"))
    (tmp_path / "report").write_text("{}")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["verify", "--json", "report", "car_brake", "--no-cache", "-q"]) == 0
    assert json.loads((tmp_path / "report").read_text())["entries"][0]["status"] == "proved"
