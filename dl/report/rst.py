"""A proof script's docstring (reStructuredText-ish) as document blocks: paragraphs, lists,
``literal`` text and indented blocks kept as they are (the scripts align tables and formulas
by hand).  Not a full reST reader: what the proof scripts of this repository write."""
from __future__ import annotations

import re
import textwrap

from dl.report.document import Code, ListBlock, Para, Pre

_ITEM = re.compile(r"^(?:[-*•]|\d+[.)])\s+")


def inline(text: str) -> list:
    """``code`` becomes Code; ``:role:`x``` and `x` become Code too; the rest stays text."""
    out = []
    pos = 0
    for m in re.finditer(r"(?::[a-z]+:)?``(.+?)``|(?::[a-z]+:)?`([^`]+)`", text):
        if m.start() > pos:
            out.append(text[pos:m.start()])
        out.append(Code(m.group(1) if m.group(1) is not None else m.group(2)))
        pos = m.end()
    if pos < len(text):
        out.append(text[pos:])
    return out


def _dedent(text: str) -> list[str]:
    lines = text.strip("\n").splitlines()
    if not lines:
        return []
    first, rest = lines[0].strip(), textwrap.dedent("\n".join(lines[1:])).splitlines()
    return [first] + rest


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def blocks(text: str) -> list:
    """The blocks of a docstring."""
    lines = _dedent(text)
    out: list = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
            continue
        if _indent(line) > 0:                       # an indented block: kept verbatim
            j = i
            while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) > 0):
                j += 1
            out.append(Pre(textwrap.dedent("\n".join(lines[i:j])).strip("\n")))
            i = j
            continue
        if _ITEM.match(line):                       # a list, items may continue indented
            items, ordered = [], line[0].isdigit()
            while i < len(lines) and _ITEM.match(lines[i]):
                m = _ITEM.match(lines[i])
                text_ = [lines[i][m.end():].strip()]
                i += 1
                while i < len(lines) and lines[i].strip() and _indent(lines[i]) > 0:
                    text_.append(lines[i].strip())
                    i += 1
                items.append(inline(" ".join(text_)))
                while i < len(lines) and not lines[i].strip() and i + 1 < len(lines) \
                        and _ITEM.match(lines[i + 1]):
                    i += 1
            out.append(ListBlock(items, ordered))
            continue
        para = []
        while i < len(lines) and lines[i].strip() and _indent(lines[i]) == 0 \
                and not (para and _ITEM.match(lines[i])):
            para.append(lines[i].strip())
            i += 1
        text_ = " ".join(para)
        if text_.endswith("::"):
            text_ = text_[:-1]
        out.append(Para(inline(text_)))
    return out
