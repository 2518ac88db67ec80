"""``dl serve`` end to end in headless Chromium: a student opens a broken variant of
intermediate (one conjunct of its proof script's loop invariant weakened, ``ldx^2+ldy^2<=1``),
sees it red with a counterexample, fixes the invariant in the page by typing, presses Check,
and sees it green — and the page asked nothing of any server but dl serve's, and no file was
written.

The server is the real command (``python -m dl serve FILE --port 0``) on a free localhost
port; the browser is driven over the DevTools pipe (tests/browser.py).  Skipped only where
this machine has no Chromium.  Waits are hang guards, never timing assertions.
"""
from __future__ import annotations

import json
import os
from contextlib import contextmanager
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

from browser import Browser, chromium  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
GOOD = 'lv>=0 & ldx^2+ldy^2=1"'          # in proofs/intermediate.py's INVARIANT
WEAK = 'lv>=0 & ldx^2+ldy^2<=1"'
GUARD = 300.0          # seconds: a hang guard for a loaded machine, not a time limit


@contextmanager
def _serve(folder: Path, model: Path):
    """``python -m dl serve MODEL --port 0`` in ``folder``; its address (with the token)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "XDG_CACHE_HOME": str(folder / "home")}
    proc = subprocess.Popen([sys.executable, "-m", "dl", "serve", str(model), "--port", "0"],
                            cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        url = None
        deadline = time.monotonic() + GUARD
        while url is None and time.monotonic() < deadline:
            ready, _, _ = select.select([proc.stdout], [], [], 5)
            line = proc.stdout.readline() if ready else ""
            if ready and not line:
                pytest.fail(f"dl serve ended (exit {proc.wait()})")
            if "http://127.0.0.1:" in line:
                url = line.split(" at ", 1)[1].strip()
        assert url, "dl serve printed no address (hang guard)"
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture()
def server(tmp_path):
    """``dl serve`` on the broken variant, in a project of its own (models/, proofs/)."""
    (tmp_path / "models").mkdir()
    (tmp_path / "proofs").mkdir()
    script = (ROOT / "proofs" / "intermediate.py").read_text(encoding="utf-8")
    assert script.count(GOOD) == 1
    proof = tmp_path / "proofs" / "intermediate.py"
    proof.write_text(script.replace(GOOD, WEAK), encoding="utf-8")
    model = tmp_path / "models" / "intermediate.kyx"
    shutil.copy(ROOT / "models" / "intermediate.kyx", model)
    with _serve(tmp_path, model) as url:
        yield url, proof


@pytest.fixture()
def browser():
    executable = chromium()
    if executable is None:
        pytest.skip("no Chromium on this machine (apt-get install chromium): the browser "
                    "test of dl serve cannot run")
    b = Browser(executable, guard=GUARD)
    try:
        yield b
    finally:
        b.close()


def test_a_student_fixes_the_invariant_and_watches_it_turn_green(server, browser):
    url, proof = server
    browser.open(url)
    checks = "Number(document.body.dataset.checks || 0)"
    # the page checks the model when it opens: red, the failing step with a counterexample
    browser.wait_for(f"{checks} >= 1")
    assert browser.evaluate("document.getElementById('verdict').dataset.status") == "open"
    failing = browser.evaluate("[...document.querySelectorAll('li.open')].map(li => "
                               "li.textContent).join('\\n')")
    assert "cut 1" in failing and "dI init" in failing
    assert browser.evaluate("document.querySelector('li.open .cex') !== null")

    # the student selects the weakened "<=" in the script's INVARIANT and types "="
    field = "document.getElementById('py-INVARIANT')"
    weak, good = WEAK.rstrip('"'), GOOD.rstrip('"')
    at = browser.evaluate(f"{field}.value.indexOf({json.dumps(weak)})")
    assert at >= 0
    start = at + weak.index("<=")
    browser.evaluate(f"(() => {{ const t = {field}; t.focus(); "
                     f"t.setSelectionRange({start}, {start + 2}); }})()")
    browser.type_text("=")
    assert good in browser.evaluate(f"{field}.value")
    browser.click("#check")
    browser.wait_for(f"{checks} >= 2")
    assert browser.evaluate("document.getElementById('verdict').dataset.status") == "proved"
    assert browser.evaluate("document.querySelectorAll('li.open, li.error').length") == 0
    assert "was open" in browser.evaluate("document.getElementById('result').textContent")

    # nothing was loaded from anywhere else, and the file was not written (no Save)
    origin = url.split("/?", 1)[0]
    urls = browser.requested_urls()
    assert urls and all(u.startswith(origin + "/") for u in urls), urls
    assert WEAK in proof.read_text(encoding="utf-8")


SMALL = "ArchiveEntry \"s\"\nProblem x>0 -> [x:=x+1;]x>0 End.\nEnd.\n"


def test_a_student_steps_a_proof_rule_by_rule(tmp_path, browser):
    model = tmp_path / "s.kyx"
    model.write_text(SMALL, encoding="utf-8")
    with _serve(tmp_path, model) as url:
        browser.open(url)
        browser.wait_for("Number(document.body.dataset.checks || 0) >= 1")
        browser.click("button.step-start")
        browser.wait_for("!!document.querySelector('#goals .fml[data-pos=\"1\"]')")
        for rule in ("implyR", "assignb"):
            browser.click("#goals .fml[data-pos=\"1\"]")
            browser.wait_for(f"!!document.querySelector('#goals button[data-rule=\"{rule}\"]')")
            browser.click(f"#goals button[data-rule=\"{rule}\"]")
            browser.wait_for("!document.querySelector('#goals .rules button')")
        assert browser.evaluate("document.querySelector('#goals .fml[data-pos=\"1\"]')"
                                ".textContent").endswith("x + 1 > 0")
        browser.click("#goals button.qe")
        browser.wait_for("!!document.getElementById('closed')")
        assert browser.evaluate("document.getElementById('steperror').textContent") == ""
