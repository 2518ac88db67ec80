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
    position, file content) list — and, for N > 1, of the running dl's files (a shard from
    an earlier pipeline's dl, before a fix, is not of this plan).  Every shard of one plan carries the same count and digest,
    so ``dl report merge`` can tell a complete set of shards from one with a shard missing, or
    from shards run on another version of a file.  ``contents``: :func:`plan`'s digests of the
    bytes it parsed (else each file is read again here, and could have changed since)."""
    k, n = parse_shard(spec) if spec else (1, 1)
    digest = sha256()
    if n > 1:       # the shards of one plan are run by one build of dl (not an older one's)
        from dl.pipeline.locate import package_digest
        digest.update(f"dl\0{package_digest()}\n".encode("ascii"))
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


def _configure_oracle(cache_dir: str | None, dump_dir: str | None, recheck: bool,
                      info: "RunInfo | None" = None) -> None:
    """``cache_dir`` None: no cache.  With ``recheck`` the cache is written, never read.  A
    cache folder that cannot be used (read-only, another user's, not a folder) is bypassed
    with a warning in ``info``: it is a convenience, and its loss costs only z3 calls."""
    from dl.arith import z3bridge
    cache = None
    if cache_dir:
        from dl.arith.cache import ProofCache
        try:
            cache = ProofCache(cache_dir, read=not recheck)
        except OSError as exc:
            if info is not None:
                info.warn(f"the proof cache {cache_dir} cannot be used "
                          f"({exc.strerror or exc}): verifying without it")
        if cache is not None and info is not None:
            for note in cache.notes:
                info.warn(note)
    z3bridge.configure(cache=cache, dump_dir=dump_dir)


@record
class RunInfo:
    """What a run says besides its results: the signal that stopped it (0: none), warnings
    (a cache bypassed, entries of it rejected), whether dl itself failed somewhere (an
    internal error: exit code 4), and the wall-clock time of the run."""
    signal: int
    warnings: list[str]
    internal_errors: int
    wall_seconds: float
    workers: int

    def __init__(self) -> None:
        self.signal = 0
        self.warnings = []
        self.internal_errors = 0
        self.wall_seconds = 0.0
        self.workers = 1

    def warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)


def _run_item(item: WorkItem, timeout: float, progress=None, fallback: bool = True,
              falsify_dir: str | None = None, archive=None) -> EntryResult:
    """Prove one work item in this process (the oracle already configured)."""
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


def worker_count(jobs: int, entries: int) -> int:
    """``--jobs N``: never more processes than entries, or than the cores this process may
    run on (``--jobs 100000`` once started 100,000 on a shared machine)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(jobs, entries, cores))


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
        rec.watch(os.path.abspath(item.model))     # parsed before: its state now, at least
        yield kept.append
    if archive is not None and kept and not kept[0].error and kept[0].entries \
            and kept[0].entries[0].status == "proved":
        reads.store(cache_dir, root, Path(item.model), item.position, len(archive.entries),
                    Path(item.proof), rec)


def run(items: list[WorkItem], errors: list[FileResult], jobs: int = 1, timeout: float = 10.0,
        cache_dir: str | None = None, dump_dir: str | None = None, on_entry=None,
        progress=None, fallback: bool = True,
        falsify_dir: str | None = None, recheck: bool = False,
        archives: dict | None = None, info: RunInfo | None = None,
        entry_budget: int | None = None) -> list[FileResult]:
    """Prove the work items.  ``archives`` (filled by :func:`plan`): the parsed files, so no
    file is read again; a file missing from it is read by its item (as without it).
    ``entry_budget``: proof steps per entry (:mod:`dl.tactics.budget`), None for no limit;
    set here, like RECHECK, so that every child forked for an item has it.

    Each item runs in a child process of its own (:mod:`dl.pipeline.isolate`), so that a proof
    script's ``sys.exit``, crash or hang ends only its entry (``error``, naming the script's
    line); ``info`` (a :class:`RunInfo`) receives the signal that interrupted the run, if
    any — the items not finished are then ``error`` "interrupted" — and the warnings."""
    import time
    info = info if info is not None else RunInfo()
    began = time.perf_counter()
    results: dict[int, EntryResult] = {}
    archives = archives or {}
    saved_gc = gc.get_threshold()
    gc.set_threshold(*_RUN_GC_THRESHOLD)      # children forked below inherit it
    from dl.arith import z3bridge
    from dl.pipeline.verdict import RECHECK
    from dl.tactics.budget import ENTRY_BUDGET
    saved = (z3bridge.settings.cache, z3bridge.settings.dump_dir)
    try:
        _configure_oracle(cache_dir, dump_dir, recheck, info)
        RECHECK.enabled = recheck
        ENTRY_BUDGET.limit = entry_budget
        from dl.pipeline import isolate
        if isolate.can_contain():
            _run_contained(items, results, jobs, timeout, on_entry, progress, fallback,
                           falsify_dir, archives, info)
        else:                   # no fork (Windows): in this process, one after the other
            for n, item in enumerate(items):
                if on_entry:
                    on_entry(n, len(items), item)
                results[item.index] = _run_item(item, timeout, progress, fallback,
                                                falsify_dir, archives.get(item.model))
    finally:
        gc.set_threshold(*saved_gc)
        z3bridge.configure(*saved)
        RECHECK.enabled = False
        ENTRY_BUDGET.limit = None
    info.wall_seconds = time.perf_counter() - began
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


