"""``dl serve``: the local explorer, end to end in headless Chromium.

A student opens intermediate with a broken loop invariant (a conjunct ``T>=1`` that the initial
condition does not give), sees the proof red with the failing obligation and its exact
counterexample, deletes the conjunct and watches it turn green; a field that does not parse gets ``FIELD:line:col`` and nothing
runs.  The page's form is a GET form, so submitting it loads ``/model/NAME?FIELD=TEXT``: the
test loads exactly those URLs in the browser (the form's field names are checked on the
page).  The server binds to 127.0.0.1 only.
"""
from __future__ import annotations

import re
import socket
import threading
import time
import urllib.parse

import pytest

from dl.verify import load_proof_module, resolve_target
from pagecheck import chromium, dump_url

pytest.importorskip("starlette")
uvicorn = pytest.importorskip("uvicorn")
pytestmark = pytest.mark.skipif(chromium() is None, reason="no Chromium: install Debian's "
                                "chromium (apt-get install chromium) to run the browser tests")


@pytest.fixture(scope="module")
def server():
    from dl import serve
    with socket.socket() as s:
        s.bind((serve.HOST, 0))
        port = s.getsockname()[1]
    config = uvicorn.Config(serve.app(), host=serve.HOST, port=port, log_level="warning")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    for _ in range(200):
        if srv.started:
            break
        time.sleep(0.05)
    assert srv.started
    yield f"http://{serve.HOST}:{port}"
    srv.should_exit = True
    thread.join(timeout=30)


def _verdict(dom: str) -> str:
    m = re.search(r'id="verdict">([A-Z]+)<', dom)
    return m.group(1) if m else ""


def test_the_server_listens_on_localhost_only():
    from dl import serve
    assert serve.HOST == "127.0.0.1"


def test_annotations_are_found_by_tokens():
    from dl.serve import annotations
    text = ('Problem x>=0 -> [{x:=x+1; /* @invariant(no) */ {x\'=1} @invariant(x>=0, (x+1)>0)}* '
            '@invariant(x >= 0)]x>=0 End.')
    found = annotations(text)
    assert [f.text for f in found] == ["x>=0, (x+1)>0", "x >= 0"]
    assert found[1].label.startswith("@invariant of the loop")


def test_a_student_fixes_a_broken_invariant_and_watches_it_turn_green(server):
    invariant = load_proof_module(resolve_target("intermediate")[1]).INVARIANT
    page = dump_url(f"{server}/model/intermediate")
    assert _verdict(page) == "PROVED"
    assert 'name="py:INVARIANT"' in page and 'id="recheck"' in page
    assert re.search(r'name="kyx:\d+"', page)                # the model's annotations too
    broken = invariant + " & T>=1"
    red = dump_url(f"{server}/model/intermediate?" + urllib.parse.urlencode(
        {"py:INVARIANT": broken}))
    assert _verdict(red) == "OPEN"
    assert 'id="changes"' in red and "proved → open" in red
    assert "counterexample" in red and "Init" in red
    assert "T = 1/2" in red or "T=1/2" in red               # the exact counterexample
    green = dump_url(f"{server}/model/intermediate?" + urllib.parse.urlencode(
        {"py:INVARIANT": invariant}))
    assert _verdict(green) == "PROVED"
    assert 'id="changes"' not in green


def test_bad_input_gets_line_and_column(server):
    dom = dump_url(f"{server}/model/intermediate?" + urllib.parse.urlencode(
        {"py:INVARIANT": "A>0 & B>= & T>0"}))
    assert 'id="errors"' in dom and _verdict(dom) == ""
    assert re.search(r"INVARIANT:1:\d+: ", dom)
    dom = dump_url(f"{server}/model/intermediate?" + urllib.parse.urlencode(
        {"kyx:0": "ldx^2+ldy^2=1, t>=("}))
    assert 'id="errors"' in dom
    assert re.search(r"intermediate\.kyx:\d+:\d+: ", dom)
