"""`dl verify --changed REV` is never less strict than `--all`: when `--all` passes on REV's
tree, `--changed REV` fails whenever `--all` on the working tree fails (dl.pipeline.changes).

The issue's six reproducers (#21) are each a test below; then the differential test: seeded
random histories of a small project in a temporary git repository, where every step compares
`--changed` with `--all` on the same tree.
"""
import contextlib
import io
import os
import random
import shutil
import subprocess
from pathlib import Path

import pytest

import dl.cli as cli
from dl.pipeline import changes
from dl.pipeline.locate import script_dependencies, scripts_affected

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")

TRUE = 'ArchiveEntry "t"\nProgramVariables Real x; End.\nProblem x > 1 -> x > 0 End.\nEnd.\n'
FALSE = 'ArchiveEntry "f"\nProgramVariables Real x; End.\nProblem x > 0 -> x > 1 End.\nEnd.\n'
# true, but `auto` does not find the invariant (y >= 0): only its proof script proves it
HINT = ('ArchiveEntry "h"\nProgramVariables Real x; Real y; End.\n'
        'Problem x = 0 & y = 0 -> [{x := x + y; y := y + 1;}*] x >= 0 End.\nEnd.\n')

HINT_PROOF = '''
def _prove_hint(s):
    from dl.tactics import auto
    from dl.tactics.script import close_by_arithmetic, flatten, loop_invariant
    g = flatten(s, s.goals()[0])
    init, step, post = loop_invariant(s, g, "x >= 0 & y >= 0")
    close_by_arithmetic(s, init)
    close_by_arithmetic(s, post)
    (g,) = s.apply(flatten(s, step), "composeb", 1)
    for _ in range(2):
        (g,) = auto.assign(s, g, 1, s.sequent(g).at(1))
    close_by_arithmetic(s, g)


def prove(s):
    if not H.OK:
        return                        # leaves the goal open
    if "y" in str(s.sequent(s.goals()[0])):
        _prove_hint(s)
    else:
        s.qe(s.goals()[0])
'''

# every way of loading a helper script the issue names; {h} is the helper's name
LOADS = {
    "constant": "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
                "H = load_proof_module(Path(__file__).with_name('{h}.py'))\n",
    "fstring": "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
               "HELPER = '{h}'\nH = load_proof_module(Path(__file__).with_name(f'{{HELPER}}.py'))\n",
    "alias": "from pathlib import Path\nfrom dl.verify import load_proof_module as fetch\n"
             "get = fetch\nH = get(Path(__file__).parent / ('{h}' + '.py'))\n",
    "importlib": "import importlib.util\nfrom pathlib import Path\n"
                 "_spec = importlib.util.spec_from_file_location('h', Path(__file__).with_name('{h}.py'))\n"
                 "H = importlib.util.module_from_spec(_spec)\n_spec.loader.exec_module(H)\n",
    "runpy": "import runpy, types\nfrom pathlib import Path\n"
             "H = types.SimpleNamespace(**runpy.run_path(str(Path(__file__).with_name('{h}.py'))))\n",
    "sibling": "import sys\nfrom pathlib import Path\nsys.path.insert(0, str(Path(__file__).parent))\n"
               "import {h} as H\n",
    "data": "import json, types\nfrom pathlib import Path\n"
            "H = types.SimpleNamespace(OK=json.loads(Path(__file__).with_name('{h}.json')"
            ".read_text())['ok'])\n",
}


def script(load: str, helper: str) -> str:
    return LOADS[load].format(h=helper) + HINT_PROOF


