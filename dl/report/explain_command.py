"""``dl explain NAME|FILE.kyx [--entry NAME] [--format text|md|html|tex] [-o OUT]``.

Runs the proof exactly as ``dl verify`` does (the model's proof script when there is one,
otherwise ``auto``; in a contained child process, see :func:`run`) and renders it with :func:`dl.report.explain.explain`.  Exit status: 0 every
explained entry proved, 1 some entry not proved (its explanation is still written; or the proof script ended its
process at load or in its proof: one line says where), 2 usage, unreadable file or parse error
(``file:line:col: message``, no traceback), 4 a bug of dl, 130/143 Ctrl-C/SIGTERM.

Wiring (dl/cli.py)::

    from dl.report import explain_command
    x = sub.add_parser("explain", help="explain a model and its proof as a proof sketch",
                       description=explain_command.DESCRIPTION)
    explain_command.add_arguments(x)
    ...
    if args.command == "explain":
        return explain_command.run(args)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dl.report.explain import FORMATS, explain

DESCRIPTION = ("Render a model and its proof as the paper's proof sketch: the model with its "
               "assumptions, every rule application (premises over conclusion), every Lie "
               "derivative, every arithmetic obligation with its result and time, and for a "
               "failed proof which step failed, why, the exact counterexample and a hint.")

SUFFIX = {"text": ".txt", "md": ".md", "html": ".html", "tex": ".tex"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", metavar="NAME|FILE.kyx",
                        help="model name (e.g. intermediate) or a .kyx file")
    parser.add_argument("--entry", action="append", metavar="NAME",
                        help="only the entry with this name (repeatable)")
    parser.add_argument("--format", "-f", choices=FORMATS, default=None,
                        help="output format (default: from the -o suffix, else text)")
    parser.add_argument("-o", "--output", metavar="OUT",
                        help="write to OUT (default: standard output)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                        help="z3 time limit per obligation (default 10)")
    parser.add_argument("--vacuity", choices=("off", "quick", "full"), default="quick",
                        help="the vacuity section's effort (as dl verify --vacuity)")


def _format_for(args) -> str:
    if args.format:
        return args.format
    if args.output:
        for fmt, suf in SUFFIX.items():
            if args.output.endswith(suf) or (fmt == "md" and args.output.endswith(".markdown")):
                return fmt
    return "text"


def run(args) -> int:
    """The whole command in a contained child (:func:`dl.pipeline.isolate.contained_command`):
    a proof script's ``sys.exit``, exception, ``os._exit`` or hang ends the child, not this
    process — one line says why, exit 1 (4 for a bug of dl); Ctrl-C or SIGTERM stops it at
    once, exit 130 / 143."""
    from dl.pipeline import isolate
    timeout = getattr(args, "timeout", 10.0)
    if not 0 < timeout < float("inf"):
        print("dl explain: --timeout must be a positive finite number of seconds",
              file=sys.stderr)
        return 2
    return isolate.contained_command("dl explain", lambda: _run(args),
                                     isolate.stall_for(timeout))


def _run(args) -> int:
    from dl.parse import ParseError, parse_archive
    from dl.verify import load_proof_module, read_input, resolve_target, verify_file

    fmt = _format_for(args)
    model, proof = resolve_target(args.target)
    if not model.exists():
        print(f"{model}: no such model or file: {args.target}", file=sys.stderr)
        return 2
    try:
        text = read_input(model).decode("utf-8-sig")     # regular files only, size-limited
    except (OSError, UnicodeDecodeError) as exc:
        print(f"{model}: cannot read: {exc}", file=sys.stderr)
        return 2
    try:
        archive = parse_archive(text, str(model))
    except ParseError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    module = None
    if proof is not None:
        try:
            module = load_proof_module(proof)
        except Exception as exc:           # a broken proof script is the user's input
            print(f"{proof}: cannot load the proof script: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            return 2
    from dl import vacuity
    with vacuity.chosen(getattr(args, "vacuity", "quick")):
        result = verify_file(model, args.entry, module, timeout=getattr(args, "timeout", 10.0))
    if result.error:
        print(result.error, file=sys.stderr)
        return 2
    entries = {e.name: e for e in archive.entries}
    overview = module.__doc__ if module is not None else None
    parts = []
    for r in result.entries:
        if r.input_error:
            # an entry the reader could not read already says file:line:col
            print(r.message if r.message.startswith(f"{model}:") else f"{model}: {r.message}",
                  file=sys.stderr)
            return 2
        parts.append(explain(r, entries.get(r.name), fmt, overview=overview))
    out = _join(parts, fmt)
    if args.output and args.output != "-":
        try:
            Path(args.output).write_text(out, encoding="utf-8")
        except OSError as exc:
            print(f"{args.output}: cannot write: {exc.strerror or exc}", file=sys.stderr)
            return 2
    else:
        sys.stdout.write(out)
    return 0 if all(r.status == "proved" for r in result.entries) else 1


def _join(parts: list[str], fmt: str) -> str:
    if len(parts) <= 1:
        return parts[0] if parts else ""
    if fmt == "html":           # one page: keep the first document's head, append the bodies
        head, _, first = parts[0].partition("<body>")
        bodies = [first.rsplit("</body>", 1)[0]] + [p.partition("<body>")[2].rsplit("</body>", 1)[0]
                                                    for p in parts[1:]]
        return head + "<body>" + "\n<hr>\n".join(bodies) + "</body>\n</html>\n"
    if fmt == "tex":
        pre, _, first = parts[0].partition("\\begin{document}")
        bodies = [first.rsplit("\\end{document}", 1)[0]] + [
            p.partition("\\begin{document}")[2].rsplit("\\end{document}", 1)[0] for p in parts[1:]]
        return pre + "\\begin{document}" + "\n\\clearpage\n".join(bodies) + "\\end{document}\n"
    return "\n\n".join(parts)


def main(argv=None) -> int:          # for `python -m dl.report.explain_command`
    p = argparse.ArgumentParser(prog="dl explain", description=DESCRIPTION)
    add_arguments(p)
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
