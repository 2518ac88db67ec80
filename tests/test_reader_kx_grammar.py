"""Red team, the reader against KeYmaera X's grammar: a text must not mean one thing here and
another in KeYmaera X, or a user cross-checking the archive there checks another problem.

HOLE (fixed): a negated divisor followed by another division.  KeYmaera X's parser
(``DLParser.mulDiv``; its own test ``PairParserTests``: ``("x/-y/z", "x/(-(y/z))")``, marked
"subtle") lets the unary minus after ``/`` take the rest of the product: ``x/-y/z`` is
``x/(-(y/z))``.  Here it was ``(x/(-y))/z``, so ``8/-2/2 = -2`` was proved, and KeYmaera X reads
it as ``8/(-(2/2)) = -2``, i.e. ``-8 = -2``: false.  Neither reading is the obvious one, so the
text is refused (an error at the minus, asking for parentheses), and the printer, which wrote
``Divide(Divide(a, Neg(b)), c)`` as ``a/-b/c``, writes ``a/(-b)/c``, which both read alike.
``x/-y*z`` (KeYmaera X: ``(x/(-y))*z``) and ``x*-y/z`` (KeYmaera X: ``x*(-(y/z))``, the same
value) mean the same in both and still read.
"""
import random
from fractions import Fraction

import pytest

from dl.parse.errors import ParseError
from dl.parse.parser import parse_term
from dl.printer import pretty_term
from dl.syntax import Divide, Neg, Number, Times, Var
from dl.verify import verify_file


def _verify(tmp_path, problem: str):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; Real y; Real z; End.\n'
                    f"Problem\n  {problem}\nEnd.\nEnd.\n")
    (e,) = verify_file(path, timeout=5).entries
    return e


@pytest.mark.parametrize("problem, col", [
    ("8/-2/2 = -2", 5),                          # KeYmaera X: 8/(-(2/2)) = -8
    ("y = 1 & z = 2 -> 1/-y/z = -1/2", 22),      # KeYmaera X: 1/(-(1/2)) = -2
    ("8 / - 2 / 2 = -2", 7),                     # blanks change nothing in KeYmaera X
    ("8/--2/2 = 2", 5),                          # KeYmaera X: 8/(-(-2/2)) = 8
    ("8/-2/2*2 = -4", 5),                        # KeYmaera X: 8/(-(2/2*2)) = -4 ... by luck
    ("2*8/-2^2/2 = -2", 7),                      # KeYmaera X: 16/(-(4/2)) = -8
    ("x = 1 -> x/-(1)/2 = -1/2", 14),            # -(1) is a negation in KeYmaera X too
])
def test_a_negated_divisor_before_another_division_is_refused(tmp_path, problem, col):
    e = _verify(tmp_path, problem)
    assert e.status == "error" and e.input_error, (e.status, e.message)
    assert f"t.kyx:4:{col}:" in e.message and "parentheses" in e.message, e.message


@pytest.mark.parametrize("problem", [
    "8/(-2)/2 = -2",        # (-2) is one number in KeYmaera X (negNumberLiteral)
    "8/(-(2))/2 = -2",
    "(8/-2)/2 = -2",
    "8/-(2/2) = -8",        # KeYmaera X's reading, written out
    "8/-2*2 = -8",          # KeYmaera X: (8/(-2))*2
    "8*-2/2 = -8",          # KeYmaera X: 8*(-(2/2)), the same value
    "8/-2 = -4",
    "-8/2/2 = -2",          # KeYmaera X: -((8/2)/2)
])
def test_forms_that_mean_the_same_in_both_still_read(tmp_path, problem):
    e = _verify(tmp_path, problem)
    assert e.status == "proved", (e.status, e.message)


a, b, c, d = Var("a"), Var("b"), Var("c"), Var("d")


@pytest.mark.parametrize("tree", [
    Divide(Divide(a, Neg(b)), c),
    Divide(Divide(a, Neg(Neg(b))), c),
    Times(Divide(Divide(a, Neg(b)), c), d),
    Divide(Divide(Divide(a, Neg(b)), Neg(c)), d),
    Divide(Divide(a, Neg(Number(5))), c),
])
def test_the_printer_writes_what_both_readers_read_alike(tree):
    text = pretty_term(tree)
    assert parse_term(text) == tree, text       # would be a ParseError for "a/-b/c"


