"""Tokens of the .kyx format.

The lexer is lazy and restartable at any character offset, so that the archive reader can
take the text of a ``Tactic`` block verbatim and re-read a definition's body once every
declaration of the entry is known.  Lexical errors become ``ERR`` tokens; the parser reports
them (with their position) only if it actually reaches them.
"""
from __future__ import annotations

import bisect
import re

from dl.parse.errors import ParseError
from dl.records import record

__all__ = ["Token", "Lexer", "TokenStream", "IDENT", "NUM", "STR", "QUOTE", "OP", "EOF", "ERR",
           "is_fatal"]

IDENT, NUM, STR, OP, EOF, ERR = "identifier", "number", "string", "operator", "end of input", "error"
QUOTE = "quoted argument"        # a Bellerophon argument {`...`}

# Unicode spellings and their ASCII equivalents.
UNICODE = {
    "∧": "&", "∨": "|", "→": "->", "↔": "<->", "¬": "!", "≥": ">=", "≤": "<=", "≠": "!=",
    "∀": "\\forall", "∃": "\\exists", "∪": "++", "←": "<-", "′": "'", "⟷": "<->", "⟶": "->",
    "∩": "∩",                                   # demonic choice (games: refused by the parser)
}

# Longest first.
_OPS = sorted(
    ["::=", "<->", ":=", "->", "<-", "<=", ">=", "!=", "++", "(", ")", "{", "}", "[", "]", "<", ">",
     "=", "!", "&", "|", "+", "-", "*", "/", "^", ",", ";", "?", "@", ".", "'", ":"],
    key=len, reverse=True)
_OP = re.compile("|".join(re.escape(o) for o in _OPS))
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NUMBER = re.compile(r"[0-9]+(?:\.[0-9]+)?")
# runs of plain characters as one repetition: one repetition per character kept a backtracking
# state per character (a 5 MB entry name took 700 MB); the same strings match
_STRING = re.compile(r'"((?:[^"\\]+|\\"|\\(?!"))*)"')
# KeYmaera X's blanks are exactly these four (DLParser.DLWhitespace).  Python's \s also matches
# characters an editor shows as something else: U+1680 OGHAM SPACE MARK is drawn as a dash, so
# "<U+1680>2 > 1" was proved while the file showed "-2 > 1" (found by the red team); any other
# "space" is an error at its position, as in KeYmaera X.
_BLANK = re.compile(r"(?:[ \t\n\r]+|//[^\n]*)*")
# A // comment runs to the next \n.  Editors (and Python's splitlines) also break lines at
# these: text after one would look like the next line of the formula but be read as comment
# (found by the red team: "x>=0 -> x>=0 // c<U+2028>& x>5" was proved), so it is refused.
# Bidirectional controls reorder how the text around them is shown ("Trojan Source"): in a
# comment they can make the Problem look like another formula than the one read; refused.
_BIDI = re.compile("[\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")
# Characters drawn like '/' or '*' (Unicode's confusables of U+002F and U+002A, and their
# fullwidth forms): "/* note *<U+2215> & x > 5 /**/" shows a comment closed after "note" but
# the comment runs on to the "*/" at the end, hiding "& x > 5" (found by the red team)
_LOOKALIKE = re.compile("[\u066d\u1735\u2041\u2044\u204e\u2055\u2215\u2217\u22c6\u2571"
                        "\u2731-\u273d\u27cb\u29f8\u2cc6\u2f03\u3033\u30ce\u31d3\u4e3f"
                        "\ufe61\uff0a\uff0f]")
_ODD_BREAK = re.compile("//[^\n]*?([\r\x0b\x0c\x1c-\x1e\x85\u2028\u2029])(?<!\r(?=\n))")


