"""Faults end in a report, never a traceback (issue 21, item 3).

Each fault gives one clear line on standard error, the entries it touched ``error`` (or the
proof cache bypassed with a warning), the other results and the reports written, and the
documented exit code (README's table): a cache that cannot be used, cannot be written or holds
things that are not entries; a z3 that answers ``sat`` without a model or never returns; an
unwritable ``--dump-smt``/``--falsify`` folder or report path; standard output closed early or
full; inputs that are not regular files or are too large; an absurdly long entry name;
``--jobs`` and ``--timeout`` out of range.

(The tests run as root on CI machines, where permission bits do not stop writes: a
read-only or full disk is made by failing the write itself.)
"""
import errno
import json
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import z3

import dl.cli as cli
from conftest import validate_report
from dl import gate
from dl.arith import z3bridge
from dl.report.text import summary

ROOT = Path(__file__).resolve().parent.parent
GUARD = 120          # seconds: a hang guard only

TRUE = """ArchiveEntry "{name}"
ProgramVariables Real x; End.
Problem x = 1 -> x > 0 End.
End.
"""

MALFORMED = """ArchiveEntry "broken"
ProgramVariables Real x; End.
Problem x = 1 -> x > End.
End.
"""


@pytest.fixture
def two(tmp_path, monkeypatch):
    """Two true models in a project; the working directory is the project."""
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "a.kyx").write_text(TRUE.format(name="a"))
    (tmp_path / "models" / "b.kyx").write_text(TRUE.format(name="b").replace("x > 0",
                                                                              "x >= 1"))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _verify(*args):
    return cli.main(["verify", "--all", "-q", *args])


def _dl(cwd, *args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    kw.setdefault("capture_output", True)
    return subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], cwd=cwd, env=env,
                          text=True, timeout=GUARD, **kw)


# ───────────────────────────── the proof cache ─────────────────────────────

def test_a_cache_folder_that_is_a_file_is_bypassed_with_a_warning(two, capsys):
    (two / "cache").write_text("not a folder")
    assert _verify("--cache", "cache") == 0
    err = capsys.readouterr().err
    assert "warning: the proof cache cache cannot be used" in err
    assert "Traceback" not in err


def test_a_cache_that_cannot_be_written_is_said_once_and_the_run_goes_on(two, capsys,
                                                                         monkeypatch):
    """A read-only or foreign cache folder: every store fails (here: the rename does)."""
    real = os.replace

    def read_only(src, dst, *a, **kw):
        if str(dst).endswith(".json") and "cache" in str(dst):
            raise OSError(errno.EROFS, "Read-only file system", str(dst))
        return real(src, dst, *a, **kw)
    monkeypatch.setattr(os, "replace", read_only)
    assert _verify("--cache", "cache") == 0
    err = capsys.readouterr().err
    assert "the proof cache could not be written (Read-only file system" in err
    assert err.count("could not be written") == 1
    assert not list((two / "cache").rglob("*.tmp")), "a temporary file was left behind"


def test_a_full_disk_leaves_no_temporary_file(two, capsys, monkeypatch):
    real = Path.write_text

    def full(self, data, *a, **kw):
        if self.suffix == ".tmp":
            real(self, data[:10], *a, **kw)         # a torn write, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, data, *a, **kw)
    monkeypatch.setattr(Path, "write_text", full)
    assert _verify("--cache", "cache") == 0
    assert "No space left on device" in capsys.readouterr().err
    assert not list((two / "cache").rglob("*.tmp"))


def test_directories_and_fifos_in_place_of_cache_entries(two, capsys):
    """Entries replaced by a directory or a FIFO: rejected (never read: a FIFO would hang),
    re-proved, and stores in their place fail with a warning."""
    assert _verify("--cache", "cache", "--timeout", "0.1") == 0
    entries = sorted((two / "cache").rglob("*.json"))
    assert len(entries) >= 2
    for n, path in enumerate(entries):
        path.unlink()
        if n % 2:
            path.mkdir()
        else:
            os.mkfifo(path)
    capsys.readouterr()
    assert _verify("--cache", "cache", "--timeout", "0.1") == 0
    err = capsys.readouterr().err
    assert "failed their integrity check and were ignored" in err
    assert "could not be written" in err


