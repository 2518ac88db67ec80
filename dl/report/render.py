"""Renderers of the ``dl explain`` document: plain text, Markdown, self-contained HTML (MathML)
and LaTeX.  They only lay out what :mod:`dl.report.outline` built."""
from __future__ import annotations

import html as _html
import re
from collections import Counter
from fractions import Fraction

from dl.report.document import (
    Bullets,
    Code,
    Doc,
    Figure,
    Lemma,
    LieBlock,
    ListBlock,
    M,
    Minor,
    Names,
    Obl,
    Para,
    Pre,
    Sec,
    Strong,
    Table,
)
from dl.notation import (
    SHARED,
    LATEX,
    MATHML,
    UNICODE,
    Abbreviations,
    Context,
    Token,
    flatten,
    render,
    tex_escape,
)
from dl.report.outline import (
    RULE_NAMES,
    _fmt_value,
    _math_list,
)
from dl.syntax import (
    And,
    Equiv,
    Formula,
    Imply,
    Or,
    Program,
    Term,
)

# ───────────────────────────── renderers ─────────────────────────────

def _sym_text(obj, backend):
    """Render a sympy expression that from_sympy could not convert."""
    import sympy
    if backend is LATEX:
        return sympy.latex(obj)
    if backend is MATHML:
        return sympy.mathml(obj, printer="presentation")
    return sympy.sstr(obj).replace("**", "^")


def _math(obj, backend, ab, define=None) -> str:
    if isinstance(obj, Context):
        parts = []
        b = backend
        ante = [render(f, b, ab) for f in obj.ante]
        succ = [render(f, b, ab) for f in obj.succ]
        sep = b.op(",")
        row = []
        for i, a in enumerate(ante):
            if i:
                row.append(sep)
            row.append(a)
        row.append(b.op("vdash"))
        for i, a in enumerate(succ):
            if i:
                row.append(sep)
            row.append(a)
        return b.row(row)
    if isinstance(obj, (Formula, Term, Program, Token)):
        return render(obj, backend, ab, define)
    return _sym_text(obj, backend)


NOAB = Abbreviations()
STATUS_MARK = {"proved": "✓", "open": "✗", "refuted": "✗"}


class _Text:
    name = "text"
    backend = UNICODE
    width = 110

    def __init__(self, doc: Doc):
        self.doc, self.ab = doc, doc.abbrev
        # "raw": without the page's own names (J, Q, φₖ), still with the model's definitions
        self.raw_ab = Abbreviations(folder=self.ab.folder)

    def inline(self, parts) -> str:
        out = []
        for p in parts:
            if isinstance(p, str):
                out.append(p)
            elif isinstance(p, M):
                out.append(_math(p.obj, UNICODE, self.raw_ab if p.raw else self.ab,
                                 p.obj if p.define else None))
            elif isinstance(p, Strong):
                out.append(p.text)
            elif isinstance(p, Code):
                out.append(p.text)
            elif isinstance(p, tuple):
                out.append(p[1])
        return "".join(out)

    def render(self) -> str:
        d = self.doc
        lines = [d.title, "=" * len(d.title), self.inline(d.summary), ""]
        for b in d.blocks:
            lines += self.block(b, 0, [])
        if d.schemas:
            lines += ["", "Rules used (from dl/kernel/)", "-" * 30]
            for r, s in d.schemas.items():
                lines += [f"{r}:"] + ["    " + l for l in s.splitlines()] + [""]
        return "\n".join(lines).rstrip() + "\n"

    def block(self, b, depth, num) -> list:
        ind = "  " * depth
        if isinstance(b, Sec):
            mark = "" if b.level == 1 else ("  [proved]" if b.status == "proved" else "  [OPEN]")
            head = b.title + mark
            out = ["", ind + head, ind + ("=" if b.level == 1 else "-") * len(head)]
            for c in b.blocks:
                out += self.block(c, depth + (0 if b.level == 1 else 1), num)
            return out
        if isinstance(b, Para):
            prefix = {"hint": "hint: ", "note": "", "lead": ""}.get(b.kind, "")
            return [ind + prefix + self.inline(b.parts)]
        if isinstance(b, Bullets):
            return [ind + ("    " if b.plain else "  • ") + self.inline(it) for it in b.items]
        if isinstance(b, Pre):
            return [ind + "  " + l for l in b.text.splitlines()]
        if isinstance(b, ListBlock):
            return [ind + (f"  {i + 1}. " if b.ordered else "  • ") + self.inline(it)
                    for i, it in enumerate(b.items)]
        if isinstance(b, Names):
            return [ind + "  " + _name_text(nm) + " = " + render(e, UNICODE, self.ab, define=e)
                    for nm, e in b.items]
        if isinstance(b, Minor):
            return [ind + "· " + _minor_text(b.counts)]
        if isinstance(b, Figure):
            return [ind + "  " + l for l in self.figure(b)]
        if isinstance(b, LieBlock):
            return [ind + "  Lie derivative " + self.inline([M(d), " = ", M(r)]) + f"   (needed: {n})"
                    for d, r, n in b.rows]
        if isinstance(b, Obl):
            return self.obl(b, ind)
        if isinstance(b, Lemma):
            out = [ind + "lemma " + self.inline([M(b.fact)]) + "  — " + b.title]
            out += self.obl(b.obl, ind + "  ", inline=True)
            if b.figure is not None:
                out += [ind + "    " + l for l in self.figure(b.figure)]
            return out
        if isinstance(b, Table):
            out = []
            for row in b.rows:
                cells = [self.inline(c) for c in row]
                out.append(ind + f"  {cells[0]:8} {cells[1]:>9}  {cells[2]}")
            return out
        return []

    def obl(self, b: Obl, ind, inline=False) -> list:
        o = b.o
        if o is None:
            return [ind + f"{'•' if b.note.startswith('closed') else '✗'} {b.title}: {b.note}"]
        head = f"{STATUS_MARK.get(o.status, '?')} {o.status:7} {o.seconds:6.3f}s  " + \
            ("" if inline else b.title)
        out = [ind + head.rstrip()]
        if b.facts is not None and not inline:
            out.append(ind + "    from: " + (self.inline(_math_list(b.facts)) or "nothing (valid on its own)"))
        elif b.facts is not None:
            out.append(ind + "    from: " + (self.inline(_math_list(b.facts)) or "nothing (valid on its own)"))
        if o.status != "proved":
            if o.reason:
                out.append(ind + "    why: " + o.reason)
            if b.formula is not None:
                out.append(ind + "    obligation: " + (self.inline([M(b.formula)]) if not isinstance(b.formula, str) else b.formula))
            if o.counterexample:
                out.append(ind + "    counterexample (exact): " + ", ".join(
                    f"{k} = {_fmt_value(v)}" for k, v in o.counterexample.items()))
            if b.hint:
                out.append(ind + "    hint: " + self.inline(b.hint))
        return out

    def figure(self, f: Figure) -> list:
        prem = [_math(c, UNICODE, self.ab) for c, _ in f.premises]
        concl = _math(f.conclusion, UNICODE, self.ab)
        name = f"({f.rule})" + (f"   {f.side}" if f.side else "")
        line_top = "     ".join(prem)
        if len(line_top) <= self.width and len(prem) > 0:
            w = max(len(line_top), len(concl))
            return [line_top.center(w).rstrip(), "─" * w + " " + name, concl.center(w).rstrip()]
        out = []
        for i, (p, (c, cap)) in enumerate(zip(prem, f.premises)):
            out.append(f"({i + 1}) {p}" + (f"      [{cap}]" if cap else ""))
        w = min(max([len(x) for x in out] + [len(concl), 10]), self.width)
        return out + ["─" * w + " " + name, concl]


