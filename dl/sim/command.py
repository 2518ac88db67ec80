"""``dl simulate NAME|FILE.kyx``: simulate a model, look for a violating run, plot, replay.

Exit status: 0 no violation found, 1 a certified violation (a counterexample run,
:mod:`dl.sim.certify`), 3 a violation seen in floating point only (not certified), 2 usage,
file, parse or definition errors (``file:line:col: message``) and problems the simulator
cannot run.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

EXIT_OK, EXIT_VIOLATION, EXIT_USAGE, EXIT_UNCERTIFIED = 0, 1, 2, 3

HELP = """\
Run the hybrid program of each entry (Pre -> [alpha] Post) with numpy: initial states are
random models of Pre (z3), nondeterministic choices are made by the strategy, tests are
respected, ODEs are integrated accurately while their domain holds, and Post is checked at
every state where the program may end (also along every ODE).  A violating float run is
then re-run from its choices in exact rational arithmetic, ODEs solved exactly or enclosed by
validated interval arithmetic; it is a counterexample ("certified") only when the
postcondition is false on the whole enclosure.  Otherwise it is reported as "a simulated run
violates the postcondition; not certified".

exit status: 0 no violation found, 1 a certified violation (and nothing else), 3 a
float-only (uncertified) violation, 2 usage, parse or trace errors and models the simulator
cannot run (a number too large for floating point), 4 an internal error of dl, 130/143
interrupted.
"""


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("target", metavar="NAME|FILE.kyx",
                        help="model name (models/NAME.kyx) or a .kyx file")
    parser.add_argument("--entry", metavar="NAME", help="only the entry with this name")
    parser.add_argument("--runs", type=int, default=50, metavar="N",
                        help="number of runs (default 50)")
    parser.add_argument("--steps", type=int, default=10, metavar="K",
                        help="loop iterations per run (default 10)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="random seed (default 0); the same seed gives the same runs")
    parser.add_argument("--strategy", choices=("random", "adversarial"), default="random",
                        help="how nondeterminism is resolved (default random)")
    parser.add_argument("--plot", metavar="OUT.png",
                        help="plot the runs (PNG, SVG or PDF by extension; needs matplotlib)")
    parser.add_argument("--trace", metavar="OUT.json",
                        help="where to save the violating trace (default: next to the "
                             "model when a violation is found, NAME.trace.json)")
    parser.add_argument("--replay", metavar="TRACE.json",
                        help="replay a saved trace instead of simulating")
    return parser


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dl simulate", description=HELP,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    return add_arguments(p)


def _err(msg: str) -> int:
    print(msg, file=sys.stderr)
    return EXIT_USAGE


def _fmt(v: float) -> str:
    if math.isinf(v):
        return "none (Post was never checked)" if v > 0 else "-inf"
    return f"{v:.6g}"


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except OverflowError as exc:
        # a literal such as 10...0 (400 digits) has no float: the simulator cannot run the
        # entry (dl verify, in exact arithmetic, can) — never a violation
        return _err(f"{args.target}: cannot simulate: a number in the model is too large for "
                    f"floating point ({exc})")


def _run(args: argparse.Namespace) -> int:
    from dl.parse import ParseError, parse_archive
    from dl.sim.certify import NOT_CERTIFIED, certify_trace
    from dl.sim.simulate import Trace, Unsupported, replay_trace, simulate
    from dl.verify import read_input, resolve_target
    from dl.report.text import shown       # a name from the file may hold escapes

    if args.runs < 1 or args.steps < 0:
        return _err("dl simulate: --runs must be >= 1 and --steps >= 0")
    path, _ = resolve_target(args.target)
    try:
        text = read_input(path).decode("utf-8")      # regular files only, size-limited
    except OSError as exc:
        return _err(f"{path}:1:1: cannot read: {exc.strerror or exc}")
    except UnicodeDecodeError as exc:
        return _err(f"{path}:1:1: not UTF-8 text ({exc.reason})")
    try:
        archive = parse_archive(text, str(path))
    except ParseError as exc:
        return _err(str(exc))
    entries = list(archive.entries)
    if args.entry is not None:
        entries = [e for e in entries if e.name == args.entry]
        if not entries:
            names = ", ".join(repr(e.name) for e in archive.entries)
            return _err(f"{path}:1:1: no entry named {args.entry!r} (entries: {names})")
    if not entries:
        return _err(f"{path}:1:1: the archive has no entries")
    if args.replay and len(entries) > 1:
        return _err(f"{path}:1:1: --replay needs --entry NAME (the archive has "
                    f"{len(entries)} entries)")

    status = EXIT_OK
    print(str(path))
    for entry in entries:
        where = f"{path}:{entry.line or 1}:1"
        try:
            problem = entry.expanded_problem()
        except ParseError as exc:
            return _err(str(exc))
        if args.replay:
            try:
                trace = Trace.from_json(json.loads(read_input(args.replay).decode("utf-8")))
            except (OSError, ValueError, KeyError, TypeError, AttributeError, IndexError,
                    json.JSONDecodeError, UnicodeDecodeError) as exc:
                return _err(f"{args.replay}:1:1: cannot read the trace: {exc}")
            try:
                rep = replay_trace(problem, trace)
            except Unsupported as exc:
                return _err(f"{where}: cannot simulate: {exc}")
            except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
                # JSON that reads as a trace but is not a run of this entry
                return _err(f"{args.replay}:1:1: the trace does not fit the entry "
                            f"({type(exc).__name__}: {exc})")
            print(f"  {shown(entry.name)}")
            print(f"    replay of {args.replay}: {rep.message}")
            print(f"    {len(rep.trace.points)} states, end time {rep.trace.duration:.6g}, "
                  f"largest deviation from the recorded end state {rep.max_deviation:.3g}")
            if args.plot:
                code = _plot([rep.trace], args.plot, entry.name, rep.trace)
                if code:
                    return code
            if rep.reproduced:
                cert = certify_trace(problem, trace)
                if cert.certified:
                    print(f"    certified: {cert.reason}")
                    status = EXIT_VIOLATION
                else:
                    print(f"    {NOT_CERTIFIED} ({cert.reason})")
                    status = max(status, EXIT_UNCERTIFIED) if status != EXIT_VIOLATION \
                        else status
            continue
        try:
            res = simulate(problem, runs=args.runs, steps=args.steps, seed=args.seed,
                           strategy=args.strategy, stop_at_violation=False,
                           max_counterexamples=5)
        except Unsupported as exc:
            return _err(f"{where}: cannot simulate: {exc}")
        print(f"  {shown(entry.name)}")
        print(f"    strategy {res.strategy}, seed {res.seed}, {res.steps} loop iterations")
        print(f"    runs: {res.runs}" + (f" ({res.abandoned} more abandoned: every attempt "
                                         f"was blocked by a test)" if res.abandoned else ""))
        print(f"    worst margin of Post: {_fmt(res.worst_margin)}")
        cx, cert = res.counterexample, None
        for tr in res.counterexamples[:5]:
            c = certify_trace(problem, tr)
            tr.certified = c.certified
            tr.meta["certificate"] = c.to_json()
            if cert is None or c.certified and not cert.certified:
                cx, cert = tr, c
            if c.certified:
                break
        if cx is None:
            print(f"    no violation found in {res.runs} runs")
        else:
            out = Path(args.trace) if args.trace else _default_trace_path(path, entry.name,
                                                                           len(entries))
            cx.meta.update({"file": str(path), "entry": entry.name})
            try:
                cx.save(out)
            except OSError as exc:
                return _err(f"{out}: cannot write the trace: {exc.strerror or exc}")
            end = cx.end_state
            if cert.certified:
                status = EXIT_VIOLATION
                print(f"    VIOLATION in run {cx.meta.get('run')} at time {cx.duration:.6g} "
                      f"after {len(cx.points)} states, certified: {cert.reason}")
            else:
                if status != EXIT_VIOLATION:
                    status = EXIT_UNCERTIFIED
                print(f"    {NOT_CERTIFIED}: run {cx.meta.get('run')} at time "
                      f"{cx.duration:.6g} ({cert.reason})")
            print(f"    Post: {cx.meta.get('post')}")
            print("    end state (float run): "
                  + ", ".join(f"{k}={v:.6g}" for k, v in sorted(end.items())))
            print(f"    trace: {out}  (replay: dl simulate {args.target} --replay {out})")
        if args.plot:
            traces = res.samples if cx is None else [cx]
            code = _plot(traces, args.plot, entry.name, cx)
            if code:
                return code
    return status


def _default_trace_path(path: Path, entry_name: str, n: int) -> Path:
    stem = Path(path).stem
    if n > 1:
        safe = "".join(c if c.isalnum() else "_" for c in entry_name).strip("_")
        stem = f"{stem}.{safe}"
    return Path(f"{stem}.trace.json")


def _plot(traces, out: str, title: str, highlight) -> int:
    from dl.sim.plot import PlotUnavailable, plot_traces
    try:
        plot_traces(traces, out, title=title, highlight=highlight)
    except PlotUnavailable as exc:
        return _err(f"dl simulate: {exc}")
    except (OSError, ValueError) as exc:
        return _err(f"{out}:1:1: cannot write the plot: {exc}")
    print(f"    plot: {out}")
    return 0


def main(argv=None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