def test_printed_products_always_read_back():
    # random products and quotients of signed factors: every printed text reads back as the
    # same tree (the reader refuses exactly the texts KeYmaera X reads otherwise)
    rng = random.Random(7)
    leaves = [a, b, c, Number(2), Number(-3)]

    def gen(depth):
        if depth == 0 or rng.random() < 0.3:
            t = rng.choice(leaves)
        else:
            t = rng.choice([Times, Divide])(gen(depth - 1), gen(depth - 1))
        return Neg(t) if rng.random() < 0.3 else t

    for _ in range(400):
        t = gen(4)
        text = pretty_term(t)
        try:
            back = parse_term(text)
        except ParseError as e:
            raise AssertionError(f"{text}: {e}") from None
        assert back == t, text


# ── blanks: KeYmaera X's are space, tab, newline and carriage return, nothing else ──
# HOLE (fixed): the lexer skipped every character Python's \s matches.  U+1680 OGHAM SPACE
# MARK is such a "space" whose glyph is a visible horizontal line (Unicode: "usually visible"),
# so "<U+1680>2 > 1" was proved while an editor shows a dash before the 2 ("-2 > 1", false);
# KeYmaera X refuses the character.  The others (no-break and typographic spaces, U+3000, ...)
# are refused with it: none is a blank in KeYmaera X, and none is in any archive here.
ODD_BLANKS = ["\u1680", "\u00a0", "\u2002", "\u2009", "\u200a", "\u202f", "\u205f", "\u3000",
              "\x1f", "\x0b", "\x0c", "\x85", "\u2028"]


@pytest.mark.parametrize("blank", ODD_BLANKS, ids=[f"U+{ord(c):04X}" for c in ODD_BLANKS])
def test_only_keymaera_x_blanks_separate_tokens(tmp_path, blank):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                    f"Problem\n  {blank}2 > 1\nEnd.\nEnd.\n", encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "error" and e.input_error, (e.status, e.message)
    assert f"t.kyx:4:3: the character U+{ord(blank):04X}" in e.message, e.message


def test_the_four_blanks_and_comments_still_separate_tokens(tmp_path):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\r\nProgramVariables\tReal x; End.\n'
                    "Problem /* \u3000 \u1680 in a comment */ x > 1 // \u00a0 also\n"
                    " ->\tx > 0\r\nEnd.\nEnd.\n", encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "proved", (e.status, e.message)


# ── random products, quotients and signs: read here and as KeYmaera X reads them ──
# An independent reading of KeYmaera X's term grammar (DLParser: term, summand, mulDiv,
# multiplicand, signed; written from its rules, not its code): a unary minus before a
# summand negates the whole summand, one after '*' or '/' negates the rest of the product
# as mulDiv says, '^' is right-associative and takes a signed operand.  Every random text the
# reader here accepts must have the same value in both readings, and so must every text the
# printer writes.

def _kx_tree(tokens):
    pos = [0]

    def peek():
        return tokens[pos[0]] if pos[0] < len(tokens) else None

    def take():
        pos[0] += 1
        return tokens[pos[0] - 1]

    def signed(p):
        if peek() == "-":
            take()
            return ("R", ("neg", signed(p)[1]))
        return ("L", p())

    def base():
        t = take()
        if t == "(":
            inner = term()
            assert take() == ")"
            return inner
        return ("num", Fraction(t)) if t[0].isdigit() else ("var", t)

    def multiplicand():
        parts = [base()]
        while peek() == "^":
            take()
            parts.append(signed(multiplicand)[1])
        out = parts[-1]
        for p in reversed(parts[:-1]):
            out = ("^", p, out)
        return out

    def muldiv(left, rest):
        if not rest:
            return left
        (op, (side, t)), r = rest[0], rest[1:]
        if side == "R" and t[0] == "neg":
            if op == "*":
                return ("*", left, ("neg", muldiv(t[1], r)))
            if not r:
                return ("/", left, t)
            if r[0][0] == "*":
                return muldiv(("/", left, t), r)
            return ("/", left, ("neg", muldiv(t[1], r)))
        return muldiv((op, left, t), r)

    def summand():
        left, rest = multiplicand(), []
        while peek() in ("*", "/"):
            rest.append((take(), signed(multiplicand)))
        return muldiv(left, rest)

    def term():
        left = signed(summand)[1]
        while peek() in ("+", "-"):
            op = take()
            left = (op, left, signed(summand)[1])
        return left

    out = term()
    assert pos[0] == len(tokens), tokens
    return out