def _minor_text(counts: Counter) -> str:
    parts = [f"{r} ×{n}" if n > 1 else r for r, n in counts.items()]
    return "steps: " + ", ".join(parts)


class _Markdown(_Text):
    name = "md"

    def inline(self, parts) -> str:
        out = []
        for p in parts:
            if isinstance(p, str):
                out.append(_md_escape(p))
            elif isinstance(p, M):
                out.append("`" + _math(p.obj, UNICODE, self.raw_ab if p.raw else self.ab,
                                       p.obj if p.define else None) + "`")
            elif isinstance(p, Strong):
                t = p.text.strip()
                out.append(f"**{_md_escape(t)}**" + (" " if p.text.endswith(" ") else ""))
            elif isinstance(p, Code):
                out.append(f"`{p.text}`")
            elif isinstance(p, tuple):
                out.append(_md_escape(p[1]))
        return "".join(out)

    def render(self) -> str:
        d = self.doc
        lines = [f"# {_md_escape(d.title)}", "", self.inline(d.summary), ""]
        for b in d.blocks:
            lines += self.block(b, 0, [])
        if d.schemas:
            lines += ["", "## Rules used (from `dl/kernel/`)", ""]
            for r, s in d.schemas.items():
                lines += [f"**{r}**", "", "```", s, "```", ""]
        return "\n".join(lines).rstrip() + "\n"

    def block(self, b, depth, num) -> list:
        if isinstance(b, Sec):
            level = min(b.level + 1, 6)
            mark = "" if b.level == 1 else (" ✅" if b.status == "proved" else " ❌")
            out = ["", "#" * level + " " + _md_escape(b.title) + mark, ""]
            for c in b.blocks:
                out += self.block(c, depth + 1, num)
            return out
        if isinstance(b, Para):
            pre = "> **Hint:** " if b.kind == "hint" else ("> " if b.kind == "note" else "")
            return [pre + self.inline(b.parts), ""]
        if isinstance(b, Bullets):
            if b.plain:
                return ["```"] + [_Text.inline(self, it) for it in b.items] + ["```", ""]
            return ["- " + self.inline(it) for it in b.items] + [""]
        if isinstance(b, Pre):
            return ["```", b.text, "```", ""]
        if isinstance(b, ListBlock):
            return [(f"{i + 1}. " if b.ordered else "- ") + self.inline(it)
                    for i, it in enumerate(b.items)] + [""]
        if isinstance(b, Names):
            return ["- `" + _name_text(nm) + " = " + render(e, UNICODE, self.ab, define=e) + "`"
                    for nm, e in b.items] + [""]
        if isinstance(b, Minor):
            return ["*" + _minor_text(b.counts) + "*", ""]
        if isinstance(b, Figure):
            out = ["```"] + self.figure(b) + ["```"]
            if b.full:
                out += ["<details><summary>full sequents</summary>", "", "```"]
                out += _full_lines(b.full, self.ab)
                out += ["```", "", "</details>"]
            return out + [""]
        if isinstance(b, LieBlock):
            return ["- Lie derivative " + self.inline([M(d), " = ", M(r)]) + f" (needed: {n})"
                    for d, r, n in b.rows] + [""]
        if isinstance(b, Obl):
            return self.obl_md(b) + [""]
        if isinstance(b, Lemma):
            out = [f"**lemma** {self.inline([M(b.fact)])} — {_md_escape(b.title)}  "]
            out += self.obl_md(b.obl, inline=True)
            if b.figure is not None:
                out += ["", "<details><summary>the cut, instantiated</summary>", "", "```"]
                out += self.figure(b.figure) + ["```", "", "</details>"]
            return out + [""]
        if isinstance(b, Table):
            out = ["| " + " | ".join(b.header) + " |", "|" + "---|" * len(b.header)]
            for row in b.rows:
                out.append("| " + " | ".join(self.inline(c).replace("|", "\\|") for c in row) + " |")
            return out + [""]
        return []

    def obl_md(self, b: Obl, inline=False) -> list:
        o = b.o
        if o is None:
            return [f"- {_md_escape(b.title)}: {_md_escape(b.note)}"]
        icon = "✅" if o.status == "proved" else "❌"
        out = [f"- {icon} **{o.status}** {o.seconds:.3f} s" + ("" if inline else f" — {_md_escape(b.title)}")]
        if b.facts is not None:
            out.append("  - from: " + (self.inline(_math_list(b.facts)) or "nothing (valid on its own)"))
        if o.status != "proved":
            if o.reason:
                out.append("  - why: " + _md_escape(o.reason))
            if b.formula is not None:
                out.append("  - obligation: " + (self.inline([M(b.formula)]) if not isinstance(b.formula, str) else f"`{b.formula}`"))
            if o.counterexample:
                out.append("  - counterexample (exact): " + ", ".join(
                    f"`{k} = {_fmt_value(v)}`" for k, v in o.counterexample.items()))
            if b.hint:
                out.append("  - **hint:** " + self.inline(b.hint))
        return out


