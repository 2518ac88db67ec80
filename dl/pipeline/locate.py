"""Where models and proof scripts are found, how proof scripts are loaded, and which proof
scripts load which (for ``dl verify --changed``).

A model *name* (``intermediate``) is looked up

1. in the current **project**: the nearest directory, starting at the working directory and
   going up through its parents, that has a ``models/`` folder — ``models/NAME.kyx`` with its
   proof script ``proofs/NAME.py`` from the same project (a project's model never gets a proof
   script from anywhere else);
2. then among the **bundled** models of the installed package (the paper's models and proofs:
   ``dl/_bundled/{models,proofs}`` in a wheel, ``models/`` and ``proofs/`` of the checkout in an
   editable install).

A *path* to a ``.kyx`` file is used as it is; its proof script is ``../proofs/STEM.py`` when the
file sits directly in a folder named ``models`` (so ``dl verify models/x.kyx`` and
``dl verify x`` do the same), and none otherwise.

Proof scripts are Python: ``dl verify`` runs the scripts of the project it is run in, with the
user's rights, as ``pytest`` runs a project's tests.
"""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from types import ModuleType

from dl.records import record

PACKAGE_DIR = Path(__file__).resolve().parent.parent          # .../dl
CHECKOUT_ROOT = PACKAGE_DIR.parent                              # the repository, in a checkout


@record(frozen=True)
class Place:
    """A pair of folders a model name can be looked up in."""
    kind: str          # "project" | "bundled"
    models: Path
    proofs: Path

    def __init__(self, kind: str, models: Path, proofs: Path) -> None:
        _set = object.__setattr__       # frozen
        _set(self, "kind", kind)
        _set(self, "models", models)
        _set(self, "proofs", proofs)


def bundled_place() -> Place:
    """The paper's models shipped with the package (wheel: ``dl/_bundled``; checkout: top level)."""
    inside = PACKAGE_DIR / "_bundled"
    if (inside / "models").is_dir():
        return Place("bundled", inside / "models", inside / "proofs")
    return Place("bundled", CHECKOUT_ROOT / "models", CHECKOUT_ROOT / "proofs")


def project_root(start: Path | None = None) -> Path | None:
    """The nearest directory at or above ``start`` (default: the working directory) that has a
    ``models/`` folder, or None."""
    here = Path(start or Path.cwd()).resolve()
    for d in (here, *here.parents):
        if (d / "models").is_dir():
            return d
    return None


def places(start: Path | None = None) -> list[Place]:
    """Where a model name is looked up, first match wins: the project, then the bundled models."""
    out: list[Place] = []
    root = project_root(start)
    if root is not None:
        out.append(Place("project", root / "models", root / "proofs"))
    bundled = bundled_place()
    if not out or out[0].models.resolve() != bundled.models.resolve():
        out.append(bundled)
    return out


def resolve_target(target: str) -> tuple[Path, Path | None]:
    """A model name (``intermediate``) or a path to a .kyx file -> (model file, proof file).

    An unknown name gives the path it would have had in the first place looked at (the caller
    reports it with :func:`looked_for`)."""
    p = Path(target)
    if p.suffix == ".kyx" or p.exists():
        return p, _sibling_proof(p)
    tried = places()
    for place in tried:
        model = place.models / f"{target}.kyx"
        if model.is_file():
            proof = place.proofs / f"{target}.py"
            return model, (proof if proof.is_file() else None)
    return tried[0].models / f"{target}.kyx", None


ARCHIVE_SUFFIXES = (".kyx", ".kya", ".key")


