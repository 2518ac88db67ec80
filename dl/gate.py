"""The CI gate: plan the work (targets, entries, shards), run it (in parallel if asked, with a
proof cache), and write what CI systems read (JSON, JUnit XML).  Results are the same for any
``--jobs``: every entry is proved by the same sequential proof, only different entries run in
different processes, and the report keeps the input order.
"""
from __future__ import annotations

import gc
import os
from contextlib import contextmanager
from pathlib import Path

from dl.digest import sha256
from dl.pipeline.results import SCHEMA_VERSION, EntryResult, FileResult
from dl.records import record
from dl.tactics.core import Obligation
from dl.vacuity.record import VacuityReport
from dl.verify import load_proof_module, read_archive, resolve_target, verify_file


@record(frozen=True)
class WorkItem:
    index: int            # position in the whole plan (before sharding)
    model: str            # path of the .kyx file
    proof: str | None     # path of the proof script, if any
    entry: str            # the entry's name: a label only, never used to find the entry
    position: int         # the entry's 0-based position in its file: how it is found

    def __init__(self, index: int, model: str, proof: str | None, entry: str,
                 position: int = 0) -> None:
        _set = object.__setattr__       # frozen
        _set(self, "index", index)
        _set(self, "model", model)
        _set(self, "proof", proof)
        _set(self, "entry", entry)
        _set(self, "position", position)


def plan(targets: list[str], archives: dict | None = None, contents: dict | None = None
         ) -> tuple[list[WorkItem], list[FileResult]]:
    """One work item per archive entry, in target order; unreadable files become errors.

    ``archives``, if given, receives each file's parsed archive (keyed by the item's
    ``model``): hand it to :func:`run` so the run proves exactly the entries planned (the
    plan and the run are about the same text) and reads and parses each file once.
    ``contents``, if given, receives the digest of each file's bytes as they were parsed:
    hand it to :func:`plan_record`."""
    items: list[WorkItem] = []
    errors: list[FileResult] = []
    planned: set[Path] = set()
    for target in targets:
        model, proof = resolve_target(target)
        if model.resolve() in planned:      # one file named twice (as a name and a path)
            continue
        planned.add(model.resolve())
        archive, failed = read_archive(_shown(model), contents)
        if failed is not None:
            errors.append(failed)
            continue
        if archives is not None:
            archives[_shown(model)] = archive
        for position, entry in enumerate(archive.entries):
            items.append(WorkItem(len(items), _shown(model), str(proof) if proof else None,
                                  entry.name, position))
    return items, errors


def _shown(path: Path) -> str:
    """A path as a user would write it: relative to the working directory when inside it."""
    try:
        return os.path.relpath(path)
    except ValueError:
        return str(path)


def shard(items: list[WorkItem], spec: str | None) -> list[WorkItem]:
    """``K/N``: the items whose plan position is K-1 modulo N (deterministic, disjoint, complete)."""
    if not spec:
        return items
    k, n = parse_shard(spec)
    return [it for it in items if it.index % n == k - 1]


def plan_record(items: list[WorkItem], spec: str | None, contents: dict | None = None) -> dict:
    """What a report says about the plan it is part of (``"plan"`` in the JSON): the shard
    ``[K, N]``, the number of work items in the whole plan, and a digest of their (file,
    position, file content) list.  Every shard of one plan carries the same count and digest,
    so ``dl report merge`` can tell a complete set of shards from one with a shard missing, or
    from shards run on another version of a file.  ``contents``: :func:`plan`'s digests of the
    bytes it parsed (else each file is read again here, and could have changed since)."""
    k, n = parse_shard(spec) if spec else (1, 1)
    digest = sha256()
    parsed = contents or {}
    seen: dict[str, str] = {}
    for it in items:
        # the file's content too: shards run on two versions of a file (a CI job re-run
        # after a push) are not one plan — else a shard's "proved" for the old text of an
        # entry would merge into a green report for the new, possibly false, one
        if it.model not in seen:
            if it.model in parsed:
                seen[it.model] = parsed[it.model]
            else:
                try:
                    seen[it.model] = sha256(Path(it.model).read_bytes()).hexdigest()
                except OSError:
                    seen[it.model] = "unreadable"
        digest.update(f"{it.model}\0{it.position}\0{seen[it.model]}\n".encode("utf-8"))
    return {"shard": [k, n], "entries": len(items), "digest": digest.hexdigest()}


