"""The Bellerophon tactic tree: what :mod:`.reader` makes of tactic text, and the two errors
the interpreter raises (an unsupported tactic, a failed one that already says where)."""
from __future__ import annotations

from dataclasses import dataclass, field

from dl.tactics.core import TacticFailed

class UnsupportedTactic(Exception):
    """A tactic this project cannot run (unknown name, sub-position, unsupported argument)."""

    def __init__(self, name: str, line: int, col: int, why: str = ""):
        self.name, self.line, self.col, self.why = name, line, col, why
        super().__init__(str(self))

    def __str__(self) -> str:
        what = f"{self.name} line {self.line}:{self.col}"
        return f"{what}: {self.why}" if self.why else f"{what}: not supported"


class _Failed(TacticFailed):
    """A TacticFailed that already names the tactic and where it is."""


# ───────────────────────────── AST ─────────────────────────────

@dataclass(frozen=True)
class PosArg:
    """``1``, ``-2``, ``1.0.1`` (base + sub), ``'R``, ``'L``, ``'Rlast``, ``'Llast``, ``'_``,
    ``'R=="f"`` (search with a formula), ``'R~="f"`` (KeYmaera X's non-exact search: the
    formula is matched up to definitions, see :meth:`Interpreter.candidates`)."""
    base: int | None = None
    sub: tuple[int, ...] = ()
    search: str | None = None
    formula: "StrArg | None" = None
    exact: bool = True
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)

    def __str__(self) -> str:
        if self.search is not None:
            s = "'" + self.search
            eq = "==" if self.exact else "~="
            return s + (f'{eq}"{self.formula.text}"' if self.formula else "")
        return ".".join(map(str, (self.base, *self.sub)))


@dataclass(frozen=True)
class StrArg:
    text: str
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)      # column of the opening quote

    def __str__(self) -> str:
        return '"' + self.text.replace('"', '\\"') + '"'


@dataclass(frozen=True)
class NumArg:
    text: str
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class Call:
    name: str
    args: tuple = ()
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)

    def __str__(self) -> str:
        return f"{self.name}({', '.join(map(str, self.args))})" if self.args else self.name


@dataclass(frozen=True)
class Seq:
    items: tuple


@dataclass(frozen=True)
class Either:
    alternatives: tuple


@dataclass(frozen=True)
class Branch:
    cases: tuple                  # ((label or None, tactic), ...)
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)


@dataclass(frozen=True)
class Using:
    """``t using "f1 :: f2 :: nil"``: run ``t`` seeing only the listed formulas (and the one
    its position names).  KeYmaera X abbreviates the others and restores them afterwards; we
    hide them (weakening, sound), so goals ``t`` leaves open lack them."""
    formulas: tuple            # StrArg, one per listed formula
    body: object
    line: int = field(default=0, compare=False)
    col: int = field(default=0, compare=False)


@dataclass(frozen=True)
class Repeat:
    body: object


@dataclass(frozen=True)
class Optional:
    body: object


@dataclass(frozen=True)
class DoAll:
    body: object


@dataclass(frozen=True)
class Nil:
    pass