class Project:
    """A project (models/, proofs/) in a subfolder of a git repository, and dl run in it."""

    def __init__(self, tmp_path: Path):
        self.top = tmp_path / "repo"
        self.root = self.top / "project"
        (self.root / "models").mkdir(parents=True)
        (self.root / "proofs").mkdir()
        self.cache = tmp_path / "cache"       # answers and read records of this test only
        self.git("init", "-q")

    def git(self, *args) -> str:
        out = subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", *args],
                             cwd=self.top, check=True, capture_output=True)
        return out.stdout.decode()

    def write(self, rel: str, text: str) -> None:
        path = self.root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")

    def commit(self, message: str = "step") -> str:
        self.git("add", "-A")
        self.git("commit", "-qm", message, "--allow-empty")
        return self.git("rev-parse", "HEAD").strip()

    def dl(self, *args: str) -> tuple[int, str]:
        out, err = io.StringIO(), io.StringIO()
        here = os.getcwd()
        os.chdir(self.root)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = cli.main(["verify", *args, "-q", "--cache", str(self.cache)])
        finally:
            os.chdir(here)
        return code, out.getvalue() + err.getvalue()

    def changed(self, rev: str = "HEAD") -> list[str]:
        here = os.getcwd()
        os.chdir(self.root)
        try:
            targets, _, _ = changes.changed_targets(rev, self.root, str(self.cache))
        finally:
            os.chdir(here)
        return sorted(Path(t).stem for t in targets)


@pytest.fixture
def project(tmp_path):
    return Project(tmp_path)


def _green(project: Project) -> str:
    """Commit, prove everything (which also records what the scripts read), return HEAD."""
    rev = project.commit()
    code, out = project.dl("--all")
    assert code == 0, out
    return rev


# ───────────────────────── the reproducers ─────────────────────────

def test_a_changed_model_with_a_non_ascii_name_is_verified(project):
    # git quotes such a name ("models/\303\251.kyx") unless asked for -z
    project.write("models/é.kyx", TRUE)
    project.write("models/plain.kyx", TRUE)
    rev = _green(project)
    project.write("models/é.kyx", FALSE)
    assert project.changed(rev) == ["é"]
    code, out = project.dl("--changed", rev)
    assert code == 1 and "é.kyx" in out


def test_a_new_untracked_model_with_a_non_ascii_name_is_verified(project):
    project.write("models/plain.kyx", TRUE)
    rev = _green(project)
    project.write("models/模型 b.kyx", FALSE)
    assert project.changed(rev) == ["模型 b"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_deleted_proof_script_verifies_its_model(project):
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("constant", "helper"))
    rev = _green(project)
    (project.root / "proofs" / "hint.py").unlink()       # auto cannot prove it alone
    assert project.changed(rev) == ["hint"]
    assert project.dl("--all")[0] == 1
    assert project.dl("--changed", rev)[0] == 1


def test_a_renamed_proof_script_verifies_both_models(project):
    project.write("models/hint.kyx", HINT)
    project.write("models/other.kyx", TRUE)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("constant", "helper"))
    rev = _green(project)
    project.git("mv", "project/proofs/hint.py", "project/proofs/other.py")
    project.commit("rename")                # a committed rename, seen by -M as one record
    assert project.changed(rev) == ["hint", "other"]
    assert project.dl("--changed", rev)[0] == 1


@pytest.mark.parametrize("load", sorted(LOADS))
def test_a_helper_loaded_in_any_way_is_followed(project, load):
    # the computed name (f"{HELPER}.py") and the alias of load_proof_module are two of the
    # issue's reproducers; importlib, runpy, a sibling import and a data file the others
    project.write("models/hint.kyx", HINT)
    project.write("models/other.kyx", TRUE)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/helper.json", '{"ok": true}\n')
    project.write("proofs/hint.py", script(load, "helper"))
    rev = _green(project)
    assert project.changed(rev) == []                   # the records say what was read
    project.write("proofs/unrelated.txt", "not read by anyone\n")
    project.commit()
    expected = ["hint"] if load == "sibling" else []    # a sibling import lists proofs/
    assert project.changed(rev) == expected
    if load == "data":
        project.write("proofs/helper.json", '{"ok": false}\n')
    else:
        project.write("proofs/helper.py", "OK = False\n")
    assert project.changed(rev) == ["hint"]
    assert project.dl("--all")[0] == 1
    code, out = project.dl("--changed", rev)
    assert code == 1, out
    assert "helper" in out                               # the reason names the file


def test_a_users_own_cli_py_or_setup_py_is_not_dls(project):
    # the old rule re-verified everything when any project had a cli.py or setup.py change
    project.write("models/a.kyx", TRUE)
    project.write("cli.py", "print('mine')\n")
    rev = _green(project)
    for name in ("cli.py", "setup.py", "pyproject.toml", "dl/kernel.py"):
        project.write(name, "changed = True\n")
    assert project.changed(rev) == []