@record(frozen=True)
class Token:
    __slots__ = ("kind", "value", "offset", "end", "line", "col")
    kind: str
    value: str          # identifier / canonical operator / number text / string contents / error
    offset: int         # character offset of the first character
    end: int            # offset just after the last character
    line: int
    col: int

    def __init__(self, kind: str, value: str, offset: int, end: int, line: int, col: int) -> None:
        _set(self, "kind", kind)
        _set(self, "value", value)
        _set(self, "offset", offset)
        _set(self, "end", end)
        _set(self, "line", line)
        _set(self, "col", col)

    def describe(self) -> str:
        if self.kind == EOF:
            return "end of input"
        if self.kind == STR:
            return "string \"" + _short(self.value) + "\""
        if self.kind == QUOTE:
            return "quoted argument {`" + _short(self.value) + "`}"
        return f"'{self.value}'"


_set = object.__setattr__        # how a frozen Token fills its fields


def _short(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[:n] + "..."


def is_fatal(tok: Token) -> bool:
    """An error token after which no later token can be placed (an unterminated string,
    comment or quoted argument swallows the rest of the file)."""
    return tok.kind == ERR and tok.value.startswith("unterminated")


def _fake_close(text: str, start: int, end: int) -> int | None:
    """The offset of an invisible character (format or combining, e.g. U+200B) right after a
    '*' inside a block comment: "*<U+200B>/" is drawn as "*/" but does not close the comment,
    so the text after it looked like formula and was comment (found by the red team)."""
    k = text.find("*", start, end)
    while k >= 0:
        if k + 1 < end and ord(text[k + 1]) > 127:
            import unicodedata          # only here: a comment with '*' before a non-ASCII character
            if unicodedata.category(text[k + 1]) in ("Cf", "Mn", "Me", "Mc"):
                return k + 1
        k = text.find("*", k + 1, end)
    return None


class Lexer:
    """Character-level scanner over one text (BOM already removed)."""

    def __init__(self, text: str, filename: str = "<string>") -> None:
        self.text = text
        self.filename = filename
        self._line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
        self._cache: dict[int, Token] = {}      # offset -> token: pass 2 re-reads bodies

    def position(self, offset: int) -> tuple[int, int]:
        """(line, col), both 1-based, of a character offset."""
        i = bisect.bisect_right(self._line_starts, offset) - 1
        return i + 1, offset - self._line_starts[i] + 1

    def error(self, offset: int, message: str) -> ParseError:
        line, col = self.position(offset)
        return ParseError(self.filename, line, col, message)

    def skip_space(self, i: int) -> int | Token:
        """Offset of the next non-blank, non-comment character (or an ERR token)."""
        text, n = self.text, len(self.text)
        first = i
        while True:
            start, i = i, _BLANK.match(text, i).end()         # blanks and // comments
            odd = _ODD_BREAK.search(text, start, i) if "//" in text[start:i] else None
            if odd:
                return self._tok(ERR, f"a // comment holds the line break U+{ord(odd.group(1)):04X}, "
                                      f"which editors show as a new line but ends no comment "
                                      f"here; use a plain newline", odd.start(1), odd.end(1))
            if not text.startswith("/*", i):
                bidi = _BIDI.search(text, first, i) if i > first else None
                if bidi:
                    return self._tok(ERR, f"a comment holds the bidirectional control "
                                          f"U+{ord(bidi.group()):04X}, which changes how the text "
                                          f"around it is shown; remove it", bidi.start(), bidi.end())
                alike = _LOOKALIKE.search(text, first, i) if i > first else None
                if alike:
                    return self._tok(ERR, f"a comment holds U+{ord(alike.group()):04X}, which looks "
                                          f"like '/' or '*': an editor shows the comment ending "
                                          f"elsewhere than it does; remove it",
                                     alike.start(), alike.end())
                return i
            j = text.find("*/", i + 2)
            if j < 0:
                return self._tok(ERR, "unterminated comment /* ... */ (no closing */)", i, n)
            k = _fake_close(text, i + 2, j)
            if k is not None:
                return self._tok(ERR, f"a comment holds '*' followed by U+{ord(text[k]):04X}, "
                                      f"which is not drawn: an editor shows '*/' where the "
                                      f"comment does not end; remove it", k, k + 1)
            i = j + 2

    def _bidi_error(self, bidi: re.Match, where: str, end: int) -> Token:
        # "Trojan Source": a right-to-left override inside a string makes an editor show the
        # rest of its line (a Problem after a Description "...", say) in another order than
        # it is read (found by the red team after comments were covered)
        return self._tok(ERR, f"a {where} holds the bidirectional control U+{ord(bidi.group()):04X}, "
                              f"which changes how the text after it is shown; remove it",
                         bidi.start(), end)          # at the control, spanning the whole token

    def _tok(self, kind: str, value: str, start: int, end: int) -> Token:
        line, col = self.position(start)
        return Token(kind, value, start, end, line, col)

    def next_token(self, i: int) -> Token:
        """The token starting at or after offset ``i``."""
        t = self._cache.get(i)
        if t is None:
            t = self._cache[i] = self._next_token(i)
        return t

    def _next_token(self, i: int) -> Token:
        j = self.skip_space(i)
        if isinstance(j, Token):
            return j
        text, n, i = self.text, len(self.text), j
        if i >= n:
            return self._tok(EOF, "", n, n)
        ch = text[i]
        m = _IDENT.match(text, i)
        if m:
            return self._tok(IDENT, m.group(), i, m.end())
        m = _NUMBER.match(text, i)
        if m:
            return self._tok(NUM, m.group(), i, m.end())
        if ch == '"':
            # KeYmaera X's string: \" is an escaped quote, any other backslash is itself
            m = _STRING.match(text, i)
            if m is None:
                return self._tok(ERR, "unterminated string (the quote opened here is never closed)",
                                 i, n)
            bidi = _BIDI.search(text, i, m.end())
            if bidi:            # as in a comment: it reorders how the rest of the line is shown
                return self._bidi_error(bidi, "string", m.end())
            return self._tok(STR, m.group(1).replace('\\"', '"'), i, m.end())
        if text.startswith("{`", i):
            # Bellerophon's verbatim argument: nothing inside it is a token
            j = text.find("`}", i + 2)
            if j < 0:
                return self._tok(ERR, "unterminated quoted argument {`...`} (no closing `})", i, n)
            bidi = _BIDI.search(text, i, j)
            if bidi:
                return self._bidi_error(bidi, "quoted argument", j + 2)
            return self._tok(QUOTE, text[i + 2:j], i, j + 2)
        if ch == "\\":
            for kw in ("\\forall", "\\exists"):
                if text.startswith(kw, i) and not (i + len(kw) < n and text[i + len(kw)].isalnum()):
                    return self._tok(OP, kw, i, i + len(kw))
            return self._tok(ERR, "unknown token '\\': expected \\forall or \\exists", i, i + 1)
        if ch.isspace():
            return self._tok(ERR, f"the character U+{ord(ch):04X} is not a blank in KeYmaera X "
                                  f"(only space, tab, newline and carriage return are); an editor "
                                  f"may show it as something else: remove it", i, i + 1)
        if ch in UNICODE:
            return self._tok(OP, UNICODE[ch], i, i + 1)
        m = _OP.match(text, i)
        if m:
            return self._tok(OP, m.group(), i, m.end())
        return self._tok(ERR, f"unknown token {ch!r}", i, i + 1)


class TokenStream:
    """A buffered, backtrackable sequence of tokens, restartable at a character offset."""

    def __init__(self, lexer: Lexer, offset: int = 0) -> None:
        self.lexer = lexer
        self.reset(offset)

    def reset(self, offset: int) -> None:
        self.toks: list[Token] = []
        self.i = 0
        self._origin = offset
        self._next_offset = offset

    def peek(self, k: int = 0) -> Token:
        while len(self.toks) <= self.i + k:
            if self.toks and self.toks[-1].kind in (EOF, ERR):
                return self.toks[-1]
            t = self.lexer.next_token(self._next_offset)
            self.toks.append(t)
            self._next_offset = t.end
        return self.toks[self.i + k]

    def advance(self) -> Token:
        t = self.peek()
        if t.kind not in (EOF, ERR):
            self.i += 1
        return t

    def mark(self) -> int:
        return self.i

    def restore(self, mark: int) -> None:
        self.i = mark

    def offset(self) -> int:
        """Character offset just after the last consumed token."""
        if self.i == 0:
            return self._origin
        return self.toks[self.i - 1].end
