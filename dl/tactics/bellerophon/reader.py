"""Reading Bellerophon tactic text: a lexer and a recursive-descent parser into the tree of
:mod:`.syntax`.  Errors are :class:`dl.parse.ParseError` located in the ``.kyx`` file (the
tactic block's line and column are added)."""
from __future__ import annotations

from dataclasses import dataclass

from dl.parse import ParseError
from dl.tactics.bellerophon.syntax import (
    Branch, Call, DoAll, Either, Nil, NumArg, Optional, PosArg, Repeat, Seq, StrArg, Using,
)

# ───────────────────────────── lexer ─────────────────────────────

@dataclass(frozen=True)
class _Tok:
    kind: str        # ident num str pos op eof
    value: object
    line: int
    col: int


class _Lexer:
    def __init__(self, text: str, filename: str, line: int, col: int):
        self.text, self.filename = text, filename
        self.line0, self.col0 = line, col
        self.i = 0
        self.ln, self.cl = 1, 1          # 1-based inside the text

    def where(self, ln: int, cl: int) -> tuple[int, int]:
        return self.line0 + ln - 1, (cl + self.col0 - 1 if ln == 1 else cl)

    def error(self, ln: int, cl: int, message: str) -> ParseError:
        line, col = self.where(ln, cl)
        return ParseError(self.filename, line, col, message)

    def _adv(self, n: int = 1) -> None:
        for _ in range(n):
            if self.i < len(self.text) and self.text[self.i] == "\n":
                self.ln, self.cl = self.ln + 1, 1
            else:
                self.cl += 1
            self.i += 1

    def _skip(self) -> None:
        t = self.text
        while self.i < len(t):
            if t[self.i].isspace():
                self._adv()
            elif t.startswith("/*", self.i):
                ln, cl = self.ln, self.cl
                j = t.find("*/", self.i + 2)
                if j < 0:
                    raise self.error(ln, cl, "unterminated comment /* ...")
                self._adv(j + 2 - self.i)
            elif t.startswith("//", self.i):
                j = t.find("\n", self.i)
                self._adv((len(t) if j < 0 else j) - self.i)
            else:
                return

    def _string(self) -> str:
        t, ln, cl = self.text, self.ln, self.cl
        if t[self.i] == "{":                       # KeYmaera X 5 style {`...`}
            j = t.find("`}", self.i + 2)
            if j < 0:
                raise self.error(ln, cl, "unterminated {`...`} argument")
            s = t[self.i + 2:j]
            self._adv(j + 2 - self.i)
            return s
        self._adv()
        out = []
        while self.i < len(t) and t[self.i] != '"':
            if t.startswith('\\"', self.i):          # \" is a quote; other backslashes
                out.append('"')                         # stay (\forall, \exists)
                self._adv(2)
            else:
                out.append(t[self.i])
                self._adv()
        if self.i >= len(t):
            raise self.error(ln, cl, "unterminated string \"...")
        self._adv()
        return "".join(out)

    def _shape(self) -> tuple[str, StrArg] | None:
        """After a position: ``=="f"`` (exactly f) or ``~="f"`` (f up to definitions), with
        blanks allowed around the operator as KeYmaera X allows them; None if neither."""
        t, save = self.text, (self.i, self.ln, self.cl)
        self._skip()
        eq = t[self.i:self.i + 2]
        if eq not in ("==", "~="):
            self.i, self.ln, self.cl = save
            return None
        self._adv(2)
        self._skip()
        fl, fc = self.where(self.ln, self.cl)
        if self.i >= len(t) or not (t[self.i] == '"' or t.startswith("{`", self.i)):
            raise self.error(self.ln, self.cl, f"expected a quoted formula after {eq}")
        return eq, StrArg(self._string(), fl, fc)

    def tokens(self) -> list[_Tok]:
        out: list[_Tok] = []
        t = self.text
        while True:
            self._skip()
            ln, cl = self.ln, self.cl
            line, col = self.where(ln, cl)
            if self.i >= len(t):
                out.append(_Tok("eof", None, line, col))
                return out
            c = t[self.i]
            if c == '"' or t.startswith("{`", self.i):
                out.append(_Tok("str", self._string(), line, col))
            elif c.isalpha() or c == "_":
                j = self.i
                while j < len(t) and (t[j].isalnum() or t[j] == "_"):
                    j += 1
                out.append(_Tok("ident", t[self.i:j], line, col))
                self._adv(j - self.i)
            elif c.isdigit() or (c == "-" and self.i + 1 < len(t) and t[self.i + 1].isdigit()):
                j = self.i + 1
                while j < len(t) and (t[j].isdigit() or (t[j] == "." and j + 1 < len(t)
                                                         and t[j + 1].isdigit())):
                    j += 1
                word = t[self.i:j]
                self._adv(j - self.i)
                shape = self._shape()
                if shape and "." not in word:
                    # -15=="f": position -15, which must hold f; read as the search 'L=="f"
                    # (our order of the antecedent may differ from KeYmaera X's numbering)
                    eq, fml = shape
                    side = "L" if word.startswith("-") else "R"
                    out.append(_Tok("pos", PosArg(int(word), search=side, formula=fml,
                                                  exact=eq == "==", line=line, col=col),
                                    line, col))
                elif shape:
                    raise self.error(ln, cl, f"a sub-position with a formula ({word}{shape[0]}\"...\") "
                                             "is not supported; use 'R==\"...#sub#...\"")
                else:
                    out.append(_Tok("num", word, line, col))
            elif c == "'":
                j = self.i + 1
                while j < len(t) and (t[j].isalnum() or t[j] == "_"):
                    j += 1
                word = t[self.i + 1:j]
                if word not in ("R", "L", "Rlast", "Llast", "_"):
                    raise self.error(ln, cl, f"unknown position '{word} (expected 'R, 'L, "
                                             "'Rlast, 'Llast or 'R==\"formula\")")
                self._adv(j - self.i)
                shape = self._shape()
                eq, fml = shape if shape else ("==", None)
                out.append(_Tok("pos", PosArg(search=word, formula=fml, exact=eq == "==",
                                              line=line, col=col), line, col))
            elif c == "<" and t[self.i + 1:].lstrip().startswith("("):
                self._adv()
                self._skip()
                self._adv()
                out.append(_Tok("op", "<(", line, col))
            elif c in ";&|(),*?:+":
                self._adv()
                out.append(_Tok("op", c, line, col))
            else:
                raise self.error(ln, cl, f"unexpected character {c!r} in tactic")