def parse_shard(spec: str) -> tuple[int, int]:
    try:
        k_text, n_text = spec.split("/")
        k, n = int(k_text), int(n_text)
    except ValueError:
        raise ValueError(f"--shard takes K/N, e.g. 1/4, not {spec!r}") from None
    if not (n >= 1 and 1 <= k <= n):
        raise ValueError(f"--shard {spec}: need 1 <= K <= N")
    return k, n


def _configure_oracle(cache_dir: str | None, dump_dir: str | None, recheck: bool) -> None:
    """``cache_dir`` None: no cache.  With ``recheck`` the cache is written, never read."""
    from dl.arith import z3bridge
    cache = None
    if cache_dir:
        from dl.arith.cache import ProofCache
        cache = ProofCache(cache_dir, read=not recheck)
    z3bridge.configure(cache=cache, dump_dir=dump_dir)


def _run_item(item: WorkItem, timeout: float, cache_dir, dump_dir, progress=None,
              fallback: bool = True, falsify_dir: str | None = None,
              recheck: bool = False, archive=None) -> EntryResult:
    _configure_oracle(cache_dir, dump_dir, recheck)
    from dl.pipeline.verdict import RECHECK
    RECHECK.enabled = recheck
    with _reads_recorded(item, archive, falsify_dir) as keep:
        module = load_proof_module(Path(item.proof)) if item.proof else None
        result = verify_file(item.model, None, module, timeout, progress,
                             fallback=fallback, falsify_dir=falsify_dir,
                             positions=[item.position], archive=archive)
        keep(result)
    if result.error:
        return EntryResult(item.entry, "error", 0.0, result.error, input_error=True,
                           index=item.position)
    entry = result.entries[0]
    if entry.index != item.position:       # cannot happen; never report one entry as another
        raise RuntimeError(f"{item.model}: asked for entry {item.position}, got {entry.index}")
    if entry.name != item.entry:           # the file was edited between plan and run
        return EntryResult(item.entry, "error", 0.0,
                           f"{item.model}: the file changed during the run (entry "
                           f"{item.position} is now {entry.name!r}); verify it again",
                           index=item.position)
    entry.session = None            # sessions stay in the worker; results travel
    return entry


@contextmanager
def _reads_recorded(item: WorkItem, archive, falsify_dir: str | None):
    """Record what the item's proof script reads while it runs (for ``--changed``, see
    :mod:`dl.pipeline.reads`); ``keep(result)`` stores the record, beside the configured
    proof cache, if the entry was proved."""
    if not item.proof:
        yield lambda result: None
        return
    from dl.arith import z3bridge
    from dl.arith.cache import user_cache_home
    from dl.pipeline import reads
    cache = z3bridge.settings.cache
    cache_dir = str(cache.dir) if cache is not None else None
    root = Path(item.proof).resolve().parent.parent
    ignore = [str(user_cache_home()),
              *filter(None, [cache_dir, z3bridge.settings.dump_dir, falsify_dir])]
    kept: list = []
    with reads.recording(root, ignore) as rec:
        yield kept.append
    if archive is not None and kept and not kept[0].error and kept[0].entries \
            and kept[0].entries[0].status == "proved":
        reads.store(cache_dir, root, Path(item.model), item.position, len(archive.entries),
                    Path(item.proof), rec)


def _worker_init():
    # keep worker output quiet and deterministic
    os.environ.setdefault("PYTHONHASHSEED", "0")


def run(items: list[WorkItem], errors: list[FileResult], jobs: int = 1, timeout: float = 10.0,
        cache_dir: str | None = None, dump_dir: str | None = None, on_entry=None,
        progress=None, fallback: bool = True,
        falsify_dir: str | None = None, recheck: bool = False,
        archives: dict | None = None) -> list[FileResult]:
    """Prove the work items.  ``archives`` (filled by :func:`plan`): the parsed files, so no
    file is read again; a file missing from it is read by its item (as without it)."""
    results: dict[int, EntryResult] = {}
    archives = archives or {}
    saved_gc = gc.get_threshold()
    gc.set_threshold(*_RUN_GC_THRESHOLD)      # workers forked below inherit it
    try:
        _run_items(items, results, jobs, timeout, cache_dir, dump_dir, on_entry, progress,
                   fallback, falsify_dir, recheck, archives)
    finally:
        gc.set_threshold(*saved_gc)
    # regroup by file, in plan order
    files: dict[str, FileResult] = {}
    for item in items:
        fr = files.setdefault(item.model, FileResult(item.model, []))
        fr.entries.append(results[item.index])
    return errors + list(files.values())