def expand_targets(targets: list[str]) -> list[str]:
    """Folders and glob patterns among the targets, as a CI configuration writes them:
    ``models/`` is every archive directly in it (sorted; not its subfolders, so not
    ``models/open/``), and ``'models/*.kyx'`` (quoted, or from a GitHub Action's input) every
    file it matches, sorted.  A pattern that matches nothing, or a folder without archives, is
    an error (ValueError): a gate that verifies nothing must not pass for a green one."""
    out: list[str] = []
    for target in targets:
        p = Path(target)
        if p.is_dir() and not target.endswith(ARCHIVE_SUFFIXES):
            found = sorted(str(f) for f in p.iterdir()
                           if f.suffix in ARCHIVE_SUFFIXES and f.is_file())
            if not found:
                raise ValueError(f"{target}: a folder without .kyx files")
            out += found
        elif not p.exists() and any(c in target for c in "*?["):
            import glob                   # only for a pattern: not at every start
            found = sorted(glob.glob(target, recursive=True))
            if not found:
                raise ValueError(f"{target}: no file matches this pattern")
            out += found
        else:
            out.append(target)
    return list(dict.fromkeys(out))


def looked_for(target: str) -> str:
    """The files an unknown model name was looked for in, for the error message."""
    return ", ".join(str(pl.models / f"{target}.kyx") for pl in places())


def _sibling_proof(model: Path) -> Path | None:
    if model.parent.name != "models":
        return None
    proof = model.parent.parent / "proofs" / f"{model.stem}.py"
    return proof if proof.is_file() else None


def all_models() -> list[str]:
    """``dl verify --all``: every model of the current project (``models/*.kyx``, not
    ``models/open/``), or the bundled ones when not in a project."""
    first = places()[0]
    return sorted(p.stem for p in first.models.glob("*.kyx"))


def load_proof_module(path: Path | str) -> ModuleType:
    """Load a proof script from its file (not through ``sys.path``: a project's ``proofs/`` is
    not a package)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"proofs_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path}: not a Python proof script")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ───────────────────────────── proof-script dependencies ─────────────────────────────

ANY = Path("*")        # "depends on every script in its folder": a load we cannot read statically


def script_dependencies(script: Path) -> set[Path]:
    """The proof scripts ``script`` loads, read statically from its source:
    ``load_proof_module(...)`` calls (every string constant ending in ``.py`` among the call's
    arguments names a script beside this one, e.g. ``Path(__file__).with_name("intermediate.py")``)
    and ``import proofs.X`` / ``from proofs(.X) import ...``.  A ``load_proof_module`` call with
    no such constant gives :data:`ANY` (conservative: every script of the folder)."""
    import ast                  # only --changed reads scripts: not at every start
    try:
        tree = ast.parse(script.read_text(encoding="utf-8"), str(script))
    except (OSError, SyntaxError, ValueError):
        return set()          # the script itself is broken: re-verified when it changes
    folder = script.parent
    deps: set[Path] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and _called_name(node.func) == "load_proof_module":
            names = [c.value for arg in (*node.args, *(k.value for k in node.keywords))
                     for c in ast.walk(arg)
                     if isinstance(c, ast.Constant) and isinstance(c.value, str)
                     and c.value.endswith(".py")]
            deps |= {folder / Path(n).name for n in names} if names else {ANY}
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("proofs."):
                    deps.add(folder / (alias.name.split(".")[1] + ".py"))
        elif isinstance(node, ast.ImportFrom) and node.module and \
                (node.module == "proofs" or node.module.startswith("proofs.")):
            parts = node.module.split(".")
            if len(parts) > 1:
                deps.add(folder / (parts[1] + ".py"))
            else:
                deps |= {folder / (a.name + ".py") for a in node.names}
    deps.discard(script)
    return deps


def scripts_affected(changed: set[Path], proofs_dir: Path) -> set[Path]:
    """Every script in ``proofs_dir`` that is, or transitively loads, one of ``changed``."""
    scripts = sorted(proofs_dir.glob("*.py"))
    graph = {s: script_dependencies(s) for s in scripts}
    for s, deps in graph.items():
        if ANY in deps:
            graph[s] = (deps - {ANY}) | (set(scripts) - {s})
    changed = {Path(os.path.normpath(c)) for c in changed}
    affected: set[Path] = set()
    for s in scripts:
        seen, todo = set(), [s]
        while todo:
            cur = todo.pop()
            if cur in seen:
                continue
            seen.add(cur)
            todo.extend(graph.get(cur, ()))
        if seen & changed:
            affected.add(s)
    return affected


def _called_name(func: ast.expr) -> str:
    import ast
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return ""
