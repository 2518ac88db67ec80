"""``dl explain``: a model and its proof as a proof sketch a student can follow next to the paper.

It only reads what :func:`dl.verify.verify_entry` recorded (the session's rule log, labels and
obligations); it never re-runs a proof.  The proof tree is rebuilt from the kernel steps and
shown as an outline that follows the proof's labels (Init / Step / Post, cut 1..8, after the
ODE, ...).  Each section lists, in proof order,

* the important rule applications (loop, dC, dI, dG, dW, ghost, cut, …) as inference figures,
  premises over the conclusion, concretely instantiated.  Long contexts are collapsed: ``Γₙ``
  stands for the n facts of the goal's antecedent that the rule leaves unchanged, ``Γcₙ`` for
  the part of it a loop/ODE rule may keep (the constant context); new facts are written out;
* every Lie derivative a dI uses, computed and simplified by sympy;
* every arithmetic obligation with its status and z3 time, and for failures the reason, the
  exact counterexample and a hint;
* the propositional and symbolic-execution steps as a one-line summary.

Public API::

    explain(result, entry=None, fmt="text", overview=None) -> str    fmt: text | md | html | tex
    result_html(result) -> str        an HTML fragment (Jupyter: dl/report/display.py)

The work is split by what it does: :mod:`dl.report.document` (what a proof sketch is made of),
:mod:`dl.report.outline` (building it from the recorded proof), :mod:`dl.report.render` (text,
Markdown, HTML, LaTeX); for readability at scale :mod:`dl.report.tidy` (premises tidied for
display only), :mod:`dl.report.fold` (the model's Definitions folded back into their names),
:mod:`dl.report.share` (a long repeated formula written once, as ``φₖ``) and
:mod:`dl.report.rst` (the proof script's docstring).  The mathematical printers are
:mod:`dl.notation`; Jupyter's display hooks :mod:`dl.report.display`.
"""
from __future__ import annotations

from dl.report.outline import build_document
from dl.report.render import CSS, RENDERERS, _Html, scoped_css

__all__ = ["explain", "result_html", "build_document", "FORMATS"]

FORMATS = ("text", "md", "html", "tex")


def explain(result, entry=None, fmt: str = "text", overview: str | None = None) -> str:
    """Render an :class:`~dl.verify.EntryResult` (and its archive entry, for the model part) as
    a proof sketch in ``fmt`` (text, md, html or tex)."""
    if fmt not in RENDERERS:
        raise ValueError(f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
    doc = build_document(result, entry, overview)
    return RENDERERS[fmt](doc).render()


def result_html(result, entry=None) -> str:
    """An HTML fragment (style included) for Jupyter (registered by :mod:`dl.report.display`)."""
    doc = build_document(result, entry)
    r = _Html(doc)
    # the style is scoped to the fragment's own <div>: a notebook page keeps its look
    return f'<div class="dl-explain"><style>{scoped_css(CSS, ".dl-explain")}</style>{r.body()}</div>'
