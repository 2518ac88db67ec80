"""No verdict changes silently: the status of every model and corpus entry is checked in.

``tests/statuses.json`` holds, for every entry of ``models/*.kyx``, ``models/open/*.kyx`` and
``tests/corpus/**/*.kyx``, its status and — for an entry that is not proved — the label of its
first failing obligation.  It was computed on the base commit, before the oracle changed
(resource limits instead of wall-clock timeouts, SMT-LIB translation, memoised traversals), and
each test here recomputes one file and compares.  A change that moves a verdict must update the
file deliberately and say why::

    .venv/bin/python tests/test_statuses.py --write
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from conftest import shares_proof, verified

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

GOLDEN = Path(__file__).resolve().parent / "statuses.json"


def archive_files() -> list[Path]:
    """Every archive whose verdicts are pinned, in a fixed order."""
    files = sorted((ROOT / "models").glob("*.kyx")) + sorted((ROOT / "models" / "open").glob("*.kyx"))
    files += sorted((ROOT / "tests" / "corpus").rglob("*.kyx"))
    return files


def statuses_of(path: Path, result=None) -> list[dict]:
    """The pinned record of each entry of ``path``: position, name, status, first failing label.
    ``result``: the path's ``verify_file`` result with its own proof script (if there is one)
    and the default timeout, when it was already computed."""
    if result is None:
        from dl.verify import load_proof_module, resolve_target, verify_file
        model, proof = resolve_target(str(path))
        module = load_proof_module(proof) if proof is not None else None
        result = verify_file(model, proof_module=module)
    if result.error:
        return [{"error": result.error.replace(str(path), path.name)}]
    out = []
    for i, e in enumerate(result.entries):
        rec = {"index": i, "name": e.name, "status": e.status}
        if e.status != "proved":
            failing = [o.label for o in e.obligations if o.status != "proved"]
            rec["failing"] = failing[0] if failing else ""
        out.append(rec)
    return out


def _key(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def compute_all() -> dict[str, list[dict]]:
    return {_key(p): statuses_of(p) for p in archive_files()}


def _golden() -> dict:
    return json.loads(GOLDEN.read_text())


def test_golden_file_covers_every_archive():
    assert sorted(_golden()) == sorted(_key(p) for p in archive_files()), \
        "an archive was added or removed: regenerate tests/statuses.json (see the module docstring)"


def _param(path: Path):
    # models/open/ holds large models whose proofs are known not to close; auto explores them
    # for minutes before it gives up, so their pinned verdicts are a long campaign (-m slow)
    slow = path.parent.name == "open"
    # the proof is shared (conftest.verified) with the model's own tests, on one xdist worker
    marks = [shares_proof(path)] + ([pytest.mark.slow] if slow else [])
    return pytest.param(path, id=_key(path), marks=marks)


@pytest.mark.parametrize("path", [_param(p) for p in archive_files()])
def test_status_unchanged(path):
    from dl.verify import resolve_target
    want = _golden().get(_key(path))
    assert want is not None, f"{_key(path)} is not in tests/statuses.json"
    model, proof = resolve_target(str(path))
    assert statuses_of(path, verified(model, proof)) == want


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: tests/test_statuses.py --write   (recomputes tests/statuses.json)")
    GOLDEN.write_text(json.dumps(compute_all(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
