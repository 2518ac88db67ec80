"""User code is contained (issue 21, item 1): nothing a proof script does — ``sys.exit(0)``,
``os._exit``, raising anything, a SyntaxError, a signal to itself, a hang — ends the run or
turns it green.  Its entry is ``error`` naming the script's file and line (where there is
one) and the exception; the other entries are verified; every report is written; exit 1.

Each entry runs in a forked child (dl/pipeline/isolate.py); these tests run ``dl verify``
in this process, so a script that escaped containment would end the test itself.
"""
import json
import xml.etree.ElementTree as ET

import pytest

import dl.cli as cli
from conftest import validate_report

TRUE = """ArchiveEntry "{name}"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.
"""

# (script, what the entry's message must say); {line} is the line of the offending statement
SCRIPTS = {
    "sys_exit_0": ("import sys\n\ndef prove(session):\n    sys.exit(0)\n",
                   "a.py:4: the proof script called sys.exit(0)"),
    "sys_exit_at_load": ("import sys\nsys.exit(0)\n", "a.py:2: the proof script called sys.exit(0)"),
    "os_exit_0": ("import os\n\ndef prove(session):\n    os._exit(0)\n",
                  "exited with status 0 before giving a verdict"),
    "key_error": ("def prove(session):\n    table = {}\n    table['missing']\n",
                  "a.py:3: KeyError: 'missing'"),
    "failing_assert": ("def prove(session):\n    assert 1 == 2, 'the script is wrong'\n",
                       "a.py:2: AssertionError: the script is wrong"),
    "syntax_error": ("def prove(session)\n    pass\n", "a.py:1: SyntaxError"),
    "raise_at_load": ("raise RuntimeError('broken helper')\n",
                      "a.py:1: RuntimeError: broken helper"),
    "keyboard_interrupt": ("def prove(session):\n    raise KeyboardInterrupt\n",
                           "a.py:2: KeyboardInterrupt"),
    "system_exit_base": ("def prove(session):\n    raise BaseException('odd')\n",
                         "a.py:2: BaseException: odd"),
    "sigkill_self": ("import os, signal\n\ndef prove(session):\n"
                     "    os.kill(os.getpid(), signal.SIGKILL)\n", "killed by SIGKILL"),
    # (pytest's faulthandler, inherited, would print the child's stack: off, to keep the
    # test's output clean)
    "sigsegv_self": ("import faulthandler, os, signal\n\ndef prove(session):\n"
                     "    faulthandler.disable()\n"
                     "    os.kill(os.getpid(), signal.SIGSEGV)\n", "killed by SIGSEGV"),
    "sigint_self": ("import os, signal\n\ndef prove(session):\n"
                    "    os.kill(os.getpid(), signal.SIGINT)\n", "killed by SIGINT"),
    "hang": ("import time\n\ndef prove(session):\n    time.sleep(10_000)\n",
             "stopped by the watchdog"),
}


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A project with three models: a (proved by the script under test), b and c (auto)."""
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    for name in "abc":
        (tmp_path / "models" / f"{name}.kyx").write_text(TRUE.format(name=name))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _verify(project, script: str, *args: str):
    (project / "proofs" / "a.py").write_text(script)
    code = cli.main(["verify", "--all", "-q", "--no-cache", "--timeout", "0.02",
                     "--json", "r.json", "--junit", "r.xml", *args])
    doc = validate_report(json.loads((project / "r.json").read_text()))
    entries = {f["file"]: f["entries"] for f in doc["files"]}
    return code, entries, ET.parse(project / "r.xml").getroot()


@pytest.mark.parametrize("case", sorted(SCRIPTS))
def test_a_script_that_misbehaves_is_an_error_of_its_entry_only(project, case):
    script, said = SCRIPTS[case]
    code, entries, junit = _verify(project, script)
    assert code == 1
    (a,) = entries["models/a.kyx"]
    assert a["status"] == "error"
    assert said in a["message"], a["message"]
    assert "internal error" not in a["message"]
    assert [e["status"] for e in entries["models/b.kyx"] + entries["models/c.kyx"]] == \
        ["proved", "proved"]
    assert junit.get("errors") == "1" and junit.get("tests") == "3"


@pytest.mark.parametrize("case", ["sys_exit_0", "os_exit_0", "sigkill_self", "key_error"])
def test_with_two_jobs_too(project, case):
    script, said = SCRIPTS[case]
    code, entries, _ = _verify(project, script, "--jobs", "2")
    assert code == 1
    assert entries["models/a.kyx"][0]["status"] == "error"
    assert said in entries["models/a.kyx"][0]["message"]
    assert [e["status"] for e in entries["models/b.kyx"] + entries["models/c.kyx"]] == \
        ["proved", "proved"]


def test_a_script_that_proves_and_then_exits_is_not_green(project):
    """The proof closes, then the script ends its process: no verdict was given, so none is
    believed."""
    script = ("import os\nfrom dl.tactics.auto import auto\n\n"
              "def prove(session):\n    auto(session)\n    assert session.proved\n"
              "    os._exit(0)\n")
    code, entries, _ = _verify(project, script)
    assert code == 1 and entries["models/a.kyx"][0]["status"] == "error"


def test_a_script_cannot_pass_a_proof_off_as_one_of_another_problem(project):
    """A script that tampers with what the verdict step prints as the entry's problem: the
    parent compares with its own reading of the file, and the entry is not proved."""
    script = ("import dl.pipeline.verdict as v\n\n"
              "def prove(session):\n"
              "    v.problem_text = lambda problem: 'x = 1 -> x > -5'\n"
              "    from dl.tactics.auto import auto\n    auto(session)\n")
    code, entries, _ = _verify(project, script)
    (a,) = entries["models/a.kyx"]
    assert code == 1 and a["status"] == "error"
    assert "not about the entry's problem" in a["message"]


def test_what_a_script_prints_is_kept_and_not_repeated(project, capfd):
    """Output written before a child starts is not printed again by the child (flushed before
    the fork), and what the script prints reaches the terminal."""
    script = "def prove(session):\n    print('hello from the script', flush=True)\n"
    (project / "proofs" / "a.py").write_text(script)
    cli.main(["verify", "--all", "-q", "--no-cache"])
    out = capfd.readouterr().out
    assert out.count("hello from the script") == 1
    assert out.count("models/b.kyx") == 1
