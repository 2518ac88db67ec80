"""``dl serve [MODEL] [--port N]``: a local web app to explore a proof and change its argument.

The page of a model is its ``dl explain`` page with, above it, a form holding what a student
may change:

* the model's annotations, ``@invariant(...)`` of loops and ODEs (the text between the
  parentheses, found by the ``.kyx`` lexer, so comments and strings never confuse it), which
  ``auto`` and the model's tactic use;
* the proof script's module-level formulas (``INVARIANT = "..."`` in proofs/intermediate.py:
  every upper-case string constant that reads as a dL formula), which the script uses.

"Re-check" runs the proof again exactly as ``dl verify`` does (the kernel builds the whole proof
again; z3's answers come from the ordinary proof cache, so only the obligations whose question
changed are asked again) and shows the page of the new proof: the verdict, each obligation with
the ones whose status changed marked, counterexamples of the failing ones.  A field that does
not parse is reported as ``FIELD:line:col: message`` (a script constant) or with the model's
``file:line:col`` (an annotation), as the command line does, and nothing is run.

Nothing leaves the machine: the server binds to 127.0.0.1 only, the pages load nothing from
the network (no script, no font, no CDN).  Not done: stepping the proof rule by rule at a
position, as KeYmaera X's web UI does.

Needs the ``serve`` extra (``pip install 'dl-verify[serve]'``: Starlette and uvicorn).
"""
from __future__ import annotations

import html
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

HOST = "127.0.0.1"

DESCRIPTION = ("Start a local web app (http://127.0.0.1:PORT, nothing leaves the machine) to "
               "walk a model's proof and edit its loop invariants, differential cuts and "
               "annotations, and see the obligations re-checked through the kernel.")


@dataclass
class Field:
    key: str            # "kyx:N" (the N-th annotation) or "py:NAME" (a script constant)
    label: str
    text: str
    start: int = -1     # span in the model text (annotations)
    end: int = -1


def annotations(text: str) -> list[Field]:
    """The ``@invariant(...)`` annotations of a model text, in order, by tokens."""
    from dl.parse.lexer import EOF, ERR, IDENT, Lexer
    lex = Lexer(text)
    toks, i = [], 0
    while True:
        t = lex.next_token(i)
        toks.append(t)
        if t.kind in (EOF, ERR):
            break
        i = t.end
    out = []
    for k in range(len(toks) - 2):
        if toks[k].value == "@" and toks[k + 1].kind == IDENT and toks[k + 1].value == "invariant" \
                and toks[k + 2].value == "(":
            depth, j = 0, k + 2
            while j < len(toks):
                if toks[j].value == "(":
                    depth += 1
                elif toks[j].value == ")":
                    depth -= 1
                    if depth == 0:
                        break
                j += 1
            if j >= len(toks):
                continue
            start, end = toks[k + 2].end, toks[j].offset
            line, _ = lex.position(toks[k].offset)
            what = "loop" if _before_is_loop(text, toks[k].offset) else "ODE"
            out.append(Field(f"kyx:{len(out)}", f"@invariant of the {what} (line {line})",
                             text[start:end].strip(), start, end))
    return out


def _before_is_loop(text: str, offset: int) -> bool:
    return text[:offset].rstrip().endswith("*")


def script_formulas(module) -> list[Field]:
    """The proof script's upper-case string constants that read as dL formulas."""
    from dl.parse import ParseError, parse_formula
    out = []
    for name, value in vars(module).items():
        if not name.isupper() or not isinstance(value, str) or name.startswith("_"):
            continue
        try:
            parse_formula(value)
        except (ParseError, RecursionError):
            continue
        out.append(Field(f"py:{name}", f"{name} (proof script)", value))
    return out


