"""What `--changed`'s read records cost, and what `--changed` saves, on this repository.

    .venv/bin/python bench/changed_benchmark.py

1. a warm `dl verify --all` (every answer cached) with the read recorder on, and with it
   replaced by a no-op (what the run cost before records): CPU seconds of this process and
   its children (git), best of three runs interleaved, so another process's load counts
   little;
2. `dl verify --changed HEAD` with nothing changed (the records say so: only git and the
   records' digests are read) against the warm `--all`;
3. the same after a change of one proof script that another loads (intermediate.py).

The figures are printed with the machine's load; nothing here is asserted.  Run it from a
clean checkout: this script lives in the project, and a program that runs dl from inside the
project counts as read by every proof script (so an edit of it re-verifies them all).
"""
from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import dl.cli as cli  # noqa: E402
from dl.pipeline import reads  # noqa: E402


def load() -> str:
    return "load %.1f" % os.getloadavg()[0]


def _cpu() -> float:
    """CPU seconds of this process and its finished children (git, for --changed)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def run(*args: str) -> float:
    start = _cpu()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        cli.main(["verify", "-q", *args])
    return _cpu() - start


def cpu_of(*args: str) -> float:
    return min(run(*args) for _ in range(3))


class _NoRecording:
    def __init__(self, root, ignore=()):
        self.recorder = reads.ReadRecorder([])
        self.recorder.opaque = "not recorded (benchmark)"

    def __enter__(self):
        return self.recorder

    def __exit__(self, *exc):
        return None


def main() -> None:
    os.chdir(ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        cache = str(Path(tmp) / "cache")
        run("--all", "--cache", cache)                                  # cold: fills it
        real = reads.recording
        with_records, without = [], []
        for _ in range(3):                    # interleaved: the same conditions for both
            with_records.append(run("--all", "--cache", cache))
            reads.recording = _NoRecording
            try:
                without.append(run("--all", "--cache", cache))
            finally:
                reads.recording = real
        with_records, without = min(with_records), min(without)
        print(f"warm --all: {with_records:6.2f} s CPU with read records, {without:6.2f} s "
              f"without ({100 * (with_records / without - 1):+.0f} %)  ({load()})")
        nothing = cpu_of("--changed", "HEAD", "--cache", cache)
        print(f"--changed HEAD, nothing changed: {nothing:6.2f} s CPU, against {with_records:6.2f}"
              f" s for the warm --all  ({load()})")
        script = ROOT / "proofs" / "intermediate.py"
        text = script.read_text(encoding="utf-8")
        try:
            script.write_text(text + "\n# a change\n", encoding="utf-8")
            one = cpu_of("--changed", "HEAD", "--cache", cache)
        finally:
            script.write_text(text, encoding="utf-8")
        print(f"--changed HEAD after editing proofs/intermediate.py (2 models): {one:6.2f} s CPU"
              f"  ({load()})")


if __name__ == "__main__":
    main()