def test_a_change_of_dl_itself_verifies_everything(project, monkeypatch):
    # when the project is dl's own checkout, its package and pins are the toolkit
    project.write("models/a.kyx", TRUE)
    project.write("models/b.kyx", TRUE)
    project.write("dl/kernel.py", "#\n")
    rev = _green(project)
    monkeypatch.setattr(changes, "PACKAGE_DIR", project.root / "dl")
    project.write("pyproject.toml", "z3-solver==0\n")
    assert project.changed(rev) == ["a", "b"]
    project.commit()
    project.write("dl/kernel.py", "# changed\n")
    assert project.changed("HEAD") == ["a", "b"]


# ───────────────────────── what the records promise ─────────────────────────

def test_without_a_record_a_model_with_a_script_is_verified(project):
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("alias", "helper"))
    rev = _green(project)
    shutil.rmtree(project.cache / "reads")              # a fresh CI runner, say
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 0          # ... and that run records again
    assert project.changed(rev) == []


def test_a_forged_or_edited_record_is_not_believed(project):
    import json
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("fstring", "helper"))
    rev = _green(project)
    (record,) = (project.cache / "reads").glob("*.json")
    body = json.loads(record.read_text())
    body["files"].pop("proofs/helper.py")                 # "the script reads no helper"
    record.write_text(json.dumps(body))
    project.write("proofs/helper.py", "OK = False\n")
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1


def test_a_read_file_that_git_ignores_verifies_its_model(project):
    project.write(".gitignore", "*.json\n")
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.json", '{"ok": true}\n')
    project.write("proofs/hint.py", script("data", "helper"))
    rev = _green(project)
    # no revision holds proofs/helper.json: dl cannot tell whether it changed
    assert project.changed(rev) == ["hint"]


def test_a_transitive_helper_is_recorded(project):
    project.write("models/hint.kyx", HINT)
    project.write("proofs/base.py", "OK = True\n")
    project.write("proofs/middle.py", "from pathlib import Path\nfrom dl.verify import "
                  "load_proof_module as L\nOK = L(Path(__file__).with_name('base' + '.py')).OK\n")
    project.write("proofs/hint.py", script("sibling", "middle"))
    rev = _green(project)
    project.write("proofs/base.py", "OK = False\n")
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1


def test_models_open_is_not_part_of_the_gate(project):
    project.write("models/a.kyx", TRUE)
    rev = _green(project)
    project.write("models/open/z.kyx", FALSE)
    assert project.changed(rev) == []


def test_an_unknown_revision_is_an_error(project):
    project.write("models/a.kyx", TRUE)
    project.commit()
    with pytest.raises(ValueError, match="git"):
        changes.changed_targets("no-such-rev", project.root, str(project.cache))
    assert project.dl("--changed", "no-such-rev")[0] == 2


# ───────────────────────── the static reading (a first guess only) ─────────────────────────

def test_the_repositorys_scripts_that_load_others():
    proofs = ROOT / "proofs"
    assert script_dependencies(proofs / "intermediate_two_triggers.py") == \
        {proofs / "intermediate.py"}
    assert script_dependencies(proofs / "intermediate_turn_bound_strong.py") == \
        {proofs / "intermediate_turn_bound.py"}
    affected = {p.stem for p in scripts_affected({proofs / "intermediate.py"}, proofs)}
    assert affected == {"intermediate", "intermediate_two_triggers"}


def test_the_static_reading_follows_constants_and_proofs_imports(tmp_path):
    scripts = {
        "a": "from proofs import common\nX = 1\n",
        "b": "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
             "_a = load_proof_module(Path(__file__).with_name('a.py'))\n",
        "c": "from dl.verify import load_proof_module\nimport pathlib\n"
             "_b = load_proof_module(pathlib.Path(__file__).parent / 'b.py')\n",
        "d": "from proofs.a import X\n",
        "e": "import dl.verify as v\nimport sys\n_m = v.load_proof_module(sys.argv[0])\n",
        "f": "Y = 2\n",
        "g": "def (:\n",
        "common": "Z = 3\n",
    }
    for name, text in scripts.items():
        (tmp_path / f"{name}.py").write_text(text)
    assert script_dependencies(tmp_path / "g.py") == set()          # does not parse
    affected = {p.stem for p in scripts_affected({tmp_path / "common.py"}, tmp_path)}
    assert affected == {"a", "b", "c", "d", "e", "common"}          # e: not readable: all