def _kx_value(tree, env):
    kind = tree[0]
    if kind == "num":
        return tree[1]
    if kind == "var":
        return env[tree[1]]
    if kind == "neg":
        return -_kx_value(tree[1], env)
    a, b = _kx_value(tree[1], env), _kx_value(tree[2], env)
    if kind == "+":
        return a + b
    if kind == "-":
        return a - b
    if kind == "*":
        return a * b
    if kind == "/":
        return a / b                    # ZeroDivisionError: the sample is skipped
    assert b.denominator == 1 and b >= 0
    return a ** int(b)


def _tokens(text: str):
    from dl.parse.lexer import EOF, Lexer
    lexer, i, out = Lexer(text), 0, []
    while (t := lexer.next_token(i)).kind != EOF:
        out.append(t.value)
        i = t.end
    return out


def _random_term(rng, depth=3):
    def base(d):
        r = rng.random()
        if d > 0 and r < 0.25:
            return ["("] + term(d - 1) + [")"]
        if r < 0.35:
            return ["(", "-", rng.choice("123"), ")"]
        return [rng.choice(["x", "y", "z", "1", "2", "3"])]

    def factor(d):
        out = base(d)
        while rng.random() < 0.2:
            out += ["^", rng.choice("012")]
        return out

    def signs():
        return ["-"] * rng.choice([0, 0, 0, 1, 1, 2])

    def summand(d):
        out = signs() + factor(d)
        for _ in range(rng.choice([0, 1, 2, 3])):
            out += [rng.choice("*/")] + signs() + factor(d)
        return out

    def term(d):
        out = summand(d)
        for _ in range(rng.choice([0, 0, 1, 2])):
            out += [rng.choice("+-")] + summand(d)
        return out

    return term(depth)


def test_random_terms_mean_here_what_they_mean_in_keymaera_x():
    from dl.arith.exact import NotEvaluable, eval_term
    rng = random.Random(11)
    read = refused = 0
    for _ in range(2000):
        text = " ".join(_random_term(rng))
        try:
            ours = parse_term(text)
        except ParseError:
            refused += 1
            continue
        read += 1
        printed = pretty_term(ours)
        for env in ({"x": Fraction(3), "y": Fraction(-2), "z": Fraction(5, 7)},
                    {"x": Fraction(-1, 2), "y": Fraction(7), "z": Fraction(-3)}):
            try:
                want = _kx_value(_kx_tree(text.split()), env)
                got = eval_term(ours, env)
            except (ZeroDivisionError, NotEvaluable):
                continue
            assert got == want, f"{text}: here {ours} = {got}, KeYmaera X reads {want}"
            # what the printer writes means the same in KeYmaera X
            assert _kx_value(_kx_tree(_tokens(printed)), env) == want, (text, printed)
    assert read > 1000 and refused > 50, (read, refused)     # both kinds were exercised


