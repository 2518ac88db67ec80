"""``dl serve [MODEL] [--port N] [--host 127.0.0.1]``: start the proof explorer.

Exit status: 0 when the server was stopped (Ctrl-C), 2 usage errors (an unknown model, an
address that is not this machine's loopback, a port that cannot be bound, Starlette or
uvicorn not installed).
"""
from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path

EXIT_STOPPED, EXIT_USAGE = 0, 2
LOOPBACK = ("127.0.0.1", "localhost", "::1")

HELP = """\
Start a local web app to explore a model's proof: the .kyx text in an editor, the proof's
obligations as a tree (status, counterexamples for failing ones, each entry's verdict).
Edit the text and press Check: the text is verified again exactly as `dl verify` verifies the
model (its proof script, else its own tactic, else auto; the verdict step decides), and the
page shows which obligations changed and, for input errors, the reader's line:col message.
Your file is written only when you press Save.

A model with a proof script is proved by that script, which states its own invariants and
cuts: the page offers the script's formula constants (INVARIANT in intermediate) as fields,
and Check runs the script with your values (the file is not changed).  Weaken a conjunct of
intermediate's INVARIANT and the proof turns red; fix it and it turns green.  The model's
@invariant annotations are what auto and the model's tactic use.  "Step by hand" applies
kernel rules one at a time at a position of a subgoal, as KeYmaera X's web UI does.

  dl serve intermediate            open models/intermediate.kyx
  dl serve path/to/model.kyx       any archive (proved as dl verify proves it)
  dl serve                         intermediate (else the first model); the page lists the others

The server listens on localhost only and nothing is loaded from outside: open the address
it prints (it carries a random token that every request must show).  Ctrl-C stops it.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", nargs="?", metavar="MODEL",
                        help="model name (e.g. intermediate) or .kyx file")
    parser.add_argument("--port", type=int, default=8421,
                        help="port to listen on (default 8421; 0 picks a free one)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on: 127.0.0.1 (default), localhost or ::1; "
                             "any other is refused")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                        help="z3 time limit per obligation (default 10)")
    parser.add_argument("--cache", metavar="DIR", default=None,
                        help="proof cache folder (default: a private one for this server, "
                             "removed when it stops)")


def _models() -> dict[str, tuple[Path, Path | None]]:
    from dl.verify import all_models, resolve_target
    out = {}
    for target in all_models():
        model, proof = resolve_target(target)
        out.setdefault(model.stem, (model, proof))
    return out


def run(args) -> int:
    try:
        import uvicorn
        from dl.serve.app import create_app
    except ImportError as exc:
        print(f"dl serve: needs Starlette and uvicorn ({exc.name} is missing): "
              f"pip install 'dl-verify[serve]'", file=sys.stderr)
        return EXIT_USAGE
    if args.host not in LOOPBACK:
        print(f"dl serve: --host {args.host}: dl serve listens on this machine's loopback "
              f"only (127.0.0.1, localhost or ::1)", file=sys.stderr)
        return EXIT_USAGE
    if not 0 <= args.port <= 65535 or not 0 < args.timeout < float("inf"):
        print("dl serve: --port must be 0..65535 and --timeout a positive number of seconds",
              file=sys.stderr)
        return EXIT_USAGE
    from dl.verify import looked_for, resolve_target
    models = _models()
    if args.target is None:
        if not models:
            print("dl serve: no models here; name a .kyx file", file=sys.stderr)
            return EXIT_USAGE
        model, proof = models["intermediate"] if "intermediate" in models \
            else models[sorted(models)[0]]
    else:
        model, proof = resolve_target(args.target)
        if not model.is_file():
            print(f"dl serve: no such model or file: {args.target} (looked for "
                  f"{model if args.target.endswith('.kyx') else looked_for(args.target)})",
                  file=sys.stderr)
            return EXIT_USAGE
        models.setdefault(model.stem, (model, proof))
    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(("127.0.0.1" if args.host == "localhost" else args.host, args.port))
    except OSError as exc:
        sock.close()
        print(f"dl serve: cannot listen on {args.host}:{args.port}: {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_USAGE
    port = sock.getsockname()[1]
    import tempfile
    with tempfile.TemporaryDirectory(prefix="dl-serve-cache-") as private:
        app = create_app(model, proof, models=models, timeout=args.timeout,
                         cache_dir=args.cache or private, port=port)
        shown = f"[{args.host}]" if ":" in args.host else args.host
        from dl.serve.check import _shown
        print(f"dl serve: {_shown(model)} at http://{shown}:{port}/?token={app.state.token}",
              flush=True)
        print("dl serve: Ctrl-C stops it", flush=True)
        config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off")
        uvicorn.Server(config).run(sockets=[sock])
    return EXIT_STOPPED