# ───────────────────────── the differential test ─────────────────────────

NAMES = ["a", "é", "模型 c", "d-e", "b_2"]
HELPERS = ["h1", "h2"]


def _random_step(rng: random.Random, project: Project, state: dict) -> str:
    """One random edit of the project; returns what it did (for the failure message)."""
    root = project.root
    models = sorted(p.stem for p in (root / "models").glob("*.kyx"))
    scripts = sorted(p.stem for p in (root / "proofs").glob("*.py") if p.stem not in HELPERS)
    kind = rng.choice(["helper", "helper", "model", "script", "script-delete", "script-rename",
                       "model-rename", "model-new", "model-delete", "user-files", "chain",
                       "data"])
    if kind == "helper":
        h = rng.choice(HELPERS)
        project.write(f"proofs/{h}.py", f"OK = {rng.random() < 0.6}\n")
        return f"helper {h}"
    if kind == "data":
        project.write("proofs/h1.json", f'{{"ok": {str(rng.random() < 0.6).lower()}}}\n')
        return "data h1.json"
    if kind == "chain":                      # h2 takes its answer from h1
        project.write("proofs/h2.py", "from pathlib import Path\nfrom dl.verify import "
                      "load_proof_module as L\nOK = L(Path(__file__).with_name('h1.py')).OK\n")
        return "h2 loads h1"
    if kind == "model" and models:
        m = rng.choice(models)
        project.write(f"models/{m}.kyx", rng.choice([TRUE, FALSE, HINT]))
        return f"model {m}"
    if kind == "script" and models:
        m = rng.choice(models)
        project.write(f"proofs/{m}.py", script(rng.choice(sorted(LOADS)), rng.choice(HELPERS)))
        return f"script {m}"
    if kind == "script-delete" and scripts:
        s = rng.choice(scripts)
        (root / "proofs" / f"{s}.py").unlink()
        return f"delete script {s}"
    if kind == "script-rename" and scripts:
        s, t = rng.choice(scripts), rng.choice(NAMES)
        if s != t:
            (root / "proofs" / f"{s}.py").replace(root / "proofs" / f"{t}.py")
        return f"rename script {s} -> {t}"
    if kind == "model-rename" and models:
        m, t = rng.choice(models), rng.choice(NAMES)
        if m != t:
            (root / "models" / f"{m}.kyx").replace(root / "models" / f"{t}.kyx")
        return f"rename model {m} -> {t}"
    if kind == "model-new":
        m = rng.choice(NAMES)
        project.write(f"models/{m}.kyx", rng.choice([TRUE, FALSE, HINT]))
        return f"new model {m}"
    if kind == "model-delete" and len(models) > 1:
        m = rng.choice(models)
        (root / "models" / f"{m}.kyx").unlink()
        return f"delete model {m}"
    project.write(rng.choice(["cli.py", "setup.py"]), f"# {rng.random()}\n")
    return "the user's own cli.py/setup.py"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_changed_fails_whenever_all_fails(project, seed):
    """From a green revision, random edits; after each, `--changed GREEN` must fail whenever
    `--all` fails on the same tree.  Sometimes the edits are committed (a green commit becomes
    the new base), sometimes the records are wiped (a fresh CI runner)."""
    rng = random.Random(seed)
    project.write("models/a.kyx", HINT)
    project.write("models/é.kyx", TRUE)
    project.write("proofs/h1.py", "OK = True\n")
    project.write("proofs/h2.py", "OK = True\n")
    project.write("proofs/h1.json", '{"ok": true}\n')
    project.write("proofs/a.py", script("alias", "h1"))       # invisible to the static reading
    project.write("models/d-e.kyx", HINT)
    project.write("proofs/d-e.py", script("data", "h1"))
    green = _green(project)
    history: list[str] = []
    caught = skipped = 0
    for step in range(16):
        history.append(_random_step(rng, project, {}))
        if rng.random() < 0.1:
            shutil.rmtree(project.cache / "reads", ignore_errors=True)
            history.append("(records wiped)")
        selected = project.changed(green)
        changed_code, changed_out = project.dl("--changed", green)
        all_code, all_out = project.dl("--all", *(["--jobs", "2"] if rng.random() < 0.2
                                                   else []))
        if all_code != 0:
            assert changed_code != 0, (f"seed {seed}, step {step}: --all fails, --changed "
                                       f"{green[:8]} passes after {history}\n{all_out}\n"
                                       f"{changed_out}")
            caught += 1
        n_models = len(list((project.root / "models").glob("*.kyx")))
        skipped += len(selected) < n_models
        if rng.random() < 0.4:
            rev = project.commit()
            history.append("(commit)")
            if all_code == 0:
                green = rev
    # the test is not vacuous: --changed both skipped models and caught failures
    assert caught and skipped, (caught, skipped, history)