# A proof allocates millions of small immutable syntax nodes and tuples, nearly none in a
# reference cycle, and keeps most of them (the proof's steps hold them): with Python's default
# threshold (a young-generation collection every 700 allocations) the collector walked that
# heap 338 times in a warm ``dl verify --all``, 0.1-0.25 s of CPU (5 % of its instructions,
# callgrind), for garbage that reference counting frees anyway.  Collections every 50,000
# allocations: 4 in the same run, the same peak memory (51 MB warm, 104-105 MB --no-cache).
# Only the collector's schedule changes; restored after the run.
_RUN_GC_THRESHOLD = (50_000, 20, 20)


def _run_items(items, results, jobs, timeout, cache_dir, dump_dir, on_entry, progress,
               fallback, falsify_dir, recheck, archives) -> None:
    if jobs <= 1 or len(items) <= 1:
        from dl.arith import z3bridge
        saved = (z3bridge.settings.cache, z3bridge.settings.dump_dir)
        try:
            for n, item in enumerate(items):
                if on_entry:
                    on_entry(n, len(items), item)
                results[item.index] = _run_item(item, timeout, cache_dir, dump_dir, progress,
                                                fallback, falsify_dir, recheck,
                                                archives.get(item.model))
        finally:
            z3bridge.configure(*saved)
            from dl.pipeline.verdict import RECHECK
            RECHECK.enabled = False
    else:
        if cache_dir:
            # make the user's key once, before the workers start (each would make its own)
            from dl.arith.cache import load_user_key
            load_user_key()
        from concurrent.futures import ProcessPoolExecutor   # only for --jobs (slow import)
        with ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init) as pool:
            # the workers get the plan's archive too (pickled: cheaper than parsing again)
            futures = {item.index: pool.submit(_run_item, item, timeout, cache_dir, dump_dir,
                                               None, fallback, falsify_dir, recheck,
                                               archives.get(item.model))
                       for item in items}
            for n, item in enumerate(items):
                results[item.index] = futures[item.index].result()
                if on_entry:
                    on_entry(n, len(items), item)


# ───────────────────────────── reports ─────────────────────────────

def _case_name(r: FileResult, e: EntryResult) -> str:
    """The JUnit test-case name: the entry's name, with its position when the name is not
    unique in its file (two test cases must never look like one)."""
    from dl.report.text import shown
    same = sum(1 for o in r.entries if o.name == e.name)
    return shown(e.name) if same == 1 else f"{shown(e.name)} [#{e.index}]"


