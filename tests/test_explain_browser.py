"""The ``dl explain`` pages in a real browser: headless Chromium (Debian's ``chromium``) opens
the pages of intermediate, complete2d, a broken model and a chain of followers, and
tests/pagecheck.py reports what a student meets:

* no content wider than the viewport outside a box that scrolls sideways, nothing in such a
  box starting left of it (unreachable at ``scrollLeft = 0``), no formula cut vertically;
* MathML on the page;
* on a failing proof, the summary links to the first failing step, and following the link
  shows that step (its obligation, in view);
* the page loads at all: the browser run has a generous cap (a hang guard, not a speed test —
  speeds are measured in bench/explain_pages.py).

Where no Chromium is installed the tests skip and say so (``.ci/run`` installs it: ``apt-get
install chromium``); nothing is ever downloaded at run time.
"""
from __future__ import annotations

import pytest

from conftest import shares_proof, verified
from dl.parse import parse_archive
from dl.report.explain import explain
from dl.verify import load_proof_module, resolve_target, verify_file
from pagecheck import check_page, chromium

pytestmark = [
    pytest.mark.usefixtures("shared_answers"),
    pytest.mark.skipif(chromium() is None, reason="no Chromium: install Debian's chromium "
                       "(apt-get install chromium) to run the browser tests"),
]

#: a hang guard for one browser run (start-up, load, the checks), not a speed verdict
CAP_SECONDS = 600


def _page(result, entry, module) -> str:
    return explain(result, entry, "html", overview=module.__doc__ if module else None)


def _model_page(name: str) -> str:
    model, proof = resolve_target(name)
    module = load_proof_module(proof)
    result = verified(model, proof).entries[0]        # the pinned-status run, once a process
    entry = parse_archive(model.read_text(encoding="utf-8"), str(model)).entries[0]
    return _page(result, entry, module)


def _assert_readable(report: dict) -> None:
    assert report["problems"] == [], report["problems"]
    assert report["math"] > 0 and report["shown_math"] > 0
    assert report["page_width"] <= report["viewport"]


_INTERMEDIATE = shares_proof(resolve_target("intermediate")[0])
_COMPLETE2D = shares_proof(resolve_target("complete2d")[0])


@_INTERMEDIATE
def test_intermediate_page_reads_in_the_browser():
    report = check_page(_model_page("intermediate"), timeout=CAP_SECONDS)
    _assert_readable(report)
    assert report["summary_link"] is None          # proved: nothing to jump to


@_COMPLETE2D
def test_complete2d_page_reads_in_the_browser():
    html = _model_page("complete2d")
    report = check_page(html, timeout=CAP_SECONDS)
    _assert_readable(report)
    # a figure's link to a shared name leads to its definition (in a list that starts closed)
    named = check_page(html, timeout=CAP_SECONDS, follow=".where a[href^='#n-']")
    assert named["link_target"] and named["link_target_shown"] and named["link_target_in_view"]
    assert named["link_target_text"].startswith(("φ", "x′"))


@pytest.mark.parametrize("width", [1200, 700])
def test_failing_step_is_one_click_from_the_summary(tmp_path, width):
    """intermediate with cut 1's ODE sign flipped: the heading no longer stays a unit vector,
    and the page must lead the student from its summary to that failing dI step."""
    model, proof = resolve_target("intermediate")
    text = model.read_text(encoding="utf-8").replace("ldy'=lv*ldx/r", "ldy'=-lv*ldx/r")
    p = tmp_path / "broken.kyx"
    p.write_text(text, encoding="utf-8")
    module = load_proof_module(proof)
    result = verify_file(p, None, module).entries[0]
    assert result.status == "open"
    html = _page(result, parse_archive(text, str(p)).entries[0], module)
    report = check_page(html, width=width, timeout=CAP_SECONDS)
    _assert_readable(report)
    assert report["summary_link"], "the summary links to the first failing step"
    assert report["link_target"] and report["link_target_shown"] and report["link_target_in_view"]
    assert "open" in report["link_target_text"] and "counterexample" in report["link_target_text"]


def test_chain_page_reads_in_the_browser():
    from dl.chain import proof
    from dl.chain.model import chain_text
    from dl.verify import verify_entry
    entry = parse_archive(chain_text(3), "<dl chain 3>").entries[0]
    result = verify_entry(entry, proof.prove, "proof dl/chain/proof.py", index=0)
    assert result.status == "proved"
    report = check_page(explain(result, entry, "html", overview=proof.__doc__),
                        timeout=CAP_SECONDS)
    _assert_readable(report)


def test_the_checker_sees_a_cut_off_premise():
    """The check itself can fail: a centred flex row wider than its scroll box (the old figure
    layout) starts left of the box, where no scrolling reaches."""
    wide = "x " * 600
    html = ("<!DOCTYPE html><html><body><div style='width:400px;overflow-x:auto'>"
            "<div style='display:flex;justify-content:center'>"
            f"<div style='white-space:nowrap'>{wide}</div></div></div>"
            "<p style='white-space:nowrap'>" + "y " * 900 + "</p></body></html>")
    report = check_page(html, timeout=CAP_SECONDS)
    kinds = {p["kind"] for p in report["problems"]}
    assert "starts left of its scroll box: cannot be reached" in kinds
    assert "wider than the viewport" in kinds
