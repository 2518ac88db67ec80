"""The watchdog stops a proof that makes no progress, not one that proves slowly (issue 21).

A contained child (dl/pipeline/isolate.py) beats before and after every arithmetic question
and, rate-limited, at every proof step (``ProofSession.apply``).  So a long stretch of
pure-Python proving — on a loaded machine, under a small ``--timeout`` — is never killed as
stalled, while a script stuck in code that makes no proof step still is.

The stall limit is made small here (``isolate.stall_for``, which the gate asks); the stepping
script runs for four stall limits, beating at most every ``STEP_BEAT_INTERVAL`` (a fifth of
one): a generous ratio, and the spinning script is killed whatever the machine's speed.
"""
import json
import sys

import pytest

import dl.cli as cli
from dl.pipeline import isolate

STALL = 1.0           # seconds without a sign of progress before a child is killed (here)

TRUE = """ArchiveEntry "{name}"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.
"""

# many cheap kernel steps (implyR, then rolled back), no arithmetic question, 4 x STALL long
STEPPER = """import time

def prove(session):
    g = session.goals()[0]
    end = time.monotonic() + {seconds}
    while time.monotonic() < end:
        snap = session.snapshot()
        session.apply(g, "implyR", 1)
        session.restore(snap)
"""

SPINNER = """def prove(session):
    while True:
        pass
"""

pytestmark = pytest.mark.skipif(not isolate.can_contain(), reason="containment uses fork")


@pytest.fixture
def project(tmp_path, monkeypatch):
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    for name in "ab":
        (tmp_path / "models" / f"{name}.kyx").write_text(TRUE.format(name=name))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(isolate, "stall_for", lambda timeout: STALL)
    return tmp_path


def _verify(project, script: str) -> tuple[int, dict]:
    (project / "proofs" / "a.py").write_text(script)
    code = cli.main(["verify", "--all", "-q", "--no-cache", "--timeout", "0.1",
                     "--json", "r.json"])
    doc = json.loads((project / "r.json").read_text())
    return code, {f["file"]: f["entries"][0] for f in doc["files"]}


def test_a_script_making_proof_steps_is_not_stopped_as_stalled(project):
    assert isolate.STEP_BEAT_INTERVAL * 4 <= STALL
    code, entries = _verify(project, STEPPER.format(seconds=4 * STALL))
    a = entries["models/a.kyx"]
    assert "watchdog" not in a["message"], a["message"]
    assert a["status"] != "error", a["message"]
    assert entries["models/b.kyx"]["status"] == "proved"


def test_a_script_spinning_without_proof_steps_is_stopped(project):
    code, entries = _verify(project, SPINNER)
    assert code == 1
    a = entries["models/a.kyx"]
    assert a["status"] == "error"
    assert "stopped by the watchdog" in a["message"]
    assert "no proof step" in a["message"]
    assert entries["models/b.kyx"]["status"] == "proved"


def test_steps_beat_at_most_once_per_interval():
    """Outside a contained child nothing beats; inside, a burst of steps gives few beats."""
    from dl.arith import z3bridge
    assert z3bridge.settings.step_beat is None

    def work(_task):
        beats = []
        import os
        write = os.write
        os.write = lambda fd, data: beats.append(data) or len(data)   # count, do not send
        try:
            for _ in range(100_000):
                z3bridge.settings.step_beat()
        finally:
            os.write = write
        return len(beats)

    out = isolate.run_contained([(0, None)], work, 1, 60.0)[0]
    assert out.kind == "done", out.message
    assert out.value <= 50          # 100,000 calls: a beat per 0.2 s, never one per call


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q", "-n", "0"]))
