"""Signals as a CI runner expects (issue 21, item 4): Ctrl-C (SIGINT) or SIGTERM stops the run
promptly — the proof processes killed and reaped, also with ``--jobs 2`` — writes the partial
report marked interrupted (text, JSON, JUnit) and exits 130 (143 for SIGTERM); a second
Ctrl-C never hangs; a SIGKILL of dl leaves no proof process behind.

Deterministic: the signal is sent when the proof script has written its marker file (it
then sleeps, or sits inside z3); the timeouts below only guard against a hang.
"""
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import validate_report

ROOT = Path(__file__).resolve().parent.parent
GUARD = 60          # seconds: only a hang guard, never a verdict

TRUE = """ArchiveEntry "{name}"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.
"""

SLEEPER = """import os, time
from pathlib import Path

def prove(session):
    Path({marker!r}).write_text(str(os.getpid()))
    time.sleep(10_000)
"""

# a question z3 does not finish (Fermat for cubes, in the integers): the script is inside
# z3's check when the signal comes, where z3's own SIGINT handler would answer "unknown"
INSIDE_Z3 = """import os
from pathlib import Path
import z3

def prove(session):
    x, y, z = z3.Ints("x y z")
    s = z3.Solver()
    s.add(x > 0, y > 0, z > 0, x**3 + y**3 == z**3)
    Path({marker!r}).write_text(str(os.getpid()))
    s.check()
"""


def _project(tmp_path: Path, script: str) -> Path:
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    for name in "abcd":
        (tmp_path / "models" / f"{name}.kyx").write_text(TRUE.format(name=name))
    marker = tmp_path / "started"
    (tmp_path / "proofs" / "b.py").write_text(script.format(marker=str(marker)))
    return marker


def _start(tmp_path: Path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, str(ROOT / "cli.py"), "verify", "--all",
                             "--no-cache", "--json", "r.json", "--junit", "r.xml", *args],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_for(marker: Path, proc: subprocess.Popen) -> int:
    deadline = time.monotonic() + GUARD
    while not (marker.exists() and marker.read_text()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the proof script never started"
        time.sleep(0.02)
    return int(marker.read_text())


def _gone(pid: int) -> bool:
    """The process no longer exists (or is a zombie no one reaps: not running)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


def _eventually_gone(pid: int) -> bool:
    deadline = time.monotonic() + GUARD
    while not _gone(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc; the containment uses fork")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_signal_stops_the_run_and_writes_the_partial_report(tmp_path, sig, code, jobs):
    marker = _project(tmp_path, SLEEPER)
    proc = _start(tmp_path, "--jobs", jobs)
    child = _wait_for(marker, proc)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=GUARD)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    name = signal.Signals(sig).name
    assert f"INTERRUPTED ({name})" in out
    doc = validate_report(json.loads((tmp_path / "r.json").read_text()))
    assert doc["interrupted"] == name
    statuses = {f["file"]: [e["status"] for e in f["entries"]] for f in doc["files"]}
    assert statuses["models/b.kyx"] == ["error"]          # interrupted, never "proved"
    if jobs == "1":
        assert statuses["models/a.kyx"] == ["proved"]      # finished before b started
    assert statuses["models/d.kyx"] == ["error"]           # never started
    junit = ET.parse(tmp_path / "r.xml").getroot()
    assert "interrupted" in junit.get("name")
    assert _eventually_gone(child), "the proof process was left running"


def test_ctrl_c_inside_z3_stops_the_run_and_is_no_unknown(tmp_path):
    marker = _project(tmp_path, INSIDE_Z3)
    proc = _start(tmp_path)
    child = _wait_for(marker, proc)
    time.sleep(0.1)                      # well inside s.check()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=GUARD)
    assert proc.returncode == 130, err
    doc = json.loads((tmp_path / "r.json").read_text())
    files = {f["file"]: f["entries"] for f in doc["files"]}
    assert files["models/b.kyx"][0]["status"] == "error"
    assert "interrupted" in files["models/b.kyx"][0]["message"]
    # the run stopped: the models after b were not verified
    assert [e["status"] for e in files["models/c.kyx"] + files["models/d.kyx"]] == \
        ["error", "error"]
    assert _eventually_gone(child)


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_second_ctrl_c_never_hangs(tmp_path, jobs):
    marker = _project(tmp_path, SLEEPER)
    proc = _start(tmp_path, "--jobs", jobs)
    child = _wait_for(marker, proc)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=GUARD)
    assert proc.returncode == 130
    assert _eventually_gone(child)


def test_sigkill_of_dl_leaves_no_proof_process(tmp_path):
    marker = _project(tmp_path, SLEEPER)
    proc = _start(tmp_path, "--jobs", "2")
    child = _wait_for(marker, proc)
    proc.kill()
    proc.communicate(timeout=GUARD)
    assert _eventually_gone(child), "the proof process outlived dl (an orphan)"
