"""Re-check an edited model through the normal pipeline, for ``dl serve``.

The text from the page is written to a private temporary folder and verified exactly as
``dl verify`` verifies the model it replaces: :func:`dl.verify.read_archive` reads it,
:func:`dl.gate.run` proves every entry in a contained child process (with the model's own
proof script, when it has one) and the verdict step decides each status.  Nothing here
decides or changes a verdict: this module only renames the temporary path back to the
model's in the messages, finds the ``line:col`` of input errors for the page, and compares
the obligations with those of the previous check.
"""
from __future__ import annotations

import re
import tempfile
from pathlib import Path

#: the largest text the page may send (the largest model here is 30 KB)
MAX_TEXT_CHARS = 1_000_000


def check_text(text: str, model: Path, proof: Path | None, timeout: float = 10.0,
               cache_dir: str | None = None, formulas: dict[str, str] | None = None) -> dict:
    """Verify ``text`` as if it were the content of ``model`` (proved by ``proof``, with its
    formula constants replaced by ``formulas``: :func:`dl.serve.fields.wrapper`).

    Returns the ``--json`` report of that one file (``schema_version``, ``file``,
    ``entries`` or ``error``), with ``model``'s path in every message, plus ``"errors"``: the
    input errors, each ``{"line", "col", "message"}`` (the reader's own message; with
    ``"field"`` for a formula of the script, and then nothing is run)."""
    from dl import gate
    from dl.pipeline.results import FileResult
    from dl.report.text import to_json_doc
    from dl.serve.fields import formula_errors, wrapper
    from dl.verify import read_archive

    shown = _shown(model)
    if formulas and proof is not None:
        bad = formula_errors(formulas, formulas)
        if bad:
            return {"schema_version": 1, "file": shown, "entries": [], "errors": bad,
                    "error": "not run: a formula of the proof script does not read"}
    with tempfile.TemporaryDirectory(prefix="dl-serve-") as folder:
        path = Path(folder) / model.name
        path.write_text(text, encoding="utf-8")
        if formulas and proof is not None:
            (Path(folder) / "proofs").mkdir()
            proof = wrapper(Path(folder) / "proofs", proof, formulas)
        archive, failed = read_archive(str(path))
        if failed is not None:
            results = [failed]
        else:
            items = [gate.WorkItem(i, str(path), str(proof) if proof else None, e.name, i)
                     for i, e in enumerate(archive.entries)]
            info = gate.RunInfo()
            results = gate.run(items, [], jobs=1, timeout=timeout, cache_dir=cache_dir,
                               archives={str(path): archive}, info=info)
            if not results:             # an archive without entries
                results = [FileResult(str(path), [])]
        doc = to_json_doc(results, several=False)
    doc = _renamed(doc, str(path), shown)
    doc["errors"] = input_errors(doc, shown)
    return doc


def read_text(text: str, model: Path):
    """``text`` read as ``model``'s archive by the reader (:func:`dl.verify.read_archive`):
    (archive, None) or (None, the reader's ``file:line:col: message``)."""
    from dl.verify import read_archive
    with tempfile.TemporaryDirectory(prefix="dl-serve-") as folder:
        path = Path(folder) / model.name
        path.write_text(text, encoding="utf-8")
        archive, failed = read_archive(str(path))
    if failed is not None:
        return None, failed.error.replace(str(path), _shown(model))
    return archive, None


def _shown(path: Path) -> str:
    """A path as a user would write it (as ``dl verify`` prints it): relative to the working
    directory when inside it."""
    import os
    try:
        relative = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if relative.startswith("..") else relative


def _renamed(value, old: str, new: str):
    """``value`` with the temporary path ``old`` replaced by ``new`` in every string."""
    if isinstance(value, str):
        return value.replace(old, new)
    if isinstance(value, list):
        return [_renamed(v, old, new) for v in value]
    if isinstance(value, dict):
        return {k: _renamed(v, old, new) for k, v in value.items()}
    return value


def input_errors(doc: dict, shown: str) -> list[dict]:
    """The file's and the entries' input errors, each with its ``line`` and ``col`` (0 when
    the message has none) and the reader's message as it is."""
    where = re.compile(re.escape(shown) + r":(\d+):(\d+):")
    messages = [doc["error"]] if doc.get("error") else []
    messages += [e["message"] for e in doc.get("entries", []) if e.get("input_error")]
    out = []
    for message in messages:
        m = where.search(message)
        line, col = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
        out.append({"line": line, "col": col, "message": message})
    return out


def compare(before: dict | None, after: dict) -> None:
    """Mark in ``after`` what changed since ``before`` (both from :func:`check_text`): when
    the entry (by position) was checked before, each obligation gets ``"before"`` (its status
    then, by label; ``null`` if it is new), and each entry gets ``"changed"`` (the labels
    whose status changed) and ``"gone"`` (the labels no longer there)."""
    old = {}
    for e in (before or {}).get("entries", []):
        old[e["index"]] = {o["label"]: o["status"] for o in e["obligations"]}
    for e in after.get("entries", []):
        previous = old.get(e["index"])
        labels = set()
        for o in e["obligations"] if previous is not None else ():
            o["before"] = previous.get(o["label"])
            if o["before"] != o["status"]:
                labels.add(o["label"])
        e["changed"] = sorted(labels)
        e["gone"] = sorted(set(previous or {}) - {o["label"] for o in e["obligations"]})