def _run_contained(items, results, jobs, timeout, on_entry, progress, fallback, falsify_dir,
                   archives, info: RunInfo) -> None:
    """Every item in a forked child (at most ``worker_count`` at once); the parent turns what
    came back — or how the child ended — into the item's result (:func:`_received`)."""
    import time
    from dl.pipeline import isolate
    by_index = {item.index: item for item in items}
    _import_before_forking(items, archives, falsify_dir)
    started: dict[int, float] = {}
    order = {item.index: n for n, item in enumerate(items)}
    workers = worker_count(jobs, len(items))
    info.workers = workers
    stall = isolate.stall_for(timeout)

    def work(item: WorkItem) -> dict:
        return _item_in_child(item, timeout, progress if workers == 1 else None, fallback,
                              falsify_dir, archives.get(item.model))

    def on_start(index: int) -> None:
        started[index] = time.perf_counter()
        if on_entry:
            on_entry(order[index], len(items), by_index[index])

    def on_done(index: int, outcome) -> None:
        results[index] = _received(by_index[index], outcome,
                                   time.perf_counter() - started.get(index, time.perf_counter()),
                                   archives, info)

    state = isolate.RunState()
    # what the parent holds (modules, the plan's archives) moves out of the collector's
    # sight: a child's collections would otherwise walk it, touching — and so copying — every
    # page it shares with the parent
    gc.freeze()
    try:
        outcomes = isolate.run_contained([(item.index, item) for item in items], work,
                                         workers, stall, on_start, on_done, state)
    finally:
        gc.unfreeze()
    info.signal = state.signal
    for index, outcome in outcomes.items():
        if index not in results:
            results[index] = _received(by_index[index], outcome, 0.0, archives, info)


def _import_before_forking(items, archives, falsify_dir) -> None:
    """What the children will need, imported once here: a child's own imports die with it
    (the Bellerophon interpreter and the simulator are imported only when some entry needs
    them)."""
    if any(item.proof for item in items):
        import dl.tactics.script  # noqa: F401  (what proof scripts import)
    if any(archive is not None and any(e.tactics for e in archive.entries)
           for archive in archives.values()):
        import dl.tactics.bellerophon  # noqa: F401
    if falsify_dir:
        import dl.sim.certify  # noqa: F401
    from dl import vacuity
    from dl.semantics import is_first_order
    # the vacuity checks after each proof (issue 22); their time-lock search only for a model
    # with a program (a first-order file needs neither)
    if vacuity.settings.effort != "off" and any(
            archive is not None and any(not e.error and not is_first_order(e.problem)
                                        for e in archive.entries)
            for archive in archives.values()):
        import dl.vacuity.checks  # noqa: F401
        import dl.vacuity.deeper  # noqa: F401
        import dl.sim.ode_enclosure  # noqa: F401


def _item_in_child(item: WorkItem, timeout, progress, fallback, falsify_dir, archive) -> dict:
    """In the child: prove the item, return plain data (the parent unpickles nothing)."""
    from dl.arith import z3bridge
    cache = z3bridge.settings.cache
    asked = z3bridge.settings.asked
    result = _run_item(item, timeout, progress, fallback, falsify_dir, archive)
    out = {"entry": _entry_data(result), "asked": z3bridge.settings.asked - asked}
    if z3bridge.settings.dump_failed:
        out["dump_failed"] = z3bridge.settings.dump_failed
    if cache is not None:
        out["cache"] = {"rejected": cache.stats.rejected[:20],
                        "n_rejected": len(cache.stats.rejected),
                        "failed": cache.stats.failed[:1]}
    return out


def _entry_data(e: EntryResult) -> dict:
    data = e.as_json()
    data["formulas"] = [o.formula for o in e.obligations]
    return data


