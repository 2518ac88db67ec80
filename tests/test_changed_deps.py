"""`dl verify --changed` follows proof-script dependencies: a model is re-verified when its
own script, or any script it loads (transitively), changed."""
import subprocess
from pathlib import Path

import pytest

from dl import gate
from dl.pipeline.locate import script_dependencies, scripts_affected

ROOT = Path(__file__).resolve().parent.parent


def test_the_repositorys_scripts_that_load_others():
    proofs = ROOT / "proofs"
    assert script_dependencies(proofs / "intermediate_two_triggers.py") == \
        {proofs / "intermediate.py"}
    assert script_dependencies(proofs / "intermediate_turn_bound_strong.py") == \
        {proofs / "intermediate_turn_bound.py"}
    affected = {p.stem for p in scripts_affected({proofs / "intermediate.py"}, proofs)}
    assert affected == {"intermediate", "intermediate_two_triggers"}


SCRIPTS = {
    "a": "X = 1\n",
    "b": "from pathlib import Path\nfrom dl.verify import load_proof_module\n"
         "_a = load_proof_module(Path(__file__).with_name('a.py'))\n",
    "c": "from dl.verify import load_proof_module\nimport pathlib\n"
         "_b = load_proof_module(pathlib.Path(__file__).parent / 'b.py')\n",
    "d": "from proofs.a import X\n",
    "e": "import dl.verify as v\nimport sys\n"
         "_m = v.load_proof_module(sys.argv[0])\n",      # not readable statically: all
    "f": "Y = 2\n",
    "x": "from dl.verify import load_proof_module\n_y = load_proof_module('proofs/y.py')\n",
    "y": "from dl.verify import load_proof_module\n_x = load_proof_module('proofs/x.py')\n",
}


@pytest.fixture
def repo(tmp_path):
    """A git repository with a project in a subfolder: models a..f, x, y and a helper
    script `common.py` without a model, loaded by `a`."""
    top = tmp_path / "repo"
    root = top / "project"
    (root / "models").mkdir(parents=True)
    (root / "proofs").mkdir()
    for name, text in SCRIPTS.items():
        (root / "models" / f"{name}.kyx").write_text(f"model {name}")
        (root / "proofs" / f"{name}.py").write_text(text)
    (root / "proofs" / "common.py").write_text("Z = 3\n")
    (root / "proofs" / "a.py").write_text("from proofs import common\nX = 1\n")

    def git(*args):
        subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", *args], cwd=top,
                       check=True, capture_output=True)
    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "init")
    return root


def _touch(path: Path):
    path.write_text(path.read_text() + "# changed\n")


def test_nothing_changed(repo):
    assert gate.changed_targets("HEAD", repo)[0] == []


@pytest.mark.parametrize("changed, expected", [
    ("a", ["a", "b", "c", "d", "e"]),        # direct, transitive (c via b), import, unknown load
    ("b", ["b", "c", "e"]),
    ("f", ["e", "f"]),                       # e's load is not readable: it depends on all
    ("x", ["e", "x", "y"]),                  # a cycle terminates
    ("common", ["a", "b", "c", "d", "e"]),   # a helper script without a model of its own
])
def test_a_changed_script_reverifies_every_model_that_loads_it(repo, changed, expected):
    _touch(repo / "proofs" / f"{changed}.py")
    assert gate.changed_targets("HEAD", repo)[0] == expected


def test_a_changed_model_is_reverified_alone(repo):
    _touch(repo / "models" / "a.kyx")
    assert gate.changed_targets("HEAD", repo)[0] == ["a"]


def test_models_open_is_not_part_of_the_gate(repo):
    (repo / "models" / "open").mkdir()
    (repo / "models" / "open" / "z.kyx").write_text("z")
    assert gate.changed_targets("HEAD", repo)[0] == []


def test_a_script_that_does_not_parse_is_its_own_model_only(repo):
    (repo / "proofs" / "f.py").write_text("def (:\n")
    assert script_dependencies(repo / "proofs" / "f.py") == set()
    assert gate.changed_targets("HEAD", repo)[0] == ["e", "f"]


@pytest.mark.parametrize("name", ["cli.py", "pyproject.toml", "setup.py", "dl/kernel.py"])
def test_a_change_of_the_toolkit_or_its_dependency_pins_reverifies_every_model(repo, name):
    # the pins decide the z3 version, and with it what z3 proves within its budget
    (repo / name).parent.mkdir(parents=True, exist_ok=True)
    (repo / name).write_text("changed\n")
    targets, why = gate.changed_targets("HEAD", repo)
    assert targets == sorted(SCRIPTS) and "toolkit" in why
