"""What ``dl`` imports at start-up, checked deterministically (module names, not timings).

``dl verify`` of a one-entry trivial file must not import what only other work needs:
sympy (Darboux and solution search), numpy/matplotlib (simulation, plots), the report modules
beyond the text report (explain, outline, render, latex), the Bellerophon interpreter (only
entries with a tactic), simulation, the chain generator, the archive writer, the proof cache
(with ``--no-cache``), XML (the JUnit writer), process pools and ``subprocess``, and
``dataclasses``, ``hashlib``, ``json`` and ``ast``.
``dl --help`` must not import z3, the kernel, the parser or dataclasses.  Each costs
start-up time on every run of the CLI (and in every CLI subprocess of the test suite); the
figures are in ``bench/speed.py startup``.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

TRIVIAL = """ArchiveEntry "trivial"
ProgramVariables Real x; End.
Problem x >= 0 -> x + 1 > 0 End.
End.
"""

# each entry is proved in a child process (dl/pipeline/isolate.py): the modules counted are
# the parent's and those of the child that proved the entry (read at the end of its work)
PROBE = """
import io, sys, contextlib, marshal, os, tempfile
sys.path.insert(0, sys.argv[1])
import dl.cli as cli
where = tempfile.mktemp()
if "verify" in sys.argv[2:]:
    import dl.gate as gate
    real = gate._item_in_child
    def probed(*a, **k):
        out = real(*a, **k)
        with open(where, "wb") as fh:
            fh.write(marshal.dumps(sorted(sys.modules)))
        return out
    gate._item_in_child = probed
out = io.StringIO()
with contextlib.redirect_stdout(out):
    code = cli.main(sys.argv[2:])
modules = set(sys.modules)       # before the probe's own json
if os.path.exists(where):
    with open(where, "rb") as fh:
        modules |= set(marshal.loads(fh.read()))
    os.unlink(where)
modules.discard("marshal"); modules.discard("tempfile")
import json
print(json.dumps({"code": code, "out": out.getvalue(), "modules": sorted(modules)}))
"""

# never imported by `dl verify -q --no-cache` of the trivial file (a module or its package)
NOT_FOR_VERIFY = [
    "sympy", "mpmath", "numpy", "matplotlib",
    "dl.report.explain", "dl.report.explain_command", "dl.report.outline", "dl.report.render",
    "dl.report.latex", "dl.report.document", "dl.notation", "dl.report.display",
    "dl.tactics.bellerophon", "dl.tactics.script",
    # dl.sim.evaluate (the z3 translation of formulas) is read by the vacuity checks, which
    # run after every proof; the simulator, the certifier and the enclosures are not
    "dl.sim.simulate", "dl.sim.certify", "dl.sim.interval", "dl.sim.ode_enclosure",
    "dl.sim.sampling", "dl.sim.plot", "dl.sim.command", "dl.vacuity.deeper", "dl.chain.proof", "dl.chain.model", "dl.export", "dl.parse.writer",
    "dl.arith.cache", "dl.arith.poly",
    "xml", "multiprocessing", "concurrent", "subprocess", "urllib.request", "email", "http",
    # the records are written by hand (dl/records.py), SHA-256 comes from dl/digest.py, json
    # only for --json, ast only for --changed
    "dataclasses", "inspect", "hashlib", "_hashlib", "json", "ast",
]
NOT_FOR_HELP = ["z3", "dl.syntax", "dl.kernel", "dl.parse", "dl.verify", "dl.gate", "dataclasses",
                "sympy", "numpy", "dl.report"]


def run_cli(*args: str) -> dict:
    # `-c` with json after the run: the modules are read in the same process that ran `dl`
    proc = subprocess.run([sys.executable, "-c", PROBE, str(ROOT), *args], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def loaded(modules: list[str], names: list[str]) -> list[str]:
    return [m for m in modules if any(m == n or m.startswith(n + ".") for n in names)]


def test_verify_of_a_trivial_file_imports_only_what_it_needs(tmp_path):
    f = tmp_path / "trivial.kyx"
    f.write_text(TRIVIAL)
    result = run_cli("verify", "-q", "--no-cache", str(f))
    assert result["code"] == 0 and "PROVED" in result["out"]     # it did the work
    assert "z3" in result["modules"] and "dl.kernel" in result["modules"]
    assert loaded(result["modules"], NOT_FOR_VERIFY) == []


def test_help_imports_neither_z3_nor_the_verifier():
    result = run_cli("--help")
    assert result["code"] == 0 and "dl verify" in result["out"]
    assert loaded(result["modules"], NOT_FOR_HELP) == []


def test_the_lazy_writer_is_still_there():
    # dl.parse imports its writer on first use; the names are unchanged
    from dl.parse import parse_archive, write_archive, write_entry
    archive = parse_archive(TRIVIAL)
    assert parse_archive(write_archive(archive)).entries[0].problem == archive.entries[0].problem
    assert "x >= 0" in write_entry(archive.entries[0])
