"""Where a model name is looked up: the current project's models/ and proofs/ first (the
nearest folder from the working directory up that has models/), then the bundled models."""
import subprocess
import sys
from pathlib import Path

import dl.cli as cli
from dl.pipeline.locate import all_models, bundled_place, looked_for, project_root, resolve_target

ROOT = Path(__file__).resolve().parent.parent

MINE = """ArchiveEntry "mine"
ProgramVariables Real x; End.
Problem x >= 0 -> [{x' = 2}]x >= 0 End.
End.
"""

# a proof script that leaves a trace, so the test sees that *this* script ran
SCRIPT = """from pathlib import Path
from dl.tactics.auto import auto

def prove(session):
    Path("{marker}").write_text("ran")
    auto(session)
"""


def _project(tmp_path, with_proof=True):
    root = tmp_path / "proj"
    (root / "models").mkdir(parents=True)
    (root / "proofs").mkdir()
    (root / "sub" / "deeper").mkdir(parents=True)
    (root / "models" / "mine.kyx").write_text(MINE)
    if with_proof:
        (root / "proofs" / "mine.py").write_text(SCRIPT.format(marker=tmp_path / "marker"))
    return root


def test_outside_any_project_names_are_the_bundled_models(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert project_root() is None
    model, proof = resolve_target("intermediate")
    assert model == bundled_place().models / "intermediate.kyx" and model.is_file()
    assert proof == bundled_place().proofs / "intermediate.py"
    assert "intermediate" in all_models() and "simple1" in all_models()


def test_a_project_is_found_from_a_subfolder_and_comes_first(tmp_path, monkeypatch):
    root = _project(tmp_path)
    monkeypatch.chdir(root / "sub" / "deeper")
    assert project_root() == root.resolve()
    model, proof = resolve_target("mine")
    assert model.resolve() == (root / "models" / "mine.kyx").resolve()
    assert proof.resolve() == (root / "proofs" / "mine.py").resolve()
    assert all_models() == ["mine"]                 # --all: the project's models
    # a name the project does not have falls through to the bundled models
    model, _ = resolve_target("intermediate")
    assert model == bundled_place().models / "intermediate.kyx"


def test_a_project_model_never_gets_a_bundled_proof_script(tmp_path, monkeypatch):
    root = _project(tmp_path, with_proof=False)
    (root / "models" / "intermediate.kyx").write_text(MINE.replace('"mine"', '"shadow"'))
    monkeypatch.chdir(root)
    model, proof = resolve_target("intermediate")
    assert model.resolve() == (root / "models" / "intermediate.kyx").resolve()
    assert proof is None


def test_dl_verify_runs_the_projects_own_proof_script(tmp_path, monkeypatch, capsys):
    root = _project(tmp_path)
    monkeypatch.chdir(root / "sub")
    assert cli.main(["verify", "mine", "--no-cache"]) == 0
    assert (tmp_path / "marker").read_text() == "ran"
    assert "proof script mine.py" in capsys.readouterr().out


def test_a_path_in_a_models_folder_gets_its_sibling_proof(tmp_path, monkeypatch):
    root = _project(tmp_path)
    monkeypatch.chdir(tmp_path)
    model, proof = resolve_target(str(root / "models" / "mine.kyx"))
    assert model == root / "models" / "mine.kyx"
    assert proof.resolve() == (root / "proofs" / "mine.py").resolve()
    loose = tmp_path / "mine.kyx"
    loose.write_text(MINE)
    assert resolve_target(str(loose)) == (loose, None)


def test_an_unknown_name_says_where_it_was_looked_for(tmp_path, monkeypatch, capsys):
    root = _project(tmp_path)
    monkeypatch.chdir(root)
    assert cli.main(["verify", "nosuchmodel"]) == 2
    err = capsys.readouterr().err
    assert str(root / "models" / "nosuchmodel.kyx") in err
    assert str(bundled_place().models / "nosuchmodel.kyx") in err
    assert looked_for("x").count(".kyx") == 2


def test_help_says_where_names_are_looked_up():
    out = subprocess.run([sys.executable, "-m", "dl", "verify", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120).stdout
    assert "current project" in out and "bundled" in out


def test_python_m_dl_is_dl_and_version_names_the_deciding_solvers(tmp_path):
    import sympy
    import z3
    r = subprocess.run([sys.executable, "-m", "dl", "--version"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("dl-verify ")
    assert f"z3 {z3.get_version_string()}" in r.stdout
    assert f"sympy {sympy.__version__}" in r.stdout
    same = subprocess.run([sys.executable, "-m", "dl", "verify", str(tmp_path / "none.kyx")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert same.returncode == 2 and "no such model or file" in same.stderr