# ── bidirectional controls in strings ──
# HOLE (fixed): comments refused them, strings did not.  A right-to-left override in a meta
# string shows the rest of its line reversed: 'Description "<U+202E>". Problem 2 - 1 > 0 ...'
# is read as written but shown with the Problem's characters in another order (Trojan Source).
@pytest.mark.parametrize("bidi", ["\u202e", "\u2066", "\u200f"])
def test_a_bidirectional_control_in_a_string_is_refused(tmp_path, bidi):
    path = tmp_path / "t.kyx"
    path.write_text(f'ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                    f'Description "d{bidi}". Problem 5 - 1 > 3 End.\nEnd.\n', encoding="utf-8")
    res = verify_file(path, timeout=5)
    messages = [res.error] + [e.message for e in res.entries]
    assert all(e.status == "error" for e in res.entries), messages
    assert any(f"t.kyx:3:15: a string holds the bidirectional control U+{ord(bidi):04X}" in m
               for m in messages), messages


def test_a_bidirectional_control_in_an_entry_name_is_refused(tmp_path):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a\u202e" Problem 5 - 1 > 3 End.\nEnd.\n', encoding="utf-8")
    res = verify_file(path, timeout=5)
    assert not any(e.status == "proved" for e in res.entries)
    assert "t.kyx:1:16: a string holds the bidirectional control U+202E" in \
        (res.error or " ".join(e.message for e in res.entries))


# ── random formulas: connectives, '<-', '!', quantifier scope ──
# KeYmaera X (DLParser: biimplication < backImplication < implication < disjunct < conjunct <
# baseF): '<->' is not associative, '<-' is left-associative and looser than '->', '->' '|'
# '&' are right-associative, and '!', '\forall x', '\exists x' take one base formula.  Atoms
# are x > 0, x < 1, y > 0 and true/false; a quantifier over x is decided exactly by the five
# points -1, 0, 1/2, 1, 2, which meet every sign pattern of the atoms.
POINTS = [Fraction(-1), Fraction(0), Fraction(1, 2), Fraction(1), Fraction(2)]


def _kx_formula_value(tokens, env):
    pos = [0]

    def peek():
        return tokens[pos[0]] if pos[0] < len(tokens) else None

    def take():
        pos[0] += 1
        return tokens[pos[0] - 1]

    def base():              # returns a function of the environment (so quantifiers can vary x)
        t = take()
        if t == "!":
            inner = base()
            return lambda e: not inner(e)
        if t in ("\\forall", "\\exists"):
            v, inner = take(), base()
            pick = all if t == "\\forall" else any
            return lambda e: pick(inner({**e, v: p}) for p in POINTS)
        if t == "(":
            inner = biimplication()
            assert take() == ")"
            return inner
        if t in ("true", "false"):
            return lambda e: t == "true"
        op, bound = take(), Fraction(take())
        return (lambda e: e[t] > bound) if op == ">" else (lambda e: e[t] < bound)

    def chain(sub, op, combine):          # right-associative
        parts = [sub()]
        while peek() == op:
            take()
            parts.append(sub())

        def value(e):
            out = parts[-1](e)
            for p in reversed(parts[:-1]):
                out = combine(p(e), out)
            return out
        return value

    def conjunct():
        return chain(base, "&", lambda a, b: a and b)

    def disjunct():
        return chain(conjunct, "|", lambda a, b: a or b)

    def implication():
        return chain(disjunct, "->", lambda a, b: (not a) or b)

    def back_implication():
        left = implication()
        while peek() == "<-":
            take()
            hyp, acc = implication(), left
            left = (lambda h, c: lambda e: (not h(e)) or c(e))(hyp, acc)
        return left

    def biimplication():
        left = back_implication()
        if peek() == "<->":
            take()
            right = back_implication()
            return lambda e: left(e) == right(e)
        return left

    f = biimplication()
    assert pos[0] == len(tokens), tokens
    return f(env)


def _our_formula_value(f, env):
    from dl.syntax import And, Cmp, Equiv, Exists, FalseF, Forall, Imply, Not, Or, TrueF
    from dl.arith.exact import eval_term
    match f:
        case TrueF():
            return True
        case FalseF():
            return False
        case Cmp(op, left, right):
            a, b = eval_term(left, env), eval_term(right, env)
            return {">": a > b, "<": a < b}[op]
        case Not(p):
            return not _our_formula_value(p, env)
        case And(p, q):
            return _our_formula_value(p, env) and _our_formula_value(q, env)
        case Or(p, q):
            return _our_formula_value(p, env) or _our_formula_value(q, env)
        case Imply(p, q):
            return (not _our_formula_value(p, env)) or _our_formula_value(q, env)
        case Equiv(p, q):
            return _our_formula_value(p, env) == _our_formula_value(q, env)
        case Forall(names, body) | Exists(names, body):
            pick = all if isinstance(f, Forall) else any
            (v,) = names
            return pick(_our_formula_value(body, {**env, v: p}) for p in POINTS)
    raise AssertionError(f)


def _random_formula(rng, depth=3):
    def base(d):
        r = rng.random()
        if d > 0 and r < 0.2:
            return ["("] + formula(d - 1) + [")"]
        if d > 0 and r < 0.35:
            return ["!"] + base(d - 1)
        if d > 0 and r < 0.5:
            return [rng.choice(["\\forall", "\\exists"]), rng.choice("xy")] + base(d - 1)
        if r < 0.55:
            return [rng.choice(["true", "false"])]
        return rng.choice([["x", ">", "0"], ["x", "<", "1"], ["y", ">", "0"]])

    def formula(d):
        out = base(d)
        for _ in range(rng.choice([0, 1, 2, 3])):
            out += [rng.choice(["&", "|", "->", "<-", "&", "|"])] + base(d)
        if rng.random() < 0.15:
            out += ["<->"] + base(d)
        return out

    return formula(depth)


def test_random_formulas_mean_here_what_they_mean_in_keymaera_x():
    from dl.parse.parser import parse_formula
    from dl.printer import pretty_formula
    rng = random.Random(5)
    read = 0
    for _ in range(1500):
        tokens = _random_formula(rng)
        ours = parse_formula(" ".join(tokens))
        read += 1
        printed = _tokens(pretty_formula(ours))
        for x, y in [(Fraction(-1), Fraction(1)), (Fraction(1, 2), Fraction(-1)), (Fraction(2), Fraction(2))]:
            env = {"x": x, "y": y}
            want = _kx_formula_value(tokens, env)
            assert _our_formula_value(ours, env) == want, (" ".join(tokens), str(ours), env)
            assert _kx_formula_value(printed, env) == want, (" ".join(tokens), printed)
    assert read == 1500


# ── look-alikes of the comment delimiters ──
# HOLE (fixed): "x >= 0 -> x >= 0 /* a note *<U+2215> & x > 5 /**/" was proved: U+2215 DIVISION
# SLASH is drawn like '/', so an editor shows the comment closed after "note" and the Problem
# "x >= 0 -> x >= 0 & x > 5" (false at x = 0), but the comment runs to the '*/' of "/**/".
LOOKALIKES = ["\u2215", "\u2044", "\u29f8", "\uff0f", "\u2217", "\uff0a", "\u204e", "\u30ce"]


@pytest.mark.parametrize("ch", LOOKALIKES, ids=[f"U+{ord(c):04X}" for c in LOOKALIKES])
def test_a_comment_cannot_look_closed_where_it_is_not(tmp_path, ch):
    close = f"*{ch}" if ch in "\u2215\u2044\u29f8\uff0f\u30ce" else f"{ch}/"
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem\n'
                    f"  x >= 0 -> x >= 0 /* a note {close} & x > 5 /**/\nEnd.\nEnd.\n",
                    encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "error" and e.input_error, (e.status, e.message)
    col = 30 + close.index(ch)
    assert f"t.kyx:4:{col}: a comment holds U+{ord(ch):04X}, which looks like" in e.message, \
        e.message


def test_typographic_characters_in_comments_still_read(tmp_path):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\n'
                    "Problem /* x ≥ 1 — so… › x ≥ 0 (Müller, ½) */ x >= 1 -> x >= 0 End.\nEnd.\n",
                    encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "proved", e.message


# HOLE (fixed): the same with an invisible character: "*<U+200B>/" is drawn as "*/".
INVISIBLE = ["\u200b", "\u200d", "\u2060", "\ufeff", "\u00ad", "\u034f", "\u0301"]


@pytest.mark.parametrize("ch", INVISIBLE, ids=[f"U+{ord(c):04X}" for c in INVISIBLE])
def test_an_invisible_character_cannot_fake_the_end_of_a_comment(tmp_path, ch):
    path = tmp_path / "t.kyx"
    path.write_text('ArchiveEntry "a"\nProgramVariables Real x; End.\nProblem\n'
                    f"  x >= 0 -> x >= 0 /* a note *{ch}/ & x > 5 /**/\nEnd.\nEnd.\n",
                    encoding="utf-8")
    (e,) = verify_file(path, timeout=5).entries
    assert e.status == "error" and e.input_error, (e.status, e.message)
    assert f"t.kyx:4:31: a comment holds '*' followed by U+{ord(ch):04X}" in e.message, e.message
