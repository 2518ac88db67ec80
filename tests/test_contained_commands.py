"""``dl explain`` and ``dl chain`` run their proof contained, as ``dl verify`` does (issue 21):
a proof script's ``sys.exit`` or exception is one line and exit 1, never a silent 0 or a
traceback; Ctrl-C or SIGTERM — also while z3 is inside a check, where z3's own handler would
turn it into an ``unknown`` — stops the command at once with exit 130 / 143.

Deterministic: the signal is sent once the proof has written its marker file (it then sits
inside z3); the timeouts below only guard against a hang.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import dl.cli as cli
from dl.pipeline import isolate

ROOT = Path(__file__).resolve().parent.parent
GUARD = 60            # seconds: only a hang guard, never a verdict

TRUE = """ArchiveEntry "a"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.
"""

# a question z3 does not finish (Fermat for cubes, in the integers)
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

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux") or
                                not isolate.can_contain(),
                                reason="reads /proc; the containment uses fork")


@pytest.fixture
def project(tmp_path, monkeypatch):
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    (tmp_path / "models" / "a.kyx").write_text(TRUE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("script, said", [
    # at load time: outside any entry, so the contained child says it (one line)
    ("import sys\nsys.exit(0)\n", "a.py:2: the proof script called sys.exit(0)"),
    ("import os\nos._exit(0)\n", "exited with status 0"),
    ("import os\n\ndef prove(session):\n    os._exit(0)\n", "exited with status 0"),
    # raised by the script, not a Ctrl-C: no "interrupted", no 130
    ("def prove(session):\n    raise KeyboardInterrupt\n", "a.py:2: KeyboardInterrupt"),
])
def test_explain_a_script_that_ends_its_process_is_one_line_and_exit_1(project, capsys,
                                                                       script, said):
    (project / "proofs" / "a.py").write_text(script)
    code = cli.main(["explain", "a", "--timeout", "0.5"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "Traceback" not in err
    (line,) = [ln for ln in err.splitlines() if ln.strip()]
    assert line.startswith("dl explain: ") and said in line, line


@pytest.mark.parametrize("script, said", [
    ("import sys\n\ndef prove(session):\n    sys.exit(0)\n",
     "a.py:4: the proof script called sys.exit(0)"),
])
def test_explain_a_script_that_raises_in_its_proof_is_explained_and_exit_1(project, capsys,
                                                                           script, said):
    """Inside the proof the entry is an error (as in ``dl verify``): explained, exit 1."""
    (project / "proofs" / "a.py").write_text(script)
    code = cli.main(["explain", "a", "--timeout", "0.5"])
    out, err = capsys.readouterr()
    assert code == 1, err
    assert "Traceback" not in out + err
    assert f"the proof script stopped: {project / 'proofs' / said}" in out


def test_explain_output_still_reaches_a_captured_stdout(project, capsys):
    code = cli.main(["explain", "a", "--timeout", "2"])
    out = capsys.readouterr().out
    assert code == 0
    assert "x>0" in out.replace(" ", "")


@pytest.mark.parametrize("end, said", [
    (lambda: sys.exit(0), "sys.exit(0)"),
    (lambda: os._exit(0), "dl chain: the proof process exited with status 0"),
])
def test_chain_a_proof_that_exits_is_not_proved_and_exit_1(monkeypatch, capsys, end, said):
    from dl.chain import proof
    monkeypatch.setattr(proof, "prove", lambda session: end())
    code = cli.main(["chain", "1", "--no-cache", "--timeout", "0.5"])
    out, err = capsys.readouterr()
    assert code == 1, err
    assert said in out + err and "Traceback" not in out + err


def _start(cwd: Path, program: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-c", program], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(marker: Path, proc: subprocess.Popen) -> int:
    deadline = time.monotonic() + GUARD
    while not (marker.exists() and marker.read_text()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the proof never started"
        time.sleep(0.02)
    return int(marker.read_text())


def _eventually_gone(pid: int) -> bool:
    deadline = time.monotonic() + GUARD
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except OSError:
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.05)
    return False


def _signalled(proc, marker, sig) -> tuple[int, str]:
    child = _wait_for(marker, proc)
    time.sleep(0.1)                      # well inside s.check()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=GUARD)
    assert _eventually_gone(child), "the proof process was left running"
    return proc.returncode, err


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_explain_a_signal_inside_z3_stops_it(project, sig, code):
    marker = project / "started"
    (project / "proofs" / "a.py").write_text(INSIDE_Z3.format(marker=str(marker)))
    proc = _start(project, "import sys, dl.cli; sys.exit(dl.cli.main(['explain', 'a']))")
    got, err = _signalled(proc, marker, sig)
    assert got == code, err
    assert "interrupted" in err and "Traceback" not in err


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_chain_a_signal_inside_z3_stops_it(tmp_path, sig, code):
    marker = tmp_path / "started"
    script = tmp_path / "inside_z3.py"
    script.write_text(INSIDE_Z3.format(marker=str(marker)))
    program = ("import sys, dl.cli, dl.chain.proof as proof, runpy\n"
               f"proof.prove = runpy.run_path({str(script)!r})['prove']\n"
               "sys.exit(dl.cli.main(['chain', '1', '--no-cache']))\n")
    proc = _start(tmp_path, program)
    got, err = _signalled(proc, marker, sig)
    assert got == code, err
    assert "interrupted" in err and "Traceback" not in err