# ───────────────────────────── parser ─────────────────────────────

_COMBINATOR_CALLS = {"doall": DoAll, "OnAll": DoAll, "onAll": DoAll}
_NIL = ("nil", "skip", "idle")


class _Parser:
    def __init__(self, lexer: _Lexer):
        self.lx = lexer
        self.toks = lexer.tokens()
        self.k = 0
        self.defined: dict[str, object] = {}     # `tactic NAME as (t)`: NAME -> t

    def peek(self) -> _Tok:
        return self.toks[self.k]

    def advance(self) -> _Tok:
        tok = self.toks[self.k]
        self.k = min(self.k + 1, len(self.toks) - 1)
        return tok

    def error(self, tok: _Tok, message: str) -> ParseError:
        return ParseError(self.lx.filename, tok.line, tok.col, message)

    @staticmethod
    def describe(tok: _Tok) -> str:
        if tok.kind == "eof":
            return "the end of the tactic"
        if tok.kind == "str":
            return f'"{tok.value}"'
        return f"'{tok.value}'"

    def at(self, op: str) -> bool:
        tok = self.peek()
        return tok.kind == "op" and tok.value == op

    def expect(self, op: str, opened: _Tok | None = None) -> _Tok:
        if not self.at(op):
            tok = self.peek()
            extra = f" to close '{opened.value}' opened at {opened.line}:{opened.col}" if opened else ""
            raise self.error(tok, f"expected '{op}'{extra}, found {self.describe(tok)}")
        return self.advance()

    def top(self):
        if self.peek().kind == "eof":
            return Nil()
        t = self.either()
        tok = self.peek()
        if tok.kind != "eof":
            raise self.error(tok, f"unexpected {self.describe(tok)} after a complete tactic "
                                  "(missing ';'?)")
        return t

    def either(self):
        alts = [self.partial()]
        while self.at("|"):
            self.advance()
            alts.append(self.partial())
        return alts[0] if len(alts) == 1 else Either(tuple(alts))

    def partial(self):
        """``t partial`` (KeYmaera X marks an unfinished proof so): ``t``."""
        t = self.seq()
        tok = self.peek()
        if tok.kind == "ident" and tok.value == "partial" and not (
                self.toks[self.k + 1].kind == "op" and self.toks[self.k + 1].value == "("):
            self.advance()
        return t

    def seq(self):
        items = [self.using()]
        while self.at(";") or self.at("&") or self.at("<("):
            if not self.at("<("):       # KeYmaera X 4 wrote `t <(..)` for `t ; <(..)`
                self.advance()
            items.append(self.using())
        return items[0] if len(items) == 1 else Seq(tuple(items))

    def using(self):
        """``t using "f1 :: f2 :: nil"`` (KeYmaera X 5): ``t`` sees only the listed formulas."""
        t = self.postfix()
        tok = self.peek()
        if tok.kind == "ident" and tok.value == "using" and self.toks[self.k + 1].kind == "str":
            self.advance()
            lst = self.advance()
            return Using(self._formula_list(lst), t, tok.line, tok.col)
        return t

    def _formula_list(self, tok: _Tok) -> tuple:
        """The formulas of ``"f1 :: f2 :: nil"`` as StrArgs (``nil`` alone: none)."""
        parts, out, start = tok.value.split("::"), [], 0
        for k, part in enumerate(parts):
            text = part.strip()
            if text and not (text == "nil" and k == len(parts) - 1):
                # StrArg.col is where a quote would stand: the text starts one column on
                lead = len(part) - len(part.lstrip())
                out.append(StrArg(text, tok.line, tok.col + start + lead))
            start += len(part) + 2
        return tuple(out)

    def postfix(self):
        t = self.atom()
        while self.at("*") or self.at("+"):
            if self.advance().value == "+":            # t+: once, then as often as it applies
                t = Seq((t, Repeat(t)))
                continue
            if self.peek().kind == "num" and self.peek().value.isdigit():
                n = int(self.advance().value)       # t*N: exactly N times
                t = Seq((t,) * n) if n > 1 else (t if n == 1 else Nil())
            else:
                t = Repeat(t)
        return t

    def atom(self):
        tok = self.peek()
        if tok.kind == "op" and tok.value == "(":
            self.advance()
            t = self.either()
            self.expect(")", tok)
            return t
        if tok.kind == "op" and tok.value == "<(":
            return self.branch()
        if tok.kind == "op" and tok.value == "?":
            self.advance()
            return Optional(self.using())          # ?(t) and KeYmaera X 5's ?t
        if tok.kind == "ident":
            self.advance()
            name = tok.value
            if name in _NIL:
                return Nil()
            if name == "tactic" and self.peek().kind == "ident" \
                    and self.toks[self.k + 1].kind == "ident" and self.toks[self.k + 1].value == "as":
                return self.definition(tok)
            if name in self.defined and not self.at("("):
                return self.defined[name]
            if name == "partial" and self.at("("):
                opened = self.advance()
                t = self.either()
                self.expect(")", opened)
                return t
            if name in _COMBINATOR_CALLS and self.at("("):
                opened = self.advance()
                t = self.either()
                self.expect(")", opened)
                return _COMBINATOR_CALLS[name](t)
            args: list = []
            if self.at("("):
                opened = self.advance()
                if not self.at(")"):
                    args.append(self.arg())
                    while self.at(","):
                        self.advance()
                        args.append(self.arg())
                self.expect(")", opened)
            elif self.peek().kind == "str" and not (
                    self.toks[self.k + 1].kind == "op" and self.toks[self.k + 1].value == ":"):
                # KeYmaera X 4's `expand "Q"`: one quoted argument without parentheses (a
                # quoted word followed by ':' is the next branch's label, not an argument)
                t = self.advance()
                args.append(StrArg(t.value, t.line, t.col))
            return Call(name, tuple(args), tok.line, tok.col)
        raise self.error(tok, f"expected a tactic, found {self.describe(tok)}")

    def definition(self, tok: _Tok):
        """``tactic NAME as t``: NAME stands for ``t`` from here on (KeYmaera X's definitions
        are read where they stand, so a name is used after its definition); the definition
        itself does nothing."""
        name_tok = self.advance()
        self.advance()                                   # as
        name = name_tok.value
        if name in self.defined:
            raise self.error(name_tok, f"tactic {name} is defined twice")
        from dl.tactics.bellerophon.tactics import _TACTICS
        if name in _TACTICS:
            raise self.error(name_tok, f"tactic {name} is built in; define another name")
        self.defined[name] = self.atom()
        return Nil()

    def arg(self):
        tok = self.advance()
        if tok.kind == "str":
            return StrArg(tok.value, tok.line, tok.col)
        if tok.kind == "pos":
            return tok.value
        if tok.kind == "num":
            parts = tok.value.split(".")
            try:
                base, sub = int(parts[0]), tuple(int(p) for p in parts[1:])
            except ValueError:
                raise self.error(tok, f"bad position {tok.value}") from None
            if base == 0:
                return NumArg(tok.value, tok.line, tok.col)
            return PosArg(base, sub, line=tok.line, col=tok.col)
        if tok.kind == "ident":             # e.g. QE({`Mathematica`}) spelled bare
            return StrArg(tok.value, tok.line, tok.col)
        raise self.error(tok, f"expected an argument (a position, a \"formula\" or a number), "
                              f"found {self.describe(tok)}")

    def branch(self):
        opened = self.advance()
        cases = []
        while True:
            label = None
            if self.peek().kind == "str" and self.toks[self.k + 1].kind == "op" \
                    and self.toks[self.k + 1].value == ":":
                label = self.advance().value
                self.advance()
            cases.append((label, self.either()))
            if self.at(","):
                self.advance()
                continue
            self.expect(")", opened)
            break
        labelled = [lab is not None for lab, _ in cases]
        if any(labelled) and not all(labelled):
            raise self.error(opened, "either every branch of <(...) has a \"label\": or none")
        return Branch(tuple(cases), opened.line, opened.col)


def parse_tactic(text: str, line: int = 1, col: int = 1, filename: str = "<tactic>"):
    """Parse Bellerophon tactic text.  ``line``/``col`` are where the text starts in the file
    (``TacticText.line``), so ParseError positions point into the ``.kyx`` file."""
    if hasattr(text, "text") and hasattr(text, "line"):         # a TacticText
        text, line = text.text, (text.line or line)
    return _Parser(_Lexer(text, filename, line, col)).top()
