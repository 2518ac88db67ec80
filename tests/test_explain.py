"""dl explain: the proof sketch in text, Markdown, HTML and LaTeX; failures explained; Jupyter."""
from __future__ import annotations

import argparse
import re
from html.parser import HTMLParser

import pytest

from conftest import shares_proof, verified
from dl.parse import parse_archive, parse_formula
from dl.report import explain_command
from dl.report.explain import FORMATS, explain, result_html
from dl.report.latex import latex, mathml, sequent_latex, unicode
from dl.verify import load_proof_module, resolve_target, verify_file

# z3 is asked each distinct question once per test process (conftest.shared_answers)
pytestmark = pytest.mark.usefixtures("shared_answers")

KEY_LABELS = ("cut 3", "triangle inequality", "Lie derivative")

FALLING = """ArchiveEntry "falls"
ProgramVariables Real x, v; End.
Problem x>=0 -> [{x'=v}]x>=0 End.
End.
"""

LOOP_INIT = """ArchiveEntry "missing assumption"
ProgramVariables Real x, v; End.
Problem v>=0 -> [{{x'=v}}* @invariant(x>=0)]x>=0 End.
End.
"""

LOOP_POST = """ArchiveEntry "weak invariant"
ProgramVariables Real x, v; End.
Problem x>=1 & v>=0 -> [{{x'=v}}* @invariant(x>=0 & v>=0)]x>=1 End.
End.
"""


# the tests that read ``intermediate`` read the model's pinned-status run (test_statuses.py),
# made once per process (conftest.verified), on that run's xdist worker
_MODEL, _PROOF = resolve_target("intermediate")
_INTERMEDIATE = shares_proof(_MODEL)


@pytest.fixture(scope="module")
def intermediate():
    model, proof = _MODEL, _PROOF
    module = load_proof_module(proof)
    result = verified(model, proof).entries[0]
    entry = parse_archive(model.read_text(), str(model)).entries[0]
    return result, entry, module


def _explain_file(tmp_path, text, fmt):
    p = tmp_path / "m.kyx"
    p.write_text(text)
    result = verify_file(p).entries[0]
    entry = parse_archive(text, str(p)).entries[0]
    return result, explain(result, entry, fmt)


@_INTERMEDIATE
@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_renders_the_intermediate_proof(intermediate, fmt):
    result, entry, module = intermediate
    assert result.status == "proved"
    out = explain(result, entry, fmt, overview=module.__doc__)
    for key in KEY_LABELS:
        assert key in out, (fmt, key)
    for key in ("Init", "Step", "Post", "after the ODE", "loop", "dC", "dI", "dG", "dW"):
        assert key in out, (fmt, key)
    # every obligation appears with its time
    for o in result.obligations:
        assert f"{o.seconds:.3f}" in out


@_INTERMEDIATE
def test_text_shows_inference_figures_and_lie_derivatives(intermediate):
    result, entry, _ = intermediate
    out = explain(result, entry, "text")
    assert "─" in out and "(loop)" in out and "(dI)" in out
    # the paper's cut 3: (fy + (T-t)*fvy - (ly - minfd))' = -ldy*lv, which must be <= 0
    assert "Lie derivative (fy + (T − t)·fvy − (ly − minfd))′ = −ldy·lv" in out
    assert "Γ" in out and "⊢" in out


class _Balance(HTMLParser):
    VOID = {"meta", "br", "hr", "img", "input", "link", "mspace", "col", "wbr"}

    def __init__(self):
        super().__init__()
        self.stack, self.errors = [], []

    def handle_starttag(self, tag, attrs):
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        pass

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append((tag, list(self.stack[-3:])))
        else:
            self.stack.pop()


@_INTERMEDIATE
def test_html_is_self_contained_and_balanced(intermediate):
    result, entry, module = intermediate
    page = explain(result, entry, "html", overview=module.__doc__)
    assert page.startswith("<!DOCTYPE html>")
    assert not re.search(r"https?://", page)           # no CDN, fonts, scripts, namespaces
    assert "<script" not in page and "<link" not in page
    assert "<math" in page and "<details" in page
    checker = _Balance()
    checker.feed(page)
    checker.close()
    assert checker.errors == []
    assert checker.stack == []