def test_a_damaged_cache_entry_is_warned_about(two, capsys):
    assert _verify("--cache", "cache") == 0
    path = next((two / "cache").rglob("*.json"))
    path.write_text("{}")
    capsys.readouterr()
    assert _verify("--cache", "cache") == 0
    assert "failed their integrity check" in capsys.readouterr().err


def test_a_replaced_key_is_warned_about(two, capsys, monkeypatch, tmp_path_factory):
    home = tmp_path_factory.mktemp("xdg")
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    assert _verify() == 0
    key = home / "dl-verify" / "key"
    key.chmod(0o644)                     # others can read it: it is replaced
    capsys.readouterr()
    assert _verify() == 0
    assert "proof cache key" in capsys.readouterr().err


# ───────────────────────────── the oracle ─────────────────────────────

def test_z3_sat_without_a_model_is_no_answer(monkeypatch):
    from dl.parse.parser import parse_formula

    def no_model(self):
        raise z3.Z3Exception("model is not available")
    monkeypatch.setattr(z3.Solver, "model", no_model)
    answer = z3bridge.decide(parse_formula("x > 0"), timeout=1.0)
    assert answer.status == "unknown"
    assert "sat without a model" in answer.reason


def test_the_watchdog_stops_a_z3_that_never_returns(two, monkeypatch, capsys):
    def never(*args, **kwargs):
        time.sleep(10_000)
    monkeypatch.setattr(z3bridge, "_ask", never)
    started = time.monotonic()
    assert _verify("--no-cache", "--timeout", "0.02", "--json", "r.json") == 1
    assert time.monotonic() - started < GUARD
    doc = validate_report(json.loads((two / "r.json").read_text()))
    for f in doc["files"]:
        assert [e["status"] for e in f["entries"]] == ["error"]
        assert "stopped by the watchdog" in f["entries"][0]["message"]


# ───────────────────────────── folders and report paths ─────────────────────────────

@pytest.mark.parametrize("option", ["--dump-smt", "--falsify"])
def test_an_unwritable_output_folder_is_a_usage_error(two, capsys, option):
    (two / "file").write_text("")
    assert _verify(option, "file/sub") == 2
    err = capsys.readouterr().err
    assert f"{option} file/sub: cannot create the folder" in err


def test_an_smt_dump_that_fails_midway_is_a_warning(two, capsys, monkeypatch):
    real = Path.write_text

    def full(self, data, *a, **kw):
        if self.suffix == ".smt2":
            raise OSError(errno.ENOSPC, "No space left on device", str(self))
        return real(self, data, *a, **kw)
    monkeypatch.setattr(Path, "write_text", full)
    assert _verify("--no-cache", "--dump-smt", "smt") == 0
    assert "the SMT-LIB dump could not be written" in capsys.readouterr().err


def test_an_unwritable_json_path_loses_only_the_json(two, capsys):
    (two / "adir").mkdir()
    assert _verify("--json", "adir", "--junit", "r.xml") == 2
    err = capsys.readouterr().err
    assert "cannot write the JSON report to adir" in err
    assert ET.parse(two / "r.xml").getroot().get("tests") == "2"


def test_an_unwritable_junit_path_loses_only_the_junit(two, capsys):
    assert _verify("--json", "r.json", "--junit", "missing/r.xml") == 2
    assert "cannot write the JUnit report to missing/r.xml" in capsys.readouterr().err
    validate_report(json.loads((two / "r.json").read_text()))
    assert not list(two.glob("missing*"))


def test_an_input_error_run_whose_json_cannot_be_written_exits_2(two, capsys):
    (two / "models" / "c.kyx").write_text(MALFORMED)
    assert _verify("--json", "missing/r.json") == 2


def test_an_unwritable_merge_output_is_a_clear_error(two, capsys):
    assert _verify("--json", "r.json") == 0
    assert cli.main(["report", "merge", "r.json", "-o", "missing/m.json",
                     "--junit", "m.xml"]) == 2
    assert "cannot write the merged JSON report" in capsys.readouterr().err
    assert (two / "m.xml").exists()


