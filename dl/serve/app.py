"""The ``dl serve`` web app (Starlette): one page, a few JSON endpoints, one model at a time.

    GET  /?token=T        the page (the model's text in an editor, its proof as a tree)
    GET  /api/model       the model: name, file, proof script, text, the models one may open
    POST /api/open        {"name"}: open another model of the project (by name only)
    POST /api/check       {"text"}: verify the text through the pipeline (``dl.serve.check``)
    POST /api/save        {"text"}: write the text to the model's file (only when asked)
    POST /api/step/start  {"text", "index"}: step that entry's proof by hand (``dl.serve.steps``)
    POST /api/step/rules  {"goal", "pos"}: the kernel rules that apply there, with premises
    POST /api/step/apply  {"goal", "rule", "pos", "formula"}: apply one; /api/step/undo

Who may use it: the server listens on localhost only (``dl.serve.command`` refuses other
addresses), answers only requests whose ``Host`` is that address (a web page elsewhere cannot
reach it by a DNS name it rebinds), and every request must carry the token printed by
``dl serve`` (in the page's address, then in a header the page's script sends), so neither
another web page (cross-site requests cannot set it) nor another user of the machine can run
checks or save files.

Checks run in a worker thread, one at a time (a second one while one runs is refused with
409), each bounded by the pipeline's own per-obligation budget and watchdog.
"""
from __future__ import annotations

import hmac
import json
import secrets
import threading
from pathlib import Path

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse
from starlette.routing import Route

from dl.serve.check import MAX_TEXT_CHARS, check_text, compare
from dl.serve.page import page_html

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")


class Explorer:
    """What the server knows: the open model, the models it may open, the last check."""

    def __init__(self, model: Path, proof: Path | None, models: dict[str, tuple[Path, Path | None]],
                 timeout: float, cache_dir: str | None) -> None:
        self.models = dict(models)
        self.timeout = timeout
        self.cache_dir = cache_dir
        self.busy = threading.Lock()         # one check at a time
        self.open(model, proof)

    def open(self, model: Path, proof: Path | None) -> None:
        self.model, self.proof = model, proof
        self.last: dict | None = None
        self.stepper = None                  # dl.serve.steps.Stepper, once asked for
        self.formulas: dict[str, str] = {}   # the proof script's formula constants
        self.script_error = ""
        if proof is not None:
            from dl.serve.fields import script_formulas
            from dl.verify import load_proof_module
            try:            # the user's own script, run as dl verify runs it
                self.formulas = {f.key[3:]: f.text for f in
                                 script_formulas(load_proof_module(proof))}
            except Exception as exc:         # noqa: BLE001 - the user's code: a message
                self.script_error = (f"{proof}: cannot load the proof script: "
                                     f"{type(exc).__name__}: {exc}")

    def describe(self) -> dict:
        from dl.verify import read_input
        try:
            text = read_input(self.model).decode("utf-8-sig")
            problem = ""
        except (OSError, UnicodeDecodeError) as exc:
            text, problem = "", f"{self.model}: cannot read: {exc}"
        return {"name": self.model.stem, "file": str(self.model),
                "proof": str(self.proof) if self.proof else None,
                "how": _how(self.proof), "text": text,
                "read_error": problem or self.script_error,
                "formulas": [{"name": k, "text": v} for k, v in self.formulas.items()],
                "models": sorted(self.models)}

    def check(self, text: str, formulas: dict[str, str] | None = None) -> dict:
        """Verify ``text`` (and the script with ``formulas``, those that differ from the
        script's own) through the pipeline; what changed since the last check is marked."""
        changed = {k: " ".join(v.split()) for k, v in (formulas or {}).items()
                   if " ".join(v.split()) != self.formulas.get(k)}
        unknown = sorted(set(changed) - set(self.formulas))
        if unknown:
            return {"schema_version": 1, "file": str(self.model), "entries": [],
                    "error": "not run", "errors": [
                        {"field": k, "line": 0, "col": 0,
                         "message": f"{k}: not a formula constant of the proof script"}
                        for k in unknown]}
        doc = check_text(text, self.model, self.proof, self.timeout, self.cache_dir,
                         formulas=changed)
        compare(self.last, doc)
        if doc.get("entries"):       # a text that did not read keeps the last proof to compare
            self.last = doc
        return doc