@_INTERMEDIATE
def test_markdown_and_tex_shapes(intermediate):
    result, entry, _ = intermediate
    md = explain(result, entry, "md")
    assert md.startswith("# ") and "```" in md and md.count("```") % 2 == 0
    tex = explain(result, entry, "tex")
    assert tex.startswith("\\documentclass") and tex.rstrip().endswith("\\end{document}")
    body = tex.split("\\begin{document}")[1]
    assert body.count("\\begin{itemize}") == body.count("\\end{itemize}")
    assert all(ord(c) < 128 for c in tex), "pdflatex-safe: no raw Unicode"
    # $...$ balanced on every line
    for line in tex.splitlines():
        assert line.replace("\\$", "").count("$") % 2 == 0, line


def test_failing_dI_step_is_explained(tmp_path):
    for fmt in FORMATS:
        result, out = _explain_file(tmp_path, FALLING, fmt)
        assert result.status == "open"
        assert "dI step" in out
        assert "v = -1" in out or "$v$ $= -1$" in out or ">-1<" in out, fmt
        assert "not inductive" in out
        assert "Lie derivative" in out


def test_failing_init_and_post_hints(tmp_path):
    _, out = _explain_file(tmp_path, LOOP_INIT, "text")
    assert "an assumption is missing from the initial condition" in out
    assert "x = -1" in out and "x ≥ 0" in out
    _, out = _explain_file(tmp_path, LOOP_POST, "text")
    assert "the invariant does not imply the postcondition" in out
    assert "x = 0" in out


def _args(**kw):
    p = argparse.ArgumentParser()
    explain_command.add_arguments(p)
    argv = [kw.pop("target")]
    for k, v in kw.items():
        argv += [f"--{k}", v]
    return p.parse_args(argv)


def test_command_exit_codes(tmp_path, capsys):
    bad = tmp_path / "bad.kyx"
    bad.write_text(FALLING)
    out = tmp_path / "bad.md"
    assert explain_command.run(_args(target=str(bad), output=str(out))) == 1
    assert "dI step" in out.read_text()
    ok = tmp_path / "ok.kyx"
    ok.write_text(FALLING.replace("x'=v", "x'=2"))
    assert explain_command.run(_args(target=str(ok), format="text")) == 0
    broken = tmp_path / "broken.kyx"
    broken.write_text('ArchiveEntry "b"\nProblem x>= -> true End.\nEnd.\n')
    capsys.readouterr()
    assert explain_command.run(_args(target=str(broken))) == 2
    err = capsys.readouterr().err
    assert re.match(rf"{re.escape(str(broken))}:\d+:\d+: ", err)
    assert "Traceback" not in err
    assert explain_command.run(_args(target=str(tmp_path / "nope.kyx"))) == 2


@_INTERMEDIATE
def test_jupyter_reprs(intermediate):
    f = parse_formula("x>=0 & v^2<=2*b*(m-x) -> [{x'=v, v'=-b & v>=0}]x<=m")
    assert f._repr_latex_().startswith("$") and "\\le" in f._repr_latex_()
    assert "\\rightarrow" in latex(f) and "\\{" in latex(f)
    assert unicode(f) == "x ≥ 0 ∧ v² ≤ 2·b·(m − x) → [{x′ = v, v′ = −b & v ≥ 0}]x ≤ m"
    assert mathml(f).startswith("<math>") and "<msup>" in mathml(f)
    result, _, _ = intermediate
    seq = result.session.provable.conclusion
    assert sequent_latex(seq).startswith("$") and "\\vdash" in sequent_latex(seq)
    frag = result_html(result)
    assert frag.startswith('<div class="dl-explain">') and "cut 3" in frag


# the pages in a real browser: tests/test_explain_browser.py
