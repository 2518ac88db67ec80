"""The document model of ``dl explain``: what a proof sketch is made of (sections, inference
figures, obligations, tables), independent of the output format."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from dl.notation import (
    Abbreviations,
    Context,
)
from dl.syntax import (
    Formula,
)

# ───────────────────────────── document model ─────────────────────────────

@dataclass
class M:
    """Inline mathematics: a dL expression, a Token, a Context, or a sympy expression.
    ``raw``: print without abbreviations (for the definitions of the abbreviations)."""
    obj: object
    raw: bool = False
    define: bool = False        # the body of a definition: not folded into its own name


@dataclass
class Strong:
    text: str


@dataclass
class Code:
    text: str


@dataclass
class Sec:
    title: str
    label: str
    level: int
    blocks: list = field(default_factory=list)
    status: str = ""
    anchor: str = ""
    parent: "Sec | None" = field(default=None, repr=False)


@dataclass
class Para:
    parts: list
    kind: str = ""              # "" | "hint" | "note" | "lead"


@dataclass
class Bullets:
    items: list                 # list of inline lists
    plain: bool = False         # a program listing: no bullet marks


@dataclass
class Figure:
    rule: str
    premises: list              # [(Context, caption)]
    conclusion: Context
    side: str = ""
    full: list = field(default_factory=list)   # [(caption, Sequent)] for the details


@dataclass
class LieBlock:
    rows: list                  # [(dL Differential term, shown result (Term|str|sympy), condition str)]


@dataclass
class Obl:
    title: str
    o: object                   # Obligation | None (an open goal without one)
    hint: list = field(default_factory=list)
    facts: list | None = None   # the facts the obligation uses (after weakening)
    formula: object = None      # Formula or str
    anchor: str = ""
    note: str = ""


@dataclass
class Lemma:
    fact: Formula
    title: str
    obl: Obl
    figure: Figure | None = None


@dataclass
class Minor:
    counts: Counter


@dataclass
class Pre:
    text: str


@dataclass
class Table:
    header: list
    rows: list                  # rows of inline lists


@dataclass
class Doc:
    title: str
    status: str
    summary: list
    blocks: list
    schemas: dict               # rule -> docstring figure
    abbrev: Abbreviations




@dataclass
class ListBlock:
    """A list of prose items (a docstring's list)."""
    items: list                 # list of inline lists
    ordered: bool = False


@dataclass
class Names:
    """The page's shared names and what each stands for: ``[(name, expr)]`` (dl/report/share.py);
    a name is a Token (``φ₃``) or an ODE's ``x'=f_k``."""
    items: list