def _how(proof: Path | None) -> str:
    if proof is None:
        return ("No proof script: each entry is proved by its own Bellerophon tactic, else by "
                "auto from the @invariant annotations of its loops and ODEs.")
    return (f"Proved by the proof script {proof.name} (as dl verify does), run on your text. "
            f"The script states its own invariants and cuts: edit them in the fields below "
            f"(the model's @invariant annotations are for auto and the model's tactic).")


def create_app(model: Path, proof: Path | None, *, token: str | None = None,
               models: dict[str, tuple[Path, Path | None]] | None = None,
               timeout: float = 10.0, cache_dir: str | None = None,
               port: int | None = None) -> Starlette:
    """The app for ``model``.  ``token``: what every request must carry (a fresh random one
    by default: ``app.state.token``); ``models``: what ``/api/open`` may open, by name;
    ``port``: the port the server listens on, when known (then ``Host`` must name it)."""
    explorer = Explorer(model, proof, models or {model.stem: (model, proof)}, timeout,
                        cache_dir)
    token = token or secrets.token_urlsafe(24)

    def refused(request: Request, from_page: bool = False):
        """A response refusing ``request``, or None when it may be answered."""
        name, given_port = _host_and_port(request.headers.get("host", ""))
        if name not in LOCAL_HOSTS or (port is not None and given_port not in ("", str(port))):
            return PlainTextResponse("dl serve answers only requests to localhost\n", 403)
        given = request.query_params.get("token", "") if from_page \
            else request.headers.get("x-dl-token", "")
        if not hmac.compare_digest(given.encode(), token.encode()):
            return PlainTextResponse("open the address that dl serve printed (it has the "
                                     "token)\n", 403)
        return None

    async def body(request: Request) -> tuple[dict | None, JSONResponse | None]:
        raw = await request.body()
        if len(raw) > 4 * MAX_TEXT_CHARS:
            return None, JSONResponse({"message": "the text is too long"}, 413)
        try:
            data = json.loads(raw)
        except ValueError:
            return None, JSONResponse({"message": "send JSON"}, 400)
        if not isinstance(data, dict):
            return None, JSONResponse({"message": "send a JSON object"}, 400)
        text = data.get("text")
        if text is not None and (not isinstance(text, str) or len(text) > MAX_TEXT_CHARS):
            return None, JSONResponse({"message": "the text must be a string of at most "
                                                  f"{MAX_TEXT_CHARS:,} characters"}, 413)
        return data, None

    async def index(request: Request):
        return refused(request, from_page=True) or HTMLResponse(
            page_html(token), headers={"Cache-Control": "no-store",
                                       "Content-Security-Policy": CSP})

    async def get_model(request: Request):
        return refused(request) or JSONResponse(explorer.describe())

    async def open_model(request: Request):
        no = refused(request)
        if no:
            return no
        data, bad = await body(request)
        if bad:
            return bad
        name = data.get("name")
        if name not in explorer.models:       # never a path from the page
            return JSONResponse({"message": f"no model named {name!r}"}, 404)
        if not explorer.busy.acquire(blocking=False):
            return JSONResponse({"message": "a check is running; wait for it"}, 409)
        try:
            explorer.open(*explorer.models[name])
        finally:
            explorer.busy.release()
        return JSONResponse(explorer.describe())

    async def check(request: Request):
        no = refused(request)
        if no:
            return no
        data, bad = await body(request)
        if bad:
            return bad
        if not isinstance(data.get("text"), str):
            return JSONResponse({"message": "send {\"text\": the model's text}"}, 400)
        formulas = data.get("formulas") or {}
        if not isinstance(formulas, dict) or not all(
                isinstance(v, str) and len(v) <= MAX_TEXT_CHARS for v in formulas.values()):
            return JSONResponse({"message": "formulas: an object of texts"}, 400)
        if not explorer.busy.acquire(blocking=False):
            return JSONResponse({"message": "a check is already running; wait for it"}, 409)
        try:        # off the event loop: the page stays answered while the proof runs
            doc = await run_in_threadpool(explorer.check, data["text"], formulas)
        finally:
            explorer.busy.release()
        return JSONResponse(doc)

    async def save(request: Request):
        no = refused(request)
        if no:
            return no
        data, bad = await body(request)
        if bad:
            return bad
        if not isinstance(data.get("text"), str):
            return JSONResponse({"message": "send {\"text\": the model's text}"}, 400)
        try:
            _write(explorer.model, data["text"])
        except OSError as exc:
            return JSONResponse({"message": f"{explorer.model}: cannot write: "
                                            f"{exc.strerror or exc}"}, 500)
        return JSONResponse({"message": f"saved {explorer.model}"})

    async def step(request: Request):
        """The stepping endpoints: each runs off the event loop, one at a time."""
        no = refused(request)
        if no:
            return no
        data, bad = await body(request)
        if bad:
            return bad
        action = request.path_params["action"]
        if action not in ("start", "rules", "apply", "undo"):
            return JSONResponse({"message": f"no step action {action!r}"}, 404)
        if action != "start" and explorer.stepper is None:
            return JSONResponse({"message": "start stepping first"}, 409)
        if not explorer.busy.acquire(blocking=False):
            return JSONResponse({"message": "a check is running; wait for it"}, 409)
        try:
            return JSONResponse(await run_in_threadpool(_step, explorer, action, data))
        except StepRefused as exc:
            return JSONResponse(exc.data, 422)
        finally:
            explorer.busy.release()

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/model", get_model),
        Route("/api/open", open_model, methods=["POST"]),
        Route("/api/check", check, methods=["POST"]),
        Route("/api/save", save, methods=["POST"]),
        Route("/api/step/{action}", step, methods=["POST"]),
    ])
    app.state.token = token
    app.state.explorer = explorer
    return app