def _md_escape(s: str) -> str:
    return re.sub(r"([\\*_`\[\]<>|])", r"\\\1", s)


def _full_lines(full, ab) -> list:
    out = []
    for cap, seq in full:
        out.append(f"{cap}:")
        for i, f in enumerate(seq.ante):
            out.append(f"  {-(i + 1):>4}  {render(f, UNICODE, ab)}")
        out.append("       ⊢")
        for i, f in enumerate(seq.succ):
            out.append(f"  {i + 1:>4}  {render(f, UNICODE, ab)}")
    return out


CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;max-width:1100px;
margin:1.5em auto;padding:0 1.2em;color:#1d232a;line-height:1.45;background:#fbfbfa}
h1{font-size:1.6em;margin:.2em 0}
.summary{padding:.7em 1em;border-radius:8px;margin:.6em 0 1.2em;border:1px solid}
.summary.proved{background:#e9f7ee;border-color:#8cc8a0}.summary.open,.summary.refuted,.summary.error{background:#fdecec;border-color:#e0a0a0}
details.sec{margin:.35em 0 .35em .2em;padding-left:.9em;border-left:3px solid #d5dbe1}
details.sec.open{border-left-color:#e07a7a}
details.sec>summary{cursor:pointer;font-weight:600;padding:.15em 0}
details.sec>summary .st{font-weight:400;font-size:.85em;margin-left:.6em;padding:0 .4em;border-radius:4px}
.st.proved{background:#dff2e5;color:#1f6b36}.st.open{background:#fbdcdc;color:#9b1c1c}
section.top{margin-top:1.4em}section.top>h2{border-bottom:2px solid #d5dbe1;padding-bottom:.15em}
.fig{display:inline-block;box-sizing:border-box;margin:.3em 0 .5em 1em;padding:.35em .8em;background:#fff;border:1px solid #e3e6ea;border-radius:6px;max-width:calc(100% - 1em);overflow-x:auto}
.fig .prem{display:flex;flex-wrap:wrap;gap:.4em 2.2em;justify-content:safe center;padding-bottom:.2em}
.fig .prem .p{text-align:center;min-width:0;max-width:100%}
.w{display:inline-block;max-width:100%;overflow-x:auto;vertical-align:middle;text-indent:0;padding:.3em 0}
.where{font-size:.8em;color:#6b7480;margin:-.2em 0 .4em 1.2em}.where a{margin-right:.5em}
.names .nm{margin:.3em 0;padding-left:2.2em;text-indent:-2.2em}.names .nm:target{background:#fff7dd}
nav.outline{font-size:.9em}nav.outline ul{margin:.1em 0;padding-left:1.2em}nav.outline li{list-style:none}
nav.outline .bad>a{color:#9b1c1c;font-weight:600}
.summary a{margin-left:.4em;font-weight:600}.fig .cap{display:block;font-size:.72em;color:#6b7480}
.fig .bar{display:flex;align-items:center;gap:.6em}.fig .bar hr{flex:1;border:0;border-top:1.5px solid #333;margin:0}
.fig .rn{font-size:.85em;font-variant:small-caps;color:#333}.fig .side{font-size:.75em;color:#6b7480}
.fig .concl{text-align:center;padding-top:.2em}
.obl{margin:.25em 0 .25em 1em;padding:.25em .6em;border-radius:5px;background:#f4f6f8}
.obl.bad{background:#fdecec;border:1px solid #e0a0a0}
.badge{display:inline-block;min-width:4.6em;text-align:center;font-size:.8em;border-radius:4px;padding:0 .35em;margin-right:.5em;font-weight:600}
.badge.proved{background:#2f8a4c;color:#fff}.badge.open,.badge.refuted{background:#c03030;color:#fff}
.time{color:#6b7480;font-size:.85em;margin-right:.6em;font-variant-numeric:tabular-nums}
.from,.why{font-size:.88em;color:#39424c;margin:.15em 0 0 1.2em}
.cx{margin:.3em 0 .2em 1.2em;border-collapse:collapse;font-size:.9em}.cx td,.cx th{border:1px solid #d9b3b3;padding:.1em .6em}
.hint{margin:.4em 0 .3em 1.2em;padding:.4em .7em;background:#fff7dd;border-left:4px solid #e5b100;border-radius:3px}
.note{background:#eef3fa;border-left:4px solid #7a9cc6;padding:.5em .8em;border-radius:3px;font-size:.93em}
.minor{color:#6b7480;font-size:.85em;margin:.15em 0 .15em 1em}
.lemma{margin:.35em 0 .35em 1em}.lemma .k{font-weight:600;margin-right:.4em}
.lie{margin:.2em 0 .4em 1.2em;padding:.3em .7em;background:#f1f7ff;border:1px solid #c9dcf2;border-radius:5px}
pre{background:#f4f6f8;padding:.7em;border-radius:6px;overflow-x:auto;font-size:.86em}
pre.full{font-size:.78em;max-height:28em}
ul.prog{list-style:none;padding-left:1em}ul.prog li{margin:.1em 0}
table.obls{border-collapse:collapse;font-size:.88em}table.obls td,table.obls th{border-bottom:1px solid #e3e6ea;padding:.15em .6em;text-align:left}
details.more>summary{cursor:pointer;color:#4a6da0;font-size:.85em;margin-left:1em}
math{font-size:1.05em;math-style:normal}mi.v{font-style:italic}mi.g{text-transform:none;font-style:normal}
:target{scroll-margin-top:.5em}.obl:target{outline:3px solid #e5b100}
.rules pre{font-size:.8em}
"""


def scoped_css(css: str, scope: str) -> str:
    """``css`` with every rule restricted to elements inside ``scope`` (a class selector).

    The page style above styles a whole document (``body``, ``h1``, ``pre``); a fragment shown
    inside someone else's page — a Jupyter notebook — must not restyle that page, so each
    selector is prefixed by the scope and ``body`` becomes the scope itself."""
    out = []
    for rule in css.split("}"):
        if "{" not in rule:
            continue
        selectors, declarations = rule.split("{", 1)
        scoped = []
        for sel in selectors.split(","):
            sel = sel.strip()
            scoped.append(scope if sel == "body" else f"{scope} {sel}")
        out.append(f"{','.join(scoped)}{{{declarations}}}")
    return "\n".join(out) + "\n"


class _Html:
    name = "html"
    #: a formula longer than this (characters of its Unicode text) gets its own scroll box
    WIDE = 90
    #: a page with more figures than this opens only its top sections and failing steps
    COLLAPSE_AFTER = 40

    def __init__(self, doc: Doc):
        self.doc, self.ab = doc, doc.abbrev
        # "raw": without the page's own names (J, Q, φₖ), still with the model's definitions
        self.raw_ab = Abbreviations(folder=self.ab.folder)
        self._width: dict = {}
        self._mathml: dict = {}
        self.collapse = _count_figures(doc.blocks) > self.COLLAPSE_AFTER
        self.shown = True           # inside sections the page opens (full sequents only there)
        self.anchors = {}
        for nm, e in getattr(self.ab, "shared", []):
            key = nm if isinstance(nm, str) else nm
            self.anchors[key] = (_name_anchor(nm), render(e, UNICODE, self.ab, define=e))

    def _chars(self, obj, ab, define=None) -> int:
        key = (id(obj), id(ab), define is not None)
        hit = self._width.get(key)
        if hit is None or hit[0] is not obj:
            hit = (obj, len(render(obj, UNICODE, ab, define)))
            self._width[key] = hit
        return hit[1]

    def m(self, obj, raw=False, define=None) -> str:
        ab = self.raw_ab if raw else self.ab
        if isinstance(obj, Context):
            items = [self.m(f) for f in obj.ante]
            succ = [self.m(f) for f in obj.succ]
            return ", ".join(items) + ' <span class="vd">&#8194;⊢&#8194;</span> ' + ", ".join(succ)
        if isinstance(obj, (And, Or, Imply)) and (define is obj or (
                ab.name_of(obj) is None and ab.fold(obj) is None)) and \
                self._chars(obj, ab, define) > 70:
            # a long formula is broken at its connectives: one <math> per operand, so the
            # browser can wrap the line between them (it cannot inside one <math>); an
            # operand that binds more loosely than the connective keeps its parentheses
            def part(c, looser):
                html_ = self.m(c, raw)
                return f"({html_})" if isinstance(c, looser) else html_
            if isinstance(obj, Imply):
                return (part(obj.left, (Imply, Equiv)) + ' <span class="and">→</span> '
                        + part(obj.right, (Equiv,)))
            cls, sym, looser = (And, "∧", (Or, Imply, Equiv)) if isinstance(obj, And) else \
                (Or, "∨", (Imply, Equiv))
            parts = [part(c, looser) for c in
                     flatten(obj, cls, lambda g: ab.name_of(g) is not None or ab.fold(g) is not None)]
            return f' <span class="and">{sym}</span> '.join(parts)
        key = (id(obj), raw, define is not None)
        hit = self._mathml.get(key)
        outer = self.ab.used
        if hit is None or hit[0] is not obj:
            self.ab.used = set()            # the shared names this formula uses
            try:
                out = "<math>" + _math(obj, MATHML, ab, define) + "</math>"
                if isinstance(obj, (Formula, Term, Program)) and \
                        self._chars(obj, ab, define) > self.WIDE:
                    out = f'<span class="w">{out}</span>'       # too long to break: it scrolls
                hit = (obj, out, self.ab.used)
            finally:
                self.ab.used = outer
            self._mathml[key] = hit
        if outer is not None:
            outer |= hit[2]
        return hit[1]

    def inline(self, parts) -> str:
        out = []
        for p in parts:
            if isinstance(p, str):
                out.append(_html.escape(p))
            elif isinstance(p, M):
                out.append(self.m(p.obj, p.raw, p.obj if p.define else None))
            elif isinstance(p, Strong):
                out.append(f"<strong>{_html.escape(p.text)}</strong>")
            elif isinstance(p, Code):
                out.append(f"<code>{_html.escape(p.text)}</code>")
            elif isinstance(p, tuple):
                out.append(f'<a href="{_html.escape(p[0])}">{_html.escape(p[1])}</a>')
        return "".join(out)

    def outline(self, blocks, depth=0) -> str:
        items = []
        for b in blocks:
            if not isinstance(b, Sec):
                continue
            sub = self.outline(b.blocks, depth + 1)
            cls = ' class="bad"' if b.level > 1 and b.status not in ("", "proved") else ""
            mark = "" if b.level == 1 else (" ✓" if b.status == "proved" else " ✗")
            items.append(f'<li{cls}><a href="#{b.anchor}">{_html.escape(b.title)}</a>{mark}{sub}</li>')
        if not items:
            return ""
        return "<ul>" + "".join(items) + "</ul>"

    def body(self) -> str:
        d = self.doc
        out = [f"<h1>{_html.escape(d.title)}</h1>",
               f'<div class="summary {d.status}">{self.inline(d.summary)}</div>']
        toc = self.outline(d.blocks)
        if d.schemas:
            toc = toc[:-5] + '<li><a href="#rules">Rules used</a></li></ul>'
        # a big proof's outline is long: one click away, so the page starts with the model
        out.append(f'<details class="outline"{"" if self.collapse else " open"}>'
                   '<summary>Outline (every step)</summary>'
                   f'<nav class="outline">{toc}</nav></details>')
        for b in d.blocks:
            out.append(self.block(b))
        if d.schemas:
            out.append('<section class="top rules" id="rules"><h2>Rules used (from dl/kernel/)</h2>')
            for r, s in d.schemas.items():
                out.append(f"<h4>{_html.escape(r)} — {_html.escape(RULE_NAMES.get(r, r))}</h4>"
                           f"<pre>{_html.escape(s)}</pre>")
            out.append("</section>")
        return "\n".join(out)

    def render(self) -> str:
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
                f"<title>{_html.escape(self.doc.title)} — dl explain</title>\n"
                f"<style>{CSS}</style>\n</head>\n<body>\n{self.body()}\n</body>\n</html>\n")

    def block(self, b) -> str:
        if isinstance(b, Sec):
            # a big proof opens its top steps and every failing one; the rest is one click away
            # (and costs the browser nothing to lay out while closed)
            is_open = not self.collapse or b.level <= 2 or b.status != "proved"
            saved, self.shown = self.shown, self.shown and is_open
            try:
                inner = "\n".join(self.block(c) for c in b.blocks)
            finally:
                self.shown = saved
            if b.level == 1:
                return (f'<section class="top" id="{b.anchor}"><h2>{_html.escape(b.title)}</h2>\n'
                        f"{inner}\n</section>")
            st = f'<span class="st {b.status}">{b.status}</span>'
            return (f'<details class="sec {b.status}"{" open" if is_open else ""} id="{b.anchor}">'
                    f"<summary>{_html.escape(b.title)}{st}</summary>\n{inner}\n</details>")
        if isinstance(b, Para):
            cls = {"hint": "hint", "note": "note", "lead": "lead"}.get(b.kind, "")
            return f'<p class="{cls}">{self.inline(b.parts)}</p>' if cls else f"<p>{self.inline(b.parts)}</p>"
        if isinstance(b, Bullets):
            items = "".join(f"<li>{self.inline(it)}</li>" for it in b.items)
            return f'<ul class="prog">{items}</ul>'
        if isinstance(b, ListBlock):
            tag = "ol" if b.ordered else "ul"
            return f"<{tag}>" + "".join(f"<li>{self.inline(it)}</li>" for it in b.items) + f"</{tag}>"
        if isinstance(b, Names):
            rows = []
            for nm, e in b.items:
                rows.append(f'<div class="nm" id="{_name_anchor(nm)}">{self.m(_name_token(nm))} = '
                            f"{self.m(e, define=e)}</div>")
            # a big proof's list is closed (a figure's link opens it: the browser opens the
            # <details> around the target of a link)
            return ('<p>Each name stands for exactly one formula (or ODE) that the proof shows '
                    'more than once; a figure links to the names it uses.</p>'
                    f'<details class="more"{"" if self.collapse else " open"}><summary>'
                    f'the {len(b.items)} names</summary><div class="names">{"".join(rows)}</div>'
                    "</details>")
        if isinstance(b, Pre):
            return f"<pre>{_html.escape(b.text)}</pre>"
        if isinstance(b, Minor):
            return f'<div class="minor">{_html.escape(_minor_text(b.counts))}</div>'
        if isinstance(b, Figure):
            return self.figure(b)
        if isinstance(b, LieBlock):
            rows = "".join(f"<div>Lie derivative {self.m(d)} = {self.m(r)} "
                           f'<span class="side">(needed: {_html.escape(n)})</span></div>'
                           for d, r, n in b.rows)
            return f'<div class="lie">{rows}</div>'
        if isinstance(b, Obl):
            return self.obl(b)
        if isinstance(b, Lemma):
            fig = ""
            if b.figure is not None:
                fig = ('<details class="more"><summary>the cut, instantiated</summary>'
                       + self.figure(b.figure) + "</details>")
            return (f'<div class="lemma"><span class="k">lemma</span>{self.m(b.fact)} — '
                    f"<em>{_html.escape(b.title)}</em>{self.obl(b.obl, inline=True)}{fig}</div>")
        if isinstance(b, Table):
            head = "".join(f"<th>{_html.escape(h)}</th>" for h in b.header)
            rows = "".join("<tr>" + "".join(f"<td>{self.inline(c)}</td>" for c in row) + "</tr>"
                           for row in b.rows)
            return f'<table class="obls"><tr>{head}</tr>{rows}</table>'
        return ""

    def figure(self, f: Figure) -> str:
        saved, self.ab.used = self.ab.used, set()
        try:
            prem = "".join(f'<div class="p">{self.m(c)}'
                           + (f'<span class="cap">{_html.escape(cap)}</span>' if cap else "") + "</div>"
                           for c, cap in f.premises)
            concl = self.m(f.conclusion)
            full = ""
            if f.full and self.shown:
                full = ('<details class="more"><summary>full sequents (as the kernel has them)'
                        '</summary><pre class="full">'
                        + _html.escape("\n".join(_full_lines(f.full, self.ab))) + "</pre></details>")
            used = self.ab.used
        finally:
            self.ab.used = saved
        side = f'<span class="side">{_html.escape(f.side)}</span>' if f.side else ""
        where = ""
        if used:
            links = []
            for nm in sorted(used, key=_name_order):
                anchor, text = self.anchors.get(nm, (_name_anchor(nm), ""))
                title = text if len(text) <= 60 else text[:60] + " …"
                links.append(f'<a href="#{anchor}" title="{_html.escape(title)}">'
                             f"{_html.escape(_name_text(nm))}</a>")
            where = '<div class="where">names: ' + "".join(links) + "</div>"
        return (f'<div class="figwrap"><div class="fig"><div class="prem">{prem}</div>'
                f'<div class="bar"><hr><span class="rn">{_html.escape(f.rule)}</span>{side}</div>'
                f'<div class="concl">{concl}</div></div>{where}{full}</div>')

    def obl(self, b: Obl, inline=False) -> str:
        o = b.o
        if o is None:
            cls = "obl" if b.note.startswith("closed") else "obl bad"
            return f'<div class="{cls}" id="{b.anchor}">{_html.escape(b.title)}: {_html.escape(b.note)}</div>'
        bad = o.status != "proved"
        parts = [f'<span class="badge {o.status}">{o.status}</span>'
                 f'<span class="time">{o.seconds:.3f} s</span>']
        if not inline:
            parts.append(_html.escape(b.title))
        if b.facts is not None:
            parts.append('<div class="from">from: ' + (self.inline(_math_list(b.facts))
                                                       or "nothing (valid on its own)") + "</div>")
        if bad:
            if o.reason:
                parts.append(f'<div class="why">why: {_html.escape(o.reason)}</div>')
            if b.formula is not None:
                fm = self.m(b.formula) if not isinstance(b.formula, str) else \
                    f"<code>{_html.escape(b.formula)}</code>"
                parts.append(f'<div class="why">obligation: {fm}</div>')
            if o.counterexample:
                cells = "".join(f"<tr><td>{self.m(_var(k))}</td><td>{_html.escape(_fmt_value(v))}</td></tr>"
                                for k, v in o.counterexample.items())
                parts.append('<table class="cx"><tr><th>variable</th><th>exact value</th></tr>'
                             f"{cells}</table>")
            if b.hint:
                parts.append(f'<div class="hint"><strong>Hint:</strong> {self.inline(b.hint)}</div>')
        return f'<div class="obl{" bad" if bad else ""}" id="{b.anchor}">{"".join(parts)}</div>'


def _count_figures(blocks) -> int:
    n = 0
    for b in blocks:
        if isinstance(b, Sec):
            n += _count_figures(b.blocks)
        elif isinstance(b, (Figure, Lemma)):
            n += 1
    return n


def _name_token(nm):
    """A shared name as something to print: a Token (φ₃) or an ODE's ``x′ = f₃``."""
    if isinstance(nm, Token):
        return nm
    return Token("x′=f", nm.rpartition("_")[2])


def _name_text(nm) -> str:
    return render(_name_token(nm), UNICODE)


def _name_anchor(nm) -> str:
    return f"n-{nm.sub}" if isinstance(nm, Token) else f"n-f{nm.rpartition('_')[2]}"


def _name_order(nm):
    return (isinstance(nm, str), int((nm.sub if isinstance(nm, Token) else nm.rpartition("_")[2]) or 0))


def _var(name):
    from dl.syntax import Var
    try:
        return Var(name)
    except Exception:
        return Token(name)


class _Tex:
    name = "tex"

    def __init__(self, doc: Doc):
        self.doc, self.ab = doc, doc.abbrev
        # "raw": without the page's own names (J, Q, φₖ), still with the model's definitions
        self.raw_ab = Abbreviations(folder=self.ab.folder)

    def m(self, obj, raw=False, define=None) -> str:
        return "$" + _math(obj, LATEX, self.raw_ab if raw else self.ab, define) + "$"

    def inline(self, parts) -> str:
        out = []
        for p in parts:
            if isinstance(p, str):
                out.append(tex_escape(p))
            elif isinstance(p, M):
                out.append(self.m(p.obj, p.raw, p.obj if p.define else None))
            elif isinstance(p, Strong):
                out.append(r"\textbf{" + tex_escape(p.text) + "}")
            elif isinstance(p, Code):
                out.append(r"\texttt{" + tex_escape(p.text) + "}")
            elif isinstance(p, tuple):
                out.append(tex_escape(p[1]))
        return "".join(out)

    def render(self) -> str:
        d = self.doc
        out = [r"\documentclass[10pt]{article}",
               r"\usepackage[T1]{fontenc}", r"\usepackage[utf8]{inputenc}",
               r"\usepackage[margin=2cm]{geometry}", r"\usepackage{amsmath,amssymb}",
               r"\usepackage{alltt}", r"\usepackage{longtable}",
               r"\setcounter{secnumdepth}{3}", r"\setlength{\parindent}{0pt}",
               r"\setlength{\parskip}{0.4em}", r"\raggedright",
               r"\title{" + tex_escape(d.title) + "}", r"\date{}",
               r"\begin{document}", r"\maketitle", self.inline(d.summary), ""]
        for b in d.blocks:
            out.append(self.block(b))
        if d.schemas:
            out.append(r"\section*{Rules used (from dl/kernel/)}")
            for r, s in d.schemas.items():
                out.append(r"\paragraph{" + tex_escape(r) + "}")
                out.append(r"\begin{alltt}\small" + "\n" + tex_escape(s) + "\n" + r"\end{alltt}")
        out.append(r"\end{document}")
        return "\n".join(out) + "\n"

    def block(self, b) -> str:
        if isinstance(b, Sec):
            cmd = {1: r"\section", 2: r"\subsection", 3: r"\subsubsection"}.get(b.level, r"\paragraph")
            mark = "" if b.level == 1 else (r" \hfill{\small proved}" if b.status == "proved"
                                            else r" \hfill{\small OPEN}")
            head = cmd + "{" + tex_escape(b.title) + "}" + ("" if b.level <= 3 else r"\mbox{}\\")
            if b.level <= 3 and mark:
                head = cmd + "[" + tex_escape(b.title) + "]{" + tex_escape(b.title) + mark + "}"
            return head + "\n" + "\n".join(self.block(c) for c in b.blocks)
        if isinstance(b, Para):
            if b.kind == "hint":
                return r"\fbox{\parbox{0.95\linewidth}{\textbf{Hint:} " + self.inline(b.parts) + "}}\n"
            return self.inline(b.parts) + "\n"
        if isinstance(b, Bullets):
            return "\\begin{itemize}\n" + "\n".join(r"\item " + self.inline(it) for it in b.items) \
                + "\n\\end{itemize}\n"
        if isinstance(b, Pre):
            return "\\begin{alltt}\\small\n" + tex_escape(b.text) + "\n\\end{alltt}\n"
        if isinstance(b, ListBlock):
            env = "enumerate" if b.ordered else "itemize"
            return (f"\\begin{{{env}}}\n" + "\n".join(r"\item " + self.inline(it) for it in b.items)
                    + f"\n\\end{{{env}}}\n")
        if isinstance(b, Names):
            return "\\begin{itemize}\n" + "\n".join(
                r"\item $" + render(_name_token(nm), LATEX)
                + " = " + render(e, LATEX, self.ab, define=e) + "$" for nm, e in b.items) + "\n\\end{itemize}\n"
        if isinstance(b, Minor):
            return r"{\small\itshape " + tex_escape(_minor_text(b.counts)) + "}\n"
        if isinstance(b, Figure):
            return self.figure(b)
        if isinstance(b, LieBlock):
            return "\\begin{itemize}\n" + "\n".join(
                r"\item Lie derivative " + self.m(d) + " $=$ " + self.m(r) + " (needed: " +
                tex_escape(n) + ")" for d, r, n in b.rows) + "\n\\end{itemize}\n"
        if isinstance(b, Obl):
            return self.obl(b)
        if isinstance(b, Lemma):
            return (r"\textbf{lemma} " + self.m(b.fact) + " --- \\emph{" + tex_escape(b.title)
                    + "}\\\\\n" + self.obl(b.obl, inline=True)
                    + (self.figure(b.figure) if b.figure is not None else ""))
        if isinstance(b, Table):
            rows = "\n".join(" & ".join(self.inline(c) for c in row) + r" \\" for row in b.rows)
            return ("{\\small\\begin{longtable}{llp{0.7\\linewidth}}\n" +
                    " & ".join(r"\textbf{" + h + "}" for h in b.header) + r" \\ \hline" + "\n" +
                    rows + "\n\\end{longtable}}\n")
        return ""

    def figure(self, f: Figure) -> str:
        prem = [_math(c, LATEX, self.ab) for c, _ in f.premises]
        concl = _math(f.conclusion, LATEX, self.ab)
        name = r"\;(\mathrm{" + tex_escape(f.rule) + "})"
        side = (r"\quad\text{" + tex_escape(f.side) + "}") if f.side else ""
        width = sum(len(render(c, UNICODE, self.ab)) for c, _ in f.premises)
        if width < 90 and prem:
            return "\\[\n\\dfrac{" + r" \qquad ".join(prem) + "}{" + concl + "}" + name + side + "\n\\]\n"
        rows = " \\\\\n".join(f"({i + 1})\\ " + p for i, p in enumerate(prem))
        return ("\\[\n\\begin{array}{l}\n" + rows + " \\\\ \\hline\n" + concl + name + side +
                "\n\\end{array}\n\\]\n")

    def obl(self, b: Obl, inline=False) -> str:
        o = b.o
        if o is None:
            return r"\textbf{" + tex_escape(b.title) + "}: " + tex_escape(b.note) + "\n"
        s = (r"\textbf{" + tex_escape(o.status) + "} " + f"{o.seconds:.3f}\\,s"
             + ("" if inline else " --- " + tex_escape(b.title)))
        items = []
        if b.facts is not None:
            items.append("from: " + (self.inline(_math_list(b.facts)) or "nothing"))
        if o.status != "proved":
            if o.reason:
                items.append("why: " + tex_escape(o.reason))
            if b.formula is not None:
                items.append("obligation: " + (self.m(b.formula) if not isinstance(b.formula, str)
                                               else r"\texttt{" + tex_escape(b.formula) + "}"))
            if o.counterexample:
                items.append("counterexample (exact): " + ", ".join(
                    self.m(_var(k)) + " $= " + _tex_num(v) + "$" for k, v in o.counterexample.items()))
            if b.hint:
                items.append(r"\textbf{hint:} " + self.inline(b.hint))
        if items:
            s += "\n\\begin{itemize}\n" + "\n".join(r"\item " + i for i in items) + "\n\\end{itemize}"
        return s + "\n\n"


def _tex_num(v) -> str:
    f = Fraction(v)
    if f.denominator == 1:
        return str(f.numerator)
    sign = "-" if f < 0 else ""
    return sign + rf"\frac{{{abs(f.numerator)}}}{{{f.denominator}}}"


RENDERERS = {"text": _Text, "md": _Markdown, "html": _Html, "tex": _Tex}
