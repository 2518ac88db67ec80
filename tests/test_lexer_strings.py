"""The lexer's string token: KeYmaera X's strings (``\\"`` an escaped quote, any other backslash
itself), matched in time linear in the text.  A pattern with two nested repetitions over the
same characters backtracked exponentially on an unterminated string, so one mutated archive
hung the reader (and the reader fuzz test) for good."""
import random
import re
import subprocess
import sys
from pathlib import Path

from dl.parse.lexer import _STRING

ROOT = Path(__file__).resolve().parent.parent

# the definition, one character per repetition: slow on long strings, but obviously right
DEFINITION = re.compile(r'"((?:[^"\\]|\\"|\\(?!"))*)"')


def test_the_string_pattern_matches_what_the_definition_matches():
    rng = random.Random(7)
    for _ in range(5000):
        text = "".join(rng.choice('ab\\"\n') for _ in range(rng.randint(0, 14)))
        want, got = DEFINITION.match(text), _STRING.match(text)
        assert (want and want.group(0), want and want.group(1)) == \
            (got and got.group(0), got and got.group(1)), repr(text)


def test_an_unterminated_string_is_an_error_at_once():
    """40 plain characters after a quote took the nested pattern 2^40 steps.  The child
    process's time limit is a hang guard only (the linear pattern needs milliseconds)."""
    code = ("from dl.parse import ParseError, parse_archive\n"
            "for text in ['ArchiveEntry \"' + 'a' * 200000 + '\\nProblem true End.\\nEnd.',\n"
            "             'ArchiveEntry \"' + 'a\\\\\\\\' * 50000]:\n"
            "    try:\n"
            "        parse_archive(text)\n"
            "    except ParseError as exc:\n"
            "        assert 'unterminated string' in str(exc), exc\n"
            "print('done')\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "done", out.stdout + out.stderr