class Explorer:
    """One model: its text, its proof script, and the proofs run so far (one at a time)."""

    def __init__(self, name: str):
        from dl.verify import resolve_target
        self.name = name
        self.model, self.proof = resolve_target(name)
        if not self.model.exists():
            raise FileNotFoundError(f"{self.model}: no such model or file: {name}")
        self.text = self.model.read_text(encoding="utf-8-sig")
        self.lock = threading.Lock()
        self.baseline = None

    def _module(self):
        from dl.verify import load_proof_module
        # loaded afresh for every run: an edit never leaks into the next one
        return load_proof_module(self.proof) if self.proof is not None else None

    def fields(self, module) -> list[Field]:
        return annotations(self.text) + (script_formulas(module) if module is not None else [])

    def run(self, edits: dict[str, str]):
        """(fields with the edits, errors, result, entry, text): the proof of the edited model."""
        import tempfile

        from dl.parse import ParseError, parse_archive, parse_formula
        from dl.verify import verify_file
        try:
            module = self._module()
        except Exception as exc:        # the user's script: say what, never a traceback
            return [], [f"{self.proof}: cannot load the proof script: {type(exc).__name__}: "
                        f"{exc}"], None, None, self.text
        fields = self.fields(module)
        errors = []
        text = self.text
        for f in sorted((f for f in fields if f.key.startswith("kyx:")), key=lambda f: -f.start):
            if f.key in edits and edits[f.key].strip() != f.text:
                text = text[:f.start] + edits[f.key].strip() + text[f.end:]
                f.text = edits[f.key].strip()
        for f in fields:
            if f.key.startswith("py:") and f.key in edits and edits[f.key].strip() != f.text:
                f.text = " ".join(edits[f.key].split())
                try:
                    parse_formula(f.text, filename=f.key[3:])
                except ParseError as exc:
                    errors.append(str(exc))
                    continue
                setattr(module, f.key[3:], f.text)
        if errors:
            return fields, errors, None, None, text
        with self.lock, tempfile.TemporaryDirectory(prefix="dl-serve-") as d:
            path = Path(d) / self.model.name
            path.write_text(text, encoding="utf-8")
            try:
                archive = parse_archive(text, str(self.model))
            except ParseError as exc:
                return fields, [str(exc)], None, None, text
            result = verify_file(path, None, module)
        if result.error:
            return fields, [result.error.replace(str(path), str(self.model))], None, None, text
        bad = [r.message.replace(str(path), str(self.model)) for r in result.entries if r.input_error]
        if bad:
            return fields, bad, None, None, text
        r = result.entries[0]
        entry = next((e for e in archive.entries if e.name == r.name), None)
        return fields, [], r, entry, text


CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#1d232a}
form.edit{background:#f4f6f8;border:1px solid #d5dbe1;border-radius:8px;padding:.6em 1em;margin:.6em 0}
form.edit label{display:block;font-weight:600;margin-top:.5em}
form.edit textarea{width:100%;box-sizing:border-box;font-family:monospace;font-size:.9em}
.errors{background:#fdecec;border:1px solid #e0a0a0;border-radius:6px;padding:.5em 1em}
.verdict{font-size:1.3em;font-weight:700;padding:.3em .6em;border-radius:6px;display:inline-block}
.verdict.proved{background:#dff2e5;color:#1f6b36}.verdict.open,.verdict.error,.verdict.refuted{background:#fbdcdc;color:#9b1c1c}
table.changes td{padding:.1em .6em}.changed{font-weight:700}
"""


def _page(title: str, body: str) -> str:
    return ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)} — dl serve</title><style>{CSS}</style></head>"
            f"<body>{body}</body></html>")


def model_page(ex: Explorer, edits: dict[str, str]) -> str:
    from dl.report.explain import result_html
    fields, errors, result, entry, _ = ex.run(edits)
    out = [f"<h1>{html.escape(ex.name)}</h1>", '<p><a href="/">all models</a></p>']
    if result is not None:
        out.append(f'<p>verdict: <span class="verdict {result.status}" id="verdict">'
                   f"{html.escape(result.status.upper())}</span> "
                   f"{sum(o.status == 'proved' for o in result.obligations)}/"
                   f"{len(result.obligations)} obligations proved</p>")
    if errors:
        out.append('<div class="errors" id="errors"><strong>Not run — the input does not '
                   "read:</strong><ul>" + "".join(f"<li><code>{html.escape(e)}</code></li>"
                                                  for e in errors) + "</ul></div>")
    out.append('<form class="edit" method="get" action="">'
               "<p>Change the argument and re-check: the kernel builds the proof again.</p>")
    for f in fields:
        rows = max(2, min(8, len(f.text) // 90 + 1))
        out.append(f'<label for="{html.escape(f.key)}">{html.escape(f.label)}</label>'
                   f'<textarea id="{html.escape(f.key)}" name="{html.escape(f.key)}" '
                   f'rows="{rows}">{html.escape(f.text)}</textarea>')
    out.append('<p><button type="submit" id="recheck">Re-check</button> '
               '<a href="?">back to the model as written</a></p></form>')
    if result is not None:
        if not edits:
            ex.baseline = {o.label: o.status for o in result.obligations}
        base = ex.baseline or {}
        changed = [o for o in result.obligations if base.get(o.label) not in (None, o.status)]
        if changed:
            out.append('<h2>Changed by your edit</h2><table class="changes" id="changes">'
                       + "".join(f'<tr class="changed"><td>{html.escape(base[o.label])} → '
                                 f"{html.escape(o.status)}</td><td>{html.escape(o.label)}</td></tr>"
                                 for o in changed) + "</table>")
        out.append(result_html(result, entry))
    return _page(ex.name, "\n".join(out))


def index_page() -> str:
    from dl.verify import all_models
    items = "".join(f'<li><a href="/model/{html.escape(n)}">{html.escape(n)}</a></li>'
                    for n in all_models())
    return _page("models", f"<h1>dl serve</h1><p>Pick a model:</p><ul>{items}</ul>")


def app(default: str | None = None):
    from starlette.applications import Starlette
    from starlette.responses import HTMLResponse, RedirectResponse
    from starlette.routing import Route

    explorers: dict[str, Explorer] = {}

    def home(request):
        if default:
            return RedirectResponse(f"/model/{default}")
        return HTMLResponse(index_page())

    def model(request):
        name = request.path_params["name"]
        try:
            ex = explorers.get(name) or explorers.setdefault(name, Explorer(name))
        except FileNotFoundError as exc:
            return HTMLResponse(_page(name, f"<p>{html.escape(str(exc))}</p>"), status_code=404)
        edits = {k: v for k, v in request.query_params.items()}
        return HTMLResponse(model_page(ex, edits))

    return Starlette(routes=[Route("/", home), Route("/model/{name}", model)])


def add_arguments(parser) -> None:
    parser.add_argument("target", nargs="?", metavar="NAME",
                        help="the model to open first (default: a list of the models)")
    parser.add_argument("--port", type=int, default=8024, help="port on 127.0.0.1 (default 8024)")


def run(args) -> int:
    try:
        import uvicorn  # noqa: F401
        import starlette  # noqa: F401
    except ImportError:
        print("dl serve needs Starlette and uvicorn: pip install 'dl-verify[serve]'",
              file=sys.stderr)
        return 2
    if args.target:
        try:
            Explorer(args.target)
        except FileNotFoundError as exc:
            print(str(exc), file=sys.stderr)
            return 2
    import uvicorn
    print(f"dl serve: http://{HOST}:{args.port}/  (Ctrl-C stops it)", file=sys.stderr)
    try:
        uvicorn.run(app(args.target), host=HOST, port=args.port, log_level="warning")
    except (OSError, SystemExit) as exc:          # the port is taken, say
        print(f"dl serve: cannot serve on {HOST}:{args.port}: {exc}", file=sys.stderr)
        return 2
    return 0
