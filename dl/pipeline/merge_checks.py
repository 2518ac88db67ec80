"""What ``dl report merge`` checks beyond the plan (:func:`dl.gate.merge`): each shard
report's signature (:mod:`dl.report.signing`), what its content shows without proving
anything, and each entry's problem against the model file where the file is at hand.  What
it still takes on trust is :data:`MERGE_TRUSTS` (also in the merged report and docs/ci.md).
"""
from __future__ import annotations

from dl.pipeline.results import SCHEMA_VERSION, FileResult, problem_digest
from dl.verify import read_archive

MERGE_TRUSTS = ("the verdicts of the signed shard reports: merge proves nothing again; a "
                "report is believed because it carries a valid signature under this merge's "
                "key (DL_REPORT_KEY, or the user's own key), so whoever holds the key can "
                "forge one")


def check_reports(docs: list[dict], names: list[str]) -> None:
    """Every report of the current schema, signed under this merge's key, and consistent in
    itself (:func:`recheck_report`); else ValueError naming the report."""
    from dl.report.signing import check
    for doc, name in zip(docs, names):
        version = doc.get("schema_version") if isinstance(doc, dict) else None
        if version != SCHEMA_VERSION:
            raise ValueError(f"{name}: report schema_version {version!r}; this dl reads "
                             f"{SCHEMA_VERSION}")
        check(doc, name)
        recheck_report(doc, name)


_STATUSES = ("proved", "open", "refuted", "error")


def recheck_report(doc: dict, name: str) -> None:
    """What a report's own content can show without proving anything: every status is one
    of the four; a digest is the digest of its problem; a ``proved`` entry has a problem, no
    input error and no obligation that is not proved.  (A report that passes its signature
    check and fails here was written by a dl that holds the key and is broken or forged.)"""
    files = doc.get("files", [doc]) if isinstance(doc, dict) else []
    for f in files:
        for e in f.get("entries", []):
            where = f"{name}: {f.get('file')} entry {e.get('index')}"
            status = e.get("status")
            if status not in _STATUSES:
                raise ValueError(f"{where}: unknown status {status!r}")
            problem = e.get("problem") or ""
            if (e.get("problem_sha256") or "") != (problem_digest(problem) if problem else ""):
                raise ValueError(f"{where}: its problem_sha256 is not the digest of its problem")
            if status == "proved":
                bad = [o.get("label") for o in e.get("obligations", [])
                       if o.get("status") != "proved"]
                if bad:
                    raise ValueError(f"{where}: says proved, but its obligation {bad[0]!r} "
                                     f"is not proved")
                if not problem or e.get("input_error"):
                    raise ValueError(f"{where}: says proved, but has no problem or is an "
                                     f"input error")


def recheck_against_files(results: list[FileResult]) -> tuple[int, list[str]]:
    """Each merged entry's problem against the entry at its position in the model file, where
    the file is at hand (the merge job's checkout): (entries checked, files not at hand).  A
    report about another version of the file, or an entry moved to another position, is an
    error."""
    from dl.parse import DefinitionError, ParseError
    from dl.pipeline.verdict import problem_text
    checked, missing = 0, []
    for r in results:
        archive, failed = read_archive(r.file)
        if failed is not None:
            missing.append(r.file)
            continue
        for e in r.entries:
            if not e.problem:
                continue
            there = archive.entries[e.index] if 0 <= e.index < len(archive.entries) else None
            try:
                text = problem_text(there.expanded_problem()) if there is not None else None
            except (DefinitionError, ParseError, RecursionError):
                text = None           # the file's entry does not expand: not the one proved
            if there is None or text != e.problem or there.name != e.name:
                raise ValueError(f"{r.file}: entry {e.index} ({e.name!r}) of the reports is "
                                 f"not the file's entry {e.index} here: the reports are about "
                                 f"another version of the file")
            checked += 1
    return checked, missing


__all__ = ["MERGE_TRUSTS", "check_reports", "recheck_report", "recheck_against_files"]