def _received(item: WorkItem, outcome, seconds: float, archives: dict,
              info: RunInfo) -> EntryResult:
    """The item's result from its child's outcome.  A result is taken only when it is about
    this item — its position, its name, and (for ``proved``) exactly the problem the plan's
    own reading of the file expands to, so a child whose proof script altered the entry it
    was given cannot pass a proof of something else for it."""
    from dl.arith import z3bridge
    where = f"proof script {Path(item.proof).name}" if item.proof else "auto"
    who = "the proof script" if item.proof else "the proof"
    if outcome.kind == "interrupted":
        return EntryResult(item.entry, "error", seconds, f"not verified: {outcome.message}",
                           method=where, index=item.position)
    if outcome.kind == "failed":
        if outcome.internal:
            info.internal_errors += 1
        return EntryResult(item.entry, "error", seconds, f"{who} stopped: {outcome.message}",
                           method=where, index=item.position)
    value = outcome.value
    try:
        data = value["entry"]
        z3bridge.settings.asked += int(value.get("asked", 0))
        entry = _entry_from_data(data)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        info.internal_errors += 1
        return EntryResult(item.entry, "error", seconds, f"internal error: the proof process "
                           f"sent a malformed result ({type(exc).__name__}: {exc})",
                           index=item.position)
    _cache_notes(value.get("cache"), info)
    if value.get("dump_failed"):
        info.warn(f"the SMT-LIB dump could not be written ({value['dump_failed']}): "
                  f"obligations were not dumped")
    if entry.index != item.position or entry.name != item.entry             or entry.status not in ("proved", "open", "refuted", "error"):
        info.internal_errors += 1
        return EntryResult(item.entry, "error", seconds, "internal error: the proof process "
                           "reported on another entry than the one it was given",
                           index=item.position)
    if entry.status == "proved":
        expected = _planned_problem(item, archives)
        if expected is None or entry.problem != expected:
            return EntryResult(item.entry, "error", seconds,
                               "the proof is not about the entry's problem as the plan read "
                               "it (did the proof script change the entry?)",
                               entry.obligations, entry.method, index=item.position,
                               problem=expected or "")
    return entry


def _entry_from_data(e: dict) -> EntryResult:
    formulas = e.get("formulas") or [""] * len(e["obligations"])
    obligations = [Obligation(str(o["label"]), str(o["status"]), float(o["seconds"]),
                              str(o.get("reason", "")),
                              {str(k): str(v) for k, v in o.get("counterexample", {}).items()},
                              str(f))
                   for o, f in zip(e["obligations"], formulas)]
    return EntryResult(str(e["name"]), str(e["status"]), float(e["seconds"]), str(e["message"]),
                       obligations, method=str(e.get("method", "")),
                       input_error=bool(e.get("input_error", False)), index=int(e["index"]),
                       problem=str(e.get("problem") or ""),
                       vacuity=VacuityReport.from_json(e.get("vacuity")))   # issue 22


def _planned_problem(item: WorkItem, archives: dict) -> str | None:
    """The entry's expanded problem as the parent reads it (the plan's archive, else the
    file), or None when it cannot be read."""
    from dl.pipeline.verdict import problem_text
    archive = archives.get(item.model)
    if archive is None:
        archive, failed = read_archive(item.model)
        if failed is not None:
            return None
        archives[item.model] = archive
    try:
        return problem_text(archive.entries[item.position].expanded_problem())
    except Exception:  # noqa: BLE001 - whatever it is, nothing is "proved" on its strength
        return None


def _cache_notes(cache: dict | None, info: RunInfo) -> None:
    if not cache:
        return
    for failed in cache.get("failed", []):
        if not any(w.startswith("the proof cache could not be written") for w in info.warnings):
            info.warn(f"the proof cache could not be written ({failed}): answers of this "
                      f"run are not kept")
    if cache.get("n_rejected") and not any(w.startswith("proof cache entries failed")
                                           for w in info.warnings):
        info.warn(f"proof cache entries failed their integrity check and were ignored "
                  f"(re-proved by z3), e.g. {cache['rejected'][0]}")


# ───────────────────────────── reports ─────────────────────────────

def _case_name(r: FileResult, e: EntryResult) -> str:
    """The JUnit test-case name: the entry's name, with its position when the name is not
    unique in its file (two test cases must never look like one)."""
    from dl.report.text import shown
    same = sum(1 for o in r.entries if o.name == e.name)
    return shown(e.name) if same == 1 else f"{shown(e.name)} [#{e.index}]"


def junit(results: list[FileResult], interrupted: str | None = None) -> str:
    """JUnit XML: one testsuite per file, one testcase per entry (properties: its position in
    the file and the SHA-256 of the problem it is about); obligations in the failure.
    ``interrupted``: the signal that stopped the run (the report is partial: said in the
    name of the test suites, and the entries not verified are errors)."""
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
    title = f"dl verify (interrupted by {interrupted})" if interrupted else "dl verify"
    lines.append(f'<testsuites name="{title}" tests="{total}" failures="{failures}" '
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


__all__ = ["WorkItem", "RunInfo", "worker_count", "plan", "shard", "run", "junit", "merge",
           "merged_report", "results_from_json",
           "changed_targets", "to_json_doc", "default_cache_dir", "parse_shard",
           "plan_record", "merged_plan"]