def junit(results: list[FileResult]) -> str:
    """JUnit XML: one testsuite per file, one testcase per entry (properties: its position in
    the file and the SHA-256 of the problem it is about); obligations in the failure."""
    # imported here: xml.sax.saxutils pulls in urllib.request, most of a start-up's imports
    from xml.sax.saxutils import escape as _escape, quoteattr as _quoteattr
    from dl.report.text import shown

    # names and messages come from the file: an unprintable character (ESC, ...) is not even
    # allowed in XML 1.0, and a report a CI tool cannot read must not pass for a green one
    def escape(text: str) -> str:
        return _escape("\n".join(shown(line) for line in text.split("\n")))

    def quoteattr(text: str) -> str:
        return _quoteattr(shown(text))
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    total = sum(len(r.entries) or 1 for r in results)
    failures = sum(1 for r in results for e in r.entries if e.status in ("open", "refuted"))
    errs = sum(1 for r in results for e in r.entries if e.status == "error") + \
        sum(1 for r in results if r.error)
    secs = sum(e.seconds for r in results for e in r.entries)
    lines.append(f'<testsuites name="dl verify" tests="{total}" failures="{failures}" '
                 f'errors="{errs}" time="{secs:.3f}">')
    for r in results:
        n_fail = sum(1 for e in r.entries if e.status in ("open", "refuted"))
        n_err = sum(1 for e in r.entries if e.status == "error") + (1 if r.error else 0)
        lines.append(f'  <testsuite name={quoteattr(r.file)} tests="{len(r.entries) or 1}" '
                     f'failures="{n_fail}" errors="{n_err}" '
                     f'time="{sum(e.seconds for e in r.entries):.3f}">')
        if r.error:
            lines.append(f'    <testcase classname={quoteattr(r.file)} name="parse" time="0">')
            lines.append(f'      <error message={quoteattr(r.error)}>{escape(r.error)}</error>')
            lines.append('    </testcase>')
        for e in r.entries:
            lines.append(f'    <testcase classname={quoteattr(r.file)} '
                         f'name={quoteattr(_case_name(r, e))} time="{e.seconds:.3f}">')
            lines.append('      <properties>')
            lines.append(f'        <property name="index" value="{e.index}"/>')
            if e.problem_sha256:
                lines.append(f'        <property name="problem_sha256" '
                             f'value="{e.problem_sha256}"/>')
            lines += _vacuity_properties(e)
            lines.append('      </properties>')
            detail = "\n".join(
                f"[{o.status}] {o.label}" + (f": {o.reason}" if o.status != "proved" and o.reason else "")
                for o in e.obligations)
            if e.status in ("open", "refuted"):
                lines.append(f'      <failure message={quoteattr(e.status + ": " + e.message)} '
                             f'type="{e.status}">{escape(detail)}</failure>')
            elif e.status == "error":
                lines.append(f'      <error message={quoteattr(e.message)}>{escape(detail)}</error>')
            lines.append(f'      <system-out>{escape(detail)}</system-out>')
            lines.append('    </testcase>')
        lines.append('  </testsuite>')
    lines.append('</testsuites>')
    return "\n".join(lines) + "\n"


def _vacuity_properties(e: EntryResult) -> list[str]:
    """JUnit properties of the vacuity checks: ``vacuity`` (vacuous | time-lock | ok), then
    one ``vacuity.<check>`` per check with its status and subject."""
    from xml.sax.saxutils import quoteattr
    from dl.report.text import shown
    v = e.vacuity
    if v is None:
        return []
    overall = "vacuous" if v.vacuous else "time-lock" if v.time_locks else "ok"
    out = [f'        <property name="vacuity" value="{overall}"/>']
    for i, c in enumerate(v.checks):
        text = f"{c.status}: {c.subject}" if c.subject else c.status
        out.append(f'        <property name="vacuity.{i}.{c.kind}" value={quoteattr(shown(text))}/>')
    return out


def results_from_json(doc: dict) -> list[FileResult]:
    """Read back a JSON report (one file, or ``{"files": [...]}``); every entry must carry its
    ``index`` (reports before schema version 1 did not and are refused)."""
    version = doc.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ValueError(f"report schema_version {version!r}; this dl reads {SCHEMA_VERSION}")
    files = doc["files"] if "files" in doc else [doc]
    out = []
    for f in files:
        entries = [EntryResult(e["name"], e["status"], e["seconds"], e["message"],
                               [Obligation(o["label"], o["status"], o["seconds"], o.get("reason", ""),
                                           dict(o.get("counterexample", {})))
                                for o in e["obligations"]],
                               method=e.get("method", ""), input_error=e.get("input_error", False),
                               index=int(e["index"]), problem=e.get("problem") or "",
                               vacuity=VacuityReport.from_json(e.get("vacuity")))
                   for e in f["entries"]]
        out.append(FileResult(f["file"], entries, f.get("error", "")))
    return out


