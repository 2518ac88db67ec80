"""What makes a ``dl explain`` page readable, piece by piece: premises tidied for display (and
only for display: the tidied formula means the same), the model's Definitions folded back
into their names, long repeated formulas named once, the proof script's docstring rendered,
the summary's link to the first failing step, and the plain-text and Jupyter display of
formulas and results."""
from __future__ import annotations

import random
import re
from fractions import Fraction

import pytest

from conftest import shares_proof, verified
from dl.arith.exact import eval_formula
from dl.parse import parse_archive, parse_formula
from dl.report.explain import explain
from dl.report.rst import blocks
from dl.report.tidy import tidy
from dl.verify import load_proof_module, resolve_target, verify_file

pytestmark = pytest.mark.usefixtures("shared_answers")

_MODEL, _PROOF = resolve_target("intermediate")


@pytest.mark.parametrize("text, shown", [
    ("[{d1'=0*d1+-d0/T}]d1>=0", "[{d1'=-d0/T}]d1 >= 0"),
    ("((0-0)*T-(maxfd-minfd)*0)/T^2*t <= x", "0 <= x"),
    ("lv*ldy - 0 >= -0*t + -Vb*1", "lv*ldy >= -Vb"),
    ("0 + (0*t + Ah*1) = x - -y", "Ah = x + y"),
    ("x^1 * 1 <= 2/1 + x/1", "x <= 2 + x"),
])
def test_tidy_writes_what_a_person_would(text, shown):
    assert str(tidy(parse_formula(text))) == shown


def test_tidy_changes_no_formula_s_meaning():
    """Display only, but never a different statement: at random rational points the tidied
    formula has the kernel formula's truth value."""
    rng = random.Random(24)
    formulas = ["0*a + -b/c >= a*1 - -0", "(a-0)^1*(1*b) <= 0/c + a^0", "-(-a) - 0*b < -1*c",
                "a + -2 = b - -3 & 0 - a <= 1*b | c/1 != 0*a"]
    for text in formulas:
        f = parse_formula(text)
        g = tidy(f)
        for _ in range(200):
            env = {v: Fraction(rng.randint(-9, 9), rng.randint(1, 5)) for v in "abc"}
            if env["c"] == 0:
                continue
            assert eval_formula(f, env) == eval_formula(g, env), (text, env)


DEFINED = """ArchiveEntry "with definitions"
Definitions
  Real b;
  Real sq(Real y) = y*y;
  Bool safe(Real x, Real m) <-> x <= m & sq(x) >= 0;
  HP brake ::= { v := 0; };
End.
ProgramVariables Real x, v, m; End.
Problem safe(x, m) & v = 0 & b > 0 -> [{brake; {x'=v & v>=0}}*@invariant(safe(x, m) & v = 0)]safe(x, m) End.
End.
"""


def test_definitions_are_folded_back_into_their_names(tmp_path):
    p = tmp_path / "defs.kyx"
    p.write_text(DEFINED)
    result = verify_file(p).entries[0]
    entry = parse_archive(DEFINED, str(p)).entries[0]
    out = explain(result, entry, "text")
    model = out.split("The proof")[0]
    assert "safe(x, m) ↔ x ≤ m ∧ sq(x) ≥ 0" in model          # the definition, as written
    assert "sq(y) = y·y" in model and "brake ::= v := 0" in model
    assumptions = model.split("Assumptions")[1].split("The hybrid program")[0]
    assert "• safe(x, m)" in assumptions and "x·x" not in assumptions
    assert "\u2003brake\n" in model.split("The hybrid program")[1]
    assert "loop induction with the invariant safe(x, m) ∧ v = 0" in out
    # the kernel proved the expanded statement: the report's problem has no definitions left
    assert "safe" not in result.problem and "x*x" in result.problem.replace(" ", "")


@pytest.fixture(scope="module")
def intermediate_page():
    module = load_proof_module(_PROOF)
    result = verified(_MODEL, _PROOF).entries[0]
    entry = parse_archive(_MODEL.read_text(), str(_MODEL)).entries[0]
    return explain(result, entry, "html", overview=module.__doc__)


