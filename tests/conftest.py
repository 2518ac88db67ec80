import contextlib
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Compile the toolkit's sources to bytecode once, before any worker starts.

    Where ``PYTHONDONTWRITEBYTECODE`` is set (this CI machine sets it) and a fresh clone has
    no ``__pycache__``, every xdist worker and every ``dl`` subprocess a test runs would
    compile all of ``dl`` from source again: about 0.12 s of CPU each (measured on the trivial
    ``dl verify``).  The variable only stops Python from *writing* bytecode; it still reads
    it.  Nothing is compiled differently: these are the same files, and a stale ``.pyc`` is
    never used (Python checks each against its source's time stamp and size)."""
    if hasattr(session.config, "workerinput"):
        return                                   # the controller compiled them already
    import compileall
    for folder in ("dl", "proofs"):
        compileall.compile_dir(str(ROOT / folder), quiet=2)
    compileall.compile_file(str(ROOT / "cli.py"), quiet=2)


@pytest.fixture(autouse=True, scope="session")
def _private_user_cache(tmp_path_factory):
    """The proof cache's key and answers live in the user's cache folder: give the test run a
    folder of its own (subprocesses inherit it), never the real ~/.cache."""
    saved = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield
    if saved is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = saved


def validate_report(doc: dict) -> dict:
    """Check a ``--json`` report against the shipped JSON Schema; returns it.  Every test that
    reads a report should pass it through here (in-process reports are also checked by the
    autouse fixture below)."""
    import jsonschema
    from dl.report.text import report_schema
    jsonschema.Draft202012Validator(report_schema(),
                                    format_checker=jsonschema.FormatChecker()).validate(doc)
    return doc


@pytest.fixture
def report_validator():
    return validate_report


@pytest.fixture(autouse=True)
def _every_report_is_valid(monkeypatch):
    """Every JSON report produced in-process during the tests is validated as it is made."""
    from dl.report import text
    made = text.to_json_doc

    def checked(*args, **kw):
        return validate_report(made(*args, **kw))
    monkeypatch.setattr(text, "to_json_doc", checked)


# ── one proof per model per test process ──
#
# Several test files read the verdict of the same expensive proof (the complete 2D models take
# half a minute each): the pinned statuses (test_statuses.py) and the model's own test file.
# ``verified`` runs ``verify_file`` once per process for each (file, proof script, timeout,
# entries) and hands every caller its own copy of the result's mutable records (the file
# result, its entry results and their obligation records), so one test cannot change what
# another reads; the proof objects inside (sessions, Provables) are shared, and only read.
# Under xdist, the tests that share a proof must run in one worker: give them the same
# ``pytest.mark.xdist_group`` (the suite runs with ``--dist loadgroup``, see pyproject.toml).

_VERIFIED: dict = {}


def verified(path, proof=None, *, timeout=None, entry_names=None):
    """``verify_file(path, entry_names, load_proof_module(proof), timeout=timeout)``, computed
    once per test process; a fresh copy of its records for every call."""
    from dl.arith.z3bridge import DEFAULT_TIMEOUT
    from dl.verify import load_proof_module, verify_file
    timeout = DEFAULT_TIMEOUT if timeout is None else float(timeout)
    key = (str(Path(path).resolve()), str(Path(proof).resolve()) if proof else None, timeout,
           tuple(entry_names) if entry_names is not None else None)
    if key not in _VERIFIED:
        module = load_proof_module(proof) if proof else None
        _VERIFIED[key] = verify_file(path, entry_names, module, timeout=timeout)
    return _copy_result(_VERIFIED[key])


def _copy_result(result):
    import dataclasses
    return dataclasses.replace(result, entries=[
        dataclasses.replace(e, obligations=[
            dataclasses.replace(o, counterexample=dict(o.counterexample)) for o in e.obligations])
        for e in result.entries])


# The tests that draw with matplotlib (in this process): one xdist worker imports it (about
# 0.7 s of CPU), not both.
DRAWS_PLOTS = pytest.mark.xdist_group("matplotlib")


def shares_proof(path) -> pytest.MarkDecorator:
    """The xdist group of the tests that read ``verified(path, ...)``: one worker runs them."""
    try:
        name = Path(path).resolve().relative_to(ROOT).as_posix()
    except ValueError:
        name = str(path)
    return pytest.mark.xdist_group("proof:" + name)


# ── one z3 answer per question per test process, for the proof campaigns ──
#
# A mutant differs from its model in one place, so most of its arithmetic obligations are the
# model's own, word for word; the model itself is proved again by several files (its pinned
# status, its own tests, the reports that show it).  z3 with a fresh solver and a resource limit
# (z3bridge.budget) answers the same question the same way, so asking it again only costs time.
# ``shared_answers`` remembers, for the rest of the test process, every *valid* or *invalid*
# answer (with its exactly checked counterexample), keyed by the formula itself and its budget —
# never an ``unknown``, which a wall-clock cap may have caused (the proof cache's rule too).  The
# kernel still runs every rule, builds every obligation and closes a goal only on ``valid``; only
# the repeated z3 call is saved.  It stands aside while a proof cache or an SMT dump is
# configured (those tests watch z3 being asked), and files that count questions
# (``z3bridge.settings.asked``) or time the oracle do not use it.  Opt in per module:
#     pytestmark = pytest.mark.usefixtures("shared_answers")

_ANSWERS: dict = {}


@contextlib.contextmanager
def sharing_answers():
    """While inside: z3's valid and invalid answers are remembered and given again (see above)."""
    import dataclasses
    from dl.arith import z3bridge
    ask = z3bridge.decide

    def decide(formula, timeout=z3bridge.DEFAULT_TIMEOUT, rlimit=None):
        if z3bridge.settings.cache is not None or z3bridge.settings.dump_dir is not None:
            return ask(formula, timeout, rlimit)
        # the resource limit decides the answer; the timeout only sets a wall-clock cap, which
        # can only turn an answer into "unknown" (never kept)
        key = (formula, z3bridge.budget(timeout)[0] if rlimit is None else rlimit)
        answer = _ANSWERS.get(key)
        if answer is None:
            answer = ask(formula, timeout, rlimit)
            if answer.status not in ("valid", "invalid"):
                return answer
            _ANSWERS[key] = answer
        return dataclasses.replace(answer, counterexample=dict(answer.counterexample))

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(z3bridge, "decide", decide)
        yield


@pytest.fixture(scope="module")
def shared_answers():
    with sharing_answers():
        yield