#: the page loads nothing from anywhere: its script and style are inline, and it talks only
#: to this server
CSP = ("default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
       "connect-src 'self'; img-src data:; base-uri 'none'; form-action 'none'")


class StepRefused(Exception):
    """A step that cannot be taken: ``data`` is the page's message (with ``line``/``col``
    for a formula that does not parse)."""

    def __init__(self, data: dict) -> None:
        super().__init__(data["message"])
        self.data = data


def _step(explorer: Explorer, action: str, data: dict) -> dict:
    from dl.kernel import RuleError
    from dl.parse import DefinitionError, ParseError
    from dl.serve.check import read_text
    from dl.serve.steps import Stepper
    try:
        if action == "start":
            archive, error = read_text(data.get("text") or "", explorer.model)
            if error:
                raise StepRefused({"message": error})
            index = data.get("index", 0)
            if not isinstance(index, int) or not 0 <= index < len(archive.entries):
                raise StepRefused({"message": f"no entry at position {index!r}"})
            entry = archive.entries[index]
            if getattr(entry, "error", None):
                raise StepRefused({"message": str(entry.error)})
            explorer.stepper = Stepper(entry.expanded_problem(), explorer.timeout)
            return explorer.stepper.state()
        stepper = explorer.stepper
        if action == "rules":
            return {"rules": stepper.applicable(data.get("goal"), data.get("pos"))}
        if action == "apply":
            formula = data.get("formula") or ""
            if not isinstance(formula, str):
                raise StepRefused({"message": "the formula must be text"})
            return stepper.apply(data.get("goal"), str(data.get("rule")), data.get("pos"),
                                 formula)
        return stepper.undo()
    except ParseError as exc:
        line, col = getattr(exc, "line", 0), getattr(exc, "col", 0)
        raise StepRefused({"message": str(exc), "line": line, "col": col}) from None
    except (RuleError, DefinitionError) as exc:
        raise StepRefused({"message": str(exc)}) from None


def _host_and_port(host: str) -> tuple[str, str]:
    """``127.0.0.1:8421`` -> (``127.0.0.1``, ``8421``); ``[::1]:80`` -> (``[::1]``, ``80``)."""
    if host.startswith("["):
        name, _, rest = host.partition("]")
        return name + "]", rest[1:] if rest.startswith(":") else ""
    name, colon, given_port = host.partition(":")
    return name, given_port if colon else ""


def _write(path: Path, text: str) -> None:
    """Replace ``path``'s content by ``text`` in one step (a crash leaves the old file)."""
    import os
    tmp = path.with_name(f".{path.name}.dl-serve.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
