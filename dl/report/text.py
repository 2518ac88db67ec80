"""Plain-text and JSON renderings of verification results (they only read results)."""
from __future__ import annotations

from dl.pipeline.results import SCHEMA_VERSION, FileResult

MARK = {"proved": "proved ", "open": "OPEN   ", "refuted": "REFUTED", "error": "ERROR  "}


def shown(text: str) -> str:
    """``text`` (a name, label or message, which may come from the file) on one line with its
    unprintable characters escaped: an entry named "x<newline>  => PROVED ..." followed by an
    ANSI escape that hides the rest of the output made a false entry look proved on a
    terminal (found by the red team)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] if c not in "'\"" else c
                   for c in text)


def render_file(result: FileResult, outline: bool = True) -> str:
    lines = [shown(result.file)]
    if result.error:
        lines.append(f"  error: {shown(result.error)}")
        return "\n".join(lines)
    for e in result.entries:
        label = f"#{e.index} " if e.index >= 0 else ""
        lines.append(f"  {label}{shown(e.name)}  [{shown(e.method)}]")
        if outline:
            for o in e.obligations:
                cached = "  (cached)" if o.reason == "proof cache" else ""
                lines.append(f"    {MARK.get(o.status, o.status):8} {o.seconds:7.3f}s  "
                             f"{shown(o.label or 'arithmetic')}{cached}")
                if o.status != "proved" and o.reason:
                    lines.append(f"{'':22}{shown(o.reason)}")
        z3s = e.z3_seconds
        share = f", z3 {z3s:.2f} s ({100 * z3s / e.seconds:.0f}%)" if e.seconds > 0 else ""
        n_ok = sum(o.status == "proved" for o in e.obligations)
        if e.input_error:
            # nothing was attempted: no obligation count, so no "proved" on an error line
            lines.append(f"  => ERROR: the entry was not verified ({e.seconds:.2f} s)")
        else:
            note = e.vacuity.note() if e.vacuity is not None else ""
            head = f"{e.status.upper()} ({shown(note)})" if note else e.status.upper()
            lines.append(f"  => {head}: {n_ok}/{len(e.obligations)} obligations "
                         f"proved in {e.seconds:.2f} s{share}")
            lines += vacuity_lines(e, outline)
        if e.status != "proved" and e.message:
            lines.append(f"     {shown(e.message)}")
        if e.problem_sha256:
            # which statement the verdict is about: the SHA-256 of the expanded Problem as
            # printed in the JSON report's "problem"
            lines.append(f"     problem sha256:{e.problem_sha256[:16]}")
    return "\n".join(lines)


def vacuity_lines(e, outline: bool = True) -> list[str]:
    """The vacuity checks under the verdict line: every check in the outline, else only what
    is wrong (a vacuous check, a time-lock warning)."""
    v = e.vacuity
    if v is None:
        return []
    out = []
    for c in v.checks:
        if c.status == "time-lock":
            mark = " (marked @saturation)" if c.marked else ""
            out.append(f"     warning: time-lock: {shown(c.subject)}{mark}")
            if c.witness:
                out.append(f"{'':10}at {shown(_state(c.witness))}")
        elif c.status == "vacuous":
            out.append(f"     VACUOUS: {shown(c.kind)} — {shown(c.subject)}: {shown(c.detail)}")
        elif outline:
            out.append(f"     vacuity {shown(c.kind)}: {shown(c.status)}"
                       + (f" — {shown(c.subject)}" if c.subject else ""))
    return out


def _state(witness: dict[str, str], limit: int = 14) -> str:
    items = list(witness.items())
    text = ", ".join(f"{k}={v}" for k, v in items[:limit])
    return text + (", …" if len(items) > limit else "")


def summary(results: list[FileResult], wall: float | None = None, workers: int = 1) -> str:
    """One line: the counts per status and the time — the sum of the entries' times, and with
    several worker processes the wall-clock time too (the sum is then more than the run took)."""
    entries = [e for r in results for e in r.entries]
    counts: dict[str, int] = {}
    for e in entries:
        counts[e.status] = counts.get(e.status, 0) + 1
    errors = sum(1 for r in results if r.error)
    parts = [f"{n} {k}" for k, n in sorted(counts.items())]
    if errors:
        parts.append(f"{errors} file(s) with errors")
    vacuous = sum(1 for e in entries if e.vacuity is not None and e.vacuity.vacuous)
    locked = sum(1 for e in entries if e.vacuity is not None and e.vacuity.time_locks)
    if vacuous:
        parts.append(f"{vacuous} vacuous")
    if locked:
        parts.append(f"{locked} with a time-lock warning")
    total = sum(e.seconds for e in entries)
    took = f"{total:.2f} s" if workers <= 1 or wall is None else \
        f"{wall:.2f} s wall clock; {total:.2f} s summed over the entries in {workers} processes"
    return (f"{len(entries)} entr{'y' if len(entries) == 1 else 'ies'} in {len(results)} "
            f"file(s): {', '.join(parts) or 'nothing to do'} ({took})")


def to_json_doc(results: list[FileResult], several: bool = True, plan: dict | None = None,
                interrupted: str | None = None) -> dict:
    """The --json report (schema: dl/report/schema/report-v1.json): ``{"schema_version", "files"}``,
    or for a single file ``{"schema_version", "file", "entries"[, "error"]}``; with ``plan``
    (what :func:`dl.gate.plan_record` says about the whole plan and this shard of it) also
    ``"plan"``, so that ``dl report merge`` can tell when a shard is missing."""
    head = {"schema_version": SCHEMA_VERSION}
    if plan is not None:
        head["plan"] = plan
    if interrupted:         # the run was stopped by this signal: a partial report
        head["interrupted"] = interrupted
    if several:
        return {**head, "files": [r.as_json() for r in results]}
    return {**head, **results[0].as_json()}


def to_json(results: list[FileResult], several: bool, plan: dict | None = None,
            interrupted: str | None = None) -> str:
    """The report as JSON text, signed (:mod:`dl.report.signing`: ``dl report merge``
    refuses a report that is not signed or was altered)."""
    import json                         # only a --json run needs it: not at every start
    from dl.report.signing import sign
    return json.dumps(sign(to_json_doc(results, several, plan, interrupted)), indent=2)


SCHEMA_FILE = f"report-v{SCHEMA_VERSION}.json"


def report_schema() -> dict:
    """The JSON Schema of the --json report, shipped in the package (``dl/report/schema/``)."""
    import json
    from importlib import resources
    return json.loads(resources.files("dl.report").joinpath("schema", SCHEMA_FILE)
                      .read_text(encoding="utf-8"))
