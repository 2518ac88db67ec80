r"""Benchmark over a folder of other people's archives: how many entries we read and prove.

    .venv/bin/python bench/archives.py DIR [--jobs N] [--budget SECONDS] [--timeout SECONDS]
                                          [--entry-budget STEPS] [--cpu] [--sample N [--seed S]]
                                          [--list] [--json FILE] [--report JSON] [--sos]

Every ``.kyx``/``.kya``/``.key`` file under DIR is read; each of its entries is verified as
``dl verify FILE`` would (its Bellerophon tactic, falling back to ``auto``), in a process of
its own.  ``--entry-budget STEPS`` gives every entry the deterministic budget of
``dl verify --entry-budget`` (proof steps, :mod:`dl.tactics.budget`): an entry over it is
``over budget`` (open, reason "entry budget"), the same on a quiet and on a loaded machine.
The process is also killed after ``--budget`` seconds (status ``killed``: the one
machine-dependent outcome, a safety net for work between steps and for z3 questions that run
past their resource limit), so one slow entry cannot stall the run.  With ``--cpu`` the
budget counts the entry's own CPU seconds (Linux ``/proc``), so a loaded machine kills the
same entries as a quiet one; a wall-clock limit of ``CPU_WALL_FACTOR`` times the budget stays.  ``--sample N`` verifies N entries drawn at random (``--seed``, default 0)
from all entries read, the same ones every time.  ``.hhl`` files (HHLPy's problems) are
translated to dL first (:func:`dl.parse.hhl.hhl_to_kyx`, which says why the translation is
faithful) and proved by ``auto`` with their annotations.

Printed: files and entries read, the count per status (``proved`` split by tactic and by
auto), the same counts per **file class** (:func:`file_class`: tutorials, benchmarks, case
studies, games, …, and the exercise, counterexample, ModelPlex-input and parser-test files
apart: the "main" figure leaves them out), the count per first open reason (over all, and for
the main entries), the entries not proved per **reason category** (:data:`REASON_CATEGORIES`:
a fixed, small set, every one printed in the same order, so two runs' tables line up), the
median and maximum time per entry, and a **soundness alarm** for every
proved entry whose file or entry name says it is false (``false``, ``unsound``, ``cex``,
``counterexample``, ``wrong``, ``bad``), that sits under a ``negative`` folder, or that is a
ModelPlex input (``pre -> <ctrl>(xpost()=x & ...)``, false as a theorem) — each must be looked
at by hand.

``--report JSON`` prints the report of a run saved with ``--json`` again (no entry is run).

Timings are printed, never asserted.

The measured subsets (the archives stay outside the repository: GPL / no licence)::

    # KeYmaera X's tutorials and textbook: 26 files, 123 entries
    R=LS-Lab/KeYmaeraX-release  P=LS-Lab/KeYmaeraX-projects   (git mirrors, exported to /tmp)
    mkdir /tmp/kyx_sub && cp -r $R/keymaerax-webui/src/main/resources/examples/tutorials \
        $P/lfcps $P/lfcps-tutorial $P/tutorials /tmp/kyx_sub/
    .venv/bin/python bench/archives.py /tmp/kyx_sub --jobs 1
    # HHLPy's problems (212 .hhl files in its wheel)
    pip download hhlpy --no-deps -d /tmp/hhlpy && unzip /tmp/hhlpy/*.whl -d /tmp/hhlpy/x
    .venv/bin/python bench/archives.py /tmp/hhlpy/x/hhlpy/examples --jobs 1
    # KeYmaera X's two public repositories, every .kyx/.kya/.key file (315 files)
    for r in release projects; do G=/work/.mirror/LS-Lab+KeYmaeraX-$r/repo
      git --git-dir=$G ls-tree -r --name-only HEAD | grep -E '\.(kyx|kya|key)$' |
      while read f; do mkdir -p "/tmp/corpus/$r/$(dirname "$f")"
        git --git-dir=$G show "HEAD:$f" > "/tmp/corpus/$r/$f"; done; done
    nice -n 10 .venv/bin/python bench/archives.py /tmp/corpus --timeout 5 \
        --entry-budget 20000 --budget 120 --sample 250 --seed 0 --json /tmp/corpus.json
    # the whole corpus with the settings of bench/archives.md's last table (1,081 entries, about
    # 70 minutes on 2 cores): every entry, killed at 60 s of its own CPU time
    nice -n 10 .venv/bin/python bench/archives.py /tmp/corpus --timeout 5 \
        --entry-budget 3000 --budget 60 --cpu --jobs 2 --json /tmp/whole.json
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import re
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dl.parse import ParseError, parse_archive  # noqa: E402
from dl.parse.hhl import hhl_to_kyx  # noqa: E402

SUFFIXES = (".kyx", ".kya", ".key", ".hhl")
ENTRY_LINE = re.compile(r"^\s*(ArchiveEntry|Theorem|Lemma|Exercise)\b", re.M)
FALSE_NAME = re.compile(r"false|unsound|cex|counterex|wrong|\bbad|negative|nonproof|notvalid",
                        re.I)


def _read(path: Path) -> tuple[str, str]:
    """The file as .kyx text (HHLPy problems translated) and a display name."""
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    if path.suffix == ".hhl":
        text = hhl_to_kyx(text, path.stem, str(path))
    return text, str(path)


#: file classes, the first that matches the file's path (lower case) wins
FILE_CLASSES = (
    ("exercise", re.compile(r"exc\b|exc\.|exercise|_exc|exc_")),
    ("parser tests", re.compile(r"/dev/t/|/parsing/")),
    ("counterexample/false", FALSE_NAME),
    # ModelPlex's inputs: ``pre -> <ctrl>(xpost()=x & ...)`` is what ModelPlex turns into a
    # monitor, not a theorem (every post value would have to be reachable: it is false)
    ("ModelPlex inputs", re.compile(r"modelplex/.*-(mx|ctrl)\.key$")),
    ("games", re.compile(r"game|dlds|wall-e|/games/")),
    ("stability", re.compile(r"/stability/")),
    ("benchmarks", re.compile(r"/benchmarks/")),
    ("tutorials/textbook", re.compile(r"tutorial|lfcps|/lics/|/simple/|/basic/|popl|/fm")),
    ("case studies", re.compile(r"casestud|acasx|robix|ijrr|coaster|etcs|/ral/|scuba|modelplex"
                                r"|roundabout|itp17|liveness|ghosts|/examples/")),
)


def file_class(path: str) -> str:
    """The class of an archive by its path (:data:`FILE_CLASSES`), else ``other``."""
    low = path.lower()
    for name, pattern in FILE_CLASSES:
        if pattern.search(low):
            return name
    return "other"


def reason_of(result) -> str:
    """A short category for why an entry is not proved: the first open goal's reason with
    formulas, numbers and names taken out, so equal causes count together."""
    msg = result.message or ""
    if result.status == "error":
        m = re.search(r"replay stopped at (\w+)", msg)
        if m and "auto instead" not in msg:
            return f"tactic stopped at {m.group(1)}"
        text = re.sub(r"^.*?:\d+:\d+:\s*", "", msg)
        return "error: " + _coarse(text)
    session = result.session
    if session is not None and session.goals():
        g = session.goals()[0]
        note = session.notes.get(g, "not proved")
        if "counterexample" in note and _has_modal(session.sequent(g)):
            note = "false as asked: " + note   # z3 was asked without the modal formulas
        return _where(session.label(g), note) + _coarse(note)
    failing = [o for o in result.obligations if o.status != "proved"]
    if failing:
        why = failing[0].reason or failing[0].status
        return _where(failing[0].label, why) + _coarse(why)
    return _coarse(msg)


def _has_modal(seq) -> bool:
    from dl.semantics import is_first_order
    return not all(map(is_first_order, (*seq.ante, *seq.succ)))


def _where(label: str, note: str) -> str:
    """Which kind of obligation a goal's label says it is, as a prefix of its reason (so the
    reason categories can tell an ODE's invariant from a loop's from plain arithmetic)."""
    if "entry budget" in note:
        return ""
    if "false as asked" in note:
        return "a modal fact left out: "
    for key in ("dI step", "Darboux step", "barrier step", "Lie derivative"):
        if key in label or key in note:
            return "ODE invariant step: "
    if "dW" in label or "after the ODE" in label:
        return "after the ODE: "
    if "no @invariant given" in label:
        return "loop, auto's guess: "
    if re.match(r"(Init|Step|Post)\b", label):
        return "loop: "
    return ""


#: the stable, small set of reasons an entry is not proved (:func:`reason_category`), in
#: the order the report prints them
REASON_CATEGORIES = (
    "counterexample: ODE invariant not inductive (dI/dbx/barrier step)",
    "counterexample: after the ODE (the cuts do not imply the postcondition)",
    "counterexample: loop invariant (auto's guess, none annotated)",
    "counterexample: loop invariant (annotated or the tactic's)",
    "counterexample: a modal fact left out of the question",
    "counterexample: other arithmetic",
    "z3 unknown / resource limit",
    "unsupported arithmetic (non-natural exponent, transcendental)",
    "diamond / liveness",
    "hybrid game",
    "tactic stopped (not supported or failed)",
    "input error",
    "exercise blank",
    "entry budget",
    "killed (CPU or wall-clock budget)",
    "other",
)


def reason_category(status: str, reason: str) -> str:
    """One of :data:`REASON_CATEGORIES` for a row that is not proved (its status and reason,
    as :func:`reason_of` and :func:`_child` write them; old runs' coarser reasons map too)."""
    if status == "over budget" or "entry budget" in reason:
        return "entry budget"
    if status in ("killed", "crash"):
        return "killed (CPU or wall-clock budget)"
    low = reason.lower()
    if "exercise blank" in low:
        return "exercise blank"
    if "hybrid game" in low:
        return "hybrid game"
    if "diamond" in low:
        return "diamond / liveness"
    if re.search(r"exponent|kyx\.math|transcendental|not interpreted", low):
        return "unsupported arithmetic (non-natural exponent, transcendental)"
    if "tactic" in low and ("stopped" in low or "not supported" in low):
        return "tactic stopped (not supported or failed)"
    if status == "error":
        return "input error"
    if "counterexample" in low:
        for prefix, cat in (("ode invariant step", 0), ("after the ode", 1),
                            ("loop, auto's guess", 2), ("loop:", 3), ("a modal fact", 4)):
            if low.startswith(prefix):
                return REASON_CATEGORIES[cat]
        return REASON_CATEGORIES[5]
    if "ode: differential invariant fails" in low:
        return REASON_CATEGORIES[0]
    if "z3 unknown" in low or "timeout" in low:
        return "z3 unknown / resource limit"
    return "other"


def tactic_reason(result) -> str:
    """Why the entry's own tactic did not prove it ("" if it did or there is none): the
    tactic that stopped and why, coarse, from the message a fallback to auto keeps."""
    msg = result.message or ""
    if not (result.method.startswith("auto (") or result.method.endswith("(failed)")
            or (result.method.startswith("Bellerophon") and result.status != "proved")):
        return ""
    msg = re.split(r"; (?:proved by )?auto instead", msg)[0]
    m = re.search(r"replay stopped at (.*?) line \d+:\d+: (.*)", msg, re.S)
    if m:
        name = re.match(r"[A-Za-z]\w*", m.group(1))
        why = m.group(2)
        if "is not supported" in why:
            return f"not supported: {name.group(0) if name else m.group(1)[:30]}"
        return f"stopped at {name.group(0) if name else '?'}: {_coarse(why)}"
    if "does not parse" in msg:
        return "does not parse"
    if "left" in msg and "open" in msg:
        return "left goals open: " + _coarse(msg.split("(", 1)[-1])
    return _coarse(msg)


def _coarse(text: str) -> str:
    if "entry budget" in text:
        return "entry budget"
    if "counterexample" in text or "is false" in text:
        return "arithmetic: counterexample (obligation false)"
    if "Lie derivative" in text:
        return "ODE: differential invariant fails"
    for key in ("timeout", "timed out", "unknown", "incomplete", "canceled"):
        if key in text:
            return "arithmetic: z3 unknown/timeout"
    if "diamond" in text:
        return "diamond modality"
    if "cannot handle the program" in text:
        return "auto cannot handle a program"
    if "too many steps" in text:
        return "auto: step limit"
    text = re.sub(r"\"[^\"]*\"|'[^']*'", "…", text)
    text = re.sub(r"\d+(\.\d+)?", "N", text)
    return text[:70]


def _child(path: str, index: int, timeout: float, conn, entry_budget: int | None = None) -> None:
    from dl.verify import verify_file
    if entry_budget is not None:          # (imported only then: a checkout without it runs too)
        from dl.tactics.budget import ENTRY_BUDGET
        ENTRY_BUDGET.limit = entry_budget
    try:
        text, shown = _read(Path(path))
        archive = parse_archive(text, shown)
        entry = archive.entries[index]
        # the same dispatch as `dl verify FILE`; several entries may share a name
        tmp = Path(f"/tmp/bench_archives_{mp.current_process().pid}.kyx")
        if Path(path).suffix == ".hhl":
            tmp.write_text(text, encoding="utf-8")
            target = tmp
        else:
            target = Path(path)
        same = [i for i, e in enumerate(archive.entries) if e.name == entry.name]
        res = verify_file(target, entry_names=[entry.name], timeout=timeout)
        if res.error:
            conn.send(("error", "", "error: " + _coarse(re.sub(r"^.*?:\d+:\d+:\s*", "", res.error)), 0.0))
            return
        r = res.entries[same.index(index)]
        how = "tactic" if r.method.startswith("Bellerophon") else "auto"
        status = f"proved ({how})" if r.status == "proved" else r.status
        if r.status == "open" and "entry budget:" in (r.message or ""):
            status = "over budget"
        conn.send((status, r.method, "" if r.status == "proved" else reason_of(r), r.seconds,
                   tactic_reason(r)))
    except Exception as exc:  # reported as a row, never hides the run
        conn.send(("crash", "", f"crash: {type(exc).__name__}: {str(exc)[:60]}", 0.0))
    finally:
        conn.close()


def collect(root: Path) -> tuple[list[tuple[Path, int, str]], list[dict]]:
    """(entries to run as (file, index, name), rows of files that do not read)."""
    jobs, unread = [], []
    files = sorted(p for p in root.rglob("*") if p.suffix in SUFFIXES and p.is_file())
    for p in files:
        try:
            text, shown = _read(p)
            archive = parse_archive(text, shown)
        except ParseError as exc:
            n = max(1, len(ENTRY_LINE.findall(p.read_text(errors="replace"))))
            unread.append({"file": str(p), "entries": n, "error": str(exc)})
            continue
        except Exception as exc:
            unread.append({"file": str(p), "entries": 1, "error": f"{type(exc).__name__}: {exc}"})
            continue
        for i, e in enumerate(archive.entries):
            jobs.append((p, i, e.name))
    return jobs, unread


def cpu_seconds(pid: int) -> float | None:
    """The CPU time (user + system) process ``pid`` has used so far, from Linux's
    ``/proc/PID/stat`` (None where there is no /proc, or the process is gone).  z3 runs inside
    the child as a library, so the child's own time is all its work."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    # after the command's closing parenthesis: state is field 3 of stat(5), utime 14, stime 15
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: with --cpu, an entry is also killed after this many times its CPU budget in wall-clock time
#: (a child that waits rather than works, and a machine loaded past all reason)
CPU_WALL_FACTOR = 6


def run(jobs, budget: float, timeout: float, njobs: int, progress: bool,
        entry_budget: int | None = None, cpu: bool = False) -> list[dict]:
    """Verify ``jobs`` in ``njobs`` children at a time.  A child is killed after ``budget``
    seconds of wall-clock time, or, with ``cpu``, after ``budget`` seconds of its own CPU
    time (so a loaded machine kills the same entries as a quiet one) or ``CPU_WALL_FACTOR``
    times that in wall-clock time, whichever comes first."""
    import dl.verify  # noqa: F401  (imported once here: every forked child shares it)
    ctx = mp.get_context("fork")
    pending = list(jobs)
    running: list[tuple] = []
    rows: list[dict] = []
    while pending or running:
        while pending and len(running) < njobs:
            path, i, name = pending.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(str(path), i, timeout, send, entry_budget))
            proc.start()
            send.close()
            running.append((proc, recv, time.perf_counter(), path, i, name))
        time.sleep(0.05)
        still = []
        for item in running:
            proc, recv, t0, path, i, name = item
            elapsed = time.perf_counter() - t0
            row = None
            if recv.poll():
                try:
                    status, method, reason, secs, *why = recv.recv()
                except EOFError:
                    status, method, reason, secs, why = "crash", "", "crash: no result", elapsed, []
                # the entry's own verification time (the budget counts the whole child)
                row = {"status": status, "method": method, "reason": reason,
                       "seconds": secs or elapsed, "tactic": why[0] if why else ""}
                proc.join(5)
            elif not proc.is_alive():
                row = {"status": "crash", "method": "", "reason": f"crash: exit {proc.exitcode}",
                       "seconds": elapsed}
            elif (used := _used(proc.pid, elapsed, cpu)) > budget or \
                    (cpu and elapsed > CPU_WALL_FACTOR * budget):
                proc.kill()
                proc.join()
                clock = "CPU" if cpu and used > budget else "wall clock"
                row = {"status": "killed", "method": "",
                       "reason": f"killed after {budget:g} s ({clock})", "seconds": elapsed}
            if row is None:
                still.append(item)
                continue
            recv.close()
            row.update({"file": str(path), "index": i, "entry": name})
            rows.append(row)
            if progress:
                print(f"  {row['status']:15} {row['seconds']:6.1f}s  {path.name} / {name}"
                      + (f"  [{row['reason']}]" if row["reason"] else ""), file=sys.stderr)
        running = still
    return rows


def _used(pid: int, elapsed: float, cpu: bool) -> float:
    """What the kill budget counts: the child's CPU seconds (``cpu``, where /proc has them),
    else its wall-clock seconds."""
    if cpu:
        seconds = cpu_seconds(pid)
        if seconds is not None:
            return seconds
    return elapsed


def report(root: Path, rows: list[dict], unread: list[dict], out=None) -> None:
    out = out or sys.stdout            # looked up now: a test may have replaced it
    for r in rows:                      # an over-budget entry's first open goal says less
        if r["status"] == "over budget":
            r["reason"] = "entry budget"
    nfiles = len({r["file"] for r in rows}) + len(unread)
    n_unread_entries = sum(u["entries"] for u in unread)
    total = len(rows) + n_unread_entries
    print(f"archives under {root}: {nfiles} file(s), {len(unread)} do not read "
          f"(~{n_unread_entries} entries); {len(rows)} entries read", file=out)
    counts = Counter(r["status"] for r in rows)
    counts.update({"unread file": n_unread_entries} if n_unread_entries else {})
    print("\nper status:", file=out)
    for k, v in counts.most_common():
        print(f"  {v:5}  {100 * v / total:5.1f}%  {k}", file=out)
    proved = sum(v for k, v in counts.items() if k.startswith("proved"))
    print(f"  proved {proved}/{total} = {100 * proved / total if total else 0:.1f}% of all entries",
          file=out)
    _per_class(rows, unread, out)
    reasons = Counter(r["reason"] for r in rows if not r["status"].startswith("proved"))
    for u in unread:
        reasons["unread: " + _coarse(re.sub(r"^.*?:\d+:\d+:\s*", "", u["error"]))] += u["entries"]
    print("\nper first open reason:", file=out)
    for k, v in reasons.most_common():
        print(f"  {v:5}  {k}", file=out)
    main_rows = [r for r in rows if file_class(r["file"]) not in _APART
                 and "exercise blank" not in r["reason"]]
    if main_rows and len(main_rows) != len(rows):
        n = len(main_rows)
        ok = sum(1 for r in main_rows if r["status"].startswith("proved"))
        print(f"\nnot exercises (files or blanks), counterexamples, ModelPlex inputs or parser "
              f"tests: {ok}/{n} proved "
              f"= {100 * ok / n:.1f}%; not proved, by first reason:", file=out)
        for k, v in Counter(r["reason"] for r in main_rows
                            if not r["status"].startswith("proved")).most_common():
            print(f"  {v:5}  {k}", file=out)
    _per_category(rows, unread, out)
    tactics = Counter(r.get("tactic") for r in rows if r.get("tactic"))
    if tactics:
        print("\nown tactic did not prove the entry (whatever auto then did), by reason:",
              file=out)
        for k, v in tactics.most_common():
            print(f"  {v:5}  {k}", file=out)
    times = [r["seconds"] for r in rows]
    if times:
        print(f"\ntime per entry: median {statistics.median(times):.2f} s, "
              f"max {max(times):.2f} s, total {sum(times):.1f} s", file=out)
    alarms = [r for r in rows if r["status"].startswith("proved")
              and (FALSE_NAME.search(Path(r["file"]).name + " " + r["entry"]
                                     + " " + str(Path(r["file"]).parent))
                   or file_class(r["file"]) == "ModelPlex inputs")]
    print(f"\nsoundness alarms (proved, but the name says false): {len(alarms)}", file=out)
    for r in alarms:
        print(f"  ALARM  {r['file']} / {r['entry']}  ({r['method']})", file=out)


#: the classes left out of the "main" figure: not theorems to prove (exercises, false
#: archives, ModelPlex's monitor inputs) or not models (parser tests)
_APART = ("exercise", "counterexample/false", "ModelPlex inputs", "parser tests")
_COLUMNS = ("proved", "open", "over budget", "refuted", "error", "killed", "crash")


def _per_class(rows: list[dict], unread: list[dict], out) -> None:
    """A table: per file class, the entries proved / open / over budget / … ."""
    table: dict[str, Counter] = {}
    for r in rows:
        st = "proved" if r["status"].startswith("proved") else r["status"]
        table.setdefault(file_class(r["file"]), Counter())[st] += 1
    for u in unread:
        table.setdefault(file_class(u["file"]), Counter())["error"] += u["entries"]
    print("\nper file class:", file=out)
    print(f"  {'class':22}" + "".join(f"{c:>12}" for c in _COLUMNS) + f"{'total':>8}", file=out)
    for name in sorted(table, key=lambda k: -sum(table[k].values())):
        c = table[name]
        print(f"  {name:22}" + "".join(f"{c[k]:12}" for k in _COLUMNS)
              + f"{sum(c.values()):8}", file=out)


def _per_category(rows: list[dict], unread: list[dict], out) -> None:
    """A table: the entries not proved, per reason category (:data:`REASON_CATEGORIES`, every
    category printed, in order, so two runs' tables line up) and status; ``main`` counts the
    entries that are not exercises, counterexamples or parser tests."""
    cols = ("open", "error", "over budget", "killed")
    table = {c: Counter() for c in REASON_CATEGORIES}
    for r in rows:
        if r["status"].startswith("proved"):
            continue
        cat = reason_category(r["status"], r["reason"])
        st = r["status"] if r["status"] in cols else ("killed" if r["status"] == "crash"
                                                      else "open")
        table[cat][st] += 1
        if file_class(r["file"]) not in _APART and "exercise blank" not in r["reason"]:
            table[cat]["main"] += 1
    for u in unread:
        table["input error"]["error"] += u["entries"]
        if file_class(u["file"]) not in _APART:
            table["input error"]["main"] += u["entries"]
    print("\nnot proved, by reason category:", file=out)
    print(f"  {'category':72}" + "".join(f"{c:>12}" for c in cols) + f"{'main':>6}"
          + f"{'total':>7}", file=out)
    for cat in REASON_CATEGORIES:
        c = table[cat]
        print(f"  {cat:72}" + "".join(f"{c[k]:12}" for k in cols) + f"{c['main']:6}"
              + f"{sum(c[k] for k in cols):7}", file=out)


def sample(jobs: list, n: int | None, seed: int) -> list:
    """``n`` of the entries drawn at random with ``seed`` (all of them if n is None), in
    their original order."""
    import random
    if n is None or n >= len(jobs):
        return jobs
    keep = set(random.Random(seed).sample(range(len(jobs)), n))
    return [j for k, j in enumerate(jobs) if k in keep]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--jobs", type=int, default=1, help="entries verified at once (default 1)")
    ap.add_argument("--budget", type=float, default=60.0,
                    help="seconds per entry before it is killed (default 60)")
    ap.add_argument("--cpu", action="store_true",
                    help="--budget counts each entry's CPU seconds, not wall-clock seconds "
                         f"(Linux; a wall-clock limit of {CPU_WALL_FACTOR}x stays as a safety net)")
    ap.add_argument("--timeout", type=float, default=10.0, help="z3 seconds per question")
    ap.add_argument("--entry-budget", type=int, default=None, metavar="STEPS",
                    help="proof steps per entry, as dl verify --entry-budget (deterministic)")
    ap.add_argument("--sample", type=int, default=None, metavar="N",
                    help="verify N entries drawn at random (--seed) instead of all")
    ap.add_argument("--seed", type=int, default=0, help="the sample's seed (default 0)")
    ap.add_argument("--list", action="store_true", help="print every entry as it finishes")
    ap.add_argument("--json", type=Path, help="also write every row to this file")
    ap.add_argument("--report", type=Path, metavar="JSON",
                    help="only print the report of rows saved earlier with --json")
    ap.add_argument("--sos", action="store_true",
                    help="as dl verify --sos: auto tries SOS barrier certificates last")
    args = ap.parse_args(argv)
    if args.sos:        # set here, before the children are forked (dl/tactics/sos.py)
        from dl.tactics import sos
        sos.SOS_SEARCH.enabled = sos.available()
    if args.report:
        saved = json.loads(args.report.read_text())
        report(args.dir, saved["rows"], saved["unread"])
        return 0
    if not args.dir.is_dir():
        print(f"{args.dir}: not a directory", file=sys.stderr)
        return 2
    jobs, unread = collect(args.dir)
    if args.sample is not None:
        jobs, unread = sample(jobs, args.sample, args.seed), []
        print(f"a sample of {len(jobs)} entries (seed {args.seed}); files that do not read "
              "are left out", file=sys.stderr)
    rows = run(jobs, args.budget, args.timeout, max(1, args.jobs), args.list, args.entry_budget,
               args.cpu)
    report(args.dir, rows, unread)
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "unread": unread}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
