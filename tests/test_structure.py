"""One pipeline, one direction: no module imports one above it (every import counts, also
those inside functions — the old circle bellerophon -> dl.verify -> bellerophon was one)."""
import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# no exceptions: the Jupyter display hooks are registered from the report layer
# (dl/report/display.py) and the mathematical printers live beside dl.printer (dl/notation.py)
ALLOWED: set = set()


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted((ROOT / "dl").rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    out["cli"] = ROOT / "cli.py"
    return out


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return {m for m in found if m == "cli" or m.startswith("dl")}


MODULES = _modules()


@functools.cache
def _graph() -> dict[str, set[str]]:
    """Every module's imports: read when a test first asks (parsing every module costs seconds,
    which each xdist worker would otherwise pay at collection)."""
    return {name: _imports(path) for name, path in MODULES.items()}

BELOW_THE_PIPELINE = ("dl.syntax", "dl.semantics", "dl.printer", "dl.notation", "dl.kernel", "dl.parse",
                      "dl.arith", "dl.tactics")
PIPELINE_AND_ABOVE = ("dl.pipeline", "dl.verify", "dl.gate", "dl.report", "dl.export",
                      "dl.sim.command", "dl.serve", "dl.cli", "cli")


def _under(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _violations(importers, forbidden):
    return sorted((a, b) for a, deps in _graph().items() if _under(a, importers)
                  for b in deps if _under(b, forbidden)
                  and not any(a == x and _under(b, (y,)) for x, y in ALLOWED))


def test_the_graph_is_read():
    assert "dl.verify" in _graph()["dl.gate"]
    assert "dl.pipeline.verdict" in _graph()["dl.verify"]


def test_kernel_parser_oracle_and_tactics_never_import_the_pipeline():
    assert _violations(BELOW_THE_PIPELINE, PIPELINE_AND_ABOVE) == []


@pytest.mark.parametrize("layer, above", [
    ("dl.pipeline.locate", ("dl.pipeline.results", "dl.pipeline.verdict", "dl.verify",
                            "dl.gate", "dl.report", "dl.cli", "dl.tactics", "dl.kernel")),
    ("dl.pipeline.results", ("dl.pipeline.verdict", "dl.verify", "dl.gate", "dl.report", "dl.cli")),
    # containment runs any work; it knows nothing of proofs, verdicts or reports
    ("dl.pipeline.isolate", ("dl.pipeline.verdict", "dl.pipeline.results", "dl.verify",
                             "dl.gate", "dl.report", "dl.cli", "dl.tactics", "dl.kernel")),
    ("dl.pipeline.verdict", ("dl.verify", "dl.gate", "dl.report", "dl.cli", "dl.tactics.auto",
                             "dl.tactics.bellerophon")),
    ("dl.pipeline.reads", ("dl.pipeline.results", "dl.pipeline.verdict", "dl.verify",
                           "dl.gate", "dl.report", "dl.cli", "dl.tactics", "dl.kernel")),
    ("dl.pipeline.changes", ("dl.pipeline.verdict", "dl.verify", "dl.gate", "dl.report",
                             "dl.cli", "dl.tactics", "dl.kernel")),
    ("dl.pipeline.merge_checks", ("dl.gate", "dl.report.text", "dl.cli", "dl.tactics",
                                  "dl.kernel")),
    ("dl.report.signing", ("dl.pipeline", "dl.verify", "dl.gate", "dl.cli", "dl.tactics",
                           "dl.kernel")),
    ("dl.verify", ("dl.gate", "dl.report", "dl.export", "dl.cli")),
    ("dl.report.text", ("dl.verify", "dl.gate", "dl.cli")),
    ("dl.gate", ("dl.cli",)),
    # the vacuity checks run after the proof and only read it: they may use the kernel, the
    # tactics and the simulator, never the pipeline that calls them or the reports
    ("dl.vacuity", ("dl.pipeline", "dl.verify", "dl.gate", "dl.report", "dl.cli",
                    "dl.sim.command", "dl.sim.simulate")),
])
def test_each_pipeline_step_imports_only_steps_before_it(layer, above):
    assert _violations((layer,), above) == []


def test_only_the_entry_points_import_the_cli():
    """``dl.cli`` is imported by ``python -m dl`` and the repository's ``cli.py`` only; the
    top-level ``cli`` module is imported by nothing (the wheel does not ship it)."""
    assert sorted(a for a, deps in _graph().items() if "dl.cli" in deps) == ["cli", "dl.__main__"]
    assert sorted(a for a, deps in _graph().items() if "cli" in deps) == []


def test_only_the_verdict_step_says_proved():
    """``"proved"`` as a status is written in one place of the pipeline."""
    writers = []
    for name in ("dl.verify", "dl.gate", "dl.pipeline.results", "dl.pipeline.verdict"):
        tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and any(
                    isinstance(a, ast.Constant) and a.value == "proved" for a in node.args):
                writers.append(name)
    assert writers == ["dl.pipeline.verdict"]