@shares_proof(_MODEL)
def test_every_shared_name_is_defined_once_and_linked(intermediate_page):
    page = intermediate_page
    defined = re.findall(r'id="(n-[^"]+)"', page)
    assert defined and len(defined) == len(set(defined))
    used = set(re.findall(r'href="#(n-[^"]+)"', page))
    assert used and used <= set(defined)
    assert "φ" in page and "Named formulas" in page
    assert "tidied for display only" in page


@shares_proof(_MODEL)
def test_the_docstring_is_rendered_not_dumped(intermediate_page):
    argument = intermediate_page.split('id="overview"')[1].split("</section>")[0]
    assert "<code>models/intermediate.kyx</code>" in argument
    assert "``" not in argument
    assert "<pre>" in argument          # the script's aligned table stays aligned


def test_docstring_blocks():
    doc = '''Title line with ``code``.

    A paragraph
    over two lines::

    - first item with ``x``
    - second item
      continued

        aligned   table
        kept      as is
    '''
    kinds = [type(b).__name__ for b in blocks(doc)]
    assert kinds == ["Para", "Para", "ListBlock", "Pre"]
    para, listed, pre = blocks(doc)[1], blocks(doc)[2], blocks(doc)[3]
    assert para.parts == ["A paragraph over two lines:"]
    assert listed.items[1] == ["second item continued"]
    assert pre.text == "aligned   table\nkept      as is"


def test_summary_links_to_the_first_failing_step(tmp_path):
    text = _MODEL.read_text().replace("ldy'=lv*ldx/r", "ldy'=-lv*ldx/r")
    p = tmp_path / "broken.kyx"
    p.write_text(text)
    result = verify_file(p, None, load_proof_module(_PROOF)).entries[0]
    page = explain(result, parse_archive(text, str(p)).entries[0], "html")
    summary = re.search(r'<div class="summary open">(.*?)</div>', page, re.S).group(1)
    target = re.search(r'<a href="#([^"]+)">', summary).group(1)
    step = re.search(rf'<div class="obl bad" id="{target}">(.*?)</div></div>', page, re.S)
    assert step and "counterexample" in step.group(1)
    before = page[:page.index(f'id="{target}"')]
    sections = re.findall(r'<details class="sec (\w+)"( open)?[^>]*><summary>(.*?)<span', before)
    assert "cut 1" in sections[-1][2] or "cut 1" in sections[-2][2], sections[-3:]
    assert sections[-1][:2] == ("open", " open")     # the failing step's section: open, red
    hint = re.search(r'class="hint">(.*?)</div>', page, re.S).group(1)
    assert "part of the loop invariant J itself" in hint


def test_text_plain_is_kyx_text():
    pretty = pytest.importorskip("IPython.lib.pretty")
    f = parse_formula("x>=0 & v^2<=2*b*(m-x) -> [{x'=v, v'=-b & v>=0}]x<=m")
    assert pretty.pretty(f) == str(f) == "x >= 0 & v^2 <= 2*b*(m - x) -> [{x'=v, v'=-b & v >= 0}]x <= m"
    assert repr(f).startswith("Imply(")          # repr stays structural
    from dl.kernel import Sequent
    s = Sequent((parse_formula("x>0"),), (parse_formula("x>=0"),))
    assert pretty.pretty(s) == "x > 0  ⊢  x >= 0"


def test_results_display_as_their_page_through_the_report_layer(tmp_path):
    formatters = pytest.importorskip("IPython.core.formatters")
    from dl.report import display

    class Shell:
        display_formatter = formatters.DisplayFormatter()

    shell = Shell()
    assert display.register(shell)
    p = tmp_path / "m.kyx"
    p.write_text('ArchiveEntry "e"\nProgramVariables Real x; End.\nProblem x>=0 -> x+1>0 End.\nEnd.\n')
    result = verify_file(p).entries[0]
    data, _ = shell.display_formatter.format(result)
    assert data["text/html"].startswith('<div class="dl-explain">') and "PROVED" in data["text/html"]