def test_a_shallow_clone_says_to_fetch_the_history(project, tmp_path):
    project.write("models/a.kyx", TRUE)
    project.commit()
    project.write("models/b.kyx", TRUE)
    project.commit()
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--depth", "1", f"file://{project.top}", str(clone)],
                   check=True, capture_output=True)
    with pytest.raises(ValueError, match="fetch-depth: 0"):
        changes.changed_targets("HEAD~1", clone / "project", str(project.cache))


def test_a_project_reached_through_a_symbolic_link_still_skips_what_did_not_change(
        project, tmp_path):
    # git names files by their real paths; the records must too, or nothing is ever skipped
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("alias", "helper"))
    rev = project.commit()
    link = tmp_path / "link"
    link.symlink_to(project.top)
    # the model named through the link: the script's __file__, and what it opens, are too
    assert project.dl(str(link / "project" / "models" / "hint.kyx"))[0] == 0
    assert project.changed(rev) == []
    project.write("proofs/helper.py", "OK = False\n")
    assert project.changed(rev) == ["hint"]


def test_a_project_inside_an_ignored_folder_is_still_recorded(project):
    # the installed environment is left out of the records, but never a folder that holds
    # the project (a project under sys.prefix, or --cache pointing at the project itself)
    from dl.pipeline.reads import ReadRecorder
    rec = ReadRecorder([str(project.top), str(project.root / ".cache")], str(project.root))
    rec.opened(str(project.root / "proofs" / "helper.py"), "r", 0)
    rec.opened(str(project.root / ".cache" / "x.json"), "r", 0)
    rec.opened(str(project.root / "proofs" / "out.txt"), "w", 0)       # written, not read
    assert rec.files == {str(project.root / "proofs" / "helper.py")}


def test_a_script_that_starts_a_process_is_always_verified(project):
    # another program can read anything: no record, so --changed verifies the model
    project.write("models/hint.kyx", HINT)
    project.write("proofs/helper.py", "OK = True\n")
    project.write("proofs/hint.py", script("constant", "helper").replace(
        "def prove(s):", "import subprocess, sys\n"
        "subprocess.run([sys.executable, '-c', 'pass'], check=True)\n\n\ndef prove(s):", 1))
    rev = _green(project)
    assert project.changed(rev) == ["hint"]


@pytest.mark.parametrize("name", ['tab\there', 'quote"d', "new\nline", "back\\slash"])
def test_a_model_whose_name_git_would_quote_is_verified(project, name):
    project.write("models/plain.kyx", TRUE)
    project.write(f"models/{name}.kyx", TRUE)
    rev = _green(project)
    project.write(f"models/{name}.kyx", FALSE)
    assert project.changed(rev) == [name]
    project.git("mv", f"project/models/{name}.kyx", f"project/models/{name}2.kyx")
    assert project.changed(rev) == [f"{name}2"]


def test_a_module_that_appears_where_an_import_failed_is_seen(project, monkeypatch):
    # with `python -m dl` the project's top folder is on the module search path; a script
    # that falls back when an import fails reads that folder's listing
    monkeypatch.syspath_prepend(str(project.root))
    project.write("models/hint.kyx", HINT)
    project.write("proofs/hint.py", "import types\ntry:\n    import optional_helper as H\n"
                  "except ImportError:\n    H = types.SimpleNamespace(OK=True)\n" + HINT_PROOF)
    rev = _green(project)
    assert project.changed(rev) == []
    project.write("optional_helper.py", "OK = False\n")        # untracked, new
    assert project.changed(rev) == ["hint"]
    assert project.dl("--changed", rev)[0] == 1
