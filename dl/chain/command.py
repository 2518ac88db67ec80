"""``dl chain N [--follower intermediate|2d] [--json [OUT]] [-o FILE.kyx]``: generate the model of
a leader and N followers, prove it with the generated compositional proof, and report exactly
like ``dl verify``.  ``--follower intermediate`` (the default) chains section-5 followers
(dl/chain/model.py, dl/chain/proof.py); ``--follower 2d`` chains differential-drive followers,
each tracking its predecessor's look-ahead point (dl/chain/model2d.py, proofs/chain2d.py).

Exit status as ``dl verify``: 0 proved, 1 some obligation open (or the proof stopped),
2 usage error or a file that cannot be written, 4 a bug of dl, 130/143 Ctrl-C/SIGTERM.

Wiring (dl/cli.py)::

    from dl.chain.command import add_parser
    add_parser(sub)                       # registers `chain`; dispatch: args.run(args)
"""
from __future__ import annotations

import argparse
import gc
import sys
from contextlib import contextmanager
from pathlib import Path

EXIT_PROVED, EXIT_NOT_PROVED, EXIT_USAGE = 0, 1, 2
FOLLOWERS = ("intermediate", "2d")

HELP = """\
Generate the model of a leader and N followers in a chain, prove it with the generated
compositional proof (one proof per link), and print the outline exactly as `dl verify` does.

  --follower intermediate (default): follower k chases the point minfd below where it observed
    robot k-1, its velocity set anew at each decision (section 5; dl/chain/proof.py: one
    intermediate-model proof per link)
  --follower 2d: follower k is the differential-drive follower of models/complete2d.kyx and
    tracks the look-ahead point of follower k-1 (proofs/chain2d.py: one complete-2D proof per
    link); the band and every follower's drive limits are proved

  dl chain 3                       prove the chain of 3 followers
  dl chain 32 -q                   only the summary lines
  dl chain 3 -o chain3.kyx         also write the model (dl simulate chain3.kyx works on it)
  dl chain 3 --explain c3.html     also write the proof as a proof sketch (text/md/html/tex)
  dl chain 3 --plot c3.png         also simulate a run: all paths, every link in its band
  dl chain 3 --mutant chase:2      a known-bad variant: follower 2 chases robot 1 itself
  dl chain 2 --mutant speed:1      a known-bad variant: the leader twice as fast
  dl chain 8 --follower 2d         a chain of 8 differential-drive followers
  dl chain 3 --follower 2d --mutant accel:2
                                   follower 2 accelerates at 2*Ah after a test made for Ah

A file written with -o to models/chain.kyx is proved by `dl verify chain` and explained by
`dl explain chain` (proofs/chain.py runs the same generated proof, for either follower).

exit status: 0 proved, 1 something open or failed, 2 usage error, 4 a bug of dl,
130 / 143 stopped by Ctrl-C / SIGTERM.
"""


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``chain`` on the CLI's subparsers; ``args.run(args)`` runs it."""
    p = sub.add_parser("chain", help="a leader and N followers: generate, prove, report",
                       description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(run=run)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("n", type=int, metavar="N", help="number of followers (1 with the "
                                                     "intermediate follower is the "
                                                     "intermediate model)")
    p.add_argument("--json", nargs="?", const="-", metavar="OUT",
                   help="write the JSON report to OUT (default: standard output)")
    p.add_argument("-o", "--output", metavar="FILE.kyx", help="also write the generated model")
    p.add_argument("--explain", metavar="OUT",
                   help="also write the proof as a proof sketch (format from the suffix: "
                        ".txt .md .html .tex)")
    p.add_argument("--plot", metavar="OUT.png",
                   help="also simulate one run and plot every robot's path and every link's "
                        "distance in its band (PNG, SVG or PDF; needs matplotlib)")
    p.add_argument("--follower", choices=FOLLOWERS, default="intermediate",
                   help="which follower the chain is made of: intermediate (section 5, the "
                        "default) or 2d (the differential-drive follower of complete2d.kyx)")
    p.add_argument("--mutant", metavar="KIND:LINK",
                   help="generate a known-bad variant instead: speed:1 (the leader's speed "
                        "bound doubled), chase:K (intermediate: follower K chases robot K-1 "
                        "itself) or accel:K (2d: follower K accelerates at 2*Ah)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                   help="z3 time limit per obligation (default 10)")
    p.add_argument("--cache", metavar="DIR", default=None,
                   help="where cached answers live (default: the user cache folder; the key is always the user's own)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the proof cache")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="print only one line per entry and the summary")
    p.add_argument("--vacuity", choices=("off", "quick", "full"), default="quick",
                   help="the vacuity checks after the proof, as dl verify --vacuity (a vacuous "
                        "proof exits 1; a time-lock is a warning)")
    p.add_argument("--progress", action="store_true",
                   help="print each obligation to stderr as it is sent to z3")


@contextmanager
def paused_gc():
    """Pause Python's cyclic garbage collector during a proof, collect once afterwards.

    A proof keeps every sequent and step it made (for reports and re-checking), so the heap
    only grows; the collector scans all of it again and again and finds nothing (about 3 s of
    a 16-follower proof).  Memory is not at risk: nothing is freed before the end anyway."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _err(msg: str) -> int:
    print(msg, file=sys.stderr)
    return EXIT_USAGE


def parse_mutant(spec: str | None, follower: str = "intermediate"):
    if follower == "2d":
        from dl.chain.model2d import MUTANTS, Mutant
    else:
        from dl.chain.model import MUTANTS, Mutant
    if not spec:
        return None
    kind, _, link = spec.partition(":")
    if kind not in MUTANTS or not link.isdigit():
        raise ValueError(f"--mutant takes KIND:LINK with KIND one of {', '.join(MUTANTS)}, "
                         f"e.g. {MUTANTS[-1]}:2, not {spec!r}")
    return Mutant(kind, int(link))


def chain_of(follower: str):
    """(chain_text, prove, method, overview) for the chain of ``follower``s."""
    if follower == "2d":
        from dl.chain.model2d import chain_text
        from dl.verify import PROOFS_DIR, load_proof_module
        module = load_proof_module(PROOFS_DIR / "chain2d.py")
        return chain_text, module.prove, "proof script chain2d.py", module.__doc__
    from dl.chain import proof
    from dl.chain.model import chain_text
    return chain_text, proof.prove, "proof dl/chain/proof.py", proof.__doc__


def run(args: argparse.Namespace) -> int:
    """The whole command in a contained child (:func:`dl.pipeline.isolate.contained_command`):
    a proof script's ``sys.exit`` or exception (``--follower 2d`` runs proofs/chain2d.py) or a
    hang ends the child — one line, exit 1 (4 for a bug of dl); Ctrl-C or SIGTERM stops it at
    once, exit 130 / 143."""
    from dl.pipeline import isolate
    if not 0 < args.timeout < float("inf"):
        return _err("dl chain: --timeout must be a positive finite number of seconds")
    return isolate.contained_command("dl chain", lambda: _run(args),
                                     isolate.stall_for(args.timeout))


def _run(args: argparse.Namespace) -> int:
    from dl.arith import z3bridge
    from dl.parse import ParseError, parse_archive
    from dl.report.text import render_file, summary, to_json
    from dl.verify import FileResult, verify_entry

    if args.timeout <= 0:
        return _err("dl chain: --timeout must be positive")
    follower = getattr(args, "follower", "intermediate")
    chain_text, prove, method, overview = chain_of(follower)
    try:
        text = chain_text(args.n, parse_mutant(args.mutant, follower))
    except ValueError as exc:
        return _err(f"dl chain: {exc}")
    shown = args.output or f"<dl chain {args.n}>"
    if args.output:
        try:
            Path(args.output).write_text(text, encoding="utf-8")
        except OSError as exc:
            return _err(f"{args.output}: cannot write: {exc.strerror or exc}")
    try:
        entry = parse_archive(text, shown).entries[0]
    except ParseError as exc:          # a generator bug: say where, no traceback
        return _err(f"dl chain: the generated model does not parse: {exc}")

    to_stdout = args.json == "-"
    progress = (lambda label: print(f"    … {label}", file=sys.stderr, flush=True)) \
        if args.progress else None
    saved = (z3bridge.settings.cache, z3bridge.settings.dump_dir)
    if not args.no_cache:
        from dl.arith.cache import ProofCache
        # the user's cache folder unless --cache says otherwise (the key never comes from DIR)
        z3bridge.configure(cache=ProofCache(args.cache))
    try:
        with paused_gc():
            result = verify_entry(entry, prove, method, args.timeout,
                                  progress, index=0)     # the generated file's one entry
        from dl import vacuity
        result.vacuity = vacuity.check_entry(entry, result, args.vacuity)   # issue 22
    finally:
        z3bridge.configure(*saved)
    results = [FileResult(shown, [result])]

    if not to_stdout:
        print(render_file(results[0], outline=not args.quiet))
        print()
    if args.json:
        out = to_json(results, several=False)
        if to_stdout:
            print(out)
        else:
            try:
                Path(args.json).write_text(out + "\n", encoding="utf-8")
            except OSError as exc:
                return _err(f"{args.json}: cannot write: {exc.strerror or exc}")
    if args.explain:
        code = _write_explanation(args.explain, result, entry, overview)
        if code:
            return code
    if args.plot:
        code = _plot(args.plot, entry, args.n, quiet=to_stdout)
        if code:
            return code
    if not to_stdout:
        print(summary(results))
    if result.input_error:
        return EXIT_USAGE
    from dl.vacuity.record import gate_failures
    if result.status == "proved" and gate_failures(result.vacuity):
        return EXIT_NOT_PROVED
    return EXIT_PROVED if result.status == "proved" else EXIT_NOT_PROVED


def _plot(out: str, entry, n: int, quiet: bool) -> int:
    from dl.chain.plot import PlotUnavailable, plot_chain
    from dl.sim.simulate import Unsupported, simulate
    try:
        # a few runs: some stand still where they start (the leader sampled faster than
        # the domain's speed bound allows); the longest is drawn
        res = simulate(entry.expanded_problem(), runs=3, steps=8, seed=0)
    except Unsupported as exc:
        return _err(f"dl chain --plot: cannot simulate: {exc}")
    trace = res.counterexample or max(res.samples, key=lambda tr: tr.duration, default=None)
    if trace is None:
        return _err("dl chain --plot: the simulation produced no run to plot")
    try:
        plot_chain(trace, n, out, title=f"dl chain {n}: one simulated run")
    except PlotUnavailable as exc:
        return _err(f"dl chain: {exc}")
    except (OSError, ValueError) as exc:
        return _err(f"{out}:1:1: cannot write the plot: {exc}")
    if not quiet:
        print(f"plot: {out}")
    return 0


def _write_explanation(out: str, result, entry, overview: str | None = None) -> int:
    from dl.chain import proof
    from dl.report.explain import explain
    fmt = {".md": "md", ".markdown": "md", ".html": "html", ".tex": "tex"}.get(
        Path(out).suffix, "text")
    try:
        Path(out).write_text(explain(result, entry, fmt, overview=overview or proof.__doc__),
                             encoding="utf-8")
    except OSError as exc:
        return _err(f"{out}: cannot write: {exc.strerror or exc}")
    return 0
