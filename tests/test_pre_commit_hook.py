"""The pre-commit hook (.pre-commit-hooks.yaml) as pre-commit runs it: it is triggered when a
staged path matches `files` and not `exclude` (``re.search``, as pre-commit does), and then runs
its `entry` in the repository with no file names.  A commit that breaks only a proof script
must fail; models/open/ is not part of the gate."""
import contextlib
import io
import os
import re
import shlex
import subprocess
from pathlib import Path

import pytest

import dl.cli as cli

yaml = pytest.importorskip("yaml")

ROOT = Path(__file__).resolve().parent.parent
TRUE = 'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
FALSE = 'ArchiveEntry "f"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'
PROOF = "def prove(s):\n    s.qe(s.goals()[0])\n"
BROKEN_PROOF = "def prove(s):\n    raise __import__('dl.tactics.core').tactics.core.TacticFailed('no')\n"


@pytest.fixture(scope="module")
def hook() -> dict:
    (h,) = yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))
    assert h["id"] == "dl-verify" and h["language"] == "python"
    return h


@pytest.fixture
def repo(tmp_path):
    def git(*args):
        return subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", *args],
                              cwd=tmp_path, check=True, capture_output=True).stdout
    (tmp_path / "models" / "open").mkdir(parents=True)
    (tmp_path / "proofs").mkdir()
    (tmp_path / "models" / "m.kyx").write_text(TRUE)
    (tmp_path / "proofs" / "m.py").write_text(PROOF)
    git("init", "-q")
    git("add", "-A")
    git("commit", "-qm", "init")
    return tmp_path, git


def _commit_attempt(hook, repo) -> int | None:
    """What `git commit` with the hook installed does: None if the hook is skipped, else the
    entry's exit code (a failing hook stops the commit)."""
    path, git = repo
    staged = [os.fsdecode(p) for p in git("diff", "--cached", "--name-only", "-z").split(b"\0")
              if p]
    chosen = [p for p in staged if re.search(hook["files"], p)
              and not re.search(hook.get("exclude", "^$"), p)]
    if not chosen:
        return None
    argv = shlex.split(hook["entry"]) + (chosen if hook.get("pass_filenames", True) else [])
    assert argv[0] == "dl"                   # the package's console script
    here = os.getcwd()
    os.chdir(path)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return cli.main(argv[1:])
    finally:
        os.chdir(here)


def test_a_commit_that_breaks_only_a_proof_script_fails(hook, repo):
    path, git = repo
    (path / "proofs" / "m.py").write_text(BROKEN_PROOF)
    git("add", "-A")
    assert _commit_attempt(hook, repo) == 1


def test_a_commit_that_breaks_a_model_fails(hook, repo):
    path, git = repo
    (path / "models" / "m.kyx").write_text(FALSE)
    git("add", "-A")
    assert _commit_attempt(hook, repo) == 1


def test_a_good_commit_passes(hook, repo):
    path, git = repo
    (path / "models" / "n.kyx").write_text(TRUE)
    git("add", "-A")
    assert _commit_attempt(hook, repo) == 0


def test_models_open_is_skipped(hook, repo):
    path, git = repo
    (path / "models" / "open" / "unsafe.kyx").write_text(FALSE)
    git("add", "-A")
    assert _commit_attempt(hook, repo) is None          # not even run
    hook = {**hook, "exclude": "^$"}                     # and if it runs, open/ is left out
    assert _commit_attempt(hook, repo) == 0


def test_a_commit_of_other_files_does_not_run_the_hook(hook, repo):
    path, git = repo
    (path / "README.md").write_text("notes\n")
    git("add", "-A")
    assert _commit_attempt(hook, repo) is None