def merge(docs: list[dict], names: list[str] | None = None) -> list[FileResult]:
    """Merge shard reports: entries of the same file are joined by position (``index``), so
    two entries of one name both stay; files keep the order in which they first appear and
    entries their order in the file.  Two reports that disagree about one position (another
    problem, or another status) are an error, not a silent choice.  So is a set of reports
    that does not cover its plan: every report must carry its ``plan`` record, all from one
    plan, every shard ``1..N`` present, and the merged entries exactly as many as planned — a
    CI job whose shard crashed must not merge into a green report.  Every report must carry
    a valid signature (:mod:`dl.report.signing`) and pass :func:`recheck_report`."""
    from dl.pipeline.merge_checks import check_reports
    check_reports(docs, names or [f"report {i + 1}" for i in range(len(docs))])
    merged: dict[str, FileResult] = {}
    for doc in docs:
        for fr in results_from_json(doc):
            into = merged.setdefault(fr.file, FileResult(fr.file, [], fr.error))
            if fr.error and not into.error:
                into.error = fr.error
            seen = {e.index: e for e in into.entries}
            for e in fr.entries:
                before = seen.get(e.index)
                if before is None:
                    into.entries.append(e)
                    seen[e.index] = e
                elif (before.problem_sha256, before.status) != (e.problem_sha256, e.status):
                    raise ValueError(f"{fr.file}: the reports disagree about entry {e.index} "
                                     f"({before.name!r}: {before.status} vs {e.status})")
            into.entries.sort(key=lambda e: e.index)
    results = list(merged.values())
    planned = merged_plan(docs)
    found = sum(len(r.entries) for r in results)
    if found != planned["entries"]:
        raise ValueError(f"the reports hold {found} entries but their plan has "
                         f"{planned['entries']}: an entry is missing or was never planned")
    return results


def merged_plan(docs: list[dict]) -> dict:
    """The plan record of the merged report, after checking that the reports are the shards
    of one plan and that none is missing (see :func:`merge`)."""
    plans = [doc.get("plan") for doc in docs]
    if any(not isinstance(p, dict) for p in plans):
        raise ValueError("a report has no plan record (written by an older dl verify?): "
                         "cannot tell whether a shard is missing; re-run it")
    try:
        kinds = {(p["shard"][1], p["entries"], p["digest"]) for p in plans}
        given = {int(p["shard"][0]) for p in plans}
    except (KeyError, IndexError, TypeError, ValueError):
        raise ValueError("a report's plan record is malformed") from None
    if len(kinds) != 1:
        raise ValueError("the reports come from different plans (other targets, entries or "
                         "number of shards): they are not shards of one run")
    n, entries, digest = kinds.pop()
    missing = sorted(set(range(1, n + 1)) - given)
    if missing:
        raise ValueError(f"shard {', '.join(f'{k}/{n}' for k in missing)} missing: the merged "
                         f"report would not cover the plan")
    if not given <= set(range(1, n + 1)):
        raise ValueError(f"a shard number outside 1..{n}")
    return {"shard": [1, 1], "entries": entries, "digest": digest}


def merged_report(docs: list[dict], names: list[str]) -> tuple[list[FileResult], dict]:
    """``dl report merge``: the merged results and the merged report (signed), with a
    ``"merge"`` record of what was checked and what was taken on trust."""
    from dl.pipeline.merge_checks import MERGE_TRUSTS, recheck_against_files
    from dl.report.signing import report_key, sign
    results = merge(docs, names)
    plan = merged_plan(docs)
    checked, missing = recheck_against_files(results)
    doc = to_json_doc(results, plan)
    doc["merge"] = {"reports": len(docs), "signatures": "checked", "key": report_key()[1],
                    "problems_checked_against_files": checked, "files_not_at_hand": missing,
                    "trusted": MERGE_TRUSTS}
    return results, sign(doc)


def to_json_doc(results: list[FileResult], plan: dict | None = None) -> dict:
    from dl.report.text import to_json_doc
    return to_json_doc(results, several=True, plan=plan)


# ───────────────────────────── --changed ─────────────────────────────

def changed_targets(rev: str, root: Path | None = None, cache_dir: str | None = None
                    ) -> tuple[list[str], str]:
    """The model files ``--changed rev`` verifies in the project at ``root`` (default: the
    current project), and a note saying why, one line per model (see
    :mod:`dl.pipeline.changes`: never less strict than ``--all``)."""
    from dl.pipeline.changes import changed_targets as _changed
    targets, note, why = _changed(rev, root, cache_dir)
    return targets, "\n".join([note, *(f"  {t}: {why[t]}" for t in targets)])


def default_cache_dir() -> str:
    """The user's answers folder (never the working directory: see dl.arith.cache)."""
    from dl.arith.cache import default_answers_dir
    return str(default_answers_dir())


__all__ = ["WorkItem", "plan", "shard", "run", "junit", "merge", "merged_report",
           "results_from_json",
           "changed_targets", "to_json_doc", "default_cache_dir", "parse_shard",
           "plan_record", "merged_plan"]