def test_stdout_closed_early_still_writes_the_reports(two):
    """``dl verify --all | head -1``: the reader goes away after one line."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, str(ROOT / "cli.py"), "verify", "--all",
                             "--json", "r.json", "--junit", "r.xml"], cwd=two, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=GUARD) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err
    validate_report(json.loads((two / "r.json").read_text()))
    assert ET.parse(two / "r.xml").getroot().get("tests") == "2"


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_a_full_stdout_is_a_clear_error_and_the_files_are_written(two):
    with open("/dev/full", "w") as full:
        proc = _dl(two, "verify", "--all", "--json", "r.json", "--junit", "r.xml",
                   stdout=full, capture_output=False, stderr=subprocess.PIPE)
    assert proc.returncode == 2
    assert "cannot write to standard output: No space left on device" in proc.stderr
    assert "Traceback" not in proc.stderr
    validate_report(json.loads((two / "r.json").read_text()))


# ───────────────────────────── bounded inputs ─────────────────────────────

@pytest.mark.parametrize("kind", ["fifo", "dev_zero_link", "dev_urandom", "too_large"])
def test_inputs_that_are_not_small_regular_files_are_refused(tmp_path, kind):
    target = tmp_path / "m.kyx"
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "dev_zero_link":
        target.symlink_to("/dev/zero")
    elif kind == "dev_urandom":
        target = Path("/dev/urandom")
    else:
        with open(target, "wb") as fh:           # sparse: no disk used
            fh.truncate(17 * 1024 * 1024)
    proc = _dl(tmp_path, "verify", str(target))
    assert proc.returncode == 2
    assert "cannot read:" in proc.stderr
    assert ("not a regular file" in proc.stderr) if kind != "too_large" \
        else ("dl reads at most" in proc.stderr)
    assert "Traceback" not in proc.stderr


def test_an_absurdly_long_entry_name_is_an_error_of_its_entry(tmp_path, capsys):
    path = tmp_path / "long.kyx"
    path.write_text(TRUE.format(name="n" * 2_000_000) + TRUE.format(name="short"))
    assert cli.main(["verify", str(path), "-q", "--no-cache", "--json", str(tmp_path / "r.json")]) == 2
    doc = json.loads((tmp_path / "r.json").read_text())
    first, second = doc["entries"]
    assert first["status"] == "error" and "characters long (at most 1,000)" in first["message"]
    assert len(first["name"]) < 100
    assert second["status"] == "proved"


# ───────────────────────────── options ─────────────────────────────

def test_jobs_never_starts_more_workers_than_entries_or_cores():
    assert gate.worker_count(100_000, 3) <= 3
    assert gate.worker_count(100_000, 10_000) <= (os.cpu_count() or 1)
    assert gate.worker_count(1, 5) == 1


def test_jobs_100000_runs_with_few_processes(two):
    info = gate.RunInfo()
    gate.run(*gate.plan(["models/a.kyx", "models/b.kyx"]), jobs=100_000, info=info)
    assert info.workers <= 2


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0"])
def test_timeout_must_be_a_positive_finite_number(two, capsys, value):
    assert _verify(f"--timeout={value}") == 2
    assert "--timeout must be a positive finite number" in capsys.readouterr().err


def test_the_jobs_summary_does_not_present_summed_time_as_wall_time():
    from dl.pipeline.results import EntryResult, FileResult
    results = [FileResult("m.kyx", [EntryResult("a", "open", 3.0, ""),
                                    EntryResult("b", "open", 3.0, "")])]
    line = summary(results, wall=3.2, workers=2)
    assert "3.20 s wall clock" in line and "6.00 s summed over the entries in 2 processes" in line
    assert summary(results) .endswith("(6.00 s)")


@pytest.mark.parametrize("command", ["simulate", "explain"])
def test_the_other_commands_refuse_a_fifo_too(tmp_path, command):
    target = tmp_path / "m.kyx"
    os.mkfifo(target)
    proc = _dl(tmp_path, command, str(target))
    assert proc.returncode == 2
    assert "not a regular file" in proc.stderr


def test_a_replay_trace_that_is_a_fifo_is_refused(tmp_path):
    model = tmp_path / "m.kyx"
    model.write_text(TRUE.format(name="t").replace("x = 1 -> x > 0",
                                                   "x = 0 -> [x := x + 1;] x >= 0"))
    os.mkfifo(tmp_path / "t.json")
    proc = _dl(tmp_path, "simulate", str(model), "--replay", str(tmp_path / "t.json"))
    assert proc.returncode == 2
    assert "cannot read the trace" in proc.stderr
